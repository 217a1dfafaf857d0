"""Modes over repetitions and subjects: the OMA modes of many measurement files aggregated as the paper does."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from handarm.analysis.resonances import group_by_first
from handarm.io import write_csv

MODE_COLUMNS = ["frequency_hz", "frequency_std_hz", "damping_ratio", "damping_std", "n_poles"]


def aggregate_modes(out_dir: str | Path, *, rep_tol: float = 0.02, subject_tol: float = 0.10) -> list[dict]:
    """Per subject, then over subjects, as the paper does (from ``modes_per_measurement.csv`` in ``out_dir``).

    A subject's mode is a group of its measurements' modes within ``rep_tol`` found in at least half of that
    subject's files (mean f and zeta); the overall modes group the subjects' modes within ``subject_tol`` (the
    subject-to-subject scatter of Table 4's ranges) and keep those found in at least half of the subjects:
    ``modes.csv`` (mean, std over subjects, n_poles summed) and ``modes_per_subject.csv``.
    """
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
