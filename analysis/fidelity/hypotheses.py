"""The hypotheses tested on what the closed loop leaves, and the in-sample orientation around it: the posture
(elbow angles), the out-of-plane (x_h) motion as an upper bound, the fast modes' damping cap, how near the evidence
came to asking for each library effect, and what the unexplained resonances ask for next.

Each is labelled as what it is in the report: a hypothesis scored out of sample where its protocol allows
(the posture: chosen on two locations, scored on the third), an upper bound, or an in-sample scan (never a claim).
"""

from __future__ import annotations

import dataclasses
import time

from handarm.analysis.diagnosis.next_step import REFERENCE_NAME, next_step, next_step_by_group, reference_modes
from handarm.analysis.fidelity import loop as fl
from handarm.analysis.fidelity import out_of_plane as oop
from handarm.analysis.fidelity.pooling import held_out, oma_rows, pooled_leave_one_out
from handarm.analysis.fidelity.posture import ANGLES_DEG, leave_one_location_out, posture_rows
from handarm.analysis.fidelity.result import CAP_SCAN, SplitResult
from handarm.fem.harmonic import damping_floor_and_cap, default_damping, floored_damping
from handarm.fem.plate import PlateArm
from handarm.fem.reduced import Modification
from handarm.geometry.anthropometry import resolve_subject


def posture(splits: list[SplitResult], subject: str, mesh_size: float) -> dict:
    """The posture hypothesis (:mod:`handarm.analysis.fidelity.posture`) on each leave-one-out variant: every elbow
    angle in sample on Table 4 (the first such variant's), and the angle chosen on two locations scored on the third."""
    cache: dict[str, dict] = {}
    scans = {}
    for x in splits:
        if x.split.startswith("loo_"):
            v = x.variant_model
            if v.key not in cache:
                cache[v.key] = posture_rows(v, resolve_subject(subject), mesh_size)
            scans[x.score_on.split(":")[1]] = cache[v.key]
    loo = leave_one_location_out(scans)
    first = next(iter(scans.values()))
    return {"angles_deg": list(ANGLES_DEG), "in_sample": {f"{a:g}": held_out(r, "table4").as_dict()
                                                          for a, r in first.items()},
            "chosen": loo["chosen"], "leave_one_out": held_out(loo["rows"], "table4").as_dict()}


#: The library's effects beyond the first paper's model whose best gain the report gives: name -> candidate prefix.
LIBRARY_EFFECTS = {"tissue": "tissue@", "wobble": "wobble@", "fingers": "fingers",
                   "damping_cap": "high_frequency_damping"}


def cap_scan(structure: dict, splits: list[SplitResult], caps=CAP_SCAN) -> list[dict]:
    """The fast modes' damping cap in sample: ``structure``'s start with the first leave-one-out variant's damping
    floor and each cap of ``caps`` (:data:`~handarm.analysis.fidelity.result.CAP_SCAN`), scored on all of Table 4
    and on Table 5's measured column."""
    first = next(x for x in splits if x.split == fl.SPLITS[1][0])
    floor = damping_floor_and_cap(first.variant_model.damping())[0]
    rows = {z: fl.model_rows(structure["arm"], Modification(damping=floored_damping(floor, z))) for z in caps}
    return [{"structure": structure["name"], "floor_zeta": floor, "cap_zeta": z, **held_out(r, "table4").as_dict(),
             "table5": held_out(r, "table5_measured").as_dict()} for z, r in rows.items()]


def best_scan(runs: list[tuple[str, list[dict]]], prefix: str) -> dict:
    """The highest log posterior gain that candidates named ``prefix...`` reached in any step's scan of any run
    (``(name, steps)`` pairs, a step as :class:`~handarm.analysis.fidelity.loop.Step`'s dict): how near the
    evidence came to asking for that effect."""
    gains = [(g, name, split) for split, steps in runs for st in steps for name, g in st["scans"].items()
             if name.startswith(prefix)]
    g, name, split = max(gains, default=(None, None, None), key=lambda t: t[0])
    return {"prefix": prefix, "best_gain": g, "candidate": name, "split": split}


def _unexplained_ranges(pooled: dict) -> dict[str, list[tuple[float, float]]]:
    """The pooled leave-one-out splits' unexplained Table 4 ranges (``"low-high"`` per channel) as numbers."""
    return {g: [tuple(float(x) for x in r.split("-")) for r in v] for g, v in pooled["unexplained"].items()}


def next_steps(pooled: dict, table5_in_sample: dict) -> dict:
    """What the unexplained resonances ask for next (:func:`~handarm.analysis.diagnosis.next_step.next_step`):
    Table 4's ranges the cross-validated loop leaves without a partner, and Table 5's values that even a fit on
    Table 5 leaves, each set against the second paper's bare-hand modes."""
    ref = reference_modes()
    ranges = [r for rows in _unexplained_ranges(pooled).values() for r in rows]
    return {"reference": REFERENCE_NAME, "reference_modes": ref,
            "table4_leave_one_out": next_step(ranges, ref), "table5_in_sample": next_step(
                table5_in_sample["unexplained"], ref)}


def out_of_plane(structure: dict, p, splits: list[SplitResult], pooled: dict, table5_in_sample: dict) -> dict:
    """The out-of-plane hypothesis (:mod:`handarm.analysis.fidelity.out_of_plane`) on the start arm of ``structure``
    (its parameters and Rayleigh damping; the variants' damping floor and wrist band are left out): its x_h resonances
    per location, as a pointer to the resonances the loop leaves (Table 4's, pooled over the leave-one-out folds,
    per location; Table 5's that even the fit on Table 5 leaves, against every location's), and the upper bound
    of every out-of-plane resonance added to the splits' held-out model resonances."""
    t0 = time.perf_counter()
    res = oop.out_of_plane_resonances(PlateArm(structure["model"]), p, "shoulder_motion", default_damping())
    ranges = _unexplained_ranges(pooled)
    bounds = []
    for axes in (("z",), ("z", "y")):
        added = [dataclasses.replace(x, held_out_rows=oop.with_out_of_plane(x.held_out_rows, res, axes))
                 for x in splits]
        pl = pooled_leave_one_out(added)
        rows = oma_rows(added)
        bounds.append({"axes": list(axes), "table4_leave_one_out": {k: v for k, v in pl.items() if k not in (
            "unexplained", "table5_measured")}, "table5_by_location": pl["table5_measured"],
            "oma_table4": held_out(rows, "table4").as_dict(), "oma_table5": held_out(rows, "table5_measured")
            .as_dict()})
    return {"resonances": res, "table4_leave_one_out": next_step_by_group(oop.by_location(ranges), res),
            "table5_in_sample": next_step(table5_in_sample["unexplained"], [r for v in res.values() for r in v]),
            "upper_bound": bounds, "seconds": time.perf_counter() - t0}
