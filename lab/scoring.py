"""Scoring the diagnosis study against its ground truth: what a right diagnosis names for a case's effects, one
scored row per case, and the tallies per family and per kind. Only this module (and the study that calls it
after a diagnosis) opens a case's ``truth.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from handarm.analysis.diagnosis.verdict import GRADES
from handarm.lab.effects import Effect

#: A library effect is visible in a case's data when the base model's error in excess of noise is at least
#: this many noise sds (below it, "no effect" is what the data allow).
VISIBLE_EXCESS = 1.0
#: Kinds whose physics differs from the form of the library candidate a right diagnosis names: the lab's
#: excitation path is two masses in a chain on rubber, the sleeve loading the adaptor (the candidates: viscous
#: oscillators in series); a watch or cuff spreads its mass over a band of the
#: limb (the candidate is a point on the axis); a mass on a finger wobbles on soft tissue (a mass-spring
#: resonating at 550-800 Hz, just above the 500 Hz band, so it acts in band as a frequency-dependent mass; the
#: candidate is rigid; in-band tissue resonances are the outside-library ``absorber``). After the first case of
#: each kind, a study draws these for half its cases.
FORM_MISMATCH = ("upstream2", "watch", "wobble")


#: Lab kinds a right diagnosis names as a candidate family at the effect's location, and kinds it names without one.
AT_LOCATION = {"misaligned": "orientation", "position": "position", "skin_mass": "skin_mass", "mount": "strap",
               "segment_mass": "segment_mass", "point_mass": "point_mass", "strap": "strap"}
UNLOCATED = {"upstream": "upstream", "damping": "tissue_damping", "glove": "glove_layer"}


def expected_label(family: str, effects: list[Effect], analysis_condition: str = "shoulder_motion",
                   kind: str = "") -> str:
    """What a correct diagnosis names: ``none``, a library label (several joined by ``+``), or ``outside`` (not
    in the library). A ``wobble`` case's absorber is a mass on soft tissue: a right diagnosis names the mass."""
    if kind == "wobble":
        return f"point_mass@{effects[0].location}"
    if family == "fe" and analysis_condition == "fixed_shoulder":
        return "shoulder_mobility"  # the lab's shoulder moves; the analysis model's does not
    if not effects:
        return "none"
    if len(effects) > 1:
        labels = [expected_label(family, [e], analysis_condition) for e in effects]
        return "outside" if "outside" in labels else "+".join(sorted(labels))
    e = effects[0]
    if e.kind in AT_LOCATION:
        return f"{AT_LOCATION[e.kind]}@{e.location}"
    if e.kind in UNLOCATED:
        return UNLOCATED[e.kind]
    if e.kind == "region":
        if family == "glove":
            return f"joint_stiffness@{e.region}"
        return (f"joint_stiffness@{e.region}" if e.region.endswith("_joint") else f"stiffening@{e.region}")
    return "outside"


def score_case(case_dir: str | Path, result: dict) -> dict:
    """Compare a finished diagnosis (``report.json`` content) with the case's ground truth (read here only)."""
    truth = json.loads((Path(case_dir) / "truth.json").read_text())
    effects = [Effect(**e) for e in truth["effects"]]
    condition = truth.get("analysis_condition", "shoulder_motion")
    kind = truth.get("kind", "")
    expected = expected_label(truth["family"], effects, condition, kind)
    claimed = [c["effect"] for c in result["claimed"]]
    if expected == "none":
        correct = not claimed and result["explained"]
    elif expected == "outside":
        correct = not claimed
    else:
        correct = sorted(claimed) == expected.split("+") if "+" in expected else claimed[:1] == [expected]
    # where a segment mass was named, how far its fitted position is from the lab's (fraction of the segment)
    pos = [c.get("position") for c in result["claimed"] if c["effect"] == expected and "position" in c]
    position_error = abs(pos[0] - effects[0].position) if pos and effects and effects[0].kind == "segment_mass" \
        else None
    # where a turned sensor was named, how far its fitted angle is from the lab's (degrees)
    ang = [c.get("angle_deg") for c in result["claimed"] if c["effect"] == expected and "angle_deg" in c]
    angle_error = abs(ang[0] - effects[0].value) if ang and effects and effects[0].kind == "misaligned" else None
    # where a moved sensor was named, how far its fitted place is from the lab's (cm)
    sh = [c.get("shift_m") for c in result["claimed"] if c["effect"] == expected and "shift_m" in c]
    shift_error = 100 * abs(sh[0] - effects[0].value) if sh and effects and effects[0].kind == "position" else None
    # where a mass on the skin was named: the larger of its along and across errors (fractions)
    sk = [(c["along"], c["across"]) for c in result["claimed"] if c["effect"] == expected and "across" in c]
    skin_error = max(abs(sk[0][0] - effects[0].position), abs(sk[0][1] - effects[0].across)) \
        if sk and effects and effects[0].kind == "skin_mass" else None
    before, after = result["excess_before"], result["excess_after"]
    detail = truth["effects"] or ([{"lab": "shoulder free", "analysis model": "shoulder fixed"}]
                                  if condition == "fixed_shoulder" else [])
    # a library effect that leaves the base model's error below the noise (in excess-of-noise units) cannot be
    # seen in these data: "no effect" is then the right answer, and the case is counted apart
    visible = expected in ("none", "outside") or before >= VISIBLE_EXCESS
    truth_kind = expected if expected in ("none", "outside") else expected.split("@")[0].split("+")[0] \
        if "+" not in expected else "several"
    return {"case": Path(case_dir).name, "family": truth["family"], "kind": kind, "truth": expected,
            "truth_kind": truth_kind,
            "form_mismatch": kind in FORM_MISMATCH, "visible": bool(visible), "truth_detail": detail,
            "claimed": claimed,
            "verdict": result.get("grade", "explained" if result["explained"] else "unexplained"),
            "verdict_text": result["verdict"], "right": bool(correct) and expected not in ("none", "outside"),
            "false_claim": bool(claimed) and expected in ("none", "outside"), "correct": bool(correct),
            "error_before": before, "error_after": after,
            "error_before_raw": result["error_before"]["all"], "error_after_raw": result["error_after"]["all"],
            "error_reduction": float(1 - after / before) if before > 0 else 0.0, "seconds": result["seconds"],
            "position_error": position_error, "angle_error_deg": angle_error, "shift_error_cm": shift_error,
            "skin_error": skin_error,
            "localised_at": (result.get("localisation") or {}).get("where")}


def tally(rows: list[dict]) -> dict:
    """Per family and over all: how many library effects were found, false claims, misattributions."""
    out = {}
    for fam in sorted({r["family"] for r in rows}) + ["all"]:
        rs = [r for r in rows if fam in ("all", r["family"])]
        eff = [r for r in rs if r["truth"] not in ("none", "outside") and r.get("visible", True)]
        out[fam] = {"cases": len(rs), "with_library_effect": len(eff),
                    "right_effect_and_location": sum(r["correct"] for r in eff),
                    "fraction_right": sum(r["correct"] for r in eff) / max(len(eff), 1),
                    "error_halved": sum(r["error_reduction"] >= 0.5 for r in eff if r["correct"]),
                    "no_effect_cases": sum(r["truth"] == "none" for r in rs),
                    "no_effect_false_claims": sum(bool(r["claimed"]) for r in rs if r["truth"] == "none"),
                    "outside_cases": sum(r["truth"] == "outside" for r in rs),
                    "outside_misattributed": sum(bool(r["claimed"]) for r in rs if r["truth"] == "outside"),
                    "below_noise_cases": sum(not r.get("visible", True) for r in rs),
                    "below_noise_claims": sum(bool(r["claimed"]) for r in rs if not r.get("visible", True)),
                    "form_mismatch_cases": sum(r["form_mismatch"] for r in eff),
                    "form_mismatch_right": sum(r["correct"] for r in eff if r["form_mismatch"]),
                    "verdicts": {g: sum(r["verdict"] == g for r in rs) for g in GRADES},
                    "median_seconds": float(np.median([r["seconds"] for r in rs])) if rs else 0.0,
                    "max_seconds": float(max(r["seconds"] for r in rs)) if rs else 0.0,
                    "by_kind": by_kind(rs)}
    return out


def by_kind(rows: list[dict]) -> dict:
    """Per study kind: cases, right (named effect and location true; of them mostly explained), unexplained (nothing
    claimed where a visible library effect was), wrong (a claim that is not the truth)."""
    out = {}
    for kind in dict.fromkeys(r.get("kind", "") for r in rows):
        rs = [r for r in rows if r.get("kind", "") == kind]
        out[kind] = {"cases": len(rs), "form_mismatch": any(r["form_mismatch"] for r in rs),
                     "right": sum(r["correct"] for r in rs),
                     "mostly_right": sum(r["correct"] and r["verdict"] == "mostly_explained" for r in rs),
                     "unexplained": sum(not r["claimed"] and not r["correct"] for r in rs),
                     "wrong": sum(bool(r["claimed"]) and not r["correct"] for r in rs)}
    return out
