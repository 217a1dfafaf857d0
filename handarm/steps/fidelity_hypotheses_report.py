"""The hypotheses ``loop.md`` tests beside the closed loop's library (:mod:`handarm.steps.fidelity_loop`): the
arm's out-of-plane motion, its posture, the fingers around the handle and the fast modes' damping, each with its
score, precision and chance level."""

from __future__ import annotations

from handarm.analysis.fidelity.loop import EVIDENCE
from handarm.analysis.fidelity.result import LoopResult
from handarm.analysis.scoring import chance_cells, format_p


def score_text(d: dict) -> str:
    """A score in a sentence: matched of measured, model resonances, precision and the chance level."""
    return (f"**{d['matched']} of {d['n_measured']}**, {d['n_model']} model resonances, precision "
            f"{d['precision']:.2f}, chance {d['chance_mean']:.1f} +- {d['chance_std']:.1f}, "
            f"p {format_p(d['p_chance'])}")


def score_cells(d: dict) -> str:
    """A score as table cells: matched of measured, model resonances, precision, chance and p."""
    return f"{d['matched']} of {d['n_measured']} | {d['n_model']} | {chance_cells(d)}"


def loop_gain_text(t: dict, what: str, verdicts: tuple[str, str]) -> str:
    """How near the loop's scans came to accepting a library candidate (``t``: the step's best-scan entry of
    ``next_step``), in a sentence: ``what`` says which candidate, ``verdicts`` (accepted, not accepted) the
    conclusion; empty when no scan offered it."""
    if t.get("best_gain") is None:
        return ""
    return (f"In the loop ({what}) its best log posterior gain in any scan of any split is {t['best_gain']:+.2f} "
            f"({t['split']}), against the {EVIDENCE:g} a step needs: "
            f"{verdicts[0] if t['best_gain'] >= EVIDENCE else verdicts[1]} what the measurements ask for.")


def pointer_text(ns: dict, where: str) -> str:
    """A :func:`~handarm.analysis.diagnosis.next_step.next_step` result against the out-of-plane resonances."""
    n = ns["n_near"] + len(ns["without_counterpart"])
    verdict = "a pointer" if ns["p_chance"] < 0.05 else "no pointer"
    near = "; ".join(f"{m['frequency_hz']:.1f} Hz, {m['label']}" for m in ns["by_mode"])
    return (f"{ns['n_near']} of {n} lie within {100 * ns['tolerance']:.0f} % of an out-of-plane resonance "
            f"{where}, against {ns['chance_mean']:.1f} for values placed at random, p {ns['p_chance']:.2g}: "
            f"{verdict}" + (f" ({near})" if near else ""))


def out_of_plane_verdict(s: LoopResult) -> str:
    """What the out-of-plane upper bound says, in words (loop.md and REPORT.md); ``s``: ``loop.json``."""
    base, z = s.pooled_leave_one_out, s.out_of_plane["upper_bound"][0]["table4_leave_one_out"]
    oma = next(x.table5_measured for x in s.splits if x.fit == "table5_oma")
    z5 = s.out_of_plane["upper_bound"][0]["oma_table5"]
    gain, chance = z["matched"] - base["matched"], z["chance_mean"] - base["chance_mean"]
    text = (f"On the z_h channels the out-of-plane resonances add {z['n_model'] - base['n_model']} model "
            f"resonances and {gain} matches of Table 4 (leave-one-out pooled), where random values of that number "
            f"add {chance:.1f}; on Table 5 (the OMA fit) {z5['matched'] - oma['matched']} match, against "
            f"{z5['chance_mean'] - oma['chance_mean']:.1f}: ")
    if gain > chance:
        return text + ("they explain more than values placed at random: a coupling of the out-of-plane motion "
                       "into the measured channels is the loop's next candidate.")
    return text + ("they explain no more than chance. Neither the out-of-plane slab nor soft tissue on the bone is "
                   "what the measurements ask for; what is left lies outside a 2D slab and its bending (a 3D arm: "
                   "round bones in muscle, the forearm's two bones), untested here (the fingers are tested: "
                   "\"The fingers around the handle\").")


def out_of_plane_markdown(s: LoopResult) -> list[str]:
    """The out-of-plane section: the x_h resonances, the pointer test and the upper bound."""
    o = s.out_of_plane
    if not o:
        return []
    res = "; ".join(f"{loc} " + ", ".join(f"{r['frequency_hz']:.1f}" for r in rows) for loc, rows in
                    o["resonances"].items())
    lines = ["", "## Out-of-plane motion", "",
             "The 2D arm moves in the z_h-y_h plane only. The same slab bending along x_h and twisting, a "
             "Reissner-Mindlin plate on the plane-stress mesh with the same regions, moduli, densities and "
             "thicknesses (`handarm.fem.plate`: the grip holds the palm along x_h, the pelvis rests on the "
             "support's fore-aft spring), is the start arm's out-of-plane motion. Its resonances as the sensors "
             "would see them (peaks of the transmissibility along x_h with the handle moving the grip, "
             f"`handarm.analysis.fidelity.out_of_plane`; {o['seconds']:.0f} s), in Hz: {res}. Each is named below "
             "by the out-of-plane mode nearest it and that mode's segment with the most kinetic energy (with the start "
             "arm's soft trunk, most modes move the trunk most, the arm with it).", "",
             "- As a pointer, Table 4's ranges the leave-one-out loop leaves without a partner: "
             f"{pointer_text(o['table4_leave_one_out'], 'at their location')}.",
             "- Table 5's values even the fit on Table 5 leaves: "
             f"{pointer_text(o['table5_in_sample'], 'at any location')}.", "",
             "As an upper bound: every out-of-plane resonance added to the held-out model resonances at its "
             "location, as if the coupling made each one a peak of the measured channels (a coupling of any size "
             "adds at most these, up to small shifts where peaks of the two motions overlap):", "",
             "| out-of-plane resonances added to | Table 4, leave-one-out pooled | model res. | precision | chance | p "
             "| Table 5, OMA fit | model res. | precision | chance | p |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    rows = [("none (the loop's variants)", s.pooled_leave_one_out,
             next(x.table5_measured for x in s.splits if x.fit == "table5_oma"))]
    rows += [(" and ".join(f"the {a}_h channels" for a in b["axes"]), b["table4_leave_one_out"], b["oma_table5"])
             for b in o["upper_bound"]]
    lines += [f"| {name} | {score_cells(a)} | {score_cells(b)} |" for name, a, b in rows]
    lines += ["", out_of_plane_verdict(s)]
    return lines


def posture_markdown(s: LoopResult) -> list[str]:
    """The posture section: is the measured "extended" arm straight at the elbow?"""
    x = s.posture
    if not x:
        return []
    lines = ["", "## Posture: is the extended arm straight?", "",
             "The paper models and measures the extended arm at 180 deg and notes road-breaker operators at about "
             "155 deg; a subject pushing on the handle may hold the elbow anywhere between, and a bent elbow turns "
             "the arm's axial compliance into bending. Each angle is a new mesh, solved in full "
             "(`handarm.analysis.fidelity.posture`), with the leave-one-out variant's parameters and damping. "
             "In sample, on all of Table 4:", "",
             "| elbow angle (deg) | matched | model res. | precision | chance | p |",
             "|---:|---:|---:|---:|---:|---:|"]
    lines += [f"| {a} | {score_cells(d)} |" for a, d in x["in_sample"].items()]
    chosen = ", ".join(f"{loc} {c['angle_deg']:g} deg" for loc, c in x["chosen"].items())
    lines += ["", f"Out of sample, the angle chosen on two locations' ranges (ties: 180 deg) and scored on the third "
              f"({chosen}), pooled: {score_text(x['leave_one_out'])}; the straight arm's: "
              f"{score_text(s.pooled_leave_one_out)}."]
    straight = all(c["angle_deg"] == x["angles_deg"][0] for c in x["chosen"].values())
    gain = x["leave_one_out"]["matched"] - s.pooled_leave_one_out["matched"]
    lines += ["", "Every fold keeps the straight arm: the posture is not what the measurements ask for." if straight
              else f"The folds bend the arm, for {gain:+d} held-out matches against the straight arm's."]
    return lines


def fingers_markdown(s: LoopResult) -> list[str]:
    """The fingers section: the second paper's index and middle fingers between the handle and the palm, in
    sample on Table 4 for both structures, and how near the loop's scans came to accepting them."""
    scan = s.in_sample_fingers_scan
    if not scan:
        return []
    lines = ["", "## The fingers around the handle", "",
             "The 2D arm has no fingers; the second paper's lumped hand has two, the index and middle fingers, each "
             "a mass on the finger skin that the handle moves and on the palm (its Table 3; resonances at 280 and "
             "369 Hz with the handle and palm held, near Table 4's unexplained 264-298 and 341-370 Hz). Here they "
             "sit between the handle and the palm's distal edge, its metacarpo-phalangeal line (`handarm.fem."
             "finger`; a second path from the handle to the palm beside the palm's own contact), their springs "
             "scaled together. With the palm clamped along z_h they carry no force along the drive and hold the "
             "palm across it (y_h); with the contact they are the second paper's hand. In sample, on all of "
             "Table 4, each structure's start (reduced arm):", "",
             "| structure | fingers' springs (x the paper's) | matched | model res. | precision | chance | p |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    lines += [f"| {r['structure']} | {_or_none(r['factor'])} | {score_cells(r)} |" for r in scan]
    best = {}
    for r in scan:
        if r["structure"] not in best or r["matched"] > best[r["structure"]]["matched"]:
            best[r["structure"]] = r
    none = {r["structure"]: r for r in scan if r["factor"] is None}
    gains = ", ".join(f"{k} {best[k]['matched'] - none[k]['matched']:+d}" for k in best if k in none)
    lines += ["", f"The best factor's matches against no fingers', per structure, in sample: {gains}."]
    gain = loop_gain_text(s.next_step.get("fingers") or {}, "`fingers`, a candidate of the library, offered in "
                          "every split to both structures", ("the fingers are", "the fingers are not"))
    return lines + ([gain] if gain else [])


def _or_none(v: float | None) -> str:
    return "none" if v is None else f"{v:.3g}"


def damping_cap_markdown(s: LoopResult) -> list[str]:
    """The fast modes' damping section: the cap above 250 Hz in sample on Table 4 and Table 5, and how near the
    loop's scans came to accepting it."""
    scan = s.in_sample_damping_cap_scan
    if not scan:
        return []
    lines = ["", "## The fast modes' damping", "",
             "Rayleigh's stiffness term beta w / 2 grows above its upper pair (250 Hz, 0.08): 0.11 at 350 Hz and "
             "0.14 at 450 Hz, where Table 4 lists ranges the model leaves without a partner and the model shows "
             "almost no peak. Capped there (`handarm.fem.system.FlooredRayleigh`), do its modes show "
             f"as peaks where the measurement has them? In sample, the {scan[0]['structure']} start with the "
             f"leave-one-out variants' damping floor ({_or_none(scan[0]['floor_zeta'])}):", "",
             "| cap above 250 Hz | Table 4: matched | model res. | precision | chance | p | Table 5: matched | "
             "model res. | precision | chance | p |", "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    lines += [f"| {_or_none(r['cap_zeta'])} | {score_cells(r)} | {score_cells(r['table5'])} |" for r in scan]
    t = s.next_step.get("damping_cap") or {}
    gain = loop_gain_text(t, f"`{t.get('candidate')}`, a candidate of the library", ("the cap is", "the cap is not"))
    return lines + (["", gain] if gain else [])
