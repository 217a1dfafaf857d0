"""A finished diagnosis as a JSON-ready summary (``report.json``), read by reports and by the blind study."""

from __future__ import annotations

import numpy as np

from handarm.analysis.diagnosis.loop import Diagnosis
from handarm.analysis.resonances import find_resonances, match_frequencies


def summarise(d: Diagnosis, family) -> dict:
    """Everything a report needs of ``d``: verdict, claims, errors before and after, steps, residual maps."""
    n = d.observation.n_data
    return {"family": d.family, "verdict": d.verdict, "grade": d.grade, "explained": d.explained,
            "claimed": d.claimed,
            "error_before": d.error_before, "error_after": d.error_after,
            # the model error in excess of noise, in units of the noise: sqrt(max(chi2 / n - 1, 0))
            "excess_before": float(np.sqrt(max(d.base.chi2 / n - 1, 0.0))),
            "excess_after": float(np.sqrt(max(d.final.chi2 / n - 1, 0.0))),
            "base": {"chi2_per_datum": d.base.chi2 / d.observation.n_data, "p_noise": d.base.p_noise,
                     "bic": d.base.bic, "parameters": family_base(family, d.base.base_x),
                     "at_bounds": at_bounds(family, d.base.base_x)},
            "final": {"chi2_per_datum": d.final.chi2 / d.observation.n_data, "p_noise": d.final.p_noise,
                      "bic": d.final.bic},
            "unmatched_resonances_before": unmatched_resonances(d, d.base),
            "unmatched_resonances_after": unmatched_resonances(d, d.final),
            "steps": d.steps, "ranking": d.ranking, "residual_before": d.residual_before,
            "residual_after": d.residual_after, "n_repetitions": d.observation.n_reps,
            "kappa": d.observation.kappa, "n_data": d.observation.n_data, "stop": d.stop, "seconds": d.seconds,
            "localisation": d.localisation.summary() if d.localisation is not None else None}


def unmatched_resonances(d: Diagnosis, fit=None, tol: float = 0.05) -> list[dict]:
    """Per channel: resonances (peaks of |T|, :func:`find_resonances`) of the measured mean curve with no model
    peak within ``tol``, and model peaks with no measured partner. A measured peak must stand three noise
    standard deviations above its valley (the observation's variance of the mean)."""
    o, fit = d.observation, fit or d.base
    rows = []
    for i, ch in enumerate(o.channels):
        noise = np.sqrt(o.var[:, i]) / np.maximum(np.abs(o.H[:, i]), 1e-300)  # relative sd of the measured mean
        meas = [r.frequency_hz for r in find_resonances(o.f_hz, np.abs(o.H[:, i]), min_prominence=0.02,
                                                         noise=noise)]
        mod = [r.frequency_hz for r in find_resonances(o.f_hz, np.abs(fit.predicted[:, i]), min_prominence=0.02)]
        m = match_frequencies(mod or [1e9], meas or [1e9], tolerance=tol)
        rows.append({"channel": ch, "measured_peaks_hz": [round(x, 2) for x in meas],
                     "measured_without_model_partner_hz": [round(x, 2) for x in m.measured_unmatched if x < 1e8],
                     "model_without_measured_partner_hz": [round(x, 2) for x in m.model_unmatched if x < 1e8]})
    return rows


def at_bounds(family, x, rel: float = 1e-3) -> list[dict]:
    """Base parameters whose fit stopped within ``rel`` of the log-range from a bound: the fit wanted to go
    further, so the base model compensates with this parameter for something it lacks (or the bound is too
    tight)."""
    lo, hi = np.asarray(family.base_lower, float), np.asarray(family.base_upper, float)
    out = []
    for n, v, a, b in zip(family.base_names, np.asarray(x, float), lo, hi):
        for side, edge in (("lower", a), ("upper", b)):
            if abs(v - edge) <= rel * (b - a):
                out.append({"parameter": n, "value": float(np.exp(v)), "bound": side})
    return out


def family_base(family, x) -> dict:
    """The base parameters of ``family`` at fit values ``x``, in physical units."""
    return {n: float(v) for n, v in zip(family.base_names, np.exp(x))}
