"""The biodynamic quantities the field compares models with: driving-point impedance against a reference,
frequency weightings derived from absorbed power, and daily exposures with them.

- ISO 10068 gives the hand-arm driving-point impedance as modulus and phase at one-third-octave centres, 10-500
  Hz (:func:`iso10068_reference`: Annex A, each with its range); a reference file (:func:`read_reference`) carries
  such values with an optional band (``lower``, ``upper``), and :func:`reference_score` counts the model values
  inside the band (and the phases inside theirs, where given) and the rms errors in dB and degrees.
- Energy-based exposure (the vibration power absorbed in the hand-arm as a predictor of injury; Dong et al.,
  the first paper's closing remark on "appropriate frequency weightings for ... different components"):
  :func:`derived_weighting` is the weighting under which a unit weighted acceleration dissipates the same power
  (or stores the same strain energy) in a segment at every frequency. With ``P(f)`` the segment's absorbed power
  per unit rms acceleration squared, the acceleration that dissipates a fixed power is ``a_eq = 1 / sqrt(P)``
  (an equal-power contour), and the weighting is its inverse, ``W = sqrt(P / P_max)``: normalised to 1 at its
  maximum, as ISO 5349-1's Wh is normalised to about 1 on its 8-16 Hz plateau.
- :func:`third_octave_spectrum` and :func:`weighted_rms` give the frequency-weighted rms acceleration of a handle
  signal (ISO 5349-1, eq. 1: ``a_w = sqrt(sum (W_i a_i)^2)`` over one-third-octave bands) and
  :func:`daily_exposure` its A(8) ``= a_w sqrt(T / 8 h)`` (ISO 5349-1, eq. 2).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from handarm.analysis.weighting import wh
from handarm.core.errors import DataFileError, ParameterError
from handarm.core.io import read_csv

#: Preferred numbers of the one-third-octave series (IEC 61260-1, base 10), one decade.
_NOMINAL = (1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0)
#: The band of ISO 10068's reference values (Hz).
ISO10068_BAND_HZ = (10.0, 500.0)


def third_octave_centres(fmin: float = ISO10068_BAND_HZ[0], fmax: float = ISO10068_BAND_HZ[1]
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Exact (``10^(n/10)``) and nominal one-third-octave centre frequencies within ``[fmin, fmax]`` (Hz)."""
    if not (0 < fmin < fmax) or not np.isfinite(fmax):
        raise ParameterError("band", f"need 0 < fmin < fmax, got {fmin!r}, {fmax!r}")
    n = np.arange(int(np.floor(10 * np.log10(fmin))), int(np.ceil(10 * np.log10(fmax))) + 1)
    nominal = np.array([_NOMINAL[k % 10] * 10.0 ** (k // 10) for k in n])
    keep = (nominal >= fmin * (1 - 1e-9)) & (nominal <= fmax * (1 + 1e-9))  # bands named by their nominal centre
    return 10.0 ** (n[keep] / 10), nominal[keep]


@dataclass(frozen=True)
class Reference:
    """Reference modulus and phase (deg) on frequencies (Hz), with an optional band (NaN where not given)."""

    source: str
    frequency_hz: np.ndarray
    modulus: np.ndarray
    phase_deg: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    phase_lower: np.ndarray | None = None
    phase_upper: np.ndarray | None = None


def iso10068_reference(axis: str) -> Reference:
    """ISO 10068:2012 Annex A's reference along hand axis ``axis`` (``x``, ``y``, ``z``): modulus and phase, each
    with its range (:func:`handarm.core.reference.iso10068`)."""
    from handarm.core.reference import ISO10068, iso10068

    refs = iso10068()
    if axis not in refs:
        raise ParameterError("axis", f"ISO 10068 gives x, y and z, not {axis!r}")
    r = refs[axis]
    return Reference(f"{ISO10068} ({axis}_h)", r.frequency_hz, r.modulus, r.phase_deg, r.modulus_lower,
                     r.modulus_upper, r.phase_lower, r.phase_upper)


def _column(rows, name, path, *, required=True) -> np.ndarray:
    if not rows or name not in rows[0]:
        if required:
            raise DataFileError(path, f"has no column {name!r} (need frequency_hz, modulus, phase_deg; "
                                      f"optional lower, upper)")
        return np.full(len(rows), np.nan)
    out = []
    for i, r in enumerate(rows, start=2):
        v = (r[name] or "").strip()
        if not v and not required:
            out.append(np.nan)
            continue
        try:
            out.append(float(v))
        except ValueError:
            raise DataFileError(path, f"line {i}, column {name!r}: not a number ({v!r})") from None
    return np.array(out)


def read_reference(path: str | Path) -> Reference:
    """A reference curve from CSV: ``frequency_hz, modulus, phase_deg[, lower, upper]`` (bounds may be blank)."""
    path = Path(path)
    rows = [r for r in read_csv(path) if not (r.get("frequency_hz") or "").startswith("#")]
    if not rows:
        raise DataFileError(path, "has no data rows")
    known = {"frequency_hz", "modulus", "phase_deg", "lower", "upper"}
    unknown = [c for c in rows[0] if c not in known]
    if unknown:
        raise DataFileError(path, f"unknown column {unknown[0]!r}; known: {', '.join(sorted(known))}")
    f, mod, ph = (_column(rows, c, path) for c in ("frequency_hz", "modulus", "phase_deg"))
    lo, hi = (_column(rows, c, path, required=False) for c in ("lower", "upper"))
    if np.any(f <= 0) or np.any(np.diff(f) <= 0):
        raise DataFileError(path, "frequency_hz must be positive and increasing")
    if np.any(mod <= 0):
        raise DataFileError(path, "modulus must be positive")
    bad = ~np.isnan(lo) & ~np.isnan(hi) & ((lo > mod) | (hi < mod))
    if bad.any():
        raise DataFileError(path, f"line {int(np.argmax(bad)) + 2}: the band [lower, upper] must hold the modulus")
    return Reference(str(path), f, mod, ph, lo, hi)


def interpolate(f_hz, values, at_hz) -> np.ndarray:
    """Complex ``values`` on ``f_hz`` at ``at_hz``: log-log in modulus, linear in unwrapped phase over log f."""
    f, v, at = np.asarray(f_hz, float), np.asarray(values), np.asarray(at_hz, float)
    if at.min() < f.min() * (1 - 1e-9) or at.max() > f.max() * (1 + 1e-9):
        raise ParameterError("frequencies", f"{at.min():g}-{at.max():g} Hz lies outside the computed "
                                            f"{f.min():g}-{f.max():g} Hz")
    mod = np.exp(np.interp(np.log(at), np.log(f), np.log(np.abs(v))))
    ph = np.interp(np.log(at), np.log(f), np.unwrap(np.angle(v)))
    return mod * np.exp(1j * ph)


def reference_score(f_hz, values, ref: Reference) -> dict:
    """Model ``values`` (complex, on ``f_hz``) against ``ref`` inside the computed band: how many reference
    frequencies with a band hold the model modulus, and the rms modulus error (dB) and phase error (deg).

    The uninformed baseline beside them: the rms errors of the best constant (the reference's own spread in dB
    and degrees), which a model must beat to say more about the curve's shape than its level."""
    keep = (ref.frequency_hz >= np.min(f_hz)) & (ref.frequency_hz <= np.max(f_hz))
    if not keep.any():
        raise ParameterError("reference", f"{ref.source}: no reference frequency inside the computed band")
    m = interpolate(f_hz, values, ref.frequency_hz[keep])
    banded = ~np.isnan(ref.lower[keep]) & ~np.isnan(ref.upper[keep])
    inside = banded & (np.abs(m) >= np.nan_to_num(ref.lower[keep])) & (np.abs(m) <= np.nan_to_num(ref.upper[keep]))
    err_db = 20 * np.log10(np.abs(m) / ref.modulus[keep])
    err_deg = (np.degrees(np.angle(m)) - ref.phase_deg[keep] + 180) % 360 - 180
    ref_db, ref_deg = 20 * np.log10(ref.modulus[keep]), ref.phase_deg[keep]
    phase = {}
    if ref.phase_lower is not None and ref.phase_upper is not None:
        deg = np.degrees(np.angle(m))
        phase = {"phase_inside_band": int(np.sum((deg >= ref.phase_lower[keep]) & (deg <= ref.phase_upper[keep])))}
    return phase | {"n_compared": int(keep.sum()), "n_with_band": int(banded.sum()), "inside_band": int(inside.sum()),
            "rms_error_db": float(np.sqrt(np.mean(err_db**2))), "rms_error_deg": float(np.sqrt(np.mean(err_deg**2))),
            "mean_error_db": float(np.mean(err_db)), "constant_rms_error_db": float(np.std(ref_db)),
            "constant_rms_error_deg": float(np.std(ref_deg))}


def derived_weighting(quantity: np.ndarray) -> np.ndarray:
    """The weighting that makes ``quantity`` (absorbed power or strain energy per unit rms acceleration squared,
    on a frequency grid) per unit *weighted* acceleration flat: ``sqrt(q / max q)`` (module docstring)."""
    q = np.asarray(quantity, float)
    if q.size == 0 or not np.all(np.isfinite(q)) or np.any(q < 0) or q.max() <= 0:
        raise ParameterError("quantity", "needs finite, non-negative values, not all zero")
    return np.sqrt(q / q.max())


def wh_maximum_hz(f_hz) -> float:
    """Frequency of |Wh|'s maximum on a grid (ISO 5349-1; near 12.5 Hz)."""
    f = np.asarray(f_hz, float)
    return float(f[np.argmax(np.abs(wh(f)))])


def third_octave_spectrum(signal, fs: float, centres_hz) -> np.ndarray:
    """Rms acceleration in each one-third-octave band (edges ``f_c 2^(+-1/6)``) of a signal, from its Welch
    power spectral density (Hann, 1 s segments or the whole record if shorter)."""
    from scipy.signal import welch

    x = np.asarray(signal, float).ravel()
    if x.size < 16 or not np.all(np.isfinite(x)):
        raise ParameterError("signal", "needs at least 16 finite samples")
    if not np.isfinite(fs) or fs <= 0:
        raise ParameterError("fs", f"must be a positive sampling rate, got {fs!r}")
    f, psd = welch(x - x.mean(), fs=fs, nperseg=min(x.size, int(fs)), window="hann", detrend=False)
    df = f[1] - f[0]
    out = []
    for fc in np.asarray(centres_hz, float):
        band = (f >= fc * 2 ** (-1 / 6)) & (f < fc * 2 ** (1 / 6))
        out.append(np.sqrt(psd[band].sum() * df))
    return np.array(out)


def weighted_rms(band_rms, weights) -> float:
    """Frequency-weighted rms ``sqrt(sum (W_i a_i)^2)`` over bands (ISO 5349-1, eq. 1)."""
    a, w = np.asarray(band_rms, float), np.abs(np.asarray(weights))
    if a.shape != w.shape:
        raise ParameterError("weights", f"{w.size} weights for {a.size} bands")
    return float(np.sqrt(np.sum((w * a) ** 2)))


def daily_exposure(a_w: float, hours: float) -> float:
    """A(8) ``= a_w sqrt(T / 8 h)`` (ISO 5349-1, eq. 2) for an exposure of ``hours`` a day."""
    if not np.isfinite(hours) or not 0 < hours <= 24:
        raise ParameterError("hours", f"daily exposure time must be in (0, 24] h, got {hours!r}")
    return float(a_w * np.sqrt(hours / 8.0))
