"""The solved base model of a :class:`~handarm.fem.reduced.ReducedArm`: its Ritz basis's pieces (factorisations,
modes, constraint modes, attachment, station and derivative vectors; Craig & Kurdila, *Fundamentals of Structural
Dynamics*, ch. 17), shared by every reduced arm built on the same model, parameters and base condition. What the
basis holds and why is written in :mod:`handarm.fem.reduced`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from handarm.fem.base_excitation import enforced_motion, palm_partition
from handarm.fem.conditions import check_condition
from handarm.fem.contact import contact_stiffness
from handarm.fem.finger import edge_average
from handarm.fem.materials import Parameters
from handarm.fem.modal import modes_up_to
from handarm.fem.model import ArmModel
from handarm.fem.system import LinearSystem
from handarm.geometry.segments import segment_points, skin_point
from handarm.geometry.sensors import LOCATION_PROBES

#: Modes kept in a Ritz basis or a pole-residue model (Hz): three times the 500 Hz analysis band, so that the
#: truncated modes act quasi-statically there (their static share is carried by residual vectors).
F_BASIS_HZ = 1500.0
#: Modes whose first-order derivative vectors join the basis for a region a candidate stiffens (Hz).
F_DERIVATIVE_HZ = 700.0
#: Points along a segment's axis where a segment mass is read (linear interpolation between them: 41 points put
#: them 6 mm apart on the forearm), and every how many of them an attachment vector joins the basis.
N_STATIONS, STATION_STRIDE = 41, 5
#: Where a mass on a segment's skin (anywhere in its area) has its static attachment vectors: fractions along the
#: segment's tissue and across it (:func:`handarm.geometry.segments.skin_point`).
SKIN_ALONG, SKIN_ACROSS = (0.05, 0.2, 0.35, 0.5, 0.65, 0.8, 0.95), (-0.9, 0.0, 0.9)

def orthonormal(V: np.ndarray, n_first: int | None = None, tol: float = 1e-8) -> tuple[np.ndarray, int]:
    """Orthonormal basis of span(V) keeping the order of the columns (pivot-free QR; dependent columns dropped).

    Returns the basis and how many of its columns span the first ``n_first`` columns of V. A column whose QR
    diagonal falls below ``tol`` lies in the span of the columns before it, but its ``Q`` column is then an
    arbitrary direction on which the later columns may still have parts: dropping it from ``Q`` would lose them
    (1e-4 of a contact arm's attachment vectors). So the QR is done again without the dependent columns until none
    is left.
    """
    V = V / np.linalg.norm(V, axis=0)
    n_first = V.shape[1] if n_first is None else n_first
    cols = np.arange(V.shape[1])
    while True:
        Q, R = np.linalg.qr(V[:, cols])
        keep = np.abs(np.diag(R)) > tol
        if keep.all():
            return Q, int((cols < n_first).sum())
        cols = cols[keep]


def project_region(A: sp.csr_matrix, Q: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``Q^T A x`` on the rows ``A`` touches: a region's matrix is non-zero on a small part of the arm, so the dense
    product costs that part's share of ``N nQ^2`` instead of all of it (7x for the loop's 32 region matrices,
    ``results/bench/reduced_arm.json``)."""
    rows = np.flatnonzero(np.diff(A.indptr))
    return Q[rows].T @ (A[rows] @ x)


@dataclass
class _Block:
    """Solved pieces of one boundary condition: free DOFs, LU of K_FF, modes, constraint mode, attachments."""

    free: np.ndarray
    lu: object
    shapes: np.ndarray
    frequencies_hz: np.ndarray
    psi: np.ndarray
    attachments: np.ndarray


class BasisData:
    """The expensive part of a :class:`ReducedArm` (factorisations, modes), shared by every reduced arm built on
    the same model, parameters and base condition."""

    def __init__(self, model: ArmModel, params: Parameters, condition: str, f_basis: float = F_BASIS_HZ, *,
                 grip: str = "held"):
        self.model, self.params, self.condition, self.f_basis = model, params, check_condition(condition), f_basis
        self.grip = grip
        self.K, self.M = model.matrices(params)
        union = palm_partition(model, "shoulder_motion", grip)  # the union space of both conditions
        self.palm, self.r, self.free, self.handle = union.palm, union.r, union.free, union.handle
        Kc = contact_stiffness(model, params) if grip == "contact" else None
        self.index = union.index(model.basis.N)
        conds = [condition] + (["shoulder_motion"] if condition == "fixed_shoulder" else [])
        self.blocks: dict[str, _Block] = {}
        for cond in conds:
            em = enforced_motion(self.K, self.M, palm_partition(model, cond, grip), Kc=Kc)
            f = em.part.free
            modes = modes_up_to(LinearSystem(M=em.MFF, K=em.KFF), f_basis)
            loc = em.part.index(model.basis.N)
            # the static response to the base-acceleration inertial load (mode-acceleration vector)
            att = [em.lu.solve(em.L)]
            for probe in LOCATION_PROBES.values():
                for dof in model.sensor_dofs[probe]:
                    e = np.zeros(f.size)
                    e[loc[dof]] = 1.0
                    att.append(em.lu.solve(e))
            self.blocks[cond] = _Block(f, em.lu, modes.shapes, modes.frequencies_hz, em.psi, np.array(att).T)
        # Per-region unit matrices restricted to their non-zero entries (cheap products with the basis).
        self.region_K, self.region_M = model.unit_matrices(params).restricted()
        self._stations: dict = {}
        self._derivatives: dict[tuple, np.ndarray] = {}

    def embed(self, cond: str, x: np.ndarray) -> np.ndarray:
        out = np.zeros((self.free.size,) + x.shape[1:])
        out[self.index[self.blocks[cond].free]] = x
        return out

    def stations(self, segment: str) -> sp.csr_matrix:
        """Rows reading x then y at :data:`N_STATIONS` points along ``segment``'s axis (all DOFs)."""
        if segment not in self._stations:
            pts = segment_points(self.model.layout, segment, np.linspace(0.0, 1.0, N_STATIONS))
            self._stations[segment] = sp.csr_matrix(self.model.basis.probes(pts.T))
        return self._stations[segment]

    def station_vectors(self, cond: str, segment: str) -> np.ndarray:
        """Static responses to unit forces at every :data:`STATION_STRIDE`-th station of ``segment``: a mass
        anywhere between them is then represented (nearly) exactly in the static limit."""
        b = self.blocks[cond]
        P = self.stations(segment)
        rows = [k + N_STATIONS * c for c in (0, 1) for k in range(0, N_STATIONS, STATION_STRIDE)]
        return self.embed(cond, b.lu.solve(P[rows][:, b.free].T.toarray()))

    def skin_points(self, segment: str) -> sp.csr_matrix:
        """Rows reading x then y at the :data:`SKIN_ALONG` x :data:`SKIN_ACROSS` points of ``segment``'s area."""
        key = ("skin", segment)
        if key not in self._stations:
            pts = np.array([skin_point(self.model.layout, segment, a, c) for a in SKIN_ALONG for c in SKIN_ACROSS])
            self._stations[key] = sp.csr_matrix(self.model.basis.probes(pts.T))
        return self._stations[key]

    def skin_vectors(self, cond: str, segment: str) -> np.ndarray:
        """Static responses to unit forces at the points of :meth:`skin_points`: a mass anywhere in the segment's
        area between them is then represented (nearly) exactly in the static limit."""
        b = self.blocks[cond]
        return self.embed(cond, b.lu.solve(self.skin_points(segment)[:, b.free].T.toarray()))

    def edge_vectors(self, cond: str) -> np.ndarray:
        """Static responses to a uniform traction along x and along y on the palm's distal edge (where fingers act,
        :mod:`handarm.fem.finger`); none along a direction the grip prescribes there."""
        b = self.blocks[cond]
        W = edge_average(self.model)[b.free]
        W = W[:, np.linalg.norm(W, axis=0) > 0]
        return self.embed(cond, b.lu.solve(W)) if W.shape[1] else np.zeros((self.free.size, 0))

    def derivative_vectors(self, cond: str, region: str, f_max: float) -> np.ndarray:
        """``K_FF^-1 K_r phi_k`` for the modes below ``f_max``: first-order mode changes when region r stiffens.
        Kept: the reduced arms of a model family share them (one solve per region, not one per arm)."""
        key = (cond, region, f_max)
        if key not in self._derivatives:
            b = self.blocks[cond]
            i = self.model.region_names.index(region)
            Kr = self.region_K[i][b.free][:, b.free]
            phi = b.shapes[:, b.frequencies_hz <= f_max]
            self._derivatives[key] = self.embed(cond, b.lu.solve(np.asarray(Kr @ phi)))
        return self._derivatives[key]
