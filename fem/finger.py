"""The fingers around the handle: a second path from the handle to the palm, beside the palm's own contact.

Why: the first paper's subjects gripped the handle with 30 N (section 2.2), the fingers wrapped around it. A 2D
arm clamped at the palm, or resting on the handle through the palm's tissue (:mod:`handarm.fem.contact`), has
no fingers. The second paper's lumped hand-arm model has them (Ji, its Fig. 1 and Table 3): each of the index
and middle fingers is a mass on the finger skin, which the handle moves (rigidly, bare hand), and on the palm
(:mod:`handarm.fem.glove_arm`). Its bare-hand finger modes lie at 280 and 369 Hz, near Table 4's 264-298 and
341-370 Hz ranges, which no candidate of the closed loop partners.

Here each finger is a mass ``m`` between two spring-dashpots: to the handle (``k_h``, ``c_h``: finger skin to
finger bone, the second paper's ``k1``/``c1`` and ``k2``/``c2``) and to the palm (``k_p``, ``c_p``: finger to
palm, ``k3``/``c3`` and ``k4``/``c4``); masses as :data:`handarm.fem.glove_arm.MASSES`. Eliminating the finger's
motion ``x`` from ``(k_h + k_p - m w^2) x = k_h z + k_p u`` (``z`` the handle's, ``u`` the palm's motion, the
``k`` complex with their dashpots) leaves the force on the palm

    F = a z + b u,    a = k_p k_h / D,    b = -k_p (k_h - m w^2) / D,    D = k_h + k_p - m w^2,

a handle force ``a`` (the second path) and a dynamic stiffness ``b`` on the palm (at low frequency the two
springs in series, ``-k_h k_p / (k_h + k_p)``; at the finger's resonance an absorber). Assumptions, each a
choice: the fingers attach at the metacarpo-phalangeal line, the palm's distal edge where the handle sits in the
2D arm (``palm_contact``), and act on its mean motion (:func:`edge_average`); their springs act alike in both
in-plane directions (a finger wrapped round a handle resists its motion both ways); the second paper's values
were identified for the bent arm and are taken as they are, scaled together by one factor when fitted.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from handarm.core.errors import ParameterError


@dataclass(frozen=True)
class Finger:
    """One finger: its mass (kg), spring (N/m) and dashpot (N s/m) to the handle and to the palm."""

    name: str
    mass_kg: float
    k_handle: float
    c_handle: float
    k_palm: float
    c_palm: float

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self)[1:]:
            v = getattr(self, f.name)
            if not (np.isfinite(v) and v >= 0) or (f.name == "mass_kg" and v <= 0):
                what = "positive" if f.name == "mass_kg" else ">= 0"
                raise ParameterError(f"finger.{f.name}", f"must be finite and {what}, got {v!r} ({self.name})")

    def scaled(self, factor: float) -> Finger:
        """The same finger with both springs scaled by ``factor`` (dashpots kept)."""
        return dataclasses.replace(self, k_handle=self.k_handle * factor, k_palm=self.k_palm * factor)

    def forces(self, f_hz) -> tuple[np.ndarray, np.ndarray]:
        """``(b, a)`` per frequency: the force on the palm per unit palm displacement and per unit handle
        displacement (module docstring), complex."""
        w = 2 * np.pi * np.asarray(f_hz, float)
        kh = self.k_handle + 1j * w * self.c_handle
        kp = self.k_palm + 1j * w * self.c_palm
        D = kh + kp - self.mass_kg * w**2
        return -kp * (kh - self.mass_kg * w**2) / D, kp * kh / D

    @property
    def f_hz(self) -> float:
        """The finger's natural frequency with handle and palm held (Hz)."""
        return float(np.sqrt((self.k_handle + self.k_palm) / self.mass_kg) / (2 * np.pi))


def second_paper_fingers() -> tuple[Finger, Finger]:
    """The index and middle fingers of the second paper's bare hand (its Table 3; masses of
    :data:`handarm.fem.glove_arm.MASSES`)."""
    from handarm.core.reference import glove_table3
    from handarm.fem.glove_arm import MASSES

    p = dict(glove_table3())
    return (Finger("index", MASSES["m_f1"], p["k1"], p["c1"], p["k3"], p["c3"]),
            Finger("middle", MASSES["m_f2"], p["k2"], p["c2"], p["k4"], p["c4"]))


def scaled_fingers(factor: float | None) -> tuple[Finger, ...]:
    """The second paper's fingers with their springs scaled by ``factor`` (``None``: no fingers): the one
    parametrisation the closed loop fits and a variant file records (``fingers_factor``)."""
    return () if factor is None else tuple(f.scaled(float(factor)) for f in second_paper_fingers())


def fingers_factor(fingers: tuple[Finger, ...]) -> float | None:
    """The factor :func:`scaled_fingers` made ``fingers`` with (``None`` for none)."""
    return fingers[0].k_handle / second_paper_fingers()[0].k_handle if fingers else None


def edge_average(model) -> np.ndarray:
    """``W`` (N, 2): ``W.T @ u`` is the mean displacement of the palm-contact edge along the model's x and y, and
    ``W @ F`` a force ``F`` spread over the edge as a uniform traction (its resultant ``F``)."""
    return np.column_stack([model.palm_loads["z"], model.palm_loads["y"]])


def palm_forces(fingers, f_hz) -> tuple[np.ndarray, np.ndarray]:
    """Every finger's ``(b, a)`` summed (they share the edge)."""
    b = a = 0.0
    for finger in fingers:
        bi, ai = finger.forces(f_hz)
        b, a = b + bi, a + ai
    return np.broadcast_to(b, np.shape(f_hz)), np.broadcast_to(a, np.shape(f_hz))
