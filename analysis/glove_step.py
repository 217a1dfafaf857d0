"""``handarm glove model|fit|assess``: the glove-hand-arm model's figure, identification and glove assessment.

No measured glove-arm transmissibility is public, so ``fit`` identifies the parameters from the curves of any
measurement (a CSV of frequency and magnitude per location) or, by default, from synthetic targets: the model at
the paper's Table 3 values with the Air1 glove plus 2 % multiplicative noise (seeded). The default run is thus a
recovery study, and the report says so.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from handarm.analysis.glove import LOCATIONS, paper_parameters, topology, values
from handarm.analysis.glove_fit import fit, iso10819_ratios, load_targets_csv, paper_table3_rows, synthetic_targets
from handarm.fem.lumped import GROUND, HANDLE, transmissibility_modal
from handarm.io import atomic_path, write_csv, write_json, write_text

#: Drawing positions of the DOFs and the two references (data for the figure only).
POS = {HANDLE: (0.0, 0.5), "z_tf": (1.0, 0.85), "z_tp": (1.0, 0.15), "z_f1": (2.0, 1.0), "z_f2": (2.0, 0.7),
       "z_p": (3.0, 0.35), "z_fa": (4.0, 0.35), "z_ua": (5.0, 0.9), "th_ua": (5.0, 1.35), "th_b": (6.0, 1.35),
       GROUND: (6.0, 0.1)}


def _savefig(fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    return path


def model_figure(path: str | Path = "results/glove/model.png") -> Path:
    """Draw the declared topology: DOFs as boxes, each connection as a line labelled with its k and c."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    top = topology()
    fig, ax = plt.subplots(figsize=(12, 5))
    for con in top.connections:
        a = next(iter(k for k in con.a if k in POS), GROUND)
        b = next(iter(k for k in con.b if k in POS), GROUND)
        (xa, ya), (xb, yb) = POS[a], POS[b]
        if a == b:
            continue
        ax.plot([xa, xb], [ya, yb], "-", color="0.4", lw=1.2, zorder=1)
        ax.text((xa + xb) / 2, (ya + yb) / 2 + 0.03, f"{con.k}, {con.c}", fontsize=8, ha="center", color="C3")
    labels = {d.name: f"{d.name}\n{d.inertia}" for d in top.dofs}
    labels.update({HANDLE: "handle\nz_hh (input)", GROUND: "ground"})
    glove = {v: k for k, v in top.attached.items()}
    for name, (x, y) in POS.items():
        text = labels[name] + (f"\n+ {glove[name]}" if name in glove else "")
        ax.text(x, y, text, ha="center", va="center", fontsize=9, zorder=2,
                bbox={"boxstyle": "round", "fc": "#ddeeff" if name not in (HANDLE, GROUND) else "#eeeeee"})
    ax.set_xlim(-0.5, 6.6)
    ax.set_ylim(-0.1, 1.6)
    ax.axis("off")
    ax.set_title("Glove-hand-arm model (9 DOF, bent arm): declared topology; glove masses mg1-mg5 attached to the "
                 "DOFs shown", fontsize=10)
    fig.tight_layout()
    out = _savefig(fig, Path(path))
    plt.close(fig)
    return out


def fit_step(out_dir: str | Path = "results/glove", *, targets: str | None = None, noise: float = 0.02,
             seed: int = 1, pop_size: int = 50, n_gen: int = 300) -> dict:
    """Identify the parameters (PSO + polish); write the Table 3-layout CSV and a fit plot per location."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    tg = load_targets_csv(targets) if targets else synthetic_targets(noise=noise, seed=seed)
    res = fit(tg, seed=seed, pop_size=pop_size, n_gen=n_gen)
    write_csv(out_dir / "identified_parameters.csv", paper_table3_rows(res.parameters, res.identifiable))
    T = np.abs(transmissibility_modal(topology(), values(res.parameters), tg.f_hz))[0]
    T0 = np.abs(transmissibility_modal(topology(), values(), tg.f_hz))[0]
    for loc, m in tg.magnitude.items():
        i = LOCATIONS.index(loc)
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot(tg.f_hz, m, ".", ms=3, color="0.5", label="target")
        ax.plot(tg.f_hz, T[:, i], "-", color="C0", label="identified model")
        ax.plot(tg.f_hz, T0[:, i], "--", color="C3", lw=1, label="paper Table 3 values")
        ax.set_xscale("log")
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel(f"|T| {loc.replace('_', ' ')}")
        ax.set_title(f"{loc.replace('_', ' ')}: RMS error {res.rms_per_location[loc]:.3g}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        _savefig(fig, out_dir / f"fit_{loc}.png")
        plt.close(fig)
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
    i = LOCATIONS.index("palm")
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
