"""The FE arm as a diagnosis family (the reduced arm of :mod:`handarm.fem.reduced`).

FE family (:class:`FEFamily`; the reduced arm of :mod:`handarm.fem.reduced`)
    Base: the project's (calibrated) material parameters; the fit adjusts Rayleigh ``alpha`` and ``beta``
    (no measurement-independent source gives the damping). Library:

    - ``shoulder_mobility`` (fixed-shoulder base only): release the clamped trunk, trunk modulus factor free
      (first paper, section 2.1.2: the fixed-shoulder model lacks the ~12 Hz mode);
    - ``point_mass@<palm|wrist|elbow|shoulder>``: mass (kg) at the sensor node (accelerometer + strap);
    - ``segment_mass@<palm|forearm|upper_arm>``: mass (kg) anywhere on the segment's axis, its position a fitted
      fraction (a watch, a cuff, a second sensor between the measured ones; :mod:`handarm.geometry.segments`),
      reported in cm from the nearest joint;
    - ``strap@<wrist|elbow|shoulder>``: the sensor on a compliant mount with its mass (kg, frequency, damping
      ratio; ISO 5349-2 warns of strap/skin resonances): the mass's reaction on the skin node is coupled by
      receptance (:mod:`handarm.fem.mount`); below :data:`MIN_MOUNT_KG` it is the massless strap filter;
    - ``upstream``: the same oscillator on every channel, a resonance between the recorded handle and the arm;
      ``upstream@2nd`` the path's next resonance, once ``upstream`` is in;
    - ``joint_stiffness@<wrist|elbow|shoulder>_joint``: modulus factor of one joint band;
    - ``stiffening@<palm|forearm|upper_arm>_muscle``: modulus factor of one muscle region (grip and push
      force stiffen the contracted muscles; Adewusi et al. 2010, Aldien et al. 2006);
    - ``tissue_damping``: a constant loss factor added to every mode (hysteretic, frequency-independent tissue
      loss instead of Rayleigh's frequency-dependent one);
    - ``orientation@<wrist|elbow|shoulder>``: the sensor turned in its mount in the y_h-z_h plane (degrees,
      :func:`~handarm.analysis.diagnosis.family.orientation_candidate`): a fault of the measurement's description,
      not of the arm, named as a bench check;
    - ``position@<wrist|elbow|shoulder>``: the sensor sits up to :data:`~handarm.geometry.segments.SENSOR_SHIFT_M`
      (4 cm) from where the files place it, along its segment (within the segment,
      :func:`~handarm.geometry.segments.shift_range`): its channels read the FE field there (the reduced arm's
      sensor lines); a description fault too, reported in cm towards the nearer joint;
    - ``skin_mass@<palm|forearm|upper_arm>``: a mass (kg) anywhere in the segment's area, along its tissue and
      across it (:func:`~handarm.geometry.segments.skin_point`): a cable clip or a mass on the back of the hand
      that ``segment_mass`` (on the axis) does not reach.
"""

from __future__ import annotations

import numpy as np

from handarm.analysis.diagnosis.family import (
    MIN_MOUNT_KG,
    Candidate,
    compatible,
    mount_candidate,
    orientation_candidate,
    physical,
    turned,
    upstream_candidate,
)
from handarm.fem.harmonic import default_damping
from handarm.fem.lumped import mount_transmissibility
from handarm.fem.mount import Mount
from handarm.fem.reduced import Modification, ReducedArm
from handarm.fem.reduced_basis import BasisData
from handarm.fem.system import Rayleigh
from handarm.geometry.layout import JOINT_REGIONS, MUSCLE_REGIONS
from handarm.geometry.segments import (
    ACROSS_MAX,
    ALONG_RANGE,
    SEGMENT_JOINTS,
    SENSOR_SEGMENT,
    from_nearest_joint,
    segment_axis,
    shift_range,
    skin_point,
)
from handarm.geometry.sensors import CHANNEL_PROBES, LOCATIONS, RESPONSE_LOCATIONS


class FEFamily:
    """The FE arm (reduced) as a diagnosis family; see the module docstring."""

    name = "fe"
    #: relative accuracy of the reduced arm against full FE solutions (95th percentile 1-2e-3 over modifications)
    model_accuracy = 2e-3
    base_names = ("rayleigh_alpha", "rayleigh_beta", "gain")
    #: share of the excess error for "mostly explained" (:data:`~handarm.analysis.diagnosis.verdict.MOSTLY`): the FE
    #: library's segment masses and region factors are flexible enough that an out-of-library change reaches
    #: far with them (upper arm 11 % longer than recorded: a mass near the shoulder and a softer upper arm
    #: removed 0.73 of it in the seed-7 blind study), while its form-mismatched cases reached 0.91-0.99
    #: (a two-mass rubber excitation path, a two-resonance path by four effects); set between them.
    mostly = 0.8

    def __init__(self, model, params, condition: str = "shoulder_motion", damping=None, *, data=None):
        self.model, self.params, self.condition = model, params, condition
        self.damping = damping or default_damping()
        self.data = data or BasisData(model, params, condition)
        self.channels = tuple(CHANNEL_PROBES)
        self._arms: dict[frozenset, object] = {}
        self.n_predictions = 0
        # base: log alpha, log beta (Rayleigh), log gain (accelerometer calibration, +-10 %)
        self.base_x0 = np.array([np.log(self.damping.alpha), np.log(self.damping.beta), 0.0])
        self.base_lower = self.base_x0 - np.array([np.log(10.0), np.log(10.0), 0.1])
        self.base_upper = self.base_x0 + np.array([np.log(10.0), np.log(10.0), 0.1])

    def arm(self, regions=(), segments=(), skins=()):
        key = (frozenset(regions), frozenset(segments), frozenset(skins))
        if key not in self._arms:
            self._arms[key] = ReducedArm(self.data, self.damping, regions=tuple(sorted(key[0])),
                                         segments=tuple(sorted(key[1])), sensor_lines=True,
                                         skins=tuple(sorted(key[2])))
        return self._arms[key]

    def candidates(self) -> list[Candidate]:
        out = []
        if self.condition == "fixed_shoulder":
            out.append(Candidate("shoulder_mobility", "", ("log_trunk_E_factor",), (0.0,), (-np.log(4.0),),
                                 (np.log(4.0),), description="the shoulder moves: trunk released"))
        out += [Candidate("point_mass", loc, ("mass_kg",), (0.02,), (0.0,), (0.5,),
                          ((0.01,), (0.05,), (0.15,)), "mass at the sensor node") for loc in LOCATIONS]
        out += [Candidate("segment_mass", seg, ("mass_kg", "position"), (0.03, 0.5), (0.0, 0.0), (0.5, 1.0),
                          tuple((m, p) for m in (0.03, 0.1) for p in (0.15, 0.5, 0.85)),
                          "mass on the segment's axis, position fitted") for seg in SEGMENT_JOINTS]
        out += [Candidate("skin_mass", seg, ("mass_kg", "along", "across"), (0.03, 0.5, 0.0),
                          (0.0, ALONG_RANGE[0], -ACROSS_MAX), (0.5, ALONG_RANGE[1], ACROSS_MAX),
                          tuple((m, a, c) for m in (0.03, 0.1) for a in (0.2, 0.5, 0.8) for c in (-0.6, 0.6)),
                          "mass anywhere in the segment's area, along and across") for seg in SEGMENT_JOINTS]
        out += [mount_candidate(loc) for loc in ("wrist", "elbow", "shoulder")]
        out += [upstream_candidate(), upstream_candidate(second=True)]
        out += [Candidate("joint_stiffness", j, ("log_E_factor",), (0.0,), (-np.log(10.0),), (np.log(10.0),),
                          ((np.log(0.4),), (0.0,), (np.log(2.5),)), "joint band modulus changed")
                for j in JOINT_REGIONS]
        out += [Candidate("stiffening", r, ("log_E_factor",), (0.0,), (-np.log(2.0),), (np.log(4.0),),
                          ((np.log(0.7),), (np.log(1.5),)), "muscle region stiffened (grip/push)")
                for r in MUSCLE_REGIONS]
        out.append(Candidate("tissue_damping", "", ("eta",), (0.02,), (0.0,), (0.5,),
                             description="constant loss factor on every mode"))
        out += [orientation_candidate(loc) for loc in RESPONSE_LOCATIONS]
        for loc in RESPONSE_LOCATIONS:
            lo, hi = shift_range(self.model.layout, loc)
            starts = tuple((s,) for s in (-0.03, -0.01, 0.01, 0.03) if lo < s < hi)
            out.append(Candidate("position", loc, ("shift_m",), (0.0,), (lo,), (hi,), starts,
                                 "sensor away from its recorded place along its segment"))
        return out

    compatible = staticmethod(compatible)

    def physical(self, c: Candidate, x, sd) -> dict:
        out = physical(c, x, sd)
        if c.family == "position":  # how far, towards which joint, as a user would measure it on the arm
            distal, proximal = SEGMENT_JOINTS[SENSOR_SEGMENT[c.location]]
            out.update({"shift_cm": 100 * out["shift_m"], "towards": proximal if x[0] >= 0 else distal,
                        "shift_cm_sd": None if out["shift_m_sd"] is None else 100 * out["shift_m_sd"]})
        if c.family == "skin_mass":  # where on the limb: cm from the nearest joint and from the axis
            layout = self.model.layout
            point = skin_point(layout, c.location, float(np.clip(x[1], *ALONG_RANGE)),
                               float(np.clip(x[2], -ACROSS_MAX, ACROSS_MAX)))
            a, b = segment_axis(layout, c.location)
            length = float(np.linalg.norm(b - a))
            d = (b - a) / length
            joint, dist = from_nearest_joint(layout, c.location, float(np.clip((point - a) @ d / length, 0, 1)))
            out.update({"from_joint": joint, "distance_cm": 100 * dist,
                        "off_axis_cm": 100 * float((point - a) @ np.array([-d[1], d[0]]))})
        if c.family == "segment_mass":  # where on the limb: cm from the nearest joint, as a user would measure
            joint, d = from_nearest_joint(self.model.layout, c.location, float(np.clip(x[1], 0.0, 1.0)))
            a, b = segment_axis(self.model.layout, c.location)
            length = float(np.linalg.norm(b - a))
            out.update({"from_joint": joint, "distance_cm": 100 * d,
                        "distance_sd_cm": None if out["position_sd"] is None else 100 * length * out["position_sd"]})
        return out

    @staticmethod
    def _structure(effects) -> tuple[list[str], list[str], list[str], dict]:
        """Regions needing derivative vectors, segments needing station vectors, segments needing skin vectors and
        the structural part of a :class:`Modification`."""
        regions, segments, skins = [], [], []
        kw = {"E_factor": {}, "masses": {}, "motion": False, "mounts": {}, "segment_masses": (),
              "sensor_shifts": {}, "skin_masses": ()}
        for c, x in effects:
            if c.family == "shoulder_mobility":
                kw["motion"] = True
                regions.append("trunk")
                kw["E_factor"]["trunk"] = float(np.exp(x[0]))
            elif c.family == "point_mass":
                kw["masses"][c.location] = float(x[0])
            elif c.family in ("joint_stiffness", "stiffening"):
                regions.append(c.location)
                kw["E_factor"][c.location] = float(np.exp(x[0]))
            elif c.family == "strap" and float(x[0]) >= MIN_MOUNT_KG:
                kw["mounts"][c.location] = Mount(float(x[0]), float(np.exp(x[1])), float(np.exp(x[2])))
            elif c.family == "position":
                kw["sensor_shifts"][c.location] = float(x[0])
            elif c.family == "skin_mass":
                skins.append(c.location)
                kw["skin_masses"] += ((c.location, float(np.clip(x[1], *ALONG_RANGE)),
                                       float(np.clip(x[2], -ACROSS_MAX, ACROSS_MAX)), float(x[0])),)
            elif c.family == "segment_mass":
                segments.append(c.location)
                kw["segment_masses"] += ((c.location, float(np.clip(x[1], 0.0, 1.0)), float(x[0])),)
        return regions, segments, skins, kw

    def predict(self, base_x, effects, f_hz) -> np.ndarray:
        self.n_predictions += 1
        alpha, beta, gain = np.exp(base_x)
        regions, segments, skins, kw = self._structure(effects)
        eta = sum(float(x[0]) for c, x in effects if c.family == "tissue_damping")
        mod = Modification(**kw, damping=Rayleigh(float(alpha), float(beta)), eta=eta)
        T = gain * self.arm(regions, segments, skins).transmissibility(mod, f_hz)
        for c, x in effects:
            if c.family == "upstream" or (c.family == "strap" and c.location not in mod.mounts):
                tf = mount_transmissibility(f_hz, float(np.exp(x[-2])), float(np.exp(x[-1])))
                for i, ch in enumerate(self.channels):
                    if c.family == "upstream" or ch.startswith(c.location + "."):
                        T[:, i] *= tf
        for c, x in effects:  # last: a turned sensor reads its location's (filtered) motion along turned axes
            if c.family == "orientation":
                turned(T, self.channels, c.location, float(x[0]))
        return T

    def frequencies(self, effects, n_max: int = 60) -> np.ndarray:
        """Natural frequencies (Hz) of the arm with effects (damping, straps and the mounts' own resonances left
        out: they are sensor effects, not the arm's)."""
        regions, segments, skins, kw = self._structure(effects)
        kw["mounts"], kw["sensor_shifts"] = {}, {}
        f, _ = self.arm(regions, segments, skins).modes(Modification(**kw))
        return f[:n_max]
