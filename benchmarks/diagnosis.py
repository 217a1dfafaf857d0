"""Diagnosis: candidate evaluations on the reduced FE arm vs full FE solutions, and one whole FE diagnosis.

A diagnosis evaluates the transmissibility of many modified models (every candidate, every least-squares
step). Baseline: each evaluation as a full FE solution, the virtual laboratory's way (modified K and M, constraint
modes, eigensolution up to 1500 Hz, modal synthesis); handarm: the same modification on the reduced arm
(:mod:`handarm.fem.reduced`, basis built once; its build time is counted once in ``handarm_s``). Six
modifications (point masses, joint and muscle stiffness factors, both conditions' base), 12 mm mesh, 5-500 Hz.
max_rel_error: largest |T_reduced - T_full| / max |T_full| per channel over the band.

``speedup`` is for these six evaluations with the basis build counted; ``speedup_per_evaluation`` is the
marginal ratio a fit sees. Also recorded: the seconds of one complete FE diagnosis (every candidate, family
build included) of a simulated three-repetition set with a point mass at the wrist, and its verdict; and of the
slowest kind of the blind study, a two-mass excitation path on rubber (the seed-8 study's case ``fe_09``, four
candidate steps before the stopping rule), run alone as ``handarm diagnose`` runs it (candidates fitted in two
processes) and in one process, with both verdicts (a diagnosis is asked to take under 2 minutes on 2 cores).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from handarm.analysis.diagnosis import DiagnosisSettings
from handarm.analysis.diagnosis.fe_family import FEFamily
from handarm.analysis.diagnosis.session import diagnose_set
from handarm.core.io import write_json
from handarm.fem.materials import default_parameters
from handarm.fem.model import ArmModel
from handarm.fem.reduced import Modification
from handarm.geometry.anthropometry import subject
from handarm.geometry.arm import STUDY_MESH_SIZE
from handarm.lab.blind_study import STUDY_FE_KINDS, Lab, plan_cases
from handarm.lab.effects import Effect
from handarm.lab.fe import fe_base_model

CASES = [([Effect("point_mass", "wrist", 0.05)], {"masses": {"wrist": 0.05}}, ()),
         ([Effect("point_mass", "elbow", 0.08)], {"masses": {"elbow": 0.08}}, ()),
         ([Effect("region", region="elbow_joint", property="E", value=2.5)], {"E_factor": {"elbow_joint": 2.5}},
          ("elbow_joint",)),
         ([Effect("region", region="wrist_joint", property="E", value=0.5)], {"E_factor": {"wrist_joint": 0.5}},
          ("wrist_joint",)),
         ([Effect("region", region="forearm_muscle", property="E", value=1.6)],
          {"E_factor": {"forearm_muscle": 1.6}}, ("forearm_muscle",)),
         ([], {}, ())]


def run(out: str | Path = "results/bench/diagnosis.json", mesh_size: float = STUDY_MESH_SIZE) -> dict:
    model = ArmModel.of_subject(subject("mean"), mesh_size=mesh_size)
    params = default_parameters()
    f = np.linspace(5.0, 500.0, 600)
    t0 = time.perf_counter()
    family = FEFamily(model, params, "shoulder_motion")
    fast = [family.arm(regs).transmissibility(Modification(**mod), f) for _, mod, regs in CASES]
    handarm_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    slow = [fe_base_model(model, params, "shoulder_motion", effects=eff).frf(f) for eff, _, _ in CASES]
    baseline_s = time.perf_counter() - t0
    err = max(float(np.max(np.abs(a - b).max(axis=0) / np.abs(b).max(axis=0))) for a, b in zip(fast, slow))
    # marginal cost per evaluation once the basis exists (what a fit pays)
    t0 = time.perf_counter()
    for _, mod, regs in CASES:
        family.arm(regs).transmissibility(Modification(**mod), f)
    per_eval = (time.perf_counter() - t0) / len(CASES)
    with tempfile.TemporaryDirectory() as tmp:
        lab = Lab("fe", mesh_size=mesh_size)
        data = lab.simulate_case(Path(tmp) / "case", [Effect("point_mass", "wrist", 0.05)], seed=1)
        t0 = time.perf_counter()
        d, fam = diagnose_set(data, "fe", progress=False, mesh_size=mesh_size)
        diagnosis_s = time.perf_counter() - t0
    rubber = _slowest_kind(mesh_size)
    result = {"name": "diagnosis", "baseline_s": baseline_s, "handarm_s": handarm_s,
              "speedup": baseline_s / handarm_s, "max_rel_error": err, "n_evaluations": len(CASES),
              "seconds_per_reduced_evaluation": per_eval,
              "seconds_per_full_evaluation": baseline_s / len(CASES), "n_dofs": int(model.basis.N),
              "speedup_per_evaluation": (baseline_s / len(CASES)) / per_eval,
              "seconds_one_fe_diagnosis": diagnosis_s, "one_fe_diagnosis_verdict": d.verdict,
              "one_fe_diagnosis_model_evaluations": fam.n_predictions,
              "one_fe_diagnosis_evaluations_as_full_fe_s": fam.n_predictions * baseline_s / len(CASES),
              **rubber,
              "baseline": "full FE solution per modified model (eigensolution to 1500 Hz + modal synthesis)"}
    write_json(out, result)
    return result


def _slowest_kind(mesh_size: float, case_name: str = "fe_09") -> dict:
    """Seconds (family build included) and verdict of the seed-8 study's rubber-path case, diagnosed with the
    candidates fitted in 2 processes and in 1."""
    case = next(c for c in plan_cases(n_fe=48, n_glove=32, seed=8, fe_kinds=STUDY_FE_KINDS) if c.name == case_name)
    out = {"rubber_path_case": f"{case.name} ({case.kind}, seed 8 study)"}
    with tempfile.TemporaryDirectory() as tmp:
        data = Lab("fe", mesh_size=mesh_size).simulate_case(Path(tmp) / "case", list(case.effects), seed=case.seed,
                                                            analysis_condition=case.condition, kind=case.kind)
        for workers in (2, 1):
            t0 = time.perf_counter()
            d, _ = diagnose_set(data, "fe", progress=False, mesh_size=mesh_size,
                                settings=DiagnosisSettings(workers=workers))
            out[f"seconds_rubber_path_diagnosis_{workers}_processes"] = time.perf_counter() - t0
            out[f"rubber_path_verdict_{workers}_processes"] = d.verdict
            out[f"rubber_path_steps_{workers}_processes"] = [s["candidate"] for s in d.steps]
    return out
