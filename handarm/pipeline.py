"""The pipeline steps, each a plain function (the CLI and Makefile are thin wrappers around them).

anthropometry -> geometry -> mesh -> matrices -> modes -> tables/images -> report

Every output is written atomically, so an interrupted run never leaves a file that a later step trusts, and
``make`` re-runs exactly the steps whose outputs are missing or older than their inputs.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from handarm.analysis.modal_tables import mode_rows, write_modes_csv, write_table3
from handarm.fem.materials import Parameters, default_parameters, load_parameters
from handarm.fem.modal import describe_modes, modal_analysis
from handarm.fem.model import CONDITIONS, ArmModel
from handarm.geometry.anthropometry import resolve_subject
from handarm.geometry.arm import build_mesh
from handarm.geometry.layout import build_layout
from handarm.io import atomic_path, write_json


def resolve_parameters(spec: str | Path | None) -> Parameters:
    """Default parameter set, or one read from a TOML file."""
    return default_parameters() if spec in (None, "", "default") else load_parameters(spec)


def mesh_step(out: str | Path = "results/mesh/arm.msh", *, subject: str = "mean", elbow_angle_deg: float = 180.0,
              mesh_size: float = 0.006) -> Path:
    """Anthropometry -> layout -> gmsh mesh (``.msh`` + layout ``.json``)."""
    layout = build_layout(resolve_subject(subject), elbow_angle_deg=elbow_angle_deg)
    return build_mesh(layout, out, mesh_size=mesh_size)


def modal_step(mesh: str | Path = "results/mesh/arm.msh", out_dir: str | Path = "results/modal", *,
               params: str | Path | None = None, n_modes: int = 20) -> dict:
    """Modes of both boundary conditions: ``<condition>/modes.csv``, ``modes.npz``, ``modes.vtu``, Table 3.

    Returns a dict of wall times (s) for assembly and each condition's eigensolution.
    """
    from handarm.analysis.render import write_modes_vtu

    out_dir = Path(out_dir)
    p = resolve_parameters(params)
    t0 = time.perf_counter()
    model = ArmModel(mesh)
    timing = {"assembly_s": time.perf_counter() - t0, "n_dofs": int(model.basis.N)}
    rows = {}
    for condition in tqdm(CONDITIONS, desc="modal analysis", unit="condition"):
        t0 = time.perf_counter()
        modes = modal_analysis(model.system(p, condition), n_modes)
        timing[f"{condition}_eigsh_s"] = time.perf_counter() - t0
        desc = describe_modes(model, p, condition, modes)
        rows[condition] = mode_rows(modes.frequencies_hz, desc, modes.residuals)
        cdir = out_dir / condition
        write_modes_csv(cdir / "modes.csv", rows[condition])
        full = model.expand(modes.shapes, condition)
        with atomic_path(cdir / "modes.npz") as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(fh, frequencies_hz=modes.frequencies_hz, shapes=full,
                                remarks=np.array([d.remark for d in desc]))
        write_modes_vtu(model, full, modes.frequencies_hz, cdir / "modes.vtu")
    write_table3(out_dir / "table3_comparison.md", rows, p.name)
    write_json(out_dir / "timing.json", timing | {"parameters": p.name})
    return timing


def images_step(mesh: str | Path = "results/mesh/arm.msh", modal_dir: str | Path = "results/modal", *,
                n_images: int = 8) -> list[Path]:
    """Off-screen PNGs of the first ``n_images`` modes of each condition (``<condition>/mode_01.png`` ...)."""
    from handarm.analysis.render import render_mode

    model = ArmModel(mesh)
    written = []
    jobs = [(c, k) for c in CONDITIONS for k in range(n_images)]
    data = {c: np.load(Path(modal_dir) / c / "modes.npz") for c in CONDITIONS}
    for c, k in tqdm(jobs, desc="mode images", unit="image"):
        d = data[c]
        if k >= d["shapes"].shape[1]:
            continue
        f = float(d["frequencies_hz"][k])
        title = f"{c.replace('_', ' ')} - mode {k + 1}: {f:.1f} Hz\n{d['remarks'][k]}"
        written.append(render_mode(model, d["shapes"][:, k], Path(modal_dir) / c / f"mode_{k + 1:02d}.png",
                                   title=title))
    return written

