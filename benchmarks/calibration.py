"""Calibration: analytic eigenvalue sensitivities vs scipy's finite-difference Jacobian, same problem.

Both calibrate the shoulder_motion model to the OMA-ARMA column of Table 5 from the default parameters. Run on a
coarse (15 mm) mesh so that the finite-difference baseline stays affordable; the ratio is what is measured.
max_rel_error: largest relative difference between the two calibrated parameter sets.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from handarm.analysis.inverse.calibration import FREE, CalibrationSettings, calibrate
from handarm.fem.materials import default_parameters
from handarm.fem.model import ArmModel
from handarm.geometry.anthropometry import subject
from handarm.io import write_json
from handarm.reference import table5_column


def run(out: str | Path = "results/bench/calibration.json", mesh_size: float = 0.015) -> dict:
    model = ArmModel.of_subject(subject("mean"), mesh_size=mesh_size)
    base, targets = default_parameters(), table5_column("oma_arma_hz")
    t0 = time.perf_counter()
    fast = calibrate(model, base, targets, CalibrationSettings(jacobian="analytic"))
    handarm_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    slow = calibrate(model, base, targets, CalibrationSettings(jacobian="fd"))
    baseline_s = time.perf_counter() - t0
    a = np.array([getattr(fast.parameters.materials[m], p) for m, p in FREE])
    b = np.array([getattr(slow.parameters.materials[m], p) for m, p in FREE])
    result = {"name": "calibration", "baseline_s": baseline_s, "handarm_s": handarm_s,
              "speedup": baseline_s / handarm_s, "max_rel_error": float(np.max(np.abs(a / b - 1))),
              "eigensolutions_handarm": fast.n_eigensolutions, "eigensolutions_baseline": slow.n_eigensolutions,
              "seconds_per_eigensolution": handarm_s / fast.n_eigensolutions, "n_dofs": int(model.basis.N),
              "baseline": "same calibration with scipy 2-point finite-difference Jacobian"}
    write_json(out, result)
    return result
