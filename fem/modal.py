"""Modal analysis: the first modes of a :class:`~handarm.fem.system.LinearSystem`, and what each mode is.

Eigenproblem ``K phi = lambda M phi`` by ``scipy.sparse.linalg.eigsh`` in shift-invert mode. The shift is slightly
negative (``sigma = -(2 pi f_shift)^2``), so ``K - sigma M`` is positive definite even if a boundary condition
leaves a rigid-body mode, and the modes nearest zero come out first. One factorisation of ``K - sigma M`` serves
all iterations: a sparse Cholesky (CHOLMOD with a METIS ordering, through the ``cholespy`` wheel) since the
matrix is symmetric positive definite, with SuperLU as the fallback (:func:`factorise`; on the pipeline's mesh
the Cholesky solves are about 3x faster and the eigensolution about 1.6x, ``results/bench/modal.json``). The
start vector is fixed, so runs are deterministic. Where good approximations of the modes exist (a Ritz basis's
solution near the parameters), :func:`refine_modes` finishes them by subspace iteration on the same factor.

The "Remarks" column of the paper's Table 3 came from watching animations; here it is computed from each mode
(:func:`describe_modes`): the substructure with the largest share of kinetic energy, the dominant axis, and whether
the arm moves as a rigid body rotating about the shoulder.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from handarm.core.errors import ParameterError
from handarm.fem import solutions
from handarm.fem.system import LinearSystem


@dataclass(frozen=True)
class Modes:
    """Mass-normalised modes (``phi.T M phi = I``), ascending frequency."""

    eigenvalues: np.ndarray
    shapes: np.ndarray
    residuals: np.ndarray

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.sqrt(np.maximum(self.eigenvalues, 0.0)) / (2 * np.pi)

    @property
    def omega(self) -> np.ndarray:
        return np.sqrt(np.maximum(self.eigenvalues, 0.0))

    def __len__(self) -> int:
        return self.eigenvalues.size


#: How :func:`factorise` factorises by default: ``cholesky`` (CHOLMOD via cholespy) or ``superlu``.
FACTORISATIONS = ("cholesky", "superlu")
FACTORISATION = "cholesky"


class _Cholesky:
    """A sparse Cholesky factor of a symmetric positive definite matrix (cholespy's CHOLMOD binding)."""

    def __init__(self, A):
        from cholespy import CholeskySolverD, MatrixType

        A = sp.csr_matrix(A, dtype=float)
        A.sort_indices()
        self.shape = A.shape
        self._factor = CholeskySolverD(A.shape[0], A.indptr.astype(np.int32), A.indices.astype(np.int32),
                                       np.ascontiguousarray(A.data), MatrixType.CSR)

    def solve(self, b: np.ndarray) -> np.ndarray:
        b = np.ascontiguousarray(b, dtype=float)
        x = np.empty_like(b)
        self._factor.solve(b, x)
        return x


def factorise(A, method: str | None = None):
    """A factor of the symmetric positive definite sparse ``A`` with a ``solve(b)`` method (``b``: (n,) or (n, k)).

    ``method``: one of :data:`FACTORISATIONS` (default :data:`FACTORISATION`). The Cholesky falls back to SuperLU
    when its wheel is missing or the matrix is not positive definite.
    """
    method = FACTORISATION if method is None else method
    if method not in FACTORISATIONS:
        raise ParameterError("factorisation", f"unknown {method!r}; known: {', '.join(FACTORISATIONS)}")
    if method == "cholesky":
        try:
            return _Cholesky(A)
        except (ImportError, RuntimeError, ValueError):
            pass
    return spla.splu(sp.csc_matrix(A))


#: The shift of every eigensolution: ``sigma = -(2 pi SHIFT_HZ)^2`` (module docstring).
SHIFT_HZ = 0.5
#: ARPACK's relative tolerance by default.
TOL = 1e-10


def shifted_factor(system: LinearSystem, shift_hz: float = SHIFT_HZ):
    """The factor of ``K - sigma M`` that :func:`modal_analysis` and :func:`refine_modes` iterate with; made once,
    it serves a modal analysis, a refinement and the static responses of a Ritz basis on the same system."""
    return factorise(system.K + (2 * np.pi * shift_hz) ** 2 * system.M)


def modal_analysis(system: LinearSystem, n_modes: int = 20, *, shift_hz: float = SHIFT_HZ,
                   tol: float = TOL, factor=None) -> Modes:
    """First ``n_modes`` modes of ``system``.

    Parameters
    ----------
    system
        The (condensed) linear system.
    n_modes
        Number of modes (>= 1, < system size).
    shift_hz
        The shift is ``-(2 pi shift_hz)^2``.
    tol
        ARPACK relative tolerance.
    factor
        :func:`shifted_factor` of ``system`` at ``shift_hz`` if already made (sparse systems).

    Returns
    -------
    Modes
        Eigenvalues (rad^2/s^2), mass-normalised shapes and relative residuals ``||K phi - lambda M phi|| /
        ||K phi||``.
    """
    K, M = system.K, system.M
    small = system.n <= 200  # small (lumped) systems: dense eigh, every mode available
    top = system.n if small else system.n - 2
    if int(n_modes) != n_modes or not 1 <= n_modes <= top:
        raise ParameterError("n_modes", f"must be an integer in [1, {top}], got {n_modes!r}")
    if small and sp.issparse(K):
        K, M = K.toarray(), M.toarray()
    sigma = -((2 * np.pi * shift_hz) ** 2)
    if not sp.issparse(K):
        lam, phi = sla.eigh(K, M)
        return _normalised(K, M, lam[:n_modes], phi[:, :n_modes])
    key, stored = _stored(system, shift_hz, tol)
    if stored is not None and len(stored) >= n_modes:
        return _served(stored, int(n_modes))
    v0 = np.ones(system.n) / np.sqrt(system.n)
    factor = shifted_factor(system, shift_hz) if factor is None else factor
    lam, phi = spla.eigsh(K, k=int(n_modes), M=M, sigma=sigma, which="LM", v0=v0, tol=tol,
                          OPinv=spla.LinearOperator(K.shape, matvec=factor.solve, dtype=float))
    modes = _normalised(K, M, lam, phi)
    solutions.count(hit=False)
    solutions.store(key, modes.eigenvalues, modes.shapes, modes.residuals)
    return _first(modes, len(modes))


def _stored(system: LinearSystem, shift_hz: float, tol: float) -> tuple[str, Modes | None]:
    """The store's key of ``system`` at ``shift_hz`` and ``tol``, and what it holds (:mod:`handarm.fem.solutions`)."""
    key = solutions.system_key(system.K, system.M, shift_hz=shift_hz, tol=tol, factorisation=FACTORISATION)
    hit = solutions.lookup(key)
    return key, None if hit is None else Modes(*hit)


def _served(stored: Modes, n: int) -> Modes:
    """The first ``n`` stored modes, counted as served."""
    solutions.count(hit=True)
    return _first(stored, n)


def _first(modes: Modes, n: int) -> Modes:
    """The first ``n`` modes as new arrays (a stored solution is never handed out to be changed in place)."""
    return Modes(np.array(modes.eigenvalues[:n]), np.array(modes.shapes[:, :n]), np.array(modes.residuals[:n]))


def _normalised(K, M, lam: np.ndarray, phi: np.ndarray) -> Modes:
    """Ascending, mass-normalised modes with a deterministic sign and their relative residuals."""
    order = np.argsort(lam)
    lam, phi = lam[order], phi[:, order]
    phi = phi / np.sqrt(np.einsum("ik,ik->k", phi, M @ phi))
    # Deterministic sign: the largest component of each mode is positive.
    idx = np.argmax(np.abs(phi), axis=0)
    phi = phi * np.sign(phi[idx, np.arange(phi.shape[1])])
    Kphi = K @ phi
    res = np.linalg.norm(Kphi - (M @ phi) * lam, axis=0) / np.linalg.norm(Kphi, axis=0)
    return Modes(eigenvalues=lam, shapes=phi, residuals=res)


def refine_modes(system: LinearSystem, start: np.ndarray, n_modes: int, *, factor=None, tol: float = 1e-7,
                 max_iter: int = 30, n_random: int = 10, seed: int = 0) -> Modes:
    """The first ``n_modes`` modes of a sparse ``system`` by subspace iteration from ``start`` (columns near the
    modes, e.g. a Ritz basis's solution at these parameters): a full FE eigensolution that costs one factorisation
    and a few block solves when the start is good, where ARPACK starts afresh.

    Subspace iteration (Bathe & Wilson, Int. J. Numer. Meth. Eng. 6, 1973; Bathe, *Finite Element Procedures*,
    2014, section 11.6): ``Y = (K - sigma M)^-1 M X``, then Rayleigh-Ritz on ``Y``, until the first ``n_modes``
    eigenvalues change by less than ``tol`` (relative) in one iteration. ``n_random`` seeded random columns join
    the start: a mode the start misses (one that came down from above its span) gains a large component from them
    in the first iteration, since inverse iteration amplifies the lowest modes most, and shows as a change.
    """
    start = np.asarray(start, float)
    if start.ndim != 2 or start.shape[0] != system.n or start.shape[1] < n_modes:
        raise ParameterError("start", f"needs shape ({system.n}, >= {n_modes}), got {start.shape}")
    K, M = system.K, system.M
    factor = shifted_factor(system) if factor is None else factor
    X = np.hstack([start, np.random.default_rng(seed).standard_normal((system.n, n_random))])
    previous = None
    for _ in range(max_iter):
        Y = factor.solve(M @ X)
        lam, Q = sla.eigh(Y.T @ (K @ Y), Y.T @ (M @ Y), check_finite=False)
        X = Y @ Q
        if previous is not None and np.max(np.abs(lam[:n_modes] / previous - 1)) < tol:
            break
        previous = lam[:n_modes]
    return _normalised(K, M, lam[:n_modes], X[:, :n_modes])


#: Growth of the mode count with frequency assumed when extrapolating how many modes lie below a cut-off:
#: ``N ~ f^1.6``, between a beam's ``f^0.5`` and a plane continuum's ``f^2`` (Weyl); the arm's measured count
#: grows as ``f^1.57`` between 350 and 1500 Hz. A 15 % margin makes one more solve usually enough.
DENSITY_EXPONENT, DENSITY_MARGIN = 1.6, 1.15


def modes_up_to(system: LinearSystem, f_cut_hz: float, *, start: int = 20) -> Modes:
    """All modes below ``f_cut_hz`` (and one above it): solve for ``start`` modes, then for the count the modal
    density extrapolates to the cut-off (:data:`DENSITY_EXPONENT`), at least 1.6x more each time, until reached
    (one ARPACK solve per round: fewer rounds halve the time of a cut-off far above the first modes)."""
    top = system.n if system.n <= 200 else system.n - 2
    k = min(start, top)
    if sp.issparse(system.K) and system.n > 200:  # a stored solution that reaches the cut-off serves it
        _, stored = _stored(system, SHIFT_HZ, TOL)
        if stored is not None:
            f = stored.frequencies_hz
            if f[-1] >= f_cut_hz:
                return _served(stored, min(f.size, int(np.searchsorted(f, f_cut_hz)) + 1))
            k = min(max(k, f.size), top)
    while True:
        modes = modal_analysis(system, k)
        f_last = modes.frequencies_hz[-1]
        if f_last >= f_cut_hz or k >= top:
            keep = min(len(modes), int(np.searchsorted(modes.frequencies_hz, f_cut_hz)) + 1)
            return Modes(modes.eigenvalues[:keep], modes.shapes[:, :keep], modes.residuals[:keep])
        estimate = k * DENSITY_MARGIN * (f_cut_hz / max(f_last, 1e-9)) ** DENSITY_EXPONENT
        k = min(max(int(k * 1.6), int(np.ceil(estimate))), top)


@dataclass(frozen=True)
class ModeDescription:
    """What a mode is, computed from its shape."""

    region: str
    region_share: float
    segment: str
    segment_share: float
    axis: str
    axis_share: float
    rigid_rotation: bool
    rigid_fit: float
    strain_region: str
    strain_share: float
    remark: str


def describe_modes(model, params, condition: str, modes: Modes, *, rigid_threshold: float = 0.9,
                   centre_tolerance: float = 0.25) -> list[ModeDescription]:
    """Kinetic-energy description of each mode of the FE arm.

    - **region**: the physical region (segment and tissue, e.g. ``forearm_muscle``) with the largest share of
      kinetic energy ``rho_r phi^T M_r phi`` (the shares sum to one for a mass-normalised mode).
    - **segment**: the same for whole segments (trunk, upper arm, forearm, palm, joints).
    - **axis**: ``z_h`` if more than half of the kinetic energy is in x (the model's z_h), else ``y_h``.
    - **rigid rotation about the shoulder**: the arm's displacement (all regions except the trunk) is fitted in
      the mass-weighted least-squares sense by a planar rigid-body motion ``u = t + theta e_z x (r - r_s)``.
      The mode is a rigid rotation about the shoulder if the fit carries at least ``rigid_threshold`` of the
      arm's kinetic energy and the fitted motion's displacement at the shoulder point ``|t|`` is at most
      ``centre_tolerance`` times its displacement at the palm end (the instantaneous centre is near the shoulder).
    - **strain region**: the region with the largest share of strain energy ``E_r phi^T K_r phi`` (they sum to
      ``lambda``): where the mode deforms most, the paper's "highest at".

    The remark names the segments holding >= 25 % of the kinetic energy ("All parts" when there are more than
    two), the axis when one axis holds >= 75 %, the strain region, and "rigid rotation about the shoulder" when
    that test passes.
    """
    full = model.expand(modes.shapes, condition)
    names = model.region_names
    shares, x_share, strain_shares = _energy_shares(model, params, full)
    segments = sorted({model.regions[r].segment for r in names})
    seg_shares = np.zeros((len(segments), len(modes)))
    np.add.at(seg_shares, np.array([segments.index(model.regions[r].segment) for r in names]), shares)
    rigid = _rigid_rotation(model, params, full, rigid_threshold, centre_tolerance)
    out = []
    for k in range(len(modes)):
        r_i, s_i = int(np.argmax(shares[:, k])), int(np.argmax(seg_shares[:, k]))
        k_i = int(np.argmax(strain_shares[:, k]))
        axis = "z_h" if x_share[k] > 0.5 else "y_h"
        axis_share = float(max(x_share[k], 1 - x_share[k]))
        big = [segments[j] for j in np.argsort(-seg_shares[:, k]) if seg_shares[j, k] >= 0.25]
        words = "All parts" if len(big) > 2 else " and ".join(s.replace("_", " ") for s in big) or segments[s_i]
        words = words[0].upper() + words[1:] + (f" ({axis}-axis)" if axis_share >= 0.75 else "")
        words += f"; deforms most in {names[k_i].replace('_', ' ')}"
        if rigid[k][0]:
            words = "Rigid rotation about the shoulder; " + words
        out.append(ModeDescription(region=names[r_i], region_share=float(shares[r_i, k]), segment=segments[s_i],
                                   segment_share=float(seg_shares[s_i, k]), axis=axis, axis_share=axis_share,
                                   rigid_rotation=rigid[k][0], rigid_fit=rigid[k][1], strain_region=names[k_i],
                                   strain_share=float(strain_shares[k_i, k]), remark=words))
    return out


def _energy_shares(model, params, full: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per region: kinetic-energy shares (n_regions, n_modes), the x share of the kinetic energy (n_modes,) and
    strain-energy shares (they sum to one per mode)."""
    E, rho = model.weights(params)
    unit = model.unit_matrices(params)
    xdofs = model.components[0]
    energy = np.empty((len(unit.regions), full.shape[1]))
    energy_x = np.zeros(full.shape[1])
    for i in range(len(unit.regions)):
        Mf = (unit.M_region(i) * rho[i]) @ full
        energy[i] = np.einsum("ik,ik->k", full, Mf)
        energy_x += np.einsum("ik,ik->k", full[xdofs], Mf[xdofs])
    total = energy.sum(axis=0)
    # Strain energy E_r phi^T K_r phi sums to lambda: where the mode deforms ("highest at" in the paper).
    strain = np.array([E[i] * np.einsum("ik,ik->k", full, unit.K_region(i) @ full) for i in range(len(E))])
    return energy / total, energy_x / total, strain / strain.sum(axis=0)


def _rigid_rotation(model, params, full: np.ndarray, threshold: float, centre_tolerance: float
                    ) -> list[tuple[bool, float]]:
    """Per mode: whether the arm (every region but the trunk) moves as a rigid rotation about the shoulder, and the
    share of its kinetic energy the mass-weighted rigid-body fit carries."""
    _, rho = model.weights(params)
    unit = model.unit_matrices(params)
    arm = [i for i, r in enumerate(model.region_names) if model.regions[r].segment != "trunk"]
    M_arm = sum(unit.M_region(i) * rho[i] for i in arm)
    xs, ys = model.layout.shoulder_point
    loc = model.basis.doflocs
    xdofs, ydofs = model.components
    basis_rb = np.zeros((model.basis.N, 3))
    basis_rb[xdofs, 0] = 1.0
    basis_rb[ydofs, 1] = 1.0
    basis_rb[xdofs, 2] = -(loc[1] - ys)[xdofs]
    basis_rb[ydofs, 2] = (loc[0] - xs)[ydofs]
    G = basis_rb.T @ (M_arm @ basis_rb)
    palm = np.mean(np.array(model.layout.palm_edge), axis=0) - (xs, ys)
    lever = float(np.hypot(*palm))
    out = []
    for k in range(full.shape[1]):
        Mphi = M_arm @ full[:, k]
        e_arm = float(full[:, k] @ Mphi)
        c = np.linalg.solve(G, basis_rb.T @ Mphi)
        fit = float(c @ G @ c) / e_arm if e_arm > 0 else 0.0
        t_norm = float(np.hypot(c[0], c[1]))
        tip = float(np.hypot(c[0] - c[2] * palm[1], c[1] + c[2] * palm[0]))
        out.append((bool(fit >= threshold and t_norm <= centre_tolerance * max(tip, 1e-300)
                         and abs(c[2]) * lever > 0), fit))
    return out
