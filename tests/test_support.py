"""The body's support below the pelvis, model variants in files, and the closed loop on resonance tables: the
support against a rigid body on springs, variant files read back, and a loop that recovers a known variant."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from handarm.core.errors import DataFileError
from handarm.fem.materials import Parameters, default_parameters
from handarm.fem.modal import modal_analysis
from handarm.fem.model import ArmModel
from handarm.geometry.anthropometry import subject

COARSE = 0.03


@pytest.fixture(scope="module")
def supported():
    return ArmModel.of_subject(subject("mean"), mesh_size=COARSE, support=True)


@pytest.fixture(scope="module")
def loop_arm(supported):
    """The loop's reduced arm of the supported model (palm free along y_h, Table 2 set, every modulus candidate)."""
    from handarm.analysis.fidelity import candidates as lc
    from handarm.fem.harmonic import default_damping
    from handarm.fem.reduced import ReducedArm
    from handarm.fem.reduced_basis import BasisData

    p = default_parameters()
    data = BasisData(supported, p, "shoulder_motion", f_basis=1000.0, grip="free_y")
    return ReducedArm(data, default_damping(), regions=lc.varied_regions(supported.region_names,
                                                                         supported.weights(p)[0]))


@pytest.mark.parametrize("who", ["low", "mean", "high"])
@pytest.mark.parametrize("elbow", [90.0, 180.0])
def test_the_support_holds_a_rigid_translation_with_its_total_stiffness_and_no_mass(who, elbow):
    m = ArmModel.of_subject(subject(who), mesh_size=COARSE, elbow_angle_deg=elbow, support=True)
    p = default_parameters()
    K, M = m.matrices(p)
    K0, M0 = ArmModel.of_subject(subject(who), mesh_size=COARSE, elbow_angle_deg=elbow).matrices(p)
    for comp in m.components:
        e = np.zeros(m.basis.N)
        e[comp] = 1.0
        assert e @ (K @ e) == pytest.approx(p.materials["support"].E, rel=1e-6)  # tissue: zero, to rounding
        assert e @ (M @ e) == pytest.approx(e @ (M0 @ e), rel=1e-12)  # the support adds no mass
    assert m.clamped_dofs("shoulder_motion").size == 0
    np.testing.assert_array_equal(m.clamped_dofs("fixed_shoulder"), ArmModel.of_subject(
        subject(who), mesh_size=COARSE, elbow_angle_deg=elbow).clamped_dofs("fixed_shoulder"))


def test_a_stiff_body_on_the_support_is_a_rigid_body_on_springs(supported):
    """Tissue 100x stiffer (more would drown the support's rocking stiffness in the rounding of ``R^T K R``): the
    three lowest modes are the planar rigid body (x, y, rotation) on the support,
    ``R^T K R`` and ``R^T M R`` on the rigid-body modes R (the support's stiffness k, k and k L^2 / 12 about the
    edge's centre, coupled through the centre of mass)."""
    p = default_parameters()
    stiff = Parameters({k: (m if k == "support" else dataclasses.replace(m, E=m.E * 1e2))
                        for k, m in p.materials.items()}, allow_out_of_range=True)
    K, M = supported.matrices(stiff)
    x, y = supported.basis.doflocs
    R = np.zeros((supported.basis.N, 3))
    cx, cy = supported.components
    R[cx, 0] = 1.0
    R[cy, 1] = 1.0
    R[cx, 2], R[cy, 2] = -y[cx], x[cy]
    lam = np.sort(np.linalg.eigvals(np.linalg.solve(R.T @ (M @ R), R.T @ (K @ R))).real)
    f_rigid = np.sqrt(lam) / (2 * np.pi)
    f = modal_analysis(supported.system(stiff, "shoulder_motion"), 3, shift_hz=0.05).frequencies_hz
    np.testing.assert_allclose(f, f_rigid, rtol=2e-3)
    # and the fixed shoulder does not see the support
    np.testing.assert_allclose(modal_analysis(supported.system(p, "fixed_shoulder"), 4).frequencies_hz,
                               modal_analysis(ArmModel.of_subject(subject("mean"), mesh_size=COARSE).system(
                                   p, "fixed_shoulder"), 4).frequencies_hz, rtol=1e-9)


def test_a_variant_file_reads_back_and_names_its_errors(tmp_path):
    from handarm.fem.variant import Variant, load_variant

    p = default_parameters()
    p = dataclasses.replace(p, overrides={"elbow_joint": dataclasses.replace(p.materials["joint"], E=9e6)})
    v = Variant("loop_x", p, "shoulder_motion", "free_y", True, "table5_measured", "joint_band@elbow x2")
    path = tmp_path / "v.toml"
    path.write_text(v.to_toml())
    back = load_variant(path)
    assert (back.name, back.condition, back.grip, back.support, back.fitted_to, back.note) == \
        ("loop_x", "shoulder_motion", "free_y", True, "table5_measured", "joint_band@elbow x2")
    assert back.params.overrides["elbow_joint"].E == pytest.approx(9e6)
    assert back.params.materials["support"].E == pytest.approx(p.materials["support"].E)
    path.write_text(v.to_toml().replace('grip = "free_y"', 'grip = "loose"'))
    with pytest.raises(DataFileError, match="grip"):
        load_variant(path)
    path.write_text(v.to_toml().replace("[variant]", "[variant]\ncolour = 1"))
    with pytest.raises(DataFileError, match="colour"):
        load_variant(path)


def test_the_loop_recovers_a_known_variant_from_a_noisy_virtual_lab_set(supported, loop_arm):
    """End to end: a virtual laboratory records the known variant (the support's fore-aft spring 5x stiffer, as a
    variant file's per-region override; 30 s of random handle motion, sensor noise at 40 dB); its resonances are
    picked from H1 by the measured peak rule, as the experiment's were, and widened by +-3 % to subject ranges.
    The loop, started from the base model, names the fore-aft spring first, within one grid step of the truth,
    and stops there, although noise adds peaks the model has not; rebased at its first step, it scans the second
    on the arm solved there, which scores the first step's fit set as the step recorded."""
    from handarm.analysis.fidelity import candidates as lc
    from handarm.analysis.fidelity import loop as fl
    from handarm.analysis.measurement.transmissibility import h1, resonances
    from handarm.fem.reduced import Modification
    from handarm.fem.variant import Variant
    from handarm.geometry.sensors import CHANNEL_PROBES
    from handarm.lab.dataset import variant_lab_arm
    from handarm.lab.experiment import measure

    p = default_parameters()
    k = p.materials["support"]
    truth = Variant("truth", dataclasses.replace(p, overrides={"pelvis_support_h": dataclasses.replace(k, E=5 * k.E)}),
                    "shoulder_motion", "free_y", support=True)
    m = measure(variant_lab_arm(supported, truth, f_modes=1000.0), duration_s=30.0, snr_db=40.0, seed=3)
    table = {ch: [(0.97 * r["frequency_hz"], 1.03 * r["frequency_hz"]) for r in resonances(h1(m, ch, fmin=2.5))]
             for ch in CHANNEL_PROBES}
    arm = loop_arm
    mod, steps, end, _ = fl.closed_loop(arm, table, max_steps=2, rebase=True)
    assert steps[0].candidate == "support_fore_aft" and steps[0].accepted and not steps[1].accepted
    support = next(c for c in lc.candidates(arm.regions, arm.E0) if c.name == "support_fore_aft")
    step = (support.high / support.low) ** (1 / (fl.N_GRID - 1))
    assert 5.0 / step < steps[0].value < 5.0 * step
    assert fl.fit_score(fl.model_rows(arm, mod), table) > fl.fit_score(fl.model_rows(arm, Modification()), table)
    # rebased: the second step was scanned on the arm solved at the accepted spring, which scored it there
    j = arm.regions.index("pelvis_support_h")
    assert end is not arm and end.E0[j] == pytest.approx(steps[0].value * arm.E0[j])
    assert mod.E_factor == {"pelvis_support_h": steps[0].value}
    assert steps[0].fit_confirmed == fl.fit_score(fl.model_rows(end, Modification()), table)


def test_a_step_scored_again_where_it_landed_counts_with_that_score():
    """The log posterior that compares structures adds each accepted step's gain, corrected by the difference of
    its rebased (exact) and first-order fit-set scores; rejected steps never count."""
    from handarm.analysis.fidelity.loop import Step, log_posterior

    steps = [Step("a", "", 2.0, 11, 2.7, True, fit_confirmed=10), Step("b", "", 1.0, 12, 3.0, True),
             Step("c", "", 1.0, 14, 1.5, False)]
    assert log_posterior(steps, 8) == pytest.approx(8 + (2.7 - 1) + 3.0)
    assert log_posterior(steps[1:], 8) == pytest.approx(11.0)


def test_a_rebased_arm_is_exact_where_a_step_lands(loop_arm):
    """Near its basis a reduced arm is exact and far from it first-order: a wrist band 2.4x stiffer moves its
    natural frequencies by less than 1e-4 from the arm rebased there (whose basis is that model's own modes),
    10x stiffer by more, though within 5e-2."""
    from handarm.fem.reduced import Modification

    arm = loop_arm
    i = arm.regions.index("wrist_joint")
    errors = []
    for factor in (2.4, 10.0):
        far = arm.rebased({"wrist_joint": factor})
        assert far.E0[i] == pytest.approx(factor * arm.E0[i]) and far.data.grip == arm.data.grip
        f_first = arm.modes(Modification(E_factor={"wrist_joint": factor}))[0][:20]
        f_exact = far.modes(Modification())[0][:20]
        np.testing.assert_allclose(f_exact, far.data.blocks["shoulder_motion"].frequencies_hz[:20], rtol=1e-6)
        errors.append(np.max(np.abs(f_first / f_exact - 1)))
    assert errors[0] < 1e-4 < errors[1] < 5e-2, errors


def test_the_loop_finds_the_slow_modes_damping_from_their_peaks(loop_arm):
    """A table made by the model whose modes below 12 Hz keep a damping ratio of 0.12 (peaks at 3 and 5.5 Hz on the
    y_h channels, which Rayleigh's alpha / (2 w) damps away): the loop, started from Rayleigh, names the damping
    floor first, at a value that shows those peaks (a resonance table tells a lightly from a heavily damped slow
    mode, not 0.10 from 0.14)."""
    from handarm.analysis.fidelity import loop as fl
    from handarm.fem.harmonic import floored_damping
    from handarm.fem.reduced import Modification

    arm = loop_arm
    truth = fl.model_rows(arm, Modification(damping=floored_damping(0.12)))
    base = fl.model_rows(arm, Modification())
    assert sum(map(len, truth.values())) > sum(map(len, base.values()))  # the floor shows more peaks
    table = {g: [(0.97 * f, 1.03 * f) for f in fs] for g, fs in truth.items()}
    steps = fl.closed_loop(arm, table, max_steps=1).steps
    assert steps[0].candidate == "low_frequency_damping" and steps[0].accepted
    assert steps[0].value < 0.2


def test_the_library_offers_the_supports_springs_and_a_banded_trunks_bands():
    """The support's two springs together and apart, each over the support's range relative to its value; a
    banded trunk's bands when the model has them (none for the block); a candidate on two regions scales both."""
    from handarm.analysis.fidelity import candidates as lc
    from handarm.fem.materials import RANGES
    from handarm.fem.reduced import Modification

    names = ("trunk", "shoulder_joint", "elbow_joint", "wrist_joint", "palm_muscle", "forearm_muscle",
             "upper_arm_muscle")
    block = {c.name: c for c in lc.candidates(names + ("pelvis_support_h", "pelvis_support_v"),
                                              [2e7, 4.5e6, 4.5e6, 4.5e6, 3e6, 3e6, 3e6, 1e4, 2e4])}
    assert {"support", "support_fore_aft", "support_vertical"} <= set(block)
    assert not any(n.startswith("trunk_band@") for n in block)
    assert block["support_vertical"].low == pytest.approx(RANGES["support"]["E"].low / 2e4)
    both = block["support"].apply(Modification(), 3.0)
    assert both.E_factor == {"pelvis_support_h": 3.0, "pelvis_support_v": 3.0}
    banded = {c.name: c for c in lc.candidates(names + ("lumbar_band", "shoulder_girdle"), [2e7] + [4.5e6] * 3
                                               + [3e6] * 3 + [1e7, 1e7])}
    assert banded["trunk_band@shoulder_girdle"].high == pytest.approx(RANGES["trunk"]["E"].high / 1e7)
    assert "support" not in banded
