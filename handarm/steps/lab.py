"""Pipeline steps of the laboratory side (they know a ground truth): ``handarm simulate``, ``handarm oma-check``
and ``handarm diagnose-study``. Library: :mod:`handarm.lab`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from handarm.core.io import write_csv, write_json, write_text
from handarm.fem.materials import resolve_parameters
from handarm.lab.oma_check import F_TOL, VISIBLE_DB, ZETA_TOL, check_oma


def simulate_step(out_dir: str | Path, *, effects=(), params=None, variant: str | Path | None = None, **kw):
    """``handarm simulate``: virtual subjects x repetitions on the FE arm
    (:func:`handarm.lab.dataset.simulate_dataset`); ``variant``: a variant file (:mod:`handarm.fem.variant`) whose
    model every subject gets, instead of ``params``."""
    from handarm.fem.variant import load_variant_instead_of
    from handarm.lab.dataset import simulate_dataset

    if variant is None:
        return simulate_dataset(out_dir, params=resolve_parameters(params), effects=effects, **kw)
    return simulate_dataset(out_dir, variant=load_variant_instead_of(variant, params), effects=effects, **kw)


def oma_check_step(out_dir: str | Path, *, params=None, **kw) -> dict:
    """``handarm oma-check``: the OMA on the FE virtual lab scored against its modes; table, figure, report."""
    from handarm.analysis.plots import stability_figure

    out_dir = Path(out_dir)
    c = check_oma(params=resolve_parameters(params), **kw)
    write_csv(out_dir / "modes.csv", c.rows, ["frequency_hz", "damping_ratio", "visibility_db", "separated",
                                              "visible", "found", "oma_frequency_hz", "oma_damping_ratio"])
    stability_figure(c.oma, out_dir / "stability.png", title="(FE virtual lab, mean subject)",
                     reference=c.visible_hz, reference_label=f"FE modes > {VISIBLE_DB:.0f} dB above the noise")
    write_text(out_dir / "report.md", oma_check_markdown(c.summary, c.rows))
    write_json(out_dir / "summary.json", c.summary)  # last: make's target, so an interrupted run is redone whole
    return c.summary


def diagnose_study_step(out_dir: str | Path, **kw) -> dict:
    """``handarm diagnose-study``: the blind diagnosis study; ``study.json`` and ``study.md`` in ``out_dir``."""
    from handarm.lab.blind_study import run_study

    summary, rows = run_study(out_dir, **kw)
    write_json(Path(out_dir) / "study.json", {"seed": kw.get("seed"), "summary": summary, "cases": rows})
    write_text(Path(out_dir) / "study.md", study_markdown(rows, summary, kw.get("seed")))
    return summary


def oma_check_markdown(s: dict, rows: list[dict]) -> str:
    lines = [f"{ {'arma': 'OMA-ARMA', 'ssi-cov': 'SSI-cov'}[s['method']]} on the FE virtual lab (mean subject, "
             f"{100 * s['noise']:.0f} % sensor noise, "
             f"{s['duration_s']:.0f} s, orders 1..{s['p_max']}, {s['oma_seconds']:.1f} s): "
             f"**{s['visible_found']} of {s['visible']}** FE modes more than {VISIBLE_DB:.0f} dB above the noise "
             f"found within {100 * F_TOL:.0f} % / {100 * ZETA_TOL:.0f} % (the separated ones: "
             f"{s['separated_visible_found']} of {s['separated_visible']}); "
             f"{len(s['spurious'])} spurious modes (allowed {s['spurious_allowed']:.0f}"
             + (", offsets from the nearest FE mode "
                + ", ".join(f"{o:+.1f} %" for o in s["spurious_offset_from_nearest_fe_mode_percent"])
                if s["spurious"] else "") + "). "
             f"The criterion (every visible mode): **{'met' if s['criterion_met'] else 'not met'}**; "
             f"for the separated modes: **{'met' if s['separated_criterion_met'] else 'not met'}**.", "",
             "Missed modes lie in groups whose half-power bands overlap (zeta 5-17 %, rising with frequency from "
             "the Rayleigh beta term). Tried (2-core machine, this mesh): SSI-cov (pyOMA-2) at the BIC-rule order "
             "finds the same 9 of 14 with no spurious mode; a 240 s record (4x) finds the same 9 with ARMA at "
             "p = 60; neither resolves the 203/212/234/257 Hz group or the 557 Hz mode. The six sensors see the "
             "one handle input (rank-one output spectrum), so more channels of the same input, not a longer "
             "record, is what the literature asks for there (see 'The model order' in "
             "`analysis/measurement/oma.py`).", "",
             "| FE f (Hz) | FE zeta | above noise (dB) | separated | OMA f (Hz) | OMA zeta | found |",
             "|---:|---:|---:|:---:|---:|---:|:---:|"]
    for x in rows:
        if not x["visible"] and not x["found"]:
            continue
        lines.append(f"| {x['frequency_hz']:.1f} | {x['damping_ratio']:.3f} | {x['visibility_db']:.0f} | "
                     f"{'yes' if x['separated'] else 'no'} | {_num(x['oma_frequency_hz'], 1)} | "
                     f"{_num(x['oma_damping_ratio'], 3)} | {'yes' if x['found'] else '**no**'} |")
    return "\n".join(lines) + "\n"


def _num(v: float, digits: int) -> str:
    return "—" if not np.isfinite(v) else f"{v:.{digits}f}"


#: The recovered value a right diagnosis of these kinds reports, and how it is scored.
RECOVERED = {"misaligned": ("angle_error_deg", "turn angle error (deg)"),
             "position": ("shift_error_cm", "place error along the segment (cm)"),
             "skin_mass": ("skin_error", "place error (larger of along and across, fraction of the area)")}


def _located_markdown(rows: list[dict]) -> list[str]:
    """Where the residual was (the leave-one-location-out fits) per kind, and the values recovered for the
    measurement-description faults and the masses off the axis."""
    lines = ["", "Where the residual was, per kind (the base model fitted without each sensor location in turn: *at "
             "the effect's location* when leaving the true effect's location out brings the others to noise, *at "
             "another sensor* when leaving another sensor out does (a mass on the palm reads mostly at the wrist), "
             "*spread* when no single location holds it, *noise* when the base residual is noise):", "",
             "| family | kind | cases | at the effect's location | at another sensor | spread | noise |",
             "|---|---|---:|---:|---:|---:|---:|"]
    for (fam, kind) in dict.fromkeys((r["family"], r.get("kind", "")) for r in rows):
        rs = [r for r in rows if r["family"] == fam and r.get("kind", "") == kind]
        at = lambda r: r["truth"].split("@")[1] if "@" in r["truth"] else None  # noqa: E731
        own = sum(r.get("localised_at") not in (None, "spread", "noise") and r.get("localised_at") == at(r)
                  for r in rs)
        other = sum(r.get("localised_at") not in (None, "spread", "noise") and r.get("localised_at") != at(r)
                    for r in rs)
        lines.append(f"| {fam} | {kind} | {len(rs)} | {own} | {other} | "
                     f"{sum(r.get('localised_at') == 'spread' for r in rs)} | "
                     f"{sum(r.get('localised_at') == 'noise' for r in rs)} |")
    masses = ("segment_mass", "skin_mass")
    twin = [r for r in rows if not r["correct"] and len(r["claimed"]) == 1 and "@" in r["truth"]
            and r["truth"].split("@")[0] in masses and r["claimed"][0].split("@")[0] in masses
            and r["claimed"][0].split("@")[1] == r["truth"].split("@")[1]]
    if twin:
        lines += ["", f"Of the wrong claims, {len(twin)} ({', '.join(r['case'] for r in twin)}) name the other mass "
                  "candidate on the true segment (`skin_mass`, a mass anywhere in the area, where the truth's form is "
                  "`segment_mass`, a mass on the axis, or the reverse): the same mass at the same place when the "
                  "fitted point lies on the axis (each case's `diagnosis.json` has it). The study counts only the "
                  "form it expects."]
    found = [(r, key, label) for r in rows for k, (key, label) in RECOVERED.items() if r.get("kind") == k]
    if found:
        lines += ["", "Values recovered for the sensor-description faults and the masses off the axis (the case's "
                  "truth is in the last table):", "", "| case | kind | claimed | right | recovered | verdict |",
                  "|---|---|---|---|---|---|"]
        for r, key, label in found:
            v = r.get(key)
            lines.append(f"| {r['case']} | {r['kind']} | {', '.join(r['claimed']) or '-'} | "
                         f"{'yes' if r['correct'] else '**no**'} | "
                         f"{'-' if v is None else f'{label} {v:.3g}'} | {r['verdict']} |")
    return lines


def study_markdown(rows: list[dict], summary: dict, seed: int | None = None) -> str:
    from handarm.analysis.diagnosis.fe_family import FEFamily
    from handarm.analysis.diagnosis.glove_family import GloveFamily

    drawn = f" (draws of seed {seed})" if seed is not None else ""
    lines = ["# Diagnosis study: measurements with an undeclared effect", "",
             f"Each case{drawn}: the virtual laboratory draws an effect (or none) at random, writes three "
             "repetitions (30 s, 30 dB sensor noise) and a separate truth file; the diagnosis sees only the "
             "measurement files; the truth is read afterwards to score it. Seconds: one diagnosis, two running "
             "at a time on the 2-core machine (one worker process each).", "",
             "| family | cases | library effects right (effect and location) | of them form-mismatched | error "
             "halved | no-effect cases with a claim | outside-library cases misattributed | explained / mostly / "
             "unexplained / no effect | median s | max s |", "|---|---:|---:|---:|---:|---:|---:|---|---:|---:|"]
    for fam, s in summary.items():
        g = s["verdicts"]
        lines.append(f"| {fam} | {s['cases']} | {s['right_effect_and_location']}/{s['with_library_effect']} | "
                     f"{s['form_mismatch_right']}/{s['form_mismatch_cases']} | "
                     f"{s['error_halved']}/{s['right_effect_and_location']} | "
                     f"{s['no_effect_false_claims']}/{s['no_effect_cases']} | "
                     f"{s['outside_misattributed']}/{s['outside_cases']} | {g['explained']} / "
                     f"{g['mostly_explained']} / {g['unexplained']} / {g['no_effect']} | {s['median_seconds']:.0f} | "
                     f"{s.get('max_seconds', float('nan')):.0f} |")
    lines += ["", "Verdicts: *explained* (the residual after the claimed effects is noise), *mostly explained* (the "
              f"claimed effects remove at least the family's share of the error in excess of noise, FE "
              f"{FEFamily.mostly:g}, glove {GloveFamily.mostly:g}, set on the cases of seed 7; what is left is "
              "stated), *unexplained* (nothing claimed), *no effect*. A form-mismatched case's physics differs from "
              "the form of the candidate a right diagnosis names (a two-mass excitation path on rubber, the "
              "candidates viscous resonances in series; a watch spread over a band of the limb, the candidate a "
              "point; a mass wobbling on a finger's soft tissue, the candidate rigid). "
              "A library effect whose data show less than one noise sd of excess error for the base model is below "
              "the noise (no diagnosis can see it) and counted apart: "
              + ", ".join(f"{fam} {s['below_noise_cases']} (claims on them: {s['below_noise_claims']})"
                          for fam, s in summary.items() if fam != "all") + "."]
    lines += ["", "Per kind (right: the named effect and location are the true ones, or nothing claimed where there is "
              "nothing in the library to claim; of them mostly explained; unexplained: nothing claimed on a "
              "library effect; wrong: a claim that is not the truth):", "",
              "| family | kind | form mismatch | cases | right | of them mostly explained | unexplained | wrong |",
              "|---|---|---|---:|---:|---:|---:|---:|"]
    for fam, s in summary.items():
        if fam == "all":
            continue
        for kind, k in s["by_kind"].items():
            lines.append(f"| {fam} | {kind} | {'yes' if k['form_mismatch'] else ''} | {k['cases']} | {k['right']} | "
                         f"{k['mostly_right']} | {k['unexplained']} | {k['wrong']} |")
    lines += _located_markdown(rows)
    lines += ["", "Errors: the model error in excess of the measurement noise, in units of the noise, "
              "`sqrt(max(chi2/n - 1, 0))` (0 = the model explains the data to the noise); the raw relative "
              "RMS transmissibility errors are the last two columns.", "",
              "| case | truth | form mismatch | claimed | right | excess error before | after | verdict | raw before | "
              "after |", "|---|---|---|---|---|---:|---:|---|---:|---:|"]
    for r in rows:
        detail = r["truth_detail"][0] if r["truth_detail"] else {}
        d = ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in detail.items()
                      if v not in ("", 0.0) and k not in ("property",))
        lines.append(f"| {r['case']} | {r['truth']} ({d}) | {'yes' if r['form_mismatch'] else ''} | "
                     f"{', '.join(r['claimed']) or '-'} | {'yes' if r['correct'] else '**no**'} | "
                     f"{r['error_before']:.3g} | {r['error_after']:.3g} | {r['verdict_text'][:90]} | "
                     f"{100 * r['error_before_raw']:.2f} % | "
                     f"{100 * r['error_after_raw']:.2f} % |")
    return "\n".join(lines) + "\n"
