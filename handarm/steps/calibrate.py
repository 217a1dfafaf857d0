"""Pipeline step ``handarm calibrate``: the four parameters the paper varied, fitted to measured frequencies.

Fit on Table 5's OMA-ARMA column (or a user's targets); scored on the independent measured-transmissibility column
by the one matching metric, together with the paper's FE columns.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from handarm.analysis.inverse.calibration import FREE, before_after_rows, calibrate, default_bounds, load_targets
from handarm.analysis.resonances import match_frequencies
from handarm.analysis.scoring import chance_cells, score
from handarm.core.io import write_csv, write_json, write_text
from handarm.core.reference import table5_column
from handarm.fem.conditions import CONDITIONS
from handarm.fem.materials import default_parameters
from handarm.fem.modal import modal_analysis
from handarm.fem.model import ArmModel

#: Natural frequencies scored against the measured resonances (the measured band, 2-450 Hz, and a margin).
F_MAX_SCORE = 520.0
BAND = (2.0, F_MAX_SCORE)


@dataclass(frozen=True)
class CalibrationSummary:
    """What ``summary.json`` holds (written with :func:`dataclasses.asdict`)."""

    condition: str
    n_parameters_fitted: int
    parameters: dict[str, float]
    initial: dict[str, float]
    at_bound: dict[str, bool]
    identifiable: dict[str, bool]
    singular_values: list[float]
    pairs: int
    unmatched_targets: list[float]
    fit_on_targets: dict[str, dict]
    score_column: str
    scores: dict[str, dict]
    n_eigensolutions: int
    seconds: float
    n_reduced: int = 0
    reduced_vs_full: float | None = None


def calibration_step(mesh="results/mesh/arm.msh", out_dir="results/calibration", *, targets=None,
                     score_column: str = "measured_transmissibility_hz") -> dict:
    """Calibrate ``shoulder_motion`` on the OMA-ARMA column (or ``targets`` CSV), score on the other column.

    Writes ``parameters.toml`` (the set the modal, harmonic, OMA-check and lab steps use), ``before_after.csv``/
    ``.md`` and ``summary.json``.
    """
    out_dir = Path(out_dir)
    tgt = table5_column("oma_arma_hz") if targets is None else load_targets(targets)
    measured = table5_column(score_column)
    model = ArmModel.from_file(mesh)
    base = default_parameters()
    result = calibrate(model, base, tgt)
    rows = before_after_rows(result)
    write_csv(out_dir / "before_after.csv", rows)
    summary = summarise(result, base, tgt, independent_scores(model, base, result, measured), score_column)
    write_json(out_dir / "summary.json", dataclasses.asdict(summary))
    write_text(out_dir / "parameters.toml", result.parameters.to_toml())
    write_text(out_dir / "before_after.md", before_after_markdown(rows, summary))
    return dataclasses.asdict(summary)


def independent_scores(model, base, result, measured) -> dict[str, dict]:
    """Both conditions, before and after, on the independent column with the shared metric; the calibrated
    condition's frequencies come with the result (40 modes each), the other condition needs its own solutions;
    the paper's FE columns beside them."""
    known = {("shoulder_motion", "before"): result.frequencies_before,
             ("shoulder_motion", "after"): result.frequencies_after}
    scores = {}
    for cond in CONDITIONS:
        for tag, p in (("before", base), ("after", result.parameters)):
            f = known.get((cond, tag))
            if f is None:
                f = modal_analysis(model.system(p, cond), 40).frequencies_hz
            scores[f"handarm {cond} {tag}"] = score(f, measured, band_hz=BAND).as_dict()
    for col, label in (("paper_fe_shoulder_motion_hz", "paper FE shoulder_motion"),
                       ("paper_fe_fixed_shoulder_hz", "paper FE fixed_shoulder")):
        scores[label] = score(table5_column(col), measured, band_hz=BAND).as_dict()
    return scores


def summarise(result, base, tgt, scores: dict, score_column: str) -> CalibrationSummary:
    """The calibration's record: fitted values, bounds reached, identifiability, fit and independent scores."""
    bounds = default_bounds()
    value = lambda p, m, q: getattr(p.materials[m], q)  # noqa: E731
    return CalibrationSummary(
        condition="shoulder_motion", n_parameters_fitted=len(FREE),
        parameters={f"{m}.{q}": value(result.parameters, m, q) for m, q in FREE},
        initial={f"{m}.{q}": value(base, m, q) for m, q in FREE},
        at_bound={f"{m}.{q}": bool(np.isclose(value(result.parameters, m, q),
                                              [bounds.low[(m, q)], bounds.high[(m, q)]], rtol=1e-6).any())
                  for m, q in FREE},
        identifiable=result.identifiable, singular_values=result.singular_values.tolist(), pairs=len(result.pairs),
        unmatched_targets=result.unmatched_targets,
        fit_on_targets={tag: match_frequencies(f[f <= F_MAX_SCORE], tgt).summary()
                        for tag, f in (("before", result.frequencies_before), ("after", result.frequencies_after))},
        score_column=score_column, scores=scores, n_eigensolutions=result.n_eigensolutions, seconds=result.seconds,
        n_reduced=result.n_reduced, reduced_vs_full=result.reduced_vs_full)


def before_after_markdown(rows: list[dict], summary: CalibrationSummary) -> str:
    lines = ["# Calibration: before and after", "",
             f"Fitted {summary.n_parameters_fitted} parameters (trunk E, rho; muscle/tissue E, rho) of the "
             "`shoulder_motion` model to the OMA-ARMA frequencies of Table 5; bones and joints held.", "",
             "| parameter | initial | calibrated | at a bound | determined by the data |", "|---|---:|---:|---|---|"]
    for k, v in summary.parameters.items():
        unit = 1e-6 if k.endswith(".E") else 1.0
        lines.append(f"| {k} | {summary.initial[k] * unit:.4g} | {v * unit:.4g} | "
                     f"{'yes' if summary.at_bound[k] else 'no'} | {'yes' if summary.identifiable[k] else 'no'} |")
    lines += ["", "(E in MPa, rho in kg/m^3.) Singular values of the Jacobian: "
              + ", ".join(f"{s:.3g}" for s in summary.singular_values), "",
              "| target (Hz) | model before | error | matched | model after | error | matched |",
              "|---:|---:|---:|---|---:|---:|---|"]
    for r in rows:
        lines.append(f"| {r['target_hz']:.1f} | {r['model_before_hz']:.1f} | {100 * r['rel_error_before']:+.1f} % | "
                     f"{'yes' if r['within_5pct_before'] else 'no'} | {r['model_after_hz']:.1f} | "
                     f"{100 * r['rel_error_after']:+.1f} % | {'yes' if r['within_5pct_after'] else 'no'} |")
    lines += ["", f"Scored on the independent column `{summary.score_column}` (21 values) with the shared one-to-one "
              "5 % metric, natural frequencies up to 520 Hz:", "",
              "| model | matched | RMS rel. error | model frequencies without partner | precision | chance | p |",
              "|---|---:|---:|---:|---:|---:|---:|"]
    for k, v in summary.scores.items():
        lines.append(f"| {k} | {v['matched']} | {100 * v['rms_relative_error']:.2f} % | {v['unmatched_model']} of "
                     f"{v['n_model']} | {chance_cells(v)} |")
    return "\n".join(lines) + "\n"
