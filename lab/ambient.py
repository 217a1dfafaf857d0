"""Ambient (output-only) records of lumped systems with known modes, for checking operational modal analysis.

Problem: an N-DOF spring-mass chain (a shear frame when the masses are storeys; the first paper's arm is not
needed to check an OMA estimator) under independent white forces at every mass, with modal damping ratios
``zeta`` (classical damping ``C = M Phi diag(2 zeta_k w_k) Phi^T M``). The record is the exact discrete response:
the state space is discretised by a zero-order hold, which is exact for the piecewise-constant (sampled white)
forces, so the true discrete poles are ``exp(lambda_k / fs)`` and the true frequencies and damping ratios are
those of the continuous system to rounding. Sensor noise is white, ``noise`` times each channel's rms.

Outputs are displacements, velocities or accelerations of the masses (``quantity``); the OMA must not care.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal as ss

from handarm.core.errors import ParameterError

QUANTITIES = ("displacement", "velocity", "acceleration")


@dataclass(frozen=True)
class AmbientRecord:
    """Signals (n_samples, n_channels) at ``fs_hz`` and the system's true modes (ascending frequency)."""

    y: np.ndarray
    fs_hz: float
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    quantity: str


def chain(masses, stiffnesses) -> tuple[np.ndarray, np.ndarray]:
    """Mass and stiffness matrices of a chain fixed at its base: spring k_i between mass i-1 (the base for i = 0)
    and mass i (a shear frame with storey stiffnesses k_i)."""
    m, k = np.asarray(masses, float), np.asarray(stiffnesses, float)
    if m.shape != k.shape or m.ndim != 1 or np.any(m <= 0) or np.any(k <= 0):
        raise ParameterError("chain", "need as many positive masses as positive stiffnesses")
    K = np.diag(k + np.append(k[1:], 0.0)) - np.diag(k[1:], 1) - np.diag(k[1:], -1)
    return np.diag(m), K


def ambient_record(M: np.ndarray, K: np.ndarray, zeta, *, fs: float, duration_s: float, quantity: str = "acceleration",
                   noise: float = 0.01, outputs=None, seed: int = 0) -> AmbientRecord:
    """Exact discrete response of ``M x'' + C x' + K x = f`` to white forces at every DOF (module docstring)."""
    if quantity not in QUANTITIES:
        raise ParameterError("quantity", f"one of {', '.join(QUANTITIES)}, got {quantity!r}")
    nd = M.shape[0]
    w2, V = np.linalg.eig(np.linalg.solve(M, K))
    o = np.argsort(w2.real)
    w2, V = w2.real[o], V.real[:, o]
    V = V / np.sqrt(np.einsum("ik,ij,jk->k", V, M, V))
    z = np.broadcast_to(np.asarray(zeta, float), (nd,))
    C = M @ V @ np.diag(2 * z * np.sqrt(w2)) @ V.T @ M
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((nd, nd)), np.eye(nd)], [-Mi @ K, -Mi @ C]])
    B = np.vstack([np.zeros((nd, nd)), Mi])
    rows = list(range(nd)) if outputs is None else list(outputs)
    if quantity == "displacement":
        Cy, Dy = np.hstack([np.eye(nd), np.zeros((nd, nd))]), np.zeros((nd, nd))
    elif quantity == "velocity":
        Cy, Dy = np.hstack([np.zeros((nd, nd)), np.eye(nd)]), np.zeros((nd, nd))
    else:
        Cy, Dy = A[nd:], Mi
    Ad, Bd, Cd, Dd, _ = ss.cont2discrete((A, B, Cy[rows], Dy[rows]), 1 / fs, method="zoh")
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * fs))
    _, y, _ = ss.dlsim((Ad, Bd, Cd, Dd, 1 / fs), rng.standard_normal((n, nd)))
    y = y + noise * y.std(axis=0) * rng.standard_normal(y.shape)
    lam = np.log(np.linalg.eigvals(Ad)) * fs
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(np.abs(lam))]
    return AmbientRecord(y, fs, np.abs(lam) / (2 * np.pi), -lam.real / np.abs(lam), quantity)
