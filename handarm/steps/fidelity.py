"""Pipeline step ``handarm fidelity``: every model variant and the paper's FE columns scored against the measured
resonances (Table 4 per location and axis, Table 5's measured and OMA columns), with precision and chance level.

Writes ``results/transmissibility/model/<variant>/resonances.csv`` (the model's resonances counted the way the
experiment counted them) and ``results/fidelity/score.json`` and ``report.md`` (one table; REPORT.md shows it
first). Library: :mod:`handarm.analysis.fidelity.tables`, :mod:`handarm.analysis.scoring`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from tqdm import tqdm

from handarm.analysis.fidelity.biodynamic import NAME as BIODYNAMIC
from handarm.analysis.fidelity.tables import (
    BAND_HZ,
    measured_as_model,
    paper_table4,
    scores,
    variant_resonances,
)
from handarm.analysis.scoring import N_RANDOM, SLACK, chance_cells, shift_cells
from handarm.core.io import prune, write_csv, write_json, write_text
from handarm.core.reference import table5_column
from handarm.fem.base_excitation import GRIPS
from handarm.fem.conditions import CONDITIONS
from handarm.fem.harmonic import DEFAULT_DAMPING_PAIRS
from handarm.fem.materials import resolve_parameters
from handarm.fem.model import ArmModel
from handarm.fem.variant import Variant, load_variant, variant_model

TARGETS = (("table4", "Table 4 ranges, per location and axis"),
           ("table5_measured", "Table 5 measured transmissibility"), ("table5_oma", "Table 5 OMA-ARMA"))


def builtin_variants(p) -> list[Variant]:
    """The structural variants every run scores: both conditions with the palm clamped in the handle (held, or
    free along y_h), and the supported shoulder-motion arm with every grip, the compliant contact included (the
    support and the contact at their prior centres, :mod:`handarm.fem.support`, :mod:`handarm.fem.contact`)."""
    fitted = "Table 5 OMA-ARMA (calibration)" if "calibrated" in p.name else "nothing (Table 2 set)"
    out = []
    clamped = [g for g in GRIPS if g != "contact"]
    for condition, grip, support in [(c, g, False) for c in CONDITIONS for g in clamped] + \
            [("shoulder_motion", g, True) for g in GRIPS]:
        name = condition + ("" if grip == "held" else f"_palm_{grip}") + ("_supported" if support else "")
        out.append(Variant(name, p, condition, grip, support, fitted + (
            "; support k = 1e4 N/m, the prior centre from the paper's 2.2-4.6 Hz, not fitted" if support else "") + (
            "; contact 5.7e4 N/m (z_h) and 1.8e4 N/m (y_h), the second paper's k8 and ISO 10068, not fitted"
            if grip == "contact" else "")))
    # the slow modes' damping held at Rayleigh's own ratio at its lower pair instead of alpha / (2 w) (Hall 2006):
    # a structural choice made after Table 4's residual (resonances below 10 Hz on every channel, the model's
    # modes at 3.2 and 5.7 Hz damped 0.43 and 0.25); its value is not fitted
    zeta = DEFAULT_DAMPING_PAIRS[0][1]
    base = next(v for v in out if v.name == "shoulder_motion_palm_free_y_supported")
    out.append(dataclasses.replace(base, name=base.name + "_damping_floor", damping_floor_zeta=zeta,
                                   fitted_to=base.fitted_to + f"; damping ratio {zeta:g} below "
                                   f"{DEFAULT_DAMPING_PAIRS[0][0]:g} Hz (Rayleigh's lower pair), not fitted, the "
                                   "structure chosen after Table 4's residual"))
    return out


def fidelity_step(mesh="results/mesh/arm.msh", out_dir="results/fidelity", *, params=None,
                  model_dir="results/transmissibility/model", variants_dir: str | Path | None = None) -> dict:
    """Score every variant on every measured list; write the model resonances, ``score.json`` and ``report.md``.

    ``variants_dir``: a folder of variant files (:mod:`handarm.fem.variant`, e.g. the closed loop's) scored beside
    the built-in ones; a file whose model equals one already scored reuses its resonances.
    """
    p = resolve_parameters(params)
    todo = builtin_variants(p)
    if variants_dir is not None:
        todo += [load_variant(f) for f in sorted(Path(variants_dir).glob("*.toml"))]
    models: dict[tuple[bool, bool, bool], ArmModel] = {}
    variants: dict[str, dict] = {}
    done: dict[str, list[dict]] = {}
    for v in tqdm(todo, desc="model transmissibility", unit="variant"):
        if v.key not in done:
            structure = (v.support, v.contact, v.trunk_bands)
            if structure not in models:
                models[structure] = variant_model(mesh, v)
            done[v.key] = variant_resonances(models[structure], v)
        rows = done[v.key]
        write_csv(Path(model_dir) / v.name / "resonances.csv", rows,
                  ["location", "axis", "frequency_hz", "damping_ratio"])
        variants[f"handarm {v.name}"] = scores(rows, v.fitted_to + (f" ({v.note})" if v.note else ""))
    # an earlier run's variants, no longer scored (the biodynamic variant's are written by impedance-fit)
    prune(model_dir, {v.name for v in todo} | {BIODYNAMIC}, "*/")
    for condition, column in (("shoulder_motion", "paper_fe_shoulder_motion_hz"),
                              ("fixed_shoulder", "paper_fe_fixed_shoulder_hz")):
        variants[f"paper FE {condition}"] = scores(
            paper_table4(condition), "by hand to OMA-ARMA (paper 2.1.3); Table 5 values chosen for the comparison",
            table5_column(column))
    variants[MEASUREMENT] = scores(measured_as_model(), "nothing: it is the measurement (the ceiling of a score)")
    out = {"parameters": p.name, "slack": SLACK, "band_hz": list(BAND_HZ), "n_random": N_RANDOM,
           "variants": variants}
    write_json(Path(out_dir) / "score.json", out)
    write_text(Path(out_dir) / "report.md", markdown(out))
    return out


#: The score table's row of the measurement itself (:func:`handarm.analysis.fidelity.measured_as_model`).
MEASUREMENT = "measurement: Table 4's means as resonances"


def score_table(out: dict) -> list[str]:
    """The one table: per variant and measured list, matched / measured, model resonances, precision, chance."""
    lines = ["| model | fitted to | scored on | matched | model resonances | precision | chance (mean +- sd) "
             "| p(chance >= matched) | shifted (mean +- sd) | p(shifted >= matched) |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for v, d in out["variants"].items():
        for key, label in TARGETS:
            s = d[key]
            lines.append(f"| {v} | {d['fitted_to']} | {label} | {s['matched']} of {s['n_measured']} | "
                         f"{s['n_model']} | {chance_cells(s)} | {shift_cells(s)} |")
    return lines


def markdown(out: dict) -> str:
    lo, hi = out["band_hz"]
    lines = ["# Fidelity: the model's resonances against the measured ones", "",
             f"Parameter set `{out['parameters']}`. Model resonances are counted as the experiment counted them: the "
             "handle drives the palm along z_h, the transmissibility to the wrist, elbow and shoulder sensors along "
             "z_h and y_h is computed, and its peaks are picked by the rule that picks measured peaks "
             "(prominence >= 0.05 decades). The palm is held along y_h by the handle (the virtual laboratory's "
             "assumption) or, in the `palm_free_y` variants, free along y_h (the handle drives z_h only). In the "
             "`supported` variants the pelvis rests on a compliant support (`handarm.fem.support`: the subjects "
             "stood or sat, nobody clamped their pelvis) of stiffness 1e4 N/m, the centre of the range the paper's "
             "cited 2.2-4.6 Hz lumped-model frequencies give for the model's 24 kg: chosen by that physics, "
             "not fitted to any table. In the `palm_contact` variant nothing clamps the palm: the handle moves it "
             "through the palm's soft tissue, springs of 5.7e4 N/m along z_h (the second paper's k8) and 1.8e4 N/m "
             "along y_h (ISO 10068:2012 Model 2), `handarm.fem.contact`. "
             "A model resonance matches a measured one when it lies within "
             f"{100 * out['slack']:.0f} % of it (of the subject range, for Table 4), one to one (per location and "
             "axis for Table 4; all channels merged within 1 % for Table 5). *Chance* is the same score for "
             f"{out['n_random']} random lists of the same length per location and axis, log-uniform on "
             f"{lo:g}-{hi:g} Hz; *p* the fraction of them that match at least as many. *Shifted* is a harder chance "
             "level: the model's own resonances moved together at random, circularly in log-frequency over the "
             "band, each location and axis by its own amount of at least 10 % (`handarm.analysis.scoring."
             "shift_chance`), so their number, spacing and pattern stay the model's and only where they lie is "
             "random.", ""]
    lines += score_table(out)
    lines += ["", "The closed loop on these tables (fit on one list, scored on another, the evidence rule, the "
              "variants it wrote): [loop.md](loop.md) (`handarm fidelity-loop`)."]
    lines += ["", "A model that is better than chance has a small p; precision says how many of its resonances "
              "the measurement shows. The paper's Table 5 FE values were printed beside the measured ones they "
              "were meant to match, so their precision there is not evidence."]
    if MEASUREMENT in out["variants"]:
        m = out["variants"][MEASUREMENT]
        t5, t4 = m["table5_measured"], m["table4"]
        lines += ["", f"The row `{MEASUREMENT}` is the ceiling: the measurement scored as a model. On Table 4 it "
                  f"matches {t4['matched']} of {t4['n_measured']} at precision {t4['precision']:.2f}; on Table 5 it "
                  f"matches {t5['matched']} of {t5['n_measured']} at precision {t5['precision']:.2f} only, because "
                  f"Table 5 lists {t5['n_measured']} of the {t5['n_model']} distinct resonances Table 4 measured "
                  "(`handarm.core.reference.table5_sources`). On Table 5 a precision of 0.5 thus asks a model to leave "
                  "out resonances the measurement shows; how many of a model's resonances the measurement does not "
                  "show is read on Table 4, where every channel lists all of its own."]
    return "\n".join(lines) + "\n"
