"""``results/REPORT.md``: a readable summary linking the tables and images the pipeline wrote.

It only reads files under ``results/`` (written by the other steps) and reports what it finds; a section whose
inputs are missing says so instead of inventing numbers.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from handarm.core.io import read_csv, write_text
from handarm.fem.conditions import CONDITIONS
from handarm.steps.report_sections import extra_sections


def _modal_section(results: Path) -> list[str]:
    out = ["## Modal analysis (first paper, section 3.1)", ""]
    modal = results / "modal"
    if not (modal / "fixed_shoulder" / "modes.csv").exists():
        return out + ["Not run yet (`make modal`).", ""]
    timing = json.loads((modal / "timing.json").read_text()) if (modal / "timing.json").exists() else {}
    if timing:
        out += [f"Mesh: {timing.get('n_dofs', '?')} DOFs (P2 plane stress). Parameters: "
                f"`{timing.get('parameters', '?')}`. Wall time: assembly {timing.get('assembly_s', 0):.1f} s, "
                f"eigensolutions {timing.get('fixed_shoulder_eigsh_s', 0):.1f} s (fixed shoulder) and "
                f"{timing.get('shoulder_motion_eigsh_s', 0):.1f} s (shoulder motion).", ""]
    for c in CONDITIONS:
        rows = read_csv(modal / c / "modes.csv")
        z = [r for r in rows if r["axis"] == "z_h"]
        first_z = f"{float(z[0]['frequency_hz']):.1f} Hz (mode {z[0]['mode']})" if z else "none"
        out += [f"- **{c}**: mode 1 at {float(rows[0]['frequency_hz']):.1f} Hz ({rows[0]['remark']}); "
                f"first z_h-dominant mode {first_z}. [modes.csv](modal/{c}/modes.csv)"]
    for c in CONDITIONS:
        oop = modal / c / "out_of_plane_modes.csv"
        if oop.exists():
            rows = read_csv(oop)[:3]
            out += [f"- **{c}**, out of plane (x_h bending and torsion, which the paper's 2D model has not): "
                    + ", ".join(f"{float(r['frequency_hz']):.1f} Hz ({r['label'].removeprefix('out-of-plane ')})"
                                for r in rows) + f". [out_of_plane_modes.csv](modal/{c}/out_of_plane_modes.csv)"]
    out += ["", "Side by side with the paper's Table 3: [table3_comparison.md](modal/table3_comparison.md).", ""]
    for c in CONDITIONS:
        for stem, what in (("mode", "Mode shapes"), ("out_of_plane", "Out-of-plane mode shapes")):
            pngs = sorted((modal / c).glob(f"{stem}_*.png"))
            if pngs:
                out += [f"### {what}, {c.replace('_', ' ')}", ""]
                out += [" ".join(f"![{p.stem}](modal/{c}/{p.name})" for p in pngs[i:i + 2]) for i in
                        range(0, len(pngs), 2)]
                out += [""]
    return out


def _fidelity_section(results: Path) -> list[str]:
    f = results / "fidelity" / "score.json"
    if not f.exists():
        return []
    from handarm.steps.fidelity import score_table

    out = json.loads(f.read_text())
    lines = ["## Fidelity: the model's resonances against the measured ones", "",
             "Each model variant and the paper's FE columns, scored on the measured resonances with precision and "
             "the chance level (random lists of the same density); method: [fidelity/report.md](fidelity/report.md).",
             "", *score_table(out), ""]
    loop = results / "fidelity" / "loop.md"
    if loop.exists():  # the closed loop's out-of-sample table (its first table, without its title)
        text = loop.read_text().split("\n## ")[0].split("\n", 2)[2]
        text = re.sub(r"\]\((?!https?:|/)", "](fidelity/", text)  # loop.md's own links, from results/
        lines += ["### The closed loop on the tables, out of sample", "", text.strip(), ""]
        summary = results / "fidelity" / "loop.json"
        s = json.loads(summary.read_text()) if summary.exists() else {}
        if s.get("out_of_plane"):
            from handarm.analysis.fidelity.result import LoopResult
            from handarm.steps.fidelity_hypotheses_report import out_of_plane_verdict

            s = LoopResult.from_dict(s)
            lines += ["Out-of-plane motion, tested on what the loop leaves ([fidelity/loop.md](fidelity/loop.md), "
                      f"\"Out-of-plane motion\"). {out_of_plane_verdict(s)}", ""]
        lines += ["Details, the in-sample support scan and a table of every hypothesis tested on the tables "
                  "(\"At a glance\"): [fidelity/loop.md](fidelity/loop.md).", ""]
    observed = results / "fidelity" / "observed.json"
    if observed.exists():  # the variants observed by OMA-ARMA
        from handarm.steps.fidelity_observed import observed_table

        lines += ["### The loop's variants observed as the subjects were", "",
                  "Each variant measured in the virtual laboratory and identified by OMA-ARMA, as the subjects were "
                  "for Table 5's OMA column; method and each record's scores: "
                  "[fidelity/observed.md](fidelity/observed.md).", "",
                  *observed_table(json.loads(observed.read_text())), ""]
    return lines


def _glance_section(results: Path) -> list[str]:
    """One screen first: the subject, its first modes, where it resonates against the measured ranges, its
    impedance, and the headline scores with their chance levels."""
    from handarm.analysis.scoring import chance_cells
    from handarm.geometry.anthropometry import resolve_subject

    s = resolve_subject("mean")
    lines = ["## At a glance", "",
             f"The mean subject of the first paper's Table 1: {100 * s.height:.0f} cm, {s.weight:.1f} kg, hand "
             f"{100 * s.hand_length:.1f} cm, forearm {100 * s.forearm_length:.1f} cm, upper arm "
             f"{100 * s.upper_arm_length:.1f} cm; the extended arm (elbow 180 deg) gripping the handle, the "
             "shoulder free to move with the trunk.", ""]
    pngs = sorted((results / "modal" / "shoulder_motion").glob("mode_0[1-3].png"))
    if pngs:
        lines += ["Its first three modes (shoulder motion; all modes and the fixed shoulder below):", "",
                  " ".join(f"![{p.stem}](modal/shoulder_motion/{p.name})" for p in pngs), ""]
    loop = results / "fidelity" / "loop.json"
    if loop.exists():
        d = json.loads(loop.read_text())
        pooled = d["pooled_leave_one_out"]
        oma = next(x for x in d["splits"] if x["fit"] == "table5_oma")
        lines += ["Headline scores, out of sample (fitted on one data set, scored on another; chance: random lists "
                  "of the same density):", "",
                  "| model | fitted on | scored on | matched | model res. | precision | chance | p |",
                  "|---|---|---|---:|---:|---:|---:|---:|",
                  f"| closed loop, leave one location out | Table 4, two locations | Table 4, the third (pooled) | "
                  f"{pooled['matched']} of {pooled['n_measured']} | {pooled['n_model']} | {chance_cells(pooled)} |",
                  f"| closed loop | Table 5 OMA column | Table 4 | {oma['held_out_after']['matched']} of "
                  f"{oma['held_out_after']['n_measured']} | {oma['held_out_after']['n_model']} | "
                  f"{chance_cells(oma['held_out_after'])} |", "",
                  "Where the models resonate against Table 4's measured ranges (transmissibility from the handle to "
                  "the wrist, elbow and shoulder):", "", "![resonance map](fidelity/resonance_map.png)", ""]
    return lines + _impedance_glance(results)


def _impedance_glance(results: Path) -> list[str]:
    """The driving-point impedance against ISO 10068: each variant's bands in range per axis and its Table 4."""
    from handarm.analysis.scoring import chance_cells

    f = results / "fidelity" / "impedance.json"
    if not f.exists():
        return []
    out = json.loads(f.read_text())
    lines = ["Its driving-point impedance at elbow 90 deg, ISO 10068's posture, and its transmissibility at the "
             "extended arm, with the hand-handle interface fitted on one and scored on the other "
             "([fidelity/impedance.md](fidelity/impedance.md)):", "",
             "| bone density | variant | fitted to | x_h | y_h | z_h | Table 4 matched | precision | chance | p |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for label, x in out["sets"].items():
        for v in x["variants"]:
            iso = " | ".join(f"{v['iso'][a]['inside_band']} of 18" for a in ("x", "y", "z"))
            t = v["table4"]
            lines.append(f"| {label} | {v['name']} | {v['fitted_to']} | {iso} | {t['matched']} of 54 | "
                         f"{chance_cells(t)} |")
    return lines + ["", "(|Z| inside ISO 10068's range, of its 18 one-third-octave bands.)", "",
                    "![impedance along z_h](fidelity/impedance_z.png)", ""]


def write_report(results: str | Path = "results") -> Path:
    """Write ``results/REPORT.md`` from whatever the pipeline has produced so far."""
    results = Path(results)
    lines = ["# handarm results (mean subject)", "",
             "Generated by `make results` (the main job); every number below is read from the files it links. "
             "The research protocols' outputs it reads are written by `make research`: the closed loop "
             "(`fidelity/loop.md`, its variants and `fidelity/observed.md`), the impedance fit "
             "(`fidelity/impedance.md`, `fidelity/biodynamic.toml`), the OMA check (`oma/verification/`), the "
             "Table 5 diagnosis (`diagnosis/table5/`) and the mesh convergence (`verification/`).", ""]
    lines += _glance_section(results)
    lines += _fidelity_section(results)
    lines += _modal_section(results)
    for section in extra_sections(results):
        lines += section
    return write_text(results / "REPORT.md", "\n".join(lines) + "\n")
