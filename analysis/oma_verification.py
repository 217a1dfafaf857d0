"""OMA-ARMA checked against the model that made the data (issue 4, section 5's FE criterion, as a pipeline step).

Problem: the virtual laboratory measures the FE arm of one subject (handle-driven, sensor noise at ``noise``
relative rms); the OMA sees only the six response channels. Which FE modes does it find, how well, and what does
it invent?

- FE modes and what a measurement can show of them: :func:`handarm.analysis.virtual_lab.mode_visibility`
  (peak above the noise floor; "separated" = half-power band overlapping no comparable mode's).
- Criterion (issue 4): every mode above the noise found within 1 % in frequency and 30 % in damping, at most
  one spurious mode per 100 Hz. A found mode is *spurious* when it matches no FE mode in those tolerances.

This module is lab-side (it builds the FE model and knows the truth); the OMA code it checks imports nothing from
here or from the FE code.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from handarm.analysis.oma import oma_arma, stability_figure
from handarm.io import atomic_path, write_csv, write_json

F_TOL, ZETA_TOL, VISIBLE_DB = 0.01, 0.30, 10.0


def verify(out_dir: str | Path, *, params=None, mesh_size: float = 0.012, noise: float = 0.05,
           duration_s: float = 60.0, p_max: int = 60, fmax: float = 600.0, seed: int = 1) -> dict:
    """Simulate the mean subject, run OMA-ARMA on the responses, score the modes; write a table and a figure."""
    from handarm.analysis.virtual_lab import fe_base_model, measure, mode_visibility
    from handarm.fem.materials import default_parameters
    from handarm.fem.model import ArmModel
    from handarm.geometry.anthropometry import subject

    out_dir = Path(out_dir)
    params = params or default_parameters()
    # Problem: the mean subject's FE arm, shoulder free, measured for duration_s at the given noise.
    model = ArmModel.of_subject(subject("mean"), mesh_size=mesh_size)
    pr = fe_base_model(model, params)
    snr_db = -20 * np.log10(noise)
    m = measure(pr, duration_s=duration_s, snr_db=snr_db, seed=seed, method="periodic")
    # Solve: output-only identification on the six response channels.
    t0 = time.perf_counter()
    r = oma_arma(np.column_stack([m.channels[c] for c in pr.outputs]), m.fs_hz, fmax=fmax, p_max=p_max)
    seconds = time.perf_counter() - t0
    # Post-process: match found modes to FE modes.
    fe = mode_visibility(pr, snr_db=snr_db, fmax=fmax)
    found = np.array([[x["frequency_hz"], x["damping_ratio"]] for x in r.modes]).reshape(-1, 2)
    rows, used = [], set()
    for x in fe:
        ok = (np.abs(found[:, 0] / x["frequency_hz"] - 1) <= F_TOL) & \
             (np.abs(found[:, 1] / x["damping_ratio"] - 1) <= ZETA_TOL)
        near = int(np.argmin(np.abs(found[:, 0] - x["frequency_hz"]))) if found.size else -1
        j = int(np.flatnonzero(ok)[0]) if ok.any() else near
        if not ok.any() and j >= 0 and abs(found[j, 0] / x["frequency_hz"] - 1) > 0.05:
            j = -1  # nothing found near it
        used |= set(np.flatnonzero(ok).tolist())
        if x["visibility_db"] < 0 and not ok.any():
            continue  # below the noise floor and not found: nothing to report
        rows.append(x | {"visible": x["visibility_db"] >= VISIBLE_DB, "found": bool(ok.any()),
                         "oma_frequency_hz": float(found[j, 0]) if j >= 0 else float("nan"),
                         "oma_damping_ratio": float(found[j, 1]) if j >= 0 else float("nan")})
    spurious = [float(found[j, 0]) for j in range(len(found)) if j not in used]
    f_fe = np.array([x["frequency_hz"] for x in fe])
    offsets = [float(100 * (f / f_fe[np.argmin(np.abs(f_fe - f))] - 1)) for f in spurious]
    visible = [x for x in rows if x["visible"]]
    required = [x for x in visible if x["separated"]]
    summary = {"noise": noise, "duration_s": duration_s, "p_max": p_max, "fmax_hz": fmax, "mesh_size": mesh_size,
               "oma_seconds": seconds, "modes_found": len(found), "visible": len(visible),
               "visible_found": sum(x["found"] for x in visible), "separated_visible": len(required),
               "separated_visible_found": sum(x["found"] for x in required), "spurious": spurious,
               "spurious_offset_from_nearest_fe_mode_percent": offsets, "spurious_allowed": fmax / 100.0,
               "criterion_met": bool(all(x["found"] for x in visible) and len(spurious) <= fmax / 100.0),
               "separated_criterion_met": bool(all(x["found"] for x in required)
                                               and len(spurious) <= fmax / 100.0)}
    out_dir.mkdir(parents=True, exist_ok=True)
    write_csv(out_dir / "modes.csv", rows, ["frequency_hz", "damping_ratio", "visibility_db", "separated",
                                            "visible", "found", "oma_frequency_hz", "oma_damping_ratio"])
    stability_figure(r, out_dir / "stability.png", title="(FE virtual lab, mean subject)",
                     reference=[x["frequency_hz"] for x in visible],
                     reference_label=f"FE modes > {VISIBLE_DB:.0f} dB above the noise")
    with atomic_path(out_dir / "report.md") as tmp:
        Path(tmp).write_text(markdown(summary, rows))
    write_json(out_dir / "summary.json", summary)  # last: make's target, so an interrupted run is redone whole
    return summary


def markdown(s: dict, rows: list[dict]) -> str:
    lines = [f"OMA-ARMA on the FE virtual lab (mean subject, {100 * s['noise']:.0f} % sensor noise, "
             f"{s['duration_s']:.0f} s, orders 1..{s['p_max']}, {s['oma_seconds']:.1f} s): "
             f"**{s['visible_found']} of {s['visible']}** FE modes more than {VISIBLE_DB:.0f} dB above the noise "
             f"found within {100 * F_TOL:.0f} % / {100 * ZETA_TOL:.0f} % (the separated ones: "
             f"{s['separated_visible_found']} of {s['separated_visible']}); "
             f"{len(s['spurious'])} spurious modes (allowed {s['spurious_allowed']:.0f}"
             + (", offsets from the nearest FE mode "
                + ", ".join(f"{o:+.1f} %" for o in s["spurious_offset_from_nearest_fe_mode_percent"])
                if s["spurious"] else "") + "). "
             f"Issue 4's criterion (all visible modes): **{'met' if s['criterion_met'] else 'not met'}**; "
             f"for the separated modes: **{'met' if s['separated_criterion_met'] else 'not met'}**.", "",
             "Missed modes lie in groups whose half-power bands overlap (zeta 5-17 %, rising with frequency from "
             "the Rayleigh beta term); one multichannel AR model of data driven by one handle does not resolve "
             "them (see 'Choice of p_max' in `analysis/oma.py`).", "",
             "| FE f (Hz) | FE zeta | above noise (dB) | separated | OMA f (Hz) | OMA zeta | found |",
             "|---:|---:|---:|:---:|---:|---:|:---:|"]
    for x in rows:
        if not x["visible"] and not x["found"]:
            continue
        lines.append(f"| {x['frequency_hz']:.1f} | {x['damping_ratio']:.3f} | {x['visibility_db']:.0f} | "
                     f"{'yes' if x['separated'] else 'no'} | {_num(x['oma_frequency_hz'], 1)} | "
                     f"{_num(x['oma_damping_ratio'], 3)} | {'yes' if x['found'] else '**no**'} |")
    return "\n".join(lines) + "\n"


def _num(v: float, digits: int) -> str:
    return "—" if not np.isfinite(v) else f"{v:.{digits}f}"
