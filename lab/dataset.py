"""Virtual-laboratory data sets: virtual subjects x repetitions on the FE arm, with a separate ground truth.

The measurements carry only what a laboratory file would (subject, posture, forces, repetition, and the subject's
measured Table 1 dimensions as ``anthropometry``); what was injected goes to ``truth.json`` beside them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from handarm.analysis.measurement.format import write
from handarm.core.errors import ParameterError
from handarm.core.io import write_json
from handarm.fem.materials import default_parameters
from handarm.fem.model import ArmModel
from handarm.fem.reduced_basis import F_BASIS_HZ
from handarm.fem.variant import Variant, variant_subject_model
from handarm.geometry.anthropometry import subject
from handarm.geometry.arm import STUDY_MESH_SIZE
from handarm.lab.effects import Effect
from handarm.lab.experiment import measure
from handarm.lab.fe import fe_base_model


@dataclass
class Dataset:
    directory: Path
    files: list[Path] = field(default_factory=list)


def variant_effects(v: Variant) -> tuple[Effect, ...]:
    """A variant's strapped sensors (its sensor masses and compliant mounts) as the laboratory's structural effects:
    the same physics, point masses on the sensor DOFs and :mod:`handarm.fem.mount`'s mass on a spring-dashpot."""
    return tuple([Effect("point_mass", loc, m) for loc, m in v.sensor_masses.items()]
                 + [Effect("mount", loc, m.mass_kg, f_hz=m.f_hz, zeta=m.zeta) for loc, m in v.sensor_mounts.items()])


def check_lab_variant(v: Variant) -> Variant:
    """Refuse, by name, what the laboratory cannot build of a variant: the contact grip (its forcing,
    :func:`~handarm.lab.fe.fe_base_model`), masses wobbling on a segment and the fingers (both coupled by the
    reduced arm only)."""
    if v.grip == "contact":
        raise ParameterError("variant", f"{v.name}: the virtual laboratory prescribes the palm (grip 'held' or "
                             "'free_y'); the contact grip is scored by the reduced arm only (handarm fidelity)")
    if v.segment_mounts:
        raise ParameterError("variant", f"{v.name}: its wobbling soft-tissue masses are coupled by the reduced arm "
                             "only (handarm fidelity --variants); the virtual laboratory cannot build them yet")
    if v.fingers:
        raise ParameterError("variant", f"{v.name}: its fingers between the handle and the palm are coupled by the "
                             "reduced arm only (handarm fidelity --variants); the virtual laboratory cannot build "
                             "them yet")
    return v


def variant_lab_arm(model: ArmModel, v: Variant, effects=(), f_modes: float = F_BASIS_HZ):
    """The laboratory's pole-residue model of a variant on ``model`` (built with its structure,
    :func:`handarm.fem.variant.variant_subject_model`): its parameters, condition, grip, damping and strapped
    sensors, plus ``effects``."""
    return fe_base_model(model, v.params, v.condition, damping=v.damping(), grip=v.grip,
                         effects=variant_effects(v) + tuple(effects), f_modes=f_modes)


def _subject_arm(subj, conf: dict):
    """The pole-residue model of one virtual subject's arm: the default structure, or the set's variant."""
    v: Variant | None = conf.get("variant")
    if v is None:
        model = ArmModel.of_subject(subj, mesh_size=conf["mesh_size"])
        return fe_base_model(model, conf["params"], conf["condition"], effects=conf["effects"],
                             f_modes=conf["f_modes"])
    model = variant_subject_model(v, subj, mesh_size=conf["mesh_size"])
    return variant_lab_arm(model, v, conf["effects"], conf["f_modes"])


def _simulate_subject(job: tuple[int, dict], conf: dict) -> list[Path]:
    """One virtual subject's repetitions (a task of :func:`simulate_dataset`)."""
    s, dims = job
    subj = subject("low").replace(name=f"subject_{s}", **dims)
    pr = _subject_arm(subj, conf)
    files = []
    for r in range(1, conf["n_reps"] + 1):
        m = measure(pr, duration_s=conf["duration_s"], snr_db=conf["snr_db"], seed=conf["seed"] * 1000 + s * 10 + r,
                    effects=conf["effects"], meta={"subject": subj.name, "posture": "extended arm (180 deg)",
                                                   "grip_force_n": 30.0, "push_force_n": 50.0, "repetition": r,
                                                   "anthropometry": dims})
        files.append(write(m, Path(conf["out"]) / "measurements" / f"{subj.name}_rep{r}.npz"))
    return files


def simulate_dataset(out_dir: str | Path, *, n_subjects: int = 6, n_reps: int = 3, duration_s: float = 30.0,
                     seed: int = 0, mesh_size: float = STUDY_MESH_SIZE, params=None, effects=(), snr_db: float = 40.0,
                     condition: str | None = None, progress: bool = True, workers: int | None = 1,
                     scheduler: str | None = None, f_modes: float = F_BASIS_HZ,
                     variant: Variant | None = None) -> Dataset:
    """Six virtual subjects x three repetitions on the FE model: ``<out>/measurements/*.npz`` + ``truth.json``.

    Virtual subject i has every Table 1 dimension drawn uniformly within its range (seeded), the default (or
    given) material parameters, and the same effects. The ground truth (subjects, effects, seeds) goes to
    ``<out>/truth.json``; the measurements carry only what a laboratory file would (subject, posture, forces,
    repetition, and the subject's measured Table 1 dimensions as ``anthropometry``). Subjects are tasks on the
    project's executor (:mod:`handarm.analysis.study.executor`): ``workers`` local processes or a running
    ``scheduler``; one worker (the default) runs them in this process. The files do not depend on which.
    ``f_modes``: the arm's modes kept (Hz, :func:`~handarm.lab.fe.fe_base_model`). ``variant``: a model variant
    (:mod:`handarm.fem.variant`, e.g. one the closed loop wrote) instead of ``params`` and ``condition``: every
    virtual subject's arm gets its structure, parameters, damping and strapped sensors; the ground truth records
    it under ``variant``, apart from the injected ``effects``. ``condition``: ``shoulder_motion`` by default.
    """
    out = Path(out_dir)
    if variant is not None:
        check_lab_variant(variant)
        if params is not None or condition not in (None, variant.condition):
            raise ParameterError("variant", f"{variant.name} carries its parameters and condition: give a variant "
                                 "or params/condition, not both")
        params, condition = variant.params, variant.condition
    params = params or default_parameters()
    condition = condition or "shoulder_motion"
    lo, hi = subject("low"), subject("high")
    rng = np.random.default_rng(seed)
    truth = {"effects": [dataclasses.asdict(e) for e in effects], "subjects": {}, "seed": seed,
             "condition": condition, "parameters": params.name, "snr_db": snr_db,
             "variant": None if variant is None else {"name": variant.name, "file": variant.to_toml()}}
    jobs = []
    for s in range(1, n_subjects + 1):
        dims = {f.name: float(rng.uniform(getattr(lo, f.name), getattr(hi, f.name)))
                for f in dataclasses.fields(lo) if f.name != "name"}
        truth["subjects"][f"subject_{s}"] = dims
        jobs.append((s, dims))
    conf = {"out": str(out), "mesh_size": mesh_size, "params": params, "condition": condition,
            "effects": tuple(effects), "n_reps": n_reps, "duration_s": duration_s, "snr_db": snr_db, "seed": seed,
            "f_modes": f_modes, "variant": variant}
    if scheduler is None and workers == 1:
        files = [_simulate_subject(j, conf) for j in tqdm(jobs, desc="virtual lab", unit="subject",
                                                          disable=not progress)]
    else:
        from handarm.analysis.study.executor import client, map_unordered

        with client(scheduler, workers) as c:
            files = sorted(map_unordered(c, _simulate_subject, jobs, conf, progress=progress, desc="virtual lab"))
    write_json(out / "truth.json", truth)
    return Dataset(out, [f for fs in files for f in fs])
