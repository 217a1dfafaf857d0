"""The 2D hand-arm layout: named material regions as polygons, sensor points and boundary edges.

This module is pure geometry (numpy only): it turns a :class:`~handarm.geometry.anthropometry.Subject` and a few
anatomical parameters into a :class:`Layout`, which :mod:`handarm.geometry.arm` hands to gmsh. Keeping it free of
gmsh makes every dimension testable and every input checkable before anything is written.

Coordinates (the paper's ANSYS x and y)
---------------------------------------
``x`` is the ISO 5349-1 ``z_h`` axis, along the extended arm from the shoulder towards the hand; ``y`` is ``y_h``.
The shoulder joint's proximal face (the glenoid side) is at ``x = 0`` and the arm's long axis is ``y = 0``.
The trunk (spine, scapula, abdomen lumped, as in the paper's Fig. 1) is a block behind the shoulder, ``x < 0``,
reaching down (``-y``) to the pelvis edge, where the ``shoulder_motion`` model is clamped.

What the plane means for the road-breaker posture
-------------------------------------------------
The paper notes that road-breaker operators hold about 155 deg at the elbow with about 30 deg of shoulder
abduction, and models the extended arm (180 deg, no abduction) as the closest measured posture. A 2D model cannot
represent abduction (a rotation out of its plane); here abduction is neglected, exactly as in the paper, and the
elbow angle is a parameter so that the 155 deg flexion can be meshed. The bent posture (90 deg, the lumped
glove-arm model's posture) meshes too.

Joints: how bone-to-bone contact is represented in a linear model
-----------------------------------------------------------------
The paper says the bones are in contact at the joints and held together by muscles/tissues. A linear model cannot
open, close or slide a contact. Under the 50 N push and 30 N grip of the experiment the joints stay closed, so the
linearisation about that preloaded state is a *bonded* interface. Each joint (shoulder, elbow, wrist) is therefore a
thin band of joint tissue across the limb, bonded to the bone ends and to the muscle on both sides: it lumps the
articular cartilage of both bone ends, the capsule and ligaments and the muscle crossing the joint into one soft,
isotropic layer. Its stiffness (material ``joint``) sets the low "rigid rotation" modes of the paper's Table 3
(8.2 Hz about the fixed shoulder, 39 Hz at the elbow); the paper's model has the same kind of compliance (its first
fixed-shoulder mode is a rigid rotation about the shoulder, which a bonded, uniformly stiff arm cannot produce).

Anatomical dimensions that Table 1 does not give are set in :class:`~handarm.geometry.anatomy.Anatomy` with their
sources; sensor names are owned by :mod:`handarm.geometry.sensors`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from handarm.core.errors import DataFileError, ParameterError, require_positive
from handarm.geometry.anatomy import (
    REFERENCE_FOREARM_LENGTH,
    REFERENCE_UPPER_ARM_LENGTH,
    Anatomy,
)
from handarm.geometry.anthropometry import Subject
from handarm.geometry.polygons import area, convex_hull, outline, rect, rotate, width_at
from handarm.geometry.sensors import LOCATIONS, TISSUES, probe_name
from handarm.geometry.trunk import trunk_and_thickness, trunk_bands

#: Region names the model's effects and candidates refer to (each a named physical group of the mesh).
JOINT_REGIONS = ("wrist_joint", "elbow_joint", "shoulder_joint")
MUSCLE_REGIONS = ("palm_muscle", "forearm_muscle", "upper_arm_muscle")
#: The compliant bands of a banded trunk (``Anatomy(trunk_bands=True)``).
TRUNK_BAND_REGIONS = ("lumbar_band", "shoulder_girdle")
#: Body segments, distal first: the units in which absorbed power is reported (every region has one).
SEGMENTS = ("palm", "wrist", "forearm", "elbow", "upper_arm", "shoulder", "trunk")
#: Tissue classes of absorbed power: the marrow canal counts as bone (it is inside the bone, moving with it).
TISSUE_CLASSES = ("bone", "muscle", "joint", "trunk")


@dataclass(frozen=True)
class Region:
    """One material region: a polygon (N x 2, counter-clockwise) with its physical-group name.

    ``priority`` resolves overlaps when gmsh fragments the regions: where two polygons overlap, the piece
    belongs to the higher priority (bone inside muscle, marrow inside cortical bone). Several polygons may share a
    name (a long bone's two trabecular ends): they are one region.
    """

    name: str
    material: str
    segment: str
    polygon: np.ndarray
    thickness: float
    priority: int = 0

    @property
    def area(self) -> float:
        """Polygon area (shoelace formula)."""
        return area(self.polygon)


def tissue_class(region: Region) -> str:
    """The tissue class (:data:`TISSUE_CLASSES`) of a region, from its material and name."""
    if region.material == "joint" or region.material == "trunk":
        return region.material
    if region.material.endswith("_bone") or region.name.endswith("_marrow"):
        return "bone"
    return "muscle"


@dataclass(frozen=True)
class Layout:
    """Everything gmsh needs to build the arm, and everything later steps need to know about it."""

    subject: Subject
    elbow_angle_deg: float
    regions: tuple[Region, ...]
    sensors: dict[str, tuple[float, float]]
    pelvis_edge: tuple[tuple[float, float], tuple[float, float]]
    palm_edge: tuple[tuple[float, float], tuple[float, float]]
    shoulder_point: tuple[float, float]
    thickness: dict[str, float] = field(default_factory=dict)

    def region(self, name: str) -> Region:
        """The first polygon of region ``name``."""
        for r in self.regions:
            if r.name == name:
                return r
        raise ParameterError("region", f"unknown region {name!r}; known: {self.region_names}")

    @property
    def region_names(self) -> list[str]:
        """Region names, each once, in layout order."""
        return list(self.by_name)

    def hand_axes(self) -> dict[str, np.ndarray]:
        """Unit vectors of the ISO 5349-1 hand axes in model coordinates: ``y_h`` along the palm-contact edge
        (the handle's axis), ``z_h`` normal to it, pointing distally (the model's x at 180 deg)."""
        (x0, y0), (x1, y1) = self.palm_edge
        y = np.array([x1 - x0, y1 - y0]) / np.hypot(x1 - x0, y1 - y0)
        z = np.array([y[1], -y[0]])
        return {"z": np.where(np.abs(z) < 1e-12, 0.0, z), "y": np.where(np.abs(y) < 1e-12, 0.0, y)}

    @property
    def by_name(self) -> dict[str, Region]:
        """``name -> Region`` (the first polygon of each name: material, segment and thickness are per name)."""
        out: dict[str, Region] = {}
        for r in self.regions:
            out.setdefault(r.name, r)
        return out

    def to_dict(self) -> dict:
        """JSON-serialisable description (written beside the mesh; :meth:`from_dict` reads it back)."""
        return {
            "subject": dataclasses.asdict(self.subject),
            "elbow_angle_deg": self.elbow_angle_deg,
            "regions": [{"name": r.name, "material": r.material, "segment": r.segment, "thickness": r.thickness,
                         "priority": r.priority, "polygon": r.polygon.tolist()} for r in self.regions],
            "sensors": {k: list(v) for k, v in self.sensors.items()},
            "pelvis_edge": [list(p) for p in self.pelvis_edge],
            "palm_edge": [list(p) for p in self.palm_edge],
            "shoulder_point": list(self.shoulder_point),
            "thickness": self.thickness,
        }

    @classmethod
    def from_dict(cls, d: dict, source: str = "layout") -> Layout:
        """The layout written by :meth:`to_dict`; a missing or malformed field raises
        :class:`~handarm.core.errors.DataFileError` naming ``source`` and the field."""
        def point(v, key):
            a = np.asarray(v, float)
            if a.shape != (2,):
                raise ValueError(f"{key} must be a point (x, y)")
            return (float(a[0]), float(a[1]))

        try:
            regions = tuple(Region(str(r["name"]), str(r["material"]), str(r["segment"]),
                                   np.asarray(r["polygon"], float).reshape(-1, 2), float(r["thickness"]),
                                   int(r.get("priority", 0))) for r in d["regions"])
            return cls(subject=Subject(**d["subject"]), elbow_angle_deg=float(d["elbow_angle_deg"]),
                       regions=regions, sensors={str(k): point(v, f"sensor {k}") for k, v in d["sensors"].items()},
                       pelvis_edge=tuple(point(p, "pelvis_edge") for p in d["pelvis_edge"]),
                       palm_edge=tuple(point(p, "palm_edge") for p in d["palm_edge"]),
                       shoulder_point=point(d["shoulder_point"], "shoulder_point"),
                       thickness={str(k): float(v) for k, v in d.get("thickness", {}).items()})
        except KeyError as exc:
            raise DataFileError(source, f"layout has no field {exc}") from None
        except (TypeError, ValueError, AttributeError) as exc:
            raise DataFileError(source, f"malformed layout ({exc})") from None


def _long_bone(prefix: str, segment: str, x0: float, x1: float, yc: float, diameter: float, wall: float,
               end_fraction: float, thickness: float) -> list[Region]:
    """A long bone: trabecular ends, cortical mid-span with a marrow canal (2D section through its axis)."""
    length = x1 - x0
    xa, xb = x0 + end_fraction * length, x1 - end_fraction * length
    y0, y1 = yc - diameter / 2, yc + diameter / 2
    return [
        Region(f"{prefix}_trabecular", "trabecular_bone", segment, rect(x0, xa, y0, y1), thickness, 1),
        Region(f"{prefix}_trabecular", "trabecular_bone", segment, rect(xb, x1, y0, y1), thickness, 1),
        Region(f"{prefix}_cortical", "cortical_bone", segment, rect(xa, xb, y0, y1), thickness, 1),
        # The medullary canal holds (mostly yellow) marrow, a fat-rich soft tissue: lumped with muscle/tissue.
        Region(f"{prefix}_marrow", "muscle_tissue", segment, rect(xa, xb, y0 + wall, y1 - wall), thickness, 2),
    ]


# --- the arm -------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Frame:
    """Derived dimensions of one subject: bones scaled to its segment lengths, stations along x (= z_h)."""

    hum_d: float
    hum_w: float
    rad_d: float
    uln_d: float
    fa_wall: float
    gap: float
    g: float  # joint band
    x_sh1: float  # distal face of the shoulder band (glenoid at x = 0 -> humeral head)
    x_el0: float
    x_el1: float
    x_wr0: float
    x_wr1: float
    x_end: float  # palm end (metacarpo-phalangeal line, the handle)


def _frame(s: Subject, a: Anatomy) -> _Frame:
    """Scale the anatomy to the subject and check that it fits inside the measured limb (before anything is built)."""
    # Bones scale with the segment length relative to the mean subject (their sources are for an average adult).
    k_ua = s.upper_arm_length / REFERENCE_UPPER_ARM_LENGTH
    k_fa = s.forearm_length / REFERENCE_FOREARM_LENGTH
    g = a.joint_band
    palm_len = a.palm_length_ratio * s.hand_length
    x_el, x_wr = s.upper_arm_length, s.upper_arm_length + s.forearm_length  # elbow and wrist joint centres
    f = _Frame(hum_d=a.humerus_diameter * k_ua, hum_w=a.humerus_wall * k_ua, rad_d=a.radius_diameter * k_fa,
               uln_d=a.ulna_diameter * k_fa, fa_wall=a.forearm_bone_wall * k_fa, gap=a.interosseous_gap * k_fa, g=g,
               x_sh1=g, x_el0=x_el - g / 2, x_el1=x_el + g / 2, x_wr0=x_wr - g / 2, x_wr1=x_wr + g / 2,
               x_end=x_wr + palm_len)
    narrow_ua = min(s.upper_arm_width, s.elbow_width)
    if f.hum_d >= 0.9 * narrow_ua:
        raise ParameterError("humerus_diameter", f"bone ({f.hum_d * 100:.1f} cm) wider than 90 % of its limb "
                             f"(upper arm/elbow width {narrow_ua * 100:.1f} cm)")
    span = f.rad_d + f.gap + f.uln_d
    narrow_fa = min(s.elbow_width, s.forearm_width, s.wrist_width)
    if span >= 0.95 * narrow_fa:
        raise ParameterError("radius_diameter", f"radius + interosseous gap + ulna ({span * 100:.1f} cm) wider "
                             f"than 95 % of the forearm (narrowest width {narrow_fa * 100:.1f} cm)")
    if 2 * f.hum_w >= f.hum_d:
        raise ParameterError("humerus_wall", "two cortical walls are as wide as the humerus itself")
    if 2 * f.fa_wall >= min(f.rad_d, f.uln_d):
        raise ParameterError("forearm_bone_wall", "two cortical walls are as wide as the radius/ulna")
    for name, length in (("upper_arm_length", s.upper_arm_length), ("forearm_length", s.forearm_length)):
        if length <= 4 * g:
            raise ParameterError(name, f"segment ({length * 100:.1f} cm) too short for its joint bands")
    if palm_len <= 2 * g:
        raise ParameterError("hand_length", "palm too short for the wrist joint band")
    return f


def _outlines(s: Subject, f: _Frame) -> dict[str, np.ndarray]:
    """Muscle/tissue outlines of the upper arm, forearm and palm through Table 1's widths."""
    fa_max = f.x_el1 + 0.3 * (f.x_wr0 - f.x_el1)
    return {
        "upper_arm": outline([(f.x_sh1, s.upper_arm_width), (f.x_sh1 + 0.6 * (f.x_el0 - f.x_sh1), s.upper_arm_width),
                               (f.x_el0, s.elbow_width)]),
        "forearm": outline([(f.x_el1, s.elbow_width), (fa_max, s.forearm_width), (f.x_wr0, s.wrist_width)]),
        "palm": outline([(f.x_wr1, s.wrist_width), (f.x_wr1 + 0.3 * (f.x_end - f.x_wr1), s.hand_width_at_metacarpal),
                          (f.x_end, s.hand_width_at_metacarpal)]),
    }


def _distal(s: Subject, a: Anatomy, f: _Frame, outlines: dict, t: dict) -> tuple[list[Region], dict, np.ndarray]:
    """Forearm, wrist and palm built straight (before flexion), their sensors and the palm contact edge."""
    y_rad = f.gap / 2 + f.rad_d / 2
    y_uln = -(f.gap / 2 + f.uln_d / 2)
    fa, pa = outlines["forearm"], outlines["palm"]
    e = a.trabecular_end_fraction
    carpal = rect(f.x_wr1, f.x_wr1 + a.carpal_length_fraction * (f.x_end - f.x_wr1),
                   -a.carpal_width_fraction * s.wrist_width / 2, a.carpal_width_fraction * s.wrist_width / 2)
    regions = [
        Region("forearm_muscle", "muscle_tissue", "forearm", fa, t["forearm"]),
        *_long_bone("forearm", "forearm", f.x_el1, f.x_wr0, y_rad, f.rad_d, f.fa_wall, e, t["forearm"]),
        *_long_bone("forearm", "forearm", f.x_el1, f.x_wr0, y_uln, f.uln_d, f.fa_wall, e, t["forearm"]),
        Region("wrist_joint", "joint", "wrist", rect(f.x_wr0, f.x_wr1, -s.wrist_width / 2, s.wrist_width / 2),
               t["wrist"]),
        Region("palm_muscle", "muscle_tissue", "palm", pa, t["palm"]),
        Region("palm_trabecular", "trabecular_bone", "palm", carpal, t["palm"], 1),
    ]
    half = a.sensor_depth_fraction / 2
    x_palm_s = f.x_wr1 + 0.35 * (f.x_end - f.x_wr1)
    x_wrist_s = f.x_wr0 - 0.5 * e * (f.x_wr0 - f.x_el1)
    sensors = {probe_name("palm", "b"): (x_palm_s, 0.0),
               probe_name("palm", "m"): (x_palm_s, half * width_at(pa, x_palm_s)),
               probe_name("wrist", "b"): (x_wrist_s, y_rad),
               probe_name("wrist", "m"): (x_wrist_s, half * width_at(fa, x_wrist_s))}
    palm_edge = np.array([[f.x_end, -s.hand_width_at_metacarpal / 2], [f.x_end, s.hand_width_at_metacarpal / 2]])
    return regions, sensors, palm_edge


def _proximal(s: Subject, a: Anatomy, f: _Frame, outlines: dict, trunk: np.ndarray, t: dict):
    """Trunk, shoulder band, upper arm and humerus, with the elbow and shoulder sensors."""
    ua = outlines["upper_arm"]
    bands = [Region(name, "trunk", "trunk", poly, t["trunk"], 1) for name, poly in trunk_bands(a, trunk).items()]
    regions = [Region("trunk", "trunk", "trunk", trunk, t["trunk"]), *bands,
        Region("shoulder_joint", "joint", "shoulder", rect(0.0, f.x_sh1, -s.upper_arm_width / 2,
                                                            s.upper_arm_width / 2), t["upper_arm"]),
        Region("upper_arm_muscle", "muscle_tissue", "upper_arm", ua, t["upper_arm"]),
        *_long_bone("upper_arm", "upper_arm", f.x_sh1, f.x_el0, 0.0, f.hum_d, f.hum_w, a.trabecular_end_fraction,
                    t["upper_arm"]),
    ]
    half = a.sensor_depth_fraction / 2
    x_elbow_s = f.x_el0 - 0.5 * a.trabecular_end_fraction * (f.x_el0 - f.x_sh1)
    x_shoulder_s = f.x_sh1 + 0.5 * a.trabecular_end_fraction * (f.x_el0 - f.x_sh1)
    sensors = {probe_name("elbow", "b"): (x_elbow_s, 0.0),
               probe_name("elbow", "m"): (x_elbow_s, half * width_at(ua, x_elbow_s)),
               probe_name("shoulder", "b"): (x_shoulder_s, 0.0),
               probe_name("shoulder", "m"): (x_shoulder_s, half * width_at(ua, x_shoulder_s))}
    return regions, sensors


def build_layout(subject: Subject, *, elbow_angle_deg: float = 180.0, anatomy: Anatomy | None = None) -> Layout:
    """Lay out the 2D hand-arm-trunk model of the first paper for one subject.

    Parameters
    ----------
    subject
        Body measurements (Table 1 row or a user's own).
    elbow_angle_deg
        Included elbow angle: 180 is the extended arm of the paper, 90 the bent arm. Range [90, 180].
    anatomy
        Bone, joint and trunk dimensions not in Table 1 (defaults documented in :class:`Anatomy`).

    Returns
    -------
    Layout
        Region polygons, sensor points, the pelvis and palm-contact edges and the segment thicknesses.

    Raises
    ------
    ParameterError
        For an elbow angle outside [90, 180] deg, or bones or joints that do not fit inside their limb.
    """
    a, s = anatomy or Anatomy(), subject
    angle = float(elbow_angle_deg)
    if not np.isfinite(angle) or not 90.0 <= angle <= 180.0:
        raise ParameterError("elbow_angle_deg", f"must be within [90, 180] deg, got {elbow_angle_deg!r}")
    f = _frame(s, a)
    outlines = _outlines(s, f)
    trunk, thickness = trunk_and_thickness(s, a, outlines)
    regions, proximal_sensors = _proximal(s, a, f, outlines, trunk, thickness)
    distal, distal_sensors, palm_edge = _distal(s, a, f, outlines, thickness)

    # The distal part (forearm, wrist, palm) is flexed about the flexor-side corner of the elbow (the inner corner
    # of the humerus end face): at 180 deg the elbow joint is a straight band, when flexed it is the convex hull
    # of the two faces, the soft tissue filling the inside of the elbow.
    beta = np.deg2rad(180.0 - angle)
    pivot = (f.x_el0, s.elbow_width / 2)
    distal = [dataclasses.replace(r, polygon=rotate(r.polygon, pivot, beta)) for r in distal]
    distal_sensors = {k: tuple(rotate(np.array([v]), pivot, beta)[0]) for k, v in distal_sensors.items()}
    palm_edge = rotate(palm_edge, pivot, beta)
    faces = np.array([[f.x_el0, -s.elbow_width / 2], [f.x_el0, s.elbow_width / 2],
                      *rotate(np.array([[f.x_el1, -s.elbow_width / 2], [f.x_el1, s.elbow_width / 2]]), pivot, beta)])
    elbow = Region("elbow_joint", "joint", "elbow", convex_hull(faces), thickness["elbow"])

    sensors = {**distal_sensors, **proximal_sensors}
    sensors = {probe_name(loc, t): tuple(float(c) for c in sensors[probe_name(loc, t)])
               for loc in LOCATIONS for t in TISSUES}
    trunk_depth, trunk_len = -float(trunk[0, 0]), -float(trunk[0, 1])
    return Layout(subject=s, elbow_angle_deg=angle, regions=tuple(regions + [elbow, *distal]), sensors=sensors,
                  pelvis_edge=((-trunk_depth, -trunk_len), (0.0, -trunk_len)),
                  palm_edge=(tuple(map(float, palm_edge[0])), tuple(map(float, palm_edge[1]))),
                  shoulder_point=(f.g / 2, 0.0), thickness=thickness)


def cantilever_layout(length: float, depth: float, thickness: float = 1.0) -> Layout:
    """A plane-stress cantilever strip (clamped at ``x = 0``), built for verification by the same mesh and FE code.

    The clamp is the ``pelvis`` edge (``x = 0``) and the free end is the ``palm_contact`` edge, so every boundary
    condition and probe of the arm code path is exercised. One region, ``strip``, of material ``strip``.
    """
    from handarm.geometry.anthropometry import subject

    length, depth = require_positive("length", length), require_positive("depth", depth)
    thickness = require_positive("thickness", thickness)
    return Layout(subject=subject("mean"), elbow_angle_deg=180.0,
                  regions=(Region("strip", "strip", "strip", rect(0.0, length, -depth / 2, depth / 2), thickness),),
                  sensors={"tip": (length, 0.0), "mid": (length / 2, 0.0)},
                  pelvis_edge=((0.0, -depth / 2), (0.0, depth / 2)),
                  palm_edge=((length, -depth / 2), (length, depth / 2)), shoulder_point=(0.0, 0.0),
                  thickness={"strip": thickness})
