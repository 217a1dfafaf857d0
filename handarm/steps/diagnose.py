"""Pipeline steps of model-discrepancy diagnosis: ``handarm diagnose DATA --model fe|glove`` and the paper's
Table 5 run (``handarm diagnose-table5``). Read measurement files or the packaged tables, call
:mod:`handarm.analysis.diagnosis`, write ``report.md``, ``report.json`` and figures. Never a ground-truth file.
"""

from __future__ import annotations

from pathlib import Path

from handarm.analysis.diagnosis.fe_family import FEFamily
from handarm.analysis.diagnosis.frequencies import diagnose_frequencies, paired_scatter
from handarm.analysis.diagnosis.loop import Diagnosis, DiagnosisSettings
from handarm.analysis.diagnosis.next_step import frequency_next_step
from handarm.analysis.diagnosis.session import diagnose_set
from handarm.analysis.diagnosis.summary import at_bounds, family_base, summarise, unmatched_resonances
from handarm.analysis.diagnosis.verdict import CLAIM_SHARE
from handarm.analysis.scoring import chance_cells, score
from handarm.core.io import write_json, write_text
from handarm.core.reference import table5, table5_column
from handarm.fem.materials import Parameters, default_parameters, resolve_parameters
from handarm.fem.model import ArmModel
from handarm.fem.reduced_basis import BasisData

#: Where the pipeline writes the calibrated parameter set (``handarm calibrate``).
CALIBRATED = Path("results/calibration/parameters.toml")


def diagnosis_parameters(spec: str | Path | None = None) -> tuple[Parameters, str]:
    """The FE base model's parameter set and where it came from: ``spec`` (a file, or ``default`` for the Table 2
    set), else the calibrated set of ``results/calibration`` when one exists, else the Table 2 set."""
    if spec not in (None, ""):
        p = resolve_parameters(spec)
        return p, ("the Table 2 set" if spec == "default" else str(spec))
    if CALIBRATED.exists():
        return resolve_parameters(CALIBRATED), f"{CALIBRATED} (the calibrated set)"
    return default_parameters(), f"the Table 2 set ({CALIBRATED} does not exist)"


def diagnose_parameters_arg(spec: str | Path | None) -> dict:
    """The keyword arguments of :func:`diagnose_step` for a ``--params`` value (:func:`diagnosis_parameters`)."""
    p, source = diagnosis_parameters(spec)
    return {"params": p, "params_source": source}


def diagnose_step(data: str | Path, out_dir: str | Path, *, model: str = "fe",
                  settings: DiagnosisSettings | None = None, params_source: str = "", **family_kw) -> dict:
    """``handarm diagnose``: ``report.md``, ``report.json`` and ``fit.png`` in ``out_dir``; ``params_source``:
    where the FE parameter set came from (:func:`diagnosis_parameters`), for the report."""
    from handarm.analysis.plots import diagnosis_figure

    d, family = diagnose_set(data, model, settings=settings, **family_kw)
    out_dir = Path(out_dir)
    js = summarise(d, family)
    if model == "fe":
        js["parameter_set"] = {"name": family_kw["params"].name if family_kw.get("params") else "paper_bones",
                               "source": params_source or "given by the caller"}
    diagnosis_figure(d, out_dir / "fit.png")
    write_json(out_dir / "report.json", js)
    name = Path(data).resolve()
    name = name.parent.name if name.name == "measurements" else name.name
    write_text(out_dir / "report.md", markdown(d, family, f"Diagnosis of {name} ({model} model)",
                                               js.get("parameter_set")))
    return js


#: Why the stepping ended, as the report says it.
STOPS = {"noise": "The stepping ended because the residual passed the noise test.",
         "evidence": "The stepping ended because no further candidate had enough evidence.",
         "candidates": "The stepping ended because no candidate was left to try.",
         "settled": "The stepping ended because further steps could no longer change the claims: the claimed set "
                    "was frozen and what was left exceeded what the last step removed.",
         "max_effects": "The stepping ended at the most effects allowed (`max_effects`)."}


#: What the localisation says, as the report says it.
WHERE = {"noise": "The base model's residual is noise: there is nothing to localise.",
         "spread": "No single sensor location holds the residual: with any one location left out, the base model "
                   "still fails the noise test on the others. An effect on the arm itself (or several faults) "
                   "is the first thing to look for."}


def localisation_markdown(d: Diagnosis) -> list[str]:
    """The report's section "where the residual is": the base model fitted without each location in turn."""
    loc = d.localisation
    if loc is None:
        return []
    lines = ["### Where the residual is", ""]
    if loc.where in WHERE:
        lines += [WHERE[loc.where], ""]
        if loc.where == "spread" and loc.leading:
            lines += [f"Most of it is at the **{loc.leading}** sensor: leaving it out lowers the other channels' mean "
                      f"square {loc.leading_ratio:.1f} times; look there first, and at the model for the rest.", ""]
    else:
        lines += [f"**The residual sits at the {loc.where} sensor**: with its channels left out, the base model "
                  f"fitted to the other locations passes the noise test there, while the {loc.where} channels "
                  "fail it. The first step screens its candidates on that base (the channels that agree).", ""]
    rows = [r for r in loc.rows if r["held_out"]]
    if not rows:
        return lines
    channels = list(rows[0]["channels"])
    lines += ["Mean square / noise per channel (1 = noise) under the base fitted to every channel and without each "
              "location; p (noise) of the fitted channels:", "",
              "| base fitted without | p (noise), fitted channels | " + " | ".join(channels) + " |",
              "|---|---:|" + "---:|" * len(channels)]
    for r in loc.rows:
        lines.append(f"| {r['held_out'] or '(none: every channel)'} | {r['p_noise_fitted']:.2g} | "
                     + " | ".join(f"{r['channels'][c]:.3g}" for c in channels) + " |")
    return lines + [""]


def markdown(d: Diagnosis, family, title: str = "Diagnosis", parameter_set: dict | None = None) -> str:
    o = d.observation
    lines = [f"# {title}", "", f"**Verdict: {d.verdict}.**", ""]
    if parameter_set:
        lines += [f"Material parameter set `{parameter_set['name']}`: {parameter_set['source']}.", ""]
    lines += [
             f"Model family `{d.family}`; {o.n_reps} repetitions, {len(o.channels)} channels, "
             f"{o.f_hz[0]:.1f}-{o.f_hz[-1]:.0f} Hz at {o.df_hz:.2f} Hz ({o.n_data} real data, bin correlation "
             f"kappa = {o.kappa:.2f}). Noise from the coherence, checked against the repetitions' scatter "
             f"(scatter / coherence-predicted variance = {o.scatter_ratio:.2f}; the larger is used); the residual "
             "test is an F test at 1 %; evidence is BIC (an effect is added when it lowers BIC by more than 10).",
             "",
             "## Residual of the fitted base model", "",
             f"chi2 per datum {d.base.chi2 / o.n_data:.3g} (1 = noise), p = {d.base.p_noise:.3g}; base "
             "parameters: " + ", ".join(f"{k} {v:.4g}" for k, v in family_base(family, d.base.base_x).items()),
             ""]
    for b in at_bounds(family, d.base.base_x):
        lines += [f"- **{b['parameter']} = {b['value']:.4g} sits at its {b['bound']} bound**: the fit wanted to go "
                  "further, so the base model uses it to make up for something it lacks (or the bound is too "
                  "tight); read its value as a symptom, not a measurement.", ""]
    lines += localisation_markdown(d)
    lines += ["| channel | band (Hz) | mean square / noise | p (noise) | rel. error |", "|---|---|---:|---:|---:|"]
    for r in d.residual_before:
        flag = " **" if r["p_noise"] < 0.01 else ""
        lines.append(f"| {r['channel']} | {r['band_hz']} | {r['mean_square']:.3g}{flag} | {r['p_noise']:.2g} | "
                     f"{100 * r['rel_error']:.2f} % |")
    lines += ["", "Resonances (peaks of |T|) without a partner within 5 %, base model:", "",
              "| channel | measured peaks (Hz) | measured, no model partner | model, no measured partner |",
              "|---|---|---|---|"]
    for r in unmatched_resonances(d, d.base):
        lines.append(f"| {r['channel']} | {', '.join(f'{x:g}' for x in r['measured_peaks_hz']) or '-'} | "
                     f"{', '.join(f'{x:g}' for x in r['measured_without_model_partner_hz']) or '-'} | "
                     f"{', '.join(f'{x:g}' for x in r['model_without_measured_partner_hz']) or '-'} |")
    lines += ["", "## Steps", ""]
    for i, (s, table) in enumerate(zip(d.steps, d.ranking), 1):
        status = ("not enough evidence" if not s["accepted"] else "claimed" if i <= len(d.claimed)
                  else "strongly supported, not claimed: it removes less than "
                  f"{100 * CLAIM_SHARE:.0f} % of the base model's excess error" if d.claimed
                  else "strongly supported, not claimed: the residual after it is above the noise")
        lines += [f"Step {i}: best candidate `{s['candidate']}`, delta BIC {s['delta_bic']:.1f} ({status}); "
                  f"relative error {100 * s['error_before']:.2f} % -> {100 * s['error_after']:.2f} %; residual p "
                  f"before {s['p_noise_before']:.2g}, after {s['p_noise_after']:.2g}.", "",
                  "| candidate | delta BIC | p (noise) after | rel. error after | parameters | fit time (s) |",
                  "|---|---:|---:|---:|---|---:|"]
        for row in table[:8]:
            par = ", ".join(f"{k} {v:.4g}" for k, v in row["parameters"].items()
                            if k != "effect" and isinstance(v, float))
            lines.append(f"| {row['candidate']} | {row['delta_bic']:.1f} | {row['p_noise']:.2g} | "
                         f"{100 * row['error_all']:.2f} % | {par} | {row.get('seconds', float('nan')):.1f} |")
        per = [r["seconds"] for r in table if "seconds" in r]
        if per:
            lines.append(f"\n{len(per)} candidates in {sum(per):.0f} s ({sum(per) / len(per):.1f} s each on "
                         "average; the table lists the best eight).")
        lines.append("")
    lines += [STOPS.get(d.stop, d.stop), ""]
    lines += ["## Error before and after", "",
              "After: the model with the claimed effects (the base model when nothing is claimed; each step's own "
              "reduction is in its line above).", "", "| quantity | before | after |", "|---|---:|---:|"]
    for k in d.error_before:
        lines.append(f"| {k} | {100 * d.error_before[k]:.2f} % | {100 * d.error_after[k]:.2f} % |")
    if d.claimed:
        lines += ["", "Claimed effects (value, one-sigma):", ""]
        for c in d.claimed:
            lines.append("- " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                                          for k, v in c.items() if v is not None))
    lines += ["", f"({d.seconds:.0f} s.)"]
    return "\n".join(lines) + "\n"


def table5_step(mesh: str | Path = "results/mesh/arm.msh", out_dir: str | Path = "results/diagnosis/table5", *,
                params=None, f_basis: float = 800.0) -> dict:
    """Frequency-only diagnosis of the paper's measured resonances (Table 5) from the fixed-shoulder model.

    ``params`` default to the Table 2 set, not the calibrated one: the calibration was fitted to Table 5's OMA
    column, and the diagnosis starts from the uncalibrated model, as the paper did.
    """
    model = ArmModel.from_file(mesh)
    params = params or default_parameters()
    family = FEFamily(model, params, "fixed_shoulder", data=BasisData(model, params, "fixed_shoulder",
                                                                     f_basis=f_basis))
    rows = table5()
    sigma, n_pairs = paired_scatter([r["measured_transmissibility_hz"] for r in rows], [r["oma_arma_hz"] for r in rows])
    out = {"sigma": sigma, "sigma_from_pairs": n_pairs, "runs": {}}
    for column in ("measured_transmissibility_hz", "oma_arma_hz"):
        targets = table5_column(column)
        d = diagnose_frequencies(targets, family, sigma=sigma)
        out["runs"][column] = {"verdict": d.verdict, "claimed": d.claimed, "steps": d.steps,
                               "score_before": d.score_before, "score_after": d.score_after,
                               "ranking": d.ranking, "base_frequencies_hz": d.base_frequencies.tolist(),
                               "final_frequencies_hz": d.final_frequencies.tolist(),
                               "honest_score_before": score(d.base_frequencies, targets).as_dict(),
                               "honest_score_after": score(d.final_frequencies, targets).as_dict(),
                               "unpartnered_hz": d.unpartnered, "next_step": frequency_next_step(d)}
    lines = table5_markdown(out)
    write_json(Path(out_dir) / "report.json", out)
    write_text(Path(out_dir) / "report.md", "\n".join(lines) + "\n")
    return out

def table5_markdown(out: dict) -> list[str]:
    """The Table 5 diagnosis's report: the method, the caveat, and per column the verdict, the scores before and
    after with their chance levels, and each step's candidate ranking."""
    sigma, n_pairs = out["sigma"], out["sigma_from_pairs"]
    lines = ["# Diagnosis of the paper's measured resonances (Table 5), from the fixed-shoulder model", "",
             f"Targets: a measured column of Table 5; model: this project's FE arm with the default (Table 2) "
             f"parameters, shoulder fixed. Frequency scatter sigma = {100 * sigma:.1f} % (robust spread of the "
             f"relative difference between the two measured columns over {n_pairs} rows that report both, / "
             "sqrt 2). Each target pairs one-to-one with a model frequency within 10 %; a target without a "
             "partner counts as a 10 % error. Evidence: BIC = chi2 + k ln n; an effect is added when BIC drops "
             "by more than 10.", "",
             "Caveat, read before the numbers: releasing the shoulder adds the trunk's modes (the column *model "
             "modes without partner*). A frequency-list score cannot penalise model modes that a measurement did "
             "not report (a resonance can be invisible at the sensors), so a denser spectrum pairs targets more "
             "easily and the delta BIC of `shoulder_mobility` overstates the evidence. What the run does show "
             "is that no other candidate of the library comes close (next best in the ranking), i.e. the "
             "measured resonances the fixed-shoulder model misses are ones only a moving shoulder provides, "
             "as the paper concluded; the curve-based diagnosis (transmissibility per channel, where extra "
             "modes do cost) is the stronger test.", ""]
    for column, run in out["runs"].items():
        targets = table5_column(column)
        sb, sa, hb, ha = (run[k] for k in ("score_before", "score_after", "honest_score_before",
                                           "honest_score_after"))
        ns = run["next_step"]
        lines += [f"## Targets `{column}` ({targets.size} frequencies)", "", f"**{run['verdict']}.**", ""]
        if ns:
            lines += [f"Next step: {ns['text']}.", ""]
        lines += ["| | matched within 5 % | within 10 % | RMS rel. error (unmatched = 10 %) | model modes | "
                  "precision | chance (5 %) | p |", "|---|---:|---:|---:|---:|---:|---:|---:|",
                  f"| before (fixed shoulder) | {sb['matched_5pct']} | {sb['matched_within_tolerance']} | "
                  f"{100 * sb['rms_relative_error']:.1f} % | {hb['n_model']} | {chance_cells(hb)} |",
                  f"| after | {sa['matched_5pct']} | {sa['matched_within_tolerance']} | "
                  f"{100 * sa['rms_relative_error']:.1f} % | {ha['n_model']} | {chance_cells(ha)} |", "",
                  "| step | candidate ranking (delta BIC, parameter) |", "|---|---|"]
        for i, table in enumerate(run["ranking"], 1):
            cells = "; ".join(f"`{r['candidate']}` {r['delta_bic']:.1f} ("
                              + ", ".join(f"{k} {v:.3g}" for k, v in r["parameters"].items()
                                          if isinstance(v, float)) + ")" for r in table[:6])
            lines.append(f"| {i} | {cells} |")
        lines.append("")
    return lines

