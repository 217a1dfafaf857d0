"""A sensor on a mount with mass: the accelerometer (mass ``m``) on a spring-dashpot over the skin, its reaction
acting back on the arm (ISO 5349-2:2001, annex on strap-mounted accelerometers: the mount's resonance must sit
well above the band, and the mount's mass loads the skin).

Per in-plane axis the mount is a base-excited oscillator of natural frequency ``f0`` and damping ratio ``zeta``:
``k = m w0^2``, ``c = 2 zeta m w0``. Its mass moves as ``y = T_m u`` with ``T_m`` the base-excited transmissibility
(:func:`handarm.fem.lumped.mount_transmissibility`, the massless strap filter) and pushes on the skin node with
``F = -w^2 m T_m u``: a frequency-dependent *dynamic mass* ``m T_m(w)``. Two descriptions are kept here, checked
against each other in ``tests/test_mount.py``:

- :func:`augment`: the full FE system with two extra DOFs (the mount's mass on both axes), what the virtual
  laboratory simulates;
- :func:`couple`: receptance coupling of the dynamic masses to a solved structure (frequency-domain
  substructuring, Ewins, *Modal Testing*, ch. 5), what the reduced arm evaluates in a fit. A rigid mount
  (``f0`` -> inf) is a point mass, a massless one the strap filter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from handarm.core.errors import ParameterError
from handarm.fem.lumped import mount_transmissibility


@dataclass(frozen=True)
class Mount:
    """One mounted sensor: mass (kg), natural frequency on the skin (Hz), damping ratio."""

    mass_kg: float
    f_hz: float
    zeta: float

    def __post_init__(self) -> None:
        for name in ("mass_kg", "f_hz", "zeta"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0) or (name == "f_hz" and v <= 0):
                raise ParameterError(f"mount.{name}", f"must be finite and {'positive' if name == 'f_hz' else '>= 0'}"
                                     f", got {v!r}")

    @property
    def stiffness(self) -> float:
        return self.mass_kg * (2 * np.pi * self.f_hz) ** 2

    @property
    def dashpot(self) -> float:
        return 2 * self.zeta * self.mass_kg * 2 * np.pi * self.f_hz

    def transmissibility(self, f_hz) -> np.ndarray:
        """Motion of the mount's mass per unit skin motion."""
        return mount_transmissibility(f_hz, self.f_hz, self.zeta)

    def dynamic_mass(self, f_hz) -> np.ndarray:
        """Force on the skin per unit skin acceleration, ``m T_m`` (kg, complex)."""
        return self.mass_kg * self.transmissibility(f_hz)


def augment(K, M, dofs, mount: Mount):
    """``K``, ``M`` and the mount's dashpot matrix with two new DOFs (appended) on springs to ``dofs`` (the skin
    node's two in-plane DOFs); returns them and the new DOFs' indices."""
    n = K.shape[0]
    new = np.arange(n, n + len(dofs))
    grow = lambda A: sp.block_diag([sp.csr_matrix(A), sp.csr_matrix((len(dofs), len(dofs)))]).tolil()  # noqa: E731
    K, M, C = grow(K), grow(M), sp.lil_matrix((n + len(dofs),) * 2)
    for d, j in zip(dofs, new):
        M[j, j] = mount.mass_kg
        for A, v in ((K, mount.stiffness), (C, mount.dashpot)):
            A[d, d] += v
            A[j, j] += v
            A[d, j] -= v
            A[j, d] -= v
    return K.tocsr(), M.tocsr(), C.tocsr(), new


def couple(T_out: np.ndarray, T_att: np.ndarray, H_aa: np.ndarray, H_oa: np.ndarray, f_hz,
           dyn_mass: np.ndarray, *, stiffness: np.ndarray | None = None,
           force: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Responses of a structure carrying dynamic masses at its attachment DOFs ``a``.

    ``T_out`` (n_f, n_o) and ``T_att`` (n_f, n_a): the structure's responses without the masses;
    ``H_aa`` (n_f, n_a, n_a) and ``H_oa`` (n_f, n_o, n_a): its receptances (displacement per force);
    ``dyn_mass`` (n_f, n_a): each attachment DOF's dynamic mass. With ``F_a = G u_a + f``, ``G = w^2 D`` (plus a
    dynamic ``stiffness`` of the attachments, force per displacement, where given) and ``f`` a ``force`` per unit
    excitation that does not depend on ``u_a`` (a second load path from the excitation, :mod:`handarm.fem.finger`),
    ``(I - H_aa G) u_a = T_att + H_aa f`` and ``u_o = T_out + H_oa (G u_a + f)``. Returns ``(u_o, u_a)``.
    """
    w2 = (2 * np.pi * np.asarray(f_hz, float)) ** 2
    G = w2[:, None] * dyn_mass  # force per unit displacement, with the sign of F = +w^2 m u (inertia opposes a)
    if stiffness is not None:
        G = G + stiffness
    A = np.eye(T_att.shape[1])[None] - H_aa * G[:, None, :]
    if force is None:  # the masses' reactions only (the loop's sensor and tissue scans: no product with zeros)
        u_a = np.linalg.solve(A, T_att[..., None])[..., 0]
        return T_out + np.einsum("foa,fa->fo", H_oa, G * u_a), u_a
    u_a = np.linalg.solve(A, (T_att + np.einsum("fab,fb->fa", H_aa, force))[..., None])[..., 0]
    return T_out + np.einsum("foa,fa->fo", H_oa, G * u_a + force), u_a


def couple_modal(T_out: np.ndarray, T_att: np.ndarray, P_att: np.ndarray, P_out: np.ndarray, inv: np.ndarray, f_hz,
                 dyn_mass: np.ndarray, **kw) -> tuple[np.ndarray, np.ndarray]:
    """:func:`couple` with the receptances of a modal model, ``H[f, i, j] = sum_k P_i[k] P_j[k] inv[f, k]``: its
    mass-normalised shapes read at the attachment DOFs (``P_att``, (n_a, n_modes)) and at the outputs (``P_out``),
    ``inv`` (n_f, n_modes) the inverses of the modal denominators. One matrix product for every attachment DOF at
    once, not an einsum over every frequency; ``kw``: :func:`couple`'s ``stiffness`` and ``force``."""
    na = P_att.shape[0]
    B = np.vstack([P_att, P_out]).T  # (n_modes, n_a + n_out)
    H = (inv @ np.hstack([P_att[a][:, None] * B for a in range(na)])).reshape(len(inv), na, -1)
    return couple(T_out, T_att, H[:, :, :na].transpose(0, 2, 1), H[:, :, na:].transpose(0, 2, 1), f_hz, dyn_mass,
                  **kw)
