"""Mode shapes as VTU (meshio) and as off-screen PNGs (pyvista), in plane and out of plane.

The P2 displacement field is written on a ``triangle6`` mesh built from the scalar P2 basis: skfem's local edge
order for triangles, (0,1), (1,2), (0,2), is the VTK/gmsh quadratic-triangle midside order, so the element
DOF table is the VTK connectivity as it is. Images are rendered from that grid and displacement alone (read back
from the VTU by the ``images`` step), so no FE matrices are assembled to draw them.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from handarm.core.io import atomic_path


def p2_grid(model) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 3) and triangle6 connectivity (nelem, 6) of the scalar P2 basis."""
    sb = model.basis.split_bases()[0]
    pts = np.c_[sb.doflocs.T, np.zeros(sb.doflocs.shape[1])]
    return pts, sb.element_dofs.T


def displacement(model, full: np.ndarray) -> np.ndarray:
    """(N, 3) displacement at the scalar P2 nodes from a full DOF vector."""
    ux, uy = full[model.components[0]], full[model.components[1]]
    return np.c_[ux, uy, np.zeros_like(ux)]


def write_modes_vtu(model, full_shapes: np.ndarray, frequencies: np.ndarray, path: str | Path) -> Path:
    """All mode shapes in one VTU (point data ``mode_01`` ...) plus the region id as cell data."""
    return _write_vtu(model, {f"mode_{k + 1:02d}_{frequencies[k]:.1f}Hz": displacement(model, full_shapes[:, k])
                              for k in range(full_shapes.shape[1])}, path)


def deflection(plate, full: np.ndarray) -> np.ndarray:
    """(N,) out-of-plane deflection ``w`` at the scalar P2 nodes from a full DOF vector of a
    :class:`~handarm.fem.plate.PlateArm` (the in-plane model's grid: the same mesh and element)."""
    return full[plate.basis.split_indices()[0]]


def write_out_of_plane_vtu(plate, full_shapes: np.ndarray, frequencies: np.ndarray, path: str | Path) -> Path:
    """The out-of-plane mode shapes (``w``, point data ``mode_01_...`` as scalars) on the in-plane model's grid."""
    return _write_vtu(plate.model, {f"mode_{k + 1:02d}_{frequencies[k]:.1f}Hz": deflection(plate, full_shapes[:, k])
                                    for k in range(full_shapes.shape[1])}, path)


def _write_vtu(model, point_data: dict[str, np.ndarray], path: str | Path) -> Path:
    import meshio

    pts, cells = p2_grid(model)
    region_id = np.zeros(model.mesh.nelements, int)
    for i, r in enumerate(model.region_names):
        if r in model.mesh.subdomains:  # the Winkler springs (support, contact) have no elements
            region_id[model.mesh.subdomains[r]] = i
    mesh = meshio.Mesh(pts, [("triangle6", cells)], point_data=point_data, cell_data={"region": [region_id]})
    with atomic_path(path) as tmp:
        meshio.write(str(tmp), mesh, file_format="vtu")
    return Path(path)


def read_modes_vtu(path: str | Path) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Points, triangle6 cells and ``mode name -> (N, 3) displacement`` of a file from :func:`write_modes_vtu`."""
    import meshio

    from handarm.core.errors import DataFileError

    try:
        m = meshio.read(str(path))
    except Exception as exc:  # meshio raises many types for a missing or foreign file
        raise DataFileError(path, f"cannot be read as a mode-shape VTU ({exc})") from None
    cells = next((c.data for c in m.cells if c.type == "triangle6"), None)
    if cells is None:
        raise DataFileError(path, "no triangle6 cells (not written by handarm modal)")
    return m.points, cells, {k: v for k, v in m.point_data.items() if k.startswith("mode_")}


def render_mode(points: np.ndarray, cells: np.ndarray, u: np.ndarray, path: str | Path, *, title: str,
                window_size: tuple[int, int] = (1400, 800), amplitude: float = 0.08) -> Path:
    """Off-screen PNG of one mode on a P2 grid: undeformed outline (black) and deformed shape coloured by |u|.

    The shape is scaled so that its largest displacement is ``amplitude`` times the model's largest dimension.
    """
    grid = _grid(points, cells)
    size = float(np.ptp(grid.points[:, :2], axis=0).max())
    peak = max(float(np.linalg.norm(u, axis=1).max()), 1e-300)
    grid.point_data["displacement"] = u * (amplitude * size / peak)
    grid.point_data["|u|"] = np.linalg.norm(u, axis=1) / peak
    warped = grid.warp_by_vector(vectors="displacement", factor=1.0)
    return _picture(warped, grid, "|u|", path, title=title, window_size=window_size, cmap="viridis",
                    bar="|u| (normalised)")


def render_out_of_plane(points: np.ndarray, cells: np.ndarray, w: np.ndarray, path: str | Path, *, title: str,
                        window_size: tuple[int, int] = (1400, 800)) -> Path:
    """Off-screen PNG of one out-of-plane mode: the undeformed body coloured by its x_h deflection (largest
    magnitude +-1, a diverging map, so the nodal lines are where the colour turns white), its outline black."""
    grid = _grid(points, cells)
    peak = max(float(np.abs(w).max()), 1e-300)
    grid.point_data["w"] = np.asarray(w, float) / peak
    return _picture(grid, grid, "w", path, title=title, window_size=window_size, cmap="coolwarm", clim=(-1.0, 1.0),
                    bar="x_h deflection (normalised)")


def _grid(points: np.ndarray, cells: np.ndarray):
    os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")
    import pyvista as pv

    pv.OFF_SCREEN = True
    n = cells.shape[0]
    return pv.UnstructuredGrid(np.c_[np.full(n, 6), cells].ravel(),
                               np.full(n, pv.CellType.QUADRATIC_TRIANGLE, dtype=np.uint8), np.asarray(points, float))


def _picture(shown, undeformed, scalars: str, path: str | Path, *, title: str, window_size, cmap: str, bar: str,
             clim=None) -> Path:
    """``shown`` coloured by ``scalars``, the outline of ``undeformed`` in black, seen along the model's normal."""
    import pyvista as pv

    outline = undeformed.extract_surface(algorithm="dataset_surface").extract_feature_edges(
        boundary_edges=True, feature_edges=False, manifold_edges=False, non_manifold_edges=False)
    pl = pv.Plotter(off_screen=True, window_size=list(window_size))
    pl.set_background("white")
    pl.add_mesh(shown, scalars=scalars, cmap=cmap, clim=clim, show_edges=False,
                scalar_bar_args={"title": bar, "color": "black"})
    pl.add_mesh(outline, color="black", line_width=1.5)
    pl.add_text(title, position="upper_left", font_size=12, color="black")
    pl.view_xy()
    pl.camera.zoom(1.25)
    with atomic_path(path) as tmp:
        pl.screenshot(str(tmp))
    pl.close()
    return Path(path)
