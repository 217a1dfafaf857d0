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

Anatomical dimensions that Table 1 does not give are set in :class:`Anatomy` with their sources.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from handarm.errors import ParameterError, require_positive
from handarm.geometry.anthropometry import Subject

#: Dempster's segment mass fractions of body mass and segment densities (kg/m^3), as tabulated by
#: D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed., Wiley 2009, Table 4.1.
SEGMENT_MASS_FRACTION = {"upper_arm": 0.028, "forearm": 0.016, "hand": 0.006, "trunk": 0.497}
SEGMENT_DENSITY = {"upper_arm": 1070.0, "forearm": 1130.0, "hand": 1160.0, "trunk": 1030.0}

ARM_SEGMENTS = ("upper_arm", "forearm", "palm")
JOINTS = ("shoulder", "elbow", "wrist")
#: Sensor locations of the paper's Fig. 1 and the tissue each probe sits on (Fig. 5 reads "Palm_b", "Palm_m", ...).
LOCATIONS = ("palm", "wrist", "elbow", "shoulder")
LOCATION_LABEL = {"palm": "X1", "wrist": "X2", "elbow": "X3", "shoulder": "X4"}
TISSUES = ("b", "m")


@dataclass(frozen=True)
class Anatomy:
    """Dimensions of the bones, joints and trunk that the anthropometric table does not give (SI units).

    Bone dimensions are for the mean subject and scale with the segment length of any other subject.

    Sources
    -------
    - Humerus mid-shaft diameter about 22 mm, cortical wall 4-6 mm: Gray's Anatomy, 41st ed. (2016), ch. 48;
      cortical thickness of the adult humeral shaft as measured radiographically (e.g. Mather et al., 2013,
      J Shoulder Elbow Surg 22:732, combined cortical thickness ~ 8-10 mm i.e. ~ 4.5 mm per wall).
    - Radius and ulna mid-shaft diameters ~ 14-15 mm, walls ~ 3 mm, interosseous space ~ 10 mm in supination:
      Gray's Anatomy, ch. 49.
    - Trabecular (cancellous) ends: epiphysis and metaphysis of a long bone, about one sixth of its length at
      each end (Gray's Anatomy, ch. 6 "Bone and cartilage"); the paper: cortical bone at mid-span, trabecular at
      the ends.
    - Carpals lumped (the paper): one block of cancellous bone, 60 % of the palm width and 70 % of its length.
    - Palm length 0.56 x hand length (wrist crease to the metacarpo-phalangeal crease; Greiner, 1991, *Hand
      anthropometry of U.S. Army personnel*, Natick TR-92/011: 10.9 cm of a 19.4 cm hand for men).
    - Trunk: shoulder to hip height 0.288 x stature (0.818 H - 0.530 H, Drillis & Contini 1966 via Winter 2009,
      Fig. 4.1); trunk depth 24 cm (adult male chest depth, ANSUR 1988 male mean ~ 24 cm), scaled with stature.
      The block stands for half of the trunk (the side of the measured arm): half of Dempster's trunk mass.
    - Joint band 8 mm: two articular cartilage layers of 1-3 mm plus the joint space and capsule.
    - Shoulder cap 30 mm: trunk tissue above the arm (acromion and trapezius).
    """

    humerus_diameter: float = 0.022
    humerus_wall: float = 0.0045
    radius_diameter: float = 0.014
    ulna_diameter: float = 0.015
    forearm_bone_wall: float = 0.003
    interosseous_gap: float = 0.010
    trabecular_end_fraction: float = 1.0 / 6.0
    carpal_width_fraction: float = 0.6
    carpal_length_fraction: float = 0.7
    palm_length_ratio: float = 0.56
    trunk_length_ratio: float = 0.288
    trunk_depth: float = 0.24
    joint_band: float = 0.008
    shoulder_cap: float = 0.030
    sensor_depth_fraction: float = 0.8

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            require_positive(f.name, getattr(self, f.name))
        for name in ("trabecular_end_fraction",):
            if getattr(self, name) >= 0.5:
                raise ParameterError(name, "must be < 0.5 (two trabecular ends cannot cover the whole bone)")
        for name in ("carpal_width_fraction", "carpal_length_fraction", "palm_length_ratio",
                     "sensor_depth_fraction", "trunk_length_ratio"):
            if getattr(self, name) >= 1.0:
                raise ParameterError(name, "must be a fraction < 1")


@dataclass(frozen=True)
class Region:
    """One material region: a polygon (N x 2, counter-clockwise) with its physical-group name.

    ``priority`` resolves overlaps when gmsh fragments the regions: where two polygons overlap, the piece
    belongs to the higher priority (bone inside muscle, marrow inside cortical bone).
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
        x, y = self.polygon.T
        return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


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
        for r in self.regions:
            if r.name == name:
                return r
        raise KeyError(name)

    @property
    def region_names(self) -> list[str]:
        return [r.name for r in self.regions]

    def to_dict(self) -> dict:
        """JSON-serialisable description (written beside the mesh)."""
        return {
            "subject": dataclasses.asdict(self.subject),
            "elbow_angle_deg": self.elbow_angle_deg,
            "regions": {r.name: {"material": r.material, "segment": r.segment, "thickness": r.thickness,
                                 "area_nominal": r.area} for r in self.regions},
            "sensors": {k: list(v) for k, v in self.sensors.items()},
            "pelvis_edge": [list(p) for p in self.pelvis_edge],
            "palm_edge": [list(p) for p in self.palm_edge],
            "shoulder_point": list(self.shoulder_point),
            "thickness": self.thickness,
        }


def sensor_name(location: str, tissue: str) -> str:
    """Probe name as in the paper's Fig. 5: ``Palm_b`` (on bone), ``Palm_m`` (on muscle/tissue), ..."""
    return f"{location.capitalize()}_{tissue}"


def _rect(x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


def _outline(stations: list[tuple[float, float]]) -> np.ndarray:
    """Symmetric limb outline through (x, width) stations, counter-clockwise."""
    lower = [(x, -w / 2) for x, w in stations]
    upper = [(x, w / 2) for x, w in reversed(stations)]
    return np.array(lower + upper, dtype=float)


def _long_bone(prefix: str, segment: str, x0: float, x1: float, yc: float, diameter: float, wall: float,
               end_fraction: float, thickness: float) -> list[Region]:
    """A long bone: trabecular ends, cortical mid-span with a marrow canal (2D section through its axis)."""
    length = x1 - x0
    xa, xb = x0 + end_fraction * length, x1 - end_fraction * length
    y0, y1 = yc - diameter / 2, yc + diameter / 2
    return [
        Region(f"{prefix}_trabecular", "trabecular_bone", segment, _rect(x0, xa, y0, y1), thickness, 1),
        Region(f"{prefix}_trabecular", "trabecular_bone", segment, _rect(xb, x1, y0, y1), thickness, 1),
        Region(f"{prefix}_cortical", "cortical_bone", segment, _rect(xa, xb, y0, y1), thickness, 1),
        # The medullary canal holds (mostly yellow) marrow, a fat-rich soft tissue: lumped with muscle/tissue.
        Region(f"{prefix}_marrow", "muscle_tissue", segment, _rect(xa, xb, y0 + wall, y1 - wall), thickness, 2),
    ]


def _rotate(points: np.ndarray, pivot: tuple[float, float], angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    return (np.asarray(points, float) - pivot) @ rot.T + pivot


def _convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (monotone chain), collinear points dropped."""
    pts = sorted({(round(float(x), 12), round(float(y), 12)) for x, y in points})

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-15:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-15:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1], dtype=float)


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
    a = anatomy or Anatomy()
    s = subject
    angle = float(elbow_angle_deg)
    if not np.isfinite(angle) or not 90.0 <= angle <= 180.0:
        raise ParameterError("elbow_angle_deg", f"must be within [90, 180] deg, got {elbow_angle_deg!r}")

    # Bones scale with the segment length relative to the mean subject (their sources are for an average adult).
    k_ua = s.upper_arm_length / 0.285
    k_fa = s.forearm_length / 0.260
    hum_d, hum_w = a.humerus_diameter * k_ua, a.humerus_wall * k_ua
    rad_d, uln_d = a.radius_diameter * k_fa, a.ulna_diameter * k_fa
    fa_wall, gap = a.forearm_bone_wall * k_fa, a.interosseous_gap * k_fa
    g = a.joint_band
    palm_len = a.palm_length_ratio * s.hand_length

    # --- checks that the anatomy fits inside the measured limb (all before anything is built) -------------
    narrow_ua = min(s.upper_arm_width, s.elbow_width)
    if hum_d >= 0.9 * narrow_ua:
        raise ParameterError("humerus_diameter", f"bone ({hum_d * 100:.1f} cm) wider than 90 % of its limb "
                             f"(upper arm/elbow width {narrow_ua * 100:.1f} cm)")
    span = rad_d + gap + uln_d
    narrow_fa = min(s.elbow_width, s.forearm_width, s.wrist_width)
    if span >= 0.95 * narrow_fa:
        raise ParameterError("radius_diameter", f"radius + interosseous gap + ulna ({span * 100:.1f} cm) wider "
                             f"than 95 % of the forearm (narrowest width {narrow_fa * 100:.1f} cm)")
    if 2 * hum_w >= hum_d:
        raise ParameterError("humerus_wall", "two cortical walls are as wide as the humerus itself")
    if 2 * fa_wall >= min(rad_d, uln_d):
        raise ParameterError("forearm_bone_wall", "two cortical walls are as wide as the radius/ulna")
    for name, length in (("upper_arm_length", s.upper_arm_length), ("forearm_length", s.forearm_length)):
        if length <= 4 * g:
            raise ParameterError(name, f"segment ({length * 100:.1f} cm) too short for its joint bands")
    if palm_len <= 2 * g:
        raise ParameterError("hand_length", "palm too short for the wrist joint band")

    # --- stations along the extended arm (x = z_h) -----------------------------------------------------
    x_sh0, x_sh1 = 0.0, g                                  # shoulder joint band (glenoid -> humeral head)
    x_el = s.upper_arm_length                              # elbow joint centre
    x_el0, x_el1 = x_el - g / 2, x_el + g / 2
    x_wr = x_el + s.forearm_length                         # wrist joint centre
    x_wr0, x_wr1 = x_wr - g / 2, x_wr + g / 2
    x_end = x_wr + palm_len                                # palm end (metacarpo-phalangeal line, the handle)

    ua = _outline([(x_sh1, s.upper_arm_width), (x_sh1 + 0.6 * (x_el0 - x_sh1), s.upper_arm_width),
                   (x_el0, s.elbow_width)])
    fa_max = x_el1 + 0.3 * (x_wr0 - x_el1)
    fa = _outline([(x_el1, s.elbow_width), (fa_max, s.forearm_width), (x_wr0, s.wrist_width)])
    palm_w = s.hand_width_at_metacarpal
    pa = _outline([(x_wr1, s.wrist_width), (x_wr1 + 0.3 * (x_end - x_wr1), palm_w), (x_end, palm_w)])

    # Out-of-plane thickness: each segment's 2D area times its thickness times Dempster's density equals
    # Dempster's segment mass (Winter 2009, Table 4.1). The palm's thickness is measured (Table 1).
    def area(poly: np.ndarray) -> float:
        x, y = poly.T
        return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))

    def mass_thickness(seg: str, poly: np.ndarray, share: float = 1.0) -> float:
        return share * SEGMENT_MASS_FRACTION[seg] * s.weight / (SEGMENT_DENSITY[seg] * area(poly))

    t_ua = mass_thickness("upper_arm", ua)
    t_fa = mass_thickness("forearm", fa)
    t_pa = s.hand_thickness
    trunk_len = a.trunk_length_ratio * s.height
    trunk_depth = a.trunk_depth * s.height / 1.74
    trunk = _rect(-trunk_depth, 0.0, -trunk_len, s.upper_arm_width / 2 + a.shoulder_cap)
    t_tr = mass_thickness("trunk", trunk, share=0.5)
    thickness = {"trunk": t_tr, "upper_arm": t_ua, "forearm": t_fa, "palm": t_pa,
                 "shoulder": t_ua, "elbow": 0.5 * (t_ua + t_fa), "wrist": 0.5 * (t_fa + t_pa)}

    regions: list[Region] = [
        Region("trunk", "trunk", "trunk", trunk, t_tr),
        Region("shoulder_joint", "joint", "shoulder", _rect(x_sh0, x_sh1, -s.upper_arm_width / 2,
                                                            s.upper_arm_width / 2), t_ua),
        Region("upper_arm_muscle", "muscle_tissue", "upper_arm", ua, t_ua),
        *_long_bone("upper_arm", "upper_arm", x_sh1, x_el0, 0.0, hum_d, hum_w, a.trabecular_end_fraction, t_ua),
    ]

    # Distal part (forearm, wrist, palm) built straight, then flexed about the flexor-side corner of the elbow
    # (the inner corner of the humerus end face): at 180 deg the elbow joint is a straight band, when flexed it
    # is the convex hull of the two faces, the soft tissue filling the inside of the elbow.
    y_rad = gap / 2 + rad_d / 2
    y_uln = -(gap / 2 + uln_d / 2)
    distal: list[Region] = [
        Region("forearm_muscle", "muscle_tissue", "forearm", fa, t_fa),
        *_long_bone("forearm", "forearm", x_el1, x_wr0, y_rad, rad_d, fa_wall, a.trabecular_end_fraction, t_fa),
        *_long_bone("forearm", "forearm", x_el1, x_wr0, y_uln, uln_d, fa_wall, a.trabecular_end_fraction, t_fa),
        Region("wrist_joint", "joint", "wrist", _rect(x_wr0, x_wr1, -s.wrist_width / 2, s.wrist_width / 2),
               thickness["wrist"]),
        Region("palm_muscle", "muscle_tissue", "palm", pa, t_pa),
        Region("palm_trabecular", "trabecular_bone", "palm",
               _rect(x_wr1, x_wr1 + a.carpal_length_fraction * (x_end - x_wr1),
                     -a.carpal_width_fraction * s.wrist_width / 2, a.carpal_width_fraction * s.wrist_width / 2),
               t_pa, 1),
    ]
    half = a.sensor_depth_fraction / 2
    x_palm_s = x_wr1 + 0.35 * (x_end - x_wr1)
    x_wrist_s = x_wr0 - 0.5 * a.trabecular_end_fraction * (x_wr0 - x_el1)
    x_elbow_s = x_el0 - 0.5 * a.trabecular_end_fraction * (x_el0 - x_sh1)
    x_shoulder_s = x_sh1 + 0.5 * a.trabecular_end_fraction * (x_el0 - x_sh1)

    def width_at(poly: np.ndarray, x: float) -> float:
        upper = poly[poly[:, 1] > 0]
        upper = upper[np.argsort(upper[:, 0])]
        return 2 * float(np.interp(x, upper[:, 0], upper[:, 1]))

    distal_sensors = {
        "Palm_b": (x_palm_s, 0.0),
        "Palm_m": (x_palm_s, half * width_at(pa, x_palm_s)),
        "Wrist_b": (x_wrist_s, y_rad),
        "Wrist_m": (x_wrist_s, half * width_at(fa, x_wrist_s)),
    }
    proximal_sensors = {
        "Elbow_b": (x_elbow_s, 0.0),
        "Elbow_m": (x_elbow_s, half * width_at(ua, x_elbow_s)),
        "Shoulder_b": (x_shoulder_s, 0.0),
        "Shoulder_m": (x_shoulder_s, half * width_at(ua, x_shoulder_s)),
    }
    palm_edge = np.array([[x_end, -palm_w / 2], [x_end, palm_w / 2]])

    beta = np.deg2rad(180.0 - angle)
    pivot = (x_el0, s.elbow_width / 2)
    distal = [dataclasses.replace(r, polygon=_rotate(r.polygon, pivot, beta)) for r in distal]
    distal_sensors = {k: tuple(_rotate(np.array([v]), pivot, beta)[0]) for k, v in distal_sensors.items()}
    palm_edge = _rotate(palm_edge, pivot, beta)
    faces = np.array([[x_el0, -s.elbow_width / 2], [x_el0, s.elbow_width / 2],
                      *_rotate(np.array([[x_el1, -s.elbow_width / 2], [x_el1, s.elbow_width / 2]]), pivot, beta)])
    elbow = Region("elbow_joint", "joint", "elbow", _convex_hull(faces), thickness["elbow"])
    regions += [elbow, *distal]

    sensors = {**distal_sensors, **proximal_sensors}
    sensors = {sensor_name(loc, t): tuple(float(c) for c in sensors[sensor_name(loc, t)])
               for loc in LOCATIONS for t in TISSUES}
    return Layout(
        subject=s,
        elbow_angle_deg=angle,
        regions=tuple(regions),
        sensors=sensors,
        pelvis_edge=((-trunk_depth, -trunk_len), (0.0, -trunk_len)),
        palm_edge=(tuple(map(float, palm_edge[0])), tuple(map(float, palm_edge[1]))),
        shoulder_point=(g / 2, 0.0),
        thickness=thickness,
    )


def cantilever_layout(length: float, depth: float, thickness: float = 1.0) -> Layout:
    """A plane-stress cantilever strip (clamped at ``x = 0``), built for verification by the same mesh and FE code.

    The clamp is the ``pelvis`` edge (``x = 0``) and the free end is the ``palm_contact`` edge, so every boundary
    condition and probe of the arm code path is exercised. One region, ``strip``, of material ``strip``.
    """
    length, depth = require_positive("length", length), require_positive("depth", depth)
    thickness = require_positive("thickness", thickness)
    poly = _rect(0.0, length, -depth / 2, depth / 2)
    from handarm.geometry.anthropometry import subject as _subject

    return Layout(
        subject=_subject("mean"),
        elbow_angle_deg=180.0,
        regions=(Region("strip", "strip", "strip", poly, thickness),),
        sensors={"tip": (length, 0.0), "mid": (length / 2, 0.0)},
        pelvis_edge=((0.0, -depth / 2), (0.0, depth / 2)),
        palm_edge=((length, -depth / 2), (length, depth / 2)),
        shoulder_point=(0.0, 0.0),
        thickness={"strip": thickness},
    )
