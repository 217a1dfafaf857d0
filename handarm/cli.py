"""``handarm``: one console script, one subcommand per pipeline step (``handarm <step> --help``).

The subcommands are a table (:data:`COMMANDS`): each names its arguments and one function that calls one step of
:mod:`handarm.steps` and prints a line of what it wrote. Steps are imported only when their command runs.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from handarm.analysis.scoring import score_line
from handarm.core.errors import HandarmError, ParameterError
from handarm.fem import solutions
from handarm.fem.conditions import CONDITIONS
from handarm.geometry.arm import CONVERGENCE_SIZES, MESH_SIZE, STUDY_MESH_SIZE

MESH = "results/mesh/arm.msh"
PARAMS_HELP = "material parameter TOML (default: the Table 2 set `paper_bones`)"


def arg(*flags: str, **kw) -> tuple[tuple[str, ...], dict]:
    return flags, kw


@dataclass(frozen=True)
class Command:
    name: str
    help: str
    run: Callable[[argparse.Namespace], None]
    args: tuple = ()


def _name(path: str) -> str:
    p = Path(path).resolve()
    return (p.parent.name if p.name == "measurements" else p.name) or "data"


def _mesh(a):
    from handarm.steps.mesh import mesh_step

    print(mesh_step(a.out, subject=a.subject, elbow_angle_deg=a.elbow_angle, mesh_size=a.mesh_size))


def _convergence(a):
    from handarm.steps.convergence import convergence_step

    s = convergence_step(a.out, sizes=a.sizes, params=a.params)
    print(f"first 10 frequencies, largest change from the finest mesh: {s['largest_change_percent']} % -> {a.out}")


def _fidelity(a):
    from handarm.steps.fidelity import fidelity_step

    out = fidelity_step(a.mesh, a.out, params=a.params, variants_dir=a.variants)
    for v, d in out["variants"].items():
        print(score_line(f"{v}, Table 4", d["table4"]))


def _fidelity_loop(a):
    from handarm.steps.fidelity_loop import fidelity_loop_step

    for x in fidelity_loop_step(a.out, params=a.params).splits:
        print(score_line(f"{x.split} (fit {x.fit}, held out {x.score_on})", x.held_out_after))


def _fidelity_observed(a):
    from handarm.steps.fidelity_observed import TARGETS, observed_step

    out = observed_step(a.variants, a.out)
    for r in out["variants"]:
        for col, label in TARGETS:
            x = r["scores"][col]
            print(f"{r['variant']} on {label} ({'in' if x['in_sample'] else 'out of'} sample): "
                  f"{x['matched_mean']:.1f} +- {x['matched_sd']:.1f} of {x['n_measured']}, "
                  f"precision {x['precision_mean']:.2f}, chance {x['chance_mean']:.1f}")


def _study(a):
    from handarm.steps.study import study_step

    s = study_step(a.study, a.out, scheduler=a.scheduler, workers=a.workers)
    print(f"study {s['name']}: {s['samples']} samples ({s['computed_now']} computed, {s['reused']} from the store, "
          f"{s['failed']} failed) in {s['seconds']:.1f} s -> {Path(a.out) / s['name']}")


def _calibrate(a):
    from handarm.steps.calibrate import calibration_step

    s = calibration_step(a.mesh, a.out, targets=a.targets)
    for k, v in s["scores"].items():
        print(score_line(k, v))


def _modal(a):
    from handarm.steps.modal import modal_step

    t = modal_step(a.mesh, a.out, params=a.params, n_modes=a.n_modes, variant=a.variant)
    print(", ".join(f"{k}={v:.2f}" if isinstance(v, float) else f"{k}={v}" for k, v in t.items()))


def _images(a):
    from handarm.steps.modal import images_step

    print("\n".join(str(p) for p in images_step(a.modal, n_images=a.n_images)))


def _harmonic(a):
    from handarm.steps.harmonic import harmonic_step

    r = harmonic_step(a.mesh, a.out, params=a.params, fmin=a.band[0], fmax=a.band[1], n=a.n, variant=a.variant)
    for k, v in r["scores"].items():
        print(score_line(k, v))


def _glove(a):
    from handarm.steps import glove

    if a.action == "model":
        print(glove.model_figure(f"{a.out}/model.png"))
    elif a.action == "fit":
        s = glove.fit_step(a.out, targets=a.targets, seed=a.seed, pop_size=a.pop_size, n_gen=a.n_gen)
        print(f"composite RMS {s['composite_rms']:.3g} (PSO alone {s['composite_rms_pso']:.3g}), {s['seconds']:.1f} s")
    else:
        print(glove.assess_step(a.out))


def _simulate(a):
    from handarm.lab.effects import effects_from_json
    from handarm.steps.lab import simulate_step

    ds = simulate_step(a.out, effects=effects_from_json(a.effects) if a.effects else [], params=a.params,
                       variant=a.variant,
                       n_subjects=a.subjects, n_reps=a.reps, duration_s=a.duration, seed=a.seed, snr_db=a.snr,
                       workers=a.workers, scheduler=a.scheduler)
    print(f"{len(ds.files)} measurements in {ds.directory / 'measurements'}")


def _transmissibility(a):
    from handarm.steps.measurement import transmissibility_step

    print(transmissibility_step(a.data, a.out or f"results/transmissibility/{_name(a.data)}"))


def _oma(a):
    from handarm.analysis.measurement.oma import OMASettings
    from handarm.steps.measurement import oma_lines, oma_step

    methods = ("arma", "ssi-cov") if a.method == "both" else (a.method,)
    settings = OMASettings(fmin=a.fmin, fmax=a.fmax, decimate=a.decimate, fs_target=a.fs_target, p_max=a.order)
    out = a.out or f"results/oma/{_name(a.data)}"
    s = oma_step(a.data, out, settings=settings, channels=a.channels, methods=methods, rep_tol=a.rep_tol,
                 subject_tol=a.subject_tol)
    print(oma_lines(s), f"-> {out}", sep="\n")
    sys.stderr.write("".join(f"warning: {w}\n" for w in s["warnings"]))


def _oma_check(a):
    from handarm.steps.lab import oma_check_step

    s = oma_check_step(a.out, params=a.params, noise=a.noise, duration_s=a.duration, p_max=a.order or None,
                       method=a.method)
    print({k: s[k] for k in ("visible", "visible_found", "separated_visible", "separated_visible_found",
                             "criterion_met", "separated_criterion_met")} | {"spurious": len(s["spurious"])})


def _diagnose(a):
    from handarm.analysis.diagnosis import DiagnosisSettings
    from handarm.steps.diagnose import diagnose_parameters_arg, diagnose_step

    if a.model == "glove" and a.params:
        raise ParameterError("params", "the glove-arm model has no material parameter set; --params is for --model fe")
    out = a.out or str(Path("results/diagnosis") / _name(a.data))
    kw = {} if a.model == "glove" else {"mesh_size": a.mesh_size, "condition": a.condition,
                                         **diagnose_parameters_arg(a.params)}
    workers = a.workers if a.workers is not None else min(2, os.cpu_count() or 1)
    js = diagnose_step(a.data, out, model=a.model, settings=DiagnosisSettings(workers=workers), **kw)
    if "parameter_set" in js:
        print(f"parameter set {js['parameter_set']['name']}: {js['parameter_set']['source']}")
    print(js["verdict"])
    print(f"error before {100 * js['error_before']['all']:.2f} %, after {100 * js['error_after']['all']:.2f} % "
          f"-> {out}/report.md")


def _diagnose_table5(a):
    from handarm.fem.materials import resolve_parameters
    from handarm.steps.diagnose import table5_step

    out = table5_step(a.mesh, a.out, params=resolve_parameters(a.params))
    for col, run in out["runs"].items():
        print(f"{col}: {run['verdict']}")


def _diagnose_study(a):
    from handarm.steps.lab import diagnose_study_step

    s = diagnose_study_step(a.out, n_fe=a.fe_cases, n_glove=a.glove_cases, seed=a.seed, mesh_size=a.mesh_size,
                            workers=a.workers, scheduler=a.scheduler)
    for fam, v in s.items():
        print(f"{fam}: {v['right_effect_and_location']}/{v['with_library_effect']} right, "
              f"{v['no_effect_false_claims']}/{v['no_effect_cases']} false claims, "
              f"{v['outside_misattributed']}/{v['outside_cases']} outside-library misattributed")


def _impedance(a):
    from handarm.steps.biodynamics import impedance_step

    s = impedance_step(a.out, model=a.model, mesh=a.mesh, params=a.params, subject=a.subject,
                       mesh_size=a.mesh_size, reference=a.reference, reference_axis=a.reference_axis)
    at = {r["nominal_hz"]: r["modulus_ns_per_m"] for r in s["third_octave"] if r["axis"] == "z"}
    print(f"{a.model}: |Z| along z_h {at[16.0]:.0f} / {at[80.0]:.0f} / {at[250.0]:.0f} N s/m at 16 / 80 / 250 Hz"
          f" ({s['seconds']:.1f} s) -> {a.out}/{a.model}")
    if "reference" in s:
        r = s["reference"]
        print(f"reference {r['file']} ({r['axis']}_h): {r['inside_band']} of {r['n_with_band']} banded values "
              f"inside, rms error {r['rms_error_db']:.1f} dB, {r['rms_error_deg']:.0f} deg")


def _power(a):
    from handarm.steps.biodynamics import power_step

    s = power_step(a.out, model=a.model, signal=a.signal, channel=a.channel, hours=a.hours)
    top = max(s["power_share"], key=s["power_share"].get)
    a8 = {r["weighting"]: r["a8_ms2"] for r in s["exposure"]}
    print(f"{a.model}: most power absorbed in the {top} ({100 * s['power_share'][top]:.0f} %); A(8) Wh "
          f"{a8['wh']:.2f} m/s^2; power identity to {s['identity_rel_error']:.1e} -> {a.out}/{a.model}")


def _report(a):
    from handarm.steps.report import write_report

    print(write_report(a.results))


def _impedance_fit(a):
    from handarm.steps.impedance_fit import impedance_fit_step

    print(impedance_fit_step(a.results, params=a.params, mesh_size=a.mesh_size)["summary"])


def _deps(a):
    from handarm.steps.deps import deps_step

    print(deps_step(a.out))


_mesh_arg, _params_arg = arg("--mesh", default=MESH), arg("--params", default=None, help=PARAMS_HELP)
_study_mesh_arg = arg("--mesh-size", type=float, default=STUDY_MESH_SIZE)
_variant_arg = arg("--variant", default=None, help="a model variant file (e.g. results/fidelity/variants/*.toml) "
                   "instead of --params: its support, hand-handle contact, parameters and sensor masses")
_workers_arg = arg("--workers", type=int, default=None, help="local dask worker processes (default: the CPU count; "
                   "1 runs in this process where the step allows)")
_scheduler_arg = arg("--scheduler", default=None, help="address of a running dask scheduler, e.g. tcp://host:8786 "
                     "(default: a LocalCluster on this machine)")

COMMANDS = (
    Command("mesh", "build the gmsh mesh of a subject's hand-arm from the anthropometric table", _mesh, (
        arg("--subject", default="mean", help="mean | low | high (Table 1) or a TOML file of measurements"),
        arg("--elbow-angle", type=float, default=180.0, help="included elbow angle in deg, 90..180"),
        arg("--mesh-size", type=float, default=MESH_SIZE, help="element size in the limb (m)"),
        arg("--out", default=MESH, help="output .msh (a .json with the layout beside it)"))),
    Command("convergence", "mesh convergence of the first 10 frequencies (mean subject, both conditions)",
            _convergence, (arg("--sizes", type=float, nargs="+", default=list(CONVERGENCE_SIZES)),
                           _params_arg, arg("--out", default="results/verification"))),
    Command("calibrate", "update trunk and muscle properties to measured frequencies (Table 5)", _calibrate, (
        _mesh_arg, arg("--targets", default=None, help="CSV with a frequency_hz column (default: Table 5 OMA-ARMA)"),
        arg("--out", default="results/calibration"))),
    Command("modal", "first modes for fixed_shoulder and shoulder_motion, Table 3 comparison", _modal, (
        _mesh_arg, _params_arg, _variant_arg, arg("--n-modes", type=int, default=20),
        arg("--out", default="results/modal"))),
    Command("images", "off-screen PNGs of the first modes of each condition, in plane and out of plane", _images, (
        arg("--modal", default="results/modal"), arg("--n-images", type=int, default=8))),
    Command("harmonic", "50 N harmonic response at X1-X4, resonances, Tables 4/5, Wh weighting", _harmonic, (
        _mesh_arg, _params_arg, _variant_arg,
        arg("--band", type=float, nargs=2, default=(1.0, 500.0), metavar=("FMIN", "FMAX")),
        arg("--n", type=int, default=1000, help="log-spaced frequencies before peak refinement"),
        arg("--out", default="results/harmonic"))),
    Command("glove", "glove-hand-arm lumped model: topology figure, PSO identification, assessment", _glove, (
        arg("action", choices=["model", "fit", "assess"]),
        arg("--targets", default=None, help="CSV: frequency_hz and one |T| column per location "
            "(default: synthetic curves from the paper's Table 3 values with 2 %% noise)"),
        arg("--seed", type=int, default=1), arg("--pop-size", type=int, default=50),
        arg("--n-gen", type=int, default=300), arg("--out", default="results/glove"))),
    Command("simulate", "virtual laboratory: simulated handle-driven measurements on the FE model", _simulate, (
        arg("--out", default="results/virtual_lab/default"), arg("--subjects", type=int, default=6),
        arg("--reps", type=int, default=3), arg("--duration", type=float, default=30.0, help="seconds per record"),
        arg("--snr", type=float, default=40.0, help="sensor signal-to-noise ratio (dB)"),
        arg("--seed", type=int, default=0), _params_arg, _variant_arg,
        arg("--effects", default=None, help='JSON list, e.g. \'[{"kind": "point_mass", "location": '
            '"elbow", "value": 0.05}]\''), _workers_arg, _scheduler_arg)),
    Command("transmissibility", "H1 transmissibility and resonances of a measurement folder", _transmissibility,
            (arg("data"), arg("--out", default=None))),
    Command("oma", "output-only modal analysis (OMA-ARMA, SSI-cov) of any measured structure", _oma, (
        arg("data", help="a measurement file or a folder of them (repetitions, subjects)"),
        arg("--channels", nargs="+", default=None, help="response channels, names or globs (default: every "
            "channel but the input handle.* and the file's 'inputs')"),
        arg("--method", choices=("arma", "ssi-cov", "both"), default="arma",
            help="arma: the first paper's OMA-ARMA; ssi-cov: pyOMA-2's covariance SSI; both: both + comparison.csv"),
        arg("--fmin", type=float, default=None, help="lowest mode frequency, Hz (default 20 cycles of the record)"),
        arg("--fmax", type=float, default=None, help="highest mode frequency, Hz (default 0.4 fs)"),
        arg("--decimate", type=int, default=None, help="decimation factor (default: largest with fs/q >= 2.5 fmax; "
            "1: none); zero-phase FIR anti-alias filter"),
        arg("--fs-target", type=float, default=None, help="decimate to the rate nearest this (Hz) instead"),
        arg("--order", type=int, default=None, help="largest model order (default: 1.25 x the order that "
            "minimises Schwarz's BIC, at least 20; the paper used 220: 'The model order' in "
            "analysis/measurement/oma.py)"),
        arg("--rep-tol", type=float, default=0.02, help="relative tolerance grouping a subject's repetitions"),
        arg("--subject-tol", type=float, default=0.10, help="relative tolerance grouping subjects' modes"),
        arg("--out", default=None, help="output folder (default results/oma/<name of the data>)"))),
    Command("oma-check", "OMA-ARMA on FE virtual-lab data scored against the FE modes (lab side)", _oma_check, (
        arg("--out", default="results/oma/verification"),
        arg("--noise", type=float, default=0.05, help="sensor noise, relative rms"),
        arg("--duration", type=float, default=60.0, help="seconds of record"),
        arg("--order", type=int, default=60, help="largest order (0: the BIC rule of handarm oma)"),
        arg("--method", choices=("arma", "ssi-cov"), default="arma"), _params_arg)),
    Command("fidelity-loop", "the closed loop on the measured tables: fit on one, score on another, leave one "
            "location out; writes the accepted variants", _fidelity_loop,
            (_params_arg, arg("--out", default="results/fidelity"))),
    Command("fidelity-observed", "the loop's variants observed as the subjects were (OMA-ARMA on virtual-lab "
            "records), scored on Table 5's two columns", _fidelity_observed,
            (arg("--variants", default="results/fidelity/variants", help="folder of variant files"),
             arg("--out", default="results/fidelity"))),
    Command("study", "sensitivity, uncertainty or population study on dask.distributed (resumable)", _study, (
        arg("study", help="study TOML file (model, inputs and their distributions, design)"),
        _scheduler_arg, _workers_arg,
        arg("--out", default="results/studies", help="parent folder; the study writes <out>/<name>/"))),
    Command("fidelity", "model resonances as the experiment counts them, scored against Tables 4 and 5 with "
            "precision and chance level", _fidelity,
            (_mesh_arg, _params_arg, arg("--variants", default=None, help="folder of variant files to score too "
                                         "(e.g. results/fidelity/variants, written by fidelity-loop)"),
             arg("--out", default="results/fidelity"))),
    Command("diagnose", "model-discrepancy diagnosis of a measurement folder: residual -> effect", _diagnose, (
        arg("data", help="folder of measurement files (repetitions of one subject), or its parent"),
        arg("--model", choices=("fe", "glove"), default="fe"),
        arg("--condition", choices=CONDITIONS, default="shoulder_motion", help="FE base model's condition"),
        arg("--params", default=None, help="material parameter TOML, or `default` for the Table 2 set (default: "
            "results/calibration/parameters.toml when it exists, else the Table 2 set)"),
        _study_mesh_arg,
        arg("--workers", type=int, default=None, help="processes fitting a step's candidates (default: 2, or 1 "
            "on a one-core machine)"),
        arg("--out", default=None, help="default results/diagnosis/<data folder name>"))),
    Command("diagnose-table5", "frequency-only diagnosis of Table 5 from the fixed-shoulder model",
            _diagnose_table5, (_mesh_arg, _params_arg, arg("--out", default="results/diagnosis/table5"))),
    Command("diagnose-study", "blind diagnosis of virtual-lab sets with random undeclared effects",
            _diagnose_study, (arg("--out", default="results/diagnosis"), arg("--fe-cases", type=int, default=48),
                              arg("--glove-cases", type=int, default=32), arg("--seed", type=int, default=7),
                              _study_mesh_arg, _workers_arg, _scheduler_arg)),
    Command("impedance", "driving-point impedance and apparent mass (ISO 10068 quantities) of one model",
            _impedance, (arg("--model", required=True, help="fe_<condition>_elbow<angle> | glove_bare | glove_air1"),
                         _mesh_arg, _params_arg, arg("--subject", default="mean", help="FE models: mean | low | "
                                                      "high or a TOML file (the mesh is used when it matches)"),
                         arg("--mesh-size", type=float, default=MESH_SIZE, help="FE mesh size when meshing"),
                         arg("--reference", default=None, help="CSV: frequency_hz, modulus, phase_deg[, lower, "
                             "upper]; drawn and scored"),
                         arg("--reference-axis", choices=("z", "y"), default="y"),
                         arg("--out", default="results/biodynamics"))),
    Command("power", "absorbed power per segment, derived weightings and A(8) exposures (after impedance)",
            _power, (arg("--model", required=True), arg("--signal", default=None, help="measurement file whose "
                     "handle channel is the exposure signal (default: flat one-third-octave spectrum)"),
                     arg("--channel", default="handle.z"), arg("--hours", type=float, default=4.0,
                     help="daily exposure time (h)"), arg("--out", default="results/biodynamics"))),
    Command("report", "write results/REPORT.md from the tables the other steps wrote", _report,
            (arg("--results", default="results"),)),
    Command("impedance-fit", "the FE arm through the hand-handle interface, fitted on ISO 10068 and Table 4, "
            "scored on the other", _impedance_fit, (_params_arg, _study_mesh_arg, arg("--results", default="results"))),
    Command("deps", "write each command's make prerequisites, derived from its step's imports", _deps,
            (arg("--out", default=".deps.mk"),)),
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="handarm", description=__doc__)
    parser.add_argument("--cache", metavar="DIR", help="stored eigensolutions, shared by every step and run "
                        "(default $HANDARM_CACHE, else results/cache; 'off': solve each time); delete at will")
    sub = parser.add_subparsers(dest="command", required=True)
    for c in COMMANDS:
        p = sub.add_parser(c.name, help=c.help)
        for flags, kw in c.args:
            p.add_argument(*flags, **kw)
        p.set_defaults(func=c.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    os.environ[solutions.ENV] = args.cache or os.environ.get(solutions.ENV) or "results/cache"
    try:
        args.func(args)
    except HandarmError as exc:
        print(f"handarm {args.command}: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
