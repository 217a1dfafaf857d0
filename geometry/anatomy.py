"""Anatomy that Table 1 does not give: bone, joint and trunk dimensions, and Dempster's segment masses.

Every number here carries its source. Bone dimensions are for the mean subject of the first paper's Table 1 and are
scaled by :func:`handarm.geometry.layout.build_layout` with each subject's segment lengths.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from handarm.core.errors import ParameterError, require_positive

#: Dempster's segment mass fractions of body mass and segment densities (kg/m^3), as tabulated by
#: D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed., Wiley 2009, Table 4.1.
SEGMENT_MASS_FRACTION = {"upper_arm": 0.028, "forearm": 0.016, "hand": 0.006, "trunk": 0.497}
SEGMENT_DENSITY = {"upper_arm": 1070.0, "forearm": 1130.0, "hand": 1160.0, "trunk": 1030.0}
#: Segment lengths of the mean subject (Table 1), the reference the bone dimensions below are given for.
REFERENCE_UPPER_ARM_LENGTH = 0.285
REFERENCE_FOREARM_LENGTH = 0.260
REFERENCE_STATURE = 1.74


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
    - Trunk bands (``trunk_bands=True``; off by default, so the paper's homogeneous trunk block is the default
      model): the trunk as a stiff core with two compliant bands, regions ``lumbar_band`` and
      ``shoulder_girdle`` (material ``trunk`` until a parameter set overrides them). The lumbar band, at the pelvis
      end, stands for the five lumbar intervertebral discs (10-12 mm each, White & Panjabi, *Clinical
      Biomechanics of the Spine*, 2nd ed., 1990, ch. 1) and the soft tissue of the waist: 0.11 of the trunk
      length. The shoulder-girdle band, on the arm's side of the trunk, stands for the scapulothoracic
      interface (subscapularis and serratus anterior between scapula and thorax, 2-4 cm; Gray's Anatomy, ch. 46):
      30 mm deep, over the scapula's height of 15 cm (Gray's Anatomy, ch. 47) below the shoulder cap.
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
    trunk_bands: bool = False
    lumbar_band_fraction: float = 0.11
    girdle_depth: float = 0.030
    scapula_height: float = 0.15

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name != "trunk_bands":
                require_positive(f.name, getattr(self, f.name))
        for name in ("trabecular_end_fraction",):
            if getattr(self, name) >= 0.5:
                raise ParameterError(name, "must be < 0.5 (two trabecular ends cannot cover the whole bone)")
        for name in ("carpal_width_fraction", "carpal_length_fraction", "palm_length_ratio",
                     "sensor_depth_fraction", "trunk_length_ratio", "lumbar_band_fraction"):
            if getattr(self, name) >= 1.0:
                raise ParameterError(name, "must be a fraction < 1")
