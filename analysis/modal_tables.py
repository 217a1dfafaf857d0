"""Modal results as tables: ``modes.csv`` per condition and the side-by-side comparison with the paper's Table 3."""

from __future__ import annotations

from pathlib import Path

from handarm.io import read_data_csv, write_csv, write_text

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


def paper_table3() -> list[dict]:
    """The paper's Table 3 (first 20 modes of the ANSYS model, both conditions)."""
    return read_data_csv("table3_paper_fe_natural_frequencies.csv")


def table3_markdown(rows: dict[str, list[dict]], params_name: str = "default") -> str:
    """Markdown table: this model's modes for both conditions beside the paper's Table 3."""
    paper = paper_table3()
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
        p = paper[k] if k < len(paper) else {}
        f = fs[k] if k < len(fs) else {}
        s = sm[k] if k < len(sm) else {}
        out.append(
            f"| {k + 1} | {f.get('frequency_hz', float('nan')):.1f} | {p.get('fixed_shoulder_hz', '')} | "
            f"{f.get('remark', '')} | {p.get('fixed_shoulder_remark', '')} | "
            f"{s.get('frequency_hz', float('nan')):.1f} | {p.get('shoulder_motion_hz', '')} | "
            f"{s.get('remark', '')} | {p.get('shoulder_motion_remark', '')} |")
    return "\n".join(out) + "\n"


def write_table3(path: str | Path, rows: dict[str, list[dict]], params_name: str = "default") -> Path:
    return write_text(path, table3_markdown(rows, params_name))
