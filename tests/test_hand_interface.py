"""The hand-handle interface (skin mass, palm tissue spring and dashpot in series with the arm, the fingers' own
path) against closed-form 1-2 DOF systems, its power split, passivity, and the tissue's hysteretic loss per region
against a direct complex solve."""

from __future__ import annotations

import numpy as np
import pytest

from handarm.core.errors import ParameterError
from handarm.fem.driving_point import DrivingPoint
from handarm.fem.hand_interface import RANGES, HandInterface, with_interface

W = 2 * np.pi * np.geomspace(5, 800, 60)


def two_dof(w, m_s, k, c, M):
    """The handle moves the skin mass ``m_s``; the palm's mass ``M`` hangs on the tissue (k, c): solved from the
    equations of motion, ``M x'' = -k (x - U) - c (x' - U')``, force ``m_s U'' + k (U - x) + c (U' - x')``."""
    kc = k + 1j * w * c
    x = kc / (kc - w**2 * M)  # per unit U
    force = -(w**2) * m_s + kc * (1 - x)
    return force / (1j * w)


def test_the_interface_on_a_rigid_arm_is_the_two_dof_system():
    iface = HandInterface(skin_mass=0.012, stiffness=4.4e4, damping=87.0)
    M = 0.9
    Z, ratio = iface.impedance(W, 1j * W * M)
    np.testing.assert_allclose(Z, two_dof(W, 0.012, 4.4e4, 87.0, M), rtol=1e-12)
    # the palm's motion per handle motion is the mass's transmissibility on the tissue
    kc = 4.4e4 + 1j * W * 87.0
    np.testing.assert_allclose(ratio, kc / (kc - W**2 * M), rtol=1e-12)
    # its resonance: the arm's mass on the tissue spring, sqrt(k / M)
    f_res = W[np.argmax(np.abs(ratio))] / (2 * np.pi)
    assert f_res == pytest.approx(np.sqrt(4.4e4 / M) / (2 * np.pi), rel=0.1)


def test_the_fingers_path_is_a_mass_on_its_own_tissue():
    iface = HandInterface(skin_mass=0.0, stiffness=5e4, damping=100.0, finger_mass=0.03, finger_stiffness=2e4,
                          finger_damping=30.0)
    Z, _ = iface.impedance(W, np.zeros_like(W, complex) + 1e-30)  # no arm: the palm path carries nothing
    np.testing.assert_allclose(Z, two_dof(W, 0.0, 2e4, 30.0, 0.03), rtol=1e-9)
    assert np.all(HandInterface().fingers(W) == 0)  # no finger mass: no path


def test_limits_the_stiff_and_the_soft_tissue():
    """A very stiff tissue bonds the palm (Z -> skin + arm); the skin alone is left when the arm is rigid-wall."""
    arm = 1j * W * 0.5 + 30.0
    stiff = HandInterface(skin_mass=0.0, stiffness=RANGES["stiffness"][1], damping=RANGES["damping"][1])
    Z, ratio = stiff.impedance(W[:5], arm[:5])  # low frequencies: the tissue far stiffer than the arm
    np.testing.assert_allclose(Z, arm[:5], rtol=0.05)
    assert np.all(np.abs(ratio[:5] - 1) < 0.05)


def test_power_through_the_interface_sums_to_the_input_and_every_share_is_non_negative():
    f = W / (2 * np.pi)
    M, c_a = 0.4, 25.0
    z_arm = 1j * W * M + c_a
    dp = DrivingPoint(f, "z", z_arm * 1j * W, {"arm": c_a / W**2}, {"arm": np.zeros_like(f)})
    assert np.allclose(sum(dp.power.values()), dp.input_power)
    iface = HandInterface(skin_mass=0.015, stiffness=3e4, damping=60.0, finger_mass=0.02, finger_stiffness=1e4,
                          finger_damping=20.0)
    out = with_interface(dp, iface)
    total = sum(out.power.values())
    np.testing.assert_allclose(total, out.input_power, rtol=1e-10)
    assert all(np.all(p >= 0) for p in out.power.values())
    # above the arm's resonance on the tissue the arm barely moves: the tissue takes the power, the arm's shrinks
    assert out.power["interface:palm_tissue"][-1] > 10 * out.power["arm"][-1]
    np.testing.assert_allclose(out.power["arm"][-1] / dp.power["arm"][-1],
                               np.abs(iface.impedance(W[-1:], z_arm[-1:])[1]) ** 2, rtol=1e-10)


def test_every_interface_in_its_ranges_is_passive():
    rng = np.random.default_rng(3)
    for _ in range(50):
        kw = {k: float(rng.uniform(lo, hi) if k.endswith("mass") else np.exp(rng.uniform(np.log(lo), np.log(hi))))
              for k, (lo, hi) in RANGES.items()}
        iface = HandInterface(**kw)
        arm = 1j * W * rng.uniform(0.05, 2.0) + rng.uniform(0, 300) + rng.uniform(1e3, 1e5) / (1j * W)
        Z, _ = iface.impedance(W, arm)
        assert np.all(Z.real >= 0) and np.all(np.abs(np.degrees(np.angle(Z))) <= 90 + 1e-9)


@pytest.mark.parametrize("field,value", [("stiffness", 0.0), ("damping", 1e4), ("skin_mass", -0.01),
                                         ("finger_mass", float("nan"))])
def test_bad_interface_values_are_refused_by_name(field, value):
    with pytest.raises(ParameterError, match=field):
        HandInterface(**{field: value})


def test_hysteretic_loss_per_region_modal_matches_direct_and_power_sums(arm_model, params):
    """A complex modulus ``E (1 + i eta_r)`` on the soft tissue only: the modal solver (its basis augmented with
    the loss's first-order corrections) equals a direct complex solve, a region without a loss factor or Rayleigh
    damping dissipates nothing, and the power identity holds."""
    from handarm.fem.driving_point import drive_projections, driving_point
    from handarm.fem.system import Rayleigh

    f = np.array([10.0, 40.0, 125.0, 400.0])
    eta = {"forearm_muscle": 0.3, "upper_arm_muscle": 0.3, "wrist_joint": 0.3}
    none = Rayleigh(0.0, 0.0)
    bare = driving_point(arm_model, params, "shoulder_motion", f, solver="direct", damping=none, eta=eta)
    assert bare.power["forearm_muscle"].min() > 0 and np.all(bare.power["forearm_cortical"] == 0)
    direct = driving_point(arm_model, params, "shoulder_motion", f, solver="direct", eta=eta)
    modal = driving_point(arm_model, params, "shoulder_motion", f, eta=eta, cutoff_factor=3.0)
    np.testing.assert_allclose(modal.impedance, direct.impedance, rtol=5e-3)
    for dp in (bare, direct, modal):
        np.testing.assert_allclose(sum(dp.power.values()), dp.input_power, rtol=1e-6)
    # the projection reused under another loss: the same as solving again
    pd = drive_projections(arm_model, params, "shoulder_motion", 400.0, axes=("z",), lossy=tuple(eta),
                           cutoff_factor=3.0)["z"]
    np.testing.assert_allclose(pd.impedance(f, None, eta), modal.impedance, rtol=1e-4)  # the same span, rounded
    double = {r: 2 * v for r, v in eta.items()}
    np.testing.assert_allclose(pd.impedance(f, None, double), driving_point(
        arm_model, params, "shoulder_motion", f, solver="direct", eta=double).impedance, rtol=1e-2)  # 0.6: top
    with pytest.raises(ParameterError, match="eta"):
        driving_point(arm_model, params, "shoulder_motion", f, eta={"forearm_muscle": -0.1})
