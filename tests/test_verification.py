"""Verification of the geometry -> mesh -> P2 plane-stress -> eigsh code path against beam theory.

A plane-stress cantilever strip is built with the same layout type, gmsh builder, ArmModel and modal solver as
the arm (clamped on the ``pelvis`` edge, loaded on the ``palm_contact`` edge).
"""

from __future__ import annotations

import numpy as np
import pytest

from handarm.fem.beam import euler_bernoulli_cantilever, rod_axial_cantilever, timoshenko_cantilever
from handarm.fem.materials import Material, Parameters
from handarm.fem.modal import modal_analysis
from handarm.fem.model import ArmModel
from handarm.geometry.arm import build_mesh
from handarm.geometry.layout import cantilever_layout

L, H, T = 1.0, 0.04, 0.01
E, RHO, NU = 10e9, 1000.0, 0.3


def test_timoshenko_reference_tends_to_euler_bernoulli():
    """Slender beam (L/h = 100): the reference solver gives the classical beta_n L values.

    The Timoshenko corrections (shear and rotary inertia) are ~ (beta_n r)^2 (1 + E / kappa G) / 2 with
    r = h / sqrt(12): 6e-5, 5e-4 and 1.3e-3 for the first three modes, hence the mode-wise tolerances.
    """
    A, I, length = 0.01, 0.1**4 / 12, 10.0
    f_t = timoshenko_cantilever(E, E / 2.6, 5 / 6, RHO, A, I, length)
    f_e = euler_bernoulli_cantilever(E, RHO, A, I, length)
    rel = f_t / f_e - 1
    assert np.all(rel < 0)  # shear and rotary inertia only ever soften
    np.testing.assert_array_less(-rel, [2e-4, 1e-3, 2.5e-3])


def _strip(model: ArmModel, nu: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """First ``n`` frequencies of a strip and each mode's kinetic-energy share along x (axial)."""
    params = Parameters(materials={"strip": Material(E, RHO, nu)}, name="strip")
    modes = modal_analysis(model.system(params, "shoulder_motion"), n)
    full = model.expand(modes.shapes, "shoulder_motion")
    _, M = model.matrices(params)
    xd = model.components[0]
    return modes.frequencies_hz, np.array([full[xd, k] @ (M[xd][:, xd] @ full[xd, k]) for k in range(len(modes))])


@pytest.fixture(scope="module")
def strip_modes(tmp_path_factory):
    path = build_mesh(cantilever_layout(L, H, T), tmp_path_factory.mktemp("strip") / "strip.msh",
                      mesh_size=H / 4)
    return _strip(ArmModel.from_file(path), NU, 8)


def test_strip_bending_within_1_percent_of_timoshenko(strip_modes):
    f, x_share = strip_modes
    bending = f[x_share < 0.5][:3]
    A, I = H * T, T * H**3 / 12
    G = E / (2 * (1 + NU))
    kappa = 10 * (1 + NU) / (12 + 11 * NU)  # Cowper (1966), rectangular section
    ref = timoshenko_cantilever(E, G, kappa, RHO, A, I, L)
    np.testing.assert_allclose(bending, ref, rtol=0.01)


def test_strip_axial_within_half_percent_of_rod_theory(strip_modes):
    f, x_share = strip_modes
    axial = f[x_share > 0.9][0]
    assert axial == pytest.approx(rod_axial_cantilever(E, RHO, L), rel=0.005)


def test_poisson_ratio_is_honoured_and_matches_theory(tmp_path):
    """A user-set Poisson ratio changes the shear stiffness: a stubby strip's bending frequencies follow Timoshenko
    with G = E / 2(1 + nu) and Cowper's kappa(nu) at nu = 0.45 too, and the second mode (where shear matters most)
    drops by about what the theory says (theory -0.9 %; the FE's clamped edge also restrains the Poisson
    contraction, which offsets part of it: -0.7 % measured)."""
    path = build_mesh(cantilever_layout(L / 4, H, T), tmp_path / "stubby.msh", mesh_size=H / 4)
    model = ArmModel.from_file(path)  # L/h = 6.25: shear matters, so nu shows
    f, theory = {}, {}
    for nu in (0.3, 0.45):
        freqs, x_share = _strip(model, nu, 6)
        f[nu] = freqs[x_share < 0.5][:2]
        G, kappa = E / (2 * (1 + nu)), 10 * (1 + nu) / (12 + 11 * nu)
        ref = timoshenko_cantilever(E, G, kappa, RHO, H * T, T * H**3 / 12, L / 4, n_modes=2)
        np.testing.assert_allclose(f[nu], ref, rtol=0.01)
        theory[nu] = ref
    change, expected = f[0.45][1] / f[0.3][1] - 1, theory[0.45][1] / theory[0.3][1] - 1
    assert expected < 0 and 0.5 * expected > change > 1.5 * expected
