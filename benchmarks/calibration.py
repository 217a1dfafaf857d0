"""Calibration: every evaluation on a Ritz basis (confirmed by a full solve at the optimum) vs a full FE
eigensolution per evaluation, same problem and analytic sensitivities in both.

Both calibrate the shoulder_motion model to the OMA-ARMA column of Table 5 from the Table 2 parameters, on the
pipeline's mesh (``results/mesh/arm.msh``, 6 mm) when it exists, otherwise on a 15 mm mesh of the mean subject.
max_rel_error: largest relative difference between the two calibrations' optimum frequencies. The region
matrices are assembled before either is timed (the model caches them, so whichever ran first would pay for both).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from handarm.analysis.inverse.calibration import FREE, CalibrationSettings, calibrate
from handarm.core.io import write_json
from handarm.core.reference import table5_column
from handarm.fem.materials import default_parameters
from handarm.fem.model import ArmModel
from handarm.geometry.anthropometry import subject


def run(out: str | Path = "results/bench/calibration.json", mesh: str | Path = "results/mesh/arm.msh") -> dict:
    model = (ArmModel.from_file(mesh) if Path(mesh).exists()
             else ArmModel.of_subject(subject("mean"), mesh_size=0.015))
    base, targets = default_parameters(), table5_column("oma_arma_hz")
    model.system(base, "shoulder_motion")  # assemble the region matrices once, outside both timings
    t0 = time.perf_counter()
    fast = calibrate(model, base, targets, CalibrationSettings(solver="reduced"))
    handarm_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    slow = calibrate(model, base, targets, CalibrationSettings(solver="full"))
    baseline_s = time.perf_counter() - t0
    a = np.array([getattr(fast.parameters.materials[m], p) for m, p in FREE])
    b = np.array([getattr(slow.parameters.materials[m], p) for m, p in FREE])
    result = {"name": "calibration", "baseline_s": baseline_s, "handarm_s": handarm_s,
              "speedup": baseline_s / handarm_s,
              "max_rel_error": float(np.max(np.abs(fast.frequencies_after / slow.frequencies_after - 1))),
              "max_rel_parameter_difference": float(np.max(np.abs(a / b - 1))),
              "full_eigensolutions_handarm": fast.n_eigensolutions, "reduced_evaluations_handarm": fast.n_reduced,
              "reduced_vs_full_at_optimum": fast.reduced_vs_full,
              "eigensolutions_baseline": slow.n_eigensolutions, "n_dofs": int(model.basis.N),
              "baseline": "same calibration with a full FE eigensolution per evaluation (solver='full')"}
    write_json(out, result)
    return result
