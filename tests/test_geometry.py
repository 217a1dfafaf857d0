"""Geometry: layout dimensions, gmsh physical groups, and clear errors for bad input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from handarm.core.errors import DataFileError, ParameterError
from handarm.geometry.anthropometry import load_subject, resolve_subject, subject
from handarm.geometry.arm import build_mesh
from handarm.geometry.layout import Anatomy, build_layout

EXPECTED_REGIONS = {
    "trunk", "shoulder_joint", "elbow_joint", "wrist_joint",
    "upper_arm_cortical", "upper_arm_trabecular", "upper_arm_marrow", "upper_arm_muscle",
    "forearm_cortical", "forearm_trabecular", "forearm_marrow", "forearm_muscle",
    "palm_trabecular", "palm_muscle",
}
SENSORS = {f"{loc}_{t}" for loc in ("Palm", "Wrist", "Elbow", "Shoulder") for t in ("b", "m")}


def test_mean_subject_is_table1_mean():
    s = subject("mean")
    assert s.forearm_length == pytest.approx(0.26)
    assert s.upper_arm_length == pytest.approx(0.285)
    assert s.wrist_width == pytest.approx(0.055)


def test_layout_lengths_follow_table1(layout):
    s = layout.subject
    xs = np.concatenate([r.polygon[:, 0] for r in layout.regions if r.segment != "trunk"])
    palm = 0.56 * s.hand_length
    assert xs.max() == pytest.approx(s.upper_arm_length + s.forearm_length + palm, rel=1e-12)
    # widths at the elbow and wrist
    fa = layout.region("forearm_muscle").polygon
    assert np.ptp(fa[:, 1]) == pytest.approx(s.forearm_width)
    assert set(layout.sensors) == SENSORS


def test_segment_thickness_gives_dempster_mass(layout):
    """Thickness x area x Dempster density = Dempster's segment mass (Winter 2009, Table 4.1)."""
    ua = layout.region("upper_arm_muscle")
    assert layout.thickness["upper_arm"] * ua.area * 1070 == pytest.approx(0.028 * layout.subject.weight)


def test_mesh_has_every_named_group(arm_mesh):
    import meshio

    m = meshio.read(arm_mesh)
    names = set(m.cell_sets)
    assert EXPECTED_REGIONS <= names
    assert {"pelvis", "palm_contact"} <= names
    assert SENSORS <= names


def test_bent_arm_meshes(tmp_path):
    layout = build_layout(subject("mean"), elbow_angle_deg=90)
    path = build_mesh(layout, tmp_path / "bent.msh", mesh_size=0.02, wall_elements=1)
    from handarm.fem.model import ArmModel

    model = ArmModel.from_file(path)  # checks the partition and that all sensors are mesh nodes
    # At 90 deg the palm end is above the elbow: the forearm points along +y.
    palm = np.array(layout.palm_edge).mean(axis=0)
    assert palm[1] > 0.2 and abs(palm[0] - layout.subject.upper_arm_length) < 0.1
    assert set(model.sensor_dofs) == SENSORS


@pytest.mark.parametrize("field", ["upper_arm_length", "forearm_length", "wrist_width"])
def test_negative_length_is_refused(field):
    with pytest.raises(ParameterError, match=field):
        subject("mean").replace(**{field: -0.1})


def test_bone_wider_than_limb_is_refused():
    with pytest.raises(ParameterError, match="humerus_diameter"):
        build_layout(subject("mean"), anatomy=Anatomy(humerus_diameter=0.09))
    with pytest.raises(ParameterError, match="radius_diameter"):
        build_layout(subject("mean").replace(wrist_width=0.03))


@pytest.mark.parametrize("angle", [45.0, 200.0, float("nan")])
def test_elbow_angle_out_of_range(angle):
    with pytest.raises(ParameterError, match="elbow_angle_deg"):
        build_layout(subject("mean"), elbow_angle_deg=angle)


def test_unknown_subject():
    with pytest.raises(ParameterError, match="subject"):
        resolve_subject("giant")


def test_subject_toml(tmp_path):
    p = tmp_path / "me.toml"
    p.write_text('name = "me"\nforearm_length = 27.0\n')
    s = load_subject(p)
    assert s.forearm_length == pytest.approx(0.27) and s.upper_arm_length == pytest.approx(0.285)
    p.write_text("forearm_length = -3\n")
    with pytest.raises(ParameterError, match="forearm_length"):
        load_subject(p)
    p.write_text("shoe_size = 44\n")
    with pytest.raises(DataFileError, match="shoe_size"):
        load_subject(p)


def test_bad_mesh_size_writes_nothing(tmp_path, layout):
    with pytest.raises(ParameterError, match="mesh_size"):
        build_mesh(layout, tmp_path / "x.msh", mesh_size=-1.0)
    with pytest.raises(ParameterError, match="mesh_size"):
        build_mesh(layout, tmp_path / "x.msh", mesh_size=0.0)
    assert list(tmp_path.iterdir()) == []


def test_anatomy_fractions_checked():
    with pytest.raises(ParameterError, match="trabecular_end_fraction"):
        Anatomy(trabecular_end_fraction=0.6)
    with pytest.raises(ParameterError, match="joint_band"):
        dataclasses.replace(Anatomy(), joint_band=0.0)


@pytest.mark.parametrize("name", ["low", "mean", "high"])
def test_banded_trunk_meshes_for_every_subject_and_posture(tmp_path, name):
    """The banded trunk (stiff core, lumbar and shoulder-girdle bands) meshes for the low, mean and high subjects
    at elbow 90 and 180 deg, each band a named region of its documented size inside the trunk block."""
    from handarm.fem.model import ArmModel
    from handarm.geometry.layout import TRUNK_BAND_REGIONS

    a = Anatomy(trunk_bands=True)
    for angle in (90.0, 180.0):
        layout = build_layout(subject(name), elbow_angle_deg=angle, anatomy=a)
        model = ArmModel.from_file(build_mesh(layout, tmp_path / f"{name}_{angle:g}.msh", mesh_size=0.02))
        areas = model.region_areas()
        trunk = layout.region("trunk").polygon
        depth, length = np.ptp(trunk[:, 0]), np.ptp(trunk[:, 1])
        assert set(TRUNK_BAND_REGIONS) <= set(model.region_names)
        assert areas["lumbar_band"] == pytest.approx(depth * a.lumbar_band_fraction * length, rel=1e-6)
        assert areas["shoulder_girdle"] == pytest.approx(a.girdle_depth * (a.scapula_height + a.shoulder_cap),
                                                         rel=1e-6)
        assert areas["trunk"] + areas["lumbar_band"] + areas["shoulder_girdle"] == pytest.approx(depth * length)
    with pytest.raises(ParameterError, match="girdle_depth"):
        build_layout(subject(name), anatomy=Anatomy(trunk_bands=True, girdle_depth=0.2))


def test_banded_trunk_of_trunk_material_is_the_trunk_block(params):
    """With the bands made of the trunk's material the model is the block's (first 6 frequencies of both
    conditions within 0.5 %): the fixed shoulder clamps the bands with the trunk."""
    from handarm.fem.modal import modal_analysis
    from handarm.fem.model import ArmModel

    block = ArmModel.of_subject(subject("mean"), mesh_size=0.02)
    banded = ArmModel.of_layout(build_layout(subject("mean"), anatomy=Anatomy(trunk_bands=True)), mesh_size=0.02)
    for c in ("fixed_shoulder", "shoulder_motion"):
        f0, f1 = (modal_analysis(m.system(params, c), 6).frequencies_hz for m in (block, banded))
        np.testing.assert_allclose(f1, f0, rtol=5e-3)
