"""``handarm glove model|fit|assess``: the glove-hand-arm model's figure, identification and glove assessment.

No measured glove-arm transmissibility is public, so ``fit`` identifies the parameters from the curves of any
measurement (a CSV of frequency and magnitude per location) or, by default, from synthetic targets: the model at
the paper's Table 3 values with the Air1 glove plus 2 % multiplicative noise (seeded). The default run is thus a
recovery study, and the report says so.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from handarm.analysis.inverse.glove_fit import (
    fit,
    iso10819_ratios,
    load_targets_csv,
    paper_table3_rows,
    synthetic_targets,
)
from handarm.core.io import write_csv, write_json, write_text
from handarm.fem.glove_arm import OUTPUT_LOCATIONS, paper_parameters, topology, values
from handarm.fem.lumped import transmissibility_modal


def model_figure(path: str | Path = "results/glove/model.png") -> Path:
    """The declared topology drawn (``handarm glove model``)."""
    from handarm.analysis.plots import glove_topology_figure

    return glove_topology_figure(topology(), path)


def fit_step(out_dir: str | Path = "results/glove", *, targets: str | None = None, noise: float = 0.02,
             seed: int = 1, pop_size: int = 50, n_gen: int = 300) -> dict:
    """Identify the parameters (PSO + polish); write the Table 3-layout CSV and a fit plot per location."""
    from handarm.analysis.plots import glove_fit_figure

    out_dir = Path(out_dir)
    tg = load_targets_csv(targets) if targets else synthetic_targets(noise=noise, seed=seed)
    res = fit(tg, seed=seed, pop_size=pop_size, n_gen=n_gen)
    write_csv(out_dir / "identified_parameters.csv", paper_table3_rows(res.parameters, res.identifiable))
    T = np.abs(transmissibility_modal(topology(), values(res.parameters), tg.f_hz))[0]
    T0 = np.abs(transmissibility_modal(topology(), values(), tg.f_hz))[0]
    for loc, m in tg.magnitude.items():
        i = OUTPUT_LOCATIONS.index(loc)
        glove_fit_figure(tg.f_hz, m, T[:, i], T0[:, i], loc, res.rms_per_location[loc], out_dir / f"fit_{loc}.png")
    p0 = paper_parameters()
    summary = {"targets": targets or f"synthetic: Table 3 values, Air1 glove, {100 * noise:.0f} % noise, seed {seed}",
               "composite_rms_pso": res.error_pso, "composite_rms": res.error, "rms_per_location": res.rms_per_location,
               "seconds": res.seconds, "evaluations": res.evaluations,
               "identifiable": res.identifiable, "singular_values": res.singular_values.tolist(),
               "relative_error_vs_table3": {k: v / p0[k] - 1 for k, v in res.parameters.items()}}
    write_json(out_dir / "fit_summary.json", summary)
    return summary


def assess_step(out_dir: str | Path = "results/glove", *, params: dict | None = None) -> Path:
    """ISO 10819-style TR_M / TR_H for the bare hand and Air1 (and any given glove) -> ``assessment.md``."""
    rows = []
    for label, glove in (("bare hand", "bare"), ("Air1 (Table 2 masses, Table 3 glove layers)", "air1")):
        tr = iso10819_ratios(params, glove=glove) if glove != "bare" else {"TR_M": 1.0, "TR_H": 1.0}
        rows.append((label, tr))
    f = np.geomspace(150, 500, 50)
    i = OUTPUT_LOCATIONS.index("palm")
    tg = np.abs(transmissibility_modal(topology(), values(params, glove="air1"), f))[0, :, i]
    tb = np.abs(transmissibility_modal(topology(), values(params, glove="bare"), f))[0, :, i]
    lines = ["# Glove assessment (ISO 10819:2013-style, from the model)", "",
             "TR = band mean of |T_palm(glove)| / |T_palm(bare hand)| (palm: the palm-skin DOF, where the palm "
             "adapter sits); criteria TR_M <= 0.90 (25-200 Hz) and TR_H <= 0.60 (200-1250 Hz).", "",
             "| glove | TR_M | meets 0.90 | TR_H | meets 0.60 |", "|---|---:|---|---:|---|"]
    for label, tr in rows:
        lines.append(f"| {label} | {tr['TR_M']:.3f} | {'yes' if tr['TR_M'] <= 0.9 else 'no'} | {tr['TR_H']:.3f} | "
                     f"{'yes' if tr['TR_H'] <= 0.6 else 'no'} |")
    lines += ["", f"Palm transmissibility above 150 Hz is lower with Air1 than bare at {np.mean(tg < tb) * 100:.0f} % "
              f"of frequencies in 150-500 Hz (mean ratio {np.mean(tg / tb):.3f}).", "",
              "TR_H is extrapolated: the model is identified on 2.5-500 Hz and its glove layer is a single "
              "spring-dashpot (k9, c9) with a 67 g glove mass on the palm skin; between 500 and 1250 Hz the glove "
              "material's frequency dependence and the hand's local tissue modes are unknown to it. Treat TR_H as "
              "indicative, not as an ISO 10819 result.", ""]
    return write_text(Path(out_dir) / "assessment.md", "\n".join(lines))
