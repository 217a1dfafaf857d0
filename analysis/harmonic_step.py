"""Harmonic analysis of the arm at X1-X4 (paper sections 2.1.3 and 3.2, Fig. 5, Tables 4 and 5).

problem -> solve -> post-process, for each boundary condition and force axis:

1. A 50 N harmonic force on the palm contact edge (uniform traction, see ``ArmModel.palm_loads``), in z_h and,
   separately, in y_h; Rayleigh damping (``handarm.fem.harmonic.DEFAULT_DAMPING_PAIRS``).
2. Responses at the sixteen probes (X1-X4 = palm, wrist, elbow, shoulder; on bone ``_b`` and muscle ``_m``;
   z and y) on 1000 log-spaced frequencies in 1-500 Hz, then again on a grid refined around every peak.
3. Resonances: peaks of the displacement magnitude of the response along the force axis at every probe, with
   half-power damping (``handarm.analysis.resonances``).
4. Comparison with the paper's Tables 4 and 5 by the one matching metric, and the Wh-weighted response.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from handarm.analysis.resonances import find_resonances, match_frequencies, merge_close, refine_grid
from handarm.analysis.weighting import wh
from handarm.fem.harmonic import FRF, default_damping, frequency_grid, modal_basis, modal_frf
from handarm.fem.modal import modes_up_to
from handarm.fem.model import CONDITIONS, ArmModel
from handarm.geometry.layout import LOCATIONS
from handarm.io import atomic_path, read_data_csv, write_csv, write_json, write_text

FORCE_N = 50.0
AXES = ("z", "y")


def sweep(model: ArmModel, params, condition: str, *, fmin=1.0, fmax=500.0, n=1000, damping=None,
          cutoff_factor: float = 1.2) -> dict[str, FRF]:
    """FRFs (m per 50 N) for both force axes, each on its peak-refined grid."""
    damping = damping or default_damping()
    system = model.system(params, condition, damping=damping)
    modes = modes_up_to(system, cutoff_factor * fmax)
    out = {}
    f0 = frequency_grid(fmin, fmax, n)
    for axis in AXES:
        basis = modal_basis(system, f"palm_{axis}", modes=modes, fmax=fmax, cutoff_factor=cutoff_factor)
        frf = modal_frf(basis, f0)
        peaks = [r.frequency_hz for name in frf.outputs
                 for r in find_resonances(f0, frf.column(name))]
        f = refine_grid(f0, merge_close(peaks))
        frf = modal_frf(basis, f)
        out[axis] = FRF(frf.frequencies_hz, frf.outputs, FORCE_N * frf.H)
    return out


def resonance_rows(frfs: dict[str, FRF]) -> list[dict]:
    """Resonances of the response along the force axis at every probe."""
    rows = []
    for axis, frf in frfs.items():
        for loc in LOCATIONS:
            for tissue in ("b", "m"):
                name = f"{loc.capitalize()}_{tissue}.{axis}"
                for r in find_resonances(frf.frequencies_hz, frf.column(name)):
                    rows.append({"location": loc, "tissue": "bone" if tissue == "b" else "muscle", "axis": axis,
                                 "frequency_hz": r.frequency_hz, "damping_ratio": r.damping_ratio,
                                 "displacement_m": r.magnitude})
    return rows


def weighted_peaks(frfs: dict[str, FRF]) -> list[dict]:
    """Frequency of the largest Wh-weighted acceleration per location and axis (bone probes)."""
    rows = []
    for axis, frf in frfs.items():
        w = 2 * np.pi * frf.frequencies_hz
        W = np.abs(wh(frf.frequencies_hz))
        for loc in LOCATIONS:
            a = (w**2) * np.abs(frf.column(f"{loc.capitalize()}_b.{axis}"))
            i = int(np.argmax(W * a))
            rows.append({"location": loc, "axis": axis, "frequency_hz": float(frf.frequencies_hz[i]),
                         "weighted_acceleration_ms2": float(W[i] * a[i])})
    return rows


def plot_responses(frfs: dict[str, FRF], condition: str, out_dir: Path) -> list[Path]:
    """Fig. 5 equivalent: displacement magnitude, bone (solid) vs muscle (dashed), linear and log scales."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for axis, frf in frfs.items():
        fig, axs = plt.subplots(1, 2, figsize=(12, 4.5))
        for ax, log in zip(axs, (False, True)):
            for i, loc in enumerate(LOCATIONS):
                for tissue, ls in (("b", "-"), ("m", "--")):
                    name = f"{loc.capitalize()}_{tissue}"
                    ax.plot(frf.frequencies_hz, 1e3 * np.abs(frf.column(f"{name}.{axis}")), ls=ls, color=f"C{i}",
                            label=name)
            ax.set_xscale("log")
            if log:
                ax.set_yscale("log")
            ax.set_xlabel("frequency (Hz)")
            ax.set_ylabel(f"|{axis}_h displacement| (mm) for {FORCE_N:.0f} N")
            ax.grid(True, which="both", alpha=0.3)
        axs[0].set_title(f"{condition.replace('_', ' ')}: force along {axis}_h (linear)")
        axs[1].set_title("(logarithmic)")
        axs[1].legend(fontsize=7, ncol=2)
        fig.tight_layout()
        path = out_dir / f"response_{axis}.png"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def _paper_fe() -> dict:
    out: dict = {}
    for r in read_data_csv("table4_paper_fe_harmonic_resonances.csv"):
        out.setdefault((r["location"], r["boundary_condition"], r["axis"]), []).append(float(r["resonance_hz"]))
    return out


def table4_markdown(res: dict[str, list[dict]]) -> str:
    measured: dict = {}
    for r in read_data_csv("table4_measured_transmissibility_resonances.csv"):
        measured.setdefault((r["location"], r["axis"]), []).append(r)
    paper = _paper_fe()
    lines = ["# Table 4 comparison: resonances at X1-X4", "",
             "Measured transmissibility (range and mean over six subjects), the paper's FE harmonic resonances,",
             "and this model's (peaks of the bone-probe response along the force axis; 50 N at the palm).", "",
             "| location | axis | measured range (Hz) | measured mean (Hz) | paper FE fixed | paper FE motion "
             "| handarm fixed | handarm motion |", "|---|---|---|---|---|---|---|---|"]
    for loc in ("wrist", "elbow", "shoulder", "palm"):
        for axis in AXES:
            m = measured.get((loc, axis), [])
            ours = {c: sorted(merge_close(r["frequency_hz"] for r in res[c] if r["location"] == loc
                                          and r["axis"] == axis and r["tissue"] == "bone")) for c in CONDITIONS}
            fmt = lambda xs: ", ".join(f"{x:.0f}" for x in xs) or "-"  # noqa: E731
            ranges = "; ".join(f"{r['range_low_hz']}-{r['range_high_hz']}" for r in m) or "-"
            lines.append(f"| {loc} | {axis}_h | {ranges} "
                         f"| {', '.join(r['mean_hz'] for r in m) or '-'} "
                         f"| {fmt(paper.get((loc, 'fixed_shoulder', axis), []))} "
                         f"| {fmt(paper.get((loc, 'shoulder_motion', axis), []))} "
                         f"| {fmt(ours['fixed_shoulder'])} | {fmt(ours['shoulder_motion'])} |")
    return "\n".join(lines) + "\n"


def model_resonance_set(rows: list[dict]) -> list[float]:
    """All distinct resonances of one condition (probes and axes merged within 1 %)."""
    return merge_close(r["frequency_hz"] for r in rows)


def table5(res: dict[str, list[dict]]) -> tuple[str, dict]:
    t5 = read_data_csv("table5_resonance_comparison.csv")
    meas = [float(r["measured_transmissibility_hz"]) for r in t5]
    cols = {
        "paper FE motion": [float(r["paper_fe_shoulder_motion_hz"]) for r in t5 if r["paper_fe_shoulder_motion_hz"]],
        "paper FE fixed": [float(r["paper_fe_fixed_shoulder_hz"]) for r in t5 if r["paper_fe_fixed_shoulder_hz"]],
        "handarm motion": model_resonance_set(res["shoulder_motion"]),
        "handarm fixed": model_resonance_set(res["fixed_shoulder"]),
    }
    matches = {k: match_frequencies(v, meas) for k, v in cols.items()}
    lines = ["# Table 5 comparison", "",
             "Each measured-transmissibility resonance with its one-to-one partner (within 5 %) in each FE column.",
             "The paper's FE columns are its printed values; handarm's are all its harmonic resonances of that",
             "condition (every probe and axis, merged within 1 %). The same function scores all four.", "",
             "| measured (Hz) | OMA-ARMA (Hz) | " + " | ".join(cols) + " |", "|---:|---:|" + "---:|" * len(cols)]
    for r, me in zip(t5, meas):
        cells = [f"{p:.1f}" if (p := matches[k].partner(me)) is not None else "" for k in cols]
        lines.append(f"| {me:.1f} | {r['oma_arma_hz']} | " + " | ".join(cells) + " |")
    lines += ["", "| column | matched of 21 | RMS rel. error (matched) | model resonances without a measured partner |",
              "|---|---:|---:|---:|"]
    for k, mt in matches.items():
        lines.append(f"| {k} | {mt.matched} | {100 * mt.rms_relative_error:.2f} % | {len(mt.model_unmatched)} "
                     f"of {len(cols[k])} |")
    return "\n".join(lines) + "\n", {k: v.summary() for k, v in matches.items()}


def harmonic_step(mesh="results/mesh/arm.msh", out_dir="results/harmonic", *, params=None, fmin=1.0, fmax=500.0,
                  n=1000) -> dict:
    """Run the harmonic analysis for both conditions and write every table and figure."""
    from handarm.pipeline import resolve_parameters

    out_dir = Path(out_dir)
    p = resolve_parameters(params)
    model = ArmModel(mesh)
    res, weighted, timing = {}, [], {}
    for condition in tqdm(CONDITIONS, desc="harmonic analysis", unit="condition"):
        t0 = time.perf_counter()
        frfs = sweep(model, p, condition, fmin=fmin, fmax=fmax, n=n)
        timing[f"{condition}_s"] = time.perf_counter() - t0
        cdir = out_dir / condition
        res[condition] = resonance_rows(frfs)
        write_csv(cdir / "resonances.csv", res[condition],
                  ["location", "tissue", "axis", "frequency_hz", "damping_ratio", "displacement_m"])
        weighted += [r | {"condition": condition} for r in weighted_peaks(frfs)]
        with atomic_path(cdir / "frf.npz") as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(fh, **{f"f_{a}": frfs[a].frequencies_hz for a in AXES},
                                **{f"H_{a}": frfs[a].H for a in AXES}, outputs=np.array(frfs["z"].outputs))
        plot_responses(frfs, condition, cdir)
    write_text(out_dir / "table4_comparison.md", table4_markdown(res))
    text, scores = table5(res)
    write_text(out_dir / "table5_comparison.md", text)
    write_csv(out_dir / "weighted_peaks.csv", weighted,
              ["condition", "location", "axis", "frequency_hz", "weighted_acceleration_ms2"])
    d = default_damping()
    write_json(out_dir / "summary.json", {"scores": scores, "timing": timing, "parameters": p.name,
                                          "rayleigh": {"alpha": d.alpha, "beta": d.beta}})
    return {"scores": scores, "timing": timing}
