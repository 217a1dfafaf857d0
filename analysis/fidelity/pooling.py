"""Scoring the closed loop's splits: a variant's held-out score, the resonances no model resonance partners, the
leave-one-out folds pooled, Table 5 by location, and the scores without the excitation's lower edge.

Each function reads split results (:class:`~handarm.analysis.fidelity.result.SplitResult`) or resonance rows per
``location.axis``; the protocol (:mod:`~handarm.analysis.fidelity.protocol`) and the hypotheses
(:mod:`~handarm.analysis.fidelity.hypotheses`) share them.
"""

from __future__ import annotations

from handarm.analysis.fidelity import candidates as lc
from handarm.analysis.fidelity import loop as fl
from handarm.analysis.fidelity.result import SplitResult
from handarm.analysis.fidelity.tables import (
    EXCITATION_HZ,
    IN_EXCITATION_HZ,
    measured_as_model,
    table4_in_excitation,
    table5_in_excitation,
    table5_score,
)
from handarm.analysis.resonances import merge_close
from handarm.analysis.scoring import Score, assign, score, shift_chance
from handarm.core.reference import table5_column, table5_sources
from handarm.geometry.sensors import channel_parts


def held_out(rows: dict[str, list[float]], target: str) -> Score:
    if target.startswith("table5"):
        return table5_score([f for v in rows.values() for f in v], fl.table5_of(target))
    ranges = fl.table4_of(target)
    return score({g: rows.get(g, []) for g in ranges}, ranges)


def unexplained(rows: dict[str, list[float]], target: str) -> dict[str, list]:
    """The measured resonances of ``target`` that no model resonance partners (the one-to-one assignment of the
    score): Table 5 values, or Table 4 ranges per location and axis."""
    if target.startswith("table5"):
        meas = table5_column(fl.table5_of(target))
        got = {i for i, _, _ in assign(merge_close([f for v in rows.values() for f in v]), meas)}
        return {"all channels": [round(float(m), 1) for i, m in enumerate(meas) if i not in got]}
    ranges = fl.table4_of(target)
    out = {}
    for g, r in ranges.items():
        got = {i for i, _, _ in assign(rows.get(g, []), r)}
        out[g] = [f"{lo:g}-{hi:g}" for i, (lo, hi) in enumerate(r) if i not in got]
    return out


def table5_by_location(rows: dict[str, list[float]], locations) -> Score:
    """Table 5's measured values that are the means of ``locations``' Table 4 rows
    (:func:`handarm.core.reference.table5_sources`), each location's scored against the model resonances at that
    location (both axes merged within 1 %, as Table 5 merges channels): the Table 5 score of a variant that saw
    no data of those locations."""
    src = table5_sources()
    meas = {loc: [r.mean_hz for r in src if r.location == loc] for loc in locations}
    meas = {loc: v for loc, v in meas.items() if v}
    model = {loc: merge_close([f for g, v in rows.items() if channel_parts(g)[0] == loc for f in v]) for loc in meas}
    return score(model, meas)


def pooled_rows(splits: list[SplitResult]) -> dict[str, list[float]]:
    """Each held-out location's resonances from the leave-one-out variant that did not see it."""
    rows: dict[str, list[float]] = {}
    for x in splits:
        if x.split.startswith("loo_"):
            loc = x.score_on.split(":")[1]
            rows.update({g: f for g, f in x.held_out_rows.items() if g.startswith(loc + ".")})
    return rows


def oma_rows(splits: list[SplitResult]) -> dict[str, list[float]]:
    """The resonances of the variant fitted on Table 5's OMA column (its full FE solve)."""
    return next(x.held_out_rows for x in splits if x.fit == "table5_oma")


def in_excitation(splits: list[SplitResult]) -> dict:
    """The out-of-sample scores again without the measured resonances at the excitation's lower edge
    (:data:`handarm.analysis.fidelity.EXCITATION_HZ`), model and random resonances counted from 2.5 Hz: Table 4
    pooled over the leave-one-out variants, and Table 5's measured column from the OMA fit."""
    ranges, t5, band = table4_in_excitation(), table5_in_excitation(), IN_EXCITATION_HZ
    pooled = pooled_rows(splits)
    oma = oma_rows(splits)
    return {"band_hz": list(band), "excitation_hz": list(EXCITATION_HZ),
            "n_table4": sum(map(len, ranges.values())), "n_table5": len(t5),
            "table4_leave_one_out": score({g: pooled.get(g, []) for g in ranges}, ranges, band_hz=band).as_dict(),
            "table5_oma_fit": score(merge_close([f for v in oma.values() for f in v]), t5, band_hz=band).as_dict()}


def pooled_leave_one_out(splits: list[SplitResult]) -> dict:
    """The leave-one-location-out splits' held-out model resonances together: scored on all of Table 4 (each
    location's resonances come from the variant fitted to the other two; a cross-validated score of the loop, with
    its chance level on the pooled lists), and on Table 5's measured column (:func:`table5_by_location`)."""
    rows = pooled_rows(splits)
    ranges = fl.table4_of("table4")
    shift = shift_chance({g: rows.get(g, []) for g in ranges}, ranges)
    return held_out(rows, "table4").as_dict() | {"unexplained": unexplained(rows, "table4"), "shift": shift,
                                                  "table5_measured": table5_by_location(rows, lc.LOCATIONS).as_dict()}


def table5_ceiling() -> dict:
    """Table 5 scored on the measurement itself (:func:`handarm.analysis.fidelity.measured_as_model`), all channels
    merged and by location as the held-out scores are: what a model that resonates wherever the measured
    transmissibility does would score there."""
    m = measured_as_model()
    return {"pooled": held_out(m, "table5_measured").as_dict(),
            "by_location": table5_by_location(m, lc.LOCATIONS).as_dict()}
