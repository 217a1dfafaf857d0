"""The closed loop: fit the base model, add library candidates while the evidence asks for them, and decide.

Method, statistics and sources: :mod:`handarm.analysis.diagnosis`.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from tqdm import tqdm

from handarm.analysis.diagnosis.family import Candidate, Family
from handarm.analysis.diagnosis.observation import (
    ALPHA,
    Observation,
    as_estimated,
    chi2_stats,
    error_per_channel,
    fine_grid,
    residual,
    residual_map,
)
from handarm.errors import ParameterError
from handarm.settings import Settings, require_in, require_int

#: An effect is added when it lowers BIC by more than this ("very strong" evidence, Kass & Raftery 1995).
DELTA_BIC = 10.0
MAX_EFFECTS = 4
#: "Mostly explained": the accepted effects remove at least this share of the model error in excess of noise
#: (``sqrt(max(chi2 / n - 1, 0))``), each with delta BIC above the evidence rule. The default of a family
#: without its own (``Family.mostly``, calibrated on blind studies: the glove family's 0.5 and the FE family's
#: 0.8, see their modules); ``results/diagnosis/study.json`` reports every case's grade.
MOSTLY = 0.5
#: An accepted effect is claimed in a "mostly explained" verdict only if its own step removed this share of the
#: base model's excess error.
CLAIM_SHARE = 0.1
GRADES = ("explained", "mostly_explained", "unexplained", "no_effect")


@dataclass(frozen=True)
class DiagnosisSettings(Settings):
    """Run parameters of :func:`diagnose` and of the observation it works on.

    ``fmin``/``fmax``/``nperseg``/``smooth_bins``: the H1 band, Welch segment and the smoothing of the repetition
    scatter (:func:`~handarm.analysis.diagnosis.observation.observe`); ``max_effects``: most effects added;
    ``delta_bic``: evidence needed to add one; ``alpha``: level of the residual test; ``n_joint``: candidates
    refitted jointly with the base after the one-at-a-time stage; ``mostly``: share of the excess error the
    accepted effects must remove for a "mostly explained" verdict (``None``: the family's calibrated share,
    else :data:`MOSTLY`).
    """

    fmin: float = 5.0
    fmax: float = 500.0
    nperseg: int = 8192
    smooth_bins: int = 5
    max_effects: int = MAX_EFFECTS
    delta_bic: float = DELTA_BIC
    alpha: float = ALPHA
    n_joint: int = 3
    mostly: float | None = None
    settle: bool = True

    def validate(self) -> None:
        if not 0 < self.fmin < self.fmax:
            raise ParameterError("fmin", f"need 0 < fmin < fmax, got {self.fmin}, {self.fmax}")
        require_int("nperseg", self.nperseg, 16)
        require_int("smooth_bins", self.smooth_bins, 0)
        require_int("max_effects", self.max_effects, 0)
        require_int("n_joint", self.n_joint, 1)
        require_in("alpha", self.alpha, 0.0, 1.0)
        require_in("delta_bic", self.delta_bic, 0.0, float("inf"))
        if self.mostly is not None:
            require_in("mostly", self.mostly, 0.0, 1.0)


@dataclass
class Fit:
    effects: list[tuple[Candidate, np.ndarray]]
    base_x: np.ndarray
    chi2: float
    k: int
    bic: float
    p_noise: float
    uncertainty: list[np.ndarray]
    predicted: np.ndarray
    n_eval: int

    def physical(self, family) -> list[dict]:
        return [family.physical(c, x, s) for (c, x), s in zip(self.effects, self.uncertainty)]


def fit_effects(obs: Observation, family: Family, effects: list[Candidate], *, base_x0=None, prior_x=(),
                fit_base: bool = True, max_nfev: int = 60, fixed_x=()) -> Fit:
    """Least-squares fit of the base parameters (optionally) and the given effects' parameters jointly.

    ``fixed_x`` are the values of the first effects, held fixed (a screening fit of one more effect on an
    earlier fit: the cost of a step's screening stays that of a 1-3 parameter fit however many effects are in);
    ``prior_x`` are starting values for the next ones (earlier fits); the others start from their ``x0``, the
    last one from the best of its ``starts`` when it lists some.
    """
    f_fine = fine_grid(obs)
    b0 = np.asarray(family.base_x0 if base_x0 is None else base_x0, float)
    nb = b0.size if fit_base else 0
    fixed = [np.asarray(x, float) for x in fixed_x]
    free = effects[len(fixed):]
    x0s = [np.asarray(x, float) for x in prior_x] + [np.asarray(c.x0, float) for c in free[len(prior_x):]]
    sizes = [len(c.names) for c in free]
    lo = np.concatenate([family.base_lower[:nb]] + [np.asarray(c.lower, float) for c in free])
    hi = np.concatenate([family.base_upper[:nb]] + [np.asarray(c.upper, float) for c in free])
    calls = [0]

    def split(x, held=fixed):
        base = x[:nb] if fit_base else b0
        xs, i = list(held), nb
        for s in sizes:
            xs.append(x[i:i + s])
            i += s
        return base, xs

    def predict(x):
        calls[0] += 1
        base, xs = split(x)
        return as_estimated(family.predict(base, list(zip(effects, xs)), f_fine), obs)

    def fun(x):
        return residual(obs, predict(x))

    def solve(start):
        start = np.clip(start, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
        return least_squares(fun, start, bounds=(lo, hi), method="trf", x_scale="jac", diff_step=1e-4,
                             xtol=1e-10, ftol=1e-10, max_nfev=max_nfev)

    x_start = np.concatenate([b0[:nb]] + x0s) if (nb or x0s) else np.zeros(0)
    if x_start.size == 0:
        P = predict(x_start)
        chi2 = float(np.sum(residual(obs, P) ** 2))
        k = (0 if fit_base else b0.size) + sum(x.size for x in fixed)
        bic, p = chi2_stats(obs, chi2, k)
        return Fit(list(zip(effects, fixed)), b0, chi2, k, bic, p, [np.full(x.size, np.nan) for x in fixed], P,
                   calls[0])
    # Multi-start over the candidates' listed starting points (e.g. a strap frequency grid): the cheap
    # effect-only cost picks the start, then the joint fit polishes.
    if len(free) > len(prior_x) and effects[-1].starts:
        best = None
        for st in effects[-1].starts:
            x = x_start.copy()
            x[-sizes[-1]:] = st
            c = float(np.sum(fun(np.clip(x, lo, hi)) ** 2))
            if best is None or c < best[0]:
                best = (c, x)
        x_start = best[1]
    sol = solve(x_start)
    x = sol.x
    chi2 = float(2 * sol.cost)
    # the base parameters and the fixed effects' were fitted too, earlier
    k = x.size + (0 if fit_base else b0.size) + sum(v.size for v in fixed)
    # Parameter uncertainty from the Gauss-Newton covariance, inflated by kappa and the residual level.
    J = sol.jac
    try:
        cov = np.linalg.pinv(J.T @ J) * obs.kappa * max(chi2 / max(obs.n_data - k, 1), 1.0)
        sd = np.sqrt(np.maximum(np.diag(cov), 0))
    except np.linalg.LinAlgError:
        sd = np.full(k, np.nan)
    base, xs = split(x)
    _, sds = split(sd, [np.full(v.size, np.nan) for v in fixed])
    bic, p = chi2_stats(obs, chi2, k)
    return Fit(list(zip(effects, xs)), np.asarray(base), chi2, k, bic, p, sds, predict(x), calls[0])


@dataclass
class Diagnosis:
    observation: Observation
    family: str
    base: Fit
    steps: list[dict]
    final: Fit
    claimed: list[dict]
    verdict: str
    explained: bool
    ranking: list[list[dict]]
    error_before: dict[str, float]
    error_after: dict[str, float]
    residual_before: list[dict]
    residual_after: list[dict]
    seconds: float
    settings: DiagnosisSettings | None = None
    grade: str = "unexplained"  # one of GRADES
    stop: str = "max_effects"  # why the stepping ended: noise, evidence, candidates, settled or max_effects


def diagnose(obs: Observation, family: Family, settings: DiagnosisSettings | None = None, *,
             progress: bool = False) -> Diagnosis:
    """Fit the base model, then add library candidates while the evidence asks for them (package docstring)."""
    s = settings or DiagnosisSettings()
    t0 = time.perf_counter()
    if tuple(obs.channels) != tuple(family.channels):
        missing = [c for c in family.channels if c not in obs.channels]
        note = f" (missing {missing[0]!r})" if missing else ""
        raise ParameterError("channels", f"channels {list(obs.channels)} do not match the {family.name} "
                                         f"model's {list(family.channels)}{note}")
    eps = float(family.model_accuracy)
    if eps > 0:
        # the model's own numerical accuracy is an error term too (relative, per bin): without it a tiny
        # parameter tweak that absorbs reduced-model error can look like evidence
        obs = dataclasses.replace(obs, var=obs.var + (eps * np.abs(obs.H)) ** 2)
    base = fit_effects(obs, family, [])
    current, accepted, steps, ranking, fits = base, [], [], [], [base]
    stop = "max_effects"
    for _ in range(s.max_effects):
        cands = [c for c in family.candidates() if c.label not in {a.label for a in accepted}
                 and family.compatible(c, accepted)]
        joint, table = _rank(obs, family, cands, accepted, current, s.n_joint, progress)
        ranking.append(table)
        if not joint:
            stop = "candidates"
            break
        best_bic, best_c, best_fit = joint[0]
        gain = current.bic - best_bic
        steps.append({"candidate": best_c.label, "delta_bic": float(gain), "p_noise_before": current.p_noise,
                      "p_noise_after": best_fit.p_noise, "accepted": bool(gain > s.delta_bic),
                      "error_before": error_per_channel(obs, current.predicted)["all"],
                      "error_after": error_per_channel(obs, best_fit.predicted)["all"]})
        if gain <= s.delta_bic:
            stop = "evidence"
            break
        accepted.append(best_c)
        current = best_fit
        fits.append(current)
        steps[-1]["excess_removed"] = 1.0 - excess(current, obs.n_data) / max(excess(base, obs.n_data), 1e-300)
        if current.p_noise >= s.alpha:
            stop = "noise"
            break
        if s.settle and settled([excess(f, obs.n_data) for f in fits]):
            stop = "settled"
            break
    claimed, verdict, explained, grade, final = _verdict(family, fits, accepted, steps, s.alpha, obs.n_data,
                                                         getattr(family, "mostly", MOSTLY)
                                                         if s.mostly is None else s.mostly)
    return Diagnosis(obs, family.name, base, steps, final, claimed, verdict, explained, ranking,
                     error_per_channel(obs, base.predicted), error_per_channel(obs, final.predicted),
                     residual_map(obs, base.predicted), residual_map(obs, final.predicted),
                     time.perf_counter() - t0, s, grade, stop)


def _rank(obs, family, cands, accepted, current, n_joint, progress):
    """One step's candidates: each alone on the current fit (base and accepted effects fixed), then the best
    ``n_joint`` refitted jointly with the base parameters and every accepted effect from two starts; returns the
    joint fits sorted by BIC and the step's table."""
    prev_x = [x for _, x in current.effects]
    quick, seconds = [], {}
    bar = tqdm(total=len(cands) + 2 * min(n_joint, len(cands)), desc=f"step {len(accepted) + 1}: candidates",
               disable=not progress, leave=False, unit="fit")
    for c in cands:
        t0 = time.perf_counter()
        fit = fit_effects(obs, family, accepted + [c], base_x0=current.base_x, fit_base=False, fixed_x=prev_x)
        seconds[c.label] = time.perf_counter() - t0
        quick.append((fit.bic, c, fit))
        bar.update()
    quick.sort(key=lambda t: t[0])
    joint = []
    for _, c, fit in quick[:n_joint]:
        # from the current base estimate and from the nominal one (the base fit may have absorbed part of the
        # effect and sit in a poor basin)
        t0 = time.perf_counter()
        tries = []
        for b in (current.base_x, family.base_x0):
            tries.append(fit_effects(obs, family, accepted + [c], base_x0=b, prior_x=[x for _, x in fit.effects],
                                     max_nfev=200))
            bar.update()
        seconds[c.label] += time.perf_counter() - t0
        j = min(tries, key=lambda t: t.chi2)
        joint.append((j.bic, c, j))
    bar.close()
    joint.sort(key=lambda t: t[0])

    def row(c, f, **extra):
        return {"candidate": c.label, "bic": float(f.bic), "delta_bic": float(current.bic - f.bic),
                "p_noise": f.p_noise, "error_all": error_per_channel(obs, f.predicted)["all"],
                "parameters": f.physical(family)[-1], "seconds": seconds[c.label], **extra}

    table = [row(c, f) for _, c, f in joint] + [row(c, f, stage="alone") for _, c, f in quick[n_joint:]]
    return joint, table


def excess(fit: Fit, n_data: int) -> float:
    """The model error in excess of noise, in units of the noise: ``sqrt(max(chi2 / n - 1, 0))``."""
    return float(np.sqrt(max(fit.chi2 / n_data - 1.0, 0.0)))


def settled(excesses: list[float]) -> bool:
    """Whether further steps can no longer change the verdict's claims.

    ``excesses``: the error in excess of noise (:func:`excess`) of the base fit and after each accepted effect.
    The claimed set is frozen when the last step removed less than :data:`CLAIM_SHARE` of the base excess (claims
    are a run of such steps from the first, :func:`_verdict`) or what is left is less than that share (no later
    step can remove it). A frozen verdict changes only if later steps take the residual all the way to noise; the
    loop gives that up when what is left is more than the last step removed (steps shrink: in the blind studies
    the steps after a frozen claim removed 1-3 % each). Saves the costliest steps, those that only absorb a
    model-form mismatch.
    """
    if len(excesses) < 2 or excesses[0] <= 0:
        return False
    e0, left, last = excesses[0], excesses[-1], excesses[-2] - excesses[-1]
    frozen = last < CLAIM_SHARE * e0 or left < CLAIM_SHARE * e0
    return bool(frozen and left > last)


def _verdict(family, fits: list[Fit], accepted, steps, alpha, n_data: int,
             mostly: float = MOSTLY) -> tuple[list[dict], str, bool, str, Fit]:
    """The graded verdict (``fits``: the base fit, then the fit after each accepted effect).

    ``explained``: the residual after the accepted effects passes the noise test. ``mostly_explained``: the first
    ``k`` accepted effects, each removing at least :data:`CLAIM_SHARE` of the base model's error in excess of
    noise, remove at least ``mostly`` of it together; those ``k`` are claimed and what is left is stated (effects
    after them that remove less are what absorbs a form mismatch, not claimed). Else ``unexplained``, or
    ``no_effect`` when the base model's residual is noise. Returns the claims, the text, whether the residual is
    explained, the grade and the fit the claims come from.
    """
    base, current = fits[0], fits[-1]
    names = " + ".join(c.label for c in accepted)
    if accepted and current.p_noise >= alpha:
        return current.physical(family), (f"explained: the residual is traced to {names}; what is left passes the "
                                          f"noise test (p = {current.p_noise:.2f})"), True, "explained", current
    if not accepted and base.p_noise >= alpha:
        return [], f"no effect: the base model's residual is what noise explains (p = {base.p_noise:.2f})", True, \
            "no_effect", base
    e0 = excess(base, n_data)
    k = 0
    while k < len(accepted) and e0 > 0 and (excess(fits[k], n_data) - excess(fits[k + 1], n_data)) / e0 >= CLAIM_SHARE:
        k += 1
    if k and 1.0 - excess(fits[k], n_data) / e0 >= mostly:
        fit, e1 = fits[k], excess(fits[k], n_data)
        claimed = " + ".join(c.label for c in accepted[:k])
        rest = f"; the later steps ({', '.join(c.label for c in accepted[k:])}) remove less and are not claimed" \
            if k < len(accepted) else ""
        return fit.physical(family), (
            f"mostly explained: {claimed} removes {100 * (1 - e1 / e0):.0f} % of the error in excess of noise "
            f"({e0:.1f} -> {e1:.1f} noise sds); what is left ({e1:.1f} noise sds, residual p = {fit.p_noise:.2g}) "
            f"is a model-form mismatch or an effect outside the library{rest}"), False, "mostly_explained", fit
    tried = ", ".join(s["candidate"] for s in steps) or "none"
    return [], ("unexplained: no library candidate brings the residual down to the noise level "
                f"(best tried: {tried}; p = {current.p_noise:.2g} after); no effect is attributed"), False, \
        "unexplained", base
