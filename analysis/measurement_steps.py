"""Pipeline steps of the measurement side: transmissibility and OMA-ARMA on a folder of measurement files.

They read only measurement files (any lab's, or the virtual laboratory's ``measurements/`` folder), never the
FE model and never a ground-truth file.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from handarm.analysis import measurement as mio
from handarm.analysis.oma import oma_arma, stability_figure
from handarm.analysis.resonances import group_by_first
from handarm.analysis.transmissibility import RESPONSES, h1, resonances, summarise_subjects
from handarm.errors import DataFileError
from handarm.io import atomic_path, write_csv, write_json


def measurement_files(data: str | Path) -> list[Path]:
    data = Path(data)
    folder = data / "measurements" if (data / "measurements").is_dir() else data
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in (".npz", ".csv", ".uff", ".unv")) \
        if folder.is_dir() else [data]
    if not files:
        raise DataFileError(data, "no measurement files (.npz, .csv, .uff)")
    return files


def transmissibility_step(data: str | Path, out_dir: str | Path, *, fmin: float = 2.5, fmax: float = 500.0) -> dict:
    """H1 per file and channel; resonances per subject (from the subject's mean curve); Table 4-style summary."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    curves: dict[str, dict[str, list]] = {}
    for path in tqdm(measurement_files(data), desc="transmissibility", unit="file"):
        m = mio.read(path)
        subj = str(m.meta.get("subject", path.stem))
        for ch in RESPONSES:
            c = h1(m, ch, fmin=fmin, fmax=fmax)
            curves.setdefault(subj, {}).setdefault(ch, []).append(c)
    per_subject, rows = {}, []
    fig, axs = plt.subplots(2, 3, figsize=(14, 7), sharex=True)
    for subj, chans in curves.items():
        per_subject[subj] = []
        for k, (ch, cs) in enumerate(sorted(chans.items())):
            mean = type(cs[0])(cs[0].f_hz, np.mean([c.T for c in cs], axis=0),
                               np.mean([c.coherence for c in cs], axis=0), ch)
            res = resonances(mean)
            per_subject[subj] += res
            rows += [r | {"subject": subj} for r in res]
            ax = axs.flat[k]
            ax.plot(mean.f_hz, np.abs(mean.T), lw=0.8)
            ax.set(title=ch, xscale="log", xlabel="frequency (Hz)", ylabel="|T|")
            ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    with atomic_path(out_dir / "transmissibility.png") as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)
    write_csv(out_dir / "resonances_per_subject.csv", rows,
              ["subject", "channel", "frequency_hz", "damping_ratio", "magnitude"])
    summary = summarise_subjects(per_subject)
    write_csv(out_dir / "resonances_summary.csv", summary,
              ["channel", "range_low_hz", "range_high_hz", "mean_hz", "n_subjects"])
    return {"subjects": len(curves), "resonances": len(rows)}


def oma_step(data: str | Path, out_dir: str | Path, *, fmax: float = 600.0, p_max: int = 220) -> dict:
    """OMA-ARMA per measurement on the six response channels; modes per file, per subject and overall."""
    out_dir = Path(out_dir)
    all_rows, per_subject, t0 = [], {}, time.perf_counter()
    last = None
    for path in tqdm(measurement_files(data), desc="OMA-ARMA", unit="file"):
        m = mio.read(path)
        y = m.data(list(RESPONSES))
        r = oma_arma(y, m.fs_hz, fmax=fmax, p_max=p_max)
        subj = str(m.meta.get("subject", path.stem))
        for md in r.modes:
            row = {k: v for k, v in md.items() if k != "shape"} | {"file": path.name, "subject": subj}
            all_rows.append(row)
            per_subject.setdefault(subj, []).append(row)
        last = (r, path.stem)
    write_csv(out_dir / "modes_per_measurement.csv", all_rows, ["file", "subject", *MODE_COLUMNS])
    overall = aggregate_modes(out_dir)
    stability_figure(last[0], out_dir / "stability.png", title=f"({last[1]})")
    result = {"files": len(measurement_files(data)), "modes": len(overall), "seconds": time.perf_counter() - t0,
              "settings": last[0].settings, "best_order_last_file": last[0].best_order}
    write_json(out_dir / "summary.json", result)
    return result


MODE_COLUMNS = ["frequency_hz", "frequency_std_hz", "damping_ratio", "damping_std", "n_poles"]


def aggregate_modes(out_dir: str | Path, *, rep_tol: float = 0.02, subject_tol: float = 0.10) -> list[dict]:
    """Per subject, then over subjects, as the paper does (from ``modes_per_measurement.csv`` in ``out_dir``).

    A subject's mode is a group of its measurements' modes within ``rep_tol`` found in at least half of that
    subject's files (mean f and zeta); the overall modes group the subjects' modes within ``subject_tol`` (the
    subject-to-subject scatter of Table 4's ranges) and keep those found in at least half of the subjects:
    ``modes.csv`` (mean, std over subjects, n_poles summed) and ``modes_per_subject.csv``.
    """
    import csv

    with open(Path(out_dir) / "modes_per_measurement.csv", newline="") as fh:
        rows = [{k: (v if k in ("file", "subject") else float(v)) for k, v in r.items()} for r in csv.DictReader(fh)]
    per_subject = []
    for subj in sorted({r["subject"] for r in rows}):
        sub = [r for r in rows if r["subject"] == subj]
        for m in _group(sub, rep_tol, key="file"):
            per_subject.append(m | {"subject": subj})
    write_csv(Path(out_dir) / "modes_per_subject.csv", per_subject, ["subject", *MODE_COLUMNS])
    overall = _group([r | {"file": r["subject"]} for r in per_subject], subject_tol, key="file")
    write_csv(Path(out_dir) / "modes.csv", overall, MODE_COLUMNS)
    return overall


def _group(rows: list[dict], tol: float, key: str) -> list[dict]:
    """Groups within ``tol`` of their first (lowest) member, kept when present in >= half of the ``key``s."""
    n_keys = len({r[key] for r in rows}) or 1
    out = []
    for g in group_by_first(rows, lambda r: r["frequency_hz"], tol):
        if len({r[key] for r in g}) < max(1, (n_keys + 1) // 2):
            continue
        f = np.array([r["frequency_hz"] for r in g])
        z = np.array([r["damping_ratio"] for r in g])
        out.append({"frequency_hz": float(f.mean()), "frequency_std_hz": float(f.std()),
                    "damping_ratio": float(z.mean()), "damping_std": float(z.std()),
                    "n_poles": int(sum(r["n_poles"] for r in g))})
    return out
