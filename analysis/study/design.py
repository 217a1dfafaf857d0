"""Designs: the sample points of a study, drawn on the unit cube and mapped through each input's distribution.

Drawing on ``[0, 1]^d`` and mapping each coordinate through its input's quantile function keeps one sampler for
every distribution, and leaves Sobol' indices unchanged (they are invariant under a monotone map of an input):

- ``saltelli``: Saltelli's scheme for first-order and total Sobol' indices (SALib's ``sample.sobol``, scrambled,
  ``calc_second_order=False``): ``n (d + 2)`` runs, in the order SALib's ``analyze.sobol`` expects;
- ``sobol``: a scrambled Sobol' sequence of ``n`` points (``scipy.stats.qmc``); ``n`` a power of two keeps its
  balance properties;
- ``lhs``: a Latin hypercube of ``n`` points;
- ``grid``: ``n`` levels per input (cell centres, so log-uniform bounds stay finite), ``n^d`` runs;
- ``subjects``: the named subjects (``low``, ``mean``, ``high`` of Table 1) and ``n`` more drawn from Table 1's
  mean and standard deviation, a normal truncated to the published range per measurement. The paper publishes
  only the six subjects' range, mean and standard deviation, not the individuals, so this is a population
  consistent with the table rather than the six people measured.
"""

from __future__ import annotations

import numpy as np
from scipy import stats
from scipy.stats import qmc

from handarm.analysis.study.spec import Input, Study
from handarm.core.reference import table1
from handarm.geometry.anthropometry import MEASUREMENT_SCALE, subject


def quantile(inp: Input, u: np.ndarray) -> np.ndarray:
    """The input's values at the unit-cube coordinates ``u`` (its distribution's quantile function)."""
    u = np.asarray(u, float)
    if inp.dist == "uniform":
        return inp.low + u * (inp.high - inp.low)
    if inp.dist == "loguniform":
        return np.exp(np.log(inp.low) + u * np.log(inp.high / inp.low))
    lo = -np.inf if inp.low is None else (inp.low - inp.mean) / inp.sd
    hi = np.inf if inp.high is None else (inp.high - inp.mean) / inp.sd
    a, b = stats.norm.cdf(lo), stats.norm.cdf(hi)
    return inp.mean + inp.sd * stats.norm.ppf(a + np.clip(u, 1e-12, 1 - 1e-12) * (b - a))


def unit_samples(kind: str, d: int, n: int, seed: int) -> np.ndarray:
    """``(runs, d)`` points of a design on the unit cube (module docstring)."""
    if kind == "saltelli":
        from SALib.sample import sobol as saltelli

        problem = {"num_vars": d, "names": [f"x{i}" for i in range(d)], "bounds": [[0.0, 1.0]] * d}
        return saltelli.sample(problem, n, calc_second_order=False, scramble=True, seed=seed)
    if kind == "sobol":
        return qmc.Sobol(d, scramble=True, seed=seed).random(n)
    if kind == "lhs":
        return qmc.LatinHypercube(d, seed=seed).random(n)
    if kind == "grid":
        levels = (np.arange(n) + 0.5) / n
        return np.stack(np.meshgrid(*[levels] * d, indexing="ij"), -1).reshape(-1, d)
    raise ValueError(kind)


def population(names: tuple[str, ...], n: int, seed: int) -> list[dict[str, float]]:
    """Named Table 1 subjects then ``n`` drawn ones (``subject.<key>`` in SI units; module docstring)."""
    rows = table1()
    out = [{f"subject.{k}": getattr(subject(s), k) for k in MEASUREMENT_SCALE} for s in names]
    rng = np.random.default_rng(seed)
    for _ in range(n):
        x = {}
        for k, scale in MEASUREMENT_SCALE.items():
            r = rows[k]
            inp = Input(f"subject.{k}", "normal", r.low * scale, r.high * scale, r.mean * scale, r.std * scale)
            x[inp.name] = float(quantile(inp, rng.random()))
        out.append(x)
    return out


def samples(study: Study) -> list[dict[str, float]]:
    """Every run of the study as ``input name -> value``, in design order (the sample id is the position)."""
    des = study.design
    if des.kind == "subjects":
        base = population(des.subjects, des.n, des.seed)
        extra = unit_samples("lhs", len(study.inputs), len(base), des.seed + 1) if study.inputs else None
        if extra is not None:  # further inputs (e.g. a material) vary across the population by a Latin hypercube
            for i, inp in enumerate(study.inputs):
                for x, v in zip(base, quantile(inp, extra[:, i])):
                    x[inp.name] = float(v)
        return base
    U = unit_samples(des.kind, len(study.inputs), des.n, des.seed)
    cols = [quantile(inp, U[:, i]) for i, inp in enumerate(study.inputs)]
    return [{inp.name: float(c[j]) for inp, c in zip(study.inputs, cols)} for j in range(U.shape[0])]
