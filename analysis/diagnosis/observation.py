"""The measured quantity of a diagnosis and its statistics: mean H1 over repetitions, its noise, the estimator's
bias, the residual test (see :mod:`handarm.analysis.diagnosis` for the method and its sources)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import scipy.signal as ss
from scipy.ndimage import uniform_filter1d
from scipy.stats import f as f_dist

from handarm.analysis.measurement.format import Measurement
from handarm.analysis.measurement.transmissibility import h1
from handarm.core.errors import DataFileError, ParameterError
from handarm.geometry.sensors import HANDLE_CHANNEL, RESPONSE_CHANNELS

#: Significance level of the residual test.
ALPHA = 0.01
#: Frequency bands of the residual map (Hz).
BANDS = ((5.0, 20.0), (20.0, 50.0), (50.0, 100.0), (100.0, 200.0), (200.0, 500.0))


@dataclass(frozen=True)
class Observation:
    """Mean transmissibility over repetitions, the variance of that mean, and how it was estimated."""

    f_hz: np.ndarray
    H: np.ndarray  # (n_f, n_ch) complex
    var: np.ndarray  # (n_f, n_ch) E|error of the mean|^2
    channels: tuple[str, ...]
    n_reps: int
    nperseg: int
    fs_hz: float
    kappa: float
    meta: dict = field(default_factory=dict)
    scatter_ratio: float = float("nan")  # repetition scatter / coherence-predicted variance (1 = only noise)

    @property
    def df_hz(self) -> float:
        return self.fs_hz / self.nperseg

    @property
    def n_data(self) -> int:
        return 2 * self.H.size


def observe(measurements: list[Measurement], *, channels=None, fmin: float = 5.0, fmax: float = 500.0,
            nperseg: int = 8192, smooth_bins: int = 5) -> Observation:
    """Transmissibility statistics of one measurement set (repetitions of one subject and posture)."""
    if not measurements:
        raise ParameterError("measurements", "no measurements given")
    fs = measurements[0].fs_hz
    for m in measurements:
        if m.fs_hz != fs:
            raise DataFileError(m.source, f"sampling frequency {m.fs_hz} differs from {fs} of the others")
    if channels is None:
        channels = [c for c in RESPONSE_CHANNELS if c in measurements[0].channels] or \
            [c for c in measurements[0].channels if c != HANDLE_CHANNEL]
    for m in measurements:
        m.require([HANDLE_CHANNEL, *channels])
    curves = [[h1(m, c, fmin=fmin, fmax=fmax, nperseg=nperseg) for c in channels] for m in measurements]
    f = curves[0][0].f_hz
    T = np.array([[c.T for c in rep] for rep in curves]).transpose(0, 2, 1)  # (R, n_f, n_ch)
    R = T.shape[0]
    H = T.mean(axis=0)
    # Coherence-based variance of each record's H1 (n_d Welch averages), averaged over records, / R for the
    # mean; (1 - g^2) is biased low by about 1/n_d, corrected.
    n_d = (min(m.n_samples for m in measurements) - nperseg) // (nperseg // 2) + 1
    g2 = np.array([[c.coherence for c in rep] for rep in curves]).transpose(0, 2, 1)
    var_coh = np.mean(np.abs(T) ** 2 * (1 - g2) / np.maximum(g2, 1e-6), axis=0) / (n_d - 1) / R
    kappa = 1.94  # Hann, 50 % overlap: adjacent-bin correlation 2/3, next 1/6 (used with a single record)
    var = var_coh
    if R >= 2:
        dev = T - H
        var_sc = np.sum(np.abs(dev) ** 2, axis=0) / (R * (R - 1))
        z = dev / np.sqrt(np.maximum(var_coh * R, 1e-300))
        rho = [np.abs(np.mean(z[:, lag:] * np.conj(z[:, :-lag]))) / np.mean(np.abs(z) ** 2) for lag in (1, 2, 3)]
        kappa = float(1 + 2 * np.sum(np.square(rho)))
        # The repetitions' scatter can exceed what the coherence predicts (re-positioning, drift between
        # records): take the larger of the two, the scatter smoothed over 2 w + 1 bins (conservative).
        var = np.maximum(var_coh, uniform_filter1d(var_sc, 2 * smooth_bins + 1, axis=0, mode="nearest"))
    var = np.maximum(var, 1e-12 * np.max(np.abs(H) ** 2))
    scatter_ratio = float(np.mean(var_sc / np.maximum(var_coh, 1e-300))) if R >= 2 else float("nan")
    return Observation(f, H, var, tuple(channels), R, nperseg, fs, kappa, dict(measurements[0].meta),
                       scatter_ratio)


@lru_cache(maxsize=16)
def window_kernel(nperseg: int, oversample: int = 4, half_width: int = 3) -> np.ndarray:
    """Spectral power of the periodic Hann window at offsets ``k df / oversample``, ``|k| <= half_width oversample``
    (read-only and kept: every model prediction of a fit convolves with it)."""
    w = ss.get_window("hann", nperseg)
    W = np.abs(np.fft.fft(w, nperseg * oversample)) ** 2
    k = np.arange(-half_width * oversample, half_width * oversample + 1)
    kern = W[k % W.size] / W[k % W.size].sum()
    kern.flags.writeable = False
    return kern


def fine_grid(obs: Observation, oversample: int = 4, half_width: int = 3) -> np.ndarray:
    step = obs.df_hz / oversample
    n = (obs.f_hz.size - 1) * oversample + 2 * half_width * oversample + 1
    return obs.f_hz[0] - half_width * obs.df_hz + step * np.arange(n)


def as_estimated(T_fine: np.ndarray, obs: Observation, oversample: int = 4, half_width: int = 3) -> np.ndarray:
    """What H1 would estimate for a model curve on :func:`fine_grid`: the window-power convolution."""
    kern = window_kernel(obs.nperseg, oversample, half_width)
    win = np.lib.stride_tricks.sliding_window_view(T_fine, kern.size, axis=0)[::oversample]
    return win @ kern


def chi2_stats(obs: Observation, chi2: float, k: int) -> tuple[float, float]:
    """(BIC, p-value of the noise test) for a residual ``chi2`` with ``k`` fitted parameters."""
    n = obs.n_data
    bic = chi2 / obs.kappa + k * np.log(n / obs.kappa)
    nu1 = max((n - k) / obs.kappa, 1.0)
    nu2 = max(n * (obs.n_reps - 1) / obs.kappa, 1.0) if obs.n_reps >= 2 else 1e6
    p = float(f_dist.sf(chi2 / (n - k), nu1, nu2))
    return float(bic), p


def residual(obs: Observation, P: np.ndarray) -> np.ndarray:
    r = (P - obs.H) / np.sqrt(obs.var / 2)
    return np.concatenate([r.real.ravel(), r.imag.ravel()])


def error_per_channel(obs: Observation, P: np.ndarray) -> dict[str, float]:
    """Relative RMS error ``||T_model - T_meas|| / ||T_meas||`` per channel and over all (``all``), and the
    part noise does not explain, ``sqrt(max(err^2 - noise^2, 0))`` with ``noise^2 = sum var / sum |T|^2``
    (``all_excess``): the model error proper, which a perfect model brings to zero."""
    err = {ch: float(np.linalg.norm(P[:, i] - obs.H[:, i]) / np.linalg.norm(obs.H[:, i]))
           for i, ch in enumerate(obs.channels)}
    err["all"] = float(np.linalg.norm(P - obs.H) / np.linalg.norm(obs.H))
    noise2 = float(np.sum(obs.var) / np.sum(np.abs(obs.H) ** 2))
    err["noise"] = float(np.sqrt(noise2))
    err["all_excess"] = float(np.sqrt(max(err["all"] ** 2 - noise2, 0.0)))
    return err


def residual_map(obs: Observation, P: np.ndarray) -> list[dict]:
    """The residual per channel and band: normalised mean square and the noise-test p-value there."""
    rows = []
    for i, ch in enumerate(obs.channels):
        for lo, hi in BANDS:
            sel = (obs.f_hz >= lo) & (obs.f_hz < hi)
            if not sel.any():
                continue
            r = np.abs(P[sel, i] - obs.H[sel, i]) ** 2 / obs.var[sel, i]
            n = 2 * sel.sum()
            nu1 = max(n / obs.kappa, 1.0)
            nu2 = max(n * (obs.n_reps - 1) / obs.kappa, 1.0) if obs.n_reps >= 2 else 1e6
            ms = float(2 * r.sum() / n)
            rows.append({"channel": ch, "band_hz": f"{lo:g}-{hi:g}", "mean_square": ms,
                         "p_noise": float(f_dist.sf(ms, nu1, nu2)),
                         "rel_error": float(np.linalg.norm(P[sel, i] - obs.H[sel, i])
                                            / np.linalg.norm(obs.H[sel, i]))})
    return rows
