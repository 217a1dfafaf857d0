"""Step ``handarm impedance-fit``: the FE arm through the hand-handle interface, fitted on one of ISO 10068's
impedance and the first paper's Table 4 and scored on the other (:mod:`handarm.analysis.fidelity.biodynamic`).

Writes ``results/fidelity/impedance.json``, ``impedance.md``, ``impedance_<axis>.png`` (each variant over the
reference range), ``biodynamic.toml`` (the shipped set) and the set's resonances at the extended arm,
``results/transmissibility/model/biodynamic/resonances.csv``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from handarm.analysis.biodynamics import iso10068_reference
from handarm.analysis.fidelity.biodynamic import EVIDENCE, NAME, biodynamic_toml, cross_validation
from handarm.analysis.fidelity.impedance import AXES, Arms
from handarm.analysis.scoring import chance_cells
from handarm.core.io import write_csv, write_json, write_text
from handarm.fem.materials import resolve_parameters
from handarm.geometry.arm import STUDY_MESH_SIZE


def impedance_fit_step(results: str | Path = "results", *, params=None, mesh_size: float = STUDY_MESH_SIZE,
                       progress: bool = True) -> dict:
    """Build both postures of each parameter set (:func:`parameter_sets`), run the cross-validation, write the
    tables, figures and the ``biodynamic`` set (the anatomical set's joint fit)."""
    t0, results = time.perf_counter(), Path(results)
    fid, out, runs = results / "fidelity", {"mesh_size": mesh_size, "sets": {}}, {}
    for label, p in parameter_sets(resolve_parameters(params)).items():
        t1 = time.perf_counter()
        arms = Arms.build(p, mesh_size=mesh_size)
        build = time.perf_counter() - t1
        runs[label] = (p, arms, cross_validation(arms, progress, checks=label == SHIPPED))
        out["sets"][label] = {"parameters": p.name, "trabecular_rho": p.materials["trabecular_bone"].rho,
                              "characters": table3_characters(p, mesh_size),
                              "build_s": round(build, 1), "seconds": round(time.perf_counter() - t1, 1),
                              "variants": [v.as_dict() for v in runs[label][2]["variants"]],
                              **{k: v for k, v in runs[label][2].items() if k != "variants"}}
    _figures(fid, runs)
    p, _, cv = runs[SHIPPED]
    bio = cv["variants"][-1]
    write_text(fid / f"{NAME}.toml", biodynamic_toml(NAME, p, bio.bset, mesh_size=mesh_size,
                                                        fitted_to=bio.fitted_to, note="written by handarm "
                                                        "impedance-fit (handarm.analysis.fidelity.biodynamic)"))
    out["seconds"] = round(time.perf_counter() - t0, 1)
    write_csv(results / "transmissibility" / "model" / NAME / "resonances.csv", bio.rows,
              ["location", "axis", "frequency_hz", "damping_ratio"])
    out["summary"] = "\n".join(
        f"{label}, {v['name']} (fitted to {v['fitted_to']}): |Z| in range " + ", ".join(
            f"{ax}_h {v['iso'][ax]['inside_band']}/18" for ax in AXES) + f"; Table 4 {v['table4']['matched']} "
        f"of 54, p {v['table4']['p_chance']:.3g}" for label, x in out["sets"].items() for v in x["variants"]
    ) + f"\n-> {fid}/impedance.md"
    write_json(fid / "impedance.json", out)
    write_text(fid / "impedance.md", impedance_markdown(out))
    return out


def table3_characters(p, mesh_size: float) -> list[dict]:
    """Whether a parameter set keeps the first paper's three characteristic modes (Table 3) at the extended arm on
    its support, in both conditions (:func:`handarm.analysis.fidelity.protocol.characters`): the modes are the
    arm's, which neither the interface nor the loss changes."""
    from handarm.analysis.fidelity.protocol import characters
    from handarm.fem.model import ArmModel
    from handarm.geometry.anthropometry import resolve_subject

    model = ArmModel.of_subject(resolve_subject("mean"), elbow_angle_deg=180.0, mesh_size=mesh_size, support=True)
    return characters({"model": model}, p)


#: The parameter set the ``biodynamic`` variant is built on (:func:`parameter_sets`).
SHIPPED = "anatomical bone density"
#: The anatomical trabecular density (kg/m^3): Table 2's lower bound. Marrow-filled cancellous bone is marrow
#: (about 1000 kg/m^3) with a bone volume fraction of 10-30 % of bone tissue (about 1900-2000 kg/m^3, the
#: cortical density of Table 2), so its apparent density is about 1100-1300 kg/m^3; 7000, Table 2's upper
#: bound and the first paper's choice, is denser than any tissue. The lower bound is the printed value nearest.
ANATOMICAL_TRABECULAR_RHO = 1000.0


def parameter_sets(p) -> dict:
    """The given set (the first paper's bone density, kept as the paper's) and the same with the trabecular
    bone's density anatomical (:data:`ANATOMICAL_TRABECULAR_RHO`)."""
    return {"paper bone density": p, SHIPPED: p.with_material("trabecular_bone", rho=ANATOMICAL_TRABECULAR_RHO)}


def _figures(fid: Path, runs: dict) -> None:
    """Per axis, every variant of every set over ISO 10068's range."""
    from handarm.analysis.plots import impedance_overlay_figure

    f = np.geomspace(10.0, 500.0, 200)
    for a in AXES:
        curves = {f"{v.name} ({label})": arms.impedance(a, f, v.bset) for label, (_, arms, cv) in runs.items()
                  for v in cv["variants"]}
        impedance_overlay_figure(f, curves, iso10068_reference(a), fid / f"impedance_{a}.png",
                                 title=f"driving-point impedance along {a}_h, elbow 90 deg: ISO 10068 and the "
                                       "variants")


def impedance_markdown(out: dict) -> str:
    """``impedance.md``: per variant and axis, modulus and phase bands in range, rms errors against the best
    constant's, Table 4 with precision and chance level, what it was fitted to; then the joint grid."""
    lines = ["# The FE arm as a biodynamic model: ISO 10068 impedance and Table 4, cross-validated", "",
             f"{1000 * out['mesh_size']:.0f} mm mesh, the mean subject on the "
             "compliant support (the closed loop's structure); impedance at elbow 90 deg (palm held along z_h and "
             "y_h, x_h through the out-of-plane slab), Table 4 at the extended arm (z_h drive, palm free along "
             "y_h). ISO ranges read as +-2 sd. Figures: [x_h](impedance_x.png), [y_h](impedance_y.png), "
             "[z_h](impedance_z.png). The shipped set, `biodynamic` on the anatomical bone density: "
             "[biodynamic.toml](biodynamic.toml).", ""]
    for label, x in out["sets"].items():
        lines += _set_markdown(label, x)
    lines += ["", f"{out['seconds']:.0f} s on this machine."]
    return "\n".join(lines) + "\n"


def _yes(flag: bool) -> str:
    return "yes" if flag else "no"


def _iso_cells(s: dict) -> str:
    return (f"{s['inside_band']} of {s['n_with_band']} | {s['phase_inside_band']} of {s['n_compared']} | "
            f"{s['rms_error_db']:.2f} ({s['constant_rms_error_db']:.2f}) | {s['rms_error_deg']:.1f} "
            f"({s['constant_rms_error_deg']:.1f}) |")


def _table(intro: str, header: str, align: str, rows: list[str]) -> list[str]:
    """A markdown table after a blank line and its introducing sentence."""
    return ["", intro, "", header, align, *rows]


def _set_markdown(label: str, out: dict) -> list[str]:
    lines = [f"## Parameter set `{out['parameters']}`, {label} (trabecular bone {out['trabecular_rho']:g} kg/m^3)",
             "", "| variant | fitted to | axis | modulus in range | phase in range | rms dB (constant) | rms deg "
             "(constant) |", "|---|---|---|---:|---:|---:|---:|"]
    for v in out["variants"]:
        for a in AXES:
            held = "" if a in v["fitted_axes"] else " (held out)"
            lines.append(f"| {v['name']} | {v['fitted_to']} | {a}_h{held} | {_iso_cells(v['iso'][a])}")
    if "subject" in out:
        lines += _table(f"The same set for the mean subject alone (`{out['variants'][-1]['name']}` without the "
                        "population average; its absorbed power and Table 4 resonances are this subject's):",
                        "| axis | modulus in range | phase in range | rms dB (constant) | rms deg (constant) |",
                        "|---|---:|---:|---:|---:|", [f"| {a}_h | {_iso_cells(s)}" for a, s in out["subject"].items()])
    lines += _table("Table 4 at the extended arm (54 measured ranges; chance: random lists of the same density):",
                    "| variant | fitted to | matched | model res. | precision | chance | p |",
                    "|---|---|---:|---:|---:|---:|---:|",
                    [f"| {v['name']} | {v['fitted_to']} | {t['matched']} of {t['n_measured']} | {t['n_model']} | "
                     f"{chance_cells(t)} |" for v in out["variants"] for t in (v["table4"],)])
    lines += _table("The loss grid (the interfaces fitted on ISO's mean at each loss factor, the population's spread "
                    "held). `biodynamic`: the most Table 4 resonances matched among the loss factors in soft tissue's "
                    "documented range (eligible), a tie to the lower chi2; iso_xyz: the lowest chi2 over all:",
                    "| soft-tissue loss | eligible | z_h palm tissue (N/m, fitted) | chi2 ISO | Table 4 matched | "
                    "model res. | p |", "|---:|---|---:|---:|---:|---:|---:|",
                    [f"| {g['eta_soft']:g} | {'yes' if g.get('eligible') else 'no'} | {g['radial_stiffness']:.3g} | "
                     f"{g['chi2_iso']:.0f} | {g['table4_matched']} | {g['table4_n_model']} | "
                     f"{g['table4_p_chance']:.3f} |" for g in out["joint_grid"]])
    if "spread" in out:
        lines += _table("The population's spread (sd of ln s, the members' frequency scale) against ISO's range "
                        "widths, the chosen loss factor held and the interfaces fitted again (chi2 of the widths: the "
                        "log ratio of the members' sd to the range's, over 0.35; 54 modulus and 54 phase widths):",
                        "| spread | chi2 ISO mean | chi2 ISO widths | chosen |", "|---:|---:|---:|---|",
                        [f"| {r['population_sd']:g} | {r['chi2_mean']:.0f} | {r['chi2_widths']:.0f} | "
                         f"{'yes' if r['chosen'] else ''} |" for r in out["spread"]])
    if "evidence" in out:
        lines += _table(f"Does ISO 10068 ask for each element of the joint set's structure? Each removed in turn, "
                        f"the rest fitted again (gain: chi2 difference / 2 less ln(n) / 2 per parameter; asked for at "
                        f">= {EVIDENCE:g}):", "| element | parameters | chi2 without | chi2 with | gain | asked for |",
                        "|---|---:|---:|---:|---:|---|",
                        [f"| {e['element']} | {e['parameters']} | {e['chi2_without']:.0f} | {e['chi2_with']:.0f} | "
                         f"{e['gain']:+.1f} | {'yes' if e['asked_for'] else 'no'} |" for e in out["evidence"]])
    if "bounds" in out:
        at = [r for r in out["bounds"] if r["at"] and not r["note"]]
        lines += _table(f"The joint set's interface parameters against their documented ranges (twice the "
                        f"sources' span, `handarm.fem.hand_interface.RANGES`): {len(at)} of "
                        f"{sum(not r['note'] for r in out['bounds'])} in use sit at a bound, where the data ask for a "
                        "value the sources do not support (absent: a mass at 0, the element left out; unused: a "
                        "fingers' spring and dashpot without a fingers' mass):",
                        "| interface | serves | parameter | value | range | at a bound |", "|---|---|---|---:|---|---|",
                        [f"| {r['interface']} | {r['serves']} | {r['parameter']} | {r['value']:.3g} | {r['low']:g}-"
                         f"{r['high']:g} | {r['note'] or r['at'] or 'no'} |" for r in out["bounds"]])
    if "characters" in out:
        lines += ["", "The first paper's three characteristic modes (Table 3) at the extended arm on its support, this "
                  "set's parameters (the interface and the loss do not change them): " + "; ".join(
                      f"{c['condition']} {'kept' if c['kept'] else 'not kept'} (rigid rotation along y_h first: "
                      f"{_yes(c['rigid_rotation'])}, sway: {_yes(c['sway'])}, elbow-joint mode among the first "
                      f"three: {_yes(c['elbow'])}; " + ", ".join(f"{m['frequency_hz']:.1f}" for m in c["modes"])
                      + " Hz)" for c in out["characters"]) + "."]
    lines += ["", f"{out['seconds']:.0f} s ({out['build_s']:.0f} s to mesh and project both postures).", ""]
    return lines
