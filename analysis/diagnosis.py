"""Model-discrepancy diagnosis: residual -> the effect the model lacks -> add it -> error before and after.

The measured quantity is the transmissibility (H1, :mod:`handarm.analysis.transmissibility`) of every response
channel over the repetitions of one measurement set; the model families (:mod:`handarm.analysis.diagnosis_models`)
predict it. This module is family-agnostic and never reads a ground-truth file: it sees measurements only.

Statistics
----------
- **Noise from the data.** Each record's H1 has the random error ``E|dT|^2 = |T|^2 (1 - g^2) / (n_d g^2)``
  (coherence g, n_d Welch averages; Bendat & Piersol, *Random Data*, 4th ed., sec. 9.2.4); averaged over the R
  records and divided by R for the mean curve. The repetitions are independent records, so their scatter
  ``sum_r |T_r - T_mean|^2 / (R (R - 1))`` (smoothed over ``2 w + 1`` bins) checks it: the larger of the two
  is used (scatter beyond noise, e.g. re-positioning between records, is then not mistaken for model error;
  the ratio is reported). Adjacent Welch bins are correlated (Hann window); the correlation of the repetition
  deviations across frequency gives an inflation factor ``kappa = 1 + 2 sum_l rho_l^2`` (lags 1..3), and every
  count of independent data is divided by it.
- **Estimator bias in the model.** H1 with a Hann window of ``n`` samples estimates ``H`` convolved with the
  window's spectral power ``|W(f)|^2`` (flat input spectrum; Bendat & Piersol sec. 11.5). Model curves are
  evaluated on a grid ``oversample`` times finer and convolved with that kernel before comparison, so sharp
  resonances are not mistaken for model error.
- **Residual test.** ``chi2 = sum |T_model - T_mean|^2 / var``; under "model + noise" the mean square
  ``chi2 / (N - k)`` follows an F distribution with ``((N - k) / kappa, N (R - 1) / kappa)`` degrees of
  freedom (N real data, k fitted parameters). The residual is *more than noise* when its p-value is below
  ``alpha`` (1 %). The same test is reported per channel and frequency band.
- **Evidence.** Candidates are ranked by the Bayesian information criterion
  ``BIC = chi2 / kappa + k ln(N / kappa)`` (Schwarz 1978); an effect is added only when it lowers BIC by more
  than 10 ("very strong" evidence, Kass & Raftery 1995), and the loop stops when none does or the residual
  passes the noise test.
- **Model accuracy.** A family may declare ``model_accuracy`` (relative): the FE family's reduced arm matches
  full FE solutions to about 1-2e-3 of the curve (``tests/test_diagnosis.py``, ``results/bench/diagnosis.json``),
  and ``(model_accuracy |T|)^2`` is added to the noise variance, so model-numerics error is not mistaken for a
  physical effect. The glove model is evaluated exactly (0).
- **Verdict.** Effects are *claimed* only if, after adding them, the residual passes the noise test. If the
  best candidates leave a residual that noise does not explain, the verdict is "unexplained": the candidates and
  what they would have reduced are shown, but nothing is attributed (the model library lacks the effect, or the
  effect is not one effect).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.signal as ss
from scipy.ndimage import uniform_filter1d
from scipy.optimize import least_squares
from scipy.stats import f as f_dist

from handarm.analysis.measurement import Measurement
from handarm.analysis.transmissibility import RESPONSES, h1
from handarm.errors import DataFileError

ALPHA = 0.01
DELTA_BIC = 10.0
MAX_EFFECTS = 2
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
        raise DataFileError("measurements", "no measurement files")
    fs = measurements[0].fs_hz
    for m in measurements:
        if m.fs_hz != fs:
            raise DataFileError(m.source, f"sampling frequency {m.fs_hz} differs from {fs} of the others")
    if channels is None:
        channels = [c for c in RESPONSES if c in measurements[0].channels] or \
            [c for c in measurements[0].channels if c != "handle.z"]
    for m in measurements:
        m.require(["handle.z", *channels])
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


def window_kernel(nperseg: int, oversample: int = 4, half_width: int = 3) -> np.ndarray:
    """Spectral power of the periodic Hann window at offsets ``k df / oversample``, ``|k| <= half_width oversample``."""
    w = ss.get_window("hann", nperseg)
    W = np.abs(np.fft.fft(w, nperseg * oversample)) ** 2
    k = np.arange(-half_width * oversample, half_width * oversample + 1)
    kern = W[k % W.size]
    return kern / kern.sum()


def fine_grid(obs: Observation, oversample: int = 4, half_width: int = 3) -> np.ndarray:
    step = obs.df_hz / oversample
    n = (obs.f_hz.size - 1) * oversample + 2 * half_width * oversample + 1
    return obs.f_hz[0] - half_width * obs.df_hz + step * np.arange(n)


def as_estimated(T_fine: np.ndarray, obs: Observation, oversample: int = 4, half_width: int = 3) -> np.ndarray:
    """What H1 would estimate for a model curve on :func:`fine_grid`: the window-power convolution."""
    kern = window_kernel(obs.nperseg, oversample, half_width)
    win = np.lib.stride_tricks.sliding_window_view(T_fine, kern.size, axis=0)[::oversample]
    return win @ kern


# --- candidates and fits -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Candidate:
    """One candidate effect: a small extension of the model with 1-3 parameters (in fit units, see the family)."""

    family: str
    location: str
    names: tuple[str, ...]
    x0: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    starts: tuple[tuple[float, ...], ...] = ()
    description: str = ""

    @property
    def label(self) -> str:
        return f"{self.family}@{self.location}" if self.location else self.family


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


def chi2_stats(obs: Observation, chi2: float, k: int) -> tuple[float, float]:
    """(BIC, p-value of the noise test) for a residual ``chi2`` with ``k`` fitted parameters."""
    n = obs.n_data
    bic = chi2 / obs.kappa + k * np.log(n / obs.kappa)
    nu1 = max((n - k) / obs.kappa, 1.0)
    nu2 = max(n * (obs.n_reps - 1) / obs.kappa, 1.0) if obs.n_reps >= 2 else 1e6
    p = float(f_dist.sf(chi2 / (n - k), nu1, nu2))
    return float(bic), p


def _residual(obs: Observation, P: np.ndarray) -> np.ndarray:
    r = (P - obs.H) / np.sqrt(obs.var / 2)
    return np.concatenate([r.real.ravel(), r.imag.ravel()])


def fit_effects(obs: Observation, family, effects: list[Candidate], *, base_x0=None, prior_x=(),
                fit_base: bool = True, max_nfev: int = 60) -> Fit:
    """Least-squares fit of the base parameters (optionally) and the given effects' parameters jointly.

    ``prior_x`` are starting values for the first effects (earlier fits); the others start from their ``x0``,
    the last one from the best of its ``starts`` when it lists some.
    """
    f_fine = fine_grid(obs)
    b0 = np.asarray(family.base_x0 if base_x0 is None else base_x0, float)
    nb = b0.size if fit_base else 0
    x0s = [np.asarray(x, float) for x in prior_x] + [np.asarray(c.x0, float) for c in effects[len(prior_x):]]
    sizes = [len(c.names) for c in effects]
    lo = np.concatenate([family.base_lower[:nb]] + [np.asarray(c.lower, float) for c in effects])
    hi = np.concatenate([family.base_upper[:nb]] + [np.asarray(c.upper, float) for c in effects])
    calls = [0]

    def split(x):
        base = x[:nb] if fit_base else b0
        xs, i = [], nb
        for s in sizes:
            xs.append(x[i:i + s])
            i += s
        return base, xs

    def predict(x):
        calls[0] += 1
        base, xs = split(x)
        return as_estimated(family.predict(base, list(zip(effects, xs)), f_fine), obs)

    def fun(x):
        return _residual(obs, predict(x))

    def solve(start):
        start = np.clip(start, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
        return least_squares(fun, start, bounds=(lo, hi), method="trf", x_scale="jac", diff_step=1e-4,
                             xtol=1e-10, ftol=1e-10, max_nfev=max_nfev)

    x_start = np.concatenate([b0[:nb]] + x0s) if (nb or x0s) else np.zeros(0)
    if x_start.size == 0:
        P = predict(x_start)
        chi2 = float(np.sum(_residual(obs, P) ** 2))
        k = 0 if fit_base else b0.size
        bic, p = chi2_stats(obs, chi2, k)
        return Fit([], b0, chi2, k, bic, p, [], P, calls[0])
    # Multi-start over the candidates' listed starting points (e.g. a strap frequency grid): the cheap
    # effect-only cost picks the start, then the joint fit polishes.
    if len(effects) > len(prior_x) and effects[-1].starts:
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
    k = x.size + (0 if fit_base else b0.size)  # the base parameters were fitted too, earlier
    # Parameter uncertainty from the Gauss-Newton covariance, inflated by kappa and the residual level.
    J = sol.jac
    try:
        cov = np.linalg.pinv(J.T @ J) * obs.kappa * max(chi2 / max(obs.n_data - k, 1), 1.0)
        sd = np.sqrt(np.maximum(np.diag(cov), 0))
    except np.linalg.LinAlgError:
        sd = np.full(k, np.nan)
    base, xs = split(x)
    _, sds = split(sd)
    bic, p = chi2_stats(obs, chi2, k)
    return Fit(list(zip(effects, xs)), np.asarray(base), chi2, k, bic, p, sds, predict(x), calls[0])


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


def diagnose(obs: Observation, family, *, max_effects: int = MAX_EFFECTS, delta_bic: float = DELTA_BIC,
             alpha: float = ALPHA, n_joint: int = 3, progress: bool = False) -> Diagnosis:
    """Fit the base model, then add library candidates while the evidence asks for them (module docstring)."""
    from tqdm import tqdm

    t0 = time.perf_counter()
    eps = float(getattr(family, "model_accuracy", 0.0))
    if eps > 0:
        # the model's own numerical accuracy is an error term too (relative, per bin): without it a tiny
        # parameter tweak that absorbs reduced-model error can look like evidence
        obs = dataclasses.replace(obs, var=obs.var + (eps * np.abs(obs.H)) ** 2)
    if tuple(obs.channels) != tuple(family.channels):
        missing = [c for c in family.channels if c not in obs.channels]
        note = f" (missing {missing[0]!r})" if missing else ""
        raise DataFileError("measurements", f"channels {list(obs.channels)} do not match the {family.name} "
                                            f"model's {list(family.channels)}{note}")
    base = fit_effects(obs, family, [])
    current, accepted, steps, ranking = base, [], [], []
    for _ in range(max_effects):
        cands = [c for c in family.candidates() if c.label not in {a.label for a in accepted}
                 and family.compatible(c, accepted)]
        # Stage 1: each candidate alone on top of the current fit (base fixed at the current estimate).
        prev_x = [x for _, x in current.effects]
        quick = []
        for c in tqdm(cands, desc="candidates", disable=not progress, leave=False):
            fit = fit_effects(obs, family, accepted + [c], base_x0=current.base_x, fit_base=False, prior_x=prev_x)
            quick.append((fit.bic, c, fit))
        quick.sort(key=lambda t: t[0])
        # Stage 2: the best few refitted jointly with the base parameters.
        joint = []
        for _, c, fit in quick[:n_joint]:
            # from the current base estimate and from the nominal one (the base fit may have absorbed part of
            # the effect and sit in a poor basin)
            tries = [fit_effects(obs, family, accepted + [c], base_x0=b, prior_x=[x for _, x in fit.effects],
                                 max_nfev=200) for b in (current.base_x, family.base_x0)]
            j = min(tries, key=lambda t: t.chi2)
            joint.append((j.bic, c, j))
        joint.sort(key=lambda t: t[0])
        table = [{"candidate": c.label, "bic": float(f.bic), "delta_bic": float(current.bic - f.bic),
                  "p_noise": f.p_noise, "error_all": error_per_channel(obs, f.predicted)["all"],
                  "parameters": f.physical(family)[-1]} for _, c, f in joint]
        table += [{"candidate": c.label, "bic": float(f.bic), "delta_bic": float(current.bic - f.bic),
                   "p_noise": f.p_noise, "error_all": error_per_channel(obs, f.predicted)["all"],
                   "parameters": f.physical(family)[-1], "stage": "alone"} for _, c, f in quick[n_joint:]]
        ranking.append(table)
        if not joint:
            break
        best_bic, best_c, best_fit = joint[0]
        gain = current.bic - best_bic
        step = {"candidate": best_c.label, "delta_bic": float(gain), "p_noise_before": current.p_noise,
                "p_noise_after": best_fit.p_noise, "accepted": bool(gain > delta_bic)}
        steps.append(step)
        if gain <= delta_bic:
            break
        accepted.append(best_c)
        current = best_fit
        if current.p_noise >= alpha:
            break
    explained = current.p_noise >= alpha
    if accepted and explained:
        claimed = current.physical(family)
        verdict = ("explained: the residual is traced to " + " + ".join(c.label for c in accepted)
                   + f"; what is left passes the noise test (p = {current.p_noise:.2f})")
    elif not accepted and base.p_noise >= alpha:
        claimed = []
        verdict = f"no effect: the base model's residual is what noise explains (p = {base.p_noise:.2f})"
    else:
        claimed = []
        tried = ", ".join(s["candidate"] for s in steps) or "none"
        verdict = ("unexplained: no library candidate brings the residual down to the noise level "
                   f"(best tried: {tried}; p = {current.p_noise:.2g} after); no effect is attributed")
    final = current if claimed else base
    # "explained": what is left after the claimed effects (or the base model alone) is noise
    explained = bool(claimed) or (not accepted and base.p_noise >= alpha)
    return Diagnosis(obs, family.name, base, steps, final, claimed, verdict, explained, ranking,
                     error_per_channel(obs, base.predicted), error_per_channel(obs, final.predicted),
                     residual_map(obs, base.predicted), residual_map(obs, final.predicted),
                     time.perf_counter() - t0)


# --- frequencies only (published resonance lists) ---------------------------------------------------------------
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


def frequency_chi2(f_model: np.ndarray, targets: np.ndarray, sigma: float, tol: float = 0.10) -> tuple[float, dict]:
    """chi2 of a one-to-one pairing of model and measured frequencies (relative errors over ``sigma``); a target
    without a model partner within ``tol`` counts as an error of ``tol`` (it cannot be ignored)."""
    from handarm.analysis.resonances import match_frequencies

    m = match_frequencies(f_model, targets, tolerance=tol)
    err = np.full(targets.size, tol)
    for t, fm in m.pairs:
        err[int(np.argmin(np.abs(targets - t)))] = abs(fm - t) / t
    s = m.summary()
    return float(np.sum((err / sigma) ** 2)), {"matched_within_tolerance": len(m.pairs),
                                               "matched_5pct": int(np.sum(err <= 0.05)),
                                               "rms_relative_error": float(np.sqrt(np.mean(err**2))),
                                               "model_unmatched": s.get("model_unmatched")}


def diagnose_frequencies(targets, family, *, sigma: float, tol: float = 0.10, fmax: float | None = None,
                         max_effects: int = MAX_EFFECTS, delta_bic: float = DELTA_BIC) -> FrequencyDiagnosis:
    """The diagnosis loop on a list of measured natural frequencies (no curves): candidates that move natural
    frequencies (the family's ``frequencies(effects)``), one parameter each, fitted by a grid and a bounded
    scalar search; evidence BIC = chi2 + k ln n (relative errors over ``sigma``)."""
    from scipy.optimize import minimize_scalar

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
    from scipy.stats import chi2 as chi2_dist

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
    return FrequencyDiagnosis(targets, sigma, f0, steps, ranking, claimed, current[3], verdict, s0, current[2])
