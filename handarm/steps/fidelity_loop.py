"""Step ``handarm fidelity-loop``: the closed loop on the measured resonance tables, scored out of sample.

For each split of :data:`handarm.analysis.fidelity_loop.SPLITS` (fit on Table 5's OMA column and score on Table 4
and on Table 5's measured column; leave one sensor location out of Table 4, pooled on Table 4 and on the Table 5
values of each held-out location) the loop starts from
each of :data:`STRUCTURES` (the supported shoulder-motion model with the palm clamped in the handle, or on the
compliant contact) and steps while the evidence rule accepts; the contact replaces the clamped palm only when
its fit-set log posterior is higher by the evidence rule's margin. Every split's chosen model is written as a
variant file (``variants/<split>.toml``, :mod:`handarm.fem.variant`) and confirmed by a full FE solve of that
variant (its resonances rebuilt from a new basis). Also reported, and labelled as what they are: the support
stiffness and the contact springs scanned **on Table 4 itself** (in-sample upper bounds, never a claim).
Writes ``loop.json`` and ``loop.md`` in ``out_dir``.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from handarm.analysis import fidelity_loop as fl
from handarm.analysis.diagnosis.next_step import REFERENCE_NAME, next_step, next_step_text, reference_modes
from handarm.analysis.fidelity import BAND_HZ, F_BASIS_HZ, mode_character, model_resonances, table5_score
from handarm.analysis.resonances import agreement, merge_close
from handarm.analysis.scoring import Score, assign, chance_cells, format_p, score
from handarm.fem.harmonic import default_damping
from handarm.fem.materials import resolve_parameters
from handarm.fem.modal import describe_modes, modal_analysis
from handarm.fem.model import ArmModel
from handarm.fem.reduced import BasisData, Modification, ReducedArm
from handarm.fem.support import SUPPORT_REGIONS
from handarm.fem.system import FlooredRayleigh
from handarm.fem.variant import Variant
from handarm.geometry.anatomy import Anatomy
from handarm.geometry.anthropometry import resolve_subject
from handarm.geometry.arm import STUDY_MESH_SIZE
from handarm.geometry.layout import build_layout
from handarm.geometry.sensors import channel_parts
from handarm.io import prune, write_json, write_text
from handarm.reference import table5_column, table5_sources


def _held_out(rows: dict[str, list[float]], target: str) -> Score:
    if target.startswith("table5"):
        return table5_score([f for v in rows.values() for f in v], fl.table5_of(target))
    ranges = fl.table4_of(target)
    return score({g: rows.get(g, []) for g in ranges}, ranges)


def unexplained(rows: dict[str, list[float]], target: str) -> dict[str, list]:
    """The measured resonances of ``target`` that no model resonance partners (the one-to-one assignment of the
    score): Table 5 values, or Table 4 ranges per location and axis."""
    if target.startswith("table5"):
        meas = table5_column(fl.table5_of(target))
        got = {i for i, _, _ in assign(merge_close([f for v in rows.values() for f in v]), meas)}
        return {"all channels": [round(float(m), 1) for i, m in enumerate(meas) if i not in got]}
    ranges = fl.table4_of(target)
    out = {}
    for g, r in ranges.items():
        got = {i for i, _, _ in assign(rows.get(g, []), r)}
        out[g] = [f"{lo:g}-{hi:g}" for i, (lo, hi) in enumerate(r) if i not in got]
    return out


def table5_by_location(rows: dict[str, list[float]], locations) -> Score:
    """Table 5's measured values that are the means of ``locations``' Table 4 rows
    (:func:`handarm.reference.table5_sources`), each location's scored against the model resonances at that
    location (both axes merged within 1 %, as Table 5 merges channels): the Table 5 score of a variant that saw
    no data of those locations."""
    src = table5_sources()
    meas = {loc: [r.mean_hz for r in src if r.location == loc] for loc in locations}
    meas = {loc: v for loc, v in meas.items() if v}
    model = {loc: merge_close([f for g, v in rows.items() if channel_parts(g)[0] == loc for f in v]) for loc in meas}
    return score(model, meas)


def pooled_leave_one_out(splits: list[dict]) -> dict:
    """The leave-one-location-out splits' held-out model resonances together: scored on all of Table 4 (each
    location's resonances come from the variant fitted to the other two; a cross-validated score of the loop, with
    its chance level on the pooled lists), and on Table 5's measured column (:func:`table5_by_location`)."""
    rows: dict[str, list[float]] = {}
    for x in splits:
        if x["split"].startswith("loo_"):
            loc = x["score_on"].split(":")[1]
            rows.update({g: f for g, f in x["held_out_rows"].items() if g.startswith(loc + ".")})
    return _held_out(rows, "table4").as_dict() | {"unexplained": unexplained(rows, "table4"),
                                                  "table5_measured": table5_by_location(rows, fl.LOCATIONS).as_dict()}


#: Modes computed for :func:`_characters`: the paper's three characteristic modes and the supported body's two
#: modes on its support below them.
N_CHARACTER_MODES = 6


def _characters(structure: dict, params) -> list[dict]:
    """The first paper's three characteristic modes of a structure's model in both conditions
    (:func:`mode_character`), full FE, free palm as in the modal step (sensor masses, mounts and the damping
    floor left out: modes of the arm). Kept per parameter set: the start and the leave-one-out variants differ
    only in their damping."""
    key = params.to_toml().split("\n", 1)[1]  # the name aside
    cache = structure.setdefault("characters", {})
    if key not in cache:
        model, out = structure["model"], []
        for cond in ("shoulder_motion", "fixed_shoulder"):
            modes = modal_analysis(model.system(params, cond), N_CHARACTER_MODES)
            out.append(mode_character(modes.frequencies_hz, describe_modes(model, params, cond, modes), cond))
        cache[key] = out
    return cache[key]


#: Starting structures (name, grip): the palm clamped in the handle along z_h and free along y_h (the best of
#: ``results/fidelity``), or on the compliant hand-handle contact (:mod:`handarm.fem.contact`). Both rest the
#: pelvis on the compliant support; their trunk is :data:`TRUNK_BANDS`'s.
STRUCTURES = (("clamped_palm", "free_y"), ("contact", "contact"))
#: Whether the loop's structures have the banded trunk: a core with a lumbar band and a shoulder-girdle band
#: (:class:`~handarm.geometry.anatomy.Anatomy`), all three of the trunk's material at the start (the paper's block),
#: the library then holding the bands (``trunk_band@...``) beside the core (``trunk``). Off: run on the real
#: tables with it on (2026-12-18), the leave-one-out folds took the same steps and scored the same 29 of 54, no
#: band step gained more than 0.54 in any split, the OMA fit took the core (x0.16) instead of the wrist band and
#: its variant failed the three-mode check (its first arm mode a 30 Hz trunk mode), and each evaluation cost
#: 1.5-2.4x more (the bands' derivative vectors add about 100 basis vectors), so the loop would exceed its 5 minutes.
TRUNK_BANDS = False
#: Whether the loop goes on from an arm rebased at each accepted modulus step (``closed_loop(rebase=True)``). Off:
#: on the real tables (2026-12-18) the contact structure's leave-one-out step to a 20x softer trunk asked for that
#: model's modes below 1.5 kHz, hundreds of them; the run passed 9 minutes and 4.3 GB and was stopped. The report
#: instead gives each variant's distance from its full solve (``Full FE confirmation``).
REBASE = False


def _variant(arm: ReducedArm, mod: Modification, name: str, grip: str, fitted_to: str, note: str) -> Variant:
    floor = mod.damping.floor_zeta if isinstance(mod.damping, FlooredRayleigh) else None
    return Variant(name, arm.scaled_parameters(mod.E_factor, name), "shoulder_motion", grip, True, fitted_to, note,
                   sensor_masses=dict(mod.masses), sensor_mounts=dict(mod.mounts), damping_floor_zeta=floor,
                   trunk_bands=TRUNK_BANDS)


def _by_group(rows: list[dict]) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {}
    for r in rows:
        out.setdefault(f"{r['location']}.{r['axis']}", []).append(r["frequency_hz"])
    return out


def _structure(name: str, grip: str, p, subject: str, mesh_size: float):
    layout = build_layout(resolve_subject(subject), anatomy=Anatomy(trunk_bands=TRUNK_BANDS))
    model = ArmModel.of_layout(layout, mesh_size=mesh_size, support=True, contact=grip == "contact")
    data = BasisData(model, p, "shoulder_motion", f_basis=F_BASIS_HZ, grip=grip)
    regions = fl.varied_regions(model.region_names, model.weights(p)[0])
    arm = ReducedArm(data, default_damping(), regions=regions)
    return {"name": name, "grip": grip, "model": model, "arm": arm, "base": fl.model_rows(arm, Modification()),
            "cache": {}}


def _split(st: dict, p, name: str, fit: str, target: str, out_dir: Path) -> dict:
    """Every structure's loop on one split; the fit set's log posterior chooses (module docstring)."""
    runs = []
    for s in st:
        loop = fl.closed_loop(s["arm"], fit, cache=s["cache"], rebase=REBASE)
        start = fl.fit_score(s["base"], fit)
        runs.append({"structure": s, "loop": loop, "steps": loop.steps, "start": start,
                     "log_posterior": fl.log_posterior(loop.steps, start)})
    # another structure replaces the first (the reference) only by the evidence rule's margin
    best = max(runs[1:], key=lambda r: r["log_posterior"], default=runs[0])
    if best["log_posterior"] < runs[0]["log_posterior"] + fl.EVIDENCE:
        best = runs[0]
    s, mod = best["structure"], best["loop"].mod
    note = "; ".join(f"{x.candidate} {x.value:.3g}" for x in best["steps"] if x.accepted) or "no step accepted"
    v = _variant(s["arm"], mod, f"loop_{name}", s["grip"], fit, f"{s['name']}: {note}")
    write_text(out_dir / "variants" / f"{name}.toml", v.to_toml())
    full = _by_group(model_resonances(s["model"], v.params, "shoulder_motion", grip=s["grip"],
                                      masses=v.sensor_masses, mounts=v.sensor_mounts, damping=v.damping()))
    reduced = best["loop"].rows()
    confirmation = agreement(full, reduced) | {"fit_reduced": fl.fit_score(reduced, fit),
                                               "fit_full": fl.fit_score(full, fit)}
    return {"split": name, "fit": fit, "score_on": target, "structure": s["name"],
            "steps": [dataclasses.asdict(x) for x in best["steps"]],
            "held_out_before": _held_out(s["base"], target).as_dict(),
            "held_out_after": _held_out(full, target).as_dict(), "held_out_rows": full,
            # Table 5's measured values are Table 4 means: out of sample only for a fit on neither (the OMA column)
            "table5_measured": _held_out(full, "table5_measured").as_dict() if fit == "table5_oma" else None,
            "unexplained": unexplained(full, target), "modes": _characters(s, v.params), "confirmation": confirmation,
            "fit_before": best["start"], "variant": f"variants/{name}.toml",
            "structures": [{"structure": r["structure"]["name"], "fit_start": r["start"],
                            "log_posterior": round(r["log_posterior"], 2),
                            "accepted": [f"{x.candidate} {x.value:.3g}" for x in r["steps"] if x.accepted],
                            "held_out_reduced": _held_out(r["loop"].rows(), target).as_dict()} for r in runs]}


def fidelity_loop_step(out_dir: str | Path = "results/fidelity", *, params=None, subject: str = "mean",
                       mesh_size: float = STUDY_MESH_SIZE, progress: bool = True) -> dict:
    """Run every split from every structure, write the variants, ``loop.json`` and ``loop.md``."""
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    p = resolve_parameters(params)
    st = [_structure(n, g, p, subject, mesh_size) for n, g in STRUCTURES]
    bar = tqdm(fl.SPLITS, desc="closed loop", unit="split", disable=not progress)
    splits = [_split(st, p, name, fit, target, out_dir) for name, fit, target in bar]
    prune(out_dir / "variants", {f"{name}.toml" for name, _, _ in fl.SPLITS}, "*.toml")  # an earlier run's splits
    clamped, contact = st
    k0 = p.materials["support"].E
    run = fl.closed_loop(clamped["arm"], "table5_measured", cache=clamped["cache"], rebase=REBASE)  # in sample
    steps, rows = run.steps, run.rows()
    table5_in_sample = {"accepted": [f"{x.candidate} {x.value:.3g}" for x in steps if x.accepted],
                        "table5_measured": _held_out(rows, "table5_measured").as_dict(),
                        "table4": _held_out(rows, "table4").as_dict(),
                        "unexplained": unexplained(rows, "table5_measured")["all channels"]}
    scan = [{"support_n_per_m": float(k), **_held_out(fl.model_rows(clamped["arm"], Modification(
        E_factor={r: k / k0 for r in SUPPORT_REGIONS})), "table4").as_dict()} for k in np.geomspace(1e3, 2e5, 9)]
    kz0, ky0 = p.materials["contact_z"].E, p.materials["contact_y"].E
    grid = [{"contact_z_n_per_m": float(kz), "contact_y_n_per_m": float(ky), **_held_out(fl.model_rows(
        contact["arm"], Modification(E_factor={"handle_contact_z": kz / kz0, "handle_contact_y": ky / ky0})),
        "table4").as_dict()} for kz in np.geomspace(4.4e3, 5e5, 5) for ky in np.geomspace(4.9e2, 5e4, 3)]
    pooled = pooled_leave_one_out(splits)
    summary = {"parameters": p.name, "mesh_size": mesh_size, "subject": subject, "evidence": fl.EVIDENCE,
               "trunk_bands": TRUNK_BANDS,
               "splits": splits, "pooled_leave_one_out": pooled, "next_step": _next_steps(pooled, table5_in_sample),
               "identifiability": {x["name"]: fl.identifiability(x["arm"]) for x in st},
               "in_sample_support_scan": scan, "in_sample_contact_scan": grid,
               "in_sample_table5": table5_in_sample, "start_modes": _characters(clamped, p),
               "seconds": time.perf_counter() - t0}
    write_json(out_dir / "loop.json", summary)
    write_text(out_dir / "loop.md", _markdown(summary))
    return summary


def _next_steps(pooled: dict, table5_in_sample: dict) -> dict:
    """What the unexplained resonances ask for next (:func:`~handarm.analysis.diagnosis.next_step.next_step`):
    Table 4's ranges the cross-validated loop leaves without a partner, and Table 5's values that even a fit on
    Table 5 leaves, each set against the second paper's bare-hand modes."""
    ref = reference_modes()
    ranges = [tuple(float(x) for x in r.split("-")) for rows in pooled["unexplained"].values() for r in rows]
    return {"reference": REFERENCE_NAME, "reference_modes": ref,
            "table4_leave_one_out": next_step(ranges, ref), "table5_in_sample": next_step(
                table5_in_sample["unexplained"], ref)}


def _score_text(d: dict) -> str:
    """A score in a sentence: matched of measured, model resonances, precision and the chance level."""
    return (f"**{d['matched']} of {d['n_measured']}**, {d['n_model']} model resonances, precision "
            f"{d['precision']:.2f}, chance {d['chance_mean']:.1f} +- {d['chance_std']:.1f}, "
            f"p {format_p(d['p_chance'])}")


def _markdown(s: dict) -> str:
    lines = ["# The closed loop on the measured tables", "",
             "Start: the mean subject's shoulder-motion arm on its compliant support (1e4 N/m), parameter set "
             f"`{s['parameters']}`, {1000 * s['mesh_size']:.0f} mm mesh, reduced arm, in two structures: the palm "
             "clamped in the handle along z_h and free along y_h (`clamped_palm`), or moved by the handle through "
             "the palm's soft tissue (`contact`: 5.7e4 N/m along z_h, 1.8e4 N/m along y_h, `handarm.fem.contact`); "
             + ("both with the banded trunk, its core and its lumbar and shoulder-girdle bands all of the trunk's "
                "material at the start (the paper's homogeneous block, `handarm.geometry.anatomy`). "
                if s.get("trunk_bands") else "both with the paper's homogeneous trunk block. ")
             + "Candidates: the support (its fore-aft and vertical springs together and apart), the contact "
             "springs, each joint band, each segment's muscle, the trunk (and a banded trunk's bands), each "
             "over its documented range, a strapped sensor's mass (3-30 g) and the sensor on the soft tissue over "
             "the bone (its mass on a layer resonating at 20-600 Hz, zeta 0.2) at each location, and the damping "
             "ratio of the modes below 12 Hz held at 0.05-0.43 instead of Rayleigh's alpha / (2 w), with log-normal "
             "priors (`handarm.analysis.fidelity_loop`). A step is accepted when its log posterior gain on the fit "
             f"set is >= {s['evidence']:g}; the contact replaces the clamped palm only when its fit-set log "
             "posterior is higher by that margin too. The held-out score is "
             "never used by the loop; it is measured on the final variant by a full FE solve.", "",
             "| split | fit on | scored on | structure | steps (accepted) | held out before | held out after: "
             "matched | model res. | precision | chance | p |", "|---|---|---|---|---|---|---:|---:|---:|---:|---:|"]
    for x in s["splits"]:
        acc = "; ".join(f"{st['candidate']} {st['value']:.3g} (+{st['gain']:.1f})" for st in x["steps"]
                        if st["accepted"]) or "none (best: " + ", ".join(
            f"{st['candidate']} {st['gain']:+.1f}" for st in x["steps"][-1:]) + ")"
        b, a = x["held_out_before"], x["held_out_after"]
        lines.append(f"| {x['split']} | {x['fit']} | {x['score_on']} | {x['structure']} | {acc} | {b['matched']} of "
                     f"{b['n_measured']} | {a['matched']} of {a['n_measured']} | {a['n_model']} | {chance_cells(a)} |")
    lines += _confirmation_markdown(s["splits"])
    pool = s["pooled_leave_one_out"]
    lines += ["", "Leave one location out, pooled (each location's resonances from the variant fitted to the other "
              f"two, scored on all of Table 4): {_score_text(pool)}."]
    t5 = [x for x in s["splits"] if x.get("table5_measured")]
    lines += ["", "Table 5's measured column, out of sample. Its 21 values are Table 4 rows' means (one row each, "
              "`handarm.reference.table5_sources`), so a fit on either scored on the other would be in sample. "
              "Scored instead:"]
    lines += [f"- on `{x['split']}` (fitted on {x['fit']}), all channels merged within 1 % as Table 5 merges "
              f"them: {_score_text(x['table5_measured'])};"
              for x in t5]
    lines += ["- each value against the leave-one-out variant that did not see its location (that location's "
              f"resonances, both axes merged within 1 %): {_score_text(pool['table5_measured'])}."]
    lines += ["", "Measured resonances no model resonance partners (held out, the final variants; the pooled row for "
              "the leave-one-out splits):", "", "| split | location.axis | measured, unexplained |", "|---|---|---|"]
    for name, un in [(x["split"], x["unexplained"]) for x in s["splits"] if not x["split"].startswith("loo_")] + \
            [("loo pooled", pool["unexplained"])]:
        lines += [f"| {name} | {g} | {', '.join(str(v) for v in vals)} |" for g, vals in un.items() if vals]
    lines += _modes_markdown(s)
    lines += ["", "## Both structures per split", "",
              "The structure not chosen, for comparison (held-out score on the reduced arm).", "",
              "| split | structure | fit-set matches at start | log posterior | accepted | held out: matched | model "
              "res. | precision | chance | p |", "|---|---|---:|---:|---|---:|---:|---:|---:|---:|"]
    for x in s["splits"]:
        for r in x["structures"]:
            h = r["held_out_reduced"]
            lines.append(f"| {x['split']} | {r['structure']} | {r['fit_start']} | {r['log_posterior']:.1f} | "
                         f"{'; '.join(r['accepted']) or 'none'} | {h['matched']} of {h['n_measured']} | "
                         f"{h['n_model']} | {chance_cells(h)} |")
    lines += ["", "## Identifiability", "",
              "The largest relative shift of the first 20 natural frequencies when a candidate goes to either end of "
              "its range (values relative to the start: a factor, or kg). Below the 5 % matching slack no "
              "resonance table can tell its value.", "",
              "| structure | candidate | range | largest shift | identifiable |", "|---|---|---|---:|---|"]
    for name, rows in s["identifiability"].items():
        lines += [f"| {name} | {r['candidate']} | {r['low']:.3g}-{r['high']:.3g} | "
                  + ("peaks, not frequencies" if r["kind"] == "damping" else f"{100 * r['max_shift']:.1f} %")
                  + f" | {'yes' if r['identifiable'] else 'no'} |" for r in rows]
    lines += _in_sample_markdown(s)
    lines += _next_step_markdown(s["next_step"])
    lines += ["", f"{s['seconds']:.0f} s on this machine."]
    return "\n".join(lines) + "\n"


#: The agreement of reduced-arm and full-FE resonances a confirmation asks for (relative).
CONFIRM_TOL = 1e-3


def _confirmation_markdown(splits: list[dict]) -> list[str]:
    """How each split's final variant, chosen on the reduced arm, fares in its full FE solve."""
    lines = ["", f"Full FE confirmation of each split's variant (reduced arm against the full solve: the largest "
             "relative difference of their resonances paired within 5 %, resonances of either without a partner, "
             f"and the fit-set score of each; asked: within {CONFIRM_TOL:g}):", ""]
    for x in splits:
        c = x["confirmation"]
        ok = c["max_relative_difference"] <= CONFIRM_TOL and not c["unpaired"]
        lines.append(f"- `{x['split']}`: {c['max_relative_difference']:.1e} over {c['pairs']} pairs, {c['unpaired']} "
                     f"unpaired; fit set {c['fit_reduced']} -> {c['fit_full']} matched"
                     + ("" if ok else " (**not within the tolerance**: this far from its basis the reduced arm is "
                        "off; " + ("the fit-set score is the same, so the accepted steps stand" if c["fit_reduced"]
                                   == c["fit_full"] else "the full solve does not reproduce the fit-set score the "
                                   "steps were accepted on") + "; the held-out scores are the full solve's)") + ";")
    lines[-1] = lines[-1][:-1] + "."
    return lines


def _modes_markdown(s: dict) -> list[str]:
    """The section on the first paper's three characteristic modes of the start and of each split's variant."""
    lines = ["", "## The first three modes", "",
             "Does each model keep the first paper's characteristic modes (Table 3, section 3.1)? The rigid rotation "
             "about the shoulder along y_h first; with shoulder motion a z_h mode at 8-18 Hz second, with the "
             "shoulder fixed no z_h mode below 20 Hz; an elbow mode among the first three "
             "(`handarm.analysis.fidelity.mode_character`, full FE, free palm; modes of the body rocking on its "
             "support skipped).", "",
             "| model | condition | first three modes (Hz) | rigid rotation | z_h sway | elbow | kept |",
             "|---|---|---|---|---|---|---|"]
    yes = {True: "yes", False: "**no**"}
    for name, chars in [("start", s["start_modes"])] + [(x["split"], x["modes"]) for x in s["splits"]]:
        for c in chars:
            f = ", ".join(f"{m['frequency_hz']:.1f}" for m in c["modes"])
            lines.append(f"| {name} | {c['condition']} | {f} | {yes[c['rigid_rotation']]} | {yes[c['sway']]} | "
                         f"{yes[c['elbow']]} | {yes[c['kept']]} |")
    return lines


def _next_step_markdown(ns: dict) -> list[str]:
    """The section on what the unexplained resonances ask for next."""
    modes = ", ".join(f"{m['label']} {m['frequency_hz']:.0f} Hz" for m in ns["reference_modes"]
                      if m["frequency_hz"] <= BAND_HZ[1])
    return ["", "## What the evidence asks for next", "",
            "No candidate of the library partners the resonances above. Is the missing structure the hand's own? "
            f"The second paper's lumped hand-arm model, bare hand, has palm, forearm and finger masses of their own "
            f"(`handarm.fem.glove_arm.hand_arm_modes`; bent arm, its Table 3 parameters): its modes in the band are "
            f"{modes}. Set against them (`handarm.analysis.diagnosis.next_step`, a value counts when a mode lies "
            f"within {100 * ns['table5_in_sample']['tolerance']:.0f} % of it; the chance level places each value at "
            f"random in {BAND_HZ[0]:g}-{BAND_HZ[1]:g} Hz):", "",
            f"- Table 4's ranges the leave-one-out loop leaves without a partner: "
            f"{next_step_text(ns['table4_leave_one_out'], ns['reference'])}.",
            f"- Table 5's values even the fit on Table 5 leaves: "
            f"{next_step_text(ns['table5_in_sample'], ns['reference'])}."]


def _in_sample_markdown(s: dict) -> list[str]:
    """The in-sample section: what the measured tables would pick if they were fitted (never a claim)."""
    lines = ["", "## In-sample, for orientation only: fitted on the measured tables themselves", "",
             "This is what the measured tables would pick if they were fitted; the loop above never sees it.", ""]
    t5 = s["in_sample_table5"]
    lines += ["The loop fitted on Table 5's measured column itself (clamped palm, reduced arm; accepted: "
              f"{'; '.join(t5['accepted']) or 'none'}): on Table 5 {_score_text(t5['table5_measured'])}; on "
              f"Table 4 {_score_text(t5['table4'])}. What the loop, one step at a time under its priors, reaches "
              "on Table 5 when Table 5 chooses (the out-of-sample rows above are what the other lists choose); "
              "Table 5's values it leaves without "
              f"a partner (Hz): {', '.join(f'{v:g}' for v in t5['unexplained'])}.", "",
              "| support (N/m), clamped palm | matched of 54 | model res. | precision | chance | p |",
              "|---:|---:|---:|---:|---:|---:|"]
    lines += [f"| {r['support_n_per_m']:.3g} | {r['matched']} | {r['n_model']} | {chance_cells(r)} |"
              for r in s["in_sample_support_scan"]]
    lines += ["", "| contact z_h (N/m) | contact y_h (N/m) | matched of 54 | model res. | precision | chance | p |",
              "|---:|---:|---:|---:|---:|---:|---:|"]
    lines += [f"| {r['contact_z_n_per_m']:.3g} | {r['contact_y_n_per_m']:.3g} | {r['matched']} | {r['n_model']} | "
              f"{chance_cells(r)} |" for r in s["in_sample_contact_scan"]]
    return lines
