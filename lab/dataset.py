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
from handarm.fem.materials import default_parameters
from handarm.fem.model import ArmModel
from handarm.fem.reduced_basis import F_BASIS_HZ
from handarm.geometry.anthropometry import subject
from handarm.geometry.arm import STUDY_MESH_SIZE
from handarm.io import write_json
from handarm.lab.experiment import measure
from handarm.lab.fe import fe_base_model


@dataclass
class Dataset:
    directory: Path
    files: list[Path] = field(default_factory=list)


def _simulate_subject(job: tuple[int, dict], conf: dict) -> list[Path]:
    """One virtual subject's repetitions (a task of :func:`simulate_dataset`)."""
    s, dims = job
    subj = subject("low").replace(name=f"subject_{s}", **dims)
    model = ArmModel.of_subject(subj, mesh_size=conf["mesh_size"])
    pr = fe_base_model(model, conf["params"], conf["condition"], effects=conf["effects"], f_modes=conf["f_modes"])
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
                     condition: str = "shoulder_motion", progress: bool = True, workers: int | None = 1,
                     scheduler: str | None = None, f_modes: float = F_BASIS_HZ) -> Dataset:
    """Six virtual subjects x three repetitions on the FE model: ``<out>/measurements/*.npz`` + ``truth.json``.

    Virtual subject i has every Table 1 dimension drawn uniformly within its range (seeded), the default (or
    given) material parameters, and the same effects. The ground truth (subjects, effects, seeds) goes to
    ``<out>/truth.json``; the measurements carry only what a laboratory file would (subject, posture, forces,
    repetition, and the subject's measured Table 1 dimensions as ``anthropometry``). Subjects are tasks on the
    project's executor (:mod:`handarm.analysis.study.executor`): ``workers`` local processes or a running
    ``scheduler``; one worker (the default) runs them in this process. The files do not depend on which.
    ``f_modes``: the arm's modes kept (Hz, :func:`~handarm.lab.fe.fe_base_model`).
    """
    out = Path(out_dir)
    params = params or default_parameters()
    lo, hi = subject("low"), subject("high")
    rng = np.random.default_rng(seed)
    truth = {"effects": [dataclasses.asdict(e) for e in effects], "subjects": {}, "seed": seed,
             "condition": condition, "parameters": params.name, "snr_db": snr_db}
    jobs = []
    for s in range(1, n_subjects + 1):
        dims = {f.name: float(rng.uniform(getattr(lo, f.name), getattr(hi, f.name)))
                for f in dataclasses.fields(lo) if f.name != "name"}
        truth["subjects"][f"subject_{s}"] = dims
        jobs.append((s, dims))
    conf = {"out": str(out), "mesh_size": mesh_size, "params": params, "condition": condition,
            "effects": tuple(effects), "n_reps": n_reps, "duration_s": duration_s, "snr_db": snr_db, "seed": seed,
            "f_modes": f_modes}
    if scheduler is None and workers == 1:
        files = [_simulate_subject(j, conf) for j in tqdm(jobs, desc="virtual lab", unit="subject",
                                                          disable=not progress)]
    else:
        from handarm.analysis.study.executor import client, map_unordered

        with client(scheduler, workers) as c:
            files = sorted(map_unordered(c, _simulate_subject, jobs, conf, progress=progress, desc="virtual lab"))
    write_json(out / "truth.json", truth)
    return Dataset(out, [f for fs in files for f in fs])
