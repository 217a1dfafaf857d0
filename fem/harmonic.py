"""Harmonic response of a :class:`~handarm.fem.system.LinearSystem`: Rayleigh damping and two FRF solvers.

``(K - w^2 M + i w C) X(w) = F``, read at the system's outputs.

- ``direct``: one sparse complex LU (SuperLU) per frequency; exact, no truncation; cost per frequency constant.
- ``modal``: modal superposition over the modes up to ``cutoff_factor x fmax``, augmented by the static
  response of the truncated modes. The retained modes ``Phi`` are extended by ``n_krylov`` Krylov vectors of
  the load, ``K^-1 F, (K^-1 M) K^-1 F, ...``, made M-orthogonal to ``Phi`` (modal truncation augmentation;
  Dickens, Nakagawa & Wittbrodt, Comput. Struct. 62, 1997). The first is exactly the static residual
  correction ``(K^-1 - Phi Lambda^-1 Phi^T) F``; the others carry the truncated modes' mass and damping to
  higher order in ``(w / w_cut)^2``. The pencil projected on ``V = [Phi, krylov]`` is diagonalised (a few dozen
  DOFs), and since Rayleigh damping stays proportional on any basis, the FRF is a closed-form sum over the
  reduced modes with their exact damping ``zeta = alpha / (2 w) + beta w / 2``: vectorised over frequencies.
  One real factorisation of K serves all Krylov vectors.

Rayleigh coefficients come from two (frequency, damping ratio) pairs exactly (:func:`rayleigh_from_pairs`) or from
many by non-negative least squares (:func:`rayleigh_fit`), as the paper took them from measured half-power
damping and OMA.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.optimize as so
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from tqdm import tqdm

from handarm.core.errors import ParameterError
from handarm.fem.modal import Modes, modal_analysis, modes_up_to
from handarm.fem.system import FlooredRayleigh, LinearSystem, Rayleigh

#: Default damping: zeta = 0.12 at 12 Hz and 0.08 at 250 Hz. Hand-arm resonances measured by transmissibility
#: are heavily damped (half-power ratios of ~0.1-0.3 at the low-frequency arm modes and lower at the hand modes,
#: Adewusi et al. 2010, J Sound Vib 329:2953); the paper derived its Rayleigh pair from such half-power and OMA
#: estimates without publishing them. These two pairs are representative values, to be replaced by the
#: measurement side's estimates (``rayleigh_fit`` on OMA modes).
DEFAULT_DAMPING_PAIRS = ((12.0, 0.12), (250.0, 0.08))


def _check_pairs(f: np.ndarray, zeta: np.ndarray) -> None:
    if f.size != zeta.size or f.size < 2:
        raise ParameterError("damping_pairs", "need at least two (frequency, damping ratio) pairs of equal length")
    if not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ParameterError("frequency_hz", f"damping frequencies must be positive, got {f.tolist()}")
    if not np.all(np.isfinite(zeta)) or np.any(zeta < 0):
        raise ParameterError("damping_ratio", f"damping ratios must be >= 0, got {zeta.tolist()}")


def rayleigh_from_pairs(f1: float, zeta1: float, f2: float, zeta2: float) -> Rayleigh:
    """Rayleigh coefficients reproducing two (frequency in Hz, damping ratio) pairs exactly.

    ``alpha = 2 w1 w2 (zeta1 w2 - zeta2 w1) / (w2^2 - w1^2)``, ``beta = 2 (zeta2 w2 - zeta1 w1) / (w2^2 - w1^2)``.
    """
    f = np.array([f1, f2], float)
    z = np.array([zeta1, zeta2], float)
    _check_pairs(f, z)
    if f1 == f2:
        raise ParameterError("frequency_hz", "the two damping frequencies must differ")
    w1, w2 = 2 * np.pi * f
    alpha = 2 * w1 * w2 * (zeta1 * w2 - zeta2 * w1) / (w2**2 - w1**2)
    beta = 2 * (zeta2 * w2 - zeta1 * w1) / (w2**2 - w1**2)
    if alpha < 0 or beta < 0:
        raise ParameterError("damping_ratio", f"pairs {list(zip(f, z))} need a negative Rayleigh coefficient "
                                              f"(alpha={alpha:.3g}, beta={beta:.3g}); use rayleigh_fit instead")
    return Rayleigh(float(alpha), float(beta))


def rayleigh_fit(f_hz, zeta) -> Rayleigh:
    """Non-negative least-squares Rayleigh fit ``zeta_i ~ alpha / (2 w_i) + beta w_i / 2`` to many pairs."""
    f = np.asarray(f_hz, float).ravel()
    z = np.asarray(zeta, float).ravel()
    _check_pairs(f, z)
    w = 2 * np.pi * f
    A = np.c_[1 / (2 * w), w / 2]
    scale = np.abs(A).max(axis=0)
    coef, _ = so.nnls(A / scale, z)
    return Rayleigh(float(coef[0] / scale[0]), float(coef[1] / scale[1]))


def default_damping() -> Rayleigh:
    (f1, z1), (f2, z2) = DEFAULT_DAMPING_PAIRS
    return rayleigh_from_pairs(f1, z1, f2, z2)


def floored_damping(zeta: float | None, cap_zeta: float | None = None) -> FlooredRayleigh:
    """:func:`default_damping` with the modes below its lower pair frequency at damping ratio ``zeta`` (``None``:
    Rayleigh's there) and, given ``cap_zeta``, those above its upper pair frequency at most at ``cap_zeta``
    (:class:`~handarm.fem.system.FlooredRayleigh`)."""
    d = default_damping()
    (f_low, _), (f_high, _) = DEFAULT_DAMPING_PAIRS
    floor = {} if zeta is None else {"floor_hz": f_low, "floor_zeta": float(zeta)}
    cap = {} if cap_zeta is None else {"cap_hz": f_high, "cap_zeta": float(cap_zeta)}
    return FlooredRayleigh(d.alpha, d.beta, **floor, **cap)


def damping_floor_and_cap(d) -> tuple[float | None, float | None]:
    """The floor's and the cap's damping ratios of a damping (``None`` for each it lacks): what
    :func:`floored_damping` was given."""
    if not isinstance(d, FlooredRayleigh):
        return None, None
    return (d.floor_zeta if d.floor_hz > 0 else None), (d.cap_zeta if np.isfinite(d.cap_hz) else None)


def frequency_grid(fmin: float = 1.0, fmax: float = 500.0, n: int = 1000) -> np.ndarray:
    """Log-spaced frequencies (Hz); checks the band."""
    for name, v in (("fmin", fmin), ("fmax", fmax)):
        if not np.isfinite(v) or v <= 0:
            raise ParameterError(name, f"must be a positive frequency, got {v!r}")
    if fmin >= fmax:
        raise ParameterError("band", f"fmin ({fmin}) must be below fmax ({fmax})")
    if int(n) != n or n < 2:
        raise ParameterError("n", f"need at least 2 frequencies, got {n!r}")
    return np.geomspace(fmin, fmax, int(n))


@dataclass(frozen=True)
class FRF:
    """Complex displacement per unit input at each output: ``H[i_f, i_out]`` (m/N)."""

    frequencies_hz: np.ndarray
    outputs: tuple[str, ...]
    H: np.ndarray

    def column(self, name: str) -> np.ndarray:
        if name not in self.outputs:
            raise ParameterError("probe", f"unknown probe {name!r}; known: {', '.join(self.outputs)}")
        return self.H[:, self.outputs.index(name)]

    def acceleration(self) -> np.ndarray:
        """Accelerance ``-w^2 H`` (m/s^2 per N)."""
        w = 2 * np.pi * self.frequencies_hz
        return -(w**2)[:, None] * self.H


def _checked(system: LinearSystem, f: np.ndarray, input_name: str, outputs) -> tuple[np.ndarray, list, np.ndarray]:
    f = np.asarray(f, float).ravel()
    if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ParameterError("frequencies", "must be a non-empty array of positive frequencies")
    names = list(system.outputs) if outputs is None else list(outputs)
    S = system.output_matrix(names)
    return f, names, S


def direct_frf(system: LinearSystem, f_hz, input_name: str, outputs=None, *, progress: bool = False) -> FRF:
    """Exact FRF: a sparse complex solve of ``(K - w^2 M + i w C) X = F`` per frequency."""
    return direct_frfs(system, f_hz, (input_name,), outputs, progress=progress)[input_name]


def direct_frfs(system: LinearSystem, f_hz, inputs, outputs=None, *, progress: bool = False) -> dict[str, FRF]:
    """:func:`direct_frf` for several inputs (``name -> FRF``): one factorisation per frequency serves them all
    (each costs a second or more on the pipeline's mesh; the solves are cheap)."""
    inputs = (inputs,) if isinstance(inputs, str) else tuple(inputs)
    if not inputs:
        raise ParameterError("inputs", "need at least one input name")
    f, names, S = _checked(system, f_hz, inputs[0], outputs)
    F = np.column_stack([system.input_vector(name) for name in inputs]).astype(complex)
    K = sp.csc_matrix(system.K)
    M = sp.csc_matrix(system.M)
    C = sp.csc_matrix(system.damping_matrix())
    H = np.empty((len(inputs), f.size, len(names)), complex)
    for i, fi in enumerate(tqdm(f, desc="direct FRF", unit="freq", disable=not progress)):
        w = 2 * np.pi * fi
        lu = spla.splu((K - w**2 * M + 1j * w * C).tocsc())
        H[:, i] = (S @ lu.solve(F)).T
    return {name: FRF(f, tuple(names), H[k]) for k, name in enumerate(inputs)}


@dataclass(frozen=True)
class ModalBasis:
    """Reduced modes (retained + Krylov augmentation) of one system and input, for any frequency grid."""

    modes: Modes  # the retained eigenmodes of the full system
    omega: np.ndarray  # frequencies (rad/s) of the reduced modes
    zeta: np.ndarray
    participation: np.ndarray  # psi^T F
    S_psi: np.ndarray  # S psi (n_out, n_reduced)
    outputs: tuple[str, ...]


def modal_basis(system: LinearSystem, input_name: str, outputs=None, *, fmax: float = 500.0,
                cutoff_factor: float = 1.5, n_krylov: int = 6, n_modes: int | None = None,
                modes: Modes | None = None) -> ModalBasis:
    """Modes up to ``cutoff_factor * fmax`` (or ``n_modes``) plus ``n_krylov`` load-dependent Krylov vectors.

    Requires Rayleigh (or no) damping: an explicit non-proportional ``C`` needs :func:`direct_frf`.
    """
    if system.C is not None:
        raise ParameterError("damping", "modal superposition needs Rayleigh damping; use solver='direct'")
    if int(n_krylov) != n_krylov or n_krylov < 1:
        raise ParameterError("n_krylov", f"must be an integer >= 1, got {n_krylov!r}")
    names = list(system.outputs) if outputs is None else list(outputs)
    S = system.output_matrix(names)
    F = system.input_vector(input_name)
    K, M = sp.csc_matrix(system.K), sp.csc_matrix(system.M)
    if modes is None:
        modes = modal_analysis(system, n_modes) if n_modes else modes_up_to(system, cutoff_factor * fmax)
    phi = modes.shapes
    lu = spla.splu(K)
    vecs = [phi]
    v = lu.solve(F)
    for _ in range(int(n_krylov)):
        for _ in range(2):  # M-orthogonalise against everything so far (twice, for round-off)
            for B in vecs:
                v = v - B @ (B.T @ (M @ v))
        norm = np.sqrt(v @ (M @ v))
        if norm <= 1e-14 * np.sqrt(abs(F @ lu.solve(F))) or not np.isfinite(norm):
            break
        v = v / norm
        vecs.append(v[:, None])
        v = lu.solve(M @ v)
    V = np.hstack(vecs)
    Kr = V.T @ (K @ V)
    Mr = V.T @ (M @ V)
    lam, psi_r = sla.eigh(0.5 * (Kr + Kr.T), 0.5 * (Mr + Mr.T))
    psi = V @ psi_r
    omega = np.sqrt(np.maximum(lam, 0.0))
    zeta = (system.damping or Rayleigh()).zeta_omega(omega)
    return ModalBasis(modes, omega, zeta, psi.T @ F, np.asarray(S @ psi), tuple(names))


def modal_frf(basis: ModalBasis, f_hz) -> FRF:
    """FRF by superposition of the reduced modes (vectorised over frequencies)."""
    f = np.asarray(f_hz, float).ravel()
    w = 2 * np.pi * f[:, None]
    wi = basis.omega[None, :]
    denom = wi**2 - w**2 + 2j * basis.zeta[None, :] * wi * w
    H = (basis.participation[None, :] / denom) @ basis.S_psi.T
    return FRF(f, basis.outputs, H)


def harmonic_response(system: LinearSystem, f_hz, input_name: str, outputs=None, *, solver: str = "modal",
                      **kwargs) -> FRF:
    """FRF by ``solver`` = ``"modal"`` (default) or ``"direct"`` (same interface, same result within 0.5 %)."""
    if solver == "direct":
        return direct_frf(system, f_hz, input_name, outputs, **kwargs)
    if solver == "modal":
        f = np.asarray(f_hz, float)
        return modal_frf(modal_basis(system, input_name, outputs, fmax=float(np.max(f)), **kwargs), f)
    raise ParameterError("solver", f"unknown solver {solver!r}; known: modal, direct")
