"""The diagnosis loop on a list of measured natural frequencies (no curves), as published tables give them.

Candidates that move natural frequencies (the family's ``frequencies(effects)``), one parameter each, are fitted by
a grid and a bounded scalar search; the evidence is ``BIC = chi2 + k ln n`` with relative frequency errors over the
measurement scatter ``sigma``. Published lists have no mode shapes, so model and measured frequencies are paired
one-to-one by frequency alone (:func:`~handarm.analysis.resonances.match_frequencies`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.stats import chi2 as chi2_dist

from handarm.analysis.diagnosis.loop import DELTA_BIC, MAX_EFFECTS
from handarm.analysis.diagnosis.observation import ALPHA
from handarm.analysis.resonances import match_frequencies

#: The slack within which a target pairs with a model frequency (relative); a target without a partner counts as an
#: error of this size.
PAIRING_TOL = 0.10


def paired_scatter(a, b, floor: float = 0.02) -> tuple[float, int]:
    """Scatter of one measured resonance frequency from two measured lists that report the same resonances (rows
    with both values): robust standard deviation (1.4826 MAD) of their relative difference over sqrt(2), floored
    at ``floor``. Returns the scatter and the number of pairs."""
    pairs = [(x, y) for x, y in zip(a, b) if x is not None and y is not None]
    d = np.array([(y - x) / x for x, y in pairs])
    mad = 1.4826 * np.median(np.abs(d - np.median(d)))
    return float(max(mad / np.sqrt(2), floor)), int(d.size)


@dataclass
class FrequencyDiagnosis:
    targets: np.ndarray
    sigma: float
    base_frequencies: np.ndarray
    steps: list[dict]
    ranking: list[list[dict]]
    claimed: list[dict]
    final_frequencies: np.ndarray
    verdict: str
    score_before: dict
    score_after: dict
    #: the targets the final model leaves without a partner within the pairing slack (what is still unexplained)
    unpartnered: list[float]


def frequency_chi2(f_model: np.ndarray, targets: np.ndarray, sigma: float,
                   tol: float = PAIRING_TOL) -> tuple[float, dict]:
    """chi2 of a one-to-one pairing of model and measured frequencies (relative errors over ``sigma``); a target
    without a model partner within ``tol`` counts as an error of ``tol`` (it cannot be ignored)."""
    m = match_frequencies(f_model, targets, tolerance=tol)
    err = np.full(targets.size, tol)
    for t, fm in m.pairs:
        err[int(np.argmin(np.abs(targets - t)))] = abs(fm - t) / t
    s = m.summary()
    return float(np.sum((err / sigma) ** 2)), {"matched_within_tolerance": len(m.pairs),
                                               "matched_5pct": int(np.sum(err <= 0.05)),
                                               "rms_relative_error": float(np.sqrt(np.mean(err**2))),
                                               "model_unmatched": s.get("model_unmatched")}


def diagnose_frequencies(targets, family, *, sigma: float, tol: float = PAIRING_TOL, fmax: float | None = None,
                         max_effects: int = MAX_EFFECTS, delta_bic: float = DELTA_BIC) -> FrequencyDiagnosis:
    """The diagnosis loop on a list of measured natural frequencies (no curves): candidates that move natural
    frequencies (the family's ``frequencies(effects)``), one parameter each, fitted by a grid and a bounded
    scalar search; evidence BIC = chi2 + k ln n (relative errors over ``sigma``)."""
    targets = np.sort(np.asarray(targets, float))
    fmax = fmax or 1.15 * targets.max()
    n = targets.size

    def score(effects):
        f = family.frequencies(effects)
        f = f[f <= fmax]
        return frequency_chi2(f, targets, sigma, tol) + (f,)

    chi0, s0, f0 = score([])
    current = (chi0 + 0.0, [], s0, f0)
    steps, ranking = [], []
    for _ in range(max_effects):
        rows = []
        for c in family.candidates():
            if len(c.names) != 1 or c.family in ("strap", "tissue_damping") or \
                    c.label in {e.label for e, _ in current[1]}:
                continue
            grid = np.linspace(c.lower[0], c.upper[0], 13)
            vals = [score(current[1] + [(c, np.array([g]))])[0] for g in grid]
            i = int(np.argmin(vals))
            lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
            res = minimize_scalar(lambda v, c=c, prior=current[1]: score(prior + [(c, np.array([v]))])[0],
                                  bounds=(lo, hi), method="bounded", options={"xatol": 1e-3})
            x = np.array([res.x if res.fun < vals[i] else grid[i]])
            chi, s, f = score(current[1] + [(c, x)])
            k = len(current[1]) + 1
            rows.append({"candidate": c.label, "chi2": chi, "bic": chi + k * np.log(n),
                         "parameters": family.physical(c, x, np.full(1, np.nan)), "score": s, "_c": c, "_x": x,
                         "_f": f})
        rows.sort(key=lambda r: r["bic"])
        cur_bic = current[0] + len(current[1]) * np.log(n)
        for r in rows:
            r["delta_bic"] = float(cur_bic - r["bic"])
        ranking.append([{k: v for k, v in r.items() if not k.startswith("_")} for r in rows])
        if not rows:
            break
        best = rows[0]
        steps.append({"candidate": best["candidate"], "delta_bic": best["delta_bic"],
                      "accepted": best["delta_bic"] > delta_bic})
        if best["delta_bic"] <= delta_bic:
            break
        current = (best["chi2"], current[1] + [(best["_c"], best["_x"])], best["score"], best["_f"])
    k = len(current[1])
    p = float(chi2_dist.sf(current[0], max(n - k, 1)))
    claimed = [family.physical(c, x, np.full(1, np.nan)) for c, x in current[1]]
    names = " + ".join(c.label for c, _ in current[1])
    if claimed and p >= ALPHA:
        verdict = f"explained: the residual is traced to {names} (chi2 test p = {p:.2f})"
    elif claimed:
        verdict = (f"partly explained: {names} is strongly supported by the evidence, but the remaining residual is "
                   f"more than the measurement scatter (p = {p:.2g})")
    else:
        verdict = "no candidate is supported by the evidence"
    unpartnered = match_frequencies(current[3], targets, tolerance=tol).measured_unmatched
    return FrequencyDiagnosis(targets, sigma, f0, steps, ranking, claimed, current[3], verdict, s0, current[2],
                              unpartnered)
