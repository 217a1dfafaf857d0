"""Enforced motion of the palm: the handle drives the hand, as in the experiment (first paper, section 2.2).

The palm-contact DOFs ``b`` move with the handle along z_h; along y_h they are either held (``grip="held"``: the
hand clamped in the handle, the virtual laboratory's assumption) or free (``grip="free_y"``: the handle drives z_h
only and restrains nothing laterally): ``u_b = r z_h``. A real grip (30 N on a cylindrical handle in the first
paper's experiment) restrains the palm laterally through compliant soft tissue, between the two bounds; which bound
the measured resonances favour is measured by :mod:`handarm.analysis.fidelity.tables`. With ``grip="contact"`` nothing
is prescribed: the handle moves the far ends ``h`` of the contact springs ``K_c`` (:mod:`handarm.fem.contact`), the
load on the arm is ``K_c h z_h`` and the constraint mode becomes the static response ``psi = K_FF^-1 K_c h`` (the
springs' stiffness is part of ``K``). The remaining unclamped DOFs ``F``
of a boundary condition respond. With the static constraint mode ``psi = -K_FF^-1 K_Fb r`` the absolute motion is
``u_F = psi z_h + y`` and the relative motion ``y`` obeys

    M_FF y'' + C_FF y' + K_FF y = -L z_h'' (+ damping terms),    L = M_FF psi + M_Fb r,

``L`` being the inertial load of the quasi-static motion (Craig & Kurdila, *Fundamentals of Structural Dynamics*,
ch. 17, constraint modes). This module is the one owner of that partition; the virtual laboratory and the reduced
arm both build on it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from handarm.core.errors import ParameterError
from handarm.fem.contact import handle_motion


@dataclass(frozen=True)
class PalmPartition:
    """DOF sets of the base-excited arm under one boundary condition."""

    palm: np.ndarray  # palm-contact DOFs (prescribed)
    r: np.ndarray  # their motion per unit handle displacement (the drive direction's component on each DOF)
    free: np.ndarray  # the responding DOFs
    handle: np.ndarray | None = None  # contact grip: the springs' far ends per unit handle motion (all DOFs)

    def index(self, n: int) -> np.ndarray:
        """``global DOF -> position in free`` (-1 where not free)."""
        out = -np.ones(n, int)
        out[self.free] = np.arange(self.free.size)
        return out


#: How the handle holds the palm laterally (module docstring).
GRIPS = ("held", "free_y", "contact")


def palm_partition(model, condition: str, grip: str = "held", direction=None) -> PalmPartition:
    """The prescribed palm-contact DOFs of ``model`` (an :class:`~handarm.fem.model.ArmModel`) and the free DOFs.

    ``direction``: the handle's motion as a unit vector in model coordinates; by default the model's x (z_h of the
    extended arm, the experiment's drive). ``grip="free_y"`` prescribes the palm along the drive only (free across
    it: along y_h for the experiment's z_h drive); it needs a drive along a model axis. ``grip="contact"``
    prescribes nothing and needs a model built with ``contact=True``.
    """
    if grip not in GRIPS:
        raise ParameterError("grip", f"unknown grip {grip!r}; known: {', '.join(GRIPS)}")
    d = np.array([1.0, 0.0]) if direction is None else np.asarray(direction, float).ravel()
    if d.shape != (2,) or not np.all(np.isfinite(d)) or abs(np.hypot(*d) - 1.0) > 1e-9:
        raise ParameterError("direction", f"must be a unit vector (dx, dy), got {direction!r}")
    if grip == "contact":
        if not getattr(model, "contact", False):
            raise ParameterError("grip", "the contact grip needs a model with the hand-handle contact "
                                 "(ArmModel(..., contact=True))")
        none = np.zeros(0, np.int64)
        return PalmPartition(none, np.zeros(0), model.free_dofs(condition), handle_motion(model, d))
    palm = model.basis.get_dofs("palm_contact").flatten()
    r = d[np.isin(palm, model.components[1]).astype(int)]  # each DOF moves with its component of the drive
    if grip == "free_y":
        if np.count_nonzero(d) != 1:
            raise ParameterError("grip", f"free_y needs a drive along a model axis, got direction {d.tolist()}")
        palm, r = palm[r != 0], r[r != 0]
    return PalmPartition(palm, r, np.setdiff1d(model.free_dofs(condition), palm))


@dataclass
class EnforcedMotion:
    """The solved static pieces of one partition: ``K_FF``, ``M_FF``, its LU, the constraint mode and ``L``."""

    part: PalmPartition
    KFF: sp.csc_matrix
    MFF: sp.csc_matrix
    lu: object
    psi: np.ndarray
    L: np.ndarray


def enforced_motion(K: sp.spmatrix, M: sp.spmatrix, part: PalmPartition, lu=None,
                    Kc: sp.spmatrix | None = None) -> EnforcedMotion:
    """Factorise ``K_FF`` once (or reuse ``lu``, a factor of the same ``K_FF``: drives that prescribe the same DOFs
    share it) and compute the constraint mode ``psi`` and the inertial load ``L``; ``Kc``: the contact springs'
    stiffness (:func:`handarm.fem.contact.contact_stiffness`), needed by a contact-grip partition."""
    K, M = sp.csr_matrix(K), sp.csr_matrix(M)
    f, b = part.free, part.palm
    KFF, MFF = K[f][:, f].tocsc(), M[f][:, f].tocsc()
    lu = spla.splu(KFF) if lu is None else lu
    if part.handle is not None:
        if Kc is None:
            raise ParameterError("Kc", "a contact-grip partition needs the contact stiffness")
        psi = lu.solve((sp.csr_matrix(Kc) @ part.handle)[f])
    else:
        psi = -lu.solve(K[f][:, b] @ part.r)
    return EnforcedMotion(part, KFF, MFF, lu, psi, MFF @ psi + M[f][:, b] @ part.r)
