"""Pipeline steps of model-discrepancy diagnosis: ``handarm diagnose DATA --model fe|glove`` and the paper's
Table 5 run. Reads measurement files only (never a ground-truth file; ``tests/test_diagnosis.py`` checks it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from handarm.analysis import measurement as mio
from handarm.analysis.diagnosis import Diagnosis, diagnose, observe
from handarm.analysis.measurement_steps import measurement_files
from handarm.errors import DataFileError, ParameterError
from handarm.io import atomic_path, write_json, write_text

MODELS = ("fe", "glove")


def read_set(data: str | Path) -> list[mio.Measurement]:
    """Every measurement file of a folder (or its ``measurements/`` subfolder)."""
    return [mio.read(p) for p in measurement_files(data)]


def fe_family_for(meta: dict, *, mesh_size: float = 0.012, params=None, condition: str = "shoulder_motion",
                  work_dir: str | Path | None = None, f_basis: float = 1500.0):
    """The FE family of the measured subject: its anthropometry from the files' metadata (``anthropometry``),
    else the mean subject of Table 1."""

    from handarm.analysis.diagnosis_models import FEFamily
    from handarm.fem.materials import default_parameters
    from handarm.fem.model import ArmModel
    from handarm.fem.reduced import BasisData
    from handarm.geometry.anthropometry import subject

    dims = meta.get("anthropometry") or {}
    subj = subject("mean")
    try:
        subj = subj.replace(name=str(meta.get("subject", "measured")), **{k: float(v) for k, v in dims.items()})
    except TypeError as exc:
        raise DataFileError("anthropometry", f"metadata has an unknown dimension ({exc})") from None
    model = ArmModel.of_subject(subj, mesh_size=mesh_size, work_dir=work_dir)
    params = params or default_parameters()
    return FEFamily(model, params, condition, data=BasisData(model, params, condition, f_basis=f_basis))


def family_for(model: str, meta: dict, **kw):
    if model not in MODELS:
        raise ParameterError("model", f"unknown model family {model!r}; known: {', '.join(MODELS)}")
    if model == "glove":
        from handarm.analysis.diagnosis_models import GloveFamily

        return GloveFamily()
    return fe_family_for(meta, **kw)


def run(data: str | Path, model: str = "fe", *, family=None, fmax: float = 500.0, nperseg: int = 8192,
        progress: bool = True, **kw) -> tuple[Diagnosis, object]:
    """Read a measurement set, build (or take) the model family, diagnose."""
    ms = read_set(data)
    family = family or family_for(model, ms[0].meta, **kw)
    obs = observe(ms, channels=family.channels, fmax=fmax, nperseg=nperseg)
    return diagnose(obs, family, progress=progress), family


def to_json(d: Diagnosis, family) -> dict:
    n = d.observation.n_data
    return {"family": d.family, "verdict": d.verdict, "explained": d.explained, "claimed": d.claimed,
            "error_before": d.error_before, "error_after": d.error_after,
            # the model error in excess of noise, in units of the noise: sqrt(max(chi2 / n - 1, 0))
            "excess_before": float(np.sqrt(max(d.base.chi2 / n - 1, 0.0))),
            "excess_after": float(np.sqrt(max(d.final.chi2 / n - 1, 0.0))),
            "base": {"chi2_per_datum": d.base.chi2 / d.observation.n_data, "p_noise": d.base.p_noise,
                     "bic": d.base.bic, "parameters": family_base(family, d.base.base_x)},
            "final": {"chi2_per_datum": d.final.chi2 / d.observation.n_data, "p_noise": d.final.p_noise,
                      "bic": d.final.bic},
            "unmatched_resonances_before": unmatched_resonances(d, d.base),
            "unmatched_resonances_after": unmatched_resonances(d, d.final),
            "steps": d.steps, "ranking": d.ranking, "residual_before": d.residual_before,
            "residual_after": d.residual_after, "n_repetitions": d.observation.n_reps,
            "kappa": d.observation.kappa, "n_data": d.observation.n_data, "seconds": d.seconds}


def unmatched_resonances(d: Diagnosis, fit=None, tol: float = 0.05) -> list[dict]:
    """Per channel: resonances (peaks of |T|, :func:`find_resonances`) of the measured mean curve with no model
    peak within ``tol``, and model peaks with no measured partner."""
    from handarm.analysis.resonances import find_resonances, match_frequencies

    o, fit = d.observation, fit or d.base
    rows = []
    for i, ch in enumerate(o.channels):
        meas = [r.frequency_hz for r in find_resonances(o.f_hz, np.abs(o.H[:, i]), min_prominence=0.02)]
        mod = [r.frequency_hz for r in find_resonances(o.f_hz, np.abs(fit.predicted[:, i]), min_prominence=0.02)]
        m = match_frequencies(mod or [1e9], meas or [1e9], tolerance=tol)
        rows.append({"channel": ch, "measured_peaks_hz": [round(x, 2) for x in meas],
                     "measured_without_model_partner_hz": [round(x, 2) for x in m.measured_unmatched if x < 1e8],
                     "model_without_measured_partner_hz": [round(x, 2) for x in m.model_unmatched if x < 1e8]})
    return rows


def family_base(family, x) -> dict:
    names = {"fe": ("rayleigh_alpha", "rayleigh_beta", "gain"),
             "glove": ("arm_stiffness_factor", "arm_damping_factor", "gain")}[family.name]
    return {n: float(v) for n, v in zip(names, np.exp(x))}


def markdown(d: Diagnosis, family, title: str = "Diagnosis") -> str:
    o = d.observation
    lines = [f"# {title}", "", f"**Verdict: {d.verdict}.**", "",
             f"Model family `{d.family}`; {o.n_reps} repetitions, {len(o.channels)} channels, "
             f"{o.f_hz[0]:.1f}-{o.f_hz[-1]:.0f} Hz at {o.df_hz:.2f} Hz ({o.n_data} real data, bin correlation "
             f"kappa = {o.kappa:.2f}). Noise from the coherence, checked against the repetitions' scatter "
             f"(scatter / coherence-predicted variance = {o.scatter_ratio:.2f}; the larger is used); the residual "
             "test is an F test at 1 %; evidence is BIC (an effect is added when it lowers BIC by more than 10).",
             "",
             "## Residual of the fitted base model", "",
             f"chi2 per datum {d.base.chi2 / o.n_data:.3g} (1 = noise), p = {d.base.p_noise:.3g}; base "
             "parameters: " + ", ".join(f"{k} {v:.4g}" for k, v in family_base(family, d.base.base_x).items()),
             "", "| channel | band (Hz) | mean square / noise | p (noise) | rel. error |", "|---|---|---:|---:|---:|"]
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
        lines += [f"Step {i}: best candidate `{s['candidate']}`, delta BIC {s['delta_bic']:.1f} "
                  f"({'accepted' if s['accepted'] else 'not enough evidence'}); residual p before "
                  f"{s['p_noise_before']:.2g}, after {s['p_noise_after']:.2g}.", "",
                  "| candidate | delta BIC | p (noise) after | rel. error after | parameters |",
                  "|---|---:|---:|---:|---|"]
        for row in table[:8]:
            par = ", ".join(f"{k} {v:.4g}" for k, v in row["parameters"].items()
                            if k != "effect" and isinstance(v, float))
            lines.append(f"| {row['candidate']} | {row['delta_bic']:.1f} | {row['p_noise']:.2g} | "
                         f"{100 * row['error_all']:.2f} % | {par} |")
        lines.append("")
    lines += ["## Error before and after", "", "| quantity | before | after |", "|---|---:|---:|"]
    for k in d.error_before:
        lines.append(f"| {k} | {100 * d.error_before[k]:.2f} % | {100 * d.error_after[k]:.2f} % |")
    if d.claimed:
        lines += ["", "Claimed effects (value, one-sigma):", ""]
        for c in d.claimed:
            lines.append("- " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                                          for k, v in c.items() if v is not None))
    lines += ["", f"({d.seconds:.0f} s.)"]
    return "\n".join(lines) + "\n"


def figure(d: Diagnosis, family, path: str | Path) -> Path:
    """Measured |T| per channel with the base model and the final model (after the claimed effects)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    o = d.observation
    n = len(o.channels)
    fig, axes = plt.subplots((n + 1) // 2, 2, figsize=(10, 2.4 * ((n + 1) // 2)), sharex=True, squeeze=False)
    for i, ch in enumerate(o.channels):
        ax = axes.flat[i]
        ax.loglog(o.f_hz, np.abs(o.H[:, i]), ".", ms=2, color="0.3", label="measured (mean)")
        ax.loglog(o.f_hz, np.abs(d.base.predicted[:, i]), lw=1.2, label="base model")
        if d.claimed:
            ax.loglog(o.f_hz, np.abs(d.final.predicted[:, i]), lw=1.2, ls="--", label="with claimed effects")
        ax.set_title(ch, fontsize=9)
        ax.set_ylabel("|T|")
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("frequency (Hz)")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(d.verdict[:110], fontsize=9)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return Path(path)


def diagnose_step(data: str | Path, out_dir: str | Path, *, model: str = "fe", **kw) -> dict:
    """``handarm diagnose``: ``report.md``, ``report.json`` and ``fit.png`` in ``out_dir``."""
    d, family = run(data, model, **kw)
    out_dir = Path(out_dir)
    js = to_json(d, family)
    figure(d, family, out_dir / "fit.png")
    write_json(out_dir / "report.json", js)
    name = Path(data).resolve()
    name = name.parent.name if name.name == "measurements" else name.name
    write_text(out_dir / "report.md", markdown(d, family, f"Diagnosis of {name} ({model} model)"))
    return js


def table5_sigma() -> tuple[float, int]:
    """Scatter of a measured resonance frequency from Table 5's two measured columns (transmissibility and
    OMA-ARMA rows that report the same resonance): robust standard deviation (1.4826 MAD) of their relative
    difference over sqrt(2), floored at 2 %."""
    from handarm.io import read_data_csv

    rows = read_data_csv("table5_resonance_comparison.csv")
    d = np.array([(float(r["oma_arma_hz"]) - float(r["measured_transmissibility_hz"]))
                  / float(r["measured_transmissibility_hz"]) for r in rows
                  if r["oma_arma_hz"] and r["measured_transmissibility_hz"]])
    mad = 1.4826 * np.median(np.abs(d - np.median(d)))
    return float(max(mad / np.sqrt(2), 0.02)), int(d.size)


def table5_step(mesh: str | Path = "results/mesh/arm.msh", out_dir: str | Path = "results/diagnosis/table5", *,
                params=None, f_basis: float = 800.0) -> dict:
    """Frequency-only diagnosis of the paper's measured resonances (Table 5) from the fixed-shoulder model."""
    from handarm.analysis.calibration import table5_targets
    from handarm.analysis.diagnosis import diagnose_frequencies
    from handarm.analysis.diagnosis_models import FEFamily
    from handarm.fem.materials import default_parameters
    from handarm.fem.model import ArmModel
    from handarm.fem.reduced import BasisData

    model = ArmModel(mesh)
    params = params or default_parameters()
    family = FEFamily(model, params, "fixed_shoulder", data=BasisData(model, params, "fixed_shoulder",
                                                                     f_basis=f_basis))
    sigma, n_pairs = table5_sigma()
    out = {"sigma": sigma, "sigma_from_pairs": n_pairs, "runs": {}}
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
    for column in ("measured_transmissibility_hz", "oma_arma_hz"):
        targets = table5_targets(column)
        d = diagnose_frequencies(targets, family, sigma=sigma)
        out["runs"][column] = {"verdict": d.verdict, "claimed": d.claimed, "steps": d.steps,
                               "score_before": d.score_before, "score_after": d.score_after,
                               "ranking": d.ranking, "base_frequencies_hz": d.base_frequencies.tolist(),
                               "final_frequencies_hz": d.final_frequencies.tolist()}
        sb, sa = d.score_before, d.score_after
        lines += [f"## Targets `{column}` ({targets.size} frequencies)", "", f"**{d.verdict}.**", "",
                  "| | matched within 5 % | within 10 % | RMS rel. error (unmatched = 10 %) | model modes without "
                  "partner |", "|---|---:|---:|---:|---:|",
                  f"| before (fixed shoulder) | {sb['matched_5pct']} | {sb['matched_within_tolerance']} | "
                  f"{100 * sb['rms_relative_error']:.1f} % | {sb['model_unmatched']} |",
                  f"| after | {sa['matched_5pct']} | {sa['matched_within_tolerance']} | "
                  f"{100 * sa['rms_relative_error']:.1f} % | {sa['model_unmatched']} |", "",
                  "| step | candidate ranking (delta BIC, parameter) |", "|---|---|"]
        for i, table in enumerate(d.ranking, 1):
            cells = "; ".join(f"`{r['candidate']}` {r['delta_bic']:.1f} ("
                              + ", ".join(f"{k} {v:.3g}" for k, v in r["parameters"].items()
                                          if isinstance(v, float)) + ")" for r in table[:6])
            lines.append(f"| {i} | {cells} |")
        lines.append("")
    write_json(Path(out_dir) / "report.json", out)
    write_text(Path(out_dir) / "report.md", "\n".join(lines) + "\n")
    return out
