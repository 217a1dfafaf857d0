"""Pipeline step ``handarm convergence``: how the first ten natural frequencies move with the element size.

The mean subject is meshed at each size (two P2 elements through the thinnest cortical wall, as in the pipeline's
mesh), and the first ten frequencies of both conditions are compared with the finest mesh's. Writes
``mesh_convergence.csv`` and ``mesh_convergence.md``; the README's convergence claim is this file.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from handarm.core.errors import ParameterError
from handarm.core.io import write_csv, write_json, write_text
from handarm.fem.conditions import CONDITIONS
from handarm.fem.materials import resolve_parameters
from handarm.fem.modal import modal_analysis
from handarm.fem.model import ArmModel
from handarm.geometry.anthropometry import subject
from handarm.geometry.arm import CONVERGENCE_SIZES, MESH_SIZE, STUDY_MESH_SIZE
from handarm.geometry.layout import build_layout

N_MODES = 10


def convergence_step(out_dir: str | Path = "results/verification", *, sizes=CONVERGENCE_SIZES,
                     params=None) -> dict:
    """First ``N_MODES`` frequencies of both conditions per element size, and their change from the finest."""
    sizes = sorted({float(h) for h in sizes}, reverse=True)
    if len(sizes) < 2 or min(sizes) <= 0:
        raise ParameterError("sizes", f"need at least two positive element sizes, got {sizes}")
    p = resolve_parameters(params)
    layout = build_layout(subject("mean"))
    freqs, dofs, seconds = {}, {}, {}
    for h in tqdm(sizes, desc="mesh convergence", unit="mesh"):
        t0 = time.perf_counter()
        model = ArmModel.of_layout(layout, mesh_size=h, wall_elements=2)
        dofs[h] = int(model.basis.N)
        for c in CONDITIONS:
            freqs[(h, c)] = modal_analysis(model.system(p, c), N_MODES).frequencies_hz
        seconds[h] = time.perf_counter() - t0
    finest = sizes[-1]
    rows, change = [], {}
    for h in sizes:
        for c in CONDITIONS:
            rel = freqs[(h, c)] / freqs[(finest, c)] - 1
            change[(h, c)] = float(np.max(np.abs(rel)))
            rows += [{"mesh_size_mm": 1e3 * h, "n_dofs": dofs[h], "condition": c, "mode": k + 1,
                      "frequency_hz": float(f), "change_from_finest_percent": float(100 * r)}
                     for k, (f, r) in enumerate(zip(freqs[(h, c)], rel))]
    out = Path(out_dir)
    write_csv(out / "mesh_convergence.csv", rows)
    summary = {"sizes_mm": [1e3 * h for h in sizes], "n_dofs": [dofs[h] for h in sizes], "parameters": p.name,
               "largest_change_percent": {f"{1e3 * h:g} mm": round(100 * max(change[(h, c)] for c in CONDITIONS), 3)
                                          for h in sizes},
               "seconds": [seconds[h] for h in sizes]}
    write_text(out / "mesh_convergence.md", _markdown(sizes, dofs, change, freqs, p.name))
    write_json(out / "mesh_convergence.json", summary)
    return summary


def _markdown(sizes, dofs, change, freqs, params_name: str) -> str:
    finest = sizes[-1]
    lines = ["# Mesh convergence of the first ten natural frequencies", "",
             f"Mean subject, parameter set `{params_name}`, P2 plane stress, two elements through the thinnest "
             f"cortical wall; change relative to the finest mesh ({1e3 * finest:g} mm). The pipeline's mesh is "
             f"{1e3 * MESH_SIZE:g} mm, the studies' {1e3 * STUDY_MESH_SIZE:g} mm.", "",
             "| element size (mm) | DOFs | largest change, fixed shoulder | largest change, shoulder motion |",
             "|---:|---:|---:|---:|"]
    for h in sizes:
        lines.append(f"| {1e3 * h:g} | {dofs[h]} | {100 * change[(h, 'fixed_shoulder')]:.3f} % | "
                     f"{100 * change[(h, 'shoulder_motion')]:.3f} % |")
    lines += ["", "Frequencies on the finest mesh (Hz): fixed shoulder "
              + ", ".join(f"{f:.2f}" for f in freqs[(finest, 'fixed_shoulder')]) + "; shoulder motion "
              + ", ".join(f"{f:.2f}" for f in freqs[(finest, 'shoulder_motion')]) + "."]
    return "\n".join(lines) + "\n"
