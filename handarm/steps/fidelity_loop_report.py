"""``loop.md`` of step ``handarm fidelity-loop`` (:mod:`handarm.steps.fidelity_loop`): the loop's summary in
words and tables. Every score is printed with its precision and chance level (:func:`_score_text`,
:func:`~handarm.analysis.scoring.chance_cells`)."""

from __future__ import annotations

from handarm.analysis.diagnosis.next_step import next_step_text
from handarm.analysis.fidelity import candidates as lc
from handarm.analysis.fidelity.loop import EVIDENCE
from handarm.analysis.fidelity.result import LoopResult, SplitResult
from handarm.analysis.fidelity.tables import BAND_HZ
from handarm.analysis.scoring import chance_cells, format_p
from handarm.steps.fidelity_hypotheses_report import (
    damping_cap_markdown,
    fingers_markdown,
    out_of_plane_markdown,
    posture_markdown,
    score_text,
)


def _shift_text(d: dict) -> str:
    """The shifted chance level of a score (:func:`handarm.analysis.scoring.shift_chance`), in a sentence."""
    if "shift" not in d:
        return ""
    x = d["shift"]
    return (" Against a harder chance level, the same resonances moved together at random (circularly in "
            "log-frequency, each location and axis by its own amount of at least 10 %, so their number, spacing and "
            f"pattern stay the model's): {x['shift_mean']:.1f} +- {x['shift_std']:.1f}, p {format_p(x['p_shift'])}.")


def loop_markdown(s: LoopResult) -> str:
    """``loop.md``: the splits' table, the confirmations, the out-of-sample Table 5 scores, the unexplained
    resonances, the first three modes, both structures, identifiability, the in-sample orientation and the next
    step."""
    lines = ["# The closed loop on the measured tables", "",
             "Start: the mean subject's shoulder-motion arm on its compliant support (1e4 N/m), parameter set "
             f"`{s.parameters}`, {1000 * s.mesh_size:.0f} mm mesh, reduced arm, in two structures: the palm "
             "clamped in the handle along z_h and free along y_h (`clamped_palm`), or moved by the handle through "
             "the palm's soft tissue (`contact`: 5.7e4 N/m along z_h, 1.8e4 N/m along y_h, `handarm.fem.contact`); "
             + ("both with the banded trunk, its core and its lumbar and shoulder-girdle bands all of the trunk's "
                "material at the start (the paper's homogeneous block, `handarm.geometry.anatomy`). "
                if s.trunk_bands else "both with the paper's homogeneous trunk block. ")
             + "Candidates: the support (its fore-aft and vertical springs together and apart), the contact "
             "springs, each joint band, each segment's muscle, the trunk (and a banded trunk's bands), each "
             "over its documented range, a strapped sensor's mass (3-30 g) and the sensor on the soft tissue over "
             "the bone (its mass on a layer resonating at 20-600 Hz, zeta 0.2) at each location, the soft tissue "
             f"under the strap wobbling on the bone with the sensor on it ({lc.TISSUE_MASS_KG:g} kg at "
             f"{lc.TISSUE_HZ[0]:g}-{lc.TISSUE_HZ[1]:g} Hz, zeta {lc.TISSUE_ZETA:g}) at each location, "
             f"{lc.WOBBLE_SHARE:g} of the forearm's or the upper arm's muscle wobbling on the bone at mid-segment "
             f"({lc.WOBBLE_HZ[0]:g}-{lc.WOBBLE_HZ[1]:g} Hz, zeta {lc.WOBBLE_ZETA:g}), the index and middle fingers "
             f"between the handle and the palm (their springs {lc.FINGER_FACTOR[0]:g}-{lc.FINGER_FACTOR[1]:g}x the "
             "second paper's), the damping ratio of the modes below 12 Hz held at "
             f"{lc.DAMPING_FLOOR[0]:g}-{lc.DAMPING_FLOOR[1]:g} instead of Rayleigh's alpha / (2 w), and that of the "
             f"modes above 250 Hz capped at {lc.DAMPING_CAP[0]:g}-{lc.DAMPING_CAP[1]:g} instead of Rayleigh's "
             "growing beta w / 2, with log-normal priors (`handarm.analysis.fidelity.candidates`, "
             "`handarm.analysis.fidelity.loop`). A step is accepted when its log posterior gain on the fit "
             f"set is >= {s.evidence:g}; the contact replaces the clamped palm only when its fit-set log "
             "posterior is higher by that margin too. The held-out score is "
             "never used by the loop; it is measured on the final variant by a full FE solve.", "",
             "| split | fit on | scored on | structure | steps (accepted) | held out before | held out after: "
             "matched | model res. | precision | chance | p |", "|---|---|---|---|---|---|---:|---:|---:|---:|---:|"]
    for x in s.splits:
        acc = "; ".join(f"{st['candidate']} {st['value']:.3g} (+{st['gain']:.1f})" for st in x.steps
                        if st["accepted"]) or "none (best: " + ", ".join(
            f"{st['candidate']} {st['gain']:+.1f}" for st in x.steps[-1:]) + ")"
        b, a = x.held_out_before, x.held_out_after
        lines.append(f"| {x.split} | {x.fit} | {x.score_on} | {x.structure} | {acc} | {b['matched']} of "
                     f"{b['n_measured']} | {a['matched']} of {a['n_measured']} | {a['n_model']} | {chance_cells(a)} |")
    lines += confirmation_markdown(s.splits)
    pool = s.pooled_leave_one_out
    lines += ["", "Leave one location out, pooled (each location's resonances from the variant fitted to the other "
              f"two, scored on all of Table 4): {score_text(pool)}." + _shift_text(pool), "",
              "![Where the models resonate against Table 4's ranges: the start, the leave-one-out variants pooled, "
              "the OMA fit and the paper's FE](resonance_map.png)"]
    lines += _table5_markdown(s) + _excitation_markdown(s)
    lines += ["", "Measured resonances no model resonance partners (held out, the final variants; the pooled row for "
              "the leave-one-out splits):", "", "| split | location.axis | measured, unexplained |", "|---|---|---|"]
    for name, un in [(x.split, x.unexplained) for x in s.splits if not x.split.startswith("loo_")] + \
            [("loo pooled", pool["unexplained"])]:
        lines += [f"| {name} | {g} | {', '.join(str(v) for v in vals)} |" for g, vals in un.items() if vals]
    lines += _modes_markdown(s)
    lines += ["", "## Both structures per split", "",
              "The structure not chosen, for comparison (held-out score on the reduced arm).", "",
              "| split | structure | fit-set matches at start | log posterior | accepted | held out: matched | model "
              "res. | precision | chance | p |", "|---|---|---:|---:|---|---:|---:|---:|---:|---:|"]
    for x in s.splits:
        for r in x.structures:
            h = r["held_out_reduced"]
            lines.append(f"| {x.split} | {r['structure']} | {r['fit_start']} | {r['log_posterior']:.1f} | "
                         f"{'; '.join(r['accepted']) or 'none'} | {h['matched']} of {h['n_measured']} | "
                         f"{h['n_model']} | {chance_cells(h)} |")
    lines += ["", "## Identifiability", "",
              "The largest relative shift of the first 20 natural frequencies when a candidate goes to either end of "
              "its range (values relative to the start: a factor, or kg). Below the 5 % matching slack no "
              "resonance table can tell its value.", "",
              "| structure | candidate | range | largest shift | identifiable |", "|---|---|---|---:|---|"]
    for name, rows in s.identifiability.items():
        lines += [f"| {name} | {r['candidate']} | {r['low']:.3g}-{r['high']:.3g} | "
                  + ("peaks, not frequencies" if r["kind"] in lc.DAMPING_KINDS else f"{100 * r['max_shift']:.1f} %")
                  + f" | {'yes' if r['identifiable'] else 'no'} |" for r in rows]
    lines += _in_sample_markdown(s)
    lines += next_step_markdown(s.next_step)
    lines += out_of_plane_markdown(s) + posture_markdown(s) + fingers_markdown(s) + damping_cap_markdown(s)
    lines += glance_markdown(s)
    lines += ["", f"{s.seconds:.0f} s on this machine."]
    return "\n".join(lines) + "\n"


#: The agreement of reduced-arm and full-FE resonances a confirmation asks for (relative).
CONFIRM_TOL = 1e-3



def _table5_markdown(s: LoopResult) -> list[str]:
    """Table 5's measured column out of sample: the OMA fit, the leave-one-out variants by location and the
    measurement's own score, its ceiling."""
    pool = s.pooled_leave_one_out
    t5 = [x for x in s.splits if x.table5_measured]
    lines = ["", "Table 5's measured column, out of sample. Its 21 values are Table 4 rows' means (one row each, "
              "`handarm.core.reference.table5_sources`), so a fit on either scored on the other would be in sample. "
              "Scored instead:"]
    lines += [f"- on `{x.split}` (fitted on {x.fit}), all channels merged within 1 % as Table 5 merges "
              f"them: {score_text(x.table5_measured)};"
              for x in t5]
    lines += ["- each value against the leave-one-out variant that did not see its location (that location's "
              f"resonances, both axes merged within 1 %): {score_text(pool['table5_measured'])}"
              + (";" if s.table5_ceiling else ".")]
    if s.table5_ceiling:
        c = s.table5_ceiling
        lines += ["- the ceiling, the measurement itself (each Table 4 row's mean as a resonance, "
                  f"`handarm.analysis.fidelity.measured_as_model`): merged, {score_text(c['pooled'])}; by "
                  f"location, {score_text(c['by_location'])}. Table 5 lists {c['pooled']['n_measured']} of the "
                  f"{c['pooled']['n_model']} distinct resonances Table 4 measured, so a model that resonates "
                  f"wherever the measurement does reaches a precision of {c['pooled']['precision']:.2f} there"
                  + (": a precision of 0.5 on Table 5 asks a model to leave out resonances the measurement shows."
                     if c["pooled"]["precision"] < 0.5 else ".") + " A model's resonances the "
                  "measurement does not show are counted on Table 4 (the precision of the splits' table)."]
    return lines


def _excitation_markdown(s: LoopResult) -> list[str]:
    """The out-of-sample scores without the measured resonances at the excitation's lower edge."""
    e = s.in_excitation
    if not e:
        return []
    lo, hi = e["excitation_hz"]
    return ["", f"Without the excitation's edge. The handle was driven at {lo:g}-{hi:g} Hz (first paper, section 2.2); "
            f"Table 4's ranges that start below {lo:g} Hz are peaks at or beyond that edge, real or an artefact of "
            f"it. Without them ({e['n_table4']} of Table 4's ranges and {e['n_table5']} of Table 5's values left), "
            f"model and random resonances counted from {lo:g} Hz "
            "(`handarm.analysis.fidelity.table4_in_excitation`): Table 4, leave one location out, pooled: "
            f"{score_text(e['table4_leave_one_out'])}; Table 5's measured column from the OMA fit: "
            f"{score_text(e['table5_oma_fit'])}."]

def confirmation_markdown(splits: list[SplitResult]) -> list[str]:
    """How each split's final variant, chosen on the reduced arm, fares in its full FE solve."""
    lines = ["", f"Full FE confirmation of each split's variant (reduced arm against the full solve: the largest "
             "relative difference of their resonances paired within 5 %, resonances of either without a partner, "
             f"and the fit-set score of each; asked: within {CONFIRM_TOL:g}):", ""]
    for x in splits:
        c = x.confirmation
        ok = c["max_relative_difference"] <= CONFIRM_TOL and not c["unpaired"]
        how = " (the chosen structure's loop run again, rebased where its modulus steps land)" if x.rebased else ""
        lines.append(f"- `{x.split}`{how}: {c['max_relative_difference']:.1e} over {c['pairs']} pairs, "
                     f"{c['unpaired']} unpaired; fit set {c['fit_reduced']} -> {c['fit_full']} matched"
                     + ("" if ok else " (**not within the tolerance**: this far from its basis the reduced arm is "
                        "off; " + ("the fit-set score is the same, so the accepted steps stand" if c["fit_reduced"]
                                   == c["fit_full"] else "the full solve does not reproduce the fit-set score the "
                                   "steps were accepted on") + "; the held-out scores are the full solve's)") + ";")
    lines[-1] = lines[-1][:-1] + "."
    return lines


def _modes_markdown(s: LoopResult) -> list[str]:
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
    for name, chars in [("start", s.start_modes)] + [(x.split, x.modes) for x in s.splits]:
        for c in chars:
            f = ", ".join(f"{m['frequency_hz']:.1f}" for m in c["modes"])
            lines.append(f"| {name} | {c['condition']} | {f} | {yes[c['rigid_rotation']]} | {yes[c['sway']]} | "
                         f"{yes[c['elbow']]} | {yes[c['kept']]} |")
    return lines


def next_step_markdown(ns: dict) -> list[str]:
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
            f"{next_step_text(ns['table5_in_sample'], ns['reference'])}."] + _tissue_markdown(ns)


def _tissue_markdown(ns: dict) -> list[str]:
    """The soft tissue of the library (under the straps; along the segments): how near the evidence came to
    asking for it, and what stays untested."""
    what = {"tissue": "the soft tissue under each strap, wobbling on the bone with the sensor on it "
                      "(`tissue@<location>`)",
            "wobble": f"{lc.WOBBLE_SHARE:g} of the forearm's or the upper arm's muscle wobbling on the bone at "
                      "mid-segment (`wobble@<segment>`)"}
    done = {k: ns[k] for k in what if ns.get(k) and ns[k]["best_gain"] is not None}
    if not done:
        return []
    parts = [f"{what[k]}: {t['best_gain']:+.2f} (`{t['candidate']}`, {t['split']})" for k, t in done.items()]
    return ["", "Soft tissue on the bone is in the library (`handarm.analysis.fidelity.candidates`). Its best log "
            "posterior gain in any scan of any split, the in-sample fit on Table 5 included, against the "
            f"{EVIDENCE:g} a step needs: " + "; ".join(parts) + ". It is not what the measurements ask for."]


def _in_sample_markdown(s: LoopResult) -> list[str]:
    """The in-sample section: what the measured tables would pick if they were fitted (never a claim)."""
    lines = ["", "## In-sample, for orientation only: fitted on the measured tables themselves", "",
             "This is what the measured tables would pick if they were fitted; the loop above never sees it.", ""]
    t5 = s.in_sample_table5
    lines += ["The loop fitted on Table 5's measured column itself (clamped palm, reduced arm; accepted: "
              f"{'; '.join(t5['accepted']) or 'none'}): on Table 5 {score_text(t5['table5_measured'])}; on "
              f"Table 4 {score_text(t5['table4'])}. What the loop, one step at a time under its priors, reaches "
              "on Table 5 when Table 5 chooses (the out-of-sample rows above are what the other lists choose); "
              "Table 5's values it leaves without "
              f"a partner (Hz): {', '.join(f'{v:g}' for v in t5['unexplained'])}.", "",
              "| support (N/m), clamped palm | matched of 54 | model res. | precision | chance | p |",
              "|---:|---:|---:|---:|---:|---:|"]
    lines += [f"| {r['support_n_per_m']:.3g} | {r['matched']} | {r['n_model']} | {chance_cells(r)} |"
              for r in s.in_sample_support_scan]
    lines += ["", "| contact z_h (N/m) | contact y_h (N/m) | matched of 54 | model res. | precision | chance | p |",
              "|---:|---:|---:|---:|---:|---:|---:|"]
    lines += [f"| {r['contact_z_n_per_m']:.3g} | {r['contact_y_n_per_m']:.3g} | {r['matched']} | {r['n_model']} | "
              f"{chance_cells(r)} |" for r in s.in_sample_contact_scan]
    return lines


def glance_markdown(s: LoopResult) -> list[str]:
    """Every hypothesis tested on the measured tables, one row each: the library's candidates by family (their
    best log posterior gain in any scan of any split, the chosen structure's loops), then the tests outside it."""
    best: dict[str, tuple[float, str, str]] = {}
    accepted: dict[str, list[str]] = {}
    for x in s.splits:
        for st in x.steps:
            for cand, gain in st["scans"].items():
                fam = cand.split("@")[0]
                if fam not in best or gain > best[fam][0]:
                    best[fam] = (gain, cand, x.split)
            if st["accepted"]:
                accepted.setdefault(st["candidate"].split("@")[0], []).append(
                    f"{st['candidate']} {st['value']:.3g} ({x.split})")
    lines = ["", "## At a glance: what was tested on the measured tables", "",
             f"A library step needs a log posterior gain of {s.evidence:g} on its fit set; the library's rows "
             "are the chosen structure's loops (the other structure: \"Both structures per split\").", "",
             "| hypothesis | test | result |", "|---|---|---|"]
    for fam, (gain, cand, split) in sorted(best.items(), key=lambda kv: -kv[1][0]):
        acc = "; ".join(accepted.get(fam, [])) or "never"
        lines.append(f"| `{fam}` (library) | best gain in any scan: {round(gain, 2) + 0.0:+.2f} (`{cand}`, {split}) "
                     f"| accepted: {acc} |")
    ns, oop = s.next_step, s.out_of_plane
    t4 = ns["table4_leave_one_out"]
    lines.append(f"| the hand's own modes (the second paper's bare-hand model) | unexplained Table 4 ranges within "
                 f"10 % of a mode | {t4['n_near']} of {len(t4['chance_each'])}, random {t4['chance_mean']:.1f}, "
                 f"p {format_p(t4['p_chance'])} |")
    if oop:
        o = oop["table4_leave_one_out"]
        ub, base = oop["upper_bound"][0]["table4_leave_one_out"], s.pooled_leave_one_out
        lines.append(f"| out-of-plane motion (`handarm.fem.plate`) | unexplained ranges near an x_h resonance; "
                     f"every x_h resonance added to the z_h channels | {o['n_near']} of {len(o['chance_each'])}, "
                     f"random {o['chance_mean']:.1f}, p {format_p(o['p_chance'])}; +{ub['matched'] - base['matched']}"
                     f" matches, random +{ub['chance_mean'] - base['chance_mean']:.1f} |")
    if s.posture:
        x = s.posture
        chosen = sorted({c["angle_deg"] for c in x["chosen"].values()})
        lines.append("| a bent extended arm (`handarm.analysis.fidelity.posture`) | elbow angle chosen on two "
                     f"locations, scored on the third | angles chosen: {', '.join(f'{a:g}' for a in chosen)} deg; "
                     f"{x['leave_one_out']['matched']} of {x['leave_one_out']['n_measured']} held out |")
    if s.in_excitation:
        e = s.in_excitation["table4_leave_one_out"]
        lines.append(f"| resonances at the excitation's edge (robustness, not a cause) | Table 4 without the "
                     f"ranges below {s.in_excitation['excitation_hz'][0]:g} Hz | {score_text(e)} |")
    return lines
