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

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares, linear_sum_assignment

from handarm.core.errors import DataFileError, ParameterError
from handarm.core.io import read_csv
from handarm.core.settings import Settings, require_in, require_int
from handarm.fem.conditions import check_condition
from handarm.fem.materials import RANGES, Parameters
from handarm.fem.modal import Modes, modal_analysis, refine_modes, shifted_factor
from handarm.fem.model import ArmModel
from handarm.fem.reduced_modal import ModalRitz

#: The parameters the paper varied: (material, property).
FREE = (("trunk", "E"), ("trunk", "rho"), ("muscle_tissue", "E"), ("muscle_tissue", "rho"))


def load_targets(path: str | Path) -> np.ndarray:
    """Target frequencies from a CSV with a ``frequency_hz`` column (an OMA ``modes.csv`` or ``resonances.csv``)."""
    path = Path(path)
    rows = read_csv(path)
    if not rows or "frequency_hz" not in rows[0]:
        raise DataFileError(path, "needs a 'frequency_hz' column with at least one row")
    try:
        f = np.array([float(r["frequency_hz"]) for r in rows if r["frequency_hz"] not in ("", None)])
    except ValueError:
        raise DataFileError(path, "column 'frequency_hz' holds a non-number") from None
    try:
        return check_targets(f)
    except ParameterError as exc:
        raise DataFileError(path, str(exc).split(": ", 1)[-1]) from None


def check_targets(f) -> np.ndarray:
    """Sorted unique target frequencies; none, or a non-positive one, is an error naming ``targets``."""
    f = np.unique(np.asarray(f, float).ravel())
    if f.size == 0:
        raise ParameterError("targets", "no target frequencies")
    if not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ParameterError("targets", "target frequencies must be positive finite numbers")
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


@dataclass(frozen=True)
class CalibrationSettings(Settings):
    """Run parameters of :func:`calibrate`.

    ``condition``: the boundary condition calibrated; ``free``: (material, property) pairs fitted; ``bounds``:
    their bounds (default :func:`default_bounds`); ``pair_tolerance``: relative error within which a model mode and
    a target may pair; ``n_modes``: modes computed per evaluation; ``max_rounds``: re-pairing rounds;
    ``jacobian``: ``analytic`` sensitivities or ``fd`` finite differences; ``solver``: ``reduced`` (every evaluation
    on a Ritz basis, :mod:`handarm.fem.reduced_modal`, confirmed by a full solve at the optimum and rebuilt there
    until the two agree within ``tolerance``) or ``full`` (a full eigensolution per evaluation: the benchmark's
    baseline).
    """

    condition: str = "shoulder_motion"
    free: tuple[tuple[str, str], ...] = FREE
    bounds: Bounds | None = None
    pair_tolerance: float = 0.10
    n_modes: int = 40
    max_rounds: int = 6
    jacobian: str = "analytic"
    solver: str = "reduced"
    tolerance: float = 1e-3

    def validate(self) -> None:
        check_condition(self.condition)
        for mat, prop in self.free:
            if mat not in RANGES or prop not in ("E", "rho"):
                raise ParameterError("free", f"unknown parameter {mat}.{prop}; E or rho of {list(RANGES)}")
        require_in("pair_tolerance", self.pair_tolerance, 0.0, 1.0)
        require_int("n_modes", self.n_modes, 1)
        require_int("max_rounds", self.max_rounds, 1)
        if self.jacobian not in ("analytic", "fd"):
            raise ParameterError("jacobian", f"must be 'analytic' or 'fd', got {self.jacobian!r}")
        if self.solver not in ("reduced", "full"):
            raise ParameterError("solver", f"must be 'reduced' or 'full', got {self.solver!r}")
        require_in("tolerance", self.tolerance, 0.0, 0.1)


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
    n_reduced: int = 0  # reduced-basis evaluations (solver "reduced")
    reduced_vs_full: float | None = None  # largest relative difference of the two at the optimum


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
        self.index = [[i for i, (r, m) in enumerate(zip(model.region_names, model.region_materials))
                       if m == mat and r not in base.overrides] for mat, _ in free]
        self.calls = 0

    def solve(self, x: np.ndarray) -> tuple[Modes, Parameters]:
        p = _set(self.base, self.free, x)
        self.calls += 1
        return modal_analysis(self.model.system(p, self.condition), self.n_modes), p

    def jacobian(self, modes: Modes, params: Parameters, which: list[int]) -> np.ndarray:
        """d f_j / d log p_k for the modes ``which`` (rows) and free parameters (columns)."""
        full = self.model.expand(modes.shapes[:, which], self.condition)
        E, rho = self.model.weights(params)
        unit = self.model.unit_matrices(params)
        lam = modes.eigenvalues[which]
        f = np.sqrt(lam) / (2 * np.pi)
        J = np.zeros((len(which), len(self.free)))
        for k, ((_, prop), regions) in enumerate(zip(self.free, self.index)):
            for i in regions:
                if prop == "E":
                    dl = E[i] * np.einsum("ik,ik->k", full, unit.K_region(i) @ full)
                else:
                    dl = -lam * rho[i] * np.einsum("ik,ik->k", full, unit.M_region(i) @ full)
                J[:, k] += dl / (8 * np.pi**2 * f)  # p * df/dp = d f / d log p
        return J


class ReducedFrequencyModel(FrequencyModel):
    """:class:`FrequencyModel` on a Ritz basis built at ``at`` (:class:`~handarm.fem.reduced_modal.ModalRitz`)."""

    def __init__(self, model: ArmModel, base: Parameters, condition: str, free=FREE, n_modes: int = 40, *,
                 at: Parameters, modes: Modes | None = None, factor=None):
        super().__init__(model, base, condition, free, n_modes)
        self.ritz = ModalRitz(model, at, condition, self.index, n_modes=n_modes, n_extra=N_EXTRA, modes=modes,
                              factor=factor)

    def start(self, x: np.ndarray) -> np.ndarray:
        """The basis's first ``n_modes + N_EXTRA`` modes at ``x`` on the condensed DOFs: where the confirming
        subspace iteration starts."""
        return self.ritz.expand(self.ritz.solve(*self.model.weights(_set(self.base, self.free, x)),
                                                self.n_modes + N_EXTRA)[1])

    def solve(self, x: np.ndarray) -> tuple[Modes, Parameters]:
        p = _set(self.base, self.free, x)
        self.calls += 1
        lam, phi = self.ritz.solve(*self.model.weights(p))
        return Modes(lam, phi, np.zeros(lam.size)), p

    def jacobian(self, modes: Modes, params: Parameters, which: list[int]) -> np.ndarray:
        lam = modes.eigenvalues[which]
        dl = self.ritz.sensitivities(modes.shapes[:, which], lam, *self.model.weights(params), self.index,
                                     [prop for _, prop in self.free])
        return dl / (8 * np.pi**2 * (np.sqrt(lam) / (2 * np.pi)))[:, None]


def _fit(fm: FrequencyModel, x, targets, pairs, lo, hi, s: CalibrationSettings):
    """Least squares on the paired relative errors, re-pairing until the pairs no longer change; returns the
    optimum, its pairs, the rms history and the optimum's (modes, parameters)."""
    history = []
    cache: dict[bytes, tuple[Modes, Parameters]] = {}

    def solved(xv):
        key = np.asarray(xv).tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = fm.solve(xv)
        return cache[key]

    for _ in range(s.max_rounds):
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

        sol = least_squares(fun, x, jac=jac if s.jacobian == "analytic" else "2-point", bounds=(lo, hi),
                            method="trf", loss="soft_l1", f_scale=0.05,
                            x_scale=1.0, xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=50)
        x = sol.x
        history.append(float(np.sqrt(np.mean(sol.fun**2))))
        modes, _ = solved(x)
        new_pairs = _pair(modes.frequencies_hz, targets, s.pair_tolerance)
        if new_pairs == pairs:
            break
        pairs = new_pairs
    return x, pairs, history, solved(x)


#: Basis rebuilds of the reduced calibration before it gives up on agreeing with the full solve.
MAX_REBUILDS = 4
#: Modes beyond ``n_modes`` in the reduced calibration's basis (modes that may move down into the first
#: ``n_modes`` as the parameters change; a mode that comes from further up shows in the confirmation and
#: triggers a rebuild).
N_EXTRA = 10


def _fit_reduced(model, base, targets, x0, lo, hi, s: CalibrationSettings):
    """The reduced calibration: fit on the basis, confirm by a full solve, rebuild the basis there if needed.

    The confirmation is a full FE eigensolution by subspace iteration from the basis's modes at the optimum
    (:func:`~handarm.fem.modal.refine_modes`), on a factor that the next basis reuses if one is needed.
    """
    need = s.n_modes + N_EXTRA
    system = model.system(base, s.condition)
    factor = shifted_factor(system)
    full = modal_analysis(system, need, factor=factor)
    f_before = full.frequencies_hz[: s.n_modes]
    pairs = _pair(f_before, targets, s.pair_tolerance)
    x, at, history, n_full, n_red = x0, base, [], 1, 0
    for _ in range(MAX_REBUILDS):
        fm = ReducedFrequencyModel(model, base, s.condition, s.free, s.n_modes, at=at, modes=full, factor=factor)
        x, pairs, h, (reduced, _) = _fit(fm, x, targets, pairs, lo, hi, s)
        history += h
        at = _set(base, s.free, x)
        system = model.system(at, s.condition)
        factor = shifted_factor(system)
        full = refine_modes(system, fm.start(x), s.n_modes, factor=factor)  # the confirmation
        n_full, n_red = n_full + 1, n_red + fm.calls
        red = reduced.frequencies_hz
        err = float(np.max(np.abs(red - full.frequencies_hz) / full.frequencies_hz))
        if err <= s.tolerance:
            break
        full = modal_analysis(system, need, factor=factor)  # the next basis
        n_full += 1
    return f_before, x, _pair(full.frequencies_hz, targets, s.pair_tolerance), history, full, (n_full, n_red, err)


def calibrate(model: ArmModel, base: Parameters, targets,
              settings: CalibrationSettings | None = None) -> CalibrationResult:
    """Fit the free parameters so that paired model frequencies match ``targets`` (Hz).

    By default every evaluation is on a Ritz basis and the optimum is confirmed by a full solve (``solver``);
    ``settings.jacobian="fd"`` uses scipy's 2-point finite differences instead of the analytic sensitivities.
    ``solver="full"`` (a full eigensolution per evaluation) is the baseline of ``benchmarks/calibration.py``.
    """
    s = settings or CalibrationSettings()
    condition, free, n_modes = s.condition, s.free, s.n_modes
    t0 = time.perf_counter()
    targets = check_targets(targets)
    bounds = s.bounds or default_bounds(free)
    lo = np.log([bounds.low[k] for k in free])
    hi = np.log([bounds.high[k] for k in free])
    x0 = np.log([getattr(base.materials[m], p) for m, p in free])
    if np.any(x0 < lo - 1e-12) or np.any(x0 > hi + 1e-12):
        raise ParameterError("initial", "the starting parameters are outside the calibration bounds")
    fm = FrequencyModel(model, base, condition, free, n_modes)
    counts = (0, 0, None)
    if s.solver == "reduced":
        f_before, x, pairs, history, modes, counts = _fit_reduced(model, base, targets, x0, lo, hi, s)
        p = _set(base, free, x)
    else:
        modes0, _ = fm.solve(x0)
        f_before = modes0.frequencies_hz
        x, pairs, history, (modes, p) = _fit(fm, x0.copy(), targets, _pair(f_before, targets, s.pair_tolerance),
                                             lo, hi, s)
    mj = [q[1] for q in pairs]
    ti = np.array([q[0] for q in pairs])
    J = fm.jacobian(modes, p, mj) / targets[ti][:, None] if pairs else np.zeros((0, len(free)))
    sv, ident = identifiability(J, free)
    unmatched = [float(targets[i]) for i in range(targets.size) if i not in {q[0] for q in pairs}]
    p = dataclasses.replace(p, name=f"calibrated_{condition}")
    return CalibrationResult(p, base, targets, pairs, unmatched, f_before, modes.frequencies_hz, sv, ident,
                             counts[0] if s.solver == "reduced" else fm.calls, time.perf_counter() - t0, history,
                             n_reduced=counts[1], reduced_vs_full=counts[2])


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
