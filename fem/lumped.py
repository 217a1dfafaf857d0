"""Lumped-parameter models whose topology is data: masses, inertias and connections -> M, K, C, excitation.

A :class:`Topology` declares degrees of freedom (translations with a mass, rotations with an inertia) and
connections (a spring and a dashpot in parallel) between two *points*. A point is a linear combination of DOFs:
a translation ``z``, or a point on a rotating body ``z_cg + theta * lever`` (small rotations), or the trunk point
``theta_b * height`` of a body pivoting on the ground, or the prescribed handle motion, or ground. Each connection
contributes ``k (a . x - b . x)^2 / 2`` to the potential energy, so K and C are assembled as sums of ``k d d^T``
with ``d = a - b``; a connection to the handle adds ``k d_free`` to the excitation vector. Nothing is hand-typed.

Matrices are assembled for many parameter sets at once (arrays of shape ``(P, n, n)``), which the particle-swarm
identification evaluates per generation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from handarm.core.errors import ParameterError

HANDLE = "handle"
GROUND = "ground"


@dataclass(frozen=True)
class Dof:
    """A degree of freedom: ``kind`` is ``translation`` (inertia = mass, kg) or ``rotation`` (kg m^2)."""

    name: str
    kind: str
    inertia: str  # name of the mass/inertia parameter


@dataclass(frozen=True)
class Connection:
    """Spring ``k`` and dashpot ``c`` between points ``a`` and ``b``: each a dict DOF name -> coefficient.

    ``HANDLE`` or ``GROUND`` as a key denotes the prescribed handle motion or the fixed ground.
    """

    name: str
    k: str
    c: str
    a: dict[str, float]
    b: dict[str, float]


@dataclass(frozen=True)
class Topology:
    """Degrees of freedom, connections, outputs and attached masses of a lumped model. Immutable, dicts included
    (its parameter-free assembly is kept): change one with :func:`dataclasses.replace`."""

    dofs: tuple[Dof, ...]
    connections: tuple[Connection, ...]
    outputs: dict[str, dict[str, float]] = field(default_factory=dict)
    attached: dict[str, str] = field(default_factory=dict)  # extra mass parameter -> DOF it is rigidly fixed to

    @property
    def names(self) -> list[str]:
        return [d.name for d in self.dofs]

    def _vec(self, point: dict[str, float]) -> tuple[np.ndarray, float]:
        v = np.zeros(len(self.dofs))
        h = 0.0
        for key, coef in point.items():
            if key == HANDLE:
                h += coef
            elif key == GROUND:
                continue
            else:
                v[self.names.index(key)] += coef
        return v, h

    @cached_property
    def _pattern(self) -> tuple[list[tuple[int, str]], np.ndarray, np.ndarray]:
        """The parameter-free part of :meth:`assemble`, built once from each connection's elongation coefficients
        ``d`` (connection, n) and handle coefficient ``dh`` (elongation ``= d . x + dh z_h``): the
        ``(diagonal index, mass parameter)`` pairs of the mass matrix, each connection's ``d d^T`` (connection,
        n * n) and ``dh d`` (connection, n). (The particle swarm and the diagnosis assemble the same topology tens
        of thousands of times.)"""
        d = np.zeros((len(self.connections), len(self.dofs)))
        dh = np.zeros(len(self.connections))
        for j, con in enumerate(self.connections):
            (va, ha), (vb, hb) = self._vec(con.a), self._vec(con.b)
            d[j], dh[j] = va - vb, ha - hb
        masses = [(i, dof.inertia) for i, dof in enumerate(self.dofs)]
        masses += [(self.names.index(dof), extra) for extra, dof in self.attached.items()]
        return masses, (d[:, :, None] * d[:, None, :]).reshape(len(d), -1), dh[:, None] * d

    def assemble(self, values: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                                                np.ndarray]:
        """``M, K, C`` (P, n, n) and excitation ``fk, fc`` (P, n) for parameter arrays of shape (P,).

        The equations are ``M x'' + C x' + K x = fk z_h + fc z_h'`` for handle displacement ``z_h``.
        """
        P = max(np.shape(v)[0] if np.ndim(v) else 1 for v in values.values())  # assignment checks the rest
        n = len(self.dofs)
        masses, outer, load = self._pattern
        M = np.zeros((P, n, n))
        for i, name in masses:
            M[:, i, i] += np.asarray(values[name], float)
        J = len(self.connections)
        k, c = np.empty((P, J)), np.empty((P, J))
        try:
            for j, con in enumerate(self.connections):  # a scalar or a (P,) array per connection
                k[:, j], c[:, j] = values[con.k], values[con.c]
        except ValueError as exc:
            raise ParameterError("values", f"parameter arrays must share one length {P}: {exc}") from None
        return M, (k @ outer).reshape(P, n, n), (c @ outer).reshape(P, n, n), -k @ load, -c @ load

    def output_matrix(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        """Rows reading each output (n_out, n) and their handle coefficient (n_out,)."""
        return self._outputs

    @cached_property
    def _outputs(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        rows, offs = [], []
        for point in self.outputs.values():
            v, h = self._vec(point)
            rows.append(v)
            offs.append(h)
        return list(self.outputs), np.array(rows), np.array(offs)


def check_values(values: dict[str, np.ndarray]) -> None:
    """Masses, stiffnesses and damping must be finite and non-negative (masses of DOFs positive)."""
    for name, v in values.items():
        a = np.asarray(v, float)
        if not np.all(np.isfinite(a)):
            raise ParameterError(name, "must be finite")
        if np.any(a < 0):
            raise ParameterError(name, f"must be >= 0, got {a.min():g}")


def transmissibility_direct(top: Topology, values: dict[str, np.ndarray], f_hz: np.ndarray) -> np.ndarray:
    """T (P, n_f, n_out) by solving the dynamic-stiffness system at every frequency (batched over frequencies)."""
    M, K, C, fk, fc = top.assemble(values)
    _, S, off = top.output_matrix()
    w = 2 * np.pi * np.asarray(f_hz, float)
    out = np.empty((M.shape[0], w.size, S.shape[0]), complex)
    for p in range(M.shape[0]):
        A = K[p][None] - (w**2)[:, None, None] * M[p][None] + 1j * w[:, None, None] * C[p][None]
        rhs = fk[p][None, :] + 1j * w[:, None] * fc[p][None, :]
        x = np.linalg.solve(A, rhs[..., None])[..., 0]
        out[p] = x @ S.T + off[None, :]
    return out


def state_space_modes(top: Topology, values: dict[str, np.ndarray]):
    """Batched state-space modes of the handle-driven system.

    State ``s = [x, x']``: ``s' = A s + b_k z_h + b_c z_h'`` with ``A = [[0, I], [-M^-1 K, -M^-1 C]]``. With
    ``A = V diag(mu) V^-1`` every output is ``off + sum_k left_k (rk_k + s rc_k) / (s - mu_k)``.

    Returns
    -------
    mu (P, 2n), left (P, 2n, n_out), rk (P, 2n), rc (P, 2n), off (n_out,), output names.
    """
    M, K, C, fk, fc = top.assemble(values)
    names, S, off = top.output_matrix()
    P, n, _ = M.shape
    Minv = np.linalg.inv(M)
    A = np.zeros((P, 2 * n, 2 * n))
    A[:, :n, n:] = np.eye(n)
    A[:, n:, :n] = -Minv @ K
    A[:, n:, n:] = -Minv @ C
    bk = np.concatenate([np.zeros((P, n)), np.einsum("pij,pj->pi", Minv, fk)], axis=1)
    bc = np.concatenate([np.zeros((P, n)), np.einsum("pij,pj->pi", Minv, fc)], axis=1)
    mu, V = np.linalg.eig(A)
    Vinv = np.linalg.inv(V)
    left = np.swapaxes(S @ V[:, :n, :], 1, 2)
    rk = np.einsum("pki,pi->pk", Vinv, bk)
    rc = np.einsum("pki,pi->pk", Vinv, bc)
    return mu, left, rk, rc, off, names


def normal_modes(top: Topology, values: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Undamped natural frequencies (Hz, ascending) of one parameter set with the handle held still, and each
    mode's kinetic energy share per DOF (n_modes, n_dof; rows sum to 1): ``K phi = w^2 M phi``."""
    from scipy.linalg import eigh

    M, K, *_ = top.assemble(values)
    if M.shape[0] != 1:
        raise ParameterError("values", f"normal_modes takes one parameter set, got {M.shape[0]}")
    w2, phi = eigh(K[0], M[0])
    energy = (phi * (M[0] @ phi)).T
    return np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi), energy / energy.sum(axis=1, keepdims=True)


def transmissibility_modal(top: Topology, values: dict[str, np.ndarray], f_hz: np.ndarray) -> np.ndarray:
    """T (P, n_f, n_out) by one state-space eigendecomposition per parameter set and modal synthesis.

    The response to ``z_h = e^{i w t}`` is ``V diag(1 / (i w - mu)) V^-1 (b_k + i w b_c)`` (see
    :func:`state_space_modes`): exact, non-proportional damping included, and all parameter sets go through one
    batched ``numpy.linalg.eig``.
    """
    mu, left, rk, rc, off, _ = state_space_modes(top, values)
    iw = (2j * np.pi * np.asarray(f_hz, float))[None, :, None]
    g = (rk[:, None, :] + iw * rc[:, None, :]) / (iw - mu[:, None, :])  # (P, n_f, 2n)
    return g @ left + off[None, None, :]


def mount_transmissibility(f_hz, f0: float, zeta: float) -> np.ndarray:
    """A mass on a compliant mount driven at its base (an accelerometer on a strap over the skin):
    ``(2 zeta w s + w^2) / (s^2 + 2 zeta w s + w^2)`` with ``w = 2 pi f0``, at ``s = 2 pi i f``."""
    s = 2j * np.pi * np.asarray(f_hz, float)
    w = 2 * np.pi * f0
    return (2 * zeta * w * s + w**2) / (s**2 + 2 * zeta * w * s + w**2)


def driving_point(top: Topology, values: dict[str, np.ndarray], f_hz, *, handle_mass: float = 0.0
                  ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Handle force per unit handle displacement ``F / z_h`` (P, n_f) and the power each connection's dashpot
    dissipates per unit rms handle acceleration squared (``name -> (P, n_f)``, W per (m/s^2)^2).

    A connection with elongation ``e = d . x + dh z_h`` pulls the handle back with ``(k + i w c) e dh``, so the
    handle must supply ``F = sum (k + i w c) e dh - w^2 m_h z_h`` (``handle_mass``: mass moving rigidly with the
    handle, e.g. a glove's outer layer). A dashpot dissipates ``w^2 c |e|^2 / 2`` on average for a peak
    amplitude; per unit rms acceleration (``|z_h| = sqrt(2) / w^2``) that is ``c |e|^2 / w^2``, and the sum over
    connections equals the input power ``Re(F / (i w)) / w^2`` (tested).
    """
    M, K, C, fk, fc = top.assemble(values)
    w = 2 * np.pi * np.asarray(f_hz, float)
    P = M.shape[0]
    A = K[:, None] - (w**2)[None, :, None, None] * M[:, None] + 1j * w[None, :, None, None] * C[:, None]
    rhs = fk[:, None, :] + 1j * w[None, :, None] * fc[:, None, :]
    x = np.linalg.solve(A, rhs[..., None])[..., 0]  # (P, n_f, n)
    get = lambda name: np.broadcast_to(np.asarray(values[name], float), (P,))[:, None]  # noqa: E731
    force = -(w**2)[None, :] * handle_mass + np.zeros((P, w.size), complex)
    power = {}
    for con in top.connections:
        va, ha = top._vec(con.a)
        vb, hb = top._vec(con.b)
        e = x @ (va - vb) + (ha - hb)
        force += (get(con.k) + 1j * w[None, :] * get(con.c)) * e * (ha - hb)
        power[con.name] = get(con.c) * np.abs(e) ** 2 / w[None, :] ** 2
    return force, power
