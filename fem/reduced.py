"""A reduced FE arm for fast what-if evaluations: the base-excited transmissibility of the FE model with small,
physically meaningful modifications (the candidate effects of model-discrepancy diagnosis).

Why a reduced model: a diagnosis fits a dozen candidate effects, each with one to three parameters, each fit
needing tens of evaluations. A full FE eigensolution per evaluation (seconds) would make that minutes per case.
Every modification considered here is linear in a few parameters of the *unit* matrices
(``K = sum E_r K_r``, ``M = sum rho_r M_r``, see :mod:`handarm.fem.model`) or a rank-one addition at a node, so
a Ritz projection onto one fixed basis turns each evaluation into a dense eigenproblem of a few hundred unknowns
(milliseconds).

Formulation (enforced palm motion, :mod:`handarm.fem.base_excitation`): the palm-contact DOFs move with
the handle along z_h (``u_b = r z_h``, y_h held); the free DOFs are ``u = psi z_h + V q`` with ``psi`` the base
model's static constraint mode ``-K_FF^-1 K_Fb r``. The reduced equations at angular frequency w are

    (V^T Z_FF V) q = -V^T (Z_FF psi + Z_Fb r) z_h,    Z = K + i w C - w^2 M,  C = alpha M + beta K,

and a sensor's transmissibility (acceleration ratio = displacement ratio) is ``psi_s + V_s q / z_h``. With the
compliant contact (grip ``contact``, :mod:`handarm.fem.contact`) nothing is prescribed and the contact springs'
coupling is ``V^T Z_c (psi - h)``, ``h`` their far ends' motion. The reduced
pencil is diagonalised once per evaluation; the modal damping is Rayleigh plus an optional constant loss
``eta`` (``zeta_k = alpha / 2 w_k + beta w_k / 2 + eta / 2``; the hysteretic tissue model of frequency-
independent loss, Adams & Askenazi-type structural damping, applied modally).

Basis (Craig-Bampton-like Ritz vectors, Craig & Kurdila, *Fundamentals of Structural Dynamics*, ch. 17):

1. the base condition's normal modes up to ``f_basis`` (:data:`~handarm.fem.reduced_basis.F_BASIS_HZ`, 3x the
   500 Hz analysis band);
2. the static response to the inertial load of the handle's acceleration, ``K_FF^-1 (M_FF psi + M_Fb r)``
   (the mode-acceleration correction of the truncated modes), and attachment vectors ``K_FF^-1 e_d`` at every
   sensor DOF (a point mass or a spring there is then represented exactly in the static limit);
3. for the ``fixed_shoulder`` base, the ``shoulder_motion`` modes up to ``f_basis``, its constraint-mode
   difference and attachment vectors, appended *after* the fixed-shoulder vectors. QR keeps the span of the
   first block, so the fixed-shoulder model is the first block exactly (zero on the clamped trunk), and
   "shoulder motion" (the paper's section 2.1.2 finding) is a candidate that switches the rest on.

Accuracy is tested against full FE eigensolutions with the same modifications (``tests/test_diagnosis.py``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from handarm.core.errors import ParameterError
from handarm.fem.contact import CONTACT_REGIONS
from handarm.fem.finger import Finger, edge_average, palm_forces
from handarm.fem.materials import Parameters
from handarm.fem.mount import Mount, couple_modal
from handarm.fem.reduced_basis import F_DERIVATIVE_HZ, N_STATIONS, BasisData, orthonormal, project_region
from handarm.fem.reduced_points import OffNode
from handarm.fem.system import Rayleigh
from handarm.geometry.sensors import CHANNEL_PROBES, LOCATION_PROBES

#: Eigensolutions a reduced arm keeps (the structural modifications evaluated last).
EIG_CACHE = 8


@dataclass(frozen=True)
class Modification:
    """What is changed with respect to the base model (every field optional).

    ``E_factor`` / ``rho_factor``: region name -> factor on its modulus / density; ``masses`` / ``springs``:
    location -> kg / N/m on both in-plane DOFs of the sensor node (a point mass; a spring to ground);
    ``motion``: switch the shoulder-motion vectors on (only for a ``fixed_shoulder`` base); ``damping``:
    Rayleigh coefficients (``None`` = the model's); ``eta``: added constant loss factor; ``mounts``: location ->
    :class:`~handarm.fem.mount.Mount`, the sensor there on a mount with mass (the location's channels read the
    mount's mass; coupled by receptance, :func:`handarm.fem.mount.couple`); ``segment_masses``: ``(segment,
    fraction, kg)`` point masses on a segment's bone axis (:mod:`handarm.geometry.segments`; the arm must be built
    with that segment in ``segments``); ``segment_mounts``: ``(segment, fraction, Mount)``, a mass on a spring at a
    point of a segment's bone axis (soft tissue wobbling on the bone; no sensor reads it); ``fingers``:
    :class:`~handarm.fem.finger.Finger` s between the handle and the palm's distal edge (the arm must be built with
    ``fingers=True``); ``sensor_shifts``: location -> metres, the sensor there read at a point moved that far along
    its segment (+ towards the proximal end, :func:`handarm.geometry.segments.sensor_line`; the arm must be built
    with ``sensor_lines=True``); ``skin_masses``: ``(segment, along, across, kg)`` point masses anywhere in a
    segment's area (:func:`handarm.geometry.segments.skin_point`; the arm must be built with that segment in
    ``skins``).
    """

    E_factor: dict[str, float] = field(default_factory=dict)
    rho_factor: dict[str, float] = field(default_factory=dict)
    masses: dict[str, float] = field(default_factory=dict)
    springs: dict[str, float] = field(default_factory=dict)
    motion: bool = False
    damping: Rayleigh | None = None
    eta: float = 0.0
    mounts: dict[str, Mount] = field(default_factory=dict)
    segment_masses: tuple[tuple[str, float, float], ...] = ()
    segment_mounts: tuple[tuple[str, float, Mount], ...] = ()
    fingers: tuple[Finger, ...] = ()
    sensor_shifts: dict[str, float] = field(default_factory=dict)
    skin_masses: tuple[tuple[str, float, float, float], ...] = ()

    def key(self) -> tuple:
        """Every field in a hashable form (what a cache of evaluations keys on: two modifications with equal keys
        evaluate the same)."""
        return tuple((f.name, tuple(sorted(v.items())) if isinstance(v, dict) else v)
                     for f in dataclasses.fields(self) for v in (getattr(self, f.name),))


class ReducedArm:
    """The FE arm projected onto a fixed Ritz basis; :meth:`transmissibility` evaluates a :class:`Modification`.

    Parameters
    ----------
    data
        The solved base model (:class:`BasisData`).
    damping
        Base Rayleigh damping.
    regions
        Regions whose stiffness a modification may change a lot: their first-order mode-derivative vectors
        (modes below ``f_derivative``) join the basis.
    segments
        Segments a mass or a sprung mass may sit on: their station vectors join the basis.
    fingers
        Whether fingers may act on the palm's distal edge: the edge's static attachment vectors join the basis.
    sensor_lines
        Whether a response sensor may be read away from its recorded point: the basis and the quasi-static motion
        are kept at points :data:`~handarm.fem.reduced_points.LINE_STEP_M` apart along each sensor's segment
        (:mod:`handarm.fem.reduced_points`).
    skins
        Segments a mass may sit on anywhere in their area: static attachment vectors at a grid of points over the
        area (:meth:`~handarm.fem.reduced_basis.BasisData.skin_vectors`) join the basis, and the basis rows of the
        segment's DOFs are kept, so a mass is read at its exact point (:mod:`handarm.fem.reduced_points`).
    """

    def __init__(self, data: BasisData, damping: Rayleigh, *, regions: tuple[str, ...] = (),
                 segments: tuple[str, ...] = (), f_derivative: float = F_DERIVATIVE_HZ, fingers: bool = False,
                 sensor_lines: bool = False, skins: tuple[str, ...] = ()):
        self.data, self.damping, self.condition = data, damping, data.condition
        self._built_with = (tuple(regions), tuple(segments), f_derivative, fingers, sensor_lines, tuple(skins))
        model = data.model
        for reg in regions:
            if reg not in model.regions:
                raise ParameterError("regions", f"unknown region {reg!r}; known: {list(model.regions)}")
        base = data.blocks[data.condition]
        self.psi = data.embed(data.condition, base.psi)
        first = [data.embed(data.condition, np.column_stack([base.shapes, base.attachments]))]
        first += [data.derivative_vectors(data.condition, reg, f_derivative) for reg in regions
                  if reg != "trunk" or data.condition == "shoulder_motion"]
        first += [data.station_vectors(data.condition, seg) for seg in segments]
        first += [data.skin_vectors(data.condition, seg) for seg in skins]
        first += [data.edge_vectors(data.condition)] if fingers else []
        if data.condition == "fixed_shoulder":
            mb = data.blocks["shoulder_motion"]
            second = [data.embed("shoulder_motion", np.column_stack([mb.shapes, mb.attachments, mb.psi]))]
            second[0][:, -1] -= self.psi  # the extra static motion when the shoulder moves
            second += [data.derivative_vectors("shoulder_motion", reg, f_derivative) for reg in regions]
            second += [data.station_vectors("shoulder_motion", seg) for seg in segments]
            second += [data.skin_vectors("shoulder_motion", seg) for seg in skins]
            second += [data.edge_vectors("shoulder_motion")] if fingers else []
            Q, self.n_fixed = orthonormal(np.column_stack(first + second), n_first=sum(b.shape[1] for b in first))
        else:
            Q, self.n_fixed = orthonormal(np.column_stack(first))
            self.n_fixed = Q.shape[1]
        self.Q = Q
        free, palm, r = data.free, data.palm, data.r
        Qfull = np.zeros((model.basis.N, Q.shape[1]))
        Qfull[free] = Q
        psifull = np.zeros(model.basis.N)
        psifull[free] = self.psi
        psifull[palm] = r
        self.regions = list(model.region_names)
        self.E0, self.rho0 = model.weights(data.params)
        # Projected unit matrices and coupling vectors V^T (Z_FF psi + Z_Fb r) per region (unit E / rho).
        self.Kr = np.array([project_region(Ki, Qfull, Qfull) for Ki in data.region_K])
        self.Mr = np.array([project_region(Mi, Qfull, Qfull) for Mi in data.region_M])
        # a contact spring strains by u - h (its far ends move with the handle, handarm.fem.contact)
        hfull = np.zeros(model.basis.N) if data.handle is None else data.handle
        self.kv = np.array([project_region(Ki, Qfull, psifull - hfull if reg in CONTACT_REGIONS else psifull)
                            for reg, Ki in zip(model.region_names, data.region_K)])
        self.mv = np.array([project_region(Mi, Qfull, psifull) for Mi in data.region_M])
        index = data.index
        self.loc_rows = {loc: [int(index[d]) for d in model.sensor_dofs[p]] for loc, p in LOCATION_PROBES.items()}
        self.outputs = tuple(CHANNEL_PROBES)
        out_rows = [int(index[model.sensor_dofs[p][c]]) for p, c in CHANNEL_PROBES.values()]
        self.Qs, self.psi_s = Q[out_rows], self.psi[out_rows]
        # each segment's stations read from the basis and from the quasi-static motion: (2, N_STATIONS, nQ), (2, N)
        self.station_Q = {seg: np.asarray(data.stations(seg) @ Qfull).reshape(2, N_STATIONS, -1) for seg in segments}
        self.station_psi = {seg: np.asarray(data.stations(seg) @ psifull).reshape(2, N_STATIONS) for seg in segments}
        # the palm's distal edge, where fingers act: its mean motion read from the basis and the quasi-static motion
        W = edge_average(model) if fingers else None
        self.edge_Q, self.edge_psi = (None, None) if W is None else (W.T @ Qfull, W.T @ psifull)
        self.handle_axis = np.asarray(model.layout.hand_axes()["z"], float)
        self.off_node = OffNode(model, Qfull, psifull, sensor_lines=sensor_lines, skins=tuple(skins))
        self._eig_cache: dict = {}

    def scaled_parameters(self, E_factor: dict[str, float], name: str | None = None,
                          rho_factor: dict[str, float] | None = None) -> Parameters:
        """The base parameter set with these modulus (and density) factors as per-region overrides (what a variant
        file records of a modification's ``E_factor`` and ``rho_factor``)."""
        p, rho_factor = self.data.params, rho_factor or {}
        overrides = dict(p.overrides)
        for reg in {**E_factor, **rho_factor}:
            i = self.regions.index(reg)
            overrides[reg] = dataclasses.replace(self.data.model.material(p, reg), E=float(
                self.E0[i] * E_factor.get(reg, 1.0)), rho=float(self.rho0[i] * rho_factor.get(reg, 1.0)))
        return dataclasses.replace(p, overrides=overrides, name=name or p.name)

    def rebased(self, E_factor: dict[str, float]) -> ReducedArm:
        """The same reduced arm with its basis solved again at these modulus factors. Near its basis a reduced arm
        is exact (5e-5 of the resonances on the closed loop's mesh); its first-order derivative vectors carry it
        far, not all the way: the first 500 Hz of resonances are 1.7e-5 from the rebased arm's at a wrist band
        2.4x stiffer and 1e-3 at 11x, the end of the joint range (the closed loop's 12 mm mesh;
        ``tests/test_support.py`` asks for < 1e-4 at 2.4x)."""
        d = self.data
        data = BasisData(d.model, self.scaled_parameters(E_factor), d.condition, d.f_basis, grip=d.grip)
        regions, segments, f_derivative, fingers, lines, skins = self._built_with
        return ReducedArm(data, self.damping, regions=regions, segments=segments, f_derivative=f_derivative,
                          fingers=fingers, sensor_lines=lines, skins=skins)

    def _segment_rows(self, segment: str, fraction: float) -> tuple[np.ndarray, np.ndarray]:
        """``(2, nQ)`` basis rows and ``(2,)`` quasi-static motion at ``fraction`` along ``segment``."""
        if segment not in self.station_Q:
            raise ParameterError("segment_masses", f"segment {segment!r} is not in this reduced arm's segments "
                                 f"{list(self.station_Q)}")
        if not 0.0 <= fraction <= 1.0:
            raise ParameterError("segment_masses", f"fraction along {segment} must be in [0, 1], got {fraction}")
        x = fraction * (N_STATIONS - 1)
        i = min(int(x), N_STATIONS - 2)
        t = x - i
        Q, p = self.station_Q[segment], self.station_psi[segment]
        return (1 - t) * Q[:, i] + t * Q[:, i + 1], (1 - t) * p[:, i] + t * p[:, i + 1]

    def region_factor_array(self, factors: dict[str, float], name: str) -> np.ndarray:
        out = np.ones(len(self.regions))
        for reg, v in factors.items():
            if reg not in self.regions:
                raise ParameterError(name, f"unknown region {reg!r}; known: {self.regions}")
            out[self.regions.index(reg)] = v
        return out

    def pencil(self, mod: Modification) -> tuple[np.ndarray, ...]:
        """Reduced ``K, M`` and coupling vectors ``kv, mv`` of a modification (active columns only)."""
        E = self.E0 * self.region_factor_array(mod.E_factor, "E_factor")
        rho = self.rho0 * self.region_factor_array(mod.rho_factor, "rho_factor")
        K = np.tensordot(E, self.Kr, 1)
        M = np.tensordot(rho, self.Mr, 1)
        kv, mv = E @ self.kv, rho @ self.mv
        for table, A, b in ((mod.springs, K, kv), (mod.masses, M, mv)):
            for loc, v in table.items():
                if loc not in self.loc_rows:
                    raise ParameterError("location", f"unknown location {loc!r}; known: {list(self.loc_rows)}")
                for row in self.loc_rows[loc]:
                    q = self.Q[row]
                    A += v * np.outer(q, q)
                    b += v * q * self.psi[row]
        for segment, fraction, kg in mod.segment_masses:
            q, p = self._segment_rows(segment, float(fraction))
            M += kg * q.T @ q
            mv += kg * q.T @ p
        for segment, along, across, kg in mod.skin_masses:
            q, p = self.off_node.skin_rows(segment, float(along), float(across))
            M += kg * q.T @ q
            mv += kg * q.T @ p
        if mod.motion and self.condition != "fixed_shoulder":
            raise ParameterError("motion", "shoulder motion is already in a shoulder_motion base model")
        n = self.Q.shape[1] if mod.motion else self.n_fixed
        return K[:n, :n], M[:n, :n], kv[:n], mv[:n]

    def _eig(self, mod: Modification) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Eigenvalues, mass-normalised shapes and coupling vectors of a modification's pencil. Damping, loss
        factor and mounts do not enter the pencil, so a fit that varies only those (a strap's or the base's
        Rayleigh parameters, a finite-difference Jacobian column of one) reuses the last few solutions."""
        key = (tuple(sorted(mod.E_factor.items())), tuple(sorted(mod.rho_factor.items())),
               tuple(sorted(mod.masses.items())), tuple(sorted(mod.springs.items())), mod.motion,
               tuple(mod.segment_masses), tuple(mod.skin_masses))  # mounts, fingers: after the eigensolution
        hit = self._eig_cache.pop(key, None)
        if hit is None:
            K, M, kv, mv = self.pencil(mod)
            # divide and conquer (LAPACK sygvd): 10 ms instead of the default sygv's 37 ms at the loop's 264 unknowns
            lam, phi = sla.eigh(K, M, check_finite=False, driver="gvd")
            hit = (lam, phi, kv, mv)
        self._eig_cache[key] = hit  # most recent last
        while len(self._eig_cache) > EIG_CACHE:
            self._eig_cache.pop(next(iter(self._eig_cache)))
        return hit

    def modes(self, mod: Modification) -> tuple[np.ndarray, np.ndarray]:
        """Natural frequencies (Hz) and mass-normalised reduced shapes of a modification."""
        lam, phi, _, _ = self._eig(mod)
        return np.sqrt(np.maximum(lam, 0)) / (2 * np.pi), phi

    def transmissibility(self, mod: Modification, f_hz: np.ndarray, f_max: float | None = None) -> np.ndarray:
        """(n_f, 6) complex transmissibility at the sensor channels :data:`CHANNEL_PROBES`."""
        lam, phi, kv, mv = self._eig(mod)
        w_k = np.sqrt(np.maximum(lam, 1e-12))
        d = mod.damping or self.damping
        zeta = d.zeta_omega(w_k) + mod.eta / 2
        w = 2 * np.pi * np.asarray(f_hz, float)
        # 1 / (lam - w^2 + 2 i zeta w_k w), built in place: this and one matrix product are the whole cost
        inv = np.empty((w.size, lam.size), complex)
        inv.real = lam[None] - (w**2)[:, None]
        inv.imag = np.outer(w, 2 * zeta * w_k)
        np.reciprocal(inv, out=inv)
        # modal forcing per unit handle displacement: -phi^T (kv + i w (alpha mv + beta kv) - w^2 mv)
        gk, gm = phi.T @ kv, phi.T @ mv
        g = (gk, d.beta * gk + d.alpha * gm, gm)

        def modal(P):
            """``sum_k g_k(w) / den_k(w) P[:, k]`` per frequency, for output rows ``P`` (n_out, n_modes):
            the three parts of ``g`` (1, i w, -w^2) as one product with ``inv``."""
            R = inv @ np.vstack([c * P for c in g]).T
            m = P.shape[0]
            return -(R[:, :m] + 1j * w[:, None] * R[:, m:2 * m] - (w**2)[:, None] * R[:, 2 * m:])

        n = phi.shape[0]
        Qs, psi_s = self.off_node.outputs(self.Qs, self.psi_s, mod.sensor_shifts)
        phi_o = Qs[:, :n] @ phi
        T = psi_s[None] + modal(phi_o)
        if not (mod.mounts or mod.segment_mounts or mod.fingers):
            return T
        return self._mounted(T, mod, phi, phi_o, inv, modal, f_hz)

    def _attachments(self, mounts, segment_mounts, fingers) -> tuple[np.ndarray, np.ndarray, list]:
        """Basis rows ``(n_a, nQ)``, quasi-static motion ``(n_a,)`` and the mount of each attachment DOF (``None``
        for the fingers' edge): a sensor node's two DOFs, a segment point's two (interpolated between its
        stations), the palm edge's mean motion along x and y."""
        points = []
        for loc, m in mounts.items():
            if loc not in self.loc_rows:
                raise ParameterError("mounts", f"unknown location {loc!r}; known: {list(self.loc_rows)}")
            points.append((self.Q[self.loc_rows[loc]], self.psi[self.loc_rows[loc]], m))
        points += [(*self._segment_rows(seg, float(frac)), m) for seg, frac, m in segment_mounts]
        if fingers:
            if self.edge_Q is None:
                raise ParameterError("fingers", "this reduced arm was built without fingers=True")
            points.append((self.edge_Q, self.edge_psi, None))
        return (np.vstack([q for q, _, _ in points]), np.concatenate([p for _, p, _ in points]),
                [m for _, _, m in points for _ in (0, 1)])

    def _mounted(self, T, mod: Modification, phi, phi_o, inv, modal, f_hz) -> np.ndarray:
        """``T`` with the mounts' dynamic masses and the fingers coupled by the reduced arm's modal receptances
        (the attachment vectors at every sensor DOF, the station vectors along a segment and the edge's attachment
        vectors make their static flexibility exact)."""
        n = phi.shape[0]
        Q_a, psi_a, each = self._attachments(mod.mounts, mod.segment_mounts, mod.fingers)
        P_a = Q_a[:, :n] @ phi
        f_hz = np.asarray(f_hz, float)
        D = np.column_stack([np.zeros(f_hz.size) if m is None else m.dynamic_mass(f_hz) for m in each])
        stiffness = force = None
        if mod.fingers:  # the last two attachment DOFs: a dynamic stiffness and the handle's force through them
            b, a = palm_forces(mod.fingers, f_hz)
            stiffness, force = np.zeros(D.shape, complex), np.zeros(D.shape, complex)
            stiffness[:, -2:] = b[:, None]
            force[:, -2:] = a[:, None] * self.handle_axis[None]
        T, _ = couple_modal(T, psi_a[None] + modal(P_a), P_a, phi_o, inv, f_hz, D, stiffness=stiffness, force=force)
        for loc, m in mod.mounts.items():  # the mounted sensor reads its own mass
            cols = [i for i, ch in enumerate(self.outputs) if ch.startswith(loc + ".")]
            T[:, cols] *= m.transmissibility(f_hz)[:, None]
        return T
