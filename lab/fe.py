"""The FE arm in the virtual laboratory: base-excitation pole-residue model with the laboratory's effects.

Enforced motion of the palm contact edge (:mod:`handarm.fem.base_excitation`: z_h = handle motion, y_h = 0, the
hand clamped in the handle). With constraint modes ``Psi = -K_FF^-1 K_Fb r`` the relative motion obeys
``M_FF y'' + C_FF y' + K_FF y = -(M_FF Psi + M_Fb r)(a + alpha v)`` for Rayleigh damping (the beta term cancels
since ``K_FF Psi + K_Fb r = 0``); each mode's acceleration is ``-Gamma_k s (s + alpha) / (s^2 + 2 zeta w s + w^2)``
times the handle acceleration, and the sensor reads ``Psi + sum phi_k (...)``. Modes up to ``f_modes`` (default
:data:`handarm.fem.reduced_basis.F_BASIS_HZ`, 1500 Hz) are kept; the analysis band is below 600 Hz. Rayleigh damping
(plus an optional loss factor) keeps the modes uncoupled: closed-form residues per mode. Discrete dashpots make the
damping non-proportional: the kept modes, augmented with the dashpots' static attachment vectors, are then coupled
in a first-order state space (:func:`_nonproportional`; within 3e-6 of direct complex solves in the tests). A
mounted sensor (effect ``mount``) adds its mass's two DOFs on a spring and a dashpot (:func:`handarm.fem.mount.augment`)
and the location's channels read them.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.sparse as sp

from handarm.core.errors import ParameterError
from handarm.fem.base_excitation import enforced_motion, palm_partition
from handarm.fem.harmonic import default_damping
from handarm.fem.modal import Modes, modes_up_to
from handarm.fem.mount import Mount, augment
from handarm.fem.reduced_basis import F_BASIS_HZ
from handarm.fem.system import LinearSystem
from handarm.geometry.segments import segment_axis, segment_points, sensor_line, skin_point
from handarm.geometry.sensors import CHANNEL_PROBES
from handarm.lab.effects import probe_of
from handarm.lab.pole_residue import PoleResidue


def _with_effects(model, params, effects, damping) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix, dict]:
    """``K``, ``M`` and the discrete dashpots' ``C_x`` of the model with the structural effects applied, and the
    DOFs a mounted sensor reads (location -> its mass's two DOFs, appended to the model's)."""
    for e in effects:
        if e.kind == "geometry":
            raise ParameterError("effect.kind", "a geometry effect changes the mesh: build the changed subject's "
                                 "model (the study's Lab does)")
        if e.kind == "region":
            if e.region not in model.regions:
                raise ParameterError("effect.region", f"unknown region {e.region!r}")
            base = model.material(params, e.region)
            new = dataclasses.replace(base, **{e.property: getattr(base, e.property) * e.value})
            params = dataclasses.replace(params, overrides={**params.overrides, e.region: new},
                                         allow_out_of_range=True)
    K, M = model.matrices(params)
    K, M = K.tolil(), M.tolil()
    Cx = sp.lil_matrix(K.shape)  # discrete dashpots (non-proportional damping)
    for e in effects:
        if e.kind == "point_mass":
            for dof in model.sensor_dofs[probe_of(e.location)]:
                M[dof, dof] += e.value
        elif e.kind == "segment_mass":
            M = _add_segment_mass(model, M, e)
        elif e.kind == "skin_mass":  # a point mass anywhere in the segment's area
            M = _add_point_mass(model, M, skin_point(model.layout, e.location, e.position, e.across), e.value)
        elif e.kind in ("spring", "dashpot"):
            target = K if e.kind == "spring" else Cx
            a = model.sensor_dofs[probe_of(e.location)]
            b = model.sensor_dofs[probe_of(e.to)] if e.to else [None] * len(a)
            for da, db in zip(a, b):  # one element per axis: +v on the diagonal, -v between the ends
                target[da, da] += e.value
                if db is not None:
                    target[db, db] += e.value
                    target[da, db] -= e.value
                    target[db, da] -= e.value
    K, M, Cx, read = K.tocsr(), M.tocsr(), Cx.tocsr(), {}
    for e in effects:
        if e.kind == "mount":  # the sensor on a mount with mass: two DOFs more (handarm.fem.mount)
            K0, M0, n0 = K, M, K.shape[0]
            K, M, C_m, read[e.location] = augment(K, M, model.sensor_dofs[probe_of(e.location)],
                                                  Mount(e.value, e.f_hz, e.zeta))
            Cx, M0, K0 = (sp.block_diag([A, sp.csr_matrix((K.shape[0] - n0,) * 2)]) for A in (Cx, M0, K0))
            # the mount's damping is its own dashpot only: take back the Rayleigh share its mass and spring get
            Cx = sp.csr_matrix(Cx + C_m - damping.alpha * (M - M0) - damping.beta * (K - K0))
    return K, M, Cx, read


def _add_point_mass(model, M, point, kg: float):
    """``M`` with a point mass at ``point`` (not a node): consistent, ``kg P^T P`` with ``P`` the FE interpolation
    there."""
    P = sp.csr_matrix(model.basis.probes(np.asarray(point, float)[:, None]))
    return (M.tocsr() + kg * (P.T @ P)).tolil()


def _add_segment_mass(model, M, e):
    """A point mass on the segment's axis (consistent: ``m P^T P`` with ``P`` the FE interpolation there), or
    the mass spread evenly over the vertices of the segment's regions whose axial position is in the band."""
    a, b = segment_axis(model.layout, e.location)
    if e.width == 0:
        return _add_point_mass(model, M, segment_points(model.layout, e.location, [e.position])[0], e.value)
    regions = [n for n, r in model.regions.items() if r.segment == e.location and n in model.mesh.subdomains]
    verts = np.unique(model.mesh.t[:, np.concatenate([model.mesh.subdomains[n] for n in regions])])
    L = np.linalg.norm(b - a)
    s = (model.mesh.p[:, verts].T - a) @ ((b - a) / L)
    band = verts[np.abs(s - e.position * L) <= e.width / 2]
    if band.size == 0:
        raise ParameterError("effect.width", f"no mesh vertex of the {e.location} within {e.width} m of the position")
    for d in model.basis.nodal_dofs[:, band].ravel():
        M[d, d] += e.value / band.size
    return M


def fe_base_model(model, params, condition: str = "shoulder_motion", damping=None, effects=(),
                  f_modes: float = F_BASIS_HZ, grip: str = "held") -> PoleResidue:
    """Pole-residue base-excitation model of the FE arm (handle acceleration -> sensor absolute accelerations);
    ``grip``: how the handle holds the palm, ``held`` or ``free_y`` (:mod:`handarm.fem.base_excitation`). The
    ``contact`` grip is refused: through the contact springs the stiffness-proportional damping force of the
    quasi-static motion no longer cancels, and the closed-form residues above assume it does."""
    if grip == "contact":
        raise ParameterError("grip", "the virtual laboratory prescribes the palm (grip 'held' or 'free_y'); the "
                             "contact grip is modelled by the reduced arm only (handarm fidelity)")
    damping = damping or default_damping()
    eta = sum(e.value for e in effects if e.kind == "damping")
    K, M, Cx, read = _with_effects(model, params, effects, damping)
    part = palm_partition(model, condition, grip)
    extra = np.concatenate([np.asarray(d) for d in read.values()]) if read else np.zeros(0, int)
    em = enforced_motion(K, M, dataclasses.replace(part, free=np.concatenate([part.free, extra]).astype(int)))
    free, palm, r, lu = em.part.free, em.part.palm, em.part.r, em.lu
    modes = modes_up_to(LinearSystem(M=em.MFF, K=em.KFF), f_modes)
    CFF = Cx[free][:, free]
    if Cx.nnz:
        modes = _with_attachments(modes, em.KFF, em.MFF, lu, CFF)
    Rf, Rp = _reading(model, em.part, K.shape[0], read, effects)
    w = modes.omega
    zeta = damping.zeta_omega(w) + eta / 2
    gamma = modes.shapes.T @ em.L
    phi_s = Rf @ modes.shapes  # (n_out, n_modes)
    D = Rf @ em.psi + Rp @ r - phi_s @ gamma
    Sv = None
    if Cx.nnz == 0:
        # -Gamma s (s + alpha) / (s^2 + 2 zeta w s + w^2) = -Gamma + -Gamma ((alpha - 2 zeta w) s - w^2) / (...)
        mu = -zeta * w + 1j * w * np.sqrt(1 - zeta**2)
        res = -gamma * ((damping.alpha - 2 * zeta * w) * mu - w**2) / (mu - mu.conj())
        R = np.concatenate([res[:, None] * phi_s.T, (res.conj())[:, None] * phi_s.T])
        mu = np.concatenate([mu, mu.conj()])
    else:
        c_psi = CFF @ em.psi + Cx[free][:, palm] @ r  # dashpot forces of the quasi-static motion
        mu, R = _nonproportional(w, zeta, gamma, phi_s, modes.shapes, CFF, c_psi, damping.alpha)
        Sv = Rf @ lu.solve(c_psi) - phi_s @ ((modes.shapes.T @ c_psi) / w**2)
    # Mode-acceleration residual: the static response to the inertial load minus the kept modes' share.
    S = Rf @ lu.solve(em.L) - phi_s @ (gamma / w**2)
    return PoleResidue(mu, R, D, tuple(CHANNEL_PROBES), S, damping.alpha, damping.beta, Sv)


def _reading(model, part, n_dofs: int, read: dict, effects) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """What each output channel reads, as rows on the free and on the prescribed palm DOFs: its sensor DOF, a
    mounted sensor's mass DOF, or, for a ``position`` effect, the FE interpolation at the sensor's point moved
    along its segment (:func:`handarm.geometry.segments.sensor_line`)."""
    read_probe = {probe_of(loc): dofs for loc, dofs in read.items()}
    moved = {probe_of(e.location): e for e in effects if e.kind == "position"}
    rows, cols, vals = [], [], []
    for j, (probe, comp) in enumerate(CHANNEL_PROBES.values()):
        if probe in moved:
            if probe in read_probe:
                raise ParameterError("effect.location", f"a moved sensor at {probe} cannot also be on a mount")
            e = moved[probe]
            P = sp.csr_matrix(model.basis.probes(sensor_line(model.layout, e.location, [e.value]).T))[comp]
            rows += [j] * P.nnz
            cols += list(P.indices)
            vals += list(P.data)
        else:
            rows.append(j)
            cols.append(read_probe.get(probe, model.sensor_dofs[probe])[comp])
            vals.append(1.0)
    R = sp.csr_matrix((vals, (rows, cols)), shape=(len(CHANNEL_PROBES), n_dofs))
    held = np.setdiff1d(np.arange(n_dofs), np.concatenate([part.free, part.palm]))
    if abs(R[:, held]).sum() > 0:
        raise ParameterError("condition", "a sensor is clamped")
    return R[:, part.free], R[:, part.palm]


def _with_attachments(modes, KFF, MFF, lu, CFF):
    """The kept modes plus the static responses to unit dashpot forces, as one K- and M-orthogonal Ritz basis.

    A dashpot between two points is a local load that modes converge on slowly (with modes to 1500 Hz alone, a
    300 N s/m wrist-elbow dashpot is off by 1.7 % of a channel's peak at 200 Hz; modes to 3000 Hz only bring the
    largest error from 6e-3 to 4e-3 of the largest peak; with the vectors: 3e-6). Its static attachment
    vectors ``K^-1 C_x e_j`` make the static part exact; the reduced eigenproblem on ``[Phi, X]`` gives the
    basis back as (pseudo-)modes, so everything downstream stays modal.
    """
    import scipy.linalg as sla

    cols = np.unique(CFF.nonzero()[1])
    X = lu.solve(CFF[:, cols].toarray())
    T = np.linalg.qr(np.column_stack([modes.shapes, X]))[0]
    lam, V = sla.eigh(T.T @ (KFF @ T), T.T @ (MFF @ T))
    shapes = T @ V
    return Modes(eigenvalues=lam, shapes=shapes, residuals=np.zeros(lam.size))


def _nonproportional(w, zeta, gamma, phi_s, shapes, C_free, c_psi, alpha):
    """Poles and residues of the kept modes coupled by discrete dashpots ``C_free`` (free DOFs).

    Modal coordinates q obey ``q'' + C_m q' + W^2 q = -(s^2 g1 + s g2) U / s^2`` for handle acceleration U, with
    ``C_m = diag(2 zeta w) + Phi^T C_x Phi`` (no longer diagonal), ``g1 = Gamma`` and
    ``g2 = alpha Gamma + Phi^T C_x Psi`` (the dashpots also feel the quasi-static motion Psi: ``c_psi``). Writing
    ``s^2 g1 + s g2 = Z(s) g1 - (s b1 + b0)`` with ``Z = s^2 + s C_m + W^2``, ``b1 = C_m g1 - g2``,
    ``b0 = W^2 g1``, the sensors read ``D + Phi_s Z^-1 (s b1 + b0)``; the first-order form ``x = [q; q']``,
    ``A = [[0, I], [-W^2, -C_m]]`` and its eigenvectors turn ``Z^-1`` into poles and residues. With C_x = 0 this is
    exactly the proportional-damping formula above (tested). The truncated modes answer the dashpot forces on the
    quasi-static motion statically (``PoleResidue.Sv``); their coupling through the dashpots is neglected.
    """
    m = w.size
    Cm = np.diag(2 * zeta * w) + shapes.T @ (C_free @ shapes)
    g1 = gamma
    g2 = alpha * gamma + shapes.T @ c_psi
    b1, b0 = Cm @ g1 - g2, w**2 * g1
    A = np.block([[np.zeros((m, m)), np.eye(m)], [-np.diag(w**2), -Cm]])
    lam, V = np.linalg.eig(A)
    Vinv = np.linalg.inv(V)
    # Z^-1 (s b1 + b0) = [I 0] (sI - A)^-1 [0; I] b0 + [0 I] (sI - A)^-1 [0; I] b1
    proj = Vinv[:, m:] @ np.column_stack([b0, b1])  # (2m, 2)
    R = (V[:m] * proj[:, 0]).T @ phi_s.T + (V[m:] * proj[:, 1]).T @ phi_s.T  # (2m, n_out)
    return lam, R
