"""Modes over repetitions and subjects: the OMA modes of many measurement files aggregated as the paper does.

One file's modes are never merged: its table is the identification itself, where two modes closer than any
grouping tolerance are two modes (the stabilisation rule already decided they are distinct). Grouping happens
only across files: repetitions of one subject (``rep_tol``), then subjects (``subject_tol``, the between-subject
scatter of Table 4's ranges).
"""

from __future__ import annotations

import numpy as np

from handarm.analysis.resonances import group_by_first
from handarm.core.errors import ParameterError

MODE_COLUMNS = ["frequency_hz", "frequency_std_hz", "damping_ratio", "damping_std", "n_poles", "order_min",
                "order_max", "mpc", "mac_mean"]
GROUP_COLUMNS = ["frequency_hz", "frequency_std_hz", "damping_ratio", "damping_std", "n_poles", "n_files"]


def aggregate_modes(rows: list[dict], *, rep_tol: float = 0.02, subject_tol: float = 0.10
                    ) -> tuple[list[dict], list[dict]]:
    """``(overall, per_subject)`` modes from the per-file mode rows (each with ``file`` and ``subject``).

    A subject's mode is a group of its files' modes within ``rep_tol`` found in at least half of that subject's
    files (mean f and zeta); the overall modes group the subjects' modes within ``subject_tol`` and keep those
    found in at least half of the subjects. With one file the overall modes are that file's modes, unmerged.
    """
    for name, tol in (("rep_tol", rep_tol), ("subject_tol", subject_tol)):
        if not 0 < tol < 1:
            raise ParameterError(name, f"must be a relative tolerance in (0, 1), got {tol!r}")
    files = {r["file"] for r in rows}
    if len(files) <= 1:
        single = [{k: r[k] for k in MODE_COLUMNS} | {"n_files": 1} for r in rows]
        return single, [r | {"subject": rows[0]["subject"]} for r in single] if rows else []
    per_subject = []
    for subj in sorted({r["subject"] for r in rows}):
        sub = [r for r in rows if r["subject"] == subj]
        per_subject += [m | {"subject": subj} for m in _group(sub, rep_tol, key="file")]
    overall = _group([r | {"file": r["subject"]} for r in per_subject], subject_tol, key="file")
    return overall, per_subject


def _group(rows: list[dict], tol: float, key: str) -> list[dict]:
    """Groups within ``tol`` of their first (lowest) member, kept when present in >= half of the ``key``s."""
    n_keys = len({r[key] for r in rows}) or 1
    out = []
    for g in group_by_first(rows, lambda r: r["frequency_hz"], tol):
        n = len({r[key] for r in g})
        if n < max(1, (n_keys + 1) // 2):
            continue
        f = np.array([r["frequency_hz"] for r in g])
        z = np.array([r["damping_ratio"] for r in g])
        out.append({"frequency_hz": float(f.mean()), "frequency_std_hz": float(f.std()),
                    "damping_ratio": float(z.mean()), "damping_std": float(z.std()),
                    "n_poles": int(sum(r["n_poles"] for r in g)), "n_files": n})
    return out
