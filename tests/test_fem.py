"""FE matrices: symmetry, mass identity, positive definiteness, unit-matrix recombination, materials."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from handarm.core.errors import DataFileError, ParameterError
from handarm.fem.conditions import CONDITIONS
from handarm.fem.materials import Material, Parameters, default_parameters, load_parameters
from handarm.fem.model import ArmModel


def test_matrices_symmetric(arm_model, params):
    K, M = arm_model.matrices(params)
    for A in (K, M):
        assert abs(A - A.T).max() <= 1e-12 * abs(A).max()


def test_total_mass_is_sum_of_rho_t_area(arm_model, params):
    """1_x^T M 1_x = sum_r rho_r t_r A_r (a rigid unit translation carries the whole mass)."""
    _, M = arm_model.matrices(params)
    ones_x = np.zeros(arm_model.basis.N)
    ones_x[arm_model.components[0]] = 1.0
    areas = arm_model.region_areas()
    expected = sum(arm_model.material(params, r).rho * reg.thickness * areas[r]
                   for r, reg in arm_model.regions.items())
    assert ones_x @ (M @ ones_x) == pytest.approx(expected, rel=1e-10)
    # And the arm + half trunk weigh what Dempster says, within the density spread of the materials (~ +-40 %).
    assert 15 < expected < 40


def test_stiffness_of_rigid_motion_is_zero(arm_model, params):
    """A rigid translation stores no strain energy before the boundary conditions."""
    K, _ = arm_model.matrices(params)
    u = np.zeros(arm_model.basis.N)
    u[arm_model.components[1]] = 1.0
    assert np.abs(K @ u).max() <= 1e-8 * abs(K).max()


@pytest.mark.parametrize("condition", CONDITIONS)
def test_K_positive_definite_after_bc(arm_model, params, condition):
    s = arm_model.system(params, condition)
    # Smallest eigenvalue of K (shift-invert around 0 with a slightly negative shift): strictly positive.
    lam = spla.eigsh(s.K, k=1, sigma=-1e-3, which="LM", v0=np.ones(s.n))[0]
    assert lam[0] > 0


def test_recombination_is_linear(arm_model, params):
    """K(2E) = 2 K(E), M(3 rho) = 3 M(rho): no reassembly, exact scaling."""
    E, rho = arm_model.weights(params)
    unit = arm_model.unit_matrices(params)
    K1, M1 = unit.combine(E, rho)
    K2, M2 = unit.combine(2 * E, 3 * rho)
    assert abs(K2 - 2 * K1).max() <= 1e-12 * abs(K1).max()
    assert abs(M2 - 3 * M1).max() <= 1e-12 * abs(M1).max()


def test_palm_load_resultant_is_one_newton(arm_model):
    for axis, comp in (("z", 0), ("y", 1)):
        f = arm_model.palm_loads[axis]
        assert f[arm_model.components[comp]].sum() == pytest.approx(1.0, rel=1e-12)
        assert abs(f[arm_model.components[1 - comp]].sum()) < 1e-12


def test_out_of_range_material_refused():
    p = default_parameters()
    with pytest.raises(ParameterError, match="muscle_tissue.E"):
        p.with_material("muscle_tissue", E=10e6)
    with pytest.raises(ParameterError, match="cortical_bone.rho"):
        p.with_material("cortical_bone", rho=5000.0)
    ok = Parameters(materials={**p.materials, "muscle_tissue": Material(10e6, 1000.0)}, allow_out_of_range=True)
    assert ok.materials["muscle_tissue"].E == 10e6


def test_non_physical_material_refused():
    with pytest.raises(ParameterError, match="joint.E"):
        Parameters(materials={"joint": Material(-1.0, 1000.0)}, allow_out_of_range=True)
    with pytest.raises(ParameterError, match="trunk.nu"):
        Parameters(materials={"trunk": Material(1e7, 1000.0, nu=0.7)}, allow_out_of_range=True)


def test_default_bones_as_paper():
    """Bones at the lower modulus and higher density of Table 2 (paper section 2.1.3)."""
    p = default_parameters()
    assert p.materials["cortical_bone"] == Material(7230e6, 2000.0)
    assert p.materials["trabecular_bone"] == Material(43.6e6, 7000.0)


def test_parameters_toml_roundtrip(tmp_path):
    p = default_parameters().with_material("trunk", E=80e6)
    path = tmp_path / "p.toml"
    path.write_text(p.to_toml())
    q = load_parameters(path)
    assert q.materials["trunk"].E == pytest.approx(80e6)
    path.write_text("[materials.trunk]\nrho = 1000\n")
    with pytest.raises(DataFileError, match="trunk"):
        load_parameters(path)


def test_wrong_mesh_file(tmp_path):
    bad = tmp_path / "arm.msh"
    bad.write_text("this is not a mesh")
    (tmp_path / "arm.json").write_text("{}")
    with pytest.raises(DataFileError, match="arm.json"):
        ArmModel.from_file(bad)  # the layout is read first: "{}" has no field "subject"
    (tmp_path / "arm.json").write_text("[1, 2]")
    with pytest.raises(DataFileError, match="arm.json"):
        ArmModel.from_file(bad)
    with pytest.raises(DataFileError, match="not found"):
        ArmModel.from_file(tmp_path / "missing.msh")


def test_unknown_condition(arm_model, params):
    with pytest.raises(ParameterError, match="condition"):
        arm_model.system(params, "floating")


def test_poisson_ratio_from_a_parameter_file_changes_the_arm(tmp_path, arm_model, params):
    """The file's nu is used (it was once read and then ignored): muscle/tissue at 0.45 lowers the frequencies."""
    from handarm.fem.modal import modal_analysis

    p = params.with_material("muscle_tissue", nu=0.45)
    path = tmp_path / "p.toml"
    path.write_text(p.to_toml())
    loaded = load_parameters(path)
    assert loaded.materials["muscle_tissue"].nu == pytest.approx(0.45)
    f0 = modal_analysis(arm_model.system(params, "fixed_shoulder"), 6).frequencies_hz
    f1 = modal_analysis(arm_model.system(loaded, "fixed_shoulder"), 6).frequencies_hz
    assert np.max(np.abs(f1 / f0 - 1)) > 1e-3
    assert arm_model.unit_matrices(loaded) is arm_model.unit_matrices(loaded)  # assembled once per ratio


def test_overrides_are_range_checked_and_must_name_a_region(arm_model, params):
    import dataclasses

    soft = dataclasses.replace(params, overrides={"forearm_muscle": Material(10e6, 1100.0)})
    with pytest.raises(ParameterError, match="forearm_muscle.E"):
        arm_model.matrices(soft)
    arm_model.matrices(dataclasses.replace(soft, allow_out_of_range=True))  # allowed when asked for
    with pytest.raises(ParameterError, match="overrides"):
        arm_model.matrices(dataclasses.replace(params, overrides={"knee_muscle": Material(400e6, 1100.0)}))


def test_parameter_file_refuses_unknown_entries(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text("[materials.bone]\nE_MPa = 8000\nrho = 1900\n")
    with pytest.raises(DataFileError, match="bone"):
        load_parameters(path)
    path.write_text("[materials.trunk]\nE_MPa = 30\nrho = 1000\ndensity = 5\n")
    with pytest.raises(DataFileError, match="density"):
        load_parameters(path)
    path.write_text("materials = 3\n")
    with pytest.raises(DataFileError, match="materials"):
        load_parameters(path)


def test_a_region_projected_on_its_own_rows_is_the_full_product(arm_model, params):
    """``Q^T K_r Q`` from the rows region r touches equals the dense product over every DOF (the reduced arm's
    projection, :func:`handarm.fem.reduced_basis.project_region`), for each region's K and M."""
    from handarm.fem.reduced_basis import project_region

    Ks, Ms = arm_model.unit_matrices(params).restricted()
    Q = np.random.default_rng(0).standard_normal((arm_model.basis.N, 7))
    for A in Ks + Ms:
        assert np.diff(A.indptr).astype(bool).sum() < A.shape[0]  # a region touches part of the arm
        np.testing.assert_allclose(project_region(A, Q, Q), Q.T @ (A @ Q), rtol=1e-12,
                                   atol=1e-10 * abs(A).max() * np.abs(Q).max() ** 2)
        np.testing.assert_allclose(project_region(A, Q, Q[:, 0]), Q.T @ (A @ Q[:, 0]), rtol=1e-12,
                                   atol=1e-10 * abs(A).max() * np.abs(Q).max() ** 2)


def test_a_modifications_key_tells_every_field_apart():
    """Caches of evaluations key on :meth:`Modification.key`: equal for equal modifications (dicts in any order),
    different when any one field differs, hashable with mounts, sprung masses and a damping floor."""
    from handarm.fem.harmonic import floored_damping
    from handarm.fem.mount import Mount
    from handarm.fem.reduced import Modification

    m = Mount(0.1, 40.0, 0.3)
    a = Modification(E_factor={"wrist_joint": 2.0, "trunk": 0.5}, mounts={"elbow": m}, damping=floored_damping(0.1),
                     segment_mounts=(("forearm", 0.5, m),))
    b = Modification(E_factor={"trunk": 0.5, "wrist_joint": 2.0}, mounts={"elbow": m}, damping=floored_damping(0.1),
                     segment_mounts=(("forearm", 0.5, m),))
    assert a.key() == b.key() and hash(a.key()) == hash(b.key())
    others = [Modification(eta=0.01), Modification(springs={"wrist": 1e3}), Modification(motion=True),
              Modification(rho_factor={"forearm_muscle": 0.75}), Modification(mounts={"elbow": Mount(0.2, 40.0, 0.3)}),
              Modification(segment_masses=(("forearm", 0.5, 0.1),)), Modification()]
    assert len({x.key() for x in others + [a]}) == len(others) + 1
