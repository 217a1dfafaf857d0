"""Physical effects the virtual laboratory adds to the experiment, and the analysis model may lack.

Kinds (:class:`Effect`):

- ``point_mass``: ``value`` kg at a sensor location;
- ``spring``: ``value`` N/m between ``location`` and ``to``, or to ground when ``to`` is empty, on both axes;
- ``dashpot``: ``value`` N s/m, the same ends (non-proportional damping, see :func:`handarm.lab.fe.fe_base_model`);
- ``region``: factor ``value`` on one region's ``property`` (``E`` or ``rho``; for lumped models a connection's
  ``k`` or ``c``);
- ``strap``: the sensor on a compliant mount, a base-excited oscillator of frequency ``f_hz`` and damping ``zeta``
  between the skin and the accelerometer;
- ``damping``: an added constant loss factor ``value`` = eta on every mode (zeta_k += eta / 2: hysteretic tissue
  damping instead of pure Rayleigh);
- ``misaligned``: the accelerometer at a location rotated by ``value`` degrees in the y_h-z_h plane (its channels
  mix);
- ``absorber`` (lumped models only): a mass ``value`` kg on a spring-dashpot of natural frequency ``f_hz`` and
  damping ``zeta`` attached at a DOF, e.g. a loose tool part or a vibrating strap buckle;
- ``glove`` (lumped only): the Air1 glove's elements, stiffness and damping times ``value``;
- ``mount``: the sensor at ``location`` on a mass ``value`` kg on a spring-dashpot (``f_hz``, ``zeta``; on both
  in-plane axes in the FE arm) fixed to the sensor point: its reaction acts on the arm, the channels read the mass;
- ``segment_mass``: ``value`` kg on segment ``location`` (``palm``, ``forearm``, ``upper_arm``) at ``position``
  (fraction along its axis from the distal end, :mod:`handarm.geometry.segments`): a point mass on the axis when
  ``width`` is 0, else spread evenly over the mesh vertices of the segment's cross-section band ``width`` m wide
  (a watch or a cuff: a form the library's point candidate does not have);
- ``skin_mass`` (FE): ``value`` kg anywhere in segment ``location``'s area: ``position`` along its tissue (0 distal,
  1 proximal) and ``across`` (-1 to 1 of the way from its axis to its outline,
  :func:`handarm.geometry.segments.skin_point`), a point mass there (a sensor's cable clip, a ring of keys on
  the back of the hand);
- ``position`` (FE): the sensor at ``location`` sits ``value`` m from where the files say, along its segment (+
  towards the proximal end, :func:`handarm.geometry.segments.sensor_line`): its channels read the FE field there;
- ``geometry`` (FE, in the study's lab): one Table 1 dimension ``region`` (e.g. ``forearm_length``) times
  ``value``; the lab meshes that arm while the files record the subject's own dimensions;
- ``upstream``: a resonance between the recorded handle and the arm (handle, fixture or excitation path): every
  sensor channel filtered by a base-excited oscillator (``f_hz``, ``zeta``); when ``value`` > 0 a two-mass path
  on rubber instead (:func:`handarm.lab.pole_residue.chain`: an adaptor tuned to ``f_hz`` and a grip sleeve of
  ``mass_ratio`` times its mass tuned to ``value`` x ``f_hz``, loss factor ``2 zeta``): a form that viscous
  oscillators in series, the library's candidates, do not have.

The effects applied are written to a separate ground-truth file, never read by analysis code.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from handarm.core.errors import ParameterError
from handarm.geometry.sensors import LOCATION_PROBES

EFFECT_KINDS = ("point_mass", "spring", "dashpot", "region", "strap", "damping", "misaligned", "absorber", "glove",
                "mount", "upstream", "segment_mass", "geometry", "position", "skin_mass")
#: Effects that act on the sensor signals, not on the structure.
SIGNAL_EFFECTS = ("strap", "misaligned", "upstream")


@dataclass(frozen=True)
class Effect:
    """A physical effect added to the simulated experiment; see the module docstring for the kinds."""

    kind: str
    location: str = ""
    value: float = 0.0
    region: str = ""
    property: str = "E"
    f_hz: float = 0.0
    zeta: float = 0.0
    to: str = ""  # spring / dashpot: the other end ("" = ground)
    position: float = 0.0  # segment_mass: fraction along the segment from its distal end
    width: float = 0.0  # segment_mass: band width (m); 0 = a point on the axis
    mass_ratio: float = 0.0  # two-mass upstream path: the sleeve's mass over the adaptor's (0 = two oscillators)
    across: float = 0.0  # skin_mass: fraction of the way from the segment's axis to its outline (-1 to 1)

    def __post_init__(self) -> None:
        if self.kind not in EFFECT_KINDS:
            raise ParameterError("effect.kind", f"unknown effect {self.kind!r}; known: {EFFECT_KINDS}")
        if self.kind in ("spring", "dashpot") and not (np.isfinite(self.value) and self.value > 0):
            raise ParameterError("effect.value", f"a {self.kind} needs a positive finite coefficient, "
                                 f"got {self.value!r}")
        if self.kind == "segment_mass" and not (0 <= self.position <= 1 and self.width >= 0 and self.value > 0):
            raise ParameterError("effect.position", "a segment mass needs value > 0, position in [0, 1] and "
                                 f"width >= 0, got {self.value!r}, {self.position!r}, {self.width!r}")
        if self.kind == "skin_mass" and not (self.value > 0 and abs(self.across) <= 1):
            raise ParameterError("effect.across", f"a skin mass needs value > 0 and |across| <= 1, got "
                                 f"{self.value!r}, {self.across!r}")
        if self.to and self.to == self.location:
            raise ParameterError("effect.to", f"both ends of the {self.kind} are at {self.location!r}")


def probe_of(location: str) -> str:
    """The FE probe an effect at ``location`` acts on."""
    if location not in LOCATION_PROBES:
        raise ParameterError("effect.location", f"unknown location {location!r}; known: {list(LOCATION_PROBES)}")
    return LOCATION_PROBES[location]


def effects_from_json(text: str) -> list[Effect]:
    """Effects from a JSON list of objects (``handarm simulate --effects``)."""
    try:
        items = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ParameterError("effects", f"not valid JSON ({exc})") from None
    if not isinstance(items, list) or not all(isinstance(e, dict) for e in items):
        raise ParameterError("effects", "must be a JSON list of objects")
    try:
        return [Effect(**e) for e in items]
    except TypeError as exc:
        raise ParameterError("effects", f"unknown field ({exc})") from None
