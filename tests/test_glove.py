"""Glove-hand-arm lumped model: physics checks, solvers, identification recovery, glove effect, bad input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from handarm.analysis.inverse.glove_fit import Targets, fit, iso10819_ratios, load_targets_csv, synthetic_targets
from handarm.core.errors import DataFileError, ParameterError
from handarm.fem.glove_arm import H_E, H_S, H_UA, IDENTIFIED, paper_parameters, topology, values
from handarm.fem.glove_arm import OUTPUT_LOCATIONS as LOCATIONS
from handarm.fem.lumped import transmissibility_direct, transmissibility_modal

F = np.geomspace(2.5, 500, 400)


def test_mass_matrix_positive_definite():
    M, K, C, _, _ = topology().assemble(values())
    assert np.linalg.eigvalsh(M[0]).min() > 0
    assert np.allclose(K[0], K[0].T) and np.allclose(C[0], C[0].T)
    assert np.linalg.eigvalsh(K[0]).min() > 0  # grounded: no rigid-body mode


def test_modal_synthesis_equals_direct_solve():
    for glove in ("air1", "bare"):
        v = values(glove=glove)
        np.testing.assert_allclose(transmissibility_modal(topology(), v, F), transmissibility_direct(topology(), v, F),
                                   rtol=1e-8)


def test_without_ground_low_frequency_is_rigid_rotation_about_pelvis():
    """Ground springs removed (Ka, Kb = 0): the zero-energy motion is a rigid rotation about the pelvic pivot
    (the trunk's only DOF is that rotation), so T -> h_i / h_handle: 1 along the horizontal forearm and hand,
    h_s / h_e at the shoulder point. (Pure translation is not admissible for a trunk pinned at the pelvis.)"""
    v = values()
    v["Ka"] = v["Kb"] = v["Ca"] = v["Cb"] = np.asarray(0.0)
    T = np.abs(transmissibility_modal(topology(), v, [1e-3]))[0, 0]
    expected = {loc: 1.0 for loc in LOCATIONS} | {"shoulder": H_S / H_E}
    np.testing.assert_allclose(T, [expected[loc] for loc in LOCATIONS], rtol=1e-4)
    assert H_UA < H_S


def test_grounded_low_frequency_equals_static_solution():
    M, K, C, fk, fc = topology().assemble(values())
    _, S, off = topology().output_matrix()
    static = S @ np.linalg.solve(K[0], fk[0]) + off
    T = transmissibility_modal(topology(), values(), [1e-4])[0, 0]
    np.testing.assert_allclose(T.real, static, rtol=1e-6)
    assert np.abs(T.imag).max() < 1e-4


def test_dissipated_power_non_negative():
    """P = w^2 x^H C x / 2 >= 0: C is positive semi-definite for non-negative dashpots."""
    _, _, C, _, _ = topology().assemble(values())
    assert np.linalg.eigvalsh(C[0]).min() > -1e-9 * np.abs(C[0]).max()


def test_air1_isolates_the_palm_above_150_hz():
    f = np.geomspace(150, 500, 60)
    i = LOCATIONS.index("palm")
    tg = np.abs(transmissibility_modal(topology(), values(glove="air1"), f))[0, :, i]
    tb = np.abs(transmissibility_modal(topology(), values(glove="bare"), f))[0, :, i]
    assert np.all(tg < tb)
    tr = iso10819_ratios()
    assert tr["TR_M"] < 1 and tr["TR_H"] < 1


def test_batched_over_parameter_sets():
    v = values()
    v["k10"] = np.array([3e4, 6.6e4, 1e5])
    T = transmissibility_modal(topology(), v, F)
    assert T.shape == (3, F.size, len(LOCATIONS))
    single = transmissibility_modal(topology(), values({"k10": 1e5}), F)[0]
    np.testing.assert_allclose(T[2], single, rtol=1e-10)


def test_pso_recovers_noise_free_parameters():
    t = synthetic_targets()
    r = fit(t, pop_size=50, n_gen=300, progress=False, seed=1)  # the swarm size and generations
    assert r.error < 0.01 * np.mean([np.sqrt(np.mean(m**2)) for m in t.magnitude.values()])  # curves within 1 % RMS
    truth = paper_parameters()
    assert not r.identifiable["k3"] and not r.identifiable["k5"]  # in parallel: only k3 + k5 is determined
    assert r.parameters["k3"] + r.parameters["k5"] == pytest.approx(truth["k3"] + truth["k5"], rel=0.05)
    good = [n for n in IDENTIFIED if r.identifiable[n]]
    assert len(good) >= 15
    for n in good:
        assert r.parameters[n] == pytest.approx(truth[n], rel=0.05), n


def test_bad_input(tmp_path):
    with pytest.raises(ParameterError, match="k3"):
        values({"k3": -1.0})
    with pytest.raises(ParameterError, match="m_fa"):
        v = values()
        v["m_fa"] = np.asarray(-1.0)
        from handarm.fem.lumped import check_values

        check_values(v)
    with pytest.raises(ParameterError, match="k99"):
        values({"k99": 1.0})
    with pytest.raises(ParameterError, match="NaN"):
        Targets(F, {"palm": np.where(F > 100, np.nan, 1.0)})
    with pytest.raises(ParameterError, match="increasing"):
        Targets(F[::-1], {"palm": np.ones_like(F)})
    p = tmp_path / "t.csv"
    p.write_text("frequency_hz,palm\n10,1\n5,1\n20,1\n")
    with pytest.raises(DataFileError, match="t.csv"):
        load_targets_csv(p)
    p.write_text("frequency_hz,palm,knee\n5,1,1\n10,1,1\n20,1,1\n")
    with pytest.raises(DataFileError, match="knee"):
        load_targets_csv(p)
    assert dataclasses.is_dataclass(Targets)
