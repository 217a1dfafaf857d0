"""Harmonic analysis: analytic 2-DOF system, Rayleigh fits, peak extraction, Wh, modal vs direct on the arm."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from handarm.analysis.resonances import find_resonances, match_frequencies
from handarm.analysis.weighting import wh
from handarm.core.errors import ParameterError
from handarm.core.reference import iso8041_wh, table5_column
from handarm.fem.harmonic import (
    default_damping,
    direct_frf,
    direct_frfs,
    frequency_grid,
    harmonic_response,
    modal_basis,
    modal_frf,
    rayleigh_fit,
    rayleigh_from_pairs,
)
from handarm.fem.system import LinearSystem, Rayleigh


def two_dof(zeta_pairs=((5.0, 0.01), (20.0, 0.01))):
    """m1 = m2 = 1 kg, k1 = k2 = k: chain grounded at DOF 1, force and output at DOF 2."""
    k = 4000.0
    K = sp.csc_matrix(np.array([[2 * k, -k], [-k, k]]))
    M = sp.csc_matrix(np.eye(2))
    lam = np.array([(3 - np.sqrt(5)) / 2, (3 + np.sqrt(5)) / 2]) * k  # eigenvalues of [[2,-1],[-1,1]] k
    f_n = np.sqrt(lam) / (2 * np.pi)
    (fa, za), (fb, zb) = zeta_pairs
    damping = rayleigh_from_pairs(f_n[0], za, f_n[1], zb)
    sys = LinearSystem(M=M, K=K, inputs={"f": np.array([0.0, 1.0])},
                       outputs={"x1": np.array([1.0, 0.0]), "x2": np.array([0.0, 1.0])}, damping=damping)
    return sys, f_n


@pytest.mark.parametrize("solver", ["direct", "modal"])
def test_two_dof_resonances_and_half_power_damping(solver):
    system, f_n = two_dof()
    f = frequency_grid(1.0, 40.0, 4000)
    kw = {"n_modes": 2, "n_krylov": 1} if solver == "modal" else {}
    frf = harmonic_response(system, f, "f", ["x1"], solver=solver, **kw)
    res = find_resonances(f, frf.column("x1"))
    assert len(res) == 2
    np.testing.assert_allclose([r.frequency_hz for r in res], f_n, rtol=0.005)
    # Light damping: the half-power bandwidth gives the modal damping ratio.
    np.testing.assert_allclose([r.damping_ratio for r in res], [0.01, 0.01], rtol=0.005)


def test_two_dof_modal_equals_direct():
    system, _ = two_dof(((5.0, 0.1), (20.0, 0.05)))
    f = frequency_grid(1, 100, 300)
    a = direct_frf(system, f, "f")
    b = modal_frf(modal_basis(system, "f", n_modes=1, n_krylov=1), f)  # 1 mode + static augmentation = exact
    np.testing.assert_allclose(b.H, a.H, rtol=1e-9)


def test_rayleigh_two_pairs_exact_and_lsq():
    r = rayleigh_from_pairs(10.0, 0.1, 200.0, 0.05)
    np.testing.assert_allclose(r.zeta([10.0, 200.0]), [0.1, 0.05], rtol=1e-12)
    truth = Rayleigh(8.0, 2e-4)
    f = np.geomspace(5, 400, 12)
    fit = rayleigh_fit(f, truth.zeta(f))
    assert fit.alpha == pytest.approx(8.0, rel=1e-8) and fit.beta == pytest.approx(2e-4, rel=1e-8)
    noisy = truth.zeta(f) * (1 + 0.05 * np.random.default_rng(0).standard_normal(f.size))
    fit = rayleigh_fit(f, noisy)
    assert fit.alpha == pytest.approx(8.0, rel=0.15) and fit.beta == pytest.approx(2e-4, rel=0.15)


def test_damping_bad_input():
    with pytest.raises(ParameterError, match="damping_ratio"):
        rayleigh_from_pairs(10.0, -0.1, 100.0, 0.05)
    with pytest.raises(ParameterError, match="frequency_hz"):
        rayleigh_fit([10.0, -5.0], [0.1, 0.1])
    with pytest.raises(ParameterError, match="alpha"):
        Rayleigh(-1.0, 0.0)
    with pytest.raises(ParameterError, match="band"):
        frequency_grid(500.0, 100.0)


def test_unknown_probe(arm_model, params):
    system = arm_model.system(params, "fixed_shoulder", damping=default_damping())
    with pytest.raises(ParameterError, match="Knee_b"):
        direct_frf(system, [10.0], "palm_z", ["Knee_b.z"])
    with pytest.raises(ParameterError, match="inputs"):
        direct_frfs(system, [10.0], ())


def test_peaks_in_synthetic_frf_and_none_in_flat():
    f = np.geomspace(1, 500, 2000)
    w = 2 * np.pi * f
    H = sum(1 / ((2 * np.pi * fn) ** 2 - w**2 + 2j * z * 2 * np.pi * fn * w) for fn, z in ((12, 0.1), (150, 0.05)))
    res = find_resonances(f, H)
    # Receptance peaks sit at f_n sqrt(1 - 2 zeta^2) (the second is shifted ~0.5 % by the first mode).
    np.testing.assert_allclose([r.frequency_hz for r in res], [12 * np.sqrt(0.98), 150 * np.sqrt(0.995)],
                               rtol=0.01)
    assert find_resonances(f, np.ones_like(f)) == []
    assert find_resonances(f, 1 / w**2) == []
    with pytest.raises(ParameterError, match="NaN"):
        find_resonances(f, np.where(f > 100, np.nan, 1.0))


def test_wh_exact_values():
    assert abs(wh(500 / (2 * np.pi))) == pytest.approx(0.2020, abs=5e-5)
    f, factor, phase = iso8041_wh()
    np.testing.assert_allclose(np.abs(wh(f)), factor, rtol=1e-3)
    np.testing.assert_allclose(np.angle(wh(f), deg=True), phase, atol=0.1)


def test_matching_scores_the_papers_fe_columns():
    """By the one-to-one 5 % metric the paper's FE matches 7 (shoulder motion) and 4 (fixed) of 21."""
    meas = table5_column("measured_transmissibility_hz")
    motion = table5_column("paper_fe_shoulder_motion_hz")
    fixed = table5_column("paper_fe_fixed_shoulder_hz")
    assert match_frequencies(motion, meas).matched == 7
    assert match_frequencies(fixed, meas).matched == 4
    m = match_frequencies([100.0, 101.0], [100.5])  # one-to-one: only one of two close values matches
    assert m.matched == 1 and len(m.model_unmatched) == 1


@pytest.mark.parametrize("condition", ["fixed_shoulder", "shoulder_motion"])
def test_arm_modal_within_half_percent_of_direct(arm_model, params, condition):
    """All sixteen probe signals, both force axes, across 1-500 Hz (10 frequencies for the direct solver)."""
    system = arm_model.system(params, condition, damping=default_damping())
    f = frequency_grid(1.0, 500.0, 10)
    refs = direct_frfs(system, f, ("palm_z", "palm_y"))  # one factorisation per frequency for both forces
    np.testing.assert_allclose(refs["palm_y"].H[-1:], direct_frf(system, f[-1:], "palm_y").H, rtol=1e-10)
    modes = None
    for axis in ("z", "y"):  # harmonic_response's modal solver, its modes computed once for both forces
        ref = refs[f"palm_{axis}"]
        basis = modal_basis(system, f"palm_{axis}", fmax=float(f.max()), cutoff_factor=1.2, modes=modes)
        modes, mod = basis.modes, modal_frf(basis, f)
        assert len(ref.outputs) == 16
        assert np.max(np.abs(np.abs(mod.H) / np.abs(ref.H) - 1)) < 0.005


def _half_power_zetas(system, f) -> list[float]:
    """The half-power damping ratios of the 2-DOF chain's two peaks at x1 (modal solver)."""
    frf = harmonic_response(system, f, "f", ["x1"], solver="modal", n_modes=2, n_krylov=1)
    res = find_resonances(f, frf.column("x1"))
    assert len(res) == 2
    return [x.damping_ratio for x in res]


def test_a_damping_floor_holds_the_slow_modes_ratio_and_refuses_a_matrix():
    """Below its floor frequency the modal damping ratio is constant instead of Rayleigh's growing alpha / (2 w)
    (Hall 2006): the 2-DOF chain's first mode, below the floor, shows the floor's half-power damping, the second
    keeps Rayleigh's; a direct solve, which needs a damping matrix, refuses it by name."""
    from handarm.fem.system import FlooredRayleigh

    system, f_n = two_dof()
    r = Rayleigh(alpha=8.0)  # mass-proportional only: zeta 0.10 and 0.039 at the two modes
    system = system.with_damping(r)
    floored = FlooredRayleigh(r.alpha, r.beta, floor_hz=float(np.mean(f_n)), floor_zeta=0.02)
    np.testing.assert_allclose(floored.zeta(f_n), [0.02, r.zeta(f_n[1])], rtol=1e-12)
    f = frequency_grid(1.0, 40.0, 4000)
    zetas = [_half_power_zetas(system.with_damping(d), f) for d in (r, floored)]
    # half-power estimates: the first mode has the floor's ratio, the second the same as without the floor
    assert zetas[1][0] == pytest.approx(0.02, rel=0.03) and zetas[0][0] > 4 * zetas[1][0]
    assert zetas[1][1] == pytest.approx(zetas[0][1], rel=0.02)
    with pytest.raises(ParameterError, match="damping"):
        direct_frf(system.with_damping(floored), f[:3], "f")
    with pytest.raises(ParameterError, match="floor_zeta"):
        FlooredRayleigh(1.0, 1e-4, floor_hz=10.0, floor_zeta=1.5)


def test_a_damping_cap_lightens_the_fast_modes_and_keeps_the_floor():
    """Above its cap frequency the modal damping ratio is at most the cap instead of Rayleigh's growing
    beta w / 2 (Rayleigh's textbook caveat): the 2-DOF chain's second mode, above the cap, shows the cap's
    half-power damping, the first keeps Rayleigh's; the candidates of the closed loop that set the floor and the
    cap each keep the other, and bad caps are refused by name."""
    from handarm.analysis.fidelity import candidates as lc
    from handarm.fem.harmonic import damping_floor_and_cap, floored_damping
    from handarm.fem.reduced import Modification
    from handarm.fem.system import FlooredRayleigh

    system, f_n = two_dof()
    r = Rayleigh(beta=2 * 0.08 / (2 * np.pi * f_n[1]))  # stiffness-proportional only: zeta 0.08 at the second mode
    capped = FlooredRayleigh(r.alpha, r.beta, cap_hz=float(np.mean(f_n)), cap_zeta=0.02)
    np.testing.assert_allclose(capped.zeta(f_n), [r.zeta(f_n[0]), 0.02], rtol=1e-12)
    f = frequency_grid(1.0, 40.0, 4000)
    zetas = [_half_power_zetas(system.with_damping(d), f) for d in (r, capped)]
    assert zetas[1][1] == pytest.approx(0.02, rel=0.03) and zetas[0][1] > 3 * zetas[1][1]
    assert zetas[1][0] == pytest.approx(zetas[0][0], rel=0.02)
    with pytest.raises(ParameterError, match="damping"):
        direct_frf(system.with_damping(capped), f[:3], "f")
    for bad in ({"cap_zeta": 1.2}, {"cap_zeta": 0.0}, {"cap_hz": 5.0, "floor_hz": 10.0}):
        with pytest.raises(ParameterError, match=next(iter(bad))):
            FlooredRayleigh(1.0, 1e-4, **{"cap_hz": 100.0, "cap_zeta": 0.05, **bad})
    # the project's pairs: floor below 12 Hz, cap above 250 Hz, Rayleigh between
    d = floored_damping(0.15, 0.03)
    assert d.zeta(5.0) == 0.15 and d.zeta(400.0) == 0.03 and d.zeta(100.0) == default_damping().zeta(100.0)
    assert damping_floor_and_cap(d) == (0.15, 0.03) and damping_floor_and_cap(default_damping()) == (None, None)
    floor = lc.Candidate("low_frequency_damping", "", *lc.DAMPING_FLOOR, "", kind="damping")
    cap = lc.Candidate("high_frequency_damping", "", *lc.DAMPING_CAP, "", kind="damping_cap")
    both = cap.apply(floor.apply(Modification(), 0.2), 0.03)
    assert damping_floor_and_cap(both.damping) == (0.2, 0.03)
    again = floor.apply(both, 0.1)
    assert damping_floor_and_cap(again.damping) == (0.1, 0.03)
