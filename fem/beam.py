"""Reference beam theory for verifying the plane-stress FE code path.

:func:`timoshenko_cantilever` solves the clamped-free Timoshenko beam (shear deformation and rotary inertia) by
a fine 1D finite-element discretisation: two-node elements, linear interpolation of deflection and rotation,
one-point (reduced) integration of the shear energy (which removes shear locking), consistent translational and
rotary mass. The discretisation error falls as (h/L)^2; with the default 2000 elements it is below 1e-5 for the
first three modes of a slender beam, far inside the 1 % tolerance it is used with. Its Euler-Bernoulli limit
(``(beta_n L)^2 sqrt(EI / (rho A L^4))``, ``beta_n L`` = 1.8751, 4.6941, 7.8548) is pinned by a test.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp


def timoshenko_cantilever(E: float, G: float, kappa: float, rho: float, A: float, I: float, L: float,
                          n_modes: int = 3, n_elements: int = 2000) -> np.ndarray:
    """First bending frequencies (Hz) of a clamped-free Timoshenko beam."""
    h = L / n_elements
    n = 2 * (n_elements + 1)
    rows, cols, kv, mv = [], [], [], []
    # local DOFs: w1, th1, w2, th2
    kb = E * I / h * np.array([[0, 0, 0, 0], [0, 1, 0, -1], [0, 0, 0, 0], [0, -1, 0, 1]], float)
    # shear strain gamma = w' - theta at the midpoint: B = [-1/h, -1/2, 1/h, -1/2]
    B = np.array([-1 / h, -0.5, 1 / h, -0.5])
    ks = kappa * G * A * h * np.outer(B, B)
    mt = rho * A * h / 6 * np.array([[2, 0, 1, 0], [0, 0, 0, 0], [1, 0, 2, 0], [0, 0, 0, 0]], float)
    mr = rho * I * h / 6 * np.array([[0, 0, 0, 0], [0, 2, 0, 1], [0, 0, 0, 0], [0, 1, 0, 2]], float)
    ke, me = kb + ks, mt + mr
    for e in range(n_elements):
        dofs = np.arange(2 * e, 2 * e + 4)
        rows.append(np.repeat(dofs, 4))
        cols.append(np.tile(dofs, 4))
        kv.append(ke.ravel())
        mv.append(me.ravel())
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    K = sp.csr_matrix((np.concatenate(kv), (rows, cols)), shape=(n, n))
    M = sp.csr_matrix((np.concatenate(mv), (rows, cols)), shape=(n, n))
    free = np.arange(2, n)  # clamp w and theta at x = 0
    K, M = K[free][:, free].toarray(), M[free][:, free].toarray()
    lam = sla.eigh(K, M, eigvals_only=True, subset_by_index=[0, n_modes - 1])
    return np.sqrt(lam) / (2 * np.pi)


def euler_bernoulli_cantilever(E: float, rho: float, A: float, I: float, L: float) -> np.ndarray:
    """First three bending frequencies (Hz) of a clamped-free Euler-Bernoulli beam."""
    beta_l = np.array([1.875104068711961, 4.694091132974175, 7.854757438237613])
    return beta_l**2 * np.sqrt(E * I / (rho * A * L**4)) / (2 * np.pi)


def rod_axial_cantilever(E: float, rho: float, L: float) -> float:
    """First axial frequency (Hz) of a clamped-free rod: ``c / 4L``."""
    return float(np.sqrt(E / rho) / (4 * L))
