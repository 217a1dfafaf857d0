"""Shared fixtures: coarse meshes built once per test session (the whole suite stays fast on 2 cores)."""

from __future__ import annotations

import os
import tempfile

import pytest

os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")
if os.environ.get("PYTEST_XDIST_WORKER"):
    # Two test processes on two cores: one BLAS / OpenMP thread each, set before numpy loads (oversubscribed
    # threads made the suite twice as slow as one process with two threads).
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
# Solved modes are shared between the tests and the test processes through one folder per run (never the
# repository's results/cache, which a command run in-process would otherwise pick): handarm.fem.solutions.
# The first process (the controller under xdist) makes the folder; the workers inherit its environment.
if not os.environ.get("HANDARM_TEST_CACHE"):
    os.environ["HANDARM_TEST_CACHE"] = tempfile.mkdtemp(prefix="handarm-cache-")
    _OWN_CACHE = os.environ["HANDARM_TEST_CACHE"]
else:
    _OWN_CACHE = None
os.environ["HANDARM_CACHE"] = os.environ["HANDARM_TEST_CACHE"]


def pytest_unconfigure(config):
    if _OWN_CACHE:  # the process that made it (workers inherit the folder, so theirs is None)
        import shutil

        shutil.rmtree(_OWN_CACHE, ignore_errors=True)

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
