"""Driving-point response of the FE arm: the force the handle needs to move the hand, and where its power goes.

Problem
-------
The handle moves the palm contact edge ``b`` harmonically along a hand axis, ``u_b = r U e^{iwt}``
(:func:`~handarm.fem.base_excitation.palm_partition`, ``r`` the drive direction on each contact DOF; held grip:
the palm follows the handle rigidly, as in an impedance rig). With the dynamic stiffness

    D(w) = (1 + i eta) K - w^2 M + i w C,    C = alpha M + beta K + sum_d C_d,

(Rayleigh damping, an added hysteretic loss factor ``eta`` of the tissue, and discrete dashpots ``C_d``), the free
DOFs solve ``D_FF u_F = -D_Fb r U`` and the handle supplies the driving force (along the drive)

    F = r^T (D_bF u_F + D_bb r U).

ISO 10068 reports the driving-point mechanical impedance ``Z = F / v`` (``v = i w U``) and the apparent mass
``F / a`` (``a = -w^2 U``).

Power
-----
The time-averaged power dissipated in a region ``j`` is ``P_j = w/2 [(eta + w beta) u^H K_j u + w alpha u^H M_j u]``
(and ``w^2/2 u^H C_d u`` in a dashpot) for a peak displacement amplitude; since ``u^H D u = conj(U) F`` on the
solution, their sum is the input power ``Re(F conj(v)) / 2``: the identity the tests check. Everything is stated
per unit *rms* handle acceleration (W per (m/s^2)^2; multiply by the squared rms acceleration), i.e. the input
power is ``Re(Z) / w^2``.

Solvers
-------
- ``direct``: a sparse complex LU of ``D_FF`` per frequency; exact.
- ``modal``: a Galerkin projection on ``W = [psi, V]``: the static constraint mode ``psi`` (``-K_FF^-1 K_Fb r`` on
  ``F``, ``r`` on ``b``) and ``V`` = the normal modes of the ``F`` partition up to ``cutoff_factor x fmax``, the
  Krylov vectors of the inertial load ``K_FF^-1 L, (K_FF^-1 M_FF) K_FF^-1 L, ...`` (modal truncation
  augmentation, as in :mod:`handarm.fem.harmonic`) and the static attachment vectors of the dashpot DOFs. The
  projected region matrices leave a dense quadratic pencil of a few hundred unknowns, swept over all frequencies
  by one eigensolution of its linearisation (:mod:`handarm.fem.quadratic`), and the power identity holds exactly
  on the projection too (``F = psi^T D W c``). Within 0.5 % of ``direct`` (tests).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from handarm.core.errors import ParameterError
from handarm.fem.base_excitation import PalmPartition, enforced_motion, palm_partition
from handarm.fem.harmonic import default_damping
from handarm.fem.modal import modes_up_to
from handarm.fem.quadratic import Sweep, direct
from handarm.fem.reduced_modal import project
from handarm.fem.system import LinearSystem, Rayleigh

#: Drive axes of the in-plane arm (ISO 5349-1): z_h normal to the handle, y_h along it. The out-of-plane arm
#: (:class:`~handarm.fem.plate.PlateArm`) is driven along x_h, its ``drive_axes``.
DRIVE_AXES = ("z", "y")
SOLVERS = ("modal", "direct")
#: Fewer frequencies than this, or than half the basis, are solved one by one (then the cheaper); more use the
#: drive's eigen-sweep of the damping model (:class:`~handarm.fem.quadratic.Sweep`, built on the first such request
#: and kept). One path per request size, whatever was asked before: the same call gives the same numbers.
SWEEP_MIN = 8
#: Eigen-sweeps a projected drive keeps (a loss-factor grid of the biodynamic protocol, visited twice, fits).
SWEEPS_KEPT = 10


@dataclass(frozen=True)
class DrivingPoint:
    """Driving-point response on ``frequencies_hz`` for a drive along hand axis ``axis``.

    ``force``: driving force per unit handle displacement (N/m, complex); ``power`` and ``strain_energy``:
    ``name -> (n_f,)`` time-averaged power dissipated (W) and strain energy stored (J) per unit rms handle
    acceleration squared, one entry per region and per dashpot (``dashpot:<name>``).
    """

    frequencies_hz: np.ndarray
    axis: str
    force: np.ndarray
    power: Mapping[str, np.ndarray] = field(default_factory=dict)
    strain_energy: Mapping[str, np.ndarray] = field(default_factory=dict)

    @property
    def omega(self) -> np.ndarray:
        return 2 * np.pi * self.frequencies_hz

    @property
    def impedance(self) -> np.ndarray:
        """Mechanical impedance ``F / v`` (N s/m)."""
        return self.force / (1j * self.omega)

    @property
    def apparent_mass(self) -> np.ndarray:
        """Apparent mass ``F / a`` (kg)."""
        return self.force / (-self.omega**2)

    @property
    def input_power(self) -> np.ndarray:
        """Power the handle puts in per unit rms acceleration squared, ``Re(Z) / w^2`` (W per (m/s^2)^2)."""
        return self.impedance.real / self.omega**2


@dataclass(frozen=True)
class _Terms:
    """The damping model: Rayleigh, a hysteretic loss factor per region (a complex modulus ``E (1 + i eta_r)``),
    named discrete dashpots (full ``N x N`` matrices)."""

    rayleigh: Rayleigh
    eta: Mapping[str, float]
    dashpots: Mapping[str, sp.spmatrix]

    def loss(self, region: str) -> float:
        return self.eta.get(region, self.eta.get("*", 0.0))

    def dynamic(self, w: float, K, M, C_d, K_eta):
        """``D(w)`` from total ``K``, ``M``, the summed dashpot matrix and ``K_eta = sum_r eta_r K_r``."""
        a, b = self.rayleigh.alpha, self.rayleigh.beta
        return (1 + 1j * w * b) * K + 1j * K_eta + (-(w**2) + 1j * w * a) * M + 1j * w * C_d

    def region_power(self, w, uKu, uMu, region: str) -> np.ndarray:
        """Power (peak amplitude) dissipated by the Rayleigh and loss-factor terms of a region."""
        return 0.5 * w * ((self.loss(region) + w * self.rayleigh.beta) * uKu + w * self.rayleigh.alpha * uMu)

    def lossy(self, parts: Mapping):
        """``K_eta`` from the region stiffness matrices ``parts`` (region -> K) and the loss factors."""
        return sum((self.loss(r) * K for r, K in parts.items() if self.loss(r)), 0 * next(iter(parts.values())))


def _terms(damping, eta, dashpots, n) -> _Terms:
    loss = dict(eta) if isinstance(eta, Mapping) else {"*": eta}
    for region, v in loss.items():
        if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or v < 0:
            raise ParameterError("eta", f"loss factor of {region!r} must be finite and >= 0, got {v!r}")
    dashpots = dict(dashpots or {})
    for name, C in dashpots.items():
        if C.shape != (n, n):
            raise ParameterError("dashpots", f"dashpot {name!r} has shape {C.shape}, the model has {n} DOFs")
    return _Terms(damping or default_damping(), {k: float(v) for k, v in loss.items()},
                  {k: sp.csr_matrix(v) for k, v in dashpots.items()})


def _quad(c: np.ndarray, A) -> np.ndarray:
    """``c_f^H A c_f`` (real part) for each row ``c_f`` of ``c``. ``A`` is real symmetric (a region's stiffness or
    mass, a dashpot), so the real and imaginary parts of ``c`` contribute apart: two real products, not one complex
    (half the work)."""
    if sp.issparse(A):
        return np.einsum("fi,fi->f", c.conj(), np.asarray(c @ A.T)).real
    x = np.concatenate([c.real, c.imag])
    q = np.einsum("fi,fi->f", x, x @ A)
    return q[: c.shape[0]] + q[c.shape[0]:]


def _direct(model, K, M, parts, part: PalmPartition, t: _Terms, f: np.ndarray):
    N = model.basis.N
    C_d = sum(t.dashpots.values(), sp.csr_matrix((N, N)))
    K_eta = t.lossy({r: Kj for r, (Kj, _) in parts.items()})
    Fi, b = part.free, part.palm
    ub = np.zeros(N)
    ub[b] = part.r
    force, rows = np.empty(f.size, complex), []
    for i, w in enumerate(2 * np.pi * f):
        D = t.dynamic(w, K, M, C_d, K_eta).tocsr()
        u = ub.astype(complex)
        u[Fi] = spla.splu(D[Fi][:, Fi].tocsc()).solve(-(D[Fi][:, b] @ part.r))
        force[i] = part.r @ (D[b] @ u)
        rows.append(u)
    return force, np.array(rows), parts


def _ritz_basis(K, M, part: PalmPartition, t: _Terms, fmax: float, cutoff_factor: float, n_krylov: int,
                cache: dict, K_loss=None) -> np.ndarray:
    """``W = [psi, V]`` on all DOFs (module docstring); the factor of ``K_FF`` and the normal modes are shared
    through ``cache`` by drives with the same free DOFs (a held palm: z_h and y_h). ``K_loss``: the stiffness
    whose loss factor is set (``sum_r eta_r K_r``): a local complex modulus couples the real modes, and each basis
    vector ``v`` gets its first-order correction ``K_FF^-1 (K_loss v)_F`` (``psi`` included: the constraint mode
    of ``K + i K_loss`` is not ``psi``)."""
    Fi, b, N = part.free, part.palm, K.shape[0]
    key = (Fi.tobytes(), cutoff_factor * fmax)
    em = enforced_motion(K, M, part, lu=cache[key][0] if key in cache else None)
    if key not in cache:
        cache[key] = em.lu, modes_up_to(LinearSystem(M=em.MFF, K=em.KFF), cutoff_factor * fmax)
    modes = cache[key][1]
    cols, v = [modes.shapes], em.lu.solve(em.L)
    for _ in range(int(n_krylov)):
        cols.append(v[:, None])
        v = em.lu.solve(em.MFF @ v)
    if K_loss is not None:  # the loss's load on every vector so far: the first-order correction of each
        psi_full = np.zeros(N)
        psi_full[Fi], psi_full[b] = em.psi, part.r
        Kl = sp.csr_matrix(K_loss)
        Kl_FF = Kl[Fi][:, Fi]
        first = em.lu.solve(np.asarray(Kl_FF @ np.hstack(cols)))
        cols.append(em.lu.solve(np.asarray(Kl @ psi_full)[Fi])[:, None])
        cols += [first, em.lu.solve(np.asarray(Kl_FF @ first))]  # and its second order
    for C in t.dashpots.values():  # static attachment vectors of every DOF a dashpot touches
        C = sp.csr_matrix(C)
        touched = np.unique(C.nonzero()[0])
        loc = part.index(N)[touched]
        if (loc < 0).any():
            raise ParameterError("dashpots", "a dashpot acts on a prescribed or clamped DOF")
        E = np.zeros((Fi.size, touched.size))
        E[loc, np.arange(touched.size)] = 1.0
        cols.append(em.lu.solve(E))
    V = np.hstack(cols)
    V, R = np.linalg.qr(V / np.linalg.norm(V, axis=0))
    V = V[:, np.abs(np.diag(R)) > 1e-10]
    W = np.zeros((N, 1 + V.shape[1]))
    W[Fi, 0], W[b, 0], W[Fi, 1:] = em.psi, part.r, V
    return W


def driven(A: tuple[np.ndarray, ...], w: np.ndarray, solve) -> tuple[np.ndarray, np.ndarray]:
    """Force per unit palm displacement and the coordinates ``c = [1, q]`` of a projected drive's pencil ``A``
    (:meth:`ProjectedDrive.pencil`; its first coordinate the prescribed palm motion) at ``w`` (rad/s), the rest
    solved by ``solve(A_inner, b, w)`` (:func:`~handarm.fem.quadratic.direct` or a
    :class:`~handarm.fem.quadratic.Sweep`'s)."""
    c = np.ones((w.size, A[0].shape[0]), complex)
    c[:, 1:] = solve(tuple(X[1:, 1:] for X in A), tuple(-X[1:, 0] for X in A), w)
    return c @ A[0][0] + w * (c @ A[1][0]) + w**2 * (c @ A[2][0]), c


@dataclass(frozen=True)
class ProjectedDrive:
    """One drive's arm on its Ritz basis ``W = [psi, V]``: the region and dashpot matrices projected once, so that a
    new damping model (Rayleigh, loss factors, dashpots' sizes) costs one dense eigensolution of a few hundred
    unknowns for the whole sweep (:class:`handarm.fem.quadratic.Sweep`, kept per damping model).

    ``regions``: region -> (K_w, M_w); ``dashpots``: name -> C_w (dense, on the basis); ``outputs``: the basis's
    rows at named DOFs (:meth:`response`)."""

    axis: str
    frequency_max_hz: float
    regions: Mapping[str, tuple[np.ndarray, np.ndarray]]
    dashpots: Mapping[str, np.ndarray]
    outputs: Mapping[str, np.ndarray] = field(default_factory=dict)
    #: damping model -> its :class:`~handarm.fem.quadratic.Sweep`, the most recent last (:data:`SWEEPS_KEPT`)
    _sweeps: dict = field(default_factory=dict, repr=False, compare=False)

    def solve(self, f_hz, damping: Rayleigh | None = None, eta: float | Mapping[str, float] = 0.0):
        """Force per unit handle displacement and the reduced coordinates ``c = [1, q]`` on ``f_hz``."""
        f = np.asarray(f_hz, float)
        if f.size and f.max() > self.frequency_max_hz * (1 + 1e-9):
            raise ParameterError("frequencies", f"{f.max():g} Hz lies above the basis's {self.frequency_max_hz:g}")
        key, A = self.pencil(damping, eta)
        if f.size < max(SWEEP_MIN, A[0].shape[0] // 2):
            return driven(A, 2 * np.pi * f, direct)

        def kept(inner, load, w):  # one eigensolution per damping model, kept: a fit asks for one again and again
            sweep = self._sweeps.pop(key, None) or Sweep.of(inner, load)
            self._sweeps[key] = sweep
            while len(self._sweeps) > SWEEPS_KEPT:
                self._sweeps.pop(next(iter(self._sweeps)))
            return sweep.solve(w)

        return driven(A, 2 * np.pi * f, kept)

    def pencil(self, damping: Rayleigh | None = None, eta: float | Mapping[str, float] = 0.0):
        """The damping model's key and ``(A0, A1, A2)`` of ``D(w) = A0 + w A1 + w^2 A2`` on the basis
        (:meth:`_Terms.dynamic`: ``A0 = K + i K_eta``, ``A1 = i C``, ``A2 = -M``); the first coordinate is the
        prescribed palm motion, the rest are solved (:mod:`handarm.fem.quadratic`)."""
        t = _terms(damping, eta, {}, 0)
        K, M, C_d = self._totals
        K_eta = t.lossy({r: k for r, (k, _) in self.regions.items()})
        a, b = t.rayleigh.alpha, t.rayleigh.beta
        key = (a, b, tuple(sorted(t.eta.items())))
        return key, (K + 1j * K_eta, 1j * (b * K + a * M + C_d), -M.astype(complex))

    @functools.cached_property
    def _totals(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The projected total stiffness, mass and dashpot matrices (fixed once projected)."""
        K = sum(k for k, _ in self.regions.values())
        return K, sum(m for _, m in self.regions.values()), sum(self.dashpots.values(), np.zeros_like(K))

    def impedance(self, f_hz, damping: Rayleigh | None = None, eta: float | Mapping[str, float] = 0.0):
        """``Z = F / v`` (N s/m) on ``f_hz``."""
        f = np.asarray(f_hz, float)
        return self.solve(f, damping, eta)[0] / (2j * np.pi * f)

    def response(self, f_hz, damping: Rayleigh | None = None, eta: float | Mapping[str, float] = 0.0):
        """Impedance ``Z`` (N s/m) and the displacement of each output DOF per unit palm displacement
        (``(n_f, n_outputs)``, in :attr:`outputs`' order)."""
        f = np.asarray(f_hz, float)
        force, c = self.solve(f, damping, eta)
        rows = np.array(list(self.outputs.values())) if self.outputs else np.zeros((0, c.shape[1]))
        return force / (2j * np.pi * f), c @ rows.T


def _project(W: np.ndarray, parts, t: _Terms, axis: str, fmax: float, outputs=None) -> ProjectedDrive:
    return ProjectedDrive(axis, fmax, {k: (project(K, W), project(M, W)) for k, (K, M) in parts.items()},
                          {k: project(C, W) for k, C in t.dashpots.items()},
                          {name: W[dof].copy() for name, dof in (outputs or {}).items()})


def _require_clamped(grip: str) -> None:
    if grip == "contact":
        raise ParameterError("grip", "the driving point is the palm clamped in the handle (held or free_y); with "
                             "the compliant contact the handle force is the springs' (handarm.fem.contact)")


def _regions(model, params):
    """Each region's stiffness and mass under ``params`` (region -> (K_r, M_r), full DOFs) and their totals."""
    unit = model.unit_matrices(params)
    E, rho = model.weights(params)
    parts = {r: (E[i] * unit.K_region(i), rho[i] * unit.M_region(i)) for i, r in enumerate(model.region_names)}
    return (parts, *unit.combine(E, rho))


def _partition(model, condition: str, grip: str, axis: str) -> PalmPartition:
    """The prescribed and free DOFs of a drive: the grip's out of plane (x_h), the palm edge in plane."""
    if axis not in DRIVE_AXES:
        return model.grip_partition(condition)
    return palm_partition(model, condition, grip, direction=model.layout.hand_axes()[axis])


def driving_points(model, params, condition: str, f_hz, *, axes=DRIVE_AXES, grip: str = "held",
                   damping: Rayleigh | None = None, eta: float | Mapping[str, float] = 0.0,
                   dashpots: Mapping[str, sp.spmatrix] | None = None, solver: str = "modal",
                   cutoff_factor: float = 1.5, n_krylov: int = 6) -> dict[str, DrivingPoint]:
    """Driving-point force, impedance and per-region absorbed power of ``model`` under ``params`` and
    ``condition``, for the handle moving the palm along each hand axis of ``axes`` (module docstring).
    ``model``: an :class:`~handarm.fem.model.ArmModel` (z_h, y_h) or a :class:`~handarm.fem.plate.PlateArm`
    (x_h: the grip holds the palm along x_h whatever ``grip``, which frees y_h only).

    Parameters
    ----------
    f_hz
        Frequencies (Hz), positive.
    axes
        Drive axes (:data:`DRIVE_AXES`); with a held palm they share one set of normal modes.
    damping, eta, dashpots
        Rayleigh coefficients (default :func:`~handarm.fem.harmonic.default_damping`), a hysteretic loss factor
        (one for every region, or region -> loss factor, ``"*"`` for the rest), and named discrete dashpot
        matrices (``N x N``, on free DOFs).
    solver
        ``"modal"`` (default) or ``"direct"``.
    """
    f = np.asarray(f_hz, float).ravel()
    if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ParameterError("frequencies", "must be a non-empty array of positive frequencies")
    _require_clamped(grip)
    known = getattr(model, "drive_axes", DRIVE_AXES)
    for axis in axes:
        if axis not in known:
            raise ParameterError("axis", f"unknown drive axis {axis!r} for this model; known: {', '.join(known)}")
    if solver not in SOLVERS:
        raise ParameterError("solver", f"unknown solver {solver!r}; known: {', '.join(SOLVERS)}")
    parts, K, M = _regions(model, params)
    t = _terms(damping, eta, dashpots, model.basis.N)
    proportional = len({t.loss(r) for r in parts}) == 1  # one loss factor everywhere: the real modes are exact
    K_loss = None if proportional else t.lossy({r: Kj for r, (Kj, _) in parts.items()})
    w, cache, out = 2 * np.pi * f, {}, {}
    for axis in axes:
        part = _partition(model, condition, grip, axis)
        if solver == "direct":
            force, c, proj = _direct(model, K, M, parts, part, t, f)
            Cw = t.dashpots
        else:
            W = _ritz_basis(K, M, part, t, float(f.max()), cutoff_factor, n_krylov, cache, K_loss)
            pd = _project(W, parts, t, axis, float(f.max()))
            force, c = pd.solve(f, t.rayleigh, t.eta)
            proj, Cw = pd.regions, pd.dashpots
        scale = 2 / w**4  # peak displacement amplitude 1 -> unit rms acceleration
        uKu = {r: _quad(c, Kj) for r, (Kj, _) in proj.items()}
        power = {r: scale * t.region_power(w, uKu[r], _quad(c, Mj), r) for r, (_, Mj) in proj.items()}
        power.update({f"dashpot:{k}": scale * 0.5 * w**2 * _quad(c, C) for k, C in Cw.items()})
        energy = {r: scale * 0.25 * uKu[r] for r in proj}
        out[axis] = DrivingPoint(f, axis, force, power, energy)
    return out


def drive_projections(model, params, condition: str, fmax_hz: float, *, axes=DRIVE_AXES, grip: str = "held",
                      cutoff_factor: float = 1.5, n_krylov: int = 6,
                      outputs: Mapping[str, int] | None = None, lossy=()) -> dict[str, ProjectedDrive]:
    """Each drive's arm projected on its Ritz basis for frequencies up to ``fmax_hz`` (:class:`ProjectedDrive`):
    solved once, evaluated under any damping model. ``model``: an :class:`~handarm.fem.model.ArmModel` (z_h, y_h)
    or a :class:`~handarm.fem.plate.PlateArm` (x_h); ``outputs``: name -> DOF whose motion :meth:`ProjectedDrive.
    response` gives (e.g. the sensor channels); ``lossy``: the regions that will share one loss factor (the basis
    holds the first-order corrections of their complex modulus, so any common loss factor of theirs is evaluated
    accurately; another split of losses is first-order only)."""
    _require_clamped(grip)
    parts, K, M = _regions(model, params)
    t, cache, out = _terms(None, 0.0, {}, model.basis.N), {}, {}
    K_loss = sum((parts[r][0] for r in lossy), sp.csr_matrix(K.shape)) if lossy else None
    for axis in axes:
        part = _partition(model, condition, grip, axis)
        W = _ritz_basis(K, M, part, t, float(fmax_hz), cutoff_factor, n_krylov, cache, K_loss)
        out[axis] = _project(W, parts, t, axis, float(fmax_hz), outputs)
    return out


def driving_point(model, params, condition: str, f_hz, *, axis: str = "z", **kw) -> DrivingPoint:
    """:func:`driving_points` for one drive axis."""
    return driving_points(model, params, condition, f_hz, axes=(axis,), **kw)[axis]
