"""``handarm``: one console script, one subcommand per pipeline step (``handarm <step> --help``)."""

from __future__ import annotations

import argparse
import sys

from handarm.errors import HandarmError


def _diagnose(a: argparse.Namespace) -> None:
    from pathlib import Path

    from handarm.analysis.diagnosis_step import diagnose_step
    from handarm.pipeline import resolve_parameters

    data = Path(a.data).resolve()
    out = a.out or str(Path("results/diagnosis") / (data.parent.name if data.name == "measurements" else data.name))
    kw = {} if a.model == "glove" else {"mesh_size": a.mesh_size, "condition": a.condition,
                                         "params": resolve_parameters(a.params)}
    js = diagnose_step(a.data, out, model=a.model, **kw)
    print(js["verdict"])
    print(f"error before {100 * js['error_before']['all']:.2f} %, after {100 * js['error_after']['all']:.2f} % "
          f"-> {out}/report.md")


def _diagnose_table5(a: argparse.Namespace) -> None:
    from handarm.analysis.diagnosis_step import table5_step

    out = table5_step(a.mesh, a.out)
    for col, run in out["runs"].items():
        print(f"{col}: {run['verdict']}")


def _diagnose_study(a: argparse.Namespace) -> None:
    from handarm.analysis.diagnosis_study import run_study

    s = run_study(a.out, n_fe=a.fe_cases, n_glove=a.glove_cases, seed=a.seed, mesh_size=a.mesh_size)
    for fam, v in s.items():
        print(f"{fam}: {v['right_effect_and_location']}/{v['with_library_effect']} right, "
              f"{v['no_effect_false_claims']}/{v['no_effect_cases']} false claims, "
              f"{v['outside_misattributed']}/{v['outside_cases']} outside-library misattributed")


def _mesh(a: argparse.Namespace) -> None:
    from handarm.pipeline import mesh_step

    print(mesh_step(a.out, subject=a.subject, elbow_angle_deg=a.elbow_angle, mesh_size=a.mesh_size))


def _modal(a: argparse.Namespace) -> None:
    from handarm.pipeline import modal_step

    t = modal_step(a.mesh, a.out, params=a.params, n_modes=a.n_modes)
    print(", ".join(f"{k}={v:.2f}" if isinstance(v, float) else f"{k}={v}" for k, v in t.items()))


def _images(a: argparse.Namespace) -> None:
    from handarm.pipeline import images_step

    for p in images_step(a.mesh, a.modal, n_images=a.n_images):
        print(p)


def _harmonic(a: argparse.Namespace) -> None:
    from handarm.analysis.harmonic_step import harmonic_step

    r = harmonic_step(a.mesh, a.out, params=a.params, fmin=a.band[0], fmax=a.band[1], n=a.n)
    for k, v in r["scores"].items():
        print(f"{k}: {v['matched']} of 21 matched, RMS {100 * v['rms_relative_error']:.2f} %")


def _calibrate(a: argparse.Namespace) -> None:
    from handarm.analysis.calibration import calibration_step

    s = calibration_step(a.mesh, a.out, targets=a.targets)
    for k, v in s["scores_on_measured_transmissibility_hz"].items():
        print(f"{k}: {v['matched']} of 21 matched, RMS {100 * v['rms_relative_error']:.2f} %")


def _glove(a: argparse.Namespace) -> None:
    from handarm.analysis import glove_step

    if a.action == "model":
        print(glove_step.model_figure(f"{a.out}/model.png"))
    elif a.action == "fit":
        s = glove_step.fit_step(a.out, targets=a.targets, seed=a.seed, pop_size=a.pop_size, n_gen=a.n_gen)
        print(f"composite RMS {s['composite_rms']:.3g} (PSO alone {s['composite_rms_pso']:.3g}), {s['seconds']:.1f} s")
    else:
        print(glove_step.assess_step(a.out))


def _simulate(a: argparse.Namespace) -> None:
    from handarm.analysis.virtual_lab import effects_from_json, simulate_dataset
    from handarm.pipeline import resolve_parameters

    effects = effects_from_json(a.effects) if a.effects else []
    ds = simulate_dataset(a.out, n_subjects=a.subjects, n_reps=a.reps, duration_s=a.duration, seed=a.seed,
                          params=resolve_parameters(a.params), effects=effects, snr_db=a.snr)
    print(f"{len(ds.files)} measurements in {ds.directory / 'measurements'}")


def _transmissibility(a: argparse.Namespace) -> None:
    from handarm.analysis.measurement_steps import transmissibility_step

    print(transmissibility_step(a.data, a.out or f"results/transmissibility/{_name(a.data)}"))


def _oma(a: argparse.Namespace) -> None:
    from handarm.analysis.measurement_steps import oma_step

    print(oma_step(a.data, a.out or f"results/oma/{_name(a.data)}", fmax=a.fmax, p_max=a.order))


def _oma_check(a: argparse.Namespace) -> None:
    from handarm.analysis.oma_verification import verify
    from handarm.pipeline import resolve_parameters

    s = verify(a.out, params=resolve_parameters(a.params), noise=a.noise, duration_s=a.duration, p_max=a.order)
    print({k: s[k] for k in ("visible", "visible_found", "separated_visible", "separated_visible_found",
                             "criterion_met", "separated_criterion_met")} | {"spurious": len(s["spurious"])})


def _name(path: str) -> str:
    from pathlib import Path

    p = Path(path)
    return (p.parent.name if p.name == "measurements" else p.name) or "data"


def _report(a: argparse.Namespace) -> None:
    from handarm.report import write_report

    print(write_report(a.results))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="handarm", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("mesh", help="build the gmsh mesh of a subject's hand-arm from the anthropometric table")
    p.add_argument("--subject", default="mean", help="mean | low | high (Table 1) or a TOML file of measurements")
    p.add_argument("--elbow-angle", type=float, default=180.0, help="included elbow angle in deg, 90..180")
    p.add_argument("--mesh-size", type=float, default=0.006, help="element size in the limb (m)")
    p.add_argument("--out", default="results/mesh/arm.msh", help="output .msh (a .json with the layout beside it)")
    p.set_defaults(func=_mesh)

    p = sub.add_parser("modal", help="first modes for fixed_shoulder and shoulder_motion, Table 3 comparison")
    p.add_argument("--mesh", default="results/mesh/arm.msh")
    p.add_argument("--params", default=None, help="material parameter TOML (default: the paper_bones set)")
    p.add_argument("--n-modes", type=int, default=20)
    p.add_argument("--out", default="results/modal")
    p.set_defaults(func=_modal)

    p = sub.add_parser("images", help="off-screen PNGs of the first mode shapes of each condition")
    p.add_argument("--mesh", default="results/mesh/arm.msh")
    p.add_argument("--modal", default="results/modal")
    p.add_argument("--n-images", type=int, default=8)
    p.set_defaults(func=_images)

    p = sub.add_parser("harmonic", help="50 N harmonic response at X1-X4, resonances, Tables 4/5, Wh weighting")
    p.add_argument("--mesh", default="results/mesh/arm.msh")
    p.add_argument("--params", default=None, help="material parameter TOML (default: the paper_bones set)")
    p.add_argument("--band", type=float, nargs=2, default=(1.0, 500.0), metavar=("FMIN", "FMAX"))
    p.add_argument("--n", type=int, default=1000, help="log-spaced frequencies before peak refinement")
    p.add_argument("--out", default="results/harmonic")
    p.set_defaults(func=_harmonic)

    p = sub.add_parser("calibrate", help="update trunk and muscle properties to measured frequencies (Table 5)")
    p.add_argument("--mesh", default="results/mesh/arm.msh")
    p.add_argument("--targets", default=None, help="CSV with a frequency_hz column (default: Table 5 OMA-ARMA)")
    p.add_argument("--out", default="results/calibration")
    p.set_defaults(func=_calibrate)

    p = sub.add_parser("glove", help="glove-hand-arm lumped model: topology figure, PSO identification, assessment")
    p.add_argument("action", choices=["model", "fit", "assess"])
    p.add_argument("--targets", default=None, help="CSV: frequency_hz and one |T| column per location "
                   "(default: synthetic curves from the paper's Table 3 values with 2 %% noise)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--pop-size", type=int, default=50)
    p.add_argument("--n-gen", type=int, default=300)
    p.add_argument("--out", default="results/glove")
    p.set_defaults(func=_glove)

    p = sub.add_parser("simulate", help="virtual laboratory: simulated handle-driven measurements on the FE model")
    p.add_argument("--out", default="results/virtual_lab/default")
    p.add_argument("--subjects", type=int, default=6)
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--duration", type=float, default=30.0, help="seconds per record")
    p.add_argument("--snr", type=float, default=40.0, help="sensor signal-to-noise ratio (dB)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--params", default=None)
    p.add_argument("--effects", default=None, help='JSON list, e.g. \'[{"kind": "point_mass", "location": '
                   '"elbow", "value": 0.05}]\'')
    p.set_defaults(func=_simulate)

    p = sub.add_parser("transmissibility", help="H1 transmissibility and resonances of a measurement folder")
    p.add_argument("data")
    p.add_argument("--out", default=None)
    p.set_defaults(func=_transmissibility)

    p = sub.add_parser("oma", help="OMA-ARMA stability diagram and modes of a measurement folder")
    p.add_argument("data")
    p.add_argument("--fmax", type=float, default=600.0)
    p.add_argument("--order", type=int, default=220,
                   help="largest AR order (the paper's 220; for data driven by one handle about 60 gives far "
                        "fewer spurious modes: 'Choice of p_max' in analysis/oma.py)")
    p.add_argument("--out", default=None)
    p.set_defaults(func=_oma)

    p = sub.add_parser("oma-check", help="OMA-ARMA on FE virtual-lab data scored against the FE modes (lab side)")
    p.add_argument("--out", default="results/oma/verification")
    p.add_argument("--noise", type=float, default=0.05, help="sensor noise, relative rms")
    p.add_argument("--duration", type=float, default=60.0, help="seconds of record")
    p.add_argument("--order", type=int, default=60)
    p.add_argument("--params", default=None)
    p.set_defaults(func=_oma_check)

    p = sub.add_parser("diagnose", help="model-discrepancy diagnosis of a measurement folder: residual -> effect")
    p.add_argument("data", help="folder of measurement files (repetitions of one subject), or its parent")
    p.add_argument("--model", choices=("fe", "glove"), default="fe")
    p.add_argument("--condition", choices=("shoulder_motion", "fixed_shoulder"), default="shoulder_motion",
                   help="FE base model's boundary condition")
    p.add_argument("--params", default=None, help="FE material parameters (TOML); default Table 2 set")
    p.add_argument("--mesh-size", type=float, default=0.012)
    p.add_argument("--out", default=None, help="default results/diagnosis/<data folder name>")
    p.set_defaults(func=_diagnose)

    p = sub.add_parser("diagnose-table5", help="frequency-only diagnosis of Table 5 from the fixed-shoulder model")
    p.add_argument("--mesh", default="results/mesh/arm.msh")
    p.add_argument("--out", default="results/diagnosis/table5")
    p.set_defaults(func=_diagnose_table5)

    p = sub.add_parser("diagnose-study", help="blind diagnosis of virtual-lab sets with random undeclared effects")
    p.add_argument("--out", default="results/diagnosis")
    p.add_argument("--fe-cases", type=int, default=16)
    p.add_argument("--glove-cases", type=int, default=24)
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--mesh-size", type=float, default=0.012)
    p.set_defaults(func=_diagnose_study)

    p = sub.add_parser("report", help="write results/REPORT.md from the tables the other steps wrote")
    p.add_argument("--results", default="results")
    p.set_defaults(func=_report)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except HandarmError as exc:
        print(f"handarm {args.command}: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
