"""Identification of the glove-hand-arm parameters by particle swarm optimisation, and glove assessment.

Objective (the paper's multi-objective error): for each location the RMS difference between model and target
transmissibility magnitudes over the target frequencies; the composite is their mean over locations.

Optimiser: pymoo's PSO (``pymoo.algorithms.soo.nonconvex.pso``; maintained, seedable, vectorised evaluation of
the whole swarm per generation; pyswarms has seen no release for years). Parameters are searched in log space within
per-parameter bounds. The swarm's best is then polished by ``scipy.optimize.least_squares`` (the same residuals,
Jacobian by a batched finite difference), because PSO locates the basin but converges slowly inside it.
Identifiability: singular values of the Jacobian of the residuals w.r.t. log-parameters at the optimum; a
parameter whose direction lies mostly in the span of singular values below 1e-3 of the largest is reported as
not determined by the curves.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from handarm.core.errors import DataFileError, ParameterError
from handarm.core.io import read_csv
from handarm.fem.glove_arm import IDENTIFIED, OUTPUT_LOCATIONS, paper_parameters, topology, values
from handarm.fem.lumped import transmissibility_direct, transmissibility_modal

#: Default search bounds (N/m, N m/rad, N s/m, N m s/rad): every Table 3 value lies inside.
BOUNDS = {**{f"k{i}": (50.0, 3e5) for i in range(1, 13)}, "Ka": (50.0, 2e5), "Ks": (50.0, 2e5), "Kb": (50.0, 2e5),
          **{f"c{i}": (1.0, 1000.0) for i in range(1, 13)}, "Ca": (1.0, 100.0), "Cs": (1.0, 100.0),
          "Cb": (1.0, 100.0)}


@dataclass(frozen=True)
class Targets:
    """Target transmissibility magnitudes per location on one frequency grid."""

    f_hz: np.ndarray
    magnitude: dict[str, np.ndarray]

    def __post_init__(self) -> None:
        f = np.asarray(self.f_hz, float)
        if f.ndim != 1 or f.size < 3 or not np.all(np.isfinite(f)):
            raise ParameterError("targets", "frequencies must be a finite 1D array of at least 3 values")
        if np.any(np.diff(f) <= 0):
            raise ParameterError("targets", "frequencies must be strictly increasing")
        for loc, m in self.magnitude.items():
            if loc not in OUTPUT_LOCATIONS:
                raise ParameterError("targets", f"unknown location {loc!r}; known: {OUTPUT_LOCATIONS}")
            m = np.asarray(m, float)
            if m.shape != f.shape or not np.all(np.isfinite(m)):
                raise ParameterError("targets", f"location {loc!r}: NaN/inf or wrong length")


def load_targets_csv(path: str | Path) -> Targets:
    """CSV with ``frequency_hz`` and one magnitude column per location (any subset of OUTPUT_LOCATIONS)."""
    path = Path(path)
    rows = read_csv(path)
    if not rows or "frequency_hz" not in rows[0]:
        raise DataFileError(path, "needs a 'frequency_hz' column and rows")
    unknown = [c for c in rows[0] if c not in ("frequency_hz", *OUTPUT_LOCATIONS)]
    if unknown:
        raise DataFileError(path, f"unknown column {unknown[0]!r}; expected frequency_hz and some of "
                                  f"{OUTPUT_LOCATIONS}")
    try:
        f = np.array([float(r["frequency_hz"]) for r in rows])
        mags = {loc: np.array([float(r[loc]) for r in rows]) for loc in OUTPUT_LOCATIONS if loc in rows[0]}
    except (TypeError, ValueError):
        raise DataFileError(path, "non-numeric or missing value") from None
    if not mags:
        raise DataFileError(path, f"no location column; expected some of {OUTPUT_LOCATIONS}")
    try:
        return Targets(f, mags)
    except ParameterError as exc:
        raise DataFileError(path, str(exc).split(": ", 1)[-1]) from None


def synthetic_targets(params: dict[str, float] | None = None, *, glove="air1", f_hz=None, noise: float = 0.0,
                      seed: int = 0) -> Targets:
    """Model curves at known parameters (Table 3 by default), optionally with multiplicative noise."""
    f = np.geomspace(2.5, 500, 400) if f_hz is None else np.asarray(f_hz, float)
    T = np.abs(transmissibility_modal(topology(), values(params, glove=glove), f))[0]
    rng = np.random.default_rng(seed)
    T = T * (1 + noise * rng.standard_normal(T.shape))
    return Targets(f, {loc: T[:, i] for i, loc in enumerate(OUTPUT_LOCATIONS)})


class Objective:
    """Composite RMS transmissibility error for a batch of log-parameter vectors."""

    def __init__(self, targets: Targets, names=IDENTIFIED, glove="air1", solver: str = "modal"):
        self.targets, self.names, self.glove = targets, list(names), glove
        self.top = topology()
        self.cols = [OUTPUT_LOCATIONS.index(loc) for loc in targets.magnitude]
        self.T = np.stack([targets.magnitude[loc] for loc in targets.magnitude], axis=1)  # (n_f, n_loc)
        self.solve = transmissibility_modal if solver == "modal" else transmissibility_direct
        self.base = values(glove=glove)
        self.evaluations = 0

    def curves(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(X)
        v = dict(self.base)
        for j, name in enumerate(self.names):
            v[name] = np.exp(X[:, j])
        self.evaluations += X.shape[0]
        return np.abs(self.solve(self.top, v, self.targets.f_hz))[:, :, self.cols]

    def residuals(self, X: np.ndarray) -> np.ndarray:
        return self.curves(X) - self.T[None]

    def __call__(self, X: np.ndarray) -> np.ndarray:
        r = self.residuals(X)
        return np.sqrt(np.mean(r**2, axis=1)).mean(axis=1)


@dataclass
class FitResult:
    parameters: dict[str, float]
    error_pso: float
    error: float
    rms_per_location: dict[str, float]
    identifiable: dict[str, bool]
    singular_values: np.ndarray
    seconds: float
    evaluations: int


def fit(targets: Targets, *, names=IDENTIFIED, glove="air1", bounds=None, pop_size: int = 50,
        n_gen: int = 300, seed: int = 1, polish: bool = True, progress: bool = True,
        solver: str = "modal") -> FitResult:
    """PSO (pymoo) + least-squares polish of the glove-arm parameters to target transmissibility curves."""
    from pymoo.algorithms.soo.nonconvex.pso import PSO
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize
    from tqdm import tqdm

    t0 = time.perf_counter()
    bounds = {**BOUNDS, **(bounds or {})}
    for n in names:
        lo_, hi_ = bounds[n]
        if not 0 < lo_ < hi_:
            raise ParameterError(n, f"bounds must satisfy 0 < low < high, got {bounds[n]}")
    lo = np.log([bounds[n][0] for n in names])
    hi = np.log([bounds[n][1] for n in names])
    obj = Objective(targets, names, glove, solver)

    class _P(Problem):
        def __init__(self):
            super().__init__(n_var=len(names), n_obj=1, xl=lo, xu=hi)

        def _evaluate(self, X, out, *args, **kwargs):
            out["F"] = obj(X)

    bar = tqdm(total=n_gen, desc="PSO", unit="gen", disable=not progress)

    def callback(algorithm):
        bar.update(1)

    res = minimize(_P(), PSO(pop_size=pop_size), ("n_gen", n_gen), seed=seed, verbose=False, callback=callback)
    bar.close()
    x = np.asarray(res.X, float)
    err_pso = float(obj(x[None])[0])
    if polish:
        sol = least_squares(lambda xv: obj.residuals(xv[None])[0].ravel(), x, bounds=(lo, hi), method="trf",
                            jac=lambda xv: _batched_jac(obj, xv), x_scale=1.0, max_nfev=200)
        x = sol.x
    J = _batched_jac(obj, x)
    _, s, Vt = np.linalg.svd(J, full_matrices=False)
    weak = Vt[s < 1e-3 * s.max()]
    ident = {n: bool(np.sum(weak[:, k] ** 2) < 0.5) for k, n in enumerate(names)}
    for group in parallel_groups():  # structurally, only the sum of parallel elements is determined
        for n in group:
            if n in ident:
                ident[n] = False
    r = obj.residuals(x[None])[0]
    per_loc = {loc: float(np.sqrt(np.mean(r[:, i] ** 2))) for i, loc in enumerate(targets.magnitude)}
    return FitResult(dict(zip(names, np.exp(x).tolist())), err_pso, float(np.mean(list(per_loc.values()))), per_loc,
                     ident, s, time.perf_counter() - t0, obj.evaluations)


def parallel_groups() -> list[tuple[str, ...]]:
    """Stiffness (and damping) parameters of connections joining the same two points: only their sum matters."""
    groups: dict[tuple, list] = {}
    for con in topology().connections:
        key = tuple(sorted(map(lambda d: tuple(sorted(d.items())), (con.a, con.b))))
        groups.setdefault(key, []).append(con)
    out = []
    for cons in groups.values():
        if len(cons) > 1:
            out += [tuple(c.k for c in cons), tuple(c.c for c in cons)]
    return out


def _batched_jac(obj: Objective, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central-difference Jacobian of the residual vector: all 2n perturbed sets in one batched call."""
    n = x.size
    X = np.repeat(x[None], 2 * n, axis=0)
    X[np.arange(n), np.arange(n)] += h
    X[n + np.arange(n), np.arange(n)] -= h
    R = obj.residuals(X).reshape(2 * n, -1)
    return ((R[:n] - R[n:]) / (2 * h)).T


def iso10819_ratios(params: dict[str, float] | None = None, glove="air1") -> dict[str, float]:
    """ISO 10819:2013-style TR_M (25-200 Hz) and TR_H (200-1250 Hz) at the palm.

    TR = mean over the band (log-spaced frequencies, i.e. equal weight per octave fraction) of
    |T_palm(glove)| / |T_palm(bare hand)|. The model is identified on 2.5-500 Hz: TR_H extrapolates its
    glove layer (a spring-dashpot) from 500 to 1250 Hz, so it is indicative only; masses of the glove are the
    only inertia above 500 Hz that the model knows of.
    """
    top = topology()
    out = {}
    for name, (a, b) in (("TR_M", (25.0, 200.0)), ("TR_H", (200.0, 1250.0))):
        f = np.geomspace(a, b, 200)
        i = OUTPUT_LOCATIONS.index("palm")
        tg = np.abs(transmissibility_modal(top, values(params, glove=glove), f))[0, :, i]
        tb = np.abs(transmissibility_modal(top, values(params, glove="bare"), f))[0, :, i]
        out[name] = float(np.mean(tg / tb))
    return out


def paper_table3_rows(p: dict[str, float], ident: dict[str, bool] | None = None) -> list[dict]:
    """Rows in the layout of the paper's Table 3, with the paper's values beside."""
    paper = paper_parameters()
    rows = []
    for ks, cs in zip([f"k{i}" for i in range(1, 13)] + ["Ka", "Ks", "Kb"],
                      [f"c{i}" for i in range(1, 13)] + ["Ca", "Cs", "Cb"]):
        rows.append({"stiffness": ks, "value": p.get(ks, paper[ks]), "paper": paper[ks],
                     "determined": (ident or {}).get(ks, ""),
                     "damping": cs, "damping_value": p.get(cs, paper[cs]), "damping_paper": paper[cs],
                     "damping_determined": (ident or {}).get(cs, "")})
    return rows
