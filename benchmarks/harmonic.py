"""Harmonic sweep: handarm's modal solver (timed whole, eigensolution included) vs the direct solver.

The direct solver's cost per frequency is constant (one complex sparse LU each), so it is timed on 50 of the
sweep's frequencies and scaled to the full sweep. Accuracy: the largest relative magnitude difference over those
50 frequencies and all sixteen probe signals.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from handarm.core.io import write_json
from handarm.fem.harmonic import default_damping, direct_frf, frequency_grid, modal_basis, modal_frf
from handarm.fem.materials import default_parameters
from handarm.fem.modal import modes_up_to
from handarm.fem.model import ArmModel


def run(mesh: str | Path = "results/mesh/arm.msh", out: str | Path = "results/bench/harmonic.json",
        condition: str = "shoulder_motion", n: int = 1000, n_direct: int = 50) -> dict:
    model = ArmModel.from_file(mesh)
    system = model.system(default_parameters(), condition, damping=default_damping())
    f = frequency_grid(1.0, 500.0, n)

    t0 = time.perf_counter()
    modes = modes_up_to(system, 1.2 * 500.0)
    frf_m = modal_frf(modal_basis(system, "palm_z", modes=modes, fmax=500.0, cutoff_factor=1.2), f)
    handarm_s = time.perf_counter() - t0

    sub = f[np.linspace(0, n - 1, n_direct).astype(int)]
    t0 = time.perf_counter()
    frf_d = direct_frf(system, sub, "palm_z")
    direct_per_freq = (time.perf_counter() - t0) / n_direct
    baseline_s = direct_per_freq * n

    idx = np.linspace(0, n - 1, n_direct).astype(int)
    err = float(np.max(np.abs(np.abs(frf_m.H[idx]) / np.abs(frf_d.H) - 1)))
    result = {"name": "harmonic", "baseline_s": baseline_s, "handarm_s": handarm_s,
              "speedup": baseline_s / handarm_s, "max_rel_error": err, "condition": condition,
              "n_frequencies": n, "n_direct_timed": n_direct, "n_dofs": int(system.n), "n_modes": len(modes),
              "baseline": "direct complex SuperLU solve per frequency, scaled from the timed subset"}
    write_json(out, result)
    return result
