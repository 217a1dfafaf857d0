"""Pipeline step ``handarm harmonic``: the 50 N harmonic response at X1-X4 for both conditions, its resonances,
the Tables 4 and 5 comparisons, the Wh-weighted peaks and the Fig. 5 plots (library: :mod:`handarm.analysis.harmonic`).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from handarm.analysis.harmonic import (
    FORCE_N,
    resonance_rows,
    sweep,
    sweep_out_of_plane,
    table5_scores,
    weighted_peaks,
)
from handarm.analysis.resonances import merge_close
from handarm.analysis.scoring import chance_cells
from handarm.core.io import atomic_path, prune, write_csv, write_json, write_text
from handarm.core.reference import table4_measured, table4_paper_fe, table5
from handarm.fem.conditions import CONDITIONS
from handarm.fem.harmonic import damping_floor_and_cap, default_damping
from handarm.fem.plate import PlateArm
from handarm.fem.variant import load_variant, variant_inputs
from handarm.geometry.sensors import AXES


def table4_markdown(res: dict[str, list[dict]]) -> str:
    """The measured ranges of Table 4 beside the paper's FE resonances and this model's, per location and axis."""
    measured: dict = {}
    for r in table4_measured():
        measured.setdefault((r.location, r.axis), []).append(r)
    paper = table4_paper_fe()
    lines = ["# Table 4 comparison: resonances at X1-X4", "",
             "Measured transmissibility (range and mean over six subjects), the paper's FE harmonic resonances,",
             "and this model's (peaks of the bone-probe response along the force axis; 50 N at the palm).", "",
             "| location | axis | measured range (Hz) | measured mean (Hz) | paper FE fixed | paper FE motion "
             "| handarm fixed | handarm motion |", "|---|---|---|---|---|---|---|---|"]
    fmt = lambda xs: ", ".join(f"{x:.0f}" for x in xs) or "-"  # noqa: E731
    for loc in ("wrist", "elbow", "shoulder", "palm"):
        for axis in AXES:
            m = measured.get((loc, axis), [])
            ours = {c: sorted(merge_close(r["frequency_hz"] for r in res[c] if r["location"] == loc
                                          and r["axis"] == axis and r["tissue"] == "bone")) for c in CONDITIONS}
            ranges = "; ".join(f"{r.low_hz:g}-{r.high_hz:g}" for r in m) or "-"
            lines.append(f"| {loc} | {axis}_h | {ranges} | {', '.join(f'{r.mean_hz:g}' for r in m) or '-'} "
                         f"| {fmt(paper.get((loc, 'fixed_shoulder', axis), []))} "
                         f"| {fmt(paper.get((loc, 'shoulder_motion', axis), []))} "
                         f"| {fmt(ours['fixed_shoulder'])} | {fmt(ours['shoulder_motion'])} |")
    return "\n".join(lines) + "\n"


def table5_markdown(res: dict[str, list[dict]]) -> tuple[str, dict]:
    """Each measured Table 5 resonance with its one-to-one partner in each FE column; the columns' scores."""
    cols, matches, scores = table5_scores(res)
    lines = ["# Table 5 comparison", "",
             "Each measured-transmissibility resonance with its one-to-one partner (within 5 %) in each FE column.",
             "The paper's FE columns are its printed values; handarm's are all its harmonic resonances of that",
             "condition (every probe and axis, merged within 1 %). The same function scores all four.", "",
             "| measured (Hz) | OMA-ARMA (Hz) | " + " | ".join(cols) + " |", "|---:|---:|" + "---:|" * len(cols)]
    for r in table5():
        me, oma = r["measured_transmissibility_hz"], r["oma_arma_hz"]
        cells = [f"{p:.1f}" if (p := matches[k].partner(me)) is not None else "" for k in cols]
        lines.append(f"| {me:.1f} | {'' if oma is None else f'{oma:.1f}'} | " + " | ".join(cells) + " |")
    lines += ["", "Scored by the one honest score (`handarm.analysis.scoring`): precision is the share of the column's "
              "resonances that match, chance the score of random lists of the same length (log-uniform 2-500 Hz), "
              "p the probability that such a list matches at least as many. The paper's columns were printed beside "
              "the measured values they match; handarm's are every resonance of the condition.", "",
              "| column | matched of 21 | RMS rel. error (matched) | model resonances | precision | chance | p |",
              "|---|---:|---:|---:|---:|---:|---:|"]
    for k, s in scores.items():
        lines.append(f"| {k} | {s.matched} | {100 * s.rms_relative_error:.2f} % | {s.n_model} | "
                     f"{chance_cells(s.as_dict())} |")
    return "\n".join(lines) + "\n", {k: v.as_dict() for k, v in scores.items()}


#: Columns of ``resonances.csv`` and ``resonances_x.csv``.
RESONANCE_COLUMNS = ["location", "tissue", "axis", "frequency_hz", "damping_ratio", "displacement_m"]


def harmonic_step(mesh="results/mesh/arm.msh", out_dir="results/harmonic", *, params=None, fmin=1.0, fmax=500.0,
                  n=1000, variant=None) -> dict:
    """Run the harmonic analysis for both conditions and write every table and figure; ``variant``: a model
    variant file (:mod:`handarm.fem.variant`) instead of ``params`` (with the contact, the handle stands still
    and the 50 N act on the palm)."""
    from handarm.analysis.plots import response_figures

    out_dir = Path(out_dir)
    model, p, masses, _ = variant_inputs(mesh, variant, params)
    d = load_variant(variant).damping() if variant is not None else default_damping()
    res, weighted, timing = {}, [], {}
    plate = None if model.contact else PlateArm(model)  # out of plane; not the contact grip's structure
    for condition in tqdm(CONDITIONS, desc="harmonic analysis", unit="condition"):
        t0 = time.perf_counter()
        frfs = sweep(model, p, condition, fmin=fmin, fmax=fmax, n=n, masses=masses, damping=d)
        timing[f"{condition}_s"] = time.perf_counter() - t0
        cdir = out_dir / condition
        res[condition] = resonance_rows(frfs)
        weighted += [r | {"condition": condition} for r in weighted_peaks(frfs)]
        _write_in_plane(cdir, frfs, res[condition], condition)
        if plate is None:
            prune(cdir, (), "*_x.*")  # an earlier run's out-of-plane results are not this model's
            continue
        t0 = time.perf_counter()
        frf_x = sweep_out_of_plane(plate, p, condition, fmin=fmin, fmax=fmax, n=n, masses=masses, damping=d)
        timing[f"{condition}_out_of_plane_s"] = time.perf_counter() - t0
        write_csv(cdir / "resonances_x.csv", resonance_rows(frf_x), RESONANCE_COLUMNS)
        weighted += [r | {"condition": condition} for r in weighted_peaks(frf_x)]
        response_figures(frf_x, condition, cdir, FORCE_N)
    write_text(out_dir / "table4_comparison.md", table4_markdown(res))
    text, scores = table5_markdown(res)
    write_text(out_dir / "table5_comparison.md", text)
    write_csv(out_dir / "weighted_peaks.csv", weighted,
              ["condition", "location", "axis", "frequency_hz", "weighted_acceleration_ms2"])
    write_json(out_dir / "summary.json", {"scores": scores, "timing": timing, "parameters": p.name,
                                          "rayleigh": _damping_record(d)})
    return {"scores": scores, "timing": timing}


def _write_in_plane(cdir: Path, frfs: dict, rows: list[dict], condition: str) -> None:
    """One condition's in-plane resonances, FRFs (``frf.npz``, not in git) and response figures."""
    from handarm.analysis.plots import response_figures

    write_csv(cdir / "resonances.csv", rows, RESONANCE_COLUMNS)
    with atomic_path(cdir / "frf.npz") as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, **{f"f_{a}": frfs[a].frequencies_hz for a in AXES},
                            **{f"H_{a}": frfs[a].H for a in AXES}, outputs=np.array(frfs["z"].outputs))
    response_figures(frfs, condition, cdir, FORCE_N)


def _damping_record(d) -> dict:
    """The damping a run used, as ``summary.json`` records it."""
    return {"alpha": d.alpha, "beta": d.beta, "floor_hz": getattr(d, "floor_hz", None),
            "floor_zeta": getattr(d, "floor_zeta", None), "cap_zeta": damping_floor_and_cap(d)[1]}
