"""Pipeline steps of the modal analysis: ``handarm modal`` and ``handarm images``.

Each reads its inputs, calls the library (:mod:`handarm.geometry`, :mod:`handarm.fem`), and writes its outputs
atomically, so an interrupted run never leaves a file that a later step trusts, and ``make`` re-runs exactly the
steps whose outputs are missing or older than their inputs.
"""

from __future__ import annotations

import time
from pathlib import Path

from tqdm import tqdm

from handarm.core.io import prune, read_csv, write_csv, write_json, write_text
from handarm.core.reference import table3
from handarm.fem.conditions import CONDITIONS
from handarm.fem.modal import describe_modes, modal_analysis
from handarm.fem.plate import PlateArm
from handarm.fem.variant import variant_inputs


def modal_step(mesh: str | Path = "results/mesh/arm.msh", out_dir: str | Path = "results/modal", *,
               params: str | Path | None = None, n_modes: int = 20, variant: str | Path | None = None) -> dict:
    """Modes of both boundary conditions: ``<condition>/modes.csv`` and ``modes.vtu``, and the Table 3 comparison.

    ``variant``: a model variant file (:mod:`handarm.fem.variant`: its support, contact, parameters and sensor
    masses) instead of ``params``; with the contact, the modes are those of the hand on a still handle.
    Returns a dict of wall times (s) for assembly and each condition's eigensolution.
    """
    from handarm.analysis.render import write_modes_vtu

    out_dir = Path(out_dir)
    t0 = time.perf_counter()
    model, p, masses, name = variant_inputs(mesh, variant, params)
    timing = {"assembly_s": time.perf_counter() - t0, "n_dofs": int(model.basis.N)} | (
        {"variant": name} if name else {})
    rows, oop = {}, {}
    # the out-of-plane slab holds the palm in the grip; with the contact springs it is not that structure
    plate = None if model.contact else PlateArm(model)
    if plate is None:
        timing["out_of_plane"] = "not computed: the out-of-plane arm holds the palm in the grip, not on the contact"
    for condition in tqdm(CONDITIONS, desc="modal analysis", unit="condition"):
        t0 = time.perf_counter()
        modes = modal_analysis(model.system(p, condition, masses=masses), n_modes)
        timing[f"{condition}_eigsh_s"] = time.perf_counter() - t0
        rows[condition] = mode_rows(modes.frequencies_hz, describe_modes(model, p, condition, modes), modes.residuals)
        write_modes_csv(out_dir / condition / "modes.csv", rows[condition])
        write_modes_vtu(model, model.expand(modes.shapes, condition), modes.frequencies_hz,
                        out_dir / condition / "modes.vtu")
        if plate is not None:
            t0 = time.perf_counter()
            oop[condition] = _out_of_plane(plate, p, condition, n_modes, masses, out_dir / condition)
            timing[f"{condition}_out_of_plane_s"] = time.perf_counter() - t0
        else:  # an earlier run's out-of-plane modes are not this model's
            prune(out_dir / condition, (), "out_of_plane*")
    write_table3(out_dir / "table3_comparison.md", rows, p.name, oop)
    write_json(out_dir / "timing.json", timing | {"parameters": p.name})
    return timing


def _out_of_plane(plate, p, condition: str, n_modes: int, masses, folder: Path) -> list[dict]:
    """One condition's out-of-plane modes: ``out_of_plane_modes.csv`` and ``.vtu``."""
    from handarm.analysis.render import write_out_of_plane_vtu

    pm = plate.modes(p, condition, n_modes, masses=masses)
    rows = out_of_plane_rows(pm)
    write_csv(folder / "out_of_plane_modes.csv", rows, OUT_OF_PLANE_COLUMNS)
    write_out_of_plane_vtu(plate, plate.expand(pm.modes.shapes, condition), pm.frequencies_hz,
                           folder / "out_of_plane_modes.vtu")
    return rows


def images_step(modal_dir: str | Path = "results/modal", *, n_images: int = 8) -> list[Path]:
    """Off-screen PNGs of the first ``n_images`` modes of each condition (``<condition>/mode_01.png`` ...), and of
    its out-of-plane modes where the modal step wrote them (``out_of_plane_01.png`` ...), drawn from the VTU and
    CSV files the modal step wrote (no FE assembly)."""
    from handarm.analysis.render import read_modes_vtu, render_mode, render_out_of_plane

    modal_dir = Path(modal_dir)
    kinds = [("modes", "mode", render_mode, "remark", "")]
    if all((modal_dir / c / "out_of_plane_modes.vtu").exists() for c in CONDITIONS):
        kinds.append(("out_of_plane_modes", "out_of_plane", render_out_of_plane, "label", "out-of-plane "))
    data = {(c, k[0]): (read_modes_vtu(modal_dir / c / f"{k[0]}.vtu"), read_csv(modal_dir / c / f"{k[0]}.csv"))
            for c in CONDITIONS for k in kinds}
    if len(kinds) == 1:  # the modal step wrote no out-of-plane modes: an earlier run's images are not of this model
        for c in CONDITIONS:
            prune(modal_dir / c, (), "out_of_plane_*.png")
    written = []
    jobs = [(c, kind, i) for kind in kinds for c in CONDITIONS for i in range(n_images)]
    for c, (stem, png, render, what, prefix), k in tqdm(jobs, desc="mode images", unit="image"):
        (points, cells, shapes), rows = data[(c, stem)]
        name = next((n for n in shapes if n.startswith(f"mode_{k + 1:02d}_")), None)
        if name is None or k >= len(rows):
            continue
        title = (f"{c.replace('_', ' ')} - {prefix}mode {k + 1}: {float(rows[k]['frequency_hz']):.1f} Hz\n"
                 f"{rows[k][what]}")
        written.append(render(points, cells, shapes[name], modal_dir / c / f"{png}_{k + 1:02d}.png", title=title))
    return written


MODE_COLUMNS = ["mode", "frequency_hz", "region", "region_share", "segment", "axis", "axis_share",
                "rigid_rotation", "rigid_fit", "strain_region", "strain_share", "residual", "remark"]


def mode_rows(frequencies, descriptions, residuals) -> list[dict]:
    """One row per mode, in the ``modes.csv`` layout."""
    return [{"mode": k + 1, "frequency_hz": float(f), "region": d.region, "region_share": d.region_share,
             "segment": d.segment, "axis": d.axis, "axis_share": d.axis_share,
             "rigid_rotation": d.rigid_rotation, "rigid_fit": d.rigid_fit, "strain_region": d.strain_region,
             "strain_share": d.strain_share, "residual": float(r), "remark": d.remark}
            for k, (f, d, r) in enumerate(zip(frequencies, descriptions, residuals))]


def write_modes_csv(path: str | Path, rows: list[dict]) -> Path:
    return write_csv(path, rows, MODE_COLUMNS)


def table3_markdown(rows: dict[str, list[dict]], params_name: str = "default") -> str:
    """Markdown table: this model's modes for both conditions beside the paper's Table 3."""
    paper = table3()
    fs, sm = rows["fixed_shoulder"], rows["shoulder_motion"]
    out = [
        "# Table 3 comparison: first 20 natural frequencies",
        "",
        f"This model (handarm, parameter set `{params_name}`) beside the paper's ANSYS model (Adewusi et al., "
        "Table 3).",
        "Remarks here are computed from each mode's kinetic energy (largest segments, dominant axis, rigid-body fit",
        "about the shoulder); the paper's came from watching animations.",
        "",
        "| mode | fixed: handarm (Hz) | fixed: paper (Hz) | fixed: handarm remark | fixed: paper remark "
        "| motion: handarm (Hz) | motion: paper (Hz) | motion: handarm remark | motion: paper remark |",
        "|---:|---:|---:|---|---|---:|---:|---|---|",
    ]
    for k in range(max(len(fs), len(sm))):
        p = paper[k] if k < len(paper) else None
        f = fs[k] if k < len(fs) else {}
        s = sm[k] if k < len(sm) else {}
        out.append(
            f"| {k + 1} | {f.get('frequency_hz', float('nan')):.1f} | {_paper(p, 'fixed_shoulder_hz')} | "
            f"{f.get('remark', '')} | {_paper(p, 'fixed_shoulder_remark')} | "
            f"{s.get('frequency_hz', float('nan')):.1f} | {_paper(p, 'shoulder_motion_hz')} | "
            f"{s.get('remark', '')} | {_paper(p, 'shoulder_motion_remark')} |")
    return "\n".join(out) + "\n"


def _paper(row, field: str) -> str:
    """A Table 3 cell as the paper prints it (frequencies to 0.1 Hz)."""
    if row is None:
        return ""
    v = getattr(row, field)
    return f"{v:.1f}" if isinstance(v, float) else v


def write_table3(path: str | Path, rows: dict[str, list[dict]], params_name: str = "default",
                 out_of_plane: dict[str, list[dict]] | None = None) -> Path:
    text = table3_markdown(rows, params_name)
    if out_of_plane:
        text += "\n" + out_of_plane_markdown(out_of_plane)
    return write_text(path, text)


#: Columns of ``out_of_plane_modes.csv``.
OUT_OF_PLANE_COLUMNS = ["mode", "frequency_hz", "segment", "kind", "label", "residual"]


def out_of_plane_rows(pm) -> list[dict]:
    """One row per out-of-plane mode (:class:`~handarm.fem.plate.PlateModes`), in the ``out_of_plane_modes.csv``
    layout."""
    return [{"mode": k + 1, "frequency_hz": float(f), "segment": seg, "kind": kind, "label": lab, "residual": float(r)}
            for k, (f, seg, kind, lab, r) in enumerate(zip(pm.frequencies_hz, pm.segments, pm.kinds, pm.labels,
                                                           pm.modes.residuals))]


def out_of_plane_markdown(rows: dict[str, list[dict]]) -> str:
    """The out-of-plane modes of both conditions (:mod:`handarm.fem.plate`), which the paper's 2D model lacks."""
    fs, sm = rows.get("fixed_shoulder", []), rows.get("shoulder_motion", [])
    out = ["## Out-of-plane modes (x_h), which the paper's 2D model has not", "",
           "The same slab bending along x_h and twisting (`handarm.fem.plate`, a Reissner-Mindlin plate on this "
           "mesh with the same regions and parameters; the grip holds the palm along x_h). Each mode is named by "
           "its segment with the most kinetic energy.", "",
           "| mode | fixed: handarm (Hz) | fixed: what moves | motion: handarm (Hz) | motion: what moves |",
           "|---:|---:|---|---:|---|"]
    for k in range(max(len(fs), len(sm))):
        f, s = (fs[k] if k < len(fs) else {}), (sm[k] if k < len(sm) else {})
        out.append(f"| {k + 1} | {f.get('frequency_hz', float('nan')):.1f} | {f.get('label', '')} | "
                   f"{s.get('frequency_hz', float('nan')):.1f} | {s.get('label', '')} |")
    return "\n".join(out) + "\n"
