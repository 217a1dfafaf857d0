"""Pipeline step ``handarm fidelity-observed``: model variants observed as the subjects were and scored on Table 5.

Each variant file of a folder (the closed loop's, ``results/fidelity/variants``) is measured in the virtual
laboratory and identified by OMA-ARMA (:mod:`handarm.lab.observed`); every record's modes are scored on Table 5's
OMA column, where they meet the same method, and on its measured column, with precision, the chance level and the
shifted chance level (:mod:`handarm.analysis.scoring`). Whether a score is in sample is read from what the variant
was fitted to. Writes ``observed.json`` and ``observed.md``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from tqdm import tqdm

from handarm.analysis.scoring import chance_cells, format_p, score, shift_chance
from handarm.core.errors import ParameterError
from handarm.core.io import write_json, write_text
from handarm.core.reference import table5_column
from handarm.fem.variant import load_variant
from handarm.geometry.anthropometry import resolve_subject
from handarm.geometry.arm import STUDY_MESH_SIZE
from handarm.lab.observed import DURATION_S, SEEDS, SNR_DB, observed_modes

TARGETS = (("oma_arma_hz", "Table 5 OMA-ARMA"), ("measured_transmissibility_hz", "Table 5 measured transmissibility"))


def in_sample(fitted_to: str, column: str) -> bool:
    """Whether a variant fitted to ``fitted_to`` (a list name of :mod:`handarm.analysis.fidelity.loop`) has seen
    the data of a Table 5 column: the OMA column itself; for the measured column, Table 5's measured values or any
    Table 4 list (each measured value is a Table 4 mean, :func:`handarm.core.reference.table5_sources`)."""
    fit = fitted_to.split()[0] if fitted_to.split() else ""
    if column == "oma_arma_hz":
        return fit == "table5_oma"
    return fit == "table5_measured" or fit.startswith("table4")


def score_records(records: list[list[float]], column: str) -> dict:
    """Each record's score on a Table 5 column, and their spread."""
    meas = table5_column(column)
    scores = [score(f, meas).as_dict() | {"shift": shift_chance(f, meas)} for f in records]
    k = np.array([s["matched"] for s in scores], float)
    return {"records": scores, "matched_mean": float(k.mean()), "matched_sd": float(k.std()),
            "matched_min": int(k.min()), "matched_max": int(k.max()), "n_measured": len(meas),
            "n_model_mean": float(np.mean([s["n_model"] for s in scores])),
            "precision_mean": float(np.mean([s["precision"] for s in scores])),
            "chance_mean": float(np.mean([s["chance_mean"] for s in scores])),
            "p_median": float(np.median([s["p_chance"] for s in scores])),
            "p_shift_median": float(np.median([s["shift"]["p_shift"] for s in scores]))}


def observed_step(variants_dir: str | Path = "results/fidelity/variants", out_dir: str | Path = "results/fidelity",
                  *, subject: str = "mean", mesh_size: float = STUDY_MESH_SIZE, seeds=SEEDS,
                  progress: bool = True) -> dict:
    """Observe every variant file of ``variants_dir``; write ``observed.json`` and ``observed.md``."""
    files = sorted(Path(variants_dir).glob("*.toml"))
    if not files:
        raise ParameterError("variants", f"no variant files (*.toml) in {variants_dir}")
    subj, done, rows = resolve_subject(subject), {}, []
    for f in tqdm(files, desc="observed by OMA", unit="variant", disable=not progress):
        v = load_variant(f)
        if v.key not in done:
            done[v.key] = observed_modes(v, subj, mesh_size=mesh_size, seeds=seeds)
        rows.append({"variant": v.name, "fitted_to": v.fitted_to, "model": list(done).index(v.key),
                     "records": done[v.key],
                     "scores": {col: score_records(done[v.key], col) | {"in_sample": in_sample(v.fitted_to, col)}
                                for col, _ in TARGETS}})
    out = {"subject": subject, "mesh_size": mesh_size, "seeds": list(seeds), "duration_s": DURATION_S,
           "snr_db": SNR_DB, "variants": rows}
    write_text(Path(out_dir) / "observed.md", observed_markdown(out))
    write_json(Path(out_dir) / "observed.json", out)  # last: make's target
    return out


def _same_model_once(rows: list[dict]) -> list[dict]:
    """One row per model: variants that build the same model (the leave-one-out folds that accepted the same
    step) share their records; their names and fits are listed together when their in-sample labels agree."""
    out: list[dict] = []
    for r in rows:
        twin = next((x for x in out if x["model"] == r["model"] and all(
            x["scores"][c]["in_sample"] == r["scores"][c]["in_sample"] for c, _ in TARGETS)), None)
        if twin is None:
            out.append(dict(r))
        else:
            twin["variant"] += f", {r['variant']}"
            twin["fitted_to"] += f"; {r['fitted_to']}"
    return out


def observed_table(out: dict) -> list[str]:
    """The one table: per model and Table 5 column, the records' matched counts, modes, precision, chance and p
    (``observed.md``; REPORT.md shows it too)."""
    lines = ["| variant | fitted to | scored on | in sample | matched (mean +- sd, range) | modes | precision | "
             "chance | p (median) | p shifted (median) |", "|---|---|---|---|---:|---:|---:|---:|---:|---:|"]
    for r in _same_model_once(out["variants"]):
        for col, label in TARGETS:
            s = r["scores"][col]
            lines.append(f"| {r['variant']} | {r['fitted_to']} | {label} | {'yes' if s['in_sample'] else 'no'} | "
                         f"{s['matched_mean']:.1f} +- {s['matched_sd']:.1f} ({s['matched_min']}-{s['matched_max']}) "
                         f"of {s['n_measured']} | {s['n_model_mean']:.1f} | {s['precision_mean']:.2f} | "
                         f"{s['chance_mean']:.1f} | {format_p(s['p_median'])} | {format_p(s['p_shift_median'])} |")
    return lines


def observed_markdown(out: dict) -> str:
    """The table of every variant's observed modes scored on both Table 5 columns."""
    lines = ["# The loop's variants observed as the subjects were", "",
             f"Each variant measured in the virtual laboratory ({out['subject']} subject, {len(out['seeds'])} "
             f"records of {out['duration_s']:g} s, sensor noise at {out['snr_db']:g} dB) and identified by OMA-ARMA "
             "with the project's order rule (`handarm.lab.observed`), as the first paper identified its subjects' "
             "accelerations for Table 5's OMA column. Each record's modes in 2-500 Hz are scored one to one within "
             "5 %; chance: random lists of the same length; shifted: the record's own modes moved together at "
             "random (`handarm.analysis.scoring.shift_chance`). In sample: the variant was fitted to that list's "
             "data (Table 5's measured values are Table 4 means).", ""]
    lines += observed_table(out)
    lines += ["", "Each record, the out-of-sample scores:", ""]
    for r in _same_model_once(out["variants"]):
        for col, label in TARGETS:
            s = r["scores"][col]
            if not s["in_sample"]:
                lines.append(f"- {r['variant']} on {label}: " + "; ".join(
                    f"{x['matched']} of {x['n_measured']} ({x['n_model']} modes, {chance_cells(x)})"
                    for x in s["records"]) + " (precision | chance | p).")
    return "\n".join(lines) + "\n"
