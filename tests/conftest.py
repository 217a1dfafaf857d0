"""Shared fixtures: coarse meshes built once per test session (the whole suite stays fast on 2 cores)."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")

COARSE = 0.015


@pytest.fixture(scope="session")
def layout():
    from handarm.geometry.anthropometry import subject
    from handarm.geometry.layout import build_layout

    return build_layout(subject("mean"))


@pytest.fixture(scope="session")
def arm_mesh(tmp_path_factory, layout):
    from handarm.geometry.arm import build_mesh

    return build_mesh(layout, tmp_path_factory.mktemp("mesh") / "arm.msh", mesh_size=COARSE, wall_elements=1)


@pytest.fixture(scope="session")
def arm_model(arm_mesh):
    from handarm.fem.model import ArmModel

    return ArmModel.from_file(arm_mesh)


@pytest.fixture(scope="session")
def params():
    from handarm.fem.materials import default_parameters

    return default_parameters()


@pytest.fixture(scope="session")
def arm_modes(arm_model, params):
    """First 20 modes and their descriptions for both conditions on the coarse mesh."""
    from handarm.fem.conditions import CONDITIONS
    from handarm.fem.modal import describe_modes, modal_analysis

    out = {}
    for c in CONDITIONS:
        modes = modal_analysis(arm_model.system(params, c), 20)
        out[c] = (modes, describe_modes(arm_model, params, c, modes))
    return out
