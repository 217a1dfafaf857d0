"""The plane-stress FE model of the arm: unit region matrices, boundary conditions, sensors and loads.

Assembly happens once per mesh. Each region ``r`` gets its stiffness with unit Young's modulus and its mass with
unit density (times the region's out-of-plane thickness), so that for any parameter set

``K = sum_r E_r K_r``  and  ``M = sum_r rho_r M_r``

are recombined in microseconds on a common sparsity pattern (calibration, sweeps and the sensitivities
``dK/dE_r = K_r``, ``dM/drho_r = M_r`` depend on this).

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

from handarm.errors import DataFileError, ParameterError
from handarm.fem.materials import Parameters
from handarm.fem.system import LinearSystem, Rayleigh

CONDITIONS = ("fixed_shoulder", "shoulder_motion")
#: Model axes: x is ISO 5349-1 z_h (along the extended arm), y is y_h.
AXES = {"z": 0, "y": 1}


@BilinearForm
def unit_mass(u, v, w):
    """Consistent mass with unit density."""
    return dot(u, v)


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


def plane_stress_lame(E: float, nu: float) -> tuple[float, float]:
    """Plane-stress Lame parameters ``(lambda*, mu) = (E nu / (1 - nu^2), E / (2 (1 + nu)))``.

    Written out rather than taken from ``skfem.models.elasticity``: the meaning of its ``plane_stress`` helper
    changed between releases (in 12.0 it returns these Lame parameters; older notes feed its result to
    ``lame_parameters``, which then gives a material ~2.6x too soft). The strip verification test pins this.
    """
    return E * nu / (1.0 - nu**2), E / (2.0 * (1.0 + nu))


def _unit_stiffness(nu: float) -> BilinearForm:
    return linear_elasticity(*plane_stress_lame(1.0, nu))


def assemble_unit(mesh, basis, regions: dict[str, dict], nu: dict[str, float]) -> UnitMatrices:
    """Assemble the unit matrices of every region (``regions`` from the mesh's layout JSON)."""
    # The common pattern: every pair of DOFs sharing an element (built from the connectivity, not from an
    # assembled matrix, whose structural zeros - e.g. x-y mass coupling - may have been dropped).
    ed = basis.element_dofs
    nloc = ed.shape[0]
    rows = np.repeat(ed, nloc, axis=0).ravel()
    cols = np.tile(ed, (nloc, 1)).ravel()
    full = sp.csr_matrix((np.ones(rows.size), (rows, cols)), shape=(basis.N, basis.N))
    full.sum_duplicates()
    full.sort_indices()
    pattern = sp.csr_matrix((np.arange(1, full.nnz + 1, dtype=float), full.indices, full.indptr), shape=full.shape)
    names = [r for r in regions if r in mesh.subdomains]
    missing = [r for r in regions if r not in mesh.subdomains]
    if missing:
        raise DataFileError("mesh", f"regions {missing} of the layout have no elements in the mesh")
    Kd = np.zeros((len(names), full.nnz))
    Md = np.zeros((len(names), full.nnz))
    t = np.array([regions[r]["thickness"] for r in names])
    for i, r in enumerate(names):
        sub = basis.with_elements(r)
        for data, A in ((Kd, asm(_unit_stiffness(nu[regions[r]["material"]]), sub)), (Md, asm(unit_mass, sub))):
            A = A.tocoo()
            pos = np.asarray(pattern[A.row, A.col]).ravel().astype(np.int64) - 1
            if (pos < 0).any():
                raise RuntimeError(f"region {r}: entries outside the global pattern")
            np.add.at(data[i], pos, A.data * t[i])
    return UnitMatrices(tuple(names), tuple(regions[r]["material"] for r in names), t,
                        full.indptr.copy(), full.indices.copy(), Kd, Md)


class ArmModel:
    """The FE model built from a mesh file written by :func:`handarm.geometry.arm.build_mesh`.

    Parameters
    ----------
    mesh_path
        ``.msh`` file; its companion ``.json`` (same stem) holds the layout: materials, thicknesses, sensors.
    """

    @classmethod
    def of_subject(cls, subject, *, mesh_size: float = 0.012, wall_elements: int = 1,
                   work_dir: str | Path | None = None) -> ArmModel:
        """The model of one subject (a :class:`~handarm.geometry.anthropometry.Subject`), meshed in a temporary
        folder: anthropometry -> layout -> gmsh mesh -> model, with nothing left on disk (``work_dir``: where
        the temporary folder goes)."""
        import tempfile

        from handarm.geometry.arm import build_mesh
        from handarm.geometry.layout import build_layout

        with tempfile.TemporaryDirectory(dir=work_dir) as tmp:
            return cls(build_mesh(build_layout(subject), Path(tmp) / "arm.msh", mesh_size=mesh_size,
                                  wall_elements=wall_elements))

    def __init__(self, mesh_path: str | Path):
        mesh_path = Path(mesh_path)
        meta_path = mesh_path.with_suffix(".json")
        for p in (mesh_path, meta_path):
            if not p.exists():
                raise DataFileError(p, "not found (run `handarm mesh` first)")
        try:
            self.meta = json.loads(meta_path.read_text())
        except json.JSONDecodeError as exc:
            raise DataFileError(meta_path, f"not valid JSON ({exc})") from None
        with open(mesh_path, "rb") as fh:
            if not fh.read(64).lstrip().startswith(b"$MeshFormat"):
                raise DataFileError(mesh_path, "not a gmsh .msh file (no $MeshFormat header)")
        try:
            self.mesh = MeshTri.load(str(mesh_path))
        except (Exception, SystemExit) as exc:  # meshio raises many types (and exits) for a wrong format
            raise DataFileError(mesh_path, f"cannot be read as a gmsh mesh ({exc})") from None
        self.path = mesh_path
        self.regions: dict[str, dict] = self.meta["regions"]
        self._check_partition()
        self.basis = Basis(self.mesh, ElementVector(ElementTriP2()))
        nu = {m: 0.3 for m in {r["material"] for r in self.regions.values()}}
        self.unit = assemble_unit(self.mesh, self.basis, self.regions, nu)
        self.components = self.basis.split_indices()  # [x dofs, y dofs]
        self.sensor_dofs = self._sensor_dofs()

    # --- structure -----------------------------------------------------------------------------------
    def _check_partition(self) -> None:
        count = np.zeros(self.mesh.nelements, int)
        for name in self.regions:
            if name not in self.mesh.subdomains:
                raise DataFileError(self.path, f"region {name!r} missing from the mesh")
            count[self.mesh.subdomains[name]] += 1
        if (count != 1).any():
            raise DataFileError(self.path, f"{int((count != 1).sum())} elements are not in exactly one region")

    def _sensor_dofs(self) -> dict[str, tuple[int, int]]:
        """DOFs (x, y) of the vertex nearest each sensor point; the sensors are embedded nodes."""
        out = {}
        p = self.mesh.p
        for name, (x, y) in self.meta["sensors"].items():
            d = np.hypot(p[0] - x, p[1] - y)
            v = int(np.argmin(d))
            if d[v] > 1e-9:
                raise DataFileError(self.path, f"sensor {name} is not a mesh node (nearest {d[v]:.3g} m away)")
            out[name] = (int(self.basis.nodal_dofs[0, v]), int(self.basis.nodal_dofs[1, v]))
        return out

    @cached_property
    def palm_loads(self) -> dict[str, np.ndarray]:
        """Unit total force (1 N) on the palm contact edge, in z (x) and y.

        The handle force is spread as a uniform traction over the palm contact edge (the distal face of the
        palm, where the handle sits in the paper's extended-arm grip), so that its resultant is 1 N.
        """
        facets = self.mesh.boundaries["palm_contact"]
        fb = FacetBasis(self.mesh, self.basis.elem, facets=facets)
        ends = self.mesh.p[:, self.mesh.facets[:, facets]]
        length = float(np.linalg.norm(ends[:, 1] - ends[:, 0], axis=0).sum())
        out = {}
        for axis, comp in AXES.items():
            d = np.zeros(2)
            d[comp] = 1.0 / length
            out[axis] = asm(LinearForm(lambda v, w, d=d: d[0] * v[0] + d[1] * v[1]), fb)
        return out

    def clamped_dofs(self, condition: str) -> np.ndarray:
        """DOFs fixed by a boundary condition.

        ``fixed_shoulder``: the whole trunk clamped (paper section 2.1.1), i.e. every DOF of a trunk element,
        including those on the trunk's interface with the shoulder joint. ``shoulder_motion``: only the pelvis
        edge clamped (section 2.1.2).
        """
        if condition == "fixed_shoulder":
            return self.basis.get_dofs(elements="trunk").flatten() if "trunk" in self.mesh.subdomains \
                else self.basis.get_dofs("pelvis").flatten()
        if condition == "shoulder_motion":
            return self.basis.get_dofs("pelvis").flatten()
        raise ParameterError("condition", f"unknown condition {condition!r}; known: {', '.join(CONDITIONS)}")

    def free_dofs(self, condition: str) -> np.ndarray:
        return np.setdiff1d(np.arange(self.basis.N), self.clamped_dofs(condition))

    # --- parameters -> system ---------------------------------------------------------------------------
    def weights(self, params: Parameters) -> tuple[np.ndarray, np.ndarray]:
        """Region moduli and densities (arrays over ``unit.regions``) of a parameter set."""
        mats = [params.material_of(r, m) for r, m in zip(self.unit.regions, self.unit.materials)]
        return np.array([m.E for m in mats]), np.array([m.rho for m in mats])

    def matrices(self, params: Parameters) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Full (unconstrained) K and M."""
        return self.unit.combine(*self.weights(params))

    def system(self, params: Parameters, condition: str, damping: Rayleigh | None = None) -> LinearSystem:
        """The condensed linear system for a parameter set and boundary condition.

        Inputs ``palm_z`` and ``palm_y`` are 1 N resultants on the palm contact edge; outputs are the sixteen
        probe displacements ``<Location>_<b|m>.<z|y>`` (``Palm_b.z``, ...).
        """
        K, M = self.matrices(params)
        free = self.free_dofs(condition)
        index = -np.ones(self.basis.N, int)
        index[free] = np.arange(free.size)
        outputs = {}
        for name, dofs in self.sensor_dofs.items():
            for axis, comp in AXES.items():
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
        """2D area of each region from the mesh (sum of its element areas)."""
        p, t = self.mesh.p, self.mesh.t
        a = 0.5 * np.abs((p[0, t[1]] - p[0, t[0]]) * (p[1, t[2]] - p[1, t[0]])
                         - (p[0, t[2]] - p[0, t[0]]) * (p[1, t[1]] - p[1, t[0]]))
        return {r: float(a[self.mesh.subdomains[r]].sum()) for r in self.regions}
