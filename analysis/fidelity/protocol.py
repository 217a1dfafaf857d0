"""The closed loop's protocol on the measured tables, scored out of sample: :func:`run_loop`.

For each split of :data:`handarm.analysis.fidelity.loop.SPLITS` (fit on Table 5's OMA column and score on Table 4
and on Table 5's measured column; leave one sensor location out of Table 4, pooled on Table 4 and on the Table 5
values of each held-out location) the loop starts from each of the settings' structures
(:class:`~handarm.analysis.fidelity.result.LoopSettings`: the supported shoulder-motion model with the palm clamped
in the handle, or on the compliant contact) and steps while the evidence rule accepts; another structure replaces
the first only when its fit-set log posterior is higher by the evidence rule's margin. Every split's chosen model
is a variant (:mod:`handarm.fem.variant`) confirmed by a full FE solve (its resonances rebuilt from a new basis).
Also run, and labelled as what they are: the support stiffness, the contact springs, the fingers and the damping
cap scanned **on Table 4 itself** (in-sample upper bounds, never a claim), and the hypotheses of
:mod:`~handarm.analysis.fidelity.hypotheses` on what the loop leaves.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from tqdm import tqdm

from handarm.analysis.fidelity import candidates as lc
from handarm.analysis.fidelity import hypotheses as hy
from handarm.analysis.fidelity import loop as fl
from handarm.analysis.fidelity.pooling import held_out, in_excitation, pooled_leave_one_out, table5_ceiling, unexplained
from handarm.analysis.fidelity.result import LoopResult, LoopSettings, SplitResult
from handarm.analysis.fidelity.tables import (
    F_BASIS_HZ,
    mode_character,
    variant_resonances,
)
from handarm.analysis.resonances import agreement
from handarm.fem.finger import fingers_factor, scaled_fingers
from handarm.fem.harmonic import damping_floor_and_cap, default_damping
from handarm.fem.modal import describe_modes, modal_analysis
from handarm.fem.model import ArmModel
from handarm.fem.reduced import Modification, ReducedArm
from handarm.fem.reduced_basis import BasisData
from handarm.fem.support import SUPPORT_REGIONS
from handarm.fem.variant import Variant, reloaded
from handarm.geometry.anatomy import Anatomy
from handarm.geometry.anthropometry import resolve_subject
from handarm.geometry.layout import build_layout


def variant_file(split: str) -> str:
    """Where a split's variant is written, relative to the loop's output folder."""
    return f"variants/{split}.toml"


#: Modes computed for :func:`characters`: the paper's three characteristic modes and the supported body's two
#: modes on its support below them.
N_CHARACTER_MODES = 6


def characters(structure: dict, params) -> list[dict]:
    """The first paper's three characteristic modes of a structure's model in both conditions
    (:func:`mode_character`), full FE, free palm as in the modal step (sensor masses, mounts and the damping
    floor left out: modes of the arm; a wobbling share's sprung mass is left out too, so its segment is lighter
    by it here). Kept per parameter set: the start and the leave-one-out variants differ only in their damping."""
    key = params.to_toml().split("\n", 1)[1]  # the name aside
    cache = structure.setdefault("characters", {})
    if key not in cache:
        model, out = structure["model"], []
        for cond in ("shoulder_motion", "fixed_shoulder"):
            modes = modal_analysis(model.system(params, cond), N_CHARACTER_MODES)
            out.append(mode_character(modes.frequencies_hz, describe_modes(model, params, cond, modes), cond))
        cache[key] = out
    return cache[key]


def _variant(arm: ReducedArm, mod: Modification, name: str, grip: str, fitted_to: str, note: str,
             trunk_bands: bool) -> Variant:
    floor, cap = damping_floor_and_cap(mod.damping)
    return Variant(name, arm.scaled_parameters(mod.E_factor, name, mod.rho_factor), "shoulder_motion", grip, True,
                   fitted_to, note, sensor_masses=dict(mod.masses), sensor_mounts=dict(mod.mounts),
                   damping_floor_zeta=floor, damping_cap_zeta=cap, trunk_bands=trunk_bands,
                   segment_mounts=mod.segment_mounts,
                   fingers_factor=fingers_factor(mod.fingers))


def _by_group(rows: list[dict]) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {}
    for r in rows:
        out.setdefault(f"{r['location']}.{r['axis']}", []).append(r["frequency_hz"])
    return out


def _structure(name: str, grip: str, p, settings: LoopSettings) -> dict:
    """A starting structure's model, solved basis and reduced arm, and its start's resonances."""
    layout = build_layout(resolve_subject(settings.subject), anatomy=Anatomy(trunk_bands=settings.trunk_bands))
    model = ArmModel.of_layout(layout, mesh_size=settings.mesh_size, support=True, contact=grip == "contact")
    data = BasisData(model, p, "shoulder_motion", f_basis=F_BASIS_HZ, grip=grip)
    regions = lc.varied_regions(model.region_names, model.weights(p)[0])
    arm = ReducedArm(data, default_damping(), regions=regions, segments=lc.WOBBLE_SEGMENTS, fingers=True)
    return {"name": name, "grip": grip, "model": model, "arm": arm, "base": fl.model_rows(arm, Modification()),
            "cache": {}}


def _split(st: list[dict], name: str, fit: str, target: str, settings: LoopSettings) -> SplitResult:
    """Every structure's loop on one split; the fit set's log posterior chooses (module docstring)."""
    runs = []
    for s in st:
        loop = fl.closed_loop(s["arm"], fit, cache=s["cache"], rebase=settings.rebase)
        start = fl.fit_score(s["base"], fit)
        runs.append({"structure": s, "loop": loop, "steps": loop.steps, "start": start,
                     "log_posterior": fl.log_posterior(loop.steps, start)})
    # another structure replaces the first (the reference) only by the evidence rule's margin
    best = max(runs[1:], key=lambda r: r["log_posterior"], default=runs[0])
    if best["log_posterior"] < runs[0]["log_posterior"] + fl.EVIDENCE:
        best = runs[0]
    rebased = settings.rebase_chosen and not settings.rebase and bool(best["loop"].mod.E_factor)
    if rebased:  # the chosen structure only: the first-order loop's steps cached, the rebased arm's scans not
        loop = fl.closed_loop(best["structure"]["arm"], fit, cache=best["structure"]["cache"], rebase=True)
        best |= {"loop": loop, "steps": loop.steps, "log_posterior": fl.log_posterior(loop.steps, best["start"])}
    s, mod = best["structure"], best["loop"].mod
    note = "; ".join(f"{x.candidate} {x.value:.3g}" for x in best["steps"] if x.accepted) or "no step accepted"
    v = _variant(s["arm"], mod, f"loop_{name}", s["grip"], fit, f"{s['name']}: {note}", settings.trunk_bands)
    full = _by_group(variant_resonances(s["model"], v))
    reduced = best["loop"].rows()
    confirmation = agreement(full, reduced) | {"fit_reduced": fl.fit_score(reduced, fit),
                                               "fit_full": fl.fit_score(full, fit)}
    return SplitResult(**{"split": name, "fit": fit, "score_on": target, "structure": s["name"], "rebased": rebased,
            "steps": [dataclasses.asdict(x) for x in best["steps"]],
            "held_out_before": held_out(s["base"], target).as_dict(),
            "held_out_after": held_out(full, target).as_dict(), "held_out_rows": full,
            # Table 5's measured values are Table 4 means: out of sample only for a fit on neither (the OMA column)
            "table5_measured": held_out(full, "table5_measured").as_dict() if fit == "table5_oma" else None,
            "unexplained": unexplained(full, target), "modes": characters(s, v.params), "confirmation": confirmation,
            "fit_before": best["start"], "variant": variant_file(name),
            "structures": [{"structure": r["structure"]["name"], "fit_start": r["start"],
                            "log_posterior": round(r["log_posterior"], 2),
                            "accepted": [f"{x.candidate} {x.value:.3g}" for x in r["steps"] if x.accepted],
                            "held_out_reduced": held_out(r["loop"].rows(), target).as_dict()} for r in runs]},
                       variant_model=reloaded(v))


#: The library's effects beyond the first paper's model whose best gain the report gives: name -> candidate prefix.
LIBRARY_EFFECTS = {"tissue": "tissue@", "wobble": "wobble@", "fingers": "fingers",
                   "damping_cap": "high_frequency_damping"}


def run_loop(params, settings: LoopSettings | None = None, *, progress: bool = True) -> LoopResult:
    """Every split from every structure, their pooling, the in-sample scans and the hypotheses' runs.

    Parameters
    ----------
    params
        The start's parameter set (:class:`~handarm.fem.materials.Parameters`).
    settings
        The protocol's switches (:class:`~handarm.analysis.fidelity.result.LoopSettings`; defaults if None).
    progress
        Show a progress bar over the splits.
    """
    t0 = time.perf_counter()
    settings = settings or LoopSettings()
    st = [_structure(n, g, params, settings) for n, g in settings.structures]
    bar = tqdm(fl.SPLITS, desc="closed loop", unit="split", disable=not progress)
    splits = [_split(st, name, fit, target, settings) for name, fit, target in bar]
    clamped, contact = st[0], next((s for s in st if s["grip"] == "contact"), None)
    run = fl.closed_loop(clamped["arm"], "table5_measured", cache=clamped["cache"], rebase=settings.rebase)
    steps, rows = run.steps, run.rows()  # in sample
    table5_in_sample = {"accepted": [f"{x.candidate} {x.value:.3g}" for x in steps if x.accepted],
                        "table5_measured": held_out(rows, "table5_measured").as_dict(),
                        "table4": held_out(rows, "table4").as_dict(),
                        "unexplained": unexplained(rows, "table5_measured")["all channels"]}
    pooled = pooled_leave_one_out(splits)
    runs = [(x.split, x.steps) for x in splits] + [("in-sample table5_measured", [dataclasses.asdict(x)
                                                                                  for x in steps])]
    return LoopResult(
        parameters=params.name, mesh_size=settings.mesh_size, subject=settings.subject, evidence=fl.EVIDENCE,
        trunk_bands=settings.trunk_bands, table5_ceiling=table5_ceiling(), in_excitation=in_excitation(splits),
        posture=hy.posture(splits, settings.subject, settings.mesh_size), splits=splits,
        pooled_leave_one_out=pooled, next_step=hy.next_steps(pooled, table5_in_sample) | {
            k: hy.best_scan(runs, prefix) for k, prefix in LIBRARY_EFFECTS.items()},
        identifiability={x["name"]: fl.identifiability(x["arm"]) for x in st},
        out_of_plane=hy.out_of_plane(clamped, params, splits, pooled, table5_in_sample),
        in_sample_support_scan=support_scan(clamped, params),
        in_sample_contact_scan=contact_scan(contact, params) if contact else [],
        in_sample_fingers_scan=[{"structure": x["name"], "factor": fac, **held_out(fl.model_rows(
            x["arm"], Modification(fingers=scaled_fingers(fac))), "table4").as_dict()}
            for x in st for fac in settings.finger_scan],
        in_sample_damping_cap_scan=hy.cap_scan(clamped, splits, settings.cap_scan),
        in_sample_table5=table5_in_sample, start_modes=characters(clamped, params),
        seconds=time.perf_counter() - t0, start_rows=clamped["base"])


def support_scan(structure: dict, params) -> list[dict]:
    """The pelvis support's stiffness scanned on all of Table 4 (in sample: an upper bound, never a claim)."""
    k0 = params.materials["support"].E
    return [{"support_n_per_m": float(k), **held_out(fl.model_rows(structure["arm"], Modification(
        E_factor={r: k / k0 for r in SUPPORT_REGIONS})), "table4").as_dict()} for k in np.geomspace(1e3, 2e5, 9)]


def contact_scan(structure: dict, params) -> list[dict]:
    """The hand-handle contact's springs scanned on all of Table 4 (in sample)."""
    kz0, ky0 = params.materials["contact_z"].E, params.materials["contact_y"].E
    return [{"contact_z_n_per_m": float(kz), "contact_y_n_per_m": float(ky), **held_out(fl.model_rows(
        structure["arm"], Modification(E_factor={"handle_contact_z": kz / kz0, "handle_contact_y": ky / ky0})),
        "table4").as_dict()} for kz in np.geomspace(4.4e3, 5e5, 5) for ky in np.geomspace(4.9e2, 5e4, 3)]
