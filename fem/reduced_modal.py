"""The arm's natural frequencies on a fixed Ritz basis: a calibration or a material study evaluates hundreds of
parameter sets, each a dense eigenproblem of a few hundred unknowns instead of a full FE eigensolution.

Why it is accurate: ``K = sum E_r K_r`` and ``M = sum rho_r M_r`` (:mod:`handarm.fem.model`) are linear in the
region moduli and densities, so a Rayleigh-Ritz projection onto one basis ``V`` turns every parameter set into the
pencil ``(sum E_r V^T K_r V, sum rho_r V^T M_r V)``. The basis holds

1. the base set's first ``n_modes + n_extra`` modes of the condition (the free palm of the modal analysis);
2. for each group of regions whose properties vary, the static responses ``K^-1 K_g phi_k`` and ``K^-1 M_g phi_k``
   of the first ``n_modes`` modes (``K`` shifted by the modal analysis's small negative shift, whose factor they
   share): the first-order change of a mode when the group's modulus or density moves
   (Fox & Kapoor's mode derivative lies in their span plus the modes'; the same device as the derivative vectors of
   :mod:`handarm.fem.reduced`).

The reduced frequencies are upper bounds (Rayleigh-Ritz) and exact at the base set; far from it a full solve tells
how far off they are, and :func:`handarm.analysis.inverse.calibration.calibrate` rebuilds the basis at the new set
until the two agree within its tolerance (1e-3 by default).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from handarm.core.errors import ParameterError
from handarm.fem.materials import Parameters
from handarm.fem.modal import Modes, modal_analysis, shifted_factor
from handarm.fem.model import ArmModel


def project(A, V: np.ndarray) -> np.ndarray:
    """``V^T A V`` for a sparse ``A`` that touches few DOFs (one region's matrix, a dashpot): on its rows only."""
    A = sp.csr_matrix(A)
    dofs = np.unique(A.nonzero()[0])
    Vs = V[dofs]
    return Vs.T @ (A[dofs][:, dofs] @ Vs)


class ModalRitz:
    """The condensed arm of one condition projected on a Ritz basis built at ``params`` (module docstring).

    Parameters
    ----------
    groups
        Region-index groups whose E and rho vary (e.g. every region of one material).
    n_modes
        Modes whose derivative vectors join the basis (the modes a caller reads).
    n_extra
        Further modes of the base set kept in the basis (they catch modes that move down into the first
        ``n_modes``).
    modes
        The base set's modes if already solved (at least ``n_modes + n_extra`` of them).
    factor
        :func:`~handarm.fem.modal.shifted_factor` of the base set's system if already made.
    """

    def __init__(self, model: ArmModel, params: Parameters, condition: str, groups: Sequence[Sequence[int]], *,
                 n_modes: int = 40, n_extra: int = 20, modes: Modes | None = None, factor=None):
        system = model.system(params, condition)
        need = n_modes + n_extra
        lu = shifted_factor(system) if factor is None else factor
        if modes is None or len(modes) < need:
            modes = modal_analysis(system, need, factor=lu)
        self.base_modes, self.n_modes = modes, n_modes
        free = model.free_dofs(condition)
        unit = model.unit_matrices(params)
        E, rho = model.weights(params)
        Kf, Mf = unit.restricted(free)
        phi = modes.shapes[:, :n_modes]
        cols = [modes.shapes[:, :need]]
        # a group varied in both E and rho contributes its two kinds of vectors once
        for g in dict.fromkeys(tuple(g) for g in groups):
            if not g:
                raise ParameterError("groups", "a varied group holds no region")
            cols.append(lu.solve(np.asarray(sum(E[i] * Kf[i] for i in g) @ phi)))
            cols.append(lu.solve(np.asarray(sum(rho[i] * Mf[i] for i in g) @ phi)))
        # The modes stay as they are (so the base set is reproduced exactly); the derivative vectors are made
        # M-orthogonal to them and orthonormalised through their Gram matrix (one BLAS-3 product; the basis is
        # never rotated: projections are taken on the raw columns and transformed by T, near-dependent
        # directions dropped).
        self._M, self._Kf, self._Mf = system.M, Kf, Mf
        self._Phi = cols[0]
        self._W = np.zeros((self._Phi.shape[0], 0))
        self._add(np.hstack(cols[1:]) if len(cols) > 1 else self._W)

    def _add(self, W: np.ndarray) -> None:
        """Append columns to the basis (M-orthogonalised to the base modes) and project every region on it."""
        Phi, need = self._Phi, self._Phi.shape[1]
        W = W - Phi @ (Phi.T @ (self._M @ W))
        W /= np.maximum(np.linalg.norm(W, axis=0), 1e-300)
        self._W = W = np.hstack([self._W, W])
        g, U = np.linalg.eigh(W.T @ W)
        keep = g > 1e-10 * max(g.max(initial=0.0), 1e-300)
        T = np.zeros((need + W.shape[1], need + int(keep.sum())))
        T[:need, :need] = np.eye(need)
        T[need:, need:] = U[:, keep] / np.sqrt(g[keep])
        V = np.hstack([Phi, W])
        self.V, self.T = V, T
        self.Kr = np.array([T.T @ project(K, V) @ T for K in self._Kf])
        self.Mr = np.array([T.T @ project(M, V) @ T for M in self._Mf])

    def enrich(self, shapes: np.ndarray) -> None:
        """Add vectors (e.g. the full modes of a parameter set far from the base) to the basis: a greedy
        reduced basis over a wide parameter range (Rozza, Huynh & Patera 2008), used by material studies whose
        ranges are wider than the derivative vectors reach."""
        self._add(np.asarray(shapes, float).reshape(self._Phi.shape[0], -1))

    @property
    def size(self) -> int:
        return self.T.shape[1]

    def solve(self, E: np.ndarray, rho: np.ndarray, n_modes: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Eigenvalues (rad^2/s^2) and mass-normalised reduced shapes of the first ``n_modes`` modes (default the
        basis's ``n_modes``)."""
        K = np.tensordot(E, self.Kr, 1)
        M = np.tensordot(rho, self.Mr, 1)
        n = self.n_modes if n_modes is None else min(int(n_modes), self.size)
        lam, phi = sla.eigh(K, M, subset_by_index=(0, n - 1), check_finite=False)
        return lam, phi

    def expand(self, phi: np.ndarray) -> np.ndarray:
        """Reduced shapes back on the condensed system's DOFs."""
        return self.V @ (self.T @ phi)

    def sensitivities(self, phi: np.ndarray, lam: np.ndarray, E: np.ndarray, rho: np.ndarray,
                      groups: Sequence[Sequence[int]], props: Sequence[str]) -> np.ndarray:
        """``d lambda / d log p`` per mode (rows of ``phi``'s columns) and group (E or rho): exact on the basis."""
        out = np.zeros((phi.shape[1], len(groups)))
        for k, (g, prop) in enumerate(zip(groups, props)):
            for i in g:
                if prop == "E":
                    out[:, k] += E[i] * np.einsum("ik,ik->k", phi, self.Kr[i] @ phi)
                else:
                    out[:, k] -= lam * rho[i] * np.einsum("ik,ik->k", phi, self.Mr[i] @ phi)
        return out
