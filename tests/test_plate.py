"""The out-of-plane arm (:mod:`handarm.fem.plate`): Reissner-Mindlin plate bending of the plane-stress slab,
checked against Timoshenko beam theory, against the in-plane model's mass, and its enforced-motion
transmissibility against a direct frequency-domain solve."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from handarm.core.errors import ParameterError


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


def test_the_out_of_plane_transmissibility_is_the_direct_solve(plate, params, condition="fixed_shoulder"):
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


def test_on_the_support_the_body_slides_sideways_on_the_fore_aft_spring(arm_mesh, params):
    """A supported model (:mod:`handarm.fem.support`): a rigid x_h translation strains only the support's
    fore-aft spring, by exactly its total stiffness; the vertical spring carries nothing along x_h; the pelvis
    edge keeps its rotations, not its deflection."""
    from handarm.fem.model import ArmModel
    from handarm.fem.plate import THETA_X, PlateArm, W

    plate = PlateArm(ArmModel.from_file(arm_mesh, support=True))
    units = plate.unit_matrices(params)
    w = np.zeros(plate.basis.N)
    w[plate.basis.nodal_dofs[W]] = 1.0
    w[plate.basis.facet_dofs[W]] = 1.0
    E = dict(zip(units.regions, plate.model.weights(params)[0]))
    K = units.combine(*plate.model.weights(params))[0]
    assert w @ (K @ w) == pytest.approx(E["pelvis_support_h"], rel=1e-7)  # round-off of the tissue terms
    assert abs(units.K_region(units.regions.index("pelvis_support_v"))).sum() == 0
    held = plate.clamped_dofs("shoulder_motion")
    pelvis = plate.basis.get_dofs("pelvis")
    assert not np.isin(pelvis.nodal[f"u^{W + 1}"], held).any()
    assert np.isin(pelvis.nodal[f"u^{THETA_X + 1}"], held).all()


def test_the_out_of_plane_hypothesis_adds_resonances_at_their_location_only():
    from handarm.analysis.fidelity.out_of_plane import by_location, with_out_of_plane

    oop = {"wrist": [{"frequency_hz": 50.0, "label": "x"}], "elbow": [{"frequency_hz": 20.0, "label": "y"}]}
    rows = {"wrist.z": [10.0], "wrist.y": [11.0], "elbow.z": [], "shoulder.z": [5.0]}
    assert with_out_of_plane(rows, oop) == {"wrist.z": [10.0, 50.0], "wrist.y": [11.0], "elbow.z": [20.0],
                                            "shoulder.z": [5.0]}
    assert with_out_of_plane(rows, oop, ("z", "y"))["wrist.y"] == [11.0, 50.0]
    assert by_location({"wrist.z": [1], "wrist.y": [2], "elbow.y": [3]}) == {"wrist": [1, 2], "elbow": [3]}


def test_the_modal_step_writes_the_out_of_plane_modes(tmp_path, arm_mesh, plate, params):
    """``handarm modal`` writes each condition's out-of-plane modes beside its in-plane ones, the plate's, and
    adds them to the Table 3 comparison; a sensor mass can only lower them; the contact grip is refused by name."""
    from handarm.cli import main
    from handarm.core.errors import ParameterError
    from handarm.core.io import read_csv
    from handarm.fem.model import ArmModel
    from handarm.fem.plate import PlateArm

    out = tmp_path / "modal"
    assert main(["modal", "--mesh", str(arm_mesh), "--params", "default", "--n-modes", "6", "--out", str(out)]) == 0
    for condition in ("fixed_shoulder", "shoulder_motion"):
        rows = read_csv(out / condition / "out_of_plane_modes.csv")
        want = plate.modes(params, condition, 6)
        np.testing.assert_allclose([float(r["frequency_hz"]) for r in rows], want.frequencies_hz, rtol=1e-5)
        assert [r["label"] for r in rows] == list(want.labels)
    assert "## Out-of-plane modes (x_h)" in (out / "table3_comparison.md").read_text()
    # the images step draws them from the VTU the modal step wrote: the plate's deflection, coloured by sign
    from matplotlib.image import imread

    from handarm.analysis.render import deflection, read_modes_vtu

    _, _, shapes = read_modes_vtu(out / "fixed_shoulder" / "out_of_plane_modes.vtu")
    fixed = plate.modes(params, "fixed_shoulder", 6)
    w = deflection(plate, plate.expand(fixed.modes.shapes, "fixed_shoulder"))
    got = shapes[next(k for k in shapes if k.startswith("mode_01_"))]
    np.testing.assert_allclose(np.abs(got), np.abs(w[:, 0]), rtol=1e-9, atol=1e-12 * np.abs(w).max())
    assert main(["images", "--modal", str(out), "--n-images", "1"]) == 0
    img = imread(out / "fixed_shoulder" / "out_of_plane_01.png")
    red, blue = img[..., 0] - img[..., 2] > 0.3, img[..., 2] - img[..., 0] > 0.3
    assert red.mean() + blue.mean() > 0.02  # deflection drawn, not all background
    heavy = plate.modes(params, "fixed_shoulder", 6, masses={"wrist": 0.05})
    assert np.all(heavy.frequencies_hz <= fixed.frequencies_hz * (1 + 1e-9))
    assert np.any(heavy.frequencies_hz < fixed.frequencies_hz * (1 - 1e-3))
    with pytest.raises(ParameterError, match="knee"):
        plate.system(params, "fixed_shoulder", masses={"knee": 0.01})
    with pytest.raises(ParameterError, match="contact"):
        PlateArm(ArmModel.from_file(arm_mesh, contact=True))


def test_the_x_h_driving_point_is_the_direct_solve_and_its_power_is_the_input(plate, params):
    """The handle driving the grip along x_h (:mod:`handarm.fem.driving_point` on the plate): modal against
    direct, the power absorbed by the regions equal to the input power, and, at 0.05 Hz, the clamped slab a
    spring (-90 deg); the plate has no in-plane drive."""
    from handarm.fem.driving_point import driving_point
    from handarm.fem.system import Rayleigh

    f = np.array([10.0, 31.5, 100.0, 250.0])
    direct = driving_point(plate, params, "fixed_shoulder", f, axis="x", solver="direct", eta=0.05)
    modal = driving_point(plate, params, "fixed_shoulder", f, axis="x", eta=0.05)
    np.testing.assert_allclose(modal.impedance, direct.impedance, rtol=5e-3)
    for dp in (direct, modal):
        total = sum(dp.power.values())
        np.testing.assert_allclose(total, dp.input_power, rtol=1e-6)
        assert all(np.all(p >= -1e-12 * total.max()) for p in dp.power.values())
    slow = driving_point(plate, params, "fixed_shoulder", [0.05], axis="x", damping=Rayleigh(0.0, 0.0),
                         solver="direct")
    assert np.degrees(np.angle(slow.impedance[0])) == pytest.approx(-90.0, abs=1e-6)
    with pytest.raises(ParameterError, match="axis"):
        driving_point(plate, params, "fixed_shoulder", f, axis="z")


def test_the_x_h_harmonic_response_is_the_direct_solve_and_the_step_writes_it(tmp_path, plate, params, arm_mesh):
    """50 N along x_h on the free palm (:func:`handarm.analysis.harmonic.sweep_out_of_plane`): the load is a 50 N
    resultant, the modal FRF equals a direct solve, and ``handarm harmonic`` writes its resonances and figure
    apart from the scored tables."""
    from handarm.analysis.harmonic import FORCE_N, sweep_out_of_plane
    from handarm.cli import main
    from handarm.core.io import read_csv
    from handarm.fem.harmonic import default_damping, harmonic_response

    grip = plate.grip_dofs()
    assert plate.palm_load()[grip].sum() == pytest.approx(1.0, rel=1e-12)
    frf = sweep_out_of_plane(plate, params, "fixed_shoulder", fmin=5.0, fmax=300.0, n=60)["x"]
    pick = frf.frequencies_hz[[5, 20, 40, 55]]
    system = plate.system(params, "fixed_shoulder", damping=default_damping(), grip=False)
    direct = harmonic_response(system, pick, "palm_x", ["Wrist_b.x", "Elbow_m.x"], solver="direct")
    for name in ("Wrist_b.x", "Elbow_m.x"):
        got = frf.column(name)[[5, 20, 40, 55]]
        np.testing.assert_allclose(got, FORCE_N * direct.column(name), rtol=5e-3)
    out = tmp_path / "harmonic"
    assert main(["harmonic", "--mesh", str(arm_mesh), "--params", "default", "--band", "5", "300", "--n", "80",
                 "--out", str(out)]) == 0
    rows = read_csv(out / "fixed_shoulder" / "resonances_x.csv")
    assert rows and {r["axis"] for r in rows} == {"x"}
    assert (out / "shoulder_motion" / "response_x.png").exists()
    assert {r["axis"] for r in read_csv(out / "fixed_shoulder" / "resonances.csv")} == {"z", "y"}
