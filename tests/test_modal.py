"""Modal analysis of the arm: residuals, ordering, the paper's qualitative findings, mesh convergence."""

from __future__ import annotations

import numpy as np
import pytest

from handarm.core.errors import ParameterError
from handarm.fem.modal import modal_analysis


@pytest.mark.parametrize("condition", ["fixed_shoulder", "shoulder_motion"])
def test_modes_are_accurate_and_ascending(arm_modes, condition):
    modes, _ = arm_modes[condition]
    f = modes.frequencies_hz
    assert len(f) == 20
    assert np.all(np.diff(f) > 0)
    assert modes.residuals.max() < 1e-6


def test_fixing_more_raises_every_frequency(arm_modes):
    """Clamping the trunk restricts the admissible space: lambda_i(fixed) >= lambda_i(motion) for all i."""
    f_fix = arm_modes["fixed_shoulder"][0].frequencies_hz
    f_mot = arm_modes["shoulder_motion"][0].frequencies_hz
    assert np.all(f_fix >= f_mot * (1 - 1e-9))


@pytest.mark.parametrize("condition", ["fixed_shoulder", "shoulder_motion"])
def test_mode_1_is_rigid_rotation_about_shoulder(arm_modes, condition):
    _, desc = arm_modes[condition]
    assert desc[0].rigid_rotation
    assert desc[0].axis == "y_h"
    assert not any(d.rigid_rotation for d in desc[2:])


def test_paper_main_finding_12hz_mode_needs_shoulder_motion(arm_modes):
    """Paper section 3.1: a z_h mode near 13 Hz with shoulder motion, none below 20 Hz with a fixed shoulder."""
    fm, dm = arm_modes["shoulder_motion"]
    ff, df = arm_modes["fixed_shoulder"]
    z_motion = [f for f, d in zip(fm.frequencies_hz, dm) if d.axis == "z_h" and 8 <= f <= 18]
    z_fixed = [f for f, d in zip(ff.frequencies_hz, df) if d.axis == "z_h" and f < 20]
    assert z_motion and not z_fixed


def test_energy_shares_sum_to_one(arm_modes):
    for _modes, desc in arm_modes.values():
        for d in desc:
            assert 0 < d.region_share <= d.segment_share <= 1 + 1e-12
            assert 0.5 <= d.axis_share <= 1 + 1e-12
            assert 0 < d.strain_share <= 1 + 1e-12


def test_strain_energy_identity(arm_model, params, arm_modes):
    """sum_r E_r phi^T K_r phi = lambda for a mass-normalised mode (the basis of the sensitivities)."""
    modes, _ = arm_modes["shoulder_motion"]
    full = arm_model.expand(modes.shapes, "shoulder_motion")
    E, _ = arm_model.weights(params)
    unit = arm_model.unit_matrices(params)
    total = sum(E[i] * np.einsum("ik,ik->k", full, unit.K_region(i) @ full)
                for i in range(len(E)))
    np.testing.assert_allclose(total, modes.eigenvalues, rtol=1e-8)


def test_mesh_refinement_changes_first_10_by_less_than_1_percent(tmp_path, layout, arm_modes, params):
    from handarm.fem.model import ArmModel
    from handarm.geometry.arm import build_mesh

    fine = ArmModel.from_file(build_mesh(layout, tmp_path / "fine.msh", mesh_size=0.0075, wall_elements=2))
    for condition in ("fixed_shoulder", "shoulder_motion"):
        f_fine = modal_analysis(fine.system(params, condition), 10).frequencies_hz
        f_coarse = arm_modes[condition][0].frequencies_hz[:10]
        assert np.max(np.abs(f_coarse / f_fine - 1)) < 0.01


def test_bad_mode_count(arm_model, params):
    with pytest.raises(ParameterError, match="n_modes"):
        modal_analysis(arm_model.system(params, "fixed_shoulder"), 0)


def test_cholesky_and_superlu_give_the_same_modes(arm_model, params):
    """The sparse Cholesky shift-invert (CHOLMOD) and SuperLU agree on the arm's modes; an indefinite matrix falls
    back to SuperLU and an unknown method is an error naming the parameter."""
    import numpy as np
    import pytest
    import scipy.sparse as sp

    from handarm.core.errors import ParameterError
    from handarm.fem import modal
    from handarm.fem.modal import factorise, modal_analysis

    system = arm_model.system(params, "shoulder_motion")
    assert type(factorise(system.K)).__name__ == "_Cholesky"
    b = np.random.default_rng(0).standard_normal((system.n, 2))
    np.testing.assert_allclose(factorise(system.K).solve(b), factorise(system.K, "superlu").solve(b), rtol=1e-7,
                               atol=1e-9 * np.abs(factorise(system.K, "superlu").solve(b)).max())
    chol = modal_analysis(system, 12)
    try:
        modal.FACTORISATION = "superlu"
        lu = modal_analysis(system, 12)
    finally:
        modal.FACTORISATION = "cholesky"
    np.testing.assert_allclose(chol.frequencies_hz, lu.frequencies_hz, rtol=1e-8)
    assert type(factorise(sp.diags([1.0, -1.0, 2.0]))).__name__ == "SuperLU"
    with pytest.raises(ParameterError, match="factorisation"):
        factorise(system.K, "qr")


def test_subspace_refinement_is_a_full_eigensolution(arm_model, params):
    """:func:`refine_modes` from modes of another parameter set reproduces ARPACK's modes, finds a mode its start
    lacks entirely (the start M-orthogonal to it), and names a start of the wrong shape."""
    from handarm.fem.modal import refine_modes

    system = arm_model.system(params, "shoulder_motion")
    ref = modal_analysis(system, 16)
    other = modal_analysis(arm_model.system(params.with_material("muscle_tissue", E=1.4 * params.materials[
        "muscle_tissue"].E), "shoulder_motion"), 16)
    near = refine_modes(system, other.shapes, 12)
    np.testing.assert_allclose(near.frequencies_hz, ref.frequencies_hz[:12], rtol=1e-6)
    assert near.residuals.max() < 1e-4
    lacking = refine_modes(system, np.delete(ref.shapes, 3, axis=1), 12)
    np.testing.assert_allclose(lacking.frequencies_hz, ref.frequencies_hz[:12], rtol=1e-6)
    with pytest.raises(ParameterError, match="start"):
        refine_modes(system, ref.shapes[:, :4], 12)


def test_the_papers_three_characteristic_modes_are_checked(arm_modes):
    """``mode_character``: the coarse arm keeps the first paper's three modes in both conditions; a first mode that
    is no rigid rotation, a sway outside its band, or a missing elbow mode each fail it; a mode of the body on its
    support is skipped."""
    import dataclasses

    from handarm.analysis.fidelity.tables import mode_character

    for condition, (modes, desc) in arm_modes.items():
        c = mode_character(modes.frequencies_hz, desc, condition)
        assert c["kept"] and len(c["modes"]) == 3, c
    modes, desc = arm_modes["shoulder_motion"]
    f = modes.frequencies_hz
    assert not mode_character(f, [dataclasses.replace(desc[0], rigid_rotation=False)] + desc[1:],
                              "shoulder_motion")["rigid_rotation"]
    assert not mode_character(f * 2, desc, "shoulder_motion")["sway"]  # the z_h mode leaves 8-18 Hz
    no_elbow = [dataclasses.replace(d, strain_region="trunk") for d in desc]
    assert not mode_character(f, no_elbow, "shoulder_motion")["elbow"]
    rocking = dataclasses.replace(desc[0], strain_region="pelvis_support_v", rigid_rotation=False)
    on_support = [dataclasses.replace(desc[0], strain_region="pelvis_support_h")] + desc[1:]  # still the rotation
    c = mode_character(np.concatenate([[0.5], f]), [rocking] + on_support, "shoulder_motion")
    assert c["kept"] and c["modes"][0]["frequency_hz"] == f[0]
