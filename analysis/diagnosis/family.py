"""What a diagnosis fits: a model *family* and its library of candidate effects.

A family (:class:`Family`) predicts the measured quantity (complex transmissibility per channel) from its base
(nuisance) parameters and a list of effects, each a :class:`Candidate` with its parameters in fit units: logarithms
for factors, frequencies and damping ratios (relative scale, positivity), kg or loss factor where zero must be
reachable. The FE family is :class:`~handarm.analysis.diagnosis.fe_family.FEFamily`, the glove-hand-arm family
:class:`~handarm.analysis.diagnosis.glove_family.GloveFamily`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class Candidate:
    """One candidate effect: a small extension of the model with 1-3 parameters (in fit units, see the family)."""

    family: str
    location: str
    names: tuple[str, ...]
    x0: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    starts: tuple[tuple[float, ...], ...] = ()
    description: str = ""

    @property
    def label(self) -> str:
        return f"{self.family}@{self.location}" if self.location else self.family


class Family(Protocol):
    """The interface :func:`~handarm.analysis.diagnosis.loop.diagnose` fits."""

    name: str
    channels: tuple[str, ...]
    #: relative accuracy of the family's predictions (added to the noise variance; 0 = exact)
    model_accuracy: float
    base_names: tuple[str, ...]  # physical names of the base parameters (``exp`` of the fit values)
    #: share of the error in excess of noise the claimed effects must remove for "mostly explained",
    #: calibrated on the family's blind studies (:data:`~handarm.analysis.diagnosis.verdict.MOSTLY`)
    mostly: float
    base_x0: np.ndarray
    base_lower: np.ndarray
    base_upper: np.ndarray

    def candidates(self) -> list[Candidate]: ...

    def compatible(self, candidate: Candidate, accepted: list[Candidate]) -> bool: ...

    def predict(self, base_x: np.ndarray, effects: list[tuple[Candidate, np.ndarray]],
                f_hz: np.ndarray) -> np.ndarray: ...

    def physical(self, candidate: Candidate, x: np.ndarray, sd: np.ndarray) -> dict: ...


LOG3 = float(np.log(3.0))
#: A mount lighter than this is the massless strap filter (its reaction is below 1e-5 of a segment's).
MIN_MOUNT_KG = 1e-5
STRAP_STARTS = tuple((float(np.log(f)), float(np.log(0.1))) for f in np.geomspace(15.0, 600.0, 14))


def strap_candidate(location: str) -> Candidate:
    return Candidate("strap", location, ("log_f_hz", "log_zeta"), (float(np.log(100.0)), float(np.log(0.1))),
                     (float(np.log(8.0)), float(np.log(0.01))), (float(np.log(1500.0)), float(np.log(0.7))),
                     STRAP_STARTS, "sensor on a compliant mount (strap/skin resonance)")


#: The location of an excitation path's second resonance (``upstream@2nd``), offered once ``upstream`` is in.
SECOND = "2nd"


def upstream_candidate(second: bool = False) -> Candidate:
    """A resonance between the recorded handle and the arm (handle, fixture, excitation path): the same
    base-excited oscillator on every channel, an effect upstream of the arm. A path (shaker, fixture, handle)
    has several resonances: ``second`` is its next one (label ``upstream@2nd``), the same form on every channel
    again, so a second path resonance is not mistaken for a strap at each sensor in turn."""
    s = strap_candidate("")
    return Candidate("upstream", SECOND if second else "", s.names, s.x0, s.lower, s.upper, s.starts,
                     "a resonance between the recorded handle and the arm, common to every channel"
                     + ("; the path's next one" if second else ""))


def mount_candidate(location: str) -> Candidate:
    """The sensor on a mount with mass: ``mass_kg`` on a spring-dashpot (frequency, damping ratio) attached to
    the skin node, its reaction acting on the arm and its motion what the sensor reads; mass 0 is the massless
    strap of :func:`strap_candidate`."""
    s = strap_candidate(location)
    return Candidate("strap", location, ("mass_kg",) + s.names, (0.0,) + s.x0, (0.0,) + s.lower,
                     (0.1,) + s.upper, tuple((0.0,) + st for st in s.starts) + tuple((0.02,) + st for st in s.starts),
                     "sensor on a compliant mount with its mass (strap/skin resonance, reaction on the arm)")


#: A sensor turned in its mount by more than this is a swapped or mislabelled channel pair, not a turn (degrees).
MAX_TURN_DEG = 45.0


def orientation_candidate(location: str) -> Candidate:
    """The sensor at ``location`` turned in its mount by ``angle_deg`` in the y_h-z_h plane: it reads
    ``(cos a T_z + sin a T_y, -sin a T_z + cos a T_y)`` instead of ``(T_z, T_y)``; no other channel changes.

    Why: a strap-mounted accelerometer on a rounded limb turns when the strap slips or the skin moves; the
    measured axes are meant to be the hand's (ISO 5349-1:2001's coordinate system), and ISO 5349-2:2001 warns
    that the transducer's mounting changes what it reads. Prior: a turn within +-:data:`MAX_TURN_DEG`
    (assumption: beyond it the two channels are better read as swapped or mislabelled, a fault this candidate
    does not describe); starts at +-10 and +-30 degrees so a turn of either sign is found by the screening fit.
    """
    return Candidate("orientation", location, ("angle_deg",), (0.0,), (-MAX_TURN_DEG,), (MAX_TURN_DEG,),
                     ((-30.0,), (-10.0,), (10.0,), (30.0,)), "sensor turned in its mount (y_h-z_h plane)")


def turned(T: np.ndarray, channels: tuple[str, ...], location: str, angle_deg: float) -> np.ndarray:
    """``T`` (frequencies x channels) as read by the sensor at ``location`` turned by ``angle_deg`` (in place)."""
    iz, iy = channels.index(f"{location}.z"), channels.index(f"{location}.y")
    c, s = np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))
    T[:, iz], T[:, iy] = c * T[:, iz] + s * T[:, iy], -s * T[:, iz] + c * T[:, iy]
    return T


def bench_check(claim: dict) -> str | None:
    """What a claimed measurement-description effect asks the user to check on the bench (``None`` for an effect
    on the arm)."""
    family, _, location = claim["effect"].partition("@")
    if family == "orientation":
        sd = claim.get("angle_deg_sd")
        spread = f" +- {sd:.2g}" if sd is not None else ""
        return (f"the {location} sensor reads as turned by {claim['angle_deg']:.1f}{spread} degrees in the "
                "y_h-z_h plane: check its mount and axes on the bench")
    if family == "position":
        sd = claim.get("shift_cm_sd")
        spread = f" +- {sd:.2g}" if sd is not None else ""
        return (f"the {location} sensor reads as {abs(claim['shift_cm']):.1f}{spread} cm towards the "
                f"{claim['towards']} from where the files place it: check where it sits on the bench")
    return None


def physical(c: Candidate, x, sd) -> dict:
    out = {"effect": c.label}
    for name, v, s in zip(c.names, np.asarray(x, float), np.asarray(sd, float)):
        if name.startswith("log_"):
            # a log parameter: value and a multiplicative one-sigma factor
            out[name[4:]] = float(np.exp(v))
            out[name[4:] + "_sd_factor"] = float(np.exp(min(s, 50.0))) if np.isfinite(s) else None
        else:
            out[name] = float(v)
            out[name + "_sd"] = float(s) if np.isfinite(s) else None
    return out


def compatible(c: Candidate, accepted: list[Candidate]) -> bool:
    # one effect per family and location; one strap per location; one glove layer, one damping model; a path's
    # second resonance after its first
    if c.family == "upstream" and c.location == SECOND and "upstream" not in {a.label for a in accepted}:
        return False
    return all(a.label != c.label for a in accepted)
