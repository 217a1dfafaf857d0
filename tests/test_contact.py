"""The hand-handle contact (the palm moved through its soft tissue) and the strapped sensors' mass: the contact
springs against their definition, the reduced contact arm against a direct frequency-domain FE solve, the stiff
contact against the clamped palm it tends to, variant files with both, and the closed loop recovering each."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from handarm.core.errors import DataFileError, ParameterError
from handarm.fem.contact import CONTACT_REGIONS, contact_stiffness, handle_motion
from handarm.fem.harmonic import default_damping
from handarm.fem.materials import Parameters, default_parameters
from handarm.fem.model import ArmModel
from handarm.fem.reduced import Modification, ReducedArm
from handarm.fem.reduced_basis import BasisData
from handarm.geometry.anthropometry import subject
from handarm.geometry.sensors import CHANNEL_PROBES

COARSE = 0.03


@pytest.fixture(scope="module")
def contact_model():
    return ArmModel.of_subject(subject("mean"), mesh_size=COARSE, support=True, contact=True)


@pytest.mark.parametrize("who", ["low", "mean", "high"])
@pytest.mark.parametrize("elbow", [90.0, 180.0])
def test_the_contact_springs_act_along_the_hand_axes_with_their_total_stiffness_and_no_mass(who, elbow):
    m = ArmModel.of_subject(subject(who), mesh_size=COARSE, elbow_angle_deg=elbow, contact=True)
    p = default_parameters()
    Kc = contact_stiffness(m, p)
    axes = m.layout.hand_axes()
    hz, hy = handle_motion(m, axes["z"]), handle_motion(m, axes["y"])
    assert hz @ (Kc @ hz) == pytest.approx(p.materials["contact_z"].E, rel=1e-9)
    assert hy @ (Kc @ hy) == pytest.approx(p.materials["contact_y"].E, rel=1e-9)
    assert abs(hz @ (Kc @ hy)) < 1e-9 * p.materials["contact_z"].E
    _, M = m.matrices(p)
    _, M0 = ArmModel.of_subject(subject(who), mesh_size=COARSE, elbow_angle_deg=elbow).matrices(p)
    assert abs(M - M0).max() < 1e-15  # massless


def _direct(model, params, condition, f_hz, damping):
    """``(K + i w C - w^2 M) u = (1 + i w beta) K_c h`` on the free DOFs, solved per frequency."""
    K, M = model.matrices(params)
    Kc = contact_stiffness(model, params)
    h = handle_motion(model, model.layout.hand_axes()["z"])
    free = model.free_dofs(condition)
    rows = [model.sensor_dofs[p][c] for p, c in CHANNEL_PROBES.values()]
    out = []
    for f in f_hz:
        w = 2 * np.pi * f
        D = (K + 1j * w * (damping.alpha * M + damping.beta * K) - w**2 * M).tocsr()[free][:, free]
        u = np.zeros(model.basis.N, complex)
        u[free] = spla.spsolve(D.tocsc(), ((1 + 1j * w * damping.beta) * (Kc @ h))[free])
        out.append(u[rows])
    return np.array(out)


@pytest.mark.parametrize("condition", ["shoulder_motion", "fixed_shoulder"])
def test_the_reduced_contact_arm_equals_a_direct_frequency_domain_solve(contact_model, condition):
    p, d = default_parameters(), default_damping()
    data = BasisData(contact_model, p, condition, f_basis=1000.0, grip="contact")
    arm = ReducedArm(data, d, regions=tuple(CONTACT_REGIONS))
    f = np.array([1.0, 4.0, 12.0, 40.0, 150.0, 400.0])
    T = arm.transmissibility(Modification(), f)
    Td = _direct(contact_model, p, condition, f, d)
    assert np.max(np.abs(T - Td)) < 1e-4 * np.abs(Td).max()  # of the largest response
    # a softer z_h contact and a stiffer y_h one, on the same basis (its derivative vectors carry the change)
    mod = Modification(E_factor={"handle_contact_z": 0.3, "handle_contact_y": 2.5})
    mats = {**p.materials, "contact_z": dataclasses.replace(p.materials["contact_z"], E=0.3 * p.materials[
        "contact_z"].E), "contact_y": dataclasses.replace(p.materials["contact_y"], E=2.5 * p.materials["contact_y"].E)}
    Td2 = _direct(contact_model, dataclasses.replace(p, materials=mats), condition, f, d)
    assert np.max(np.abs(arm.transmissibility(mod, f) - Td2)) < 5e-3 * np.abs(Td2).max()


def test_a_stiff_contact_without_lateral_stiffness_is_the_palm_clamped_along_z(contact_model):
    """The penalty limit: k_z -> infinity and k_y -> 0 is the ``free_y`` grip (the palm moves with the handle
    along z_h and is free along y_h); at 1e10 N/m and 1e-3 N/m the transmissibilities agree to 1e-3 (the
    penalty's error)."""
    p = default_parameters()
    mats = {**p.materials, "contact_z": dataclasses.replace(p.materials["contact_z"], E=1e10),
            "contact_y": dataclasses.replace(p.materials["contact_y"], E=1e-3)}
    stiff = Parameters(mats, allow_out_of_range=True)
    f = np.array([2.0, 10.0, 35.0, 120.0, 400.0])
    d = default_damping()
    clamped = ArmModel.of_subject(subject("mean"), mesh_size=COARSE, support=True)
    T0 = ReducedArm(BasisData(clamped, stiff, "shoulder_motion", f_basis=1000.0, grip="free_y"),
                    d).transmissibility(Modification(), f)
    T1 = ReducedArm(BasisData(contact_model, stiff, "shoulder_motion", f_basis=1000.0, grip="contact"),
                    d).transmissibility(Modification(), f)
    assert np.max(np.abs(T1 - T0) / np.abs(T0).max(axis=0)) < 1e-3


def test_the_contact_grip_needs_a_contact_model_and_the_driving_point_refuses_it(arm_model, params):
    from handarm.fem.base_excitation import palm_partition
    from handarm.fem.driving_point import driving_points

    with pytest.raises(ParameterError, match="contact=True"):
        palm_partition(arm_model, "shoulder_motion", "contact")
    with pytest.raises(ParameterError, match="grip"):
        driving_points(arm_model, params, "shoulder_motion", [10.0], grip="contact")


def test_a_variant_with_the_contact_and_sensor_masses_reads_back(tmp_path):
    from handarm.fem.variant import Variant, load_variant

    v = Variant("c", default_parameters(), "shoulder_motion", "contact", True, "table4:wrist+elbow",
                sensor_masses={"wrist": 0.012, "shoulder": 0.02})
    path = tmp_path / "c.toml"
    path.write_text(v.to_toml())
    back = load_variant(path)
    assert back.contact and back.sensor_masses == pytest.approx({"wrist": 0.012, "shoulder": 0.02})
    assert back.key == v.key
    path.write_text(v.to_toml().replace("wrist = 0.012", "knee = 0.012"))
    with pytest.raises(DataFileError, match="knee"):
        load_variant(path)
    path.write_text(v.to_toml().replace("wrist = 0.012", "wrist = -1"))
    with pytest.raises(DataFileError, match="sensor_masses.wrist"):
        load_variant(path)


def test_a_variant_keeps_its_wobbling_masses_and_a_step_that_cannot_build_them_says_so(tmp_path, arm_mesh):
    """``segment_mounts`` (soft tissue wobbling on a segment's bone) go to the file and back; a bad entry names
    it; the modal and harmonic steps, which cannot build them, refuse the variant by name."""
    from handarm.fem.mount import Mount
    from handarm.fem.variant import Variant, load_variant, variant_inputs

    v = Variant("w", default_parameters(), "shoulder_motion", "free_y", True,
                segment_mounts=(("forearm", 0.5, Mount(0.19, 40.0, 0.3)),))
    path = tmp_path / "w.toml"
    path.write_text(v.to_toml())
    back = load_variant(path)
    assert back.segment_mounts == v.segment_mounts and back.key == v.key
    assert back.key != Variant("w", default_parameters(), "shoulder_motion", "free_y", True).key
    path.write_text(v.to_toml().replace('segment = "forearm"', 'segment = "thigh"'))
    with pytest.raises(DataFileError, match="segment_mounts"):
        load_variant(path)
    path.write_text(v.to_toml().replace("f_hz = 40", "f_hz = -40"))
    with pytest.raises(DataFileError, match=r"segment_mounts\[0\].*f_hz"):
        load_variant(path)
    path.write_text(v.to_toml())
    with pytest.raises(ParameterError, match="wobbling"):
        variant_inputs(arm_mesh, path)


def test_a_variant_keeps_its_damping_floor_and_the_loop_tells_dampings_apart(tmp_path):
    """The slow modes' damping ratio goes to the file and back into the model's damping; a bad one names the entry;
    the loop's cache of resonance lists keys on the damping (two modifications that differ only there are two
    evaluations)."""
    from handarm.analysis.fidelity import candidates as lc
    from handarm.analysis.fidelity import loop as fl
    from handarm.fem.reduced import Modification
    from handarm.fem.system import FlooredRayleigh
    from handarm.fem.variant import Variant, load_variant

    v = Variant("d", default_parameters(), "shoulder_motion", "free_y", True, damping_floor_zeta=0.12)
    path = tmp_path / "d.toml"
    path.write_text(v.to_toml())
    back = load_variant(path)
    d = back.damping()
    assert isinstance(d, FlooredRayleigh) and d.floor_zeta == 0.12 and d.floor_hz == 12.0 and back.key == v.key
    assert d.zeta(3.0) == 0.12 and d.zeta(100.0) == pytest.approx(default_damping().zeta(100.0))
    path.write_text(v.to_toml().replace("damping_floor_zeta = 0.12", "damping_floor_zeta = 1.5"))
    with pytest.raises(DataFileError, match="floor_zeta"):
        load_variant(path)
    capped = Variant("c", default_parameters(), "shoulder_motion", "free_y", True, damping_floor_zeta=0.12,
                     damping_cap_zeta=0.03)
    path.write_text(capped.to_toml())
    back = load_variant(path)
    assert back.key == capped.key != v.key and back.damping().zeta(400.0) == 0.03 and back.damping().zeta(3.0) == 0.12
    path.write_text(capped.to_toml().replace("damping_cap_zeta = 0.03", "damping_cap_zeta = 2"))
    with pytest.raises(DataFileError, match="damping_cap_zeta"):
        load_variant(path)

    class Counting:
        calls = 0

        def transmissibility(self, mod, f):
            Counting.calls += 1
            return np.ones((f.size, 6), complex)

    from handarm.geometry.layout import JOINT_REGIONS, MUSCLE_REGIONS

    regions = [*JOINT_REGIONS, *MUSCLE_REGIONS, "trunk"]
    (c,) = [c for c in lc.candidates(regions, np.ones(len(regions))) if c.kind == "damping"]
    cache: dict = {}
    for mod in (Modification(), c.apply(Modification(), 0.12), c.apply(Modification(), 0.12)):
        fl.cached_rows(Counting(), mod, cache)
    assert Counting.calls == 2


def test_a_banded_trunk_variant_reads_back_and_is_meshed_with_its_bands(tmp_path, arm_mesh):
    """``trunk_bands`` goes to the file and back; on a mesh without bands the variant's model is the same subject
    and element sizes meshed with the lumbar and shoulder-girdle bands, which a variant's parameters may then
    name; a flag that is no boolean names the entry."""
    from handarm.fem.variant import Variant, load_variant, variant_model
    from handarm.geometry.layout import TRUNK_BAND_REGIONS

    v = Variant("b", default_parameters(), "shoulder_motion", "free_y", True, trunk_bands=True)
    path = tmp_path / "b.toml"
    path.write_text(v.to_toml())
    back = load_variant(path)
    assert back.trunk_bands and back.key == v.key and back.key != Variant("b", default_parameters(), grip="free_y",
                                                                            support=True).key
    plain = ArmModel.from_file(arm_mesh, support=True)
    banded = variant_model(arm_mesh, back)
    assert set(TRUNK_BAND_REGIONS) <= set(banded.regions) and not set(TRUNK_BAND_REGIONS) & set(plain.regions)
    assert banded.supported and banded.layout.subject == plain.layout.subject
    # the bands and the core together are the block: its mass to rounding, on a mesh of the same sizes
    mass = {m: m.matrices(default_parameters())[1].sum() / 2 for m in (plain, banded)}
    assert mass[banded] == pytest.approx(mass[plain], rel=1e-6)
    path.write_text(v.to_toml().replace("trunk_bands = true", "trunk_bands = 1"))
    with pytest.raises(DataFileError, match="trunk_bands"):
        load_variant(path)


def test_a_variant_with_a_sensor_mount_reads_back_and_the_modal_step_refuses_it(tmp_path, arm_mesh, capsys):
    """A mount is a resonance of the measuring chain: the variant keeps it, the fidelity step scores it, the modal
    step says why it will not use it (never ignores it silently)."""
    from handarm.cli import main
    from handarm.fem.mount import Mount
    from handarm.fem.variant import Variant, load_variant

    v = Variant("m", default_parameters(), sensor_mounts={"elbow": Mount(0.0095, 340.0, 0.2)})
    path = tmp_path / "m.toml"
    path.write_text(v.to_toml())
    back = load_variant(path)
    assert back.sensor_mounts == {"elbow": Mount(0.0095, 340.0, 0.2)} and back.key == v.key
    path.write_text(v.to_toml().replace("zeta = 0.2", "damping = 0.2"))
    with pytest.raises(DataFileError, match="sensor_mounts.elbow"):
        load_variant(path)
    path.write_text(v.to_toml().replace("f_hz = 340", "f_hz = -340"))
    with pytest.raises(DataFileError, match="mount.f_hz"):
        load_variant(path)
    path.write_text(v.to_toml())
    assert main(["modal", "--mesh", str(arm_mesh), "--variant", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "measuring chain" in capsys.readouterr().err


def test_the_loop_recovers_a_known_contact_and_reports_a_sensor_mass_unidentifiable(contact_model):
    """A table made by a known variant (contact 4x softer along z_h; resonances within +-3 % per location and
    axis): the loop, started from the base contact model, names the contact first, within one grid step. A
    strapped sensor (3-30 g on a limb of kilograms) moves no natural frequency by the 5 % slack: unidentifiable
    from resonance tables, and reported so."""
    from handarm.analysis.fidelity import candidates as lc
    from handarm.analysis.fidelity import loop as fl

    p = default_parameters()
    lib = lc.candidates(contact_model.region_names, contact_model.weights(p)[0])
    arm = ReducedArm(BasisData(contact_model, p, "shoulder_motion", f_basis=1000.0, grip="contact"),
                     default_damping(), regions=lc.varied_regions(contact_model.region_names,
                                                                  contact_model.weights(p)[0]))
    rows = fl.model_rows(arm, Modification(E_factor={"handle_contact_z": 0.25}))
    table = {g: [(0.97 * f, 1.03 * f) for f in fs] for g, fs in rows.items()}
    steps = fl.closed_loop(arm, table, max_steps=1).steps
    assert steps[0].candidate == "contact_z" and steps[0].accepted
    c = next(c for c in lib if c.name == "contact_z")
    step = (c.high / c.low) ** (1 / (fl.N_GRID - 1))
    assert 0.25 / step < steps[0].value < 0.25 * step
    ident = {r["candidate"]: r for r in fl.identifiability(arm)}
    assert ident["contact_z"]["identifiable"]
    assert not any(ident[f"sensor_mass@{loc}"]["identifiable"] for loc in lc.LOCATIONS)


def test_point_masses_at_a_sensor_lower_each_mode_as_first_order_perturbation_says(arm_model, params):
    """``d lambda = -lambda m |phi_s|^2`` for a mass-normalised mode and a small mass m at the sensor node."""
    from handarm.fem.modal import modal_analysis
    from handarm.geometry.sensors import LOCATION_PROBES

    base = modal_analysis(arm_model.system(params, "shoulder_motion"), 8)
    heavy = modal_analysis(arm_model.system(params, "shoulder_motion", masses={"wrist": 0.002}), 8)
    free = arm_model.free_dofs("shoulder_motion")
    index = {int(d): i for i, d in enumerate(free)}
    rows = [index[d] for d in arm_model.sensor_dofs[LOCATION_PROBES["wrist"]]]
    predicted = -base.eigenvalues * 0.002 * np.sum(base.shapes[rows] ** 2, axis=0)
    change = heavy.eigenvalues - base.eigenvalues
    assert np.all(change <= 1e-9 * base.eigenvalues)
    np.testing.assert_allclose(change, predicted, rtol=0.05, atol=1e-6 * base.eigenvalues.max())
    with pytest.raises(ParameterError, match="knee"):
        arm_model.system(params, "shoulder_motion", masses={"knee": 0.01})


def test_the_modal_step_reads_a_variant_file(tmp_path, arm_mesh, capsys):
    """``handarm modal --variant``: the variant's structure, parameters and sensor masses, the same modes as the
    library gives for them; ``--params`` with ``--variant`` is refused. A contact variant has no out-of-plane
    results in the modal and harmonic steps, and an earlier run's are removed."""
    from handarm.cli import main
    from handarm.core.io import read_csv
    from handarm.fem.modal import modal_analysis
    from handarm.fem.variant import Variant

    v = Variant("v", default_parameters(), "shoulder_motion", "contact", True, "nothing",
                sensor_masses={"elbow": 0.02})
    path = tmp_path / "v.toml"
    path.write_text(v.to_toml())
    out = tmp_path / "modal"
    (out / "shoulder_motion").mkdir(parents=True)
    (out / "shoulder_motion" / "out_of_plane_modes.csv").write_text("an earlier run's\n")
    assert main(["modal", "--mesh", str(arm_mesh), "--variant", str(path), "--n-modes", "6", "--out", str(out)]) == 0
    # the out-of-plane arm holds the palm in the grip: not this contact variant's, and an earlier run's is gone
    assert "not computed" in json.loads((out / "timing.json").read_text())["out_of_plane"]
    assert not (out / "shoulder_motion" / "out_of_plane_modes.csv").exists()
    harm = tmp_path / "harmonic"  # the harmonic step likewise: no x_h results, an earlier run's removed
    (harm / "fixed_shoulder").mkdir(parents=True)
    (harm / "fixed_shoulder" / "resonances_x.csv").write_text("an earlier run's\n")
    assert main(["harmonic", "--mesh", str(arm_mesh), "--variant", str(path), "--band", "5", "100", "--n", "30",
                 "--out", str(harm)]) == 0
    assert (harm / "fixed_shoulder" / "resonances.csv").exists()
    assert not list(harm.glob("*/*_x.*"))
    got = [float(r["frequency_hz"]) for r in read_csv(out / "shoulder_motion" / "modes.csv")]
    model = ArmModel.from_file(arm_mesh, support=True, contact=True)
    want = modal_analysis(model.system(v.params, "shoulder_motion", masses={"elbow": 0.02}), 6).frequencies_hz
    np.testing.assert_allclose(got, want, rtol=1e-5)  # modes.csv keeps 6 digits
    assert main(["modal", "--mesh", str(arm_mesh), "--variant", str(path), "--params", "default",
                 "--out", str(out)]) == 2
    assert "--params or --variant" in capsys.readouterr().err


def test_the_virtual_lab_builds_a_variant_as_the_reduced_arm_does(tmp_path):
    """A loop-style variant (on the support, palm free along y_h, the damping floor, a strapped sensor's mass and a
    sensor on a compliant mount) in the virtual laboratory: its pole-residue transmissibility equals the reduced
    arm's of the same variant (the fidelity step's path) within 1 % of each channel's peak, 2-300 Hz, and differs
    from that arm without the strapped sensors by more; ``handarm simulate --variant`` records it in the ground
    truth apart from the injected effects, and refuses what the lab cannot build by name."""
    import json

    from handarm.core.errors import ParameterError
    from handarm.fem.materials import default_parameters
    from handarm.fem.mount import Mount
    from handarm.fem.reduced import Modification, ReducedArm
    from handarm.fem.reduced_basis import BasisData
    from handarm.fem.variant import Variant, variant_subject_model
    from handarm.geometry.anthropometry import subject
    from handarm.lab.dataset import variant_lab_arm
    from handarm.steps.lab import simulate_step

    p = default_parameters()
    v = Variant("loop_like", p, "shoulder_motion", "free_y", support=True, damping_floor_zeta=0.147,
                sensor_masses={"wrist": 0.012}, sensor_mounts={"elbow": Mount(0.0095, 150.0, 0.2)})
    model = variant_subject_model(v, subject("mean"), mesh_size=0.03)
    assert model.supported
    f = np.geomspace(2.0, 300.0, 600)
    lab = np.abs(variant_lab_arm(model, v, f_modes=600.0).frf(f))
    arm = ReducedArm(BasisData(model, p, v.condition, f_basis=600.0, grip=v.grip), v.damping())
    T = arm.transmissibility(Modification(masses=dict(v.sensor_masses), mounts=dict(v.sensor_mounts)), f)
    peak = np.abs(T).max(axis=0)
    assert np.max(np.abs(lab - np.abs(T)) / peak) < 0.01
    bare = np.abs(arm.transmissibility(Modification(), f))  # the same arm without the strapped sensors
    assert np.max(np.abs(lab - bare) / peak) > 0.05

    path = tmp_path / "loop_like.toml"
    path.write_text(v.to_toml())
    simulate_step(tmp_path / "set", variant=path, n_subjects=1, n_reps=1, duration_s=2.0, mesh_size=0.03,
                  f_modes=300.0, progress=False)
    truth = json.loads((tmp_path / "set" / "truth.json").read_text())
    assert truth["variant"]["name"] == "loop_like" and truth["effects"] == []
    assert (truth["condition"], truth["parameters"]) == ("shoulder_motion", "loop_like")
    with pytest.raises(ParameterError, match="params"):
        simulate_step(tmp_path / "x", variant=path, params="calibrated_shoulder_motion")
    path.write_text(Variant("touching", p, grip="contact").to_toml())
    with pytest.raises(ParameterError, match="contact grip"):
        simulate_step(tmp_path / "x", variant=path)
    assert not (tmp_path / "x").exists()


def test_a_variant_observed_by_oma_shows_its_own_modes_and_is_scored_in_or_out_of_sample():
    """OMA-ARMA on a variant's virtual-lab record (the subjects' method for Table 5's OMA column) finds modes of
    that variant's arm: at least three within 2 % of its poles; the step's labels say which Table 5 column a
    variant's fit has seen, and each record is scored with its chance levels."""
    from handarm.core.reference import table5_column
    from handarm.fem.materials import default_parameters
    from handarm.fem.variant import Variant, variant_subject_model
    from handarm.geometry.anthropometry import subject
    from handarm.lab.dataset import variant_lab_arm
    from handarm.lab.observed import observed_modes
    from handarm.steps.fidelity_observed import in_sample, score_records

    v = Variant("v", default_parameters(), "shoulder_motion", "free_y", support=True, damping_floor_zeta=0.147)
    (found,) = observed_modes(v, subject("mean"), mesh_size=0.03, seeds=(1,), duration_s=20.0, f_modes=600.0)
    model = variant_subject_model(v, subject("mean"), mesh_size=0.03)
    poles = np.abs(variant_lab_arm(model, v, f_modes=600.0).mu) / (2 * np.pi)
    assert sum(np.min(np.abs(poles / f - 1)) < 0.02 for f in found) >= 3, found
    assert in_sample("table5_oma", "oma_arma_hz") and not in_sample("table5_oma", "measured_transmissibility_hz")
    assert in_sample("table4:wrist+elbow", "measured_transmissibility_hz")
    assert not in_sample("table4:wrist+elbow", "oma_arma_hz")
    oma = list(table5_column("oma_arma_hz"))
    s = score_records([oma, [f * 1.3 for f in oma]], "oma_arma_hz")
    assert (s["matched_max"], s["n_measured"]) == (17, 17) and s["matched_min"] < 8
    assert s["records"][0]["p_chance"] < 0.01 and s["records"][0]["shift"]["p_shift"] < 0.01
