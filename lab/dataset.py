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
from handarm.geometry.anthropometry import subject
from handarm.geometry.arm import STUDY_MESH_SIZE
from handarm.io import write_json
from handarm.lab.experiment import measure
from handarm.lab.fe import fe_base_model


@dataclass
class Dataset:
    directory: Path
    files: list[Path] = field(default_factory=list)


def simulate_dataset(out_dir: str | Path, *, n_subjects: int = 6, n_reps: int = 3, duration_s: float = 30.0,
                     seed: int = 0, mesh_size: float = STUDY_MESH_SIZE, params=None, effects=(), snr_db: float = 40.0,
                     condition: str = "shoulder_motion", progress: bool = True) -> Dataset:
    """Six virtual subjects x three repetitions on the FE model: ``<out>/measurements/*.npz`` + ``truth.json``.

    Virtual subject i has every Table 1 dimension drawn uniformly within its range (seeded), the default (or
    given) material parameters, and the same effects. The ground truth (subjects, effects, seeds) goes to
    ``<out>/truth.json``; the measurements carry only what a laboratory file would (subject, posture, forces,
    repetition, and the subject's measured Table 1 dimensions as ``anthropometry``).
    """
    out = Path(out_dir)
    params = params or default_parameters()
    lo, hi = subject("low"), subject("high")
    rng = np.random.default_rng(seed)
    ds = Dataset(out)
    truth = {"effects": [dataclasses.asdict(e) for e in effects], "subjects": {}, "seed": seed,
             "condition": condition, "parameters": params.name, "snr_db": snr_db}
    jobs = [(s, r) for s in range(1, n_subjects + 1) for r in range(1, n_reps + 1)]
    bar = tqdm(total=len(jobs), desc="virtual lab", unit="record", disable=not progress)
    for s in range(1, n_subjects + 1):
        dims = {f.name: float(rng.uniform(getattr(lo, f.name), getattr(hi, f.name)))
                for f in dataclasses.fields(lo) if f.name != "name"}
        subj = lo.replace(name=f"subject_{s}", **dims)
        truth["subjects"][subj.name] = dims
        model = ArmModel.of_subject(subj, mesh_size=mesh_size)
        pr = fe_base_model(model, params, condition, effects=effects)
        for r in range(1, n_reps + 1):
            m = measure(pr, duration_s=duration_s, snr_db=snr_db, seed=seed * 1000 + s * 10 + r, effects=effects,
                        meta={"subject": subj.name, "posture": "extended arm (180 deg)", "grip_force_n": 30.0,
                              "push_force_n": 50.0, "repetition": r, "anthropometry": dims})
            ds.files.append(write(m, out / "measurements" / f"{subj.name}_rep{r}.npz"))
            bar.update(1)
    bar.close()
    write_json(out / "truth.json", truth)
    return ds
