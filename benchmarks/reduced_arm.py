"""The reduced arm's projection: every region's unit K and M onto the Ritz basis, ``Q^T K_r Q``, on the rows a
region touches (handarm) vs the dense product over all of the arm's DOFs (baseline), for the closed loop's
structure (the 12 mm mesh with the support, every region's matrices). max_rel_error: the largest difference
of the projected matrices relative to the largest entry."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from handarm.core.io import write_json
from handarm.fem.harmonic import default_damping
from handarm.fem.materials import default_parameters
from handarm.fem.model import ArmModel
from handarm.fem.reduced import ReducedArm
from handarm.fem.reduced_basis import BasisData, project_region
from handarm.geometry.anthropometry import resolve_subject
from handarm.geometry.arm import STUDY_MESH_SIZE


def run(out: str | Path = "results/bench/reduced_arm.json", repeat: int = 3) -> dict:
    p = default_parameters()
    model = ArmModel.of_subject(resolve_subject("mean"), mesh_size=STUDY_MESH_SIZE, support=True)
    data = BasisData(model, p, "shoulder_motion", f_basis=1000.0, grip="free_y")
    arm = ReducedArm(data, default_damping(), regions=("elbow_joint", "trunk"))
    Q = np.zeros((model.basis.N, arm.Q.shape[1]))
    Q[data.free] = arm.Q
    mats = data.region_K + data.region_M
    t0 = time.perf_counter()
    for _ in range(repeat):
        fast = [project_region(A, Q, Q) for A in mats]
    handarm_s = (time.perf_counter() - t0) / repeat
    t0 = time.perf_counter()
    for _ in range(repeat):
        slow = [Q.T @ (A @ Q) for A in mats]
    baseline_s = (time.perf_counter() - t0) / repeat
    err = max(float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)) for a, b in zip(fast, slow))
    result = {"name": "reduced_arm", "baseline_s": baseline_s, "handarm_s": handarm_s,
              "speedup": baseline_s / handarm_s, "max_rel_error": err, "n_dofs": int(model.basis.N),
              "n_basis": int(Q.shape[1]), "n_matrices": len(mats),
              "baseline": "dense Q^T (A Q) over every DOF, per region matrix"}
    write_json(out, result)
    return result
