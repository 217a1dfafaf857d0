"""Pipeline step ``handarm mesh``: anthropometry -> layout -> gmsh mesh (``.msh`` + the layout's ``.json``)."""

from __future__ import annotations

from pathlib import Path

from handarm.geometry.anthropometry import resolve_subject
from handarm.geometry.arm import MESH_SIZE, build_mesh
from handarm.geometry.layout import build_layout


def mesh_step(out: str | Path = "results/mesh/arm.msh", *, subject: str = "mean", elbow_angle_deg: float = 180.0,
              mesh_size: float = MESH_SIZE) -> Path:
    """Anthropometry -> layout -> gmsh mesh (``.msh`` + layout ``.json``)."""
    layout = build_layout(resolve_subject(subject), elbow_angle_deg=elbow_angle_deg)
    return build_mesh(layout, out, mesh_size=mesh_size)
