"""Modal analysis: the shift-invert eigensolution with a sparse Cholesky factor (CHOLMOD via cholespy) vs SuperLU.

Both compute the first 20 modes of both conditions on the pipeline's mesh (``results/mesh/arm.msh``, or a 6 mm
mesh of the mean subject when it is missing) with the Table 2 parameters; the same ``eigsh`` call, only the
factorisation of ``K - sigma M`` differs. max_rel_error: largest relative frequency difference.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from handarm.core.io import write_json
from handarm.fem import modal
from handarm.fem.conditions import CONDITIONS
from handarm.fem.materials import default_parameters
from handarm.fem.model import ArmModel
from handarm.geometry.anthropometry import subject
from handarm.geometry.arm import MESH_SIZE


def _solve(systems, method: str) -> tuple[float, list[np.ndarray]]:
    previous, modal.FACTORISATION = modal.FACTORISATION, method
    try:
        t0 = time.perf_counter()
        f = [modal.modal_analysis(s, 20).frequencies_hz for s in systems]
        return time.perf_counter() - t0, f
    finally:
        modal.FACTORISATION = previous


def run(out: str | Path = "results/bench/modal.json", mesh: str | Path = "results/mesh/arm.msh") -> dict:
    model = (ArmModel.from_file(mesh) if Path(mesh).exists()
             else ArmModel.of_subject(subject("mean"), mesh_size=MESH_SIZE))
    p = default_parameters()
    systems = [model.system(p, c) for c in CONDITIONS]
    baseline_s, f_lu = _solve(systems, "superlu")
    handarm_s, f_ch = _solve(systems, "cholesky")
    result = {"name": "modal", "baseline_s": baseline_s, "handarm_s": handarm_s, "speedup": baseline_s / handarm_s,
              "max_rel_error": float(max(np.max(np.abs(a / b - 1)) for a, b in zip(f_ch, f_lu))),
              "n_dofs": int(model.basis.N), "modes": 20, "conditions": list(CONDITIONS),
              "baseline": "the same eigsh shift-invert with a SuperLU factorisation"}
    write_json(out, result)
    return result
