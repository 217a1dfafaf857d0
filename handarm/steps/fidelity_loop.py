"""Step ``handarm fidelity-loop``: the closed loop on the measured resonance tables, scored out of sample.

For each split of :data:`handarm.analysis.fidelity_loop.SPLITS` (fit on Table 5's measured column and score on
Table 4; leave one sensor location out of Table 4) the loop starts from the supported shoulder-motion model with
the palm free along y_h (the best structure of ``results/fidelity``) and steps while the evidence rule accepts.
Every split's final model is written as a variant file (``variants/<split>.toml``, :mod:`handarm.fem.variant`)
and confirmed by a full FE solve of that variant (its resonances rebuilt from a new basis). Also reported, and
labelled as what it is: the support stiffness scanned **on Table 4 itself** (an in-sample upper bound, never a
claim). Writes ``loop.json`` and ``loop.md`` in ``out_dir``.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from handarm.analysis import fidelity_loop as fl
from handarm.analysis.fidelity import F_BASIS_HZ, model_resonances, table4_ranges
from handarm.analysis.scoring import Score, chance_cells, score
from handarm.fem.harmonic import default_damping
from handarm.fem.materials import resolve_parameters
from handarm.fem.model import ArmModel
from handarm.fem.reduced import BasisData, Modification, ReducedArm
from handarm.fem.variant import Variant
from handarm.geometry.anthropometry import resolve_subject
from handarm.geometry.arm import STUDY_MESH_SIZE
from handarm.io import write_json, write_text


def _held_out(rows: dict[str, list[float]], target: str) -> Score:
    ranges = table4_ranges() if target == "table4" else fl.table4_subset([target.split(":")[1]])
    return score({g: rows.get(g, []) for g in ranges}, ranges)


def _variant(arm: ReducedArm, params, mod: Modification, name: str, fitted_to: str, note: str) -> Variant:
    overrides = dict(params.overrides)
    for reg, fac in mod.E_factor.items():
        i = arm.regions.index(reg)
        overrides[reg] = dataclasses.replace(arm.data.model.material(params, reg), E=float(arm.E0[i] * fac))
    p = dataclasses.replace(params, overrides=overrides, name=name)
    return Variant(name, p, "shoulder_motion", "free_y", True, fitted_to, note)


def fidelity_loop_step(out_dir: str | Path = "results/fidelity", *, params=None, subject: str = "mean",
                       mesh_size: float = STUDY_MESH_SIZE, progress: bool = True) -> dict:
    """Run every split, write the variants, ``loop.json`` and ``loop.md``; returns the summary."""
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    p = resolve_parameters(params)
    model = ArmModel.of_subject(resolve_subject(subject), mesh_size=mesh_size, support=True)
    data = BasisData(model, p, "shoulder_motion", f_basis=F_BASIS_HZ, grip="free_y")
    regions = tuple(c.region for c in fl.candidates(model.region_names, model.weights(p)[0]))
    arm = ReducedArm(data, default_damping(), regions=regions)
    base_rows = fl.model_rows(arm, Modification())
    splits = []
    bar = tqdm(fl.SPLITS, desc="closed loop", unit="split", disable=not progress)
    for name, fit, target in bar:
        mod, steps = fl.closed_loop(arm, fit)
        v = _variant(arm, p, mod, f"loop_{name}", fit, "; ".join(f"{s.candidate} x{s.factor:.3g}" for s in steps
                                                                    if s.accepted) or "no step accepted")
        write_text(out_dir / "variants" / f"{name}.toml", v.to_toml())
        full = model_resonances(model, v.params, "shoulder_motion", grip="free_y")  # the full-FE confirmation
        by_group: dict[str, list[float]] = {}
        for r in full:
            by_group.setdefault(f"{r['location']}.{r['axis']}", []).append(r["frequency_hz"])
        splits.append({"split": name, "fit": fit, "score_on": target,
                       "steps": [dataclasses.asdict(s) for s in steps],
                       "held_out_before": _held_out(base_rows, target).as_dict(),
                       "held_out_after": _held_out(by_group, target).as_dict(),
                       "fit_before": fl.fit_score(base_rows, fit), "variant": f"variants/{name}.toml"})
    scan = []
    k0 = p.materials["support"].E
    for k in np.geomspace(1e3, 2e5, 9):  # in-sample: on Table 4 itself
        rows = fl.model_rows(arm, Modification(E_factor={"pelvis_support": k / k0}))
        scan.append({"support_n_per_m": float(k), **_held_out(rows, "table4").as_dict()})
    summary = {"parameters": p.name, "mesh_size": mesh_size, "subject": subject, "evidence": fl.EVIDENCE,
               "splits": splits, "in_sample_support_scan": scan, "seconds": time.perf_counter() - t0}
    write_json(out_dir / "loop.json", summary)
    write_text(out_dir / "loop.md", _markdown(summary))
    return summary


def _markdown(s: dict) -> str:
    lines = ["# The closed loop on the measured tables", "",
             f"Start: the mean subject's shoulder-motion arm on its compliant support (1e4 N/m), palm free along "
             f"y_h, parameter set `{s['parameters']}`, {1000 * s['mesh_size']:.0f} mm mesh, reduced arm. Candidates: "
             "the support, each joint band, each segment's muscle, the trunk, each over its documented range with "
             "a log-normal prior (`handarm.analysis.fidelity_loop`). A step is accepted when its log posterior "
             f"gain on the fit set is >= {s['evidence']:g}. The held-out score is never used by the loop; it is "
             "measured on the final variant by a full FE solve.", "",
             "| split | fit on | scored on | steps (accepted) | held out before | held out after: matched | model "
             "res. | precision | chance | p |", "|---|---|---|---|---|---:|---:|---:|---:|---:|"]
    for x in s["splits"]:
        acc = "; ".join(f"{st['candidate']} x{st['factor']:.3g} (+{st['gain']:.1f})" for st in x["steps"]
                        if st["accepted"]) or "none (best: " + ", ".join(
            f"{st['candidate']} +{st['gain']:.1f}" for st in x["steps"][-1:]) + ")"
        b, a = x["held_out_before"], x["held_out_after"]
        lines.append(f"| {x['split']} | {x['fit']} | {x['score_on']} | {acc} | {b['matched']} of {b['n_measured']} "
                     f"| {a['matched']} of {a['n_measured']} | {a['n_model']} | {chance_cells(a)} |")
    lines += ["", "## In-sample, for orientation only: the support stiffness scanned on Table 4 itself", "",
              "This is what Table 4 would pick if it were fitted; the loop above never sees it.", "",
              "| support (N/m) | matched of 54 | model res. | precision | chance | p |",
              "|---:|---:|---:|---:|---:|---:|"]
    lines += [f"| {r['support_n_per_m']:.3g} | {r['matched']} | {r['n_model']} | {chance_cells(r)} |"
              for r in s["in_sample_support_scan"]]
    lines += ["", f"{s['seconds']:.0f} s on this machine."]
    return "\n".join(lines) + "\n"
