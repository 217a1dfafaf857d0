"""The plane-stress FE model of the arm: unit region matrices, boundary conditions, sensors and loads.

Assembly happens once per mesh. Each region ``r`` gets its stiffness with unit Young's modulus and its mass with
unit density (times the region's out-of-plane thickness), so that for any parameter set

``K = sum_r E_r K_r(nu_r)``  and  ``M = sum_r rho_r M_r``

are recombined in microseconds on a common sparsity pattern (calibration, sweeps and the sensitivities
``dK/dE_r = K_r``, ``dM/drho_r = M_r`` depend on this). The unit stiffness depends on the region's Poisson ratio
(not linearly); it is assembled for the ratio in the parameter set, once per distinct ratio and region (cached).

Elements: quadratic triangles (``ElementVector(ElementTriP2())``), the analogue of the paper's 8-node Plane183,
on the first-order gmsh mesh (which keeps the named boundaries and point groups). Plane stress: the arm segments
are thin in the out-of-plane direction compared with their length and free on their faces.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from skfem import Basis, BilinearForm, ElementTriP2, ElementVector, FacetBasis, LinearForm, MeshTri, asm
from skfem.helpers import dot
from skfem.models.elasticity import linear_elasticity

from handarm.core.errors import DataFileError, ParameterError
from handarm.fem.conditions import check_condition
from handarm.fem.contact import contact_direction, contact_regions
from handarm.fem.materials import Material, Parameters, check_range
from handarm.fem.support import SUPPORT_REGIONS, support_regions, winkler_data
from handarm.fem.system import LinearSystem, Rayleigh
from handarm.geometry.arm import STUDY_MESH_SIZE
from handarm.geometry.layout import Layout, Region
from handarm.geometry.sensors import AXIS_COMPONENT, LOCATION_PROBES

#: Poisson ratio the unit stiffness is first assembled with (Table 2's value for every tissue).
NU_DEFAULT = 0.3


@BilinearForm
def unit_mass(u, v, w):
    """Consistent mass with unit density."""
    return dot(u, v)


def plane_stress_lame(E: float, nu: float) -> tuple[float, float]:
    """Plane-stress Lame parameters ``(lambda*, mu) = (E nu / (1 - nu^2), E / (2 (1 + nu)))``.

    Written out rather than taken from ``skfem.models.elasticity``: the meaning of its ``plane_stress`` helper
    changed between releases (in 12.0 it returns these Lame parameters; older notes feed its result to
    ``lame_parameters``, which then gives a material ~2.6x too soft). The strip verification test pins this.
    """
    return E * nu / (1.0 - nu**2), E / (2.0 * (1.0 + nu))


@dataclass(frozen=True)
class UnitMatrices:
    """Per-region unit matrices stored on one common CSR pattern: ``K = (E @ K_data)`` on ``(indptr, indices)``."""

    regions: tuple[str, ...]
    materials: tuple[str, ...]
    thickness: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    K_data: np.ndarray
    M_data: np.ndarray

    @property
    def n(self) -> int:
        return len(self.indptr) - 1

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))

    def combine(self, E: np.ndarray, rho: np.ndarray) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Global ``K`` and ``M`` for region moduli ``E`` and densities ``rho`` (arrays over ``regions``)."""
        return self.matrix(np.asarray(E) @ self.K_data), self.matrix(np.asarray(rho) @ self.M_data)

    def K_region(self, i: int) -> sp.csr_matrix:
        return self.matrix(self.K_data[i])

    def M_region(self, i: int) -> sp.csr_matrix:
        return self.matrix(self.M_data[i])

    def restricted(self, dofs: np.ndarray | None = None) -> tuple[list[sp.csr_matrix], list[sp.csr_matrix]]:
        """Every region's K and M on its own non-zero entries, restricted to ``dofs`` (renumbered 0..n-1; all
        DOFs when None): the cheap form for products with a basis (a region touches a small part of the arm)."""
        index = np.arange(self.n) if dofs is None else -np.ones(self.n, np.int64)
        if dofs is not None:
            index[dofs] = np.arange(len(dofs))
        n = self.n if dofs is None else len(dofs)
        rows, cols = index[np.repeat(np.arange(self.n), np.diff(self.indptr))], index[self.indices]
        inside = (rows >= 0) & (cols >= 0)
        out: tuple[list, list] = ([], [])
        for table, dst in ((self.K_data, out[0]), (self.M_data, out[1])):
            for d in table:
                k = inside & (d != 0)
                dst.append(sp.csr_matrix((d[k], (rows[k], cols[k])), shape=(n, n)))
        return out


class RegionAssembler:
    """Scatters region matrices onto the common pattern of every pair of DOFs sharing an element (the in-plane
    arm's and the out-of-plane plate's, :mod:`handarm.fem.plate`, on their own bases)."""

    def __init__(self, basis: Basis):
        # Built from the connectivity, not from an assembled matrix, whose structural zeros (e.g. x-y mass
        # coupling) may have been dropped.
        ed = basis.element_dofs
        nloc = ed.shape[0]
        rows = np.repeat(ed, nloc, axis=0).ravel()
        cols = np.tile(ed, (nloc, 1)).ravel()
        full = sp.csr_matrix((np.ones(rows.size), (rows, cols)), shape=(basis.N, basis.N))
        full.sum_duplicates()
        full.sort_indices()
        self.full = full
        self.position = sp.csr_matrix((np.arange(1, full.nnz + 1, dtype=float), full.indices, full.indptr),
                                      shape=full.shape)
        self.basis = basis

    def data(self, form: BilinearForm, region: str, thickness: float) -> np.ndarray:
        A = asm(form, self.basis.with_elements(region)).tocoo()
        pos = np.asarray(self.position[A.row, A.col]).ravel().astype(np.int64) - 1
        if (pos < 0).any():
            raise RuntimeError(f"region {region}: entries outside the global pattern")
        out = np.zeros(self.full.nnz)
        np.add.at(out, pos, A.data * thickness)
        return out

    def stiffness(self, region: str, thickness: float, nu: float) -> np.ndarray:
        return self.data(linear_elasticity(*plane_stress_lame(1.0, nu)), region, thickness)


def edge_load(mesh, basis: Basis, boundary: str, direction) -> np.ndarray:
    """The load vector of a uniform traction along ``direction`` (one weight per field component of ``basis``)
    over the named boundary, scaled so that its resultant is 1 N (the palm's handle force, in plane and out)."""
    facets = mesh.boundaries[boundary]
    ends = mesh.p[:, mesh.facets[:, facets]]
    length = float(np.linalg.norm(ends[:, 1] - ends[:, 0], axis=0).sum())
    d = np.asarray(direction, float) / length
    return asm(LinearForm(lambda v, w: sum(di * v[i] for i, di in enumerate(d) if di)),
               FacetBasis(mesh, basis.elem, facets=facets))


def mesh_meta(mesh_path: str | Path) -> tuple[Layout, dict]:
    """The layout and the element sizes (``mesh_size``, ``wall_elements``...) beside a mesh written by
    :func:`~handarm.geometry.arm.build_mesh`; a missing or malformed file is named."""
    mesh_path = Path(mesh_path)
    meta_path = mesh_path.with_suffix(".json")
    for p in (mesh_path, meta_path):
        if not p.exists():
            raise DataFileError(p, "not found (run `handarm mesh` first)")
    try:
        meta = json.loads(meta_path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DataFileError(meta_path, f"not valid JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise DataFileError(meta_path, "must hold a JSON object (the layout)")
    return Layout.from_dict(meta, source=str(meta_path)), meta


class ArmModel:
    """The FE model of one :class:`~handarm.geometry.layout.Layout` on its gmsh mesh.

    Parameters
    ----------
    mesh
        The first-order triangle mesh with the layout's named physical groups.
    layout
        The layout the mesh was built from (regions with materials and thicknesses, sensors, edges).
    source
        Where the model came from (a mesh file), named in error messages.

    Build one with :meth:`of_subject` (in memory, from a subject's measurements) or :meth:`from_file` (a mesh
    written by ``handarm mesh``).
    """

    @classmethod
    def of_layout(cls, layout: Layout, *, mesh_size: float = STUDY_MESH_SIZE, wall_elements: int = 1,
                  work_dir: str | Path | None = None, support: bool = False, contact: bool = False) -> ArmModel:
        """Mesh a layout (gmsh writes through a temporary folder in ``work_dir``) and build its model."""
        import tempfile

        from handarm.geometry.arm import build_mesh

        with tempfile.TemporaryDirectory(dir=work_dir) as tmp:
            path = build_mesh(layout, Path(tmp) / "arm.msh", mesh_size=mesh_size, wall_elements=wall_elements)
            return cls(_load_mesh(path), layout, source="<memory>", support=support, contact=contact)

    @classmethod
    def of_subject(cls, subject, *, elbow_angle_deg: float = 180.0, mesh_size: float = STUDY_MESH_SIZE,
                   wall_elements: int = 1, work_dir: str | Path | None = None, support: bool = False,
                   contact: bool = False) -> ArmModel:
        """The model of one subject (a :class:`~handarm.geometry.anthropometry.Subject`): anthropometry ->
        layout -> gmsh mesh -> model, with nothing left on disk."""
        from handarm.geometry.layout import build_layout

        return cls.of_layout(build_layout(subject, elbow_angle_deg=elbow_angle_deg), mesh_size=mesh_size,
                             wall_elements=wall_elements, work_dir=work_dir, support=support,
                             contact=contact)

    @classmethod
    def from_file(cls, mesh_path: str | Path, *, support: bool = False, contact: bool = False) -> ArmModel:
        """The model of a mesh written by :func:`~handarm.geometry.arm.build_mesh` (``.msh`` + layout ``.json``)."""
        layout, _ = mesh_meta(mesh_path)
        return cls(_load_mesh(Path(mesh_path)), layout, source=str(mesh_path), support=support, contact=contact)

    def __init__(self, mesh: MeshTri, layout: Layout, *, source: str = "<memory>", support: bool = False,
                 contact: bool = False):
        """``support``: the pelvis edge rests on a compliant foundation (regions ``pelvis_support_h`` and ``_v``,
        :mod:`handarm.fem.support`) instead of the clamp of the shoulder-motion condition; ``contact``: the model
        has the hand-handle contact springs (:mod:`handarm.fem.contact`, the ``contact`` grip)."""
        self.mesh, self.layout, self.source, self.supported, self.contact = mesh, layout, source, support, contact
        self.regions: dict[str, Region] = layout.by_name
        self._check_partition()
        # Winkler regions: region -> (boundary, direction); massless, no elements of their own
        self._springs: dict[str, tuple[str, np.ndarray]] = {}
        if support:
            self.regions = {**self.regions, **support_regions(layout)}
            self._springs.update({r: ("pelvis", np.array(d)) for r, d in SUPPORT_REGIONS.items()})
        if contact:
            self.regions = {**self.regions, **contact_regions(layout)}
            self._springs.update({r: ("palm_contact", contact_direction(layout, r)) for r in contact_regions(layout)})
        self.basis = Basis(self.mesh, ElementVector(ElementTriP2()))
        self.components = self.basis.split_indices()  # [x dofs, y dofs]
        self.sensor_dofs = self._sensor_dofs()
        self.region_names = tuple(self.regions)
        self.region_materials = tuple(r.material for r in self.regions.values())
        self._assembler = RegionAssembler(self.basis)
        t = [self.regions[r].thickness for r in self.region_names]
        self._M = np.array([np.zeros(self._assembler.full.nnz) if r in self._springs else
                            self._assembler.data(unit_mass, r, ti) for r, ti in zip(self.region_names, t)])
        self._K: dict[tuple[str, float], np.ndarray] = {}
        self._units: dict[tuple[float, ...], UnitMatrices] = {}

    # --- structure -----------------------------------------------------------------------------------
    def _check_partition(self) -> None:
        count = np.zeros(self.mesh.nelements, int)
        for name in self.regions:
            if name not in self.mesh.subdomains:
                raise DataFileError(self.source, f"region {name!r} of the layout has no elements in the mesh")
            count[self.mesh.subdomains[name]] += 1
        if (count != 1).any():
            raise DataFileError(self.source, f"{int((count != 1).sum())} elements are not in exactly one region")

    def _sensor_dofs(self) -> dict[str, tuple[int, int]]:
        """DOFs (x, y) of the vertex nearest each sensor point; the sensors are embedded nodes."""
        out = {}
        p = self.mesh.p
        for name, (x, y) in self.layout.sensors.items():
            d = np.hypot(p[0] - x, p[1] - y)
            v = int(np.argmin(d))
            if d[v] > 1e-9:
                raise DataFileError(self.source, f"sensor {name} is not a mesh node (nearest {d[v]:.3g} m away)")
            out[name] = (int(self.basis.nodal_dofs[0, v]), int(self.basis.nodal_dofs[1, v]))
        return out

    def unit_matrices(self, params: Parameters | None = None) -> UnitMatrices:
        """The unit region matrices for the Poisson ratios of ``params`` (Table 2's 0.3 when None)."""
        nus = tuple(NU_DEFAULT if params is None else params.material_of(r, m).nu
                    for r, m in zip(self.region_names, self.region_materials))
        if nus not in self._units:
            for r, nu in zip(self.region_names, nus):
                if (r, nu) not in self._K:
                    self._K[(r, nu)] = (winkler_data(self._assembler, self.mesh, self.basis, *self._springs[r])
                                        if r in self._springs
                                        else self._assembler.stiffness(r, self.regions[r].thickness, nu))
            K = np.array([self._K[(r, nu)] for r, nu in zip(self.region_names, nus)])
            a = self._assembler.full
            self._units[nus] = UnitMatrices(self.region_names, self.region_materials,
                                            np.array([self.regions[r].thickness for r in self.region_names]),
                                            a.indptr.copy(), a.indices.copy(), K, self._M)
        return self._units[nus]

    @cached_property
    def palm_loads(self) -> dict[str, np.ndarray]:
        """Unit total force (1 N) on the palm contact edge, in z (x) and y.

        The handle force is spread as a uniform traction over the palm contact edge (the distal face of the
        palm, where the handle sits in the paper's extended-arm grip), so that its resultant is 1 N.
        """
        return {axis: edge_load(self.mesh, self.basis, "palm_contact", np.eye(2)[comp])
                for axis, comp in AXIS_COMPONENT.items()}

    def clamped_dofs(self, condition: str) -> np.ndarray:
        """DOFs fixed by a boundary condition (:mod:`handarm.fem.conditions`).

        ``fixed_shoulder``: the whole trunk clamped (paper section 2.1.1), i.e. every DOF of a trunk element,
        including those on the trunk's interface with the shoulder joint. ``shoulder_motion``: only the pelvis
        edge clamped (section 2.1.2), or nothing on a supported model (the support holds the pelvis).
        """
        check_condition(condition)
        if condition == "shoulder_motion" and self.supported:
            return np.zeros(0, dtype=np.int64)
        trunk = [r for r, reg in self.regions.items() if reg.segment == "trunk" and r in self.mesh.subdomains]
        if condition == "fixed_shoulder" and trunk:  # the trunk block with its bands, when it has them
            return np.unique(np.concatenate([self.basis.get_dofs(elements=r).flatten() for r in trunk]))
        return self.basis.get_dofs("pelvis").flatten()

    def free_dofs(self, condition: str) -> np.ndarray:
        return np.setdiff1d(np.arange(self.basis.N), self.clamped_dofs(condition))

    # --- parameters -> system ---------------------------------------------------------------------------
    def material(self, params: Parameters, region: str) -> Material:
        """The material of ``region`` under ``params``; a per-region override is range-checked against the
        region's material (unless the set allows out-of-range values)."""
        m = params.material_of(region, self.regions[region].material)
        if region in params.overrides and not params.allow_out_of_range:
            check_range(self.regions[region].material, m, label=region)
        return m

    def weights(self, params: Parameters) -> tuple[np.ndarray, np.ndarray]:
        """Region moduli and densities (arrays over :attr:`region_names`) of a parameter set."""
        unknown = [r for r in params.overrides if r not in self.regions]
        if unknown:
            raise ParameterError("overrides", f"no region {unknown[0]!r} in this model; known: {list(self.regions)}")
        mats = [self.material(params, r) for r in self.region_names]
        return np.array([m.E for m in mats]), np.array([m.rho for m in mats])

    def matrices(self, params: Parameters) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Full (unconstrained) K and M."""
        return self.unit_matrices(params).combine(*self.weights(params))

    def system(self, params: Parameters, condition: str, damping: Rayleigh | None = None,
               masses: dict[str, float] | None = None) -> LinearSystem:
        """The condensed linear system for a parameter set and boundary condition.

        Inputs ``palm_z`` and ``palm_y`` are 1 N resultants on the palm contact edge; outputs are the sixteen
        probe displacements ``<Location>_<b|m>.<z|y>`` (``Palm_b.z``, ...). ``masses``: point masses (kg) on both
        DOFs of a sensor location's node (``wrist``, ``elbow``, ``shoulder``: a strapped accelerometer, as in a
        :class:`~handarm.fem.variant.Variant`).
        """
        K, M = self.matrices(params)
        if masses:
            dofs, vals = [], []
            for loc, m in masses.items():
                if loc not in LOCATION_PROBES:
                    raise ParameterError("masses", f"unknown location {loc!r}; known: {', '.join(LOCATION_PROBES)}")
                dofs += list(self.sensor_dofs[LOCATION_PROBES[loc]])
                vals += [float(m)] * 2
            M = (M + sp.csr_matrix((vals, (dofs, dofs)), shape=M.shape)).tocsr()
        free = self.free_dofs(condition)
        index = -np.ones(self.basis.N, int)
        index[free] = np.arange(free.size)
        outputs = {}
        for name, dofs in self.sensor_dofs.items():
            for axis, comp in AXIS_COMPONENT.items():
                j = index[dofs[comp]]
                if j < 0:
                    raise ParameterError("condition", f"sensor {name} is clamped under {condition}")
                outputs[f"{name}.{axis}"] = sp.csr_matrix(([1.0], ([0], [j])), shape=(1, free.size))
        inputs = {f"palm_{a}": v[free] for a, v in self.palm_loads.items()}
        return LinearSystem(M=M[free][:, free].tocsc(), K=K[free][:, free].tocsc(), inputs=inputs,
                            outputs=outputs, damping=damping,
                            meta={"family": "fe", "condition": condition, "free": free, "params": params.name})

    def expand(self, x: np.ndarray, condition: str) -> np.ndarray:
        """Full-length DOF vector(s) from condensed ones (zeros on clamped DOFs)."""
        free = self.free_dofs(condition)
        out = np.zeros((self.basis.N,) + x.shape[1:], dtype=x.dtype)
        out[free] = x
        return out

    def region_areas(self) -> dict[str, float]:
        """2D area of each region with elements from the mesh (sum of its element areas; the Winkler springs of
        the support and the contact have none)."""
        p, t = self.mesh.p, self.mesh.t
        a = 0.5 * np.abs((p[0, t[1]] - p[0, t[0]]) * (p[1, t[2]] - p[1, t[0]])
                         - (p[0, t[2]] - p[0, t[0]]) * (p[1, t[1]] - p[1, t[0]]))
        return {r: float(a[self.mesh.subdomains[r]].sum()) for r in self.regions if r not in self._springs}


def _load_mesh(path: Path) -> MeshTri:
    with open(path, "rb") as fh:
        if not fh.read(64).lstrip().startswith(b"$MeshFormat"):
            raise DataFileError(path, "not a gmsh .msh file (no $MeshFormat header)")
    try:
        return MeshTri.load(str(path))
    except (Exception, SystemExit) as exc:  # meshio raises many types (and exits) for a wrong format
        raise DataFileError(path, f"cannot be read as a gmsh mesh ({exc})") from None
