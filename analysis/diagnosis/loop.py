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
from handarm.analysis.diagnosis.localise import Localisation, localise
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
from handarm.analysis.diagnosis.verdict import MOSTLY, excess, settled, verdict
from handarm.core.errors import ParameterError
from handarm.core.settings import Settings, require_in, require_int

#: An effect is added when it lowers BIC by more than this ("very strong" evidence, Kass & Raftery 1995).
DELTA_BIC = 10.0
MAX_EFFECTS = 4


@dataclass(frozen=True)
class DiagnosisSettings(Settings):
    """Run parameters of :func:`diagnose` and of the observation it works on.

    ``fmin``/``fmax``/``nperseg``/``smooth_bins``: the H1 band, Welch segment and the smoothing of the repetition
    scatter (:func:`~handarm.analysis.diagnosis.observation.observe`); ``max_effects``: most effects added;
    ``delta_bic``: evidence needed to add one; ``alpha``: level of the residual test; ``n_joint``: candidates
    refitted jointly with the base after the one-at-a-time stage; ``mostly``: share of the excess error the
    accepted effects must remove for a "mostly explained" verdict (``None``: the family's calibrated share,
    else :data:`MOSTLY`); ``settle``: stop stepping once further steps cannot change the claims
    (:func:`settled`) instead of stepping on until the evidence or ``max_effects`` stops it; ``workers``:
    processes that fit a step's candidates (1: this process; more need the ``fork`` start method, and a
    diagnosis inside a worker of a parallel study keeps 1).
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
    workers: int = 1

    def validate(self) -> None:
        if not 0 < self.fmin < self.fmax:
            raise ParameterError("fmin", f"need 0 < fmin < fmax, got {self.fmin}, {self.fmax}")
        require_int("nperseg", self.nperseg, 16)
        require_int("smooth_bins", self.smooth_bins, 0)
        require_int("max_effects", self.max_effects, 0)
        require_int("n_joint", self.n_joint, 1)
        require_int("workers", self.workers, 1)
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
    localisation: Localisation | None = None  # where the base model's residual is (localise module)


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
    with _Fitter(obs, family, s.workers) as fitter:
        base, steps, fits, accepted, ranking, stop, where = _step(fitter, obs, family, s, progress)
    claimed, text, explained, grade, final = verdict(family, fits, accepted, steps, s.alpha, obs.n_data,
                                                         getattr(family, "mostly", MOSTLY)
                                                         if s.mostly is None else s.mostly)
    return Diagnosis(obs, family.name, base, steps, final, claimed, text, explained, ranking,
                     error_per_channel(obs, base.predicted), error_per_channel(obs, final.predicted),
                     residual_map(obs, base.predicted), residual_map(obs, final.predicted),
                     time.perf_counter() - t0, s, grade, stop, where)


def _step(fitter, obs, family, s, progress):
    """The base fit, where its residual is, then (unless the base residual is noise already) one accepted effect per
    step while the evidence asks for them;
    returns the base fit, the steps, the fit after each accepted effect, the accepted candidates, the rankings, why
    it stopped and the localisation.

    When the residual sits at one location, the first step screens its candidates on the base fitted to the
    other locations' channels (those that agree) instead of the base over every channel, which has absorbed part
    of that location's misfit, and refits the best from that base too."""
    (base, _), = fitter.map([([], {})])
    where = localise(obs, family, base, lambda o, fam: _timed_fit([], {}, o, fam)[0], s.alpha)
    current, accepted, steps, ranking, fits = base, [], [], [], [base]
    if base.p_noise >= s.alpha:
        # nothing to explain: a step could only fit the model's own numerical error (a sensor moved by 0.2 mm
        # gained 35 in BIC on a coarse-mesh lab case with no effect at all, its base residual at p = 1)
        return base, steps, fits, accepted, ranking, "noise", where
    stop = "max_effects"
    for _ in range(s.max_effects):
        cands = [c for c in family.candidates() if c.label not in {a.label for a in accepted}
                 and family.compatible(c, accepted)]
        local = where.base_x if not accepted else None
        joint, table = _rank(fitter, obs, family, cands, accepted, current, s.n_joint, progress, local)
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
    return base, steps, fits, accepted, ranking, stop, where


def _rank(fitter, obs, family, cands, accepted, current, n_joint, progress, local_base=None):
    """One step's candidates: each alone on the current fit (base and accepted effects fixed; the base fitted to
    the agreeing channels, ``local_base``, when given), then the best ``n_joint`` refitted jointly with the base
    parameters and every accepted effect from two starts (three with ``local_base``); returns the joint fits
    sorted by BIC and the step's table."""
    prev_x = [x for _, x in current.effects]
    screen = current.base_x if local_base is None else local_base
    bases = (current.base_x, family.base_x0) + (() if local_base is None else (local_base,))
    bar = tqdm(total=len(cands) + len(bases) * min(n_joint, len(cands)), desc=f"step {len(accepted) + 1}: candidates",
               disable=not progress, leave=False, unit="fit")
    done = fitter.map([(accepted + [c], {"base_x0": screen, "fit_base": False, "fixed_x": prev_x})
                       for c in cands], bar)
    seconds = {c.label: sec for c, (_, sec) in zip(cands, done)}
    quick = sorted(((fit.bic, c, fit) for c, (fit, _) in zip(cands, done)), key=lambda t: t[0])
    # the best refitted from the current base estimate and from the nominal one (the base fit may have absorbed
    # part of the effect and sit in a poor basin)
    top = quick[:n_joint]
    tries = fitter.map([(accepted + [c], {"base_x0": b, "prior_x": [x for _, x in fit.effects], "max_nfev": 200})
                        for _, c, fit in top for b in bases], bar)
    joint = []
    for i, (_, c, _) in enumerate(top):
        starts = tries[len(bases) * i:len(bases) * (i + 1)]
        seconds[c.label] += sum(sec for _, sec in starts)
        j = min((f for f, _ in starts), key=lambda t: t.chi2)
        joint.append((j.bic, c, j))
    bar.close()
    joint.sort(key=lambda t: t[0])

    def row(c, f, **extra):
        return {"candidate": c.label, "bic": float(f.bic), "delta_bic": float(current.bic - f.bic),
                "p_noise": f.p_noise, "error_all": error_per_channel(obs, f.predicted)["all"],
                "parameters": f.physical(family)[-1], "seconds": seconds[c.label], **extra}

    table = [row(c, f) for _, c, f in joint] + [row(c, f, stage="alone") for _, c, f in quick[n_joint:]]
    return joint, table


#: The observation and family of a worker process of :class:`_Fitter` (inherited by ``fork``).
_WORKER: dict = {}


def _init_worker(obs, family) -> None:
    _WORKER.update(obs=obs, family=family)


def _timed_fit(effects, kw, obs=None, family=None):
    """One fit with one BLAS thread, in this process or a worker: the processes are the parallelism, and the
    result must not depend on how many there are. The fits' optimisers follow the last bits of a BLAS sum, whose
    order changes with the thread count (a glove fit's delta BIC moved by 4 % between one and two threads)."""
    from threadpoolctl import threadpool_limits

    t0 = time.perf_counter()
    with threadpool_limits(1):
        fit = fit_effects(obs or _WORKER["obs"], family or _WORKER["family"], effects, **kw)
    return fit, time.perf_counter() - t0


class _Fitter:
    """Runs :func:`fit_effects` jobs in this process or, with ``workers`` > 1, in forked worker processes that
    keep the family's caches (reduced arms, eigensolutions) from one step to the next."""

    def __init__(self, obs, family, workers: int = 1):
        self.obs, self.family, self.pool = obs, family, None
        if workers > 1:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            if "fork" not in multiprocessing.get_all_start_methods():
                raise ParameterError("workers", "parallel candidate fits need the fork start method; use workers=1")
            self.pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"),
                                            initializer=_init_worker, initargs=(obs, family))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.pool is not None:
            self.pool.shutdown(cancel_futures=True)

    def map(self, jobs, bar=None) -> list[tuple[Fit, float]]:
        """``(fit, seconds)`` of each ``(effects, fit_effects keywords)`` job, in order."""
        if self.pool is None:
            out = []
            for effects, kw in jobs:
                out.append(_timed_fit(effects, kw, self.obs, self.family))
                if bar is not None:
                    bar.update()
            return out
        futures = [self.pool.submit(_timed_fit, effects, kw) for effects, kw in jobs]
        if bar is not None:
            for f in futures:
                f.add_done_callback(lambda _: bar.update())
        return [f.result() for f in futures]
