"""The out-of-plane arm (:mod:`handarm.fem.plate`): Reissner-Mindlin plate bending of the plane-stress slab,
checked against Timoshenko beam theory, against the in-plane model's mass, and its enforced-motion
transmissibility against a direct frequency-domain solve."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla


def _strip_frequencies(nu: float, t: float, n_modes: int = 8) -> np.ndarray:
    from skfem import MeshTri, asm, condense

    from handarm.fem.plate import bending_form, inertia_form, plate_basis

    L, b, E, rho = 0.3, 0.03, 1e7, 1000.0
    mesh = MeshTri.init_tensor(np.linspace(0, L, 31), np.linspace(0, b, 4))
    basis = plate_basis(mesh)
    K, M = E * asm(bending_form(nu, t), basis), rho * asm(inertia_form(t), basis)
    K, M, *_ = condense(K, M, D=basis.get_dofs(lambda x: x[0] < 1e-12).flatten())
    lam = spla.eigsh(K, n_modes, M, sigma=0.0, which="LM")[0]
    return np.sort(np.sqrt(lam)) / (2 * np.pi)


def test_a_clamped_strip_bends_out_of_plane_as_a_timoshenko_beam():
    """A strip 30 x 3 cm, 6 cm thick (an arm segment's proportions), nu = 0: the plate's bending modes are the
    Timoshenko cantilever's with A = b t, I = b t^3 / 12 and Reissner's 5/6; far from Euler-Bernoulli's, so shear
    and rotary inertia are in, and no shear locking."""
    from handarm.fem.beam import euler_bernoulli_cantilever, timoshenko_cantilever
    from handarm.fem.plate import SHEAR_CORRECTION

    L, b, t, E, rho = 0.3, 0.03, 0.06, 1e7, 1000.0
    f = _strip_frequencies(0.0, t)
    ref = timoshenko_cantilever(E, E / 2, SHEAR_CORRECTION, rho, b * t, b * t**3 / 12, L)
    bending = [f[np.argmin(np.abs(f - r))] for r in ref]
    assert np.allclose(bending, ref, rtol=1e-4)  # 1e-7 measured
    eb = euler_bernoulli_cantilever(E, rho, b * t, b * t**3 / 12, L)
    assert eb[1] / ref[1] > 1.1  # the thick strip is far from the thin-beam limit
    # the strip's other modes twist it (about its long axis): frequencies no beam bending mode has
    assert len(set(np.round(f, 3)) - set(np.round(bending, 3))) >= 3


@pytest.fixture(scope="module")
def plate(arm_model):
    from handarm.fem.plate import PlateArm

    return PlateArm(arm_model)


def test_the_plate_carries_the_in_plane_arm_mass_and_its_modes_ascend(plate, arm_model, params):
    units = plate.unit_matrices(params)
    _, rho = arm_model.weights(params)
    w = np.zeros(plate.basis.N)
    w[plate.basis.nodal_dofs[0]] = 1.0
    w[plate.basis.facet_dofs[0]] = 1.0
    K, M = arm_model.matrices(params)
    x = np.zeros(arm_model.basis.N)
    x[arm_model.components[0]] = 1.0
    plate_mass = sum(r * (w @ (units.M_region(i) @ w)) for i, r in enumerate(rho))
    assert plate_mass == pytest.approx(x @ (M @ x), rel=1e-10)  # the same slab, moved along x_h
    # a rigid translation along x_h strains nothing
    Kp = units.combine(*arm_model.weights(params))[0]
    assert abs(w @ (Kp @ w)) < 1e-12 * abs(Kp).sum()
    pm = plate.modes(params, "fixed_shoulder", 8)
    assert np.all(np.diff(pm.frequencies_hz) > 0) and np.all(pm.modes.residuals < 1e-6)
    assert "trunk" not in pm.segments  # the clamped trunk has no modes of its own
    assert {"x_h bending", "torsion"} <= set(pm.kinds)


@pytest.mark.parametrize("condition", ["fixed_shoulder", "shoulder_motion"])
def test_the_out_of_plane_transmissibility_is_the_direct_solve(plate, params, condition):
    """The modal transmissibility (modes to 750 Hz and static correction) against the enforced-motion problem
    solved directly at each frequency with the Rayleigh damping matrix on the relative motion (absolute motion
    ``psi z + y``, as in plane: :mod:`handarm.fem.base_excitation`)."""
    from handarm.fem.base_excitation import PalmPartition, enforced_motion
    from handarm.fem.harmonic import default_damping
    from handarm.geometry.sensors import LOCATION_PROBES

    d = default_damping()
    f = np.array([8.0, 25.0, 60.0, 140.0, 320.0])
    T = plate.transmissibility(params, condition, f, d)
    K, M = plate.unit_matrices(params).combine(*plate.model.weights(params))
    grip = plate.grip_dofs()
    free = np.setdiff1d(np.arange(plate.basis.N), plate.clamped_dofs(condition))
    em = enforced_motion(K, M, PalmPartition(grip, np.ones(grip.size), free))
    index = -np.ones(plate.basis.N, int)
    index[free] = np.arange(free.size)
    for i, fi in enumerate(f):
        w = 2 * np.pi * fi
        Z = em.KFF * (1 + 1j * w * d.beta) + em.MFF * (1j * w * d.alpha - w**2)
        y = spla.spsolve(sp.csc_matrix(Z), -em.L.astype(complex))  # per unit handle acceleration
        for loc, probe in LOCATION_PROBES.items():
            j = index[plate.sensor_dofs[probe]]
            direct = em.psi[j] - w**2 * y[j]
            assert abs(T[loc][i] - direct) < 2e-3 * max(1.0, abs(direct))


def test_the_out_of_plane_hypothesis_adds_resonances_at_their_location_only():
    from handarm.analysis.out_of_plane import by_location, with_out_of_plane

    oop = {"wrist": [{"frequency_hz": 50.0, "label": "x"}], "elbow": [{"frequency_hz": 20.0, "label": "y"}]}
    rows = {"wrist.z": [10.0], "wrist.y": [11.0], "elbow.z": [], "shoulder.z": [5.0]}
    assert with_out_of_plane(rows, oop) == {"wrist.z": [10.0, 50.0], "wrist.y": [11.0], "elbow.z": [20.0],
                                            "shoulder.z": [5.0]}
    assert with_out_of_plane(rows, oop, ("z", "y"))["wrist.y"] == [11.0, 50.0]
    assert by_location({"wrist.z": [1], "wrist.y": [2], "elbow.y": [3]}) == {"wrist": [1, 2], "elbow": [3]}
