"""The arm's motion out of its plane: the plane-stress slab bending along x_h as a Reissner-Mindlin plate.

Why: the first paper's arm, and :class:`~handarm.fem.model.ArmModel`, move only in the z_h-y_h plane (section
2.1: ANSYS Plane183, its x and y are z_h and y_h). A real arm also bends along x_h (medio-lateral with the arm
extended to a vertical handle, perpendicular to the palm: ISO 5349-1's basicentric axes) and twists about its
long axis; a real arm couples those motions into its z_h and y_h sensors (the limbs are not a plane body and the
strapped accelerometers are not aligned with it). This module gives the same slab, the same regions, moduli,
densities and out-of-plane thicknesses, the motion that plane stress leaves out, so that its modes can be set
against the measured resonances the in-plane arm leaves unexplained.

Kinematics (Reissner-Mindlin, the thick-plate theory of Reissner, J. Appl. Mech. 12, A69, 1945, and Mindlin,
J. Appl. Mech. 18, 31, 1951: the segments are 3-8 cm thick over 10-30 cm lengths, far
from the thin-plate limit): deflection ``w`` along x_h and the rotations ``theta = (theta_x, theta_y)`` of the
normal, independent fields; curvature ``kappa = sym grad theta``, transverse shear ``gamma = grad w - theta``.
A region of modulus ``E``, Poisson ratio ``nu``, density ``rho`` and thickness ``t`` stores

``E [ t^3 / (12 (1 - nu^2)) ((1 - nu) kappa : kappa + nu tr(kappa)^2) + k_s t / (2 (1 + nu)) gamma . gamma ]``

and carries the kinetic energy of ``rho [t w_dot^2 + t^3 / 12 theta_dot . theta_dot]``, with the shear correction
``k_s = 5/6`` (Reissner's, for a homogeneous section). Both are linear in ``E`` and ``rho``: unit region
matrices, recombined per parameter set as the in-plane model's are (:class:`~handarm.fem.model.UnitMatrices`).
Each region is a homogeneous layer across the segment's thickness (bone as deep as the muscle beside it): the
in-plane model's idealisation, kept so the two motions belong to one body. Elements: quadratic triangles for all
three fields on the plane-stress mesh; at these thickness-to-length ratios shear locking is negligible (the strip
test against :func:`~handarm.fem.beam.timoshenko_cantilever` pins it).

Boundary conditions, the in-plane model's, for the third direction:

- the palm on the handle: the grip holds the palm contact edge along x_h (``w = 0``, rotations free), as the
  clamped-palm structure holds it along z_h (the 30 N grip presses the palm onto the handle along x_h);
- ``fixed_shoulder``: every trunk DOF clamped; ``shoulder_motion``: the pelvis edge clamped, or on a supported
  model (:mod:`handarm.fem.support`) resting on the support's fore-aft spring along x_h (a body on its feet or a
  seat shears as easily sideways as fore-aft: an assumption, no measurement of it is at hand) with the edge's
  rotations held (the legs or seat keep the pelvis level; without it the block would rock freely about its edge).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from skfem import Basis, BilinearForm, ElementTriP2, ElementVector

from handarm.core.errors import ParameterError
from handarm.fem.base_excitation import PalmPartition, enforced_motion
from handarm.fem.conditions import check_condition
from handarm.fem.harmonic import modal_basis, modal_frf
from handarm.fem.materials import Parameters
from handarm.fem.modal import Modes, modal_analysis, modes_up_to
from handarm.fem.model import NU_DEFAULT, ArmModel, RegionAssembler, UnitMatrices, edge_load
from handarm.fem.support import winkler_data
from handarm.fem.system import LinearSystem, Rayleigh
from handarm.geometry.sensors import LOCATION_PROBES

#: Reissner's shear correction factor for a homogeneous rectangular section.
SHEAR_CORRECTION = 5.0 / 6.0
#: The support's spring that acts along x_h on a supported model (module docstring).
LATERAL_SUPPORT = "pelvis_support_h"
#: Components of the plate's DOF vector.
W, THETA_X, THETA_Y = 0, 1, 2


def _curvature(u):
    """``(kappa_xx, kappa_yy, 2 kappa_xy)`` of the rotation fields."""
    gx, gy = u.grad[THETA_X], u.grad[THETA_Y]
    return gx[0], gy[1], gx[1] + gy[0]


def bending_form(nu: float, thickness: float) -> BilinearForm:
    """Bending and transverse shear energy of a unit-modulus layer (module docstring)."""
    D = thickness**3 / (12.0 * (1.0 - nu**2))
    S = SHEAR_CORRECTION * thickness / (2.0 * (1.0 + nu))

    @BilinearForm
    def form(u, v, w):
        ku, kv = _curvature(u), _curvature(v)
        bend = ku[0] * kv[0] + ku[1] * kv[1] + nu * (ku[0] * kv[1] + ku[1] * kv[0]) + 0.5 * (1 - nu) * ku[2] * kv[2]
        gu = (u.grad[W][0] - u[THETA_X], u.grad[W][1] - u[THETA_Y])
        gv = (v.grad[W][0] - v[THETA_X], v.grad[W][1] - v[THETA_Y])
        return D * bend + S * (gu[0] * gv[0] + gu[1] * gv[1])

    return form


def inertia_form(thickness: float) -> BilinearForm:
    """Translational and rotary inertia of a unit-density layer."""
    J = thickness**3 / 12.0

    @BilinearForm
    def form(u, v, w):
        return thickness * u[W] * v[W] + J * (u[THETA_X] * v[THETA_X] + u[THETA_Y] * v[THETA_Y])

    return form


def plate_basis(mesh) -> Basis:
    """Quadratic triangles for ``(w, theta_x, theta_y)``."""
    return Basis(mesh, ElementVector(ElementTriP2(), dim=3))


@dataclass(frozen=True)
class PlateModes:
    """Out-of-plane modes of the arm and what each moves (:func:`describe_plate_modes`)."""

    modes: Modes
    labels: tuple[str, ...]
    segments: tuple[str, ...]
    kinds: tuple[str, ...]

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.modes.frequencies_hz


class PlateArm:
    """The out-of-plane (x_h) motion of an :class:`~handarm.fem.model.ArmModel`'s slab (module docstring).

    Shares the in-plane model's mesh, regions, region order and parameters: ``model.weights(params)`` gives the
    moduli and densities of both.
    """

    #: The hand axis the handle drives this model along (:mod:`handarm.fem.driving_point`).
    drive_axes = ("x",)

    def __init__(self, model: ArmModel):
        if model.contact:
            raise ParameterError("contact", "the out-of-plane arm holds the palm in the grip; build it from a "
                                            "model without the hand-handle contact springs")
        self.model = model
        self.mesh = model.mesh
        self.basis = plate_basis(model.mesh)
        self._assembler = RegionAssembler(self.basis)
        self._units: dict[tuple[float, ...], UnitMatrices] = {}
        # the in-plane model has checked that every sensor is a mesh node
        self.sensor_dofs = {name: int(self.basis.nodal_dofs[W, np.argmin(np.hypot(*(model.mesh.p.T - p).T))])
                            for name, p in model.layout.sensors.items()}

    def unit_matrices(self, params: Parameters | None = None) -> UnitMatrices:
        """Unit region matrices in the in-plane model's region order (springs other than the lateral support
        carry nothing along x_h)."""
        m = self.model
        nus = tuple(NU_DEFAULT if params is None else params.material_of(r, mat).nu
                    for r, mat in zip(m.region_names, m.region_materials))
        if nus not in self._units:
            a, zero = self._assembler, np.zeros(self._assembler.full.nnz)
            K, M = [], []
            for r, nu in zip(m.region_names, nus):
                if r in m.mesh.subdomains:
                    t = m.regions[r].thickness
                    K.append(a.data(bending_form(nu, t), r, 1.0))
                    M.append(a.data(inertia_form(t), r, 1.0))
                else:
                    K.append(winkler_data(a, m.mesh, self.basis, "pelvis", (1.0, 0.0)) if r == LATERAL_SUPPORT
                             else zero)
                    M.append(zero)
            self._units[nus] = UnitMatrices(m.region_names, m.region_materials,
                                            np.array([m.regions[r].thickness for r in m.region_names]),
                                            a.full.indptr.copy(), a.full.indices.copy(), np.array(K), np.array(M))
        return self._units[nus]

    def clamped_dofs(self, condition: str) -> np.ndarray:
        """The grip's ``w`` on the palm contact, and the condition's clamp (module docstring)."""
        return np.union1d(self.grip_dofs(), self._condition_dofs(condition))

    def _condition_dofs(self, condition: str) -> np.ndarray:
        """What the boundary condition holds (module docstring)."""
        check_condition(condition)
        b, m = self.basis, self.model
        if condition == "fixed_shoulder":
            trunk = [r for r, reg in m.regions.items() if reg.segment == "trunk" and r in m.mesh.subdomains]
            held = np.concatenate([b.get_dofs(elements=r).flatten() for r in trunk])
        elif m.supported:
            pelvis = b.get_dofs("pelvis")
            held = np.concatenate([pelvis.nodal[f"u^{c + 1}"] for c in (THETA_X, THETA_Y)]
                                  + [pelvis.facet[f"u^{c + 1}"] for c in (THETA_X, THETA_Y)])
        else:
            held = b.get_dofs("pelvis").flatten()
        return np.unique(held.astype(np.int64))

    @property
    def region_names(self) -> tuple[str, ...]:
        return self.model.region_names

    def weights(self, params: Parameters) -> tuple[np.ndarray, np.ndarray]:
        """Region moduli and densities: the in-plane model's (one body)."""
        return self.model.weights(params)

    def grip_partition(self, condition: str) -> PalmPartition:
        """The grip's ``w`` DOFs, moved by the handle (``r = 1``), and the free DOFs under ``condition``."""
        grip = self.grip_dofs()
        return PalmPartition(grip, np.ones(grip.size), self._free(condition))

    def grip_dofs(self) -> np.ndarray:
        """The ``w`` DOFs of the palm contact edge: the grip, moved by the handle along x_h."""
        d = self.basis.get_dofs("palm_contact")
        return np.concatenate([d.nodal[f"u^{W + 1}"], d.facet[f"u^{W + 1}"]]).astype(np.int64)

    def transmissibility(self, params: Parameters, condition: str, f_hz, damping: Rayleigh,
                         modes: Modes | None = None, fmax: float = 500.0) -> dict[str, np.ndarray]:
        """Sensor over handle acceleration along x_h, the handle moving the grip (complex, per location).

        Enforced motion as in plane (:mod:`handarm.fem.base_excitation`): the constraint mode ``psi`` and the
        relative motion driven by the inertial load ``-L``, by modal superposition with ``damping``'s ratios
        (``modes``, those of :meth:`system` under the same condition, else its modes to 1.5 ``fmax``; plus
        static correction vectors, :func:`~handarm.fem.harmonic.modal_basis`): ``T = psi_s - omega^2 y_s`` per
        unit handle acceleration.
        """
        K, M = self.unit_matrices(params).combine(*self.model.weights(params))
        part = self.grip_partition(condition)
        em, free = enforced_motion(K, M, part), part.free
        index = -np.ones(self.basis.N, np.int64)
        index[free] = np.arange(free.size)
        probes = {loc: index[self.sensor_dofs[p]] for loc, p in LOCATION_PROBES.items()}
        outputs = {loc: sp.csr_matrix(([1.0], ([0], [j])), shape=(1, free.size)) for loc, j in probes.items()}
        system = LinearSystem(M=em.MFF, K=em.KFF, inputs={"grip_x": -em.L}, outputs=outputs, damping=damping)
        f = np.asarray(f_hz, float)
        H = modal_frf(modal_basis(system, "grip_x", fmax=fmax, modes=modes), f).H
        w2 = (2 * np.pi * f) ** 2
        return {loc: em.psi[j] - w2 * H[:, i] for i, (loc, j) in enumerate(probes.items())}

    def system(self, params: Parameters, condition: str, masses: dict[str, float] | None = None, *,
               damping: Rayleigh | None = None, grip: bool = True) -> LinearSystem:
        """The condensed out-of-plane system; outputs ``<probe>.x`` read ``w`` at each sensor. ``masses``: point
        masses (kg) at sensor locations, moving with ``w`` (a strapped accelerometer, as in plane). ``grip=False``
        frees the palm along x_h and gives the input ``palm_x``, a 1 N resultant spread over the palm contact edge
        (the in-plane model's ``palm_loads``, for the force-driven harmonic analysis)."""
        K, M = self.unit_matrices(params).combine(*self.model.weights(params))
        if masses:
            unknown = sorted(set(masses) - set(LOCATION_PROBES))
            if unknown:
                raise ParameterError("masses", f"unknown location {unknown[0]!r}; known: {', '.join(LOCATION_PROBES)}")
            dofs = [self.sensor_dofs[LOCATION_PROBES[loc]] for loc in masses]
            M = (M + sp.csr_matrix((list(map(float, masses.values())), (dofs, dofs)), shape=M.shape)).tocsr()
        free = self._free(condition, grip)
        index = -np.ones(self.basis.N, np.int64)
        index[free] = np.arange(free.size)
        outputs = {f"{name}.x": sp.csr_matrix(([1.0], ([0], [index[d]])), shape=(1, free.size))
                   for name, d in self.sensor_dofs.items() if index[d] >= 0}
        inputs = {} if grip else {"palm_x": self.palm_load()[free]}
        return LinearSystem(M=M[free][:, free].tocsc(), K=K[free][:, free].tocsc(), inputs=inputs, outputs=outputs,
                            damping=damping, meta={"family": "fe_out_of_plane", "condition": condition,
                                                   "free": free, "params": params.name})

    def _free(self, condition: str, grip: bool = True) -> np.ndarray:
        held = self.clamped_dofs(condition) if grip else self._condition_dofs(condition)
        return np.setdiff1d(np.arange(self.basis.N), held)

    def palm_load(self) -> np.ndarray:
        """Unit total force (1 N) along x_h on the palm contact edge, as a uniform traction."""
        return edge_load(self.mesh, self.basis, "palm_contact", (1.0, 0.0, 0.0))

    def modes(self, params: Parameters, condition: str, n_modes: int | None = None, f_cut_hz: float = 750.0,
              masses: dict[str, float] | None = None) -> PlateModes:
        """The first ``n_modes`` out-of-plane modes (all below ``f_cut_hz`` when None), each labelled by
        :func:`describe_plate_modes`; ``masses`` as in :meth:`system`."""
        system = self.system(params, condition, masses)
        modes = modal_analysis(system, n_modes) if n_modes else modes_up_to(system, f_cut_hz)
        full = np.zeros((self.basis.N, len(modes)))
        full[system.meta["free"]] = modes.shapes
        return describe_plate_modes(self, params, modes, full)

    def expand(self, x: np.ndarray, condition: str) -> np.ndarray:
        """Full-length DOF vector(s) from condensed ones of :meth:`system` (zeros on held DOFs)."""
        out = np.zeros((self.basis.N,) + x.shape[1:], dtype=x.dtype)
        out[self._free(condition)] = x
        return out


def _long_axis(mesh, elements: np.ndarray) -> np.ndarray:
    """Unit vector along a segment: the principal axis of its element centroids."""
    c = mesh.p[:, mesh.t[:, elements]].mean(axis=1)
    _, vec = np.linalg.eigh(np.cov(c))
    return vec[:, -1]


def describe_plate_modes(arm: PlateArm, params: Parameters, modes: Modes, full: np.ndarray) -> PlateModes:
    """Each mode's segment (the largest share of kinetic energy) and kind: ``x_h bending`` when ``w`` varies
    along the segment's long axis more than across it, ``torsion`` when across (a twist about the long axis
    moves the segment's two edges in opposite directions); the trunk block has no long axis and bends."""
    units = arm.unit_matrices(params)
    _, rho = arm.model.weights(params)
    seg_of = [arm.model.regions[r].segment for r in units.regions]
    meshed = [r in arm.mesh.subdomains for r in units.regions]
    segments = sorted({s for s, k in zip(seg_of, meshed) if k})
    energy = np.zeros((len(segments), full.shape[1]))
    for i, (s, k) in enumerate(zip(seg_of, meshed)):
        if k:
            energy[segments.index(s)] += rho[i] * np.einsum("im,im->m", full, units.M_region(i) @ full)
    elements = {s: np.concatenate([arm.mesh.subdomains[r] for r, s2, k in zip(units.regions, seg_of, meshed)
                                   if s2 == s and k]) for s in segments}
    axis = {s: _long_axis(arm.mesh, e) for s, e in elements.items()}
    names, kinds = [], []
    for m in range(full.shape[1]):
        seg = segments[int(np.argmax(energy[:, m]))]
        g = arm.basis.interpolate(full[:, m]).grad[W][:, elements[seg]]
        d = axis[seg]
        along = float(np.sum((d[0] * g[0] + d[1] * g[1]) ** 2))
        across = float(np.sum((-d[1] * g[0] + d[0] * g[1]) ** 2))
        names.append(seg)
        kinds.append("x_h bending" if seg == "trunk" or along >= across else "torsion")
    labels = tuple(f"out-of-plane {s.replace('_', ' ')} {k}" for s, k in zip(names, kinds))
    return PlateModes(modes, labels, tuple(names), tuple(kinds))
