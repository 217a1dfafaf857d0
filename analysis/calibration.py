"""Calibration: update trunk and muscle/tissue properties so that the FE natural frequencies match measured ones.

The paper varied "the mechanical properties of the trunk and muscles/tissues ... while the lower values of Young
Modulus and higher values of density of the bones were maintained until some of the resonant frequencies of the
model are comparable with those obtained from OMA" (section 2.1.3), by hand. Here it is sensitivity-based FE
model updating (Mottershead, Link & Friswell, MSSP 25, 2011):

- **Parameters**: ``trunk.E``, ``trunk.rho``, ``muscle_tissue.E``, ``muscle_tissue.rho`` (the four the paper
  varied); bones and joints held. Optimised as ``x = log p`` inside the bounds (Table 2 for tissue, the
  documented trunk range), so every parameter has the same relative scale.
- **Sensitivities** (Fox & Kapoor 1968), exact for the linear parameterisation ``K = sum E_r K_r``,
  ``M = sum rho_r M_r`` and mass-normalised modes: ``dlambda/dE_r = phi^T K_r phi``,
  ``dlambda/drho_r = -lambda phi^T M_r phi``; ``df/dp = (dlambda/dp) / (8 pi^2 f)``. One eigensolution per
  evaluation gives residuals and the analytic Jacobian; the matrices are recombined, never reassembled.
- **Pairing**: one-to-one assignment of model modes to target frequencies (``linear_sum_assignment`` on the
  relative error), accepted within ``pair_tolerance``; targets without a partner are reported, not forced.
  Pairing is redone after each least-squares solve until it no longer changes (modes can swap order as the
  parameters move). Table 5 gives no mode shapes, so pairing is on frequency only.
- **Solve**: ``scipy.optimize.least_squares`` (trust-region reflective, bounds, analytic Jacobian, soft-L1 loss
  with a 5 % scale so that one bad pair cannot dominate).
- **Identifiability**: singular values of the Jacobian (relative residuals w.r.t. log-parameters) at the optimum;
  a parameter whose column lies mostly in the span of singular vectors with ``s < 1e-2 s_max`` is reported as not
  determined by the data.
"""

from __future__ import annotations

import csv
import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares, linear_sum_assignment

from handarm.errors import DataFileError, ParameterError
from handarm.fem.materials import RANGES, Parameters
from handarm.fem.modal import Modes, modal_analysis
from handarm.fem.model import ArmModel
from handarm.io import read_data_csv

#: The parameters the paper varied: (material, property).
FREE = (("trunk", "E"), ("trunk", "rho"), ("muscle_tissue", "E"), ("muscle_tissue", "rho"))


def table5_targets(column: str = "oma_arma_hz") -> np.ndarray:
    """A frequency column of the paper's Table 5 (``oma_arma_hz`` or ``measured_transmissibility_hz``)."""
    rows = read_data_csv("table5_resonance_comparison.csv")
    if column not in rows[0]:
        raise ParameterError("column", f"unknown Table 5 column {column!r}; known: {list(rows[0])}")
    return np.array([float(r[column]) for r in rows if r[column]])


def load_targets(path: str | Path) -> np.ndarray:
    """Target frequencies from a CSV with a ``frequency_hz`` column (an OMA ``modes.csv`` or ``resonances.csv``)."""
    path = Path(path)
    if not path.exists():
        raise DataFileError(path, "target file not found")
    try:
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise DataFileError(path, f"not a CSV file ({exc})") from None
    if not rows or "frequency_hz" not in rows[0]:
        raise DataFileError(path, "needs a 'frequency_hz' column with at least one row")
    try:
        f = np.array([float(r["frequency_hz"]) for r in rows if r["frequency_hz"] not in ("", None)])
    except ValueError:
        raise DataFileError(path, "column 'frequency_hz' holds a non-number") from None
    return check_targets(f, source=str(path))


def check_targets(f, source: str = "targets") -> np.ndarray:
    f = np.unique(np.asarray(f, float).ravel())
    if f.size == 0:
        raise DataFileError(source, "no target frequencies")
    if not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise DataFileError(source, "target frequencies must be positive finite numbers")
    return f


@dataclass(frozen=True)
class Bounds:
    """Bounds per free parameter (SI units)."""

    low: dict[tuple[str, str], float]
    high: dict[tuple[str, str], float]

    def __post_init__(self) -> None:
        for key in self.low:
            if not self.low[key] < self.high[key]:
                raise ParameterError(f"{key[0]}.{key[1]}", f"bounds low ({self.low[key]:g}) must be below high "
                                                         f"({self.high[key]:g})")
            if self.low[key] <= 0:
                raise ParameterError(f"{key[0]}.{key[1]}", "bounds must be positive")


def default_bounds(free=FREE) -> Bounds:
    """Table 2 for muscle/tissue, the documented range for the trunk (``handarm.fem.materials.EXTRA_RANGES``)."""
    return Bounds({k: RANGES[k[0]][k[1]].low for k in free}, {k: RANGES[k[0]][k[1]].high for k in free})


@dataclass
class CalibrationResult:
    parameters: Parameters
    initial: Parameters
    targets: np.ndarray
    pairs: list[tuple[int, int]]  # (target index, mode index)
    unmatched_targets: list[float]
    frequencies_before: np.ndarray
    frequencies_after: np.ndarray
    singular_values: np.ndarray
    identifiable: dict[str, bool]
    n_eigensolutions: int
    seconds: float
    history: list[float] = field(default_factory=list)


def _set(params: Parameters, free, x: np.ndarray) -> Parameters:
    p = params
    for (mat, prop), v in zip(free, np.exp(x)):
        p = p.with_material(mat, **{prop: float(v)})
    return p


def _pair(f_model: np.ndarray, targets: np.ndarray, tol: float) -> list[tuple[int, int]]:
    rel = np.abs(f_model[None, :] - targets[:, None]) / targets[:, None]
    cost = np.where(rel <= tol, rel, 1e6)
    r, c = linear_sum_assignment(cost)
    return sorted((int(i), int(j)) for i, j in zip(r, c) if cost[i, j] < 1e6)


class FrequencyModel:
    """Frequencies and their analytic sensitivities w.r.t. the free (log) parameters, for one condition."""

    def __init__(self, model: ArmModel, base: Parameters, condition: str, free=FREE, n_modes: int = 40):
        self.model, self.base, self.condition, self.free, self.n_modes = model, base, condition, free, n_modes
        self.free_dofs = model.free_dofs(condition)
        unit = model.unit
        self.index = [[i for i, m in enumerate(unit.materials) if m == mat and unit.regions[i] not in base.overrides]
                      for mat, _ in free]
        self.calls = 0

    def solve(self, x: np.ndarray) -> tuple[Modes, Parameters]:
        p = _set(self.base, self.free, x)
        self.calls += 1
        return modal_analysis(self.model.system(p, self.condition), self.n_modes), p

    def jacobian(self, modes: Modes, params: Parameters, which: list[int]) -> np.ndarray:
        """d f_j / d log p_k for the modes ``which`` (rows) and free parameters (columns)."""
        full = self.model.expand(modes.shapes[:, which], self.condition)
        E, rho = self.model.weights(params)
        lam = modes.eigenvalues[which]
        f = np.sqrt(lam) / (2 * np.pi)
        J = np.zeros((len(which), len(self.free)))
        for k, ((_, prop), regions) in enumerate(zip(self.free, self.index)):
            for i in regions:
                if prop == "E":
                    dl = E[i] * np.einsum("ik,ik->k", full, self.model.unit.K_region(i) @ full)
                else:
                    dl = -lam * rho[i] * np.einsum("ik,ik->k", full, self.model.unit.M_region(i) @ full)
                J[:, k] += dl / (8 * np.pi**2 * f)  # p * df/dp = d f / d log p
        return J


def calibrate(model: ArmModel, base: Parameters, targets, *, condition: str = "shoulder_motion", free=FREE,
              bounds: Bounds | None = None, pair_tolerance: float = 0.10, n_modes: int = 40,
              max_rounds: int = 6, jacobian: str = "analytic") -> CalibrationResult:
    """Fit the free parameters so that paired model frequencies match ``targets`` (Hz).

    ``jacobian="fd"`` uses scipy's 2-point finite differences instead of the analytic sensitivities (one extra
    eigensolution per parameter and iteration): the baseline of ``benchmarks/calibration.py``.
    """
    if jacobian not in ("analytic", "fd"):
        raise ParameterError("jacobian", f"must be 'analytic' or 'fd', got {jacobian!r}")
    t0 = time.perf_counter()
    targets = check_targets(targets)
    bounds = bounds or default_bounds(free)
    lo = np.log([bounds.low[k] for k in free])
    hi = np.log([bounds.high[k] for k in free])
    x0 = np.log([getattr(base.materials[m], p) for m, p in free])
    if np.any(x0 < lo - 1e-12) or np.any(x0 > hi + 1e-12):
        raise ParameterError("initial", "the starting parameters are outside the calibration bounds")
    fm = FrequencyModel(model, base, condition, free, n_modes)
    modes0, _ = fm.solve(x0)
    f_before = modes0.frequencies_hz
    x = x0.copy()
    pairs = _pair(f_before, targets, pair_tolerance)
    history = []
    cache: dict[bytes, tuple[Modes, Parameters]] = {}

    def solved(xv):
        key = np.asarray(xv).tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = fm.solve(xv)
        return cache[key]

    for _ in range(max_rounds):
        if not pairs:
            break
        ti = np.array([p[0] for p in pairs])
        mj = [p[1] for p in pairs]

        def fun(xv, ti=ti, mj=mj):
            modes, _ = solved(xv)
            return (modes.frequencies_hz[mj] - targets[ti]) / targets[ti]

        def jac(xv, ti=ti, mj=mj):
            modes, p = solved(xv)
            return fm.jacobian(modes, p, mj) / targets[ti][:, None]

        sol = least_squares(fun, x, jac=jac if jacobian == "analytic" else "2-point", bounds=(lo, hi),
                            method="trf", loss="soft_l1", f_scale=0.05,
                            x_scale=1.0, xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=50)
        x = sol.x
        history.append(float(np.sqrt(np.mean(sol.fun**2))))
        modes, _ = solved(x)
        new_pairs = _pair(modes.frequencies_hz, targets, pair_tolerance)
        if new_pairs == pairs:
            break
        pairs = new_pairs

    modes, p = solved(x)
    mj = [q[1] for q in pairs]
    ti = np.array([q[0] for q in pairs])
    J = fm.jacobian(modes, p, mj) / targets[ti][:, None] if pairs else np.zeros((0, len(free)))
    s, ident = identifiability(J, free)
    unmatched = [float(targets[i]) for i in range(targets.size) if i not in {q[0] for q in pairs}]
    p = dataclasses.replace(p, name=f"calibrated_{condition}")
    return CalibrationResult(p, base, targets, pairs, unmatched, f_before, modes.frequencies_hz, s, ident,
                             fm.calls, time.perf_counter() - t0, history)


def identifiability(J: np.ndarray, free=FREE, rel: float = 1e-2) -> tuple[np.ndarray, dict[str, bool]]:
    """Singular values of J and, per parameter, whether the data determine it.

    A parameter is *not determined* when more than half of its unit direction lies in the span of the right
    singular vectors whose singular values are below ``rel * s_max`` (or beyond the number of data).
    """
    names = [f"{m}.{p}" for m, p in free]
    if J.size == 0:
        return np.zeros(0), {n: False for n in names}
    _, s, Vt = np.linalg.svd(J, full_matrices=True)
    s_full = np.zeros(len(free))
    s_full[: s.size] = s
    weak = Vt[s_full < rel * s_full.max()]
    ident = {n: bool(np.sum(weak[:, k] ** 2) < 0.5) for k, n in enumerate(names)}
    return s, ident


def before_after_rows(result: CalibrationResult) -> list[dict]:
    """Each target with the nearest model frequency before and after, relative errors and 5 % match flags."""
    rows = []
    for t in result.targets:
        row = {"target_hz": float(t)}
        for tag, f in (("before", result.frequencies_before), ("after", result.frequencies_after)):
            j = int(np.argmin(np.abs(f - t)))
            err = (f[j] - t) / t
            row |= {f"model_{tag}_hz": float(f[j]), f"rel_error_{tag}": float(err),
                    f"within_5pct_{tag}": bool(abs(err) <= 0.05)}
        rows.append(row)
    return rows


def calibration_step(mesh="results/mesh/arm.msh", out_dir="results/calibration", *, targets=None,
                     score_column: str = "measured_transmissibility_hz", fmax_score: float = 520.0) -> dict:
    """Calibrate ``shoulder_motion`` on the OMA-ARMA column (or ``targets`` CSV), score on the other column.

    Writes ``parameters.toml`` (used by every later step), ``before_after.csv``/``.md`` and ``summary.json``.
    """
    from handarm.analysis.resonances import match_frequencies
    from handarm.fem.materials import default_parameters
    from handarm.fem.model import CONDITIONS
    from handarm.io import write_csv, write_json, write_text

    out_dir = Path(out_dir)
    tgt = table5_targets("oma_arma_hz") if targets is None else load_targets(targets)
    score = table5_targets(score_column)
    model = ArmModel(mesh)
    base = default_parameters()
    result = calibrate(model, base, tgt, condition="shoulder_motion")
    rows = before_after_rows(result)
    write_csv(out_dir / "before_after.csv", rows)
    # Score both conditions, before and after, on the independent column, with the shared metric; and the
    # paper's FE columns with the same function.
    scores = {}
    # The calibrated condition's frequencies before and after come with the result (40 modes each); only the
    # other condition needs its own eigensolutions.
    known = {("shoulder_motion", "before"): result.frequencies_before,
             ("shoulder_motion", "after"): result.frequencies_after}
    for cond in CONDITIONS:
        for tag, p in (("before", base), ("after", result.parameters)):
            f = known.get((cond, tag))
            if f is None:
                f = modal_analysis(model.system(p, cond), 40).frequencies_hz
            scores[f"handarm {cond} {tag}"] = match_frequencies(f[f <= fmax_score], score).summary()
    t5 = read_data_csv("table5_resonance_comparison.csv")
    for col, label in (("paper_fe_shoulder_motion_hz", "paper FE shoulder_motion"),
                       ("paper_fe_fixed_shoulder_hz", "paper FE fixed_shoulder")):
        scores[label] = match_frequencies([float(r[col]) for r in t5 if r[col]], score).summary()
    fit = {tag: match_frequencies(f[f <= fmax_score], tgt).summary()
           for tag, f in (("before", result.frequencies_before), ("after", result.frequencies_after))}
    summary = {
        "condition": "shoulder_motion", "n_parameters_fitted": len(FREE),
        "parameters": {f"{m}.{p}": getattr(result.parameters.materials[m], p) for m, p in FREE},
        "initial": {f"{m}.{p}": getattr(base.materials[m], p) for m, p in FREE},
        "at_bound": {f"{m}.{p}": bool(np.isclose(getattr(result.parameters.materials[m], p),
                                                 [default_bounds().low[(m, p)], default_bounds().high[(m, p)]],
                                                 rtol=1e-6).any()) for m, p in FREE},
        "identifiable": result.identifiable, "singular_values": result.singular_values.tolist(),
        "pairs": len(result.pairs), "unmatched_targets": result.unmatched_targets,
        "fit_on_targets": fit, "scores_on_" + score_column: scores,
        "n_eigensolutions": result.n_eigensolutions, "seconds": result.seconds,
    }
    write_json(out_dir / "summary.json", summary)
    write_text(out_dir / "parameters.toml", result.parameters.to_toml())
    write_text(out_dir / "before_after.md", before_after_markdown(rows, summary, score_column))
    return summary


def before_after_markdown(rows: list[dict], summary: dict, score_column: str) -> str:
    lines = ["# Calibration: before and after", "",
             f"Fitted {summary['n_parameters_fitted']} parameters (trunk E, rho; muscle/tissue E, rho) of the "
             "`shoulder_motion` model to the OMA-ARMA frequencies of Table 5; bones and joints held.", "",
             "| parameter | initial | calibrated | at a bound | determined by the data |", "|---|---:|---:|---|---|"]
    for k, v in summary["parameters"].items():
        unit = 1e-6 if k.endswith(".E") else 1.0
        lines.append(f"| {k} | {summary['initial'][k] * unit:.4g} | {v * unit:.4g} | "
                     f"{'yes' if summary['at_bound'][k] else 'no'} | {'yes' if summary['identifiable'][k] else 'no'} |")
    lines += ["", "(E in MPa, rho in kg/m^3.) Singular values of the Jacobian: "
              + ", ".join(f"{s:.3g}" for s in summary["singular_values"]), "",
              "| target (Hz) | model before | error | matched | model after | error | matched |",
              "|---:|---:|---:|---|---:|---:|---|"]
    for r in rows:
        lines.append(f"| {r['target_hz']:.1f} | {r['model_before_hz']:.1f} | {100 * r['rel_error_before']:+.1f} % | "
                     f"{'yes' if r['within_5pct_before'] else 'no'} | {r['model_after_hz']:.1f} | "
                     f"{100 * r['rel_error_after']:+.1f} % | {'yes' if r['within_5pct_after'] else 'no'} |")
    lines += ["", f"Scored on the independent column `{score_column}` (21 values) with the shared one-to-one 5 % "
              "metric, natural frequencies up to 520 Hz:", "",
              "| model | matched | RMS rel. error | model frequencies without partner |", "|---|---:|---:|---:|"]
    for k, v in summary["scores_on_" + score_column].items():
        lines.append(f"| {k} | {v['matched']} | {100 * v['rms_relative_error']:.2f} % | {v['model_unmatched']} |")
    return "\n".join(lines) + "\n"
