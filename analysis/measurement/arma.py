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

The stabilisation diagram built on these poles is :mod:`~handarm.analysis.measurement.stability`; the front end
(band, decimation, order, the result) is :mod:`~handarm.analysis.measurement.oma`.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from handarm.analysis.measurement.stability import Poles
from handarm.core.errors import ParameterError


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


def poles_all_orders(R: np.ndarray, d: int, p_max: int, fs: float, *, p_layout: int | None = None,
                     workers: int | None = None,
                     progress: bool = False) -> tuple[list[Poles], dict[int, np.ndarray], np.ndarray]:
    """Poles of every order 1..p_max from the one R; AR matrices per order; residual covariances (p_max, d, d).

    ``p_layout``: the order R was factorised for (default ``p_max``); R of a larger order serves every smaller one.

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
        A, S = coefficients(R, d, p, p_layout or p_max)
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


def information_criteria(R: np.ndarray, d: int, p_layout: int, n_eff: int) -> dict[str, np.ndarray]:
    """Akaike's and Schwarz's criteria of every order 1..p_layout from the one R (residual covariances only).

    ``AIC = log det Sigma_p + 2 p d^2 / N'``; ``BIC = log det Sigma_p + p d^2 log(N') / N'`` (Schwarz, Ann. Stat.
    6, 1978; Lütkepohl, New Introduction to Multiple Time Series Analysis, 2005, sec. 4.3). BIC is consistent: it
    does not keep choosing larger orders as the record grows, where AIC does.
    """
    p = np.arange(1, p_layout + 1)
    S = np.array([coefficients(R, d, k, p_layout)[1] for k in p])
    logdet = np.linalg.slogdet(S / n_eff)[1]
    return {"aic": logdet + 2 * p * d * d / n_eff, "bic": logdet + p * d * d * np.log(n_eff) / n_eff}


def arma_poles(R: np.ndarray, d: int, p_max: int, fs: float, p_layout: int, *, workers: int | None = None,
               progress: bool = False):
    """Poles of orders 1..p_max and the lazily computed mode shape of pole j at order index k."""
    poles, coefs, _ = poles_all_orders(R, d, p_max, fs, p_layout=p_layout, workers=workers, progress=progress)
    shapes: dict[tuple[int, int], np.ndarray] = {}

    def shape(k: int, j: int) -> np.ndarray:
        if (k, j) not in shapes:
            shapes[(k, j)] = pole_shape(coefs[poles[k].order], poles[k].z[j])
        return shapes[(k, j)]

    return poles, shape
