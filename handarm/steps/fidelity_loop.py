"""Step ``handarm fidelity-loop``: the closed loop on the measured resonance tables, scored out of sample.

For each split of :data:`handarm.analysis.fidelity_loop.SPLITS` (fit on Table 5's OMA column and score on Table 4
and on Table 5's measured column; leave one sensor location out of Table 4, pooled on Table 4 and on the Table 5
values of each held-out location) the loop starts from
each of :data:`STRUCTURES` (the supported shoulder-motion model with the palm clamped in the handle, or on the
compliant contact) and steps while the evidence rule accepts; the contact replaces the clamped palm only when
its fit-set log posterior is higher by the evidence rule's margin. Every split's chosen model is written as a
variant file (``variants/<split>.toml``, :mod:`handarm.fem.variant`) and confirmed by a full FE solve of that
variant (its resonances rebuilt from a new basis). Also reported, and labelled as what they are: the support
stiffness and the contact springs scanned **on Table 4 itself** (in-sample upper bounds, never a claim).
Writes ``loop.json`` and ``loop.md`` in ``out_dir``.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from handarm.analysis import fidelity_loop as fl
from handarm.analysis import loop_candidates as lc
from handarm.analysis import out_of_plane as oop
from handarm.analysis.diagnosis.next_step import REFERENCE_NAME, next_step, next_step_by_group, reference_modes
from handarm.analysis.fidelity import (
    EXCITATION_HZ,
    F_BASIS_HZ,
    IN_EXCITATION_HZ,
    measured_as_model,
    mode_character,
    paper_table4,
    table4_in_excitation,
    table4_ranges,
    table5_in_excitation,
    table5_score,
    variant_resonances,
)
from handarm.analysis.posture import ANGLES_DEG, leave_one_location_out, posture_rows
from handarm.analysis.resonances import agreement, merge_close
from handarm.analysis.scoring import Score, assign, score, shift_chance
from handarm.fem.finger import fingers_factor, scaled_fingers
from handarm.fem.harmonic import damping_floor_and_cap, default_damping, floored_damping
from handarm.fem.materials import resolve_parameters
from handarm.fem.modal import describe_modes, modal_analysis
from handarm.fem.model import ArmModel
from handarm.fem.plate import PlateArm
from handarm.fem.reduced import Modification, ReducedArm
from handarm.fem.reduced_basis import BasisData
from handarm.fem.support import SUPPORT_REGIONS
from handarm.fem.variant import Variant, load_variant
from handarm.geometry.anatomy import Anatomy
from handarm.geometry.anthropometry import resolve_subject
from handarm.geometry.arm import STUDY_MESH_SIZE
from handarm.geometry.layout import build_layout
from handarm.geometry.sensors import channel_parts
from handarm.io import prune, write_json, write_text
from handarm.reference import table5_column, table5_sources
from handarm.steps.fidelity_loop_report import loop_markdown


def _held_out(rows: dict[str, list[float]], target: str) -> Score:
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
    (:func:`handarm.reference.table5_sources`), each location's scored against the model resonances at that
    location (both axes merged within 1 %, as Table 5 merges channels): the Table 5 score of a variant that saw
    no data of those locations."""
    src = table5_sources()
    meas = {loc: [r.mean_hz for r in src if r.location == loc] for loc in locations}
    meas = {loc: v for loc, v in meas.items() if v}
    model = {loc: merge_close([f for g, v in rows.items() if channel_parts(g)[0] == loc for f in v]) for loc in meas}
    return score(model, meas)


def _pooled_rows(splits: list[dict]) -> dict[str, list[float]]:
    """Each held-out location's resonances from the leave-one-out variant that did not see it."""
    rows: dict[str, list[float]] = {}
    for x in splits:
        if x["split"].startswith("loo_"):
            loc = x["score_on"].split(":")[1]
            rows.update({g: f for g, f in x["held_out_rows"].items() if g.startswith(loc + ".")})
    return rows


def _oma_rows(splits: list[dict]) -> dict[str, list[float]]:
    """The resonances of the variant fitted on Table 5's OMA column (its full FE solve)."""
    return next(x["held_out_rows"] for x in splits if x["fit"] == "table5_oma")


def in_excitation(splits: list[dict]) -> dict:
    """The out-of-sample scores again without the measured resonances at the excitation's lower edge
    (:data:`handarm.analysis.fidelity.EXCITATION_HZ`), model and random resonances counted from 2.5 Hz: Table 4
    pooled over the leave-one-out variants, and Table 5's measured column from the OMA fit."""
    ranges, t5, band = table4_in_excitation(), table5_in_excitation(), IN_EXCITATION_HZ
    pooled = _pooled_rows(splits)
    oma = _oma_rows(splits)
    return {"band_hz": list(band), "excitation_hz": list(EXCITATION_HZ),
            "n_table4": sum(map(len, ranges.values())), "n_table5": len(t5),
            "table4_leave_one_out": score({g: pooled.get(g, []) for g in ranges}, ranges, band_hz=band).as_dict(),
            "table5_oma_fit": score(merge_close([f for v in oma.values() for f in v]), t5, band_hz=band).as_dict()}


def _posture(splits: list[dict], out_dir: Path, subject: str, mesh_size: float) -> dict:
    """The posture hypothesis (:mod:`handarm.analysis.posture`) on each leave-one-out variant: every elbow angle in
    sample on Table 4 (the first such variant's), and the angle chosen on two locations scored on the third."""
    cache: dict[str, dict] = {}
    scans = {}
    for x in splits:
        if x["split"].startswith("loo_"):
            v = load_variant(out_dir / "variants" / f"{x['split']}.toml")
            if v.key not in cache:
                cache[v.key] = posture_rows(v, resolve_subject(subject), mesh_size)
            scans[x["score_on"].split(":")[1]] = cache[v.key]
    loo = leave_one_location_out(scans)
    first = next(iter(scans.values()))
    return {"angles_deg": list(ANGLES_DEG), "in_sample": {f"{a:g}": _held_out(r, "table4").as_dict()
                                                          for a, r in first.items()},
            "chosen": loo["chosen"], "leave_one_out": _held_out(loo["rows"], "table4").as_dict()}


def resonance_map(path: Path, start: dict[str, list[float]], splits: list[dict]) -> Path:
    """The figure of where the models resonate against Table 4's ranges: the loop's start, the leave-one-out
    variants pooled (each location held out), the OMA fit and the first paper's FE (shoulder motion)."""
    from handarm.analysis.plots import resonance_map_figure

    oma = _oma_rows(splits)
    models = {"start": start, "leave one location out (held out)": _pooled_rows(splits),
              "fitted on Table 5 OMA": oma, "paper FE, shoulder motion": paper_table4("shoulder_motion")}
    return resonance_map_figure(table4_ranges(), models, path, title="Table 4's measured resonance ranges and the "
                                "models' resonances (filled: matched one to one)")


def pooled_leave_one_out(splits: list[dict]) -> dict:
    """The leave-one-location-out splits' held-out model resonances together: scored on all of Table 4 (each
    location's resonances come from the variant fitted to the other two; a cross-validated score of the loop, with
    its chance level on the pooled lists), and on Table 5's measured column (:func:`table5_by_location`)."""
    rows = _pooled_rows(splits)
    ranges = fl.table4_of("table4")
    shift = shift_chance({g: rows.get(g, []) for g in ranges}, ranges)
    return _held_out(rows, "table4").as_dict() | {"unexplained": unexplained(rows, "table4"), "shift": shift,
                                                  "table5_measured": table5_by_location(rows, lc.LOCATIONS).as_dict()}


def table5_ceiling() -> dict:
    """Table 5 scored on the measurement itself (:func:`handarm.analysis.fidelity.measured_as_model`), all channels
    merged and by location as the held-out scores are: what a model that resonates wherever the measured
    transmissibility does would score there."""
    m = measured_as_model()
    return {"pooled": _held_out(m, "table5_measured").as_dict(),
            "by_location": table5_by_location(m, lc.LOCATIONS).as_dict()}


#: Modes computed for :func:`_characters`: the paper's three characteristic modes and the supported body's two
#: modes on its support below them.
N_CHARACTER_MODES = 6


def _characters(structure: dict, params) -> list[dict]:
    """The first paper's three characteristic modes of a structure's model in both conditions
    (:func:`mode_character`), full FE, free palm as in the modal step (sensor masses, mounts and the damping
    floor left out: modes of the arm; a wobbling share's sprung mass is left out too, so its segment is lighter
    by it here). Kept per parameter set: the start and the leave-one-out variants differ only in their damping."""
    key = params.to_toml().split("\n", 1)[1]  # the name aside
    cache = structure.setdefault("characters", {})
    if key not in cache:
        model, out = structure["model"], []
        for cond in ("shoulder_motion", "fixed_shoulder"):
            modes = modal_analysis(model.system(params, cond), N_CHARACTER_MODES)
            out.append(mode_character(modes.frequencies_hz, describe_modes(model, params, cond, modes), cond))
        cache[key] = out
    return cache[key]


#: Starting structures (name, grip): the palm clamped in the handle along z_h and free along y_h (the best of
#: ``results/fidelity``), or on the compliant hand-handle contact (:mod:`handarm.fem.contact`). Both rest the
#: pelvis on the compliant support; their trunk is :data:`TRUNK_BANDS`'s.
STRUCTURES = (("clamped_palm", "free_y"), ("contact", "contact"))
#: Whether the loop's structures have the banded trunk: a core with a lumbar band and a shoulder-girdle band
#: (:class:`~handarm.geometry.anatomy.Anatomy`), all three of the trunk's material at the start (the paper's block),
#: the library then holding the bands (``trunk_band@...``) beside the core (``trunk``). Off: run on the real
#: tables with it on (2026-12-18), the leave-one-out folds took the same steps and scored the same 29 of 54, no
#: band step gained more than 0.54 in any split, the OMA fit took the core (x0.16) instead of the wrist band and
#: its variant failed the three-mode check (its first arm mode a 30 Hz trunk mode), and each evaluation cost
#: 1.5-2.4x more (the bands' derivative vectors add about 100 basis vectors), so the loop would exceed its 5 minutes.
TRUNK_BANDS = False
#: Whether the loop goes on from an arm rebased at each accepted modulus step (``closed_loop(rebase=True)``). Off:
#: on the real tables (2026-12-18) the contact structure's leave-one-out step to a 20x softer trunk asked for that
#: model's modes below 1.5 kHz, hundreds of them; the run passed 9 minutes and 4.3 GB and was stopped. The report
#: instead gives each variant's distance from its full solve (``Full FE confirmation``).
REBASE = False
#: Whether the structure a split chooses runs its loop again with rebasing (``closed_loop(rebase=True)``) when its
#: first-order loop accepted a modulus step: only that structure pays the basis solves, and its accepted steps
#: are then scored where the reduced arm is exact, so its variant's reduced resonances are the full solve's
#: (within ``CONFIRM_TOL``; the first-order arm is 1.7e-5 off at the OMA fit's wrist band 2.39x stiffer, 1e-3 at
#: a range's end: :meth:`~handarm.fem.reduced.ReducedArm.rebased`).
REBASE_CHOSEN = True


def _variant(arm: ReducedArm, mod: Modification, name: str, grip: str, fitted_to: str, note: str) -> Variant:
    floor, cap = damping_floor_and_cap(mod.damping)
    return Variant(name, arm.scaled_parameters(mod.E_factor, name, mod.rho_factor), "shoulder_motion", grip, True,
                   fitted_to, note, sensor_masses=dict(mod.masses), sensor_mounts=dict(mod.mounts),
                   damping_floor_zeta=floor, damping_cap_zeta=cap, trunk_bands=TRUNK_BANDS,
                   segment_mounts=mod.segment_mounts,
                   fingers_factor=fingers_factor(mod.fingers))


def _by_group(rows: list[dict]) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {}
    for r in rows:
        out.setdefault(f"{r['location']}.{r['axis']}", []).append(r["frequency_hz"])
    return out


def _structure(name: str, grip: str, p, subject: str, mesh_size: float):
    layout = build_layout(resolve_subject(subject), anatomy=Anatomy(trunk_bands=TRUNK_BANDS))
    model = ArmModel.of_layout(layout, mesh_size=mesh_size, support=True, contact=grip == "contact")
    data = BasisData(model, p, "shoulder_motion", f_basis=F_BASIS_HZ, grip=grip)
    regions = lc.varied_regions(model.region_names, model.weights(p)[0])
    arm = ReducedArm(data, default_damping(), regions=regions, segments=lc.WOBBLE_SEGMENTS, fingers=True)
    return {"name": name, "grip": grip, "model": model, "arm": arm, "base": fl.model_rows(arm, Modification()),
            "cache": {}}


def _split(st: dict, p, name: str, fit: str, target: str, out_dir: Path) -> dict:
    """Every structure's loop on one split; the fit set's log posterior chooses (module docstring)."""
    runs = []
    for s in st:
        loop = fl.closed_loop(s["arm"], fit, cache=s["cache"], rebase=REBASE)
        start = fl.fit_score(s["base"], fit)
        runs.append({"structure": s, "loop": loop, "steps": loop.steps, "start": start,
                     "log_posterior": fl.log_posterior(loop.steps, start)})
    # another structure replaces the first (the reference) only by the evidence rule's margin
    best = max(runs[1:], key=lambda r: r["log_posterior"], default=runs[0])
    if best["log_posterior"] < runs[0]["log_posterior"] + fl.EVIDENCE:
        best = runs[0]
    rebased = REBASE_CHOSEN and not REBASE and bool(best["loop"].mod.E_factor)
    if rebased:  # the chosen structure only: the first-order loop's steps cached, the rebased arm's scans not
        loop = fl.closed_loop(best["structure"]["arm"], fit, cache=best["structure"]["cache"], rebase=True)
        best |= {"loop": loop, "steps": loop.steps, "log_posterior": fl.log_posterior(loop.steps, best["start"])}
    s, mod = best["structure"], best["loop"].mod
    note = "; ".join(f"{x.candidate} {x.value:.3g}" for x in best["steps"] if x.accepted) or "no step accepted"
    v = _variant(s["arm"], mod, f"loop_{name}", s["grip"], fit, f"{s['name']}: {note}")
    write_text(out_dir / "variants" / f"{name}.toml", v.to_toml())
    full = _by_group(variant_resonances(s["model"], v))
    reduced = best["loop"].rows()
    confirmation = agreement(full, reduced) | {"fit_reduced": fl.fit_score(reduced, fit),
                                               "fit_full": fl.fit_score(full, fit)}
    return {"split": name, "fit": fit, "score_on": target, "structure": s["name"], "rebased": rebased,
            "steps": [dataclasses.asdict(x) for x in best["steps"]],
            "held_out_before": _held_out(s["base"], target).as_dict(),
            "held_out_after": _held_out(full, target).as_dict(), "held_out_rows": full,
            # Table 5's measured values are Table 4 means: out of sample only for a fit on neither (the OMA column)
            "table5_measured": _held_out(full, "table5_measured").as_dict() if fit == "table5_oma" else None,
            "unexplained": unexplained(full, target), "modes": _characters(s, v.params), "confirmation": confirmation,
            "fit_before": best["start"], "variant": f"variants/{name}.toml",
            "structures": [{"structure": r["structure"]["name"], "fit_start": r["start"],
                            "log_posterior": round(r["log_posterior"], 2),
                            "accepted": [f"{x.candidate} {x.value:.3g}" for x in r["steps"] if x.accepted],
                            "held_out_reduced": _held_out(r["loop"].rows(), target).as_dict()} for r in runs]}


def fidelity_loop_step(out_dir: str | Path = "results/fidelity", *, params=None, subject: str = "mean",
                       mesh_size: float = STUDY_MESH_SIZE, progress: bool = True) -> dict:
    """Run every split from every structure, write the variants, ``loop.json`` and ``loop.md``."""
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    p = resolve_parameters(params)
    st = [_structure(n, g, p, subject, mesh_size) for n, g in STRUCTURES]
    bar = tqdm(fl.SPLITS, desc="closed loop", unit="split", disable=not progress)
    splits = [_split(st, p, name, fit, target, out_dir) for name, fit, target in bar]
    prune(out_dir / "variants", {f"{name}.toml" for name, _, _ in fl.SPLITS}, "*.toml")  # an earlier run's splits
    clamped, contact = st
    k0 = p.materials["support"].E
    run = fl.closed_loop(clamped["arm"], "table5_measured", cache=clamped["cache"], rebase=REBASE)  # in sample
    steps, rows = run.steps, run.rows()
    table5_in_sample = {"accepted": [f"{x.candidate} {x.value:.3g}" for x in steps if x.accepted],
                        "table5_measured": _held_out(rows, "table5_measured").as_dict(),
                        "table4": _held_out(rows, "table4").as_dict(),
                        "unexplained": unexplained(rows, "table5_measured")["all channels"]}
    scan = [{"support_n_per_m": float(k), **_held_out(fl.model_rows(clamped["arm"], Modification(
        E_factor={r: k / k0 for r in SUPPORT_REGIONS})), "table4").as_dict()} for k in np.geomspace(1e3, 2e5, 9)]
    kz0, ky0 = p.materials["contact_z"].E, p.materials["contact_y"].E
    grid = [{"contact_z_n_per_m": float(kz), "contact_y_n_per_m": float(ky), **_held_out(fl.model_rows(
        contact["arm"], Modification(E_factor={"handle_contact_z": kz / kz0, "handle_contact_y": ky / ky0})),
        "table4").as_dict()} for kz in np.geomspace(4.4e3, 5e5, 5) for ky in np.geomspace(4.9e2, 5e4, 3)]
    pooled = pooled_leave_one_out(splits)
    resonance_map(out_dir / "resonance_map.png", clamped["base"], splits)
    posture = _posture(splits, out_dir, subject, mesh_size)
    summary = {"parameters": p.name, "mesh_size": mesh_size, "subject": subject, "evidence": fl.EVIDENCE,
               "trunk_bands": TRUNK_BANDS,
               "table5_ceiling": table5_ceiling(), "in_excitation": in_excitation(splits), "posture": posture,
               "splits": splits, "pooled_leave_one_out": pooled, "next_step": _next_steps(pooled, table5_in_sample) | {
                   k: _best_scan(splits + [{"split": "in-sample table5_measured", "steps": [
                       dataclasses.asdict(x) for x in steps]}], prefix) for k, prefix in LIBRARY_EFFECTS.items()},
               "identifiability": {x["name"]: fl.identifiability(x["arm"]) for x in st},
               "out_of_plane": _out_of_plane(clamped, p, splits, pooled, table5_in_sample),
               "in_sample_support_scan": scan, "in_sample_contact_scan": grid, "in_sample_fingers_scan": [
                   {"structure": x["name"], "factor": fac, **_held_out(fl.model_rows(x["arm"], Modification(
                       fingers=scaled_fingers(fac))), "table4").as_dict()} for x in st for fac in FINGER_SCAN],
               "in_sample_damping_cap_scan": _cap_scan(clamped, out_dir),
               "in_sample_table5": table5_in_sample, "start_modes": _characters(clamped, p),
               "seconds": time.perf_counter() - t0}
    write_json(out_dir / "loop.json", summary)
    write_text(out_dir / "loop.md", loop_markdown(summary))
    return summary


#: The library's effects beyond the first paper's model whose best gain the report gives: name -> candidate prefix.
LIBRARY_EFFECTS = {"tissue": "tissue@", "wobble": "wobble@", "fingers": "fingers",
                   "damping_cap": "high_frequency_damping"}
#: The fingers' spring factors of the in-sample scan (None: no fingers).
FINGER_SCAN = (None, 0.1, 0.316, 1.0, 3.16, 10.0)
#: The damping caps above 250 Hz of the in-sample scan (None: Rayleigh's there).
CAP_SCAN = (None, 0.08, 0.06, 0.04, 0.03, 0.02)


def _cap_scan(structure: dict, out_dir: Path) -> list[dict]:
    """The fast modes' damping cap in sample: ``structure``'s start with the first leave-one-out variant's damping
    floor and each cap of :data:`CAP_SCAN`, scored on all of Table 4 and on Table 5's measured column."""
    floor = damping_floor_and_cap(load_variant(out_dir / "variants" / f"{fl.SPLITS[1][0]}.toml").damping())[0]
    rows = {z: fl.model_rows(structure["arm"], Modification(damping=floored_damping(floor, z))) for z in CAP_SCAN}
    return [{"structure": structure["name"], "floor_zeta": floor, "cap_zeta": z, **_held_out(r, "table4").as_dict(),
             "table5": _held_out(r, "table5_measured").as_dict()} for z, r in rows.items()]


def _best_scan(splits: list[dict], prefix: str) -> dict:
    """The highest log posterior gain that candidates named ``prefix...`` reached in any step's scan of any
    split: how near the evidence came to asking for that effect."""
    gains = [(g, name, x["split"]) for x in splits for st in x["steps"] for name, g in st["scans"].items()
             if name.startswith(prefix)]
    g, name, split = max(gains, default=(None, None, None), key=lambda t: t[0])
    return {"prefix": prefix, "best_gain": g, "candidate": name, "split": split}


def _unexplained_ranges(pooled: dict) -> dict[str, list[tuple[float, float]]]:
    """The pooled leave-one-out splits' unexplained Table 4 ranges (``"low-high"`` per channel) as numbers."""
    return {g: [tuple(float(x) for x in r.split("-")) for r in v] for g, v in pooled["unexplained"].items()}


def _next_steps(pooled: dict, table5_in_sample: dict) -> dict:
    """What the unexplained resonances ask for next (:func:`~handarm.analysis.diagnosis.next_step.next_step`):
    Table 4's ranges the cross-validated loop leaves without a partner, and Table 5's values that even a fit on
    Table 5 leaves, each set against the second paper's bare-hand modes."""
    ref = reference_modes()
    ranges = [r for rows in _unexplained_ranges(pooled).values() for r in rows]
    return {"reference": REFERENCE_NAME, "reference_modes": ref,
            "table4_leave_one_out": next_step(ranges, ref), "table5_in_sample": next_step(
                table5_in_sample["unexplained"], ref)}


def _out_of_plane(structure: dict, p, splits: list[dict], pooled: dict, table5_in_sample: dict) -> dict:
    """The out-of-plane hypothesis (:mod:`handarm.analysis.out_of_plane`) on the start arm of ``structure`` (its
    parameters and Rayleigh damping; the variants' damping floor and wrist band are left out): its x_h resonances
    per location, as a pointer to the resonances the loop leaves (Table 4's, pooled over the leave-one-out folds,
    per location; Table 5's that even the fit on Table 5 leaves, against every location's), and the upper bound
    of every out-of-plane resonance added to the splits' held-out model resonances."""
    t0 = time.perf_counter()
    res = oop.out_of_plane_resonances(PlateArm(structure["model"]), p, "shoulder_motion", default_damping())
    ranges = _unexplained_ranges(pooled)
    bounds = []
    for axes in (("z",), ("z", "y")):
        added = [x | {"held_out_rows": oop.with_out_of_plane(x["held_out_rows"], res, axes)} for x in splits]
        pl = pooled_leave_one_out(added)
        rows = _oma_rows(added)
        bounds.append({"axes": list(axes), "table4_leave_one_out": {k: v for k, v in pl.items() if k not in (
            "unexplained", "table5_measured")}, "table5_by_location": pl["table5_measured"],
            "oma_table4": _held_out(rows, "table4").as_dict(), "oma_table5": _held_out(rows, "table5_measured")
            .as_dict()})
    return {"resonances": res, "table4_leave_one_out": next_step_by_group(oop.by_location(ranges), res),
            "table5_in_sample": next_step(table5_in_sample["unexplained"], [r for v in res.values() for r in v]),
            "upper_bound": bounds, "seconds": time.perf_counter() - t0}
