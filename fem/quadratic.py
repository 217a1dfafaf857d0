"""Frequency sweeps of a damped structure's reduced equations by one eigensolution instead of one solve per
frequency.

A reduced structure with viscous (Rayleigh, dashpot) and hysteretic (complex modulus) damping that does not depend
on frequency has the dynamic stiffness of a quadratic matrix polynomial,

    Q(w) = A0 + w A1 + w^2 A2,     A0 = K + i K_eta,  A1 = i C,  A2 = -M,

and a driving point or a base excitation loads it with ``b(w) = b0 + w b1 + w^2 b2``. Its first companion
linearisation (Tisseur & Meerbergen, "The quadratic eigenvalue problem", SIAM Review 43, 2001, section 3.4) turns
``Q(w) x = b(w)`` into ``(w I - L) z = [0; A2^-1 b(w)]`` with ``z = [x; w x]`` and

    L = [[0, I], [-A2^-1 A0, -A2^-1 A1]],

so one eigendecomposition ``L = V diag(lam) V^-1`` gives every frequency as
``x(w) = V_top diag(1 / (w - lam)) V^-1 [0; A2^-1 b(w)]``: a product per frequency, not a factorisation. The
polynomial is first scaled (Fan, Lin & Van Dooren, SIAM J. Matrix Anal. Appl. 26, 2004: ``w = gamma mu``,
``gamma = sqrt(|A0| / |A2|)``) so that stiffness and inertia weigh alike in the eigenproblem.

The eigendecomposition is exact in exact arithmetic; in floating point its error grows with the condition of
``V`` (close or defective eigenvalues). :meth:`Sweep.solve` therefore checks its answer against direct solves at a
few frequencies and falls back to one solve per frequency when they disagree beyond :data:`CHECK_RTOL`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

#: Largest relative difference between the eigen-sweep and a direct solve accepted at the check frequencies.
CHECK_RTOL = 1e-8


def direct(A: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...], w: np.ndarray) -> np.ndarray:
    """``x(w)`` by one dense solve per frequency (``(n_w, n)``): the reference, and the sweep's fallback."""
    return np.array([np.linalg.solve(A[0] + wi * A[1] + wi**2 * A[2], b[0] + wi * b[1] + wi**2 * b[2])
                     for wi in np.asarray(w, float)]).reshape(-1, A[0].shape[0])


@dataclass(frozen=True)
class Sweep:
    """One eigensolution of a pencil (module docstring), solving it at any frequencies afterwards: what a fit that
    asks the same damped structure for new frequencies again and again keeps.

    ``lam``: the linearisation's eigenvalues on the scaled frequency ``mu = w / gamma``; ``top``: the upper half of
    its eigenvectors ``(n, 2n)``; ``Y``: ``V^-1 [0; A2^-1 b_k]`` for the three load coefficients ``(2n, 3)``.
    """

    A: tuple[np.ndarray, ...]
    b: tuple[np.ndarray, ...]
    gamma: float
    lam: np.ndarray
    top: np.ndarray
    Y: np.ndarray

    @classmethod
    def of(cls, A: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]) -> Sweep:
        """Linearise, scale and diagonalise ``(A0 + w A1 + w^2 A2) x = b0 + w b1 + w^2 b2``."""
        A = tuple(np.asarray(X, complex) for X in A)
        b = tuple(np.asarray(v, complex) for v in b)
        n0, n1, n2 = (float(np.linalg.norm(X)) for X in A)
        gamma = np.sqrt(n0 / n2) if n0 > 0 else 1.0
        delta = 2.0 / (n0 + n1 * gamma + n2 * gamma**2)
        S0, S1, S2 = delta * A[0], delta * gamma * A[1], delta * gamma**2 * A[2]
        n = S0.shape[0]
        lu = sla.lu_factor(S2, check_finite=False)
        L = np.zeros((2 * n, 2 * n), complex)
        L[:n, n:] = np.eye(n)
        L[n:, :n] = -sla.lu_solve(lu, S0, check_finite=False)
        L[n:, n:] = -sla.lu_solve(lu, S1, check_finite=False)
        lam, V = sla.eig(L, check_finite=False, overwrite_a=True)
        rhs = np.zeros((2 * n, 3), complex)  # b(w) = delta (b0 + gamma mu b1 + gamma^2 mu^2 b2) on the scaled mu
        rhs[n:] = sla.lu_solve(lu, delta * np.column_stack([b[0], gamma * b[1], gamma**2 * b[2]]),
                               check_finite=False)
        Y = sla.lu_solve(sla.lu_factor(V, check_finite=False), rhs, check_finite=False)
        return cls(A, b, float(gamma), lam, np.ascontiguousarray(V[:n]), Y)

    def eigen(self, w: np.ndarray) -> tuple[np.ndarray, int]:
        """The eigen-sweep at ``w``, and the index of the frequency nearest a pole (where its error is largest)."""
        mu = (np.asarray(w, float) / self.gamma)[:, None]
        gap = mu - self.lam[None]
        nearest = int(np.argmin(np.min(np.abs(gap), axis=1)))
        Y = self.Y
        return ((Y[:, 0] + mu * Y[:, 1] + mu**2 * Y[:, 2]) / gap) @ self.top.T, nearest

    def solve(self, w) -> np.ndarray:
        """``(n_w, n)`` solutions at ``w`` (rad/s), checked against direct solves at the first, the last and the
        frequency nearest a pole; one solve per frequency where they differ beyond :data:`CHECK_RTOL`."""
        w = np.asarray(w, float).ravel()
        x, nearest = self.eigen(w)
        check = np.unique([0, nearest, w.size - 1])
        ref = direct(self.A, self.b, w[check])
        scale = np.maximum(np.abs(ref).max(axis=1, keepdims=True), np.finfo(float).tiny)
        if not np.all(np.isfinite(x)) or np.max(np.abs(x[check] - ref) / scale) > CHECK_RTOL:
            return direct(self.A, self.b, w)
        return x


def sweep(A: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...], w) -> np.ndarray:
    """Solve ``(A0 + w A1 + w^2 A2) x = b0 + w b1 + w^2 b2`` at every ``w`` (module docstring).

    Parameters
    ----------
    A
        ``(A0, A1, A2)``, square ``(n, n)``, ``A2`` invertible (the mass).
    b
        ``(b0, b1, b2)``, each ``(n,)``.
    w
        Angular frequencies (rad/s).

    Returns
    -------
    ``(n_w, n)`` complex solutions. Below about ``n / 2`` frequencies one solve each is cheaper than the
    eigensolution (:class:`Sweep`) and is what is done.
    """
    w = np.asarray(w, float).ravel()
    if w.size < max(np.shape(A[0])[0] // 2, 4):
        return direct(A, b, w)
    return Sweep.of(A, b).solve(w)
