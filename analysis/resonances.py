"""Resonances from response curves, and the one matching metric used by every comparison.

Peak extraction (:func:`find_resonances`)
-----------------------------------------
Peaks of ``|H(f)|`` on a log-frequency grid found by ``scipy.signal.find_peaks`` with a *prominence* threshold
on ``log10 |H|``: a peak must stand ``min_prominence`` decades (default 0.01, i.e. 2.3 %) above the higher of
the two valleys that separate it from taller peaks. That rejects numerical ripple and keeps the shallow,
heavily damped bumps typical of the hand-arm. Damping by the half-power method: the -3 dB points on each side
are located by linear interpolation and ``zeta = (f2 - f1) / (2 f0)``; where the curve does not fall 3 dB on
both sides before the next peak, the ratio is reported as NaN rather than guessed.

Matching (:func:`match_frequencies`)
------------------------------------
A one-to-one assignment of model resonances to measured frequencies (each model value matches at most one
measured value and vice versa) of as many pairs as possible, where a pair counts only if it is within
``tolerance`` (5 %) of the measured value; the assignment is :mod:`handarm.analysis.scoring`'s, which also gives a
score its precision and chance level. Reported: the pairs, measured values left unmatched and model values
without a measured partner.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.signal as ss

from handarm.core.errors import ParameterError


@dataclass(frozen=True)
class Resonance:
    frequency_hz: float
    damping_ratio: float
    magnitude: float


def _cross(f: np.ndarray, m: np.ndarray, i0: int, i1: int, level: float) -> float:
    """Frequency where m crosses ``level`` between samples i0 and i1 (linear interpolation in log f)."""
    lf = np.log(f[[i0, i1]])
    t = (level - m[i0]) / (m[i1] - m[i0])
    return float(np.exp(lf[0] + t * (lf[1] - lf[0])))


#: A peak must stand this many standard deviations of the peak-minus-valley difference (sqrt(2) x the curve's
#: noise sd, for independent samples) above its valley when the curve's noise is given: 7.1 noise sds, above
#: the largest bump of 3000 independent noisy samples (about 6 sds, tests/test_diagnosis.py).
NOISE_SIGMAS = 5.0


def find_resonances(f_hz, magnitude, *, min_prominence: float = 0.01, noise=None) -> list[Resonance]:
    """Resonant peaks of one response curve with their half-power damping ratios.

    ``noise``: the curve's relative standard deviation per sample (``sd / |H|``, e.g. of a measured mean); a peak
    then also needs a prominence of :data:`NOISE_SIGMAS` standard deviations of a peak-minus-valley difference
    (in decades, ``5 sqrt(2) sd / (|H| ln 10)``), so that the bumps noise makes on a flat curve are not called
    resonances.
    """
    f = np.asarray(f_hz, float).ravel()
    m = np.abs(np.asarray(magnitude)).ravel()
    if f.size != m.size or f.size < 3:
        raise ParameterError("magnitude", "needs at least 3 samples, as many as frequencies")
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(m))):
        raise ParameterError("magnitude", "contains NaN or inf")
    if np.any(np.diff(f) <= 0):
        raise ParameterError("frequencies", "must be strictly increasing")
    logm = np.log10(np.maximum(m, 1e-300))
    peaks, props = ss.find_peaks(logm, prominence=min_prominence)
    if noise is not None:
        rel = np.broadcast_to(np.asarray(noise, float).ravel(), m.shape)
        peaks = peaks[props["prominences"] >= NOISE_SIGMAS * np.sqrt(2) * rel[peaks] / np.log(10)]
    out = []
    for p in peaks:
        half = m[p] / np.sqrt(2)
        left = p
        while left > 0 and m[left] > half and not (left < p and m[left - 1] > m[left]):
            left -= 1
        right = p
        while right < m.size - 1 and m[right] > half and not (right > p and m[right + 1] > m[right]):
            right += 1
        zeta = float("nan")
        if m[left] <= half and m[right] <= half:
            f1 = _cross(f, m, left, left + 1, half)
            f2 = _cross(f, m, right - 1, right, half)
            zeta = (f2 - f1) / (2 * f[p])
        # Parabolic refinement of the peak in log f.
        f0 = float(f[p])
        if 0 < p < m.size - 1:
            x = np.log(f[p - 1:p + 2])
            y = logm[p - 1:p + 2]
            d = (x[0] - x[1]) * (x[0] - x[2]) * (x[1] - x[2])
            a = (x[2] * (y[1] - y[0]) + x[1] * (y[0] - y[2]) + x[0] * (y[2] - y[1])) / d
            b = (x[2] ** 2 * (y[0] - y[1]) + x[1] ** 2 * (y[2] - y[0]) + x[0] ** 2 * (y[1] - y[2])) / d
            if a < 0:
                f0 = float(np.exp(np.clip(-b / (2 * a), x[0], x[2])))
        out.append(Resonance(f0, zeta, float(m[p])))
    return out


def refine_grid(f_hz: np.ndarray, peaks_hz, *, width: float = 0.05, n: int = 41) -> np.ndarray:
    """The grid plus ``n`` points within +-``width`` (relative) of each peak, sorted and unique."""
    extra = [np.geomspace(p * (1 - width), p * (1 + width), n) for p in peaks_hz]
    g = np.concatenate([np.asarray(f_hz, float), *extra]) if extra else np.asarray(f_hz, float)
    g = np.unique(g[(g >= f_hz[0]) & (g <= f_hz[-1])])
    return g


@dataclass(frozen=True)
class Match:
    """Result of :func:`match_frequencies`."""

    pairs: list[tuple[float, float]]  # (measured, model)
    measured_unmatched: list[float]
    model_unmatched: list[float]
    tolerance: float

    @property
    def matched(self) -> int:
        return len(self.pairs)

    @property
    def rms_relative_error(self) -> float:
        if not self.pairs:
            return float("nan")
        e = np.array([(mo - me) / me for me, mo in self.pairs])
        return float(np.sqrt(np.mean(e**2)))

    def partner(self, measured: float) -> float | None:
        for me, mo in self.pairs:
            if me == measured:
                return mo
        return None

    def summary(self) -> dict:
        return {"matched": self.matched, "rms_relative_error": self.rms_relative_error,
                "model_unmatched": len(self.model_unmatched), "measured_unmatched": len(self.measured_unmatched)}


def match_frequencies(model_hz, measured_hz, *, tolerance: float = 0.05) -> Match:
    """One-to-one matching of model to measured frequencies within ``tolerance`` (relative to measured): the
    assignment of :func:`handarm.analysis.scoring.assign`, with its pairs and the values left without a partner."""
    from handarm.analysis.scoring import assign

    model = np.array([x for x in np.asarray(model_hz, float).ravel() if np.isfinite(x)])
    meas = np.array([x for x in np.asarray(measured_hz, float).ravel() if np.isfinite(x)])
    if not 0 < tolerance < 1:
        raise ParameterError("tolerance", f"must be in (0, 1), got {tolerance!r}")
    if np.any(model <= 0) or np.any(meas <= 0):
        raise ParameterError("frequencies", "frequencies must be positive")
    pairs = assign(model, meas, tolerance) if model.size and meas.size else []
    used_r = {i for i, _, _ in pairs}
    used_c = list(f for _, f, _ in pairs)
    rest = list(model)
    for f in used_c:
        rest.remove(f)
    return Match(sorted((float(meas[i]), f) for i, f, _ in pairs), [float(x) for i, x in enumerate(meas)
                                                                    if i not in used_r],
                 [float(x) for x in rest], tolerance)


def agreement(reference: Mapping[str, Sequence[float]], other: Mapping[str, Sequence[float]], *,
              tolerance: float = 0.05) -> dict:
    """How closely two resonance lists per channel agree (a reduced model's against its full solve): the largest
    relative difference of their one-to-one pairs within ``tolerance`` (:func:`match_frequencies`, relative to
    ``reference``), the number of pairs, and the resonances of either list left without a partner."""
    worst, pairs, unpaired = 0.0, 0, 0
    for g in sorted(set(reference) | set(other)):
        m = match_frequencies(other.get(g, []), reference.get(g, []), tolerance=tolerance)
        worst = max([worst] + [abs(mo - me) / me for me, mo in m.pairs])
        pairs += m.matched
        unpaired += len(m.measured_unmatched) + len(m.model_unmatched)
    return {"max_relative_difference": float(worst), "pairs": pairs, "unpaired": unpaired}


def group_by_first(items, frequency, tol: float) -> list[list]:
    """Sort ``items`` by ``frequency(item)`` and group them: an item joins the current group when it lies within
    ``tol`` (relative to its own frequency) of the group's *first* member, so dense bands cannot chain into one
    group as they would with single linkage."""
    groups: list[list] = []
    for it in sorted(items, key=frequency):
        f = frequency(it)
        if groups and (f - frequency(groups[-1][0])) / f <= tol:
            groups[-1].append(it)
        else:
            groups.append([it])
    return groups


def merge_close(freqs, *, rel: float = 0.01) -> list[float]:
    """Merge frequencies closer than ``rel`` (the same resonance seen at several probes) into their mean."""
    f = sorted(float(x) for x in freqs if np.isfinite(x))
    groups: list[list[float]] = []
    for x in f:
        if groups and (x - groups[-1][0]) / groups[-1][0] <= rel:
            groups[-1].append(x)
        else:
            groups.append([x])
    return [float(np.mean(g)) for g in groups]
