"""The simulated experiment (first paper, section 2.2): handle signal, sensor responses, sensor effects, noise.

The handle is driven by band-limited random acceleration (2.5-2500 Hz, 5.25 m/s^2 rms, fs = 6400 Hz, as in the
paper); the sensors' accelerations follow from a model's pole-residue transfer functions
(:mod:`handarm.lab.pole_residue`); straps and misaligned sensors act on the signals (:mod:`handarm.lab.effects`);
white sensor noise at a given signal-to-noise ratio is added last.
"""

from __future__ import annotations

import numpy as np

from handarm.analysis.measurement.format import Measurement
from handarm.core.errors import ParameterError
from handarm.geometry.sensors import HANDLE_CHANNEL, channel_name
from handarm.lab.pole_residue import PoleResidue, chain, oscillator, simulate, simulate_periodic

FS = 6400.0
BAND = (2.5, 2500.0)
RMS = 5.25


def handle_signal(duration_s: float, fs: float = FS, band=BAND, rms: float = RMS, seed: int = 0) -> np.ndarray:
    """Band-limited Gaussian random acceleration (FFT band-pass of white noise), scaled to ``rms``."""
    n = int(round(duration_s * fs))
    if n < 16:
        raise ParameterError("duration_s", f"too short: {duration_s!r}")
    rng = np.random.default_rng(seed)
    X = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n, 1 / fs)
    X[(f < band[0]) | (f > band[1])] = 0
    u = np.fft.irfft(X, n)
    return u * rms / np.sqrt(np.mean(u**2))


def measure(pr: PoleResidue, *, duration_s: float = 30.0, fs: float = FS, snr_db: float = 40.0, seed: int = 0,
            effects=(), meta=None, channel_map=None, method: str = "recursion") -> Measurement:
    """One simulated measurement: handle signal, sensor responses, strap/mount effects, sensor noise at ``snr_db``."""
    if method not in ("recursion", "periodic"):
        raise ParameterError("method", f"must be 'recursion' or 'periodic', got {method!r}")
    u = handle_signal(duration_s, fs, seed=seed)
    y = simulate(pr, u, fs) if method == "recursion" else simulate_periodic(pr, u, fs)  # recursion: no residual
    names = [channel_map.get(o, o) for o in pr.outputs] if channel_map else list(pr.outputs)
    chans = {HANDLE_CHANNEL: u}
    for i, name in enumerate(names):
        chans[name] = y[:, i]
    for e in effects:
        at = [c for c in chans if c.startswith(e.location + ".")] if e.kind != "upstream" else \
            [c for c in chans if c != HANDLE_CHANNEL]
        if e.kind in ("strap", "misaligned") and not at:
            raise ParameterError("effect.location", f"no channel at {e.location!r}")
        if e.kind in ("strap", "upstream"):
            # a two-mass path is hysteretic, with no time-domain recursion: it filters in the frequency domain,
            # exact for the periodic handle signal's steady state, whichever method simulated the arm
            two_mass = e.kind == "upstream" and e.value > 0
            f = np.fft.rfftfreq(u.size, 1 / fs)
            for name in at:
                if method == "recursion" and not two_mass:
                    chans[name] = simulate(oscillator(e.f_hz, e.zeta), chans[name], fs)[:, 0]
                else:
                    H = chain(f, e.f_hz, e.value, e.zeta, e.mass_ratio) if two_mass else \
                        oscillator(e.f_hz, e.zeta).frf(f)[:, 0]
                    chans[name] = np.fft.irfft(np.fft.rfft(chans[name]) * H, u.size)
        elif e.kind == "misaligned":
            zc, yc = channel_name(e.location, "z"), channel_name(e.location, "y")
            if zc not in chans or yc not in chans:
                raise ParameterError("effect.location", f"misalignment needs both {zc} and {yc}")
            c, s_ = np.cos(np.radians(e.value)), np.sin(np.radians(e.value))
            chans[zc], chans[yc] = c * chans[zc] + s_ * chans[yc], -s_ * chans[zc] + c * chans[yc]
    rng = np.random.default_rng(seed + 10_000)
    for name, x in chans.items():
        chans[name] = x + np.sqrt(np.mean(x**2)) / 10 ** (snr_db / 20) * rng.standard_normal(x.size)
    return Measurement(fs, chans, dict(meta or {}))


def mode_visibility(pr: PoleResidue, *, snr_db: float, fs: float = FS, band=BAND, rms: float = RMS,
                    fmin: float = 1.0, fmax: float = 600.0) -> list[dict]:
    """Which modes of ``pr`` a measurement by :func:`measure` can show (lab side: the OMA never sees this).

    For mode k (pole ``mu_k``, residues ``R_k``) its own peak in the output spectrum of channel c is
    ``S_u |R_kc|^2 / Re(mu_k)^2`` (the pole pair's magnitude at ``f = Im(mu_k) / 2 pi``, input PSD
    ``S_u = rms^2 / (band width)``); the sensor noise of :func:`measure` is white with PSD
    ``(rms_c / 10^(snr/20))^2 / (fs / 2)``, where rms_c is the channel's signal rms (from the model's FRF over the
    drive band). ``visibility_db`` is the best channel's ratio of the two. ``separated`` says that the mode's
    half-power band ``f (1 +- zeta)`` overlaps no other mode's of at least the same visibility minus 10 dB and lies
    inside ``[fmin, fmax]``: such a mode is a separate peak that an output-only method can resolve.
    """
    up = pr.mu.imag > 0
    mu, R = pr.mu[up], pr.R[up]
    f_k, z_k = np.abs(mu) / (2 * np.pi), -mu.real / np.abs(mu)
    su = rms**2 / (band[1] - band[0])
    f = np.linspace(band[0], min(band[1], fs / 2), 8000)
    rms_c = np.sqrt(np.sum(np.abs(pr.frf(f)) ** 2, axis=0) * (f[1] - f[0]) * su)
    noise_psd = (rms_c / 10 ** (snr_db / 20)) ** 2 / (fs / 2)
    vis = 10 * np.log10(np.max(su * np.abs(R) ** 2 / mu.real[:, None] ** 2 / noise_psd[None, :], axis=1))
    out = []
    for k in np.argsort(f_k):
        if not fmin <= f_k[k] <= fmax:
            continue
        lo, hi = f_k[k] * (1 - z_k[k]), f_k[k] * (1 + z_k[k])
        rivals = (vis >= vis[k] - 10) & (np.arange(f_k.size) != k)
        overlap = rivals & (f_k * (1 + z_k) > lo) & (f_k * (1 - z_k) < hi)
        out.append({"frequency_hz": float(f_k[k]), "damping_ratio": float(z_k[k]), "visibility_db": float(vis[k]),
                    "separated": bool(not overlap.any() and lo >= fmin and hi <= fmax)})
    return out
