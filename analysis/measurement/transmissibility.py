"""Transmissibility from measured signals (first paper, section 2.2). Imports nothing from the FE code.

H1 estimator ``T(f) = G_xy(f) / G_xx(f)`` with Welch's averaged cross and auto spectra (``scipy.signal.csd``,
``welch``; Hann window, 50 % overlap), x the handle acceleration (``handle.z``) and y each response channel; the
ordinary coherence ``|G_xy|^2 / (G_xx G_yy)`` comes with it. Resonances per curve: peaks with half-power damping
(:func:`handarm.analysis.resonances.find_resonances`); across subjects, mean and range of each resonance (grouped
within 10 %), the measured layout of the paper's Table 4.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal as ss

from handarm.analysis.measurement.format import Measurement
from handarm.analysis.resonances import find_resonances
from handarm.core.errors import DataFileError, ParameterError
from handarm.geometry.sensors import HANDLE_CHANNEL


@dataclass(frozen=True)
class TransmissibilityCurve:
    f_hz: np.ndarray
    T: np.ndarray  # complex H1
    coherence: np.ndarray
    channel: str


def h1(m: Measurement, channel: str, *, fmin: float = 2.5, fmax: float = 500.0, nperseg: int | None = None,
       reference: str = HANDLE_CHANNEL) -> TransmissibilityCurve:
    """H1 transmissibility and coherence of one response channel relative to the handle."""
    if not 0 < fmin < fmax:
        raise ParameterError("band", f"need 0 < fmin < fmax, got {fmin}, {fmax}")
    if fmax >= m.fs_hz / 2:
        raise ParameterError("fmax", f"{fmax} Hz is above the Nyquist frequency {m.fs_hz / 2} Hz")
    nperseg = nperseg or int(2 ** np.ceil(np.log2(m.fs_hz / 1.0)))  # ~1 Hz resolution: enough averages
    m.require([reference, channel], min_duration_s=2 * nperseg / m.fs_hz)
    if m.unit(reference) != m.unit(channel):
        raise DataFileError(m.source, f"channel {channel!r} is in {m.unit(channel)} and the reference {reference!r} "
                                      f"in {m.unit(reference)}: a transmissibility needs one quantity")
    x, y = np.asarray(m.channels[reference], float), np.asarray(m.channels[channel], float)
    if np.allclose(x, 0):
        raise DataFileError(m.source, f"reference channel {reference!r} is all zero")
    f, gxx = ss.welch(x, fs=m.fs_hz, nperseg=nperseg)
    _, gyy = ss.welch(y, fs=m.fs_hz, nperseg=nperseg)
    _, gxy = ss.csd(x, y, fs=m.fs_hz, nperseg=nperseg)
    band = (f >= fmin) & (f <= fmax)
    return TransmissibilityCurve(f[band], gxy[band] / gxx[band], np.abs(gxy[band]) ** 2 / (gxx[band] * gyy[band]),
                                 channel)


def resonances(curve: TransmissibilityCurve, *, min_prominence: float = 0.05) -> list[dict]:
    """Peaks of |T| standing >= ``min_prominence`` decades (12 %) above their surroundings (H1 is noisier than a
    model curve, hence a higher threshold than for model responses)."""
    return [{"channel": curve.channel, "frequency_hz": r.frequency_hz, "damping_ratio": r.damping_ratio,
             "magnitude": r.magnitude}
            for r in find_resonances(curve.f_hz, np.abs(curve.T), min_prominence=min_prominence)]


def summarise_subjects(per_subject: dict[str, list[dict]], *, group_tol: float = 0.10) -> list[dict]:
    """Mean and range over subjects of each resonance, per channel (resonances grouped within ``group_tol``)."""
    out = []
    channels = sorted({r["channel"] for rows in per_subject.values() for r in rows})
    for ch in channels:
        pts = sorted((r["frequency_hz"], s) for s, rows in per_subject.items() for r in rows if r["channel"] == ch)
        groups: list[list] = []
        for f, s in pts:
            if groups and (f - np.mean([g[0] for g in groups[-1]])) / f <= group_tol:
                groups[-1].append((f, s))
            else:
                groups.append([(f, s)])
        for g in groups:
            fs_ = np.array([x[0] for x in g])
            out.append({"channel": ch, "range_low_hz": float(fs_.min()), "range_high_hz": float(fs_.max()),
                        "mean_hz": float(fs_.mean()), "n_subjects": len({x[1] for x in g})})
    return out
