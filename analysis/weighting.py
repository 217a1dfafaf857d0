"""The ISO 5349-1 hand-arm frequency weighting Wh, from its exact filter definition in ISO 8041-1.

``Wh(s) = Hh(s) Hl(s) Ht(s)`` with

- band-limiting high-pass ``Hh = s^2 / (s^2 + w1 s / Q1 + w1^2)``, ``f1 = 10^0.8 Hz``, ``Q1 = 1/sqrt(2)``;
- band-limiting low-pass ``Hl = w2^2 / (s^2 + w2 s / Q2 + w2^2)``, ``f2 = 10^3.1 Hz``, ``Q2 = 1/sqrt(2)``;
- acceleration-velocity transition ``Ht = K (1 + s / w3) / (1 + s / (Q4 w4) + s^2 / w4^2)`` with
  ``f3 = f4 = 100 / (2 pi) Hz``, ``Q4 = 0.64``, ``K = 1``.

Checked against ISO 8041-1 Annex B (``iso8041_wh_weighting_factors.csv``) and ``|Wh(500 rad/s)| = 0.2020``.
"""

from __future__ import annotations

import numpy as np

F1 = 10**0.8
F2 = 10**3.1
F3 = F4 = 100 / (2 * np.pi)
Q1 = Q2 = 1 / np.sqrt(2)
Q4 = 0.64
K = 1.0


def wh(f_hz) -> np.ndarray:
    """Complex Wh weighting at frequencies ``f_hz`` (Hz)."""
    s = 2j * np.pi * np.asarray(f_hz, float)
    w1, w2, w3, w4 = (2 * np.pi * f for f in (F1, F2, F3, F4))
    hh = s**2 / (s**2 + w1 * s / Q1 + w1**2)
    hl = w2**2 / (s**2 + w2 * s / Q2 + w2**2)
    ht = K * (1 + s / w3) / (1 + s / (Q4 * w4) + (s / w4) ** 2)
    return hh * hl * ht
