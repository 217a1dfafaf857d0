"""Operational modal analysis by a multivariate autoregressive model (OMA-ARMA; Vu, Thomas, Lakis & Marcouiller,
MSSP 25, 2011; the first paper's equations 1-5). Output-only: this module imports nothing from the FE code.

Model: ``y(t) = -sum_{i=1..p} a_i y(t-i) + e(t)`` of dimension d (channels) and order p.

All orders from one factorisation
---------------------------------
The regression for the largest order ``p_max`` is ``Y = Phi Theta`` with rows ``t = p_max .. N-1``, regressor
``phi(t) = [y(t-1); ...; y(t-p_max)]`` (d p_max columns) and targets ``y(t)``. One QR factorisation of the
augmented matrix ``[Phi | Y] = Q R`` (computed blockwise, TSQR: ``R = qr([R_prev; block])``, so memory stays
bounded) serves every order: because the first ``d p`` columns of ``Phi`` are exactly the regressor of order p,
the leading ``dp x dp`` block ``R11`` of R and the matching rows of the Y-columns ``R1y`` give
``Theta_p = R11^-1 R1y``, and the residual covariance is ``R2y^T R2y / N'`` from the rows below. All orders thus
use the same rows (``t >= p_max``), which is what a separate fit of order p on those rows gives too (tested to
1e-6 on the poles).

Poles, frequencies, damping (eqs. 2-5): the companion matrix of order p, its eigenvalues ``z``, continuous poles
``lambda = log(z) fs``, ``f = |lambda| / 2 pi``, ``zeta = -Re(lambda) / |lambda|``. Only eigenvalues are computed
at every order (the cost that dominates at high order); mode shapes are computed only for candidate poles, from
the null vector of the d x d matrix polynomial ``z^p I - sum A_i z^(p-i)`` (cheap, exact).

Stability and selection
-----------------------
A pole at order p is *stable* when a pole at order p-1 lies within ``df`` (relative frequency), ``dzeta``
(relative damping) and has MAC >= ``mac``. Poles with zeta <= 0, zeta > ``zeta_max``, or f outside
[fmin, fmax] are rejected. Stable poles are grouped into modes by :func:`cluster` (closest pairs first within
``cluster_tol``, never two poles of one order in a mode); groups with at least ``min_poles`` poles (default 20 % of
the orders: a physical mode, once it appears, persists to ``p_max``; a noise-model pole is stable over a few
orders only) are modes, reported with mean and standard deviation of f and zeta. Model-order criterion: Akaike's
(``log det Sigma_e + 2 p d^2 / N'``) over orders, reported with the diagram.

Choice of p_max. The default is the paper's 220. In the hand-arm experiment one handle drives every channel, so
the outputs' spectral matrix has rank one plus sensor noise; a multichannel AR model of such data is
ill-determined at high order and puts stable, lightly damped poles evenly along the band (measured on the FE
virtual lab at 5 % noise: 0-4 spurious modes at p_max = 60, 8-15 at 80, dozens at 100; adding the handle channel
makes it worse). Less sensor noise makes it worse too: at 1 % noise and p_max = 60, 10-11 spurious modes, as the
noise is what regularises the rank-deficient regression (a ridge term on the regressors, tried, trades the
spurious modes for missed ones). AIC keeps falling up to p_max there, so it cannot choose; the lab pipeline uses
p_max = 60.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.signal as ss

from handarm.errors import ParameterError
from handarm.settings import Settings, require_in, require_int


@dataclass(frozen=True)
class OMASettings(Settings):
    """Run parameters of :func:`oma_arma` (module docstring for their meaning).

    ``fmin``/``fmax``: the band of the modes (Hz); ``p_max``: largest AR order (the paper's 220; "Choice of
    p_max" above); ``df``, ``dzeta``, ``mac_min``: the stability criteria between successive orders; ``zeta_max``:
    largest damping ratio of a physical pole; ``cluster_tol``: relative frequency within which stable poles may
    form one mode; ``min_poles``: poles a mode needs (default 20 % of the orders); ``decimate_to_fmax``: decimate
    to ``fs >= 2.5 fmax`` first; ``workers``: threads (default the CPU count; results do not depend on it).
    """

    fmin: float = 1.0
    fmax: float = 600.0
    p_max: int = 220
    df: float = 0.01
    dzeta: float = 0.05
    mac_min: float = 0.98
    zeta_max: float = 0.5
    cluster_tol: float = 0.01
    min_poles: int | None = None
    decimate_to_fmax: bool = True
    workers: int | None = None

    def validate(self) -> None:
        if not (isinstance(self.fmin, (int, float)) and isinstance(self.fmax, (int, float))
                and 0 < self.fmin < self.fmax):
            raise ParameterError("fmin", f"need 0 < fmin < fmax, got {self.fmin!r}, {self.fmax!r}")
        require_int("p_max", self.p_max, 2)
        for name in ("df", "dzeta", "cluster_tol"):
            require_in(name, getattr(self, name), 0.0, 1.0)
        require_in("mac_min", self.mac_min, 0.0, 1.0 + 1e-12)
        require_in("zeta_max", self.zeta_max, 0.0, 1.0 + 1e-12)
        if self.min_poles is not None:
            require_int("min_poles", self.min_poles, 1)
        if self.workers is not None:
            require_int("workers", self.workers, 1)


@dataclass(frozen=True)
class Poles:
    order: int
    frequency_hz: np.ndarray
    damping: np.ndarray
    z: np.ndarray


@dataclass
class OMAResult:
    fs_hz: float
    orders: np.ndarray
    poles: list[Poles]
    stable: list[np.ndarray]  # boolean mask per order
    modes: list[dict]
    aic: np.ndarray
    best_order: int
    settings: dict = field(default_factory=dict)


def decimate(y: np.ndarray, fs: float, fmax: float) -> tuple[np.ndarray, float]:
    """Anti-alias (zero-phase FIR) and decimate by the largest integer q with ``fs / q >= 2.5 fmax``."""
    q = int(fs // (2.5 * fmax))
    if q <= 1:
        return y, fs
    return ss.decimate(y, q, ftype="fir", axis=0, zero_phase=True), fs / q


def ar_r_factor(y: np.ndarray, p_max: int, block: int = 8192, workers: int | None = None) -> np.ndarray:
    """R of the QR factorisation of ``[Phi | Y]`` for order ``p_max`` (upper triangular, (d(p_max+1))^2).

    Tall-skinny QR: the rows are cut into blocks of ``block``; each of ``workers`` threads (default: the CPU count;
    BLAS limited to one thread inside) folds its share of the blocks into a running R (``R = qr([R; block])``), and
    the workers' R factors are stacked and factorised once more. Memory stays bounded (a few blocks at a time) and
    the R is that of the whole matrix up to the signs of its rows, which the normal equations
    ``R^T R = [Phi | Y]^T [Phi | Y]`` and every quantity computed from R (coefficients, residual covariances)
    do not see.
    """
    import os
    from concurrent.futures import ThreadPoolExecutor

    from threadpoolctl import threadpool_limits

    n, d = y.shape
    if n <= p_max * (d + 1) + d:
        raise ParameterError("p_max", f"{n} samples are too few for order {p_max} with {d} channels")
    ncol = d * (p_max + 1)
    # Row t of [Phi | Y] is [y(t-1), ..., y(t-p_max), y(t)]: a reversed sliding window of p_max + 1 samples.
    win = np.lib.stride_tricks.sliding_window_view(y, p_max + 1, axis=0)  # (n - p_max, d, p_max + 1)
    starts = list(range(0, win.shape[0], block))
    workers = max(1, min(workers or os.cpu_count() or 1, len(starts)))

    def rows(start: int) -> np.ndarray:
        w = win[start:start + block][:, :, ::-1]  # lag 0 first
        return np.concatenate([w[:, :, 1:].transpose(0, 2, 1).reshape(w.shape[0], -1), w[:, :, 0]], axis=1)

    def fold(share: list[int]) -> np.ndarray:
        R = np.zeros((0, ncol))
        for start in share:
            R = np.linalg.qr(np.vstack([R, rows(start)]), mode="r")[:ncol]
        return R

    with threadpool_limits(limits=1, user_api="blas"), ThreadPoolExecutor(workers) as pool:
        parts = list(pool.map(fold, [starts[i::workers] for i in range(workers)]))
    if len(parts) == 1:
        return parts[0]
    return np.linalg.qr(np.vstack(parts), mode="r")[:ncol]


def coefficients(R: np.ndarray, d: int, p: int, p_max: int) -> tuple[np.ndarray, np.ndarray]:
    """AR matrices ``A_i = -a_i`` (p, d, d) and residual covariance (d, d) of order p from the one R."""
    dp = d * p
    R11 = R[:dp, :dp]
    R1y = R[:dp, d * p_max:]
    theta = sla.solve_triangular(R11, R1y)  # (dp, d): y(t)^T = phi_p(t)^T theta
    A = theta.T.reshape(d, p, d).transpose(1, 0, 2)  # A_i = theta[(i-1)d:id].T
    R2 = R[dp:, d * p_max:]
    return A, R2.T @ R2


def companion_poles(A: np.ndarray, fs: float) -> Poles:
    """Eigenvalues of the companion matrix (eq. 2) -> frequencies and damping (eqs. 3-5); Im(lambda) > 0 only."""
    p, d, _ = A.shape
    top = np.concatenate(list(A), axis=1)
    comp = np.zeros((d * p, d * p))
    comp[:d] = top
    comp[d:, :-d] = np.eye(d * (p - 1))
    # numpy's eigvals releases the GIL inside LAPACK (scipy.linalg.eigvals does not): see poles_all_orders
    z = np.linalg.eigvals(comp).astype(complex)
    z = z[np.abs(z) > 1e-12]
    lam = np.log(z) * fs
    keep = lam.imag > 0
    lam, z = lam[keep], z[keep]
    w = np.abs(lam)
    return Poles(p, w / (2 * np.pi), -lam.real / w, z)


def poles_all_orders(R: np.ndarray, d: int, p_max: int, fs: float, *, workers: int | None = None,
                     progress: bool = False) -> tuple[list[Poles], dict[int, np.ndarray], np.ndarray]:
    """Poles of every order 1..p_max from the one R; AR matrices per order; residual covariances (p_max, d, d).

    The companion eigenvalues dominate the cost at high order (a dense non-symmetric eigenproblem of size dp, each
    O((dp)^3) and hardly faster with a multithreaded BLAS at these sizes: measured 0.23 s at dp = 600 with one or
    two BLAS threads). The orders are independent, so they run in a thread pool of ``workers`` (default: the CPU
    count) with BLAS limited to one thread inside (LAPACK releases the GIL). Measured on 2 cores, p = 1..100, six
    channels: 4.2 s against 5.5 s serially (not 2x: the two eigenproblems share the memory bus). Results do not
    depend on ``workers``.
    """
    import os
    from concurrent.futures import ThreadPoolExecutor

    from threadpoolctl import threadpool_limits
    from tqdm import tqdm

    def one(p: int):
        A, S = coefficients(R, d, p, p_max)
        return companion_poles(A, fs), A, S

    workers = workers or os.cpu_count() or 1
    orders = range(1, p_max + 1)
    # Largest orders first: the pool then ends on short tasks, with no core idle behind one big eigenproblem.
    jobs = sorted(orders, reverse=True)
    with threadpool_limits(limits=1, user_api="blas"), ThreadPoolExecutor(workers) as pool:
        done = dict(zip(jobs, tqdm(pool.map(one, jobs), total=len(jobs), desc="AR orders", unit="order",
                                   disable=not progress)))
    poles = [done[p][0] for p in orders]
    return poles, {p: done[p][1] for p in orders}, np.array([done[p][2] for p in orders])


def pole_shape(A: np.ndarray, z: complex) -> np.ndarray:
    """Mode shape of pole z: null vector of ``z^p I - sum_i A_i z^(p-i)`` (d x d)."""
    p, d, _ = A.shape
    P = z**p * np.eye(d) - sum(A[i] * z ** (p - 1 - i) for i in range(p))
    _, _, vh = np.linalg.svd(P)
    v = vh[-1].conj()
    return v / v[np.argmax(np.abs(v))]


def mac(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(np.vdot(a, b)) ** 2 / (np.vdot(a, a).real * np.vdot(b, b).real))


def oma_arma(y: np.ndarray, fs: float, settings: OMASettings | None = None, *, progress: bool = False) -> OMAResult:
    """Stability diagram and modes of multichannel output signals ``y`` (n_samples, d)."""
    s = settings or OMASettings()
    y = np.asarray(y, float)
    if y.ndim != 2 or y.shape[1] < 1:
        raise ParameterError("y", "signals must be an (n_samples, n_channels) array")
    if not np.all(np.isfinite(y)):
        raise ParameterError("y", "signals contain NaN or inf")
    if not fs > 0:
        raise ParameterError("fs", f"sampling frequency must be positive, got {fs!r}")
    if s.decimate_to_fmax:
        y, fs = decimate(y, fs, s.fmax)
    y = (y - y.mean(axis=0)) / y.std(axis=0)
    n, d = y.shape
    R = ar_r_factor(y, s.p_max, workers=s.workers)
    n_eff = n - s.p_max
    orders = np.arange(1, s.p_max + 1)
    poles, coefs, S = poles_all_orders(R, d, s.p_max, fs, workers=s.workers, progress=progress)
    aic = np.linalg.slogdet(S / n_eff)[1] + 2 * orders * d * d / n_eff
    shapes: dict[tuple[int, int], np.ndarray] = {}

    def shape(k: int, j: int) -> np.ndarray:
        if (k, j) not in shapes:
            shapes[(k, j)] = pole_shape(coefs[int(orders[k])], poles[k].z[j])
        return shapes[(k, j)]

    stable = _stable(poles, s, shape if d > 1 else None)
    min_poles = s.min_poles or max(3, int(0.2 * s.p_max))
    modes = cluster(poles, stable, s.cluster_tol, min_poles, shape if d > 1 else None)
    for m in modes:  # shape of the mode: from its highest-order stable pole
        k, j = m.pop("_last")
        m["shape"] = shape(k, j)
    settings_used = s.as_dict() | {"min_poles": min_poles, "fs_analysis": fs,
                                   "order_criterion": "AIC = log det(Sigma_e) + 2 p d^2 / N"}
    return OMAResult(fs, orders, poles, stable, modes, aic, int(orders[np.argmin(aic)]), settings_used)


def _stable(poles: list[Poles], s: OMASettings, shape) -> list[np.ndarray]:
    """Per order, which poles are stable: a valid pole of order p-1 within ``df``, ``dzeta`` and ``mac_min``."""
    valid = [(pl.damping > 0) & (pl.damping <= s.zeta_max) & (pl.frequency_hz >= s.fmin)
             & (pl.frequency_hz <= s.fmax) for pl in poles]
    stable = [np.zeros(pl.frequency_hz.size, bool) for pl in poles]
    for k in range(1, len(poles)):
        prev, cur = poles[k - 1], poles[k]
        if prev.frequency_hz.size == 0:
            continue
        for j in np.flatnonzero(valid[k]):
            rel = np.abs(prev.frequency_hz - cur.frequency_hz[j]) / cur.frequency_hz[j]
            i = int(np.argmin(rel))
            if rel[i] > s.df or not valid[k - 1][i]:
                continue
            if abs(prev.damping[i] - cur.damping[j]) / cur.damping[j] > s.dzeta:
                continue
            if shape is not None and mac(shape(k, j), shape(k - 1, i)) < s.mac_min:
                continue
            stable[k][j] = True
    return stable


def cluster(poles: list[Poles], stable: list[np.ndarray], tol: float, min_poles: int,
            shape=None) -> list[dict]:
    """Group stable poles into modes: agglomeration with one pole per model order per mode.

    Pairs of stable poles within ``tol`` in frequency are merged closest first (distance: relative frequency
    difference plus ``1 - MAC`` of their shapes where ``shape(k, j)`` is given), and two groups are merged only if
    they hold no pole of the same order: the same physical mode is estimated once per order, so two poles of one
    order are two modes (the "avoid same order" rule of Kvåle & Øiseth 2020 and of Neu et al. 2017). This keeps a
    mode whose estimate drifts by more than ``tol`` over the orders in one group (grouping by the lowest pole would
    split it into two "modes") and keeps two close modes apart. Groups of at least ``min_poles`` poles are modes.
    """
    items = [(float(pl.frequency_hz[j]), float(pl.damping[j]), k, int(j))
             for k, (pl, st) in enumerate(zip(poles, stable)) for j in np.flatnonzero(st)]
    if not items:
        return []
    items.sort()
    f = np.array([it[0] for it in items])
    pairs = []
    for a in range(f.size):  # candidate pairs: neighbours in frequency within tol
        b = a + 1
        while b < f.size and (f[b] - f[a]) / f[b] <= tol:
            if items[a][2] != items[b][2]:
                dist = (f[b] - f[a]) / f[b]
                if shape is not None:
                    dist += 1.0 - mac(shape(items[a][2], items[a][3]), shape(items[b][2], items[b][3]))
                pairs.append((dist, a, b))
            b += 1
    parent = list(range(f.size))
    orders = [{it[2]} for it in items]

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for _, a, b in sorted(pairs):
        ra, rb = root(a), root(b)
        if ra != rb and not (orders[ra] & orders[rb]):
            parent[rb] = ra
            orders[ra] |= orders[rb]
    groups: dict[int, list] = {}
    for i, it in enumerate(items):
        groups.setdefault(root(i), []).append(it)
    modes = []
    for g in sorted(groups.values(), key=lambda g: np.mean([x[0] for x in g])):
        if len(g) < min_poles:
            continue
        fg = np.array([x[0] for x in g])
        zg = np.array([x[1] for x in g])
        last = max(g, key=lambda x: x[2])
        modes.append({"frequency_hz": float(fg.mean()), "frequency_std_hz": float(fg.std()),
                      "damping_ratio": float(zg.mean()), "damping_std": float(zg.std()), "n_poles": len(g),
                      "_last": (last[2], last[3])})
    return modes
