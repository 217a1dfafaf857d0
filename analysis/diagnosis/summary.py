"""A finished diagnosis as a JSON-ready summary (``report.json``), read by reports and by the blind study."""

from __future__ import annotations

import numpy as np

from handarm.analysis.diagnosis.loop import Diagnosis
from handarm.analysis.resonances import find_resonances, match_frequencies


def summarise(d: Diagnosis, family) -> dict:
    """Everything a report needs of ``d``: verdict, claims, errors before and after, steps, residual maps."""
    n = d.observation.n_data
    return {"family": d.family, "verdict": d.verdict, "explained": d.explained, "claimed": d.claimed,
            "error_before": d.error_before, "error_after": d.error_after,
            # the model error in excess of noise, in units of the noise: sqrt(max(chi2 / n - 1, 0))
            "excess_before": float(np.sqrt(max(d.base.chi2 / n - 1, 0.0))),
            "excess_after": float(np.sqrt(max(d.final.chi2 / n - 1, 0.0))),
            "base": {"chi2_per_datum": d.base.chi2 / d.observation.n_data, "p_noise": d.base.p_noise,
                     "bic": d.base.bic, "parameters": family_base(family, d.base.base_x)},
            "final": {"chi2_per_datum": d.final.chi2 / d.observation.n_data, "p_noise": d.final.p_noise,
                      "bic": d.final.bic},
            "unmatched_resonances_before": unmatched_resonances(d, d.base),
            "unmatched_resonances_after": unmatched_resonances(d, d.final),
            "steps": d.steps, "ranking": d.ranking, "residual_before": d.residual_before,
            "residual_after": d.residual_after, "n_repetitions": d.observation.n_reps,
            "kappa": d.observation.kappa, "n_data": d.observation.n_data, "seconds": d.seconds}


def unmatched_resonances(d: Diagnosis, fit=None, tol: float = 0.05) -> list[dict]:
    """Per channel: resonances (peaks of |T|, :func:`find_resonances`) of the measured mean curve with no model
    peak within ``tol``, and model peaks with no measured partner."""
    o, fit = d.observation, fit or d.base
    rows = []
    for i, ch in enumerate(o.channels):
        meas = [r.frequency_hz for r in find_resonances(o.f_hz, np.abs(o.H[:, i]), min_prominence=0.02)]
        mod = [r.frequency_hz for r in find_resonances(o.f_hz, np.abs(fit.predicted[:, i]), min_prominence=0.02)]
        m = match_frequencies(mod or [1e9], meas or [1e9], tolerance=tol)
        rows.append({"channel": ch, "measured_peaks_hz": [round(x, 2) for x in meas],
                     "measured_without_model_partner_hz": [round(x, 2) for x in m.measured_unmatched if x < 1e8],
                     "model_without_measured_partner_hz": [round(x, 2) for x in m.model_unmatched if x < 1e8]})
    return rows


def family_base(family, x) -> dict:
    """The base parameters of ``family`` at fit values ``x``, in physical units."""
    return {n: float(v) for n, v in zip(family.base_names, np.exp(x))}
