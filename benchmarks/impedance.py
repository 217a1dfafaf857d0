"""Driving-point impedance of the ``biodynamic`` arm: the projected drives' frequency sweep by one eigensolution of
the quadratic pencil (:class:`handarm.fem.quadratic.Sweep`) vs one dense solve per frequency (the solver before).

Both evaluate the same projected drives (x_h, y_h, z_h at elbow 90 deg, the study mesh, the soft tissue's loss),
on the frequencies the pipeline's impedance step asks for: the fine grid over 10-500 Hz and the population's
members' frequencies. The projection (meshing, modes, Ritz basis) is shared and not timed. Accuracy: the largest
relative difference of the impedance over all frequencies and axes.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from handarm.analysis.fidelity.impedance import AXES, CUTOFF_FACTOR, soft_regions
from handarm.analysis.fidelity.population import max_scale_factor, member_frequencies
from handarm.core.io import write_json
from handarm.fem import quadratic
from handarm.fem.driving_point import drive_projections, driven
from handarm.fem.harmonic import default_damping
from handarm.fem.materials import resolve_parameters
from handarm.fem.model import ArmModel
from handarm.fem.plate import PlateArm
from handarm.geometry.anthropometry import resolve_subject
from handarm.geometry.arm import STUDY_MESH_SIZE

POPULATION_SD = 0.2


def run(params: str | Path = "results/calibration/parameters.toml", out: str | Path = "results/bench/impedance.json",
        n: int = 200, eta: float = 0.1, mesh_size: float = STUDY_MESH_SIZE) -> dict:
    p = resolve_parameters(params if Path(params).exists() else None)
    model = ArmModel.of_subject(resolve_subject("mean"), elbow_angle_deg=90.0, mesh_size=mesh_size, support=True)
    plate = PlateArm(model)
    fmax = 500.0 * max_scale_factor()
    kw = {"cutoff_factor": CUTOFF_FACTOR, "lossy": soft_regions(model)}
    drives = drive_projections(model, p, "shoulder_motion", fmax, **kw)
    drives |= drive_projections(plate, p, "shoulder_motion", fmax, axes=("x",), **kw)
    f = np.geomspace(10.0, 500.0, n)
    f = np.unique(np.r_[f, member_frequencies(f, POPULATION_SD)])
    soft = {"x": soft_regions(plate), "y": soft_regions(model), "z": soft_regions(model)}

    pencils = {a: drives[a].pencil(default_damping(), dict.fromkeys(soft[a], eta))[1] for a in AXES}
    w = 2 * np.pi * f

    def curves(solve) -> dict[str, np.ndarray]:
        """``Z = F / v`` per axis with ``solve(A, b, w)`` for the solved coordinates (as ``ProjectedDrive.solve``)."""
        return {a: driven(A, w, solve)[0] / (1j * w) for a, A in pencils.items()}

    t0 = time.perf_counter()
    fast = curves(lambda A, b, w: quadratic.Sweep.of(A, b).solve(w))
    handarm_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    slow = curves(quadratic.direct)
    baseline_s = time.perf_counter() - t0
    # the drive's own solve is the sweep (a check that the benchmark times what the pipeline runs)
    own = drives["z"].impedance(f, default_damping(), dict.fromkeys(soft["z"], eta))
    assert np.array_equal(own, fast["z"])
    err = max(float(np.max(np.abs(fast[a] - slow[a]) / np.abs(slow[a]))) for a in AXES)
    result = {"name": "impedance", "baseline_s": baseline_s, "handarm_s": handarm_s,
              "speedup": baseline_s / handarm_s, "max_rel_error": err, "n_frequencies": int(f.size),
              "axes": list(AXES), "basis_sizes": {a: int(pencils[a][0].shape[0]) for a in AXES},
              "mesh_size_m": mesh_size, "eta_soft": eta,
              "baseline": "one dense complex solve per frequency on the same projected drives"}
    write_json(out, result)
    return result
