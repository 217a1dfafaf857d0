"""Report sections of the later pipeline steps (each returns nothing when its step has not run)."""

from __future__ import annotations

import json
from pathlib import Path

from handarm.analysis.scoring import chance_cells, format_p
from handarm.core.io import read_csv
from handarm.fem.conditions import CONDITIONS


def _harmonic(results: Path) -> list[str]:
    h = results / "harmonic"
    if not (h / "summary.json").exists():
        return []
    summary = json.loads((h / "summary.json").read_text())
    r = summary["rayleigh"]
    out = ["## Harmonic response at X1-X4 (first paper, section 3.2)", "",
           f"50 N at the palm contact edge, in z_h and in y_h, and along x_h on the same slab out of plane "
           f"(`handarm.fem.plate`, the palm free; not measured, so in no table's score); Rayleigh damping alpha = "
           f"{r['alpha']:.3g} 1/s, "
           f"beta = {r['beta']:.3g} s. Resonances: [fixed shoulder](harmonic/fixed_shoulder/resonances.csv), "
           "[shoulder motion](harmonic/shoulder_motion/resonances.csv). Comparisons: "
           "[Table 4](harmonic/table4_comparison.md), [Table 5](harmonic/table5_comparison.md).", "",
           "Scored against the 21 measured-transmissibility resonances of Table 5 by the one honest score (one-to-one, "
           "within 5 %; chance: random lists of the same length):", "",
           "| FE column | matched | RMS rel. error | model resonances | precision | chance | p |",
           "|---|---:|---:|---:|---:|---:|---:|"]
    for k, v in summary["scores"].items():
        out.append(f"| {k} | {v['matched']} of 21 | {100 * v['rms_relative_error']:.2f} % | {v['n_model']} | "
                   f"{chance_cells(v)} |")
    rows = read_csv(h / "weighted_peaks.csv")
    out += ["", "Frequency of the largest ISO 5349-1 Wh-weighted acceleration (bone probes, response along the "
            "force axis):", "", "| condition | axis | palm | wrist | elbow | shoulder |",
            "|---|---|---:|---:|---:|---:|"]
    for c in CONDITIONS:
        for axis in ("z", "y", "x"):
            cells = {r["location"]: float(r["frequency_hz"]) for r in rows if r["condition"] == c and r["axis"] == axis}
            if not cells:
                continue
            out.append(f"| {c} | {axis}_h | " + " | ".join(f"{cells[k]:.1f} Hz" for k in
                                                          ("palm", "wrist", "elbow", "shoulder")) + " |")
    out.append("")
    for c in CONDITIONS:
        for axis in ("z", "y", "x"):
            if (h / c / f"response_{axis}.png").exists():
                out.append(f"![{c} {axis}](harmonic/{c}/response_{axis}.png)")
    return out + [""]


def _calibration(results: Path) -> list[str]:
    c = results / "calibration"
    if not (c / "summary.json").exists():
        return []
    s = json.loads((c / "summary.json").read_text())
    out = ["## Calibration", "",
           f"{s['n_parameters_fitted']} parameters of the shoulder-motion model fitted to the Table 5 OMA-ARMA "
           f"frequencies ({s['n_eigensolutions']} full eigensolutions"
           + (f" and {s['n_reduced']} on a Ritz basis, which the last full one confirms to "
              f"{s['reduced_vs_full']:.0e}" if s.get("n_reduced") else "") + f"; {s['seconds']:.0f} s): "
           + ", ".join(f"{k} = {v / 1e6 if k.endswith('.E') else v:.4g}{' MPa' if k.endswith('.E') else ''}"
                       f"{' (at bound)' if s['at_bound'][k] else ''}" for k, v in s["parameters"].items())
           + ". The modal, harmonic, OMA-check, fidelity and laboratory steps use this set "
           "([parameters.toml](calibration/parameters.toml)); the Table 5 diagnosis starts from the Table 2 set, "
           "since this one was fitted to Table 5; "
           "details in [before_after.md](calibration/before_after.md).", "",
           "Scored on the independent measured-transmissibility column (21 values), natural frequencies <= 520 Hz, "
           "with precision and chance level:", "",
           "| model | matched | RMS rel. error | model frequencies | precision | chance | p |",
           "|---|---:|---:|---:|---:|---:|---:|"]
    for k, v in s["scores"].items():
        out.append(f"| {k} | {v['matched']} of 21 | {100 * v['rms_relative_error']:.2f} % | {v['n_model']} | "
                   f"{chance_cells(v)} |")
    return out + [""]


def _glove(results: Path) -> list[str]:
    g = results / "glove"
    if not (g / "fit_summary.json").exists():
        return []
    s = json.loads((g / "fit_summary.json").read_text())
    out = ["## Glove-hand-arm lumped model (second paper)", "",
           "![topology](glove/model.png)", "",
           f"Identification (pymoo PSO 50 x 300 + least-squares polish) on {s['targets']}: composite RMS "
           f"{s['composite_rms']:.3g} in {s['seconds']:.1f} s; "
           f"{sum(s['identifiable'].values())} of {len(s['identifiable'])} parameters determined by the curves. "
           "[identified_parameters.csv](glove/identified_parameters.csv) (paper's Table 3 layout). "
           "Glove assessment: [assessment.md](glove/assessment.md).", ""]
    out += [" ".join(f"![{p.stem}](glove/{p.name})" for p in sorted(g.glob("fit_*.png")))]
    return out + [""]


def _measurement(results: Path) -> list[str]:
    out = ["## Measurement side: virtual laboratory, transmissibility, OMA-ARMA", ""]
    v = results / "oma" / "verification" / "report.md"
    if v.exists():
        out += ["### OMA-ARMA against the FE modes that made the data", "", v.read_text().strip(), "",
                "![verification](oma/verification/stability.png)", ""]
    o = results / "oma" / "default"
    if not (o / "modes.csv").exists():
        return out if v.exists() else []
    modes = read_csv(o / "modes.csv")
    s = json.loads((o / "summary.json").read_text())
    out += ["### Six virtual subjects x three repetitions (`make lab`)", "",
            f"OMA-ARMA on {s['files']} simulated measurements (order 1..{s['settings']['p_max']}, "
            f"{s['seconds']:.0f} s): {len(modes)} modes found in at least half of the files. "
            "[modes.csv](oma/default/modes.csv), [stability diagram](oma/default/stability.png), "
            "[H1 curves](transmissibility/default/transmissibility.png), "
            "[resonances](transmissibility/default/resonances_summary.csv).", "",
            "![stability](oma/default/stability.png)", ""]
    return out


def _diagnosis(results: Path) -> list[str]:
    d = results / "diagnosis"
    t5 = d / "table5" / "report.json"
    if not t5.exists():
        return []
    r = json.loads(t5.read_text())
    out = ["## Diagnosis: residual -> the effect the model lacks", "",
           f"The paper's measured resonances (Table 5) from the fixed-shoulder model, frequency scatter "
           f"{100 * r['sigma']:.1f} % (from Table 5's two measured columns):", ""]
    for col, run in r["runs"].items():
        first = run["ranking"][0]
        out.append(f"- `{col}`: first step `{first[0]['candidate']}` (delta BIC {first[0]['delta_bic']:.0f}; next "
                   f"`{first[1]['candidate']}` {first[1]['delta_bic']:.0f}); matched within 5 %: "
                   f"{run['score_before']['matched_5pct']} before, {run['score_after']['matched_5pct']} after "
                   f"(precision {run['honest_score_before']['precision']:.2f} -> "
                   f"{run['honest_score_after']['precision']:.2f}; chance "
                   f"{run['honest_score_after']['chance_mean']:.1f}, "
                   f"p {format_p(run['honest_score_after']['p_chance'])}). "
                   f"Verdict: {run['verdict']}."
                   + (f" Next step: {run['next_step']['text']}." if run.get("next_step") else ""))
    out += ["", "Details: [table5/report.md](diagnosis/table5/report.md)."]
    loop = results / "fidelity" / "loop.json"
    if loop.exists() and json.loads(loop.read_text()).get("out_of_plane"):
        out += ["", "Both next steps named here were tested on the measured tables by the closed loop: soft tissue "
                "on the bone and out-of-plane motion; see \"Out-of-plane motion, tested on what the loop leaves\" "
                "above and [fidelity/loop.md](fidelity/loop.md)."]
    st = d / "study.json"
    if st.exists():
        s = json.loads(st.read_text())["summary"]
        out += ["", "Blind study on virtual-lab sets with an undeclared random effect "
                "([study.md](diagnosis/study.md)):",
                "", "| family | cases | library effects right | no-effect false claims | outside-library "
                "misattributed |", "|---|---:|---:|---:|---:|"]
        for fam, v in s.items():
            out.append(f"| {fam} | {v['cases']} | {v['right_effect_and_location']}/{v['with_library_effect']} | "
                       f"{v['no_effect_false_claims']}/{v['no_effect_cases']} | "
                       f"{v['outside_misattributed']}/{v['outside_cases']} |")
    return out + [""]


def _bench(results: Path) -> list[str]:
    files = sorted((results / "bench").glob("*.json"))
    if not files:
        return []
    out = ["## Benchmarks (`make bench`)", "", "| benchmark | baseline (s) | handarm (s) | speedup | max rel. error |",
           "|---|---:|---:|---:|---:|"]
    for f in files:
        b = json.loads(f.read_text())
        out.append(f"| {b['name']} | {b['baseline_s']:.1f} | {b['handarm_s']:.1f} | {b['speedup']:.1f}x | "
                   f"{b['max_rel_error']:.1e} |")
    return out + [""]


def _biodynamics(results: Path) -> list[str]:
    root = results / "biodynamics"
    models = sorted(p.parent.name for p in root.glob("*/impedance.json")) if root.exists() else []
    if not models:
        return []
    out = ["## Driving-point impedance and absorbed power (ISO 10068 quantities)", "",
           "The handle moves the palm (held) along z_h or y_h, or, for the FE arm, the grip along x_h (the same "
           "slab out of plane, `handarm.fem.plate`); impedance Z = F / v at the contact, modal solver "
           "(checked against direct solves in the tests). Absorbed power per unit rms handle acceleration along z_h, "
           "per segment; its sum equals the driving-point input power (identity error in the last column). "
           "Reference: GOST 12.4.094-88 Table 23 (y_h, elbow 90 deg, grip 50 N, push 25 N), one-third-octave "
           "values 5-200 Hz compared inside the computed 10-500 Hz; its band is printed at 5, 80 and 200 Hz only. "
           "Beside each rms error, the best constant's (the reference's own spread): a model below it tells "
           "the curve's shape.", "",
           "| model | Z along z_h at 16 / 80 / 250 Hz (modulus, N s/m) | Z along y_h at 16 / 80 / 250 Hz | Z along "
           "x_h at 16 / 80 / 250 Hz | reference (y_h): in band, rms dB, rms deg | most power absorbed in | "
           "identity |", "|---|---|---|---|---|---|---:|"]
    for m in models:
        imp = json.loads((root / m / "impedance.json").read_text())
        pw = json.loads((root / m / "power.json").read_text()) if (root / m / "power.json").exists() else {}
        at = {(r["axis"], r["nominal_hz"]): r["modulus_ns_per_m"] for r in imp["third_octave"]}
        cells = [" / ".join(f"{at[(a, f)]:.0f}" for f in (16.0, 80.0, 250.0)) if (a, 16.0) in at else "-"
                 for a in ("z", "y", "x")]
        r = imp.get("reference")
        ref = (f"{r['inside_band']} of {r['n_with_band']}, {r['rms_error_db']:.1f} dB, {r['rms_error_deg']:.0f} deg"
               f" (constant: {r['constant_rms_error_db']:.1f} dB, {r['constant_rms_error_deg']:.0f} deg)" if r else "-")
        share = pw.get("power_share", {})
        top = ", ".join(f"{k} {100 * v:.0f} %" for k, v in sorted(share.items(), key=lambda kv: -kv[1])[:2])
        ident = f"{pw['identity_rel_error']:.0e}" if pw else "-"
        out.append(f"| [{m}](biodynamics/{m}/impedance.png) | {cells[0]} | {cells[1]} | {cells[2]} | {ref} | "
                   f"{top or '-'} | {ident} |")
    peaks = {m: json.loads((root / m / "impedance.json").read_text()).get("modulus_peaks_hz", {}).get("x")
             for m in models}
    peaks = {m: v for m, v in peaks.items() if v is not None}
    if peaks:
        out += ["", "Where |Z| along x_h peaks (Hz): " + "; ".join(
            f"{m} {', '.join(f'{x:g}' for x in v) or 'nowhere in the band'}" for m, v in peaks.items())
            + ". Aldien et al. (Ind. Health 43, 495, 2005; 7 males, elbow at 90 and 180 deg, grip 10-50 N) report "
            "the measured x_h impedance peaking near 25 and 150 Hz (from the abstract; no curve to score)."]
    out += ["", "Frequency of the maximum of the weighting derived from each segment's absorbed power (W = "
            "sqrt(P / P_max): a unit weighted acceleration dissipates the same power at every frequency), beside "
            "Wh's; and A(8) for 4 h of a flat spectrum (1 m/s^2 rms in every one-third-octave band 10-500 Hz):", "",
            "| model | Wh max | segment weighting maxima (Hz) | A(8) Wh | A(8) by segment weighting (m/s^2) |",
            "|---|---:|---|---:|---|"]
    for m in models:
        if not (root / m / "power.json").exists():
            continue
        pw = json.loads((root / m / "power.json").read_text())
        mx = pw["weighting_maximum_hz"]
        seg = ", ".join(f"{k[:-6]} {v:.0f}" for k, v in mx.items() if k.endswith("_power"))
        a8 = {e["weighting"]: e["a8_ms2"] for e in pw["exposure"]}
        segs = ", ".join(f"{k[:-6]} {v:.2f}" for k, v in a8.items() if k.endswith("_power"))
        out.append(f"| [{m}](biodynamics/{m}/weightings.png) | {mx['wh']:.1f} Hz | {seg} | {a8['wh']:.2f} | "
                   f"{segs} |")
    return out + [""]


def extra_sections(results: Path) -> list[list[str]]:
    """Sections for steps beyond the modal analysis, in pipeline order."""
    return [s for s in (_calibration(results), _harmonic(results), _glove(results), _measurement(results),
                               _diagnosis(results), _biodynamics(results), _bench(results)) if s]
