"""Gmsh (OpenCASCADE kernel) mesh of a :class:`~handarm.geometry.layout.Layout`.

In the style of the gmsh tutorials: one parametric function, :func:`build_mesh`, builds the geometry from the
layout's polygons, makes it conforming, names every physical group and meshes it.

1. Each region polygon becomes an OCC plane surface; each sensor point a geometry point.
2. ``occ.fragment`` (tutorial t16/t21) splits overlapping surfaces into conforming pieces and embeds the sensor
   points as mesh nodes (lower-dimensional entities are embedded automatically by OCC fragment, tutorial t15).
3. Each piece goes to the region of highest priority among the inputs it came from (bone inside muscle, marrow
   inside cortical bone), read from fragment's parent-to-child map rather than from centroids (a ring of muscle
   around a bone has its centroid inside the bone).
4. Named physical groups: one per region (``upper_arm_cortical``, ``forearm_muscle``, ``trunk``, ...), the
   ``pelvis`` and ``palm_contact`` curves, and one point group per sensor (``Palm_b``, ``Palm_m``, ...).
   scikit-fem reads only *named* groups, and gmsh saves only elements in some physical group.
5. Mesh sizes: ``mesh_size`` in the limb, twice that in the trunk, and ``wall_elements`` elements through the
   thinnest cortical wall: the walls are the thin features that control bending stiffness.
6. A first-order mesh is written (MSH 4.1): the FE code uses quadratic (P2) elements on it, which keeps the named
   boundaries and point probes that a tri6 file would lose.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from handarm.core.errors import ParameterError, require_positive
from handarm.core.io import atomic_path, write_text
from handarm.geometry.layout import Layout

#: Element size in the limb (m) of the pipeline's model (``make results``): the first ten frequencies are
#: converged to well inside the measurement scatter (``results/verification/mesh_convergence.md``).
MESH_SIZE = 0.006
#: Element size (m) of the models built many times over (virtual laboratory, diagnosis, studies): a quarter of the
#: elements of ``MESH_SIZE`` for a small change in the frequencies (same convergence table).
STUDY_MESH_SIZE = 0.012
#: Element sizes of the convergence table (``handarm convergence``): the studies' and the pipeline's among them.
CONVERGENCE_SIZES = (0.015, 0.012, 0.009, 0.006, 0.004)
TRUNK_SIZE_FACTOR = 2.0


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * ab)))


def build_mesh(layout: Layout, path: str | Path, *, mesh_size: float = MESH_SIZE, wall_elements: int = 2,
               verbose: bool = False) -> Path:
    """Mesh the layout with gmsh and write ``path`` (``.msh``) and ``path.with_suffix('.json')`` atomically.

    Parameters
    ----------
    layout
        Regions, sensors and edges from :func:`~handarm.geometry.layout.build_layout`.
    path
        Output mesh file (MSH 4.1, first order).
    mesh_size
        Target element size in the limb (m); the trunk uses twice this.
    wall_elements
        Number of elements through the thinnest cortical wall (>= 1).
    verbose
        Print gmsh's log.

    Returns
    -------
    Path
        The mesh file. Its companion JSON holds the layout (:meth:`Layout.to_dict`).
    """
    import gmsh

    mesh_size = require_positive("mesh_size", mesh_size)
    if int(wall_elements) != wall_elements or wall_elements < 1:
        raise ParameterError("wall_elements", f"must be an integer >= 1, got {wall_elements!r}")
    path = Path(path)
    if path.suffix != ".msh":
        raise ParameterError("path", f"mesh file must end in .msh, got {path.name!r}")
    wall = _thinnest_wall(layout)
    wall_size = min(mesh_size, wall / wall_elements) if wall else mesh_size

    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 1 if verbose else 0)
        gmsh.model.add("handarm")
        owner = _conforming_pieces(gmsh, layout)  # steps 1-3
        _name_groups(gmsh, layout, owner)  # step 4
        _set_sizes(gmsh, layout, owner, mesh_size, wall_size)  # step 5
        gmsh.model.mesh.generate(2)
        # 6. Write atomically: a later step trusts the .msh only if it is complete.
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        with atomic_path(path) as tmp:
            gmsh.write(str(tmp))
    finally:
        gmsh.finalize()
    meta = layout.to_dict() | {"mesh_size": mesh_size, "wall_size": wall_size, "wall_elements": int(wall_elements)}
    write_text(path.with_suffix(".json"), json.dumps(meta, indent=2))
    return path


def _conforming_pieces(gmsh, layout: Layout) -> dict[int, int]:
    """Steps 1-3: surfaces and sensor points, fragmented; returns ``surface tag -> index of its region``."""
    occ = gmsh.model.occ
    inputs: list[tuple[int, int]] = []
    for region in layout.regions:
        pts = [occ.addPoint(float(x), float(y), 0.0) for x, y in region.polygon]
        lines = [occ.addLine(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts))]
        inputs.append((2, occ.addPlaneSurface([occ.addCurveLoop(lines)])))
    sensor_tags = [(0, occ.addPoint(x, y, 0.0)) for x, y in layout.sensors.values()]
    _, children = occ.fragment(inputs, sensor_tags)
    occ.synchronize()
    owner: dict[int, int] = {}
    for i, region in enumerate(layout.regions):
        for dim, tag in children[i]:
            if dim != 2:
                continue
            j = owner.get(tag)
            if j is None or region.priority > layout.regions[j].priority:
                owner[tag] = i
            elif region.priority == layout.regions[j].priority and layout.regions[j].name != region.name:
                raise ParameterError("layout", f"regions {region.name!r} and {layout.regions[j].name!r} "
                                               "overlap with equal priority")
    return owner


def _name_groups(gmsh, layout: Layout, owner: dict[int, int]) -> None:
    """Step 4: one named physical group per region, per boundary edge and per sensor point."""
    by_name: dict[str, list[int]] = {}
    for tag, i in sorted(owner.items()):
        by_name.setdefault(layout.regions[i].name, []).append(tag)
    for name, tags in by_name.items():
        gmsh.model.addPhysicalGroup(2, tags, name=name)
    for name, (a, b) in (("pelvis", layout.pelvis_edge), ("palm_contact", layout.palm_edge)):
        a, b = np.asarray(a), np.asarray(b)
        tol = 1e-7 * max(1.0, float(np.linalg.norm(b - a)))
        curves = []
        for _, c in gmsh.model.getEntities(1):
            ends = [np.array(gmsh.model.getValue(0, p, [])[:2])
                    for _, p in gmsh.model.getBoundary([(1, c)], oriented=False)]
            mid = np.array(gmsh.model.occ.getCenterOfMass(1, c)[:2])
            if all(_segment_distance(q, a, b) < tol for q in [*ends, mid]):
                curves.append(c)
        if not curves:
            raise ParameterError("layout", f"no curve found on the {name} edge")
        gmsh.model.addPhysicalGroup(1, curves, name=name)
    points = {tuple(np.round(gmsh.model.getValue(0, p, [])[:2], 12)): p for _, p in gmsh.model.getEntities(0)}
    for sname, (x, y) in layout.sensors.items():
        tag = points.get(tuple(np.round([x, y], 12)))
        if tag is None:
            raise ParameterError("layout", f"sensor {sname} was not embedded in the geometry")
        gmsh.model.addPhysicalGroup(0, [tag], name=sname)


def _set_sizes(gmsh, layout: Layout, owner: dict[int, int], mesh_size: float, wall_size: float) -> None:
    """Step 5: sizes at the points of each surface; the smallest wins where surfaces meet."""
    size: dict[int, float] = {}
    for tag, i in owner.items():
        material = layout.regions[i].material
        h = (wall_size if material == "cortical_bone"
             else TRUNK_SIZE_FACTOR * mesh_size if material == "trunk" else mesh_size)
        for _, p in gmsh.model.getBoundary([(2, tag)], recursive=True):
            size[p] = min(size.get(p, np.inf), h)
    for _, p in gmsh.model.getEntities(0):
        gmsh.model.mesh.setSize([(0, p)], size.get(p, mesh_size))
    gmsh.option.setNumber("Mesh.MeshSizeMax", TRUNK_SIZE_FACTOR * mesh_size)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.option.setNumber("Mesh.Algorithm", 6)


def _thinnest_wall(layout: Layout) -> float:
    """Thinnest cortical wall (m). Each long bone lists its cortical strip followed by its marrow canal."""
    walls = []
    regions = list(layout.regions)
    for cort, marrow in zip(regions, regions[1:]):
        if cort.material == "cortical_bone" and marrow.name.endswith("_marrow"):
            e = cort.polygon[1] - cort.polygon[0]
            across = np.array([-e[1], e[0]]) / np.linalg.norm(e)
            walls.append(0.5 * (np.ptp(cort.polygon @ across) - np.ptp(marrow.polygon @ across)))
    return min(walls) if walls else 0.0
