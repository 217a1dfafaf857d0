"""The fingers between the handle and the palm (:mod:`handarm.fem.finger`): a finger's forces against its own
one-DOF equation and its limits, and the reduced arm with fingers against a direct frequency-domain FE solve of
the arm with the fingers' own DOFs."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from handarm.core.errors import ParameterError
from handarm.fem.contact import contact_stiffness, handle_motion
from handarm.fem.finger import Finger, edge_average, second_paper_fingers
from handarm.fem.harmonic import default_damping
from handarm.fem.materials import default_parameters
from handarm.fem.model import ArmModel
from handarm.fem.reduced import Modification, ReducedArm
from handarm.fem.reduced_basis import BasisData
from handarm.geometry.anthropometry import subject
from handarm.geometry.sensors import CHANNEL_PROBES

COARSE = 0.03


def test_a_fingers_forces_solve_its_own_equation_and_tend_to_its_limits():
    finger = Finger("test", 0.02, 5e4, 8.0, 2e4, 3.0)
    f = np.array([1.0, 50.0, 300.0, 900.0])
    b, a = finger.forces(f)
    w = 2 * np.pi * f
    kh, kp = 5e4 + 1j * w * 8.0, 2e4 + 1j * w * 3.0
    z, u = 1.3, -0.4  # any handle and palm motion: the finger's equation of motion, solved for its motion x
    x = (kh * z + kp * u) / (kh + kp - 0.02 * w**2)
    np.testing.assert_allclose(a * z + b * u, kp * (x - u), rtol=1e-12)
    # quasi-static: the two springs in series; a massless finger is that spring at every frequency
    series = 5e4 * 2e4 / 7e4
    assert a[0] == pytest.approx(series, rel=1e-3) and b[0] == pytest.approx(-series, rel=1e-3)
    b0, a0 = Finger("massless", 1e-12, 5e4, 0.0, 2e4, 0.0).forces(f)
    np.testing.assert_allclose(a0, series, rtol=1e-9)
    np.testing.assert_allclose(b0, -series, rtol=1e-9)
    index, middle = second_paper_fingers()
    assert index.f_hz == pytest.approx(280, abs=2) and middle.f_hz == pytest.approx(369, abs=2)  # the paper's modes
    with pytest.raises(ParameterError, match="finger.k_palm"):
        Finger("bad", 0.02, 5e4, 0.0, -1.0, 0.0)


def _direct_with_fingers(model, params, condition, f_hz, damping, fingers):
    """The contact arm with each finger's two DOFs appended (springs to the palm edge's mean motion ``W^T u`` and
    to the handle), ``(K + i w C - w^2 M) u = F``, solved per frequency."""
    K, M = model.matrices(params)
    Kc = contact_stiffness(model, params)
    axis = model.layout.hand_axes()["z"]
    h = handle_motion(model, axis)
    free = model.free_dofs(condition)
    W = sp.csr_matrix(edge_average(model)[free])
    rows = [model.sensor_dofs[p][c] for p, c in CHANNEL_PROBES.values()]
    out = []
    for f in f_hz:
        w = 2 * np.pi * f
        arm = (K + 1j * w * (damping.alpha * M + damping.beta * K) - w**2 * M).tocsr()[free][:, free]
        kh = [x.k_handle + 1j * w * x.c_handle for x in fingers]
        kp = [x.k_palm + 1j * w * x.c_palm for x in fingers]
        n = len(fingers)
        top = [arm + sum(kp) * (W @ W.T)] + [-k * W for k in kp]
        rest = [[-kp[j] * W.T] + [sp.identity(2) * (kh[j] + kp[j] - fingers[j].mass_kg * w**2) if i == j else None
                                  for i in range(n)] for j in range(n)]
        A = sp.bmat([top] + rest, format="csc")
        x = spla.spsolve(A, np.concatenate([((1 + 1j * w * damping.beta) * (Kc @ h))[free]]
                                           + [k * axis for k in kh]))
        u = np.zeros(model.basis.N, complex)
        u[free] = x[:free.size]
        out.append(u[rows])
    return np.array(out)


def test_the_reduced_arm_with_fingers_equals_a_direct_solve_and_a_clamped_palm_ignores_them():
    model = ArmModel.of_subject(subject("mean"), mesh_size=COARSE, support=True, contact=True)
    p, d = default_parameters(), default_damping()
    fingers = second_paper_fingers()
    arm = ReducedArm(BasisData(model, p, "shoulder_motion", f_basis=1000.0, grip="contact"), d, fingers=True)
    f = np.array([2.0, 12.0, 40.0, 150.0, 370.0])
    T = arm.transmissibility(Modification(fingers=fingers), f)
    Td = _direct_with_fingers(model, p, "shoulder_motion", f, d, fingers)
    assert np.max(np.abs(T - Td)) < 1e-4 * np.abs(Td).max()
    T0 = arm.transmissibility(Modification(), f)
    assert np.max(np.abs(T0 - Td)) > 1e-2 * np.abs(Td).max()  # the fingers matter with the compliant contact
    stiff = tuple(x.scaled(3.0) for x in fingers)
    Td3 = _direct_with_fingers(model, p, "shoulder_motion", f, d, stiff)
    assert np.max(np.abs(arm.transmissibility(Modification(fingers=stiff), f) - Td3)) < 1e-4 * np.abs(Td3).max()
    # a palm clamped in the handle moves with the fingers' far ends: they carry nothing into the arm
    clamped = ArmModel.of_subject(subject("mean"), mesh_size=COARSE, support=True)
    held = ReducedArm(BasisData(clamped, p, "shoulder_motion", f_basis=600.0, grip="held"), d, fingers=True)
    np.testing.assert_allclose(held.transmissibility(Modification(fingers=fingers), f),
                               held.transmissibility(Modification(), f), rtol=1e-12, atol=0)
    with pytest.raises(ParameterError, match="fingers=True"):
        ReducedArm(held.data, d).transmissibility(Modification(fingers=fingers), f)


def test_a_variant_keeps_its_fingers_and_a_step_that_cannot_build_them_says_so(tmp_path, arm_mesh):
    """``fingers_factor`` goes to the file and back into the variant's fingers; a bad one names the entry; the
    modal and harmonic steps and the virtual laboratory, which cannot build fingers, refuse the variant by name;
    the loop's library offers the fingers only on an arm built for them, each candidate value scaling both."""
    from handarm.analysis.fidelity import candidates as lc
    from handarm.core.errors import DataFileError
    from handarm.fem.variant import Variant, load_variant, variant_inputs
    from handarm.lab.dataset import check_lab_variant

    v = Variant("f", default_parameters(), "shoulder_motion", "contact", True, fingers_factor=2.5)
    path = tmp_path / "f.toml"
    path.write_text(v.to_toml())
    back = load_variant(path)
    assert back.fingers_factor == pytest.approx(2.5) and back.key == v.key
    index, middle = second_paper_fingers()
    assert back.fingers[0].k_handle == pytest.approx(2.5 * index.k_handle)
    assert back.fingers[1].k_palm == pytest.approx(2.5 * middle.k_palm)
    assert back.key != Variant("f", default_parameters(), "shoulder_motion", "contact", True).key
    assert Variant("f", default_parameters()).fingers == ()
    path.write_text(v.to_toml().replace("fingers_factor = 2.5", "fingers_factor = -1"))
    with pytest.raises(DataFileError, match="fingers_factor"):
        load_variant(path)
    path.write_text(v.to_toml())
    with pytest.raises(ParameterError, match="fingers"):
        variant_inputs(arm_mesh, path)
    with pytest.raises(ParameterError, match="fingers"):
        check_lab_variant(Variant("f", default_parameters(), "shoulder_motion", "free_y", True, fingers_factor=1.0))
    model = ArmModel.from_file(arm_mesh, support=True)
    data = BasisData(model, default_parameters(), "shoulder_motion", f_basis=800.0, grip="free_y")
    plain, built = ReducedArm(data, default_damping()), ReducedArm(data, default_damping(), fingers=True)
    assert not any(c.kind == "fingers" for c in lc.library(plain))
    (c,) = [c for c in lc.library(built) if c.kind == "fingers"]
    assert (c.low, c.high, c.centre) == pytest.approx((0.1, 10.0, 1.0))
    mod = c.apply(Modification(), 3.0)
    assert [f.k_palm for f in mod.fingers] == pytest.approx([3.0 * index.k_palm, 3.0 * middle.k_palm])
    # with the palm free across the drive the fingers hold it there: they change the y_h channels
    f = np.array([20.0, 60.0])
    assert np.max(np.abs(built.transmissibility(mod, f) - built.transmissibility(Modification(), f))) > 1e-3
