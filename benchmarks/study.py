"""Studies on dask.distributed: a geometry study on one local worker vs two, in one run.

The geometry study re-meshes every sample (24 Latin-hypercube samples of forearm length, upper-arm length and
elbow angle 150-180 deg, shoulder motion, 12 mm mesh, 20 modes each), so it is the embarrassingly parallel case:
``baseline_s`` is the whole study (LocalCluster start included) with 1 worker, ``handarm_s`` with 2.
``max_rel_error``: the largest relative difference of any tracked frequency between the two runs (the results must
not depend on the worker count).

Also recorded: one geometry sample at the default pipeline mesh (6 mm: mesh, assembly and 20 modes of one
condition, in this process) and the 1024-run Saltelli material study of ``studies/`` on 2 workers (the reduced arm,
its greedy basis and full-FE checks included).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from handarm.analysis.study.evaluators import FEGeometry
from handarm.analysis.study.run import run_study
from handarm.analysis.study.spec import load_study, study_of
from handarm.core.io import write_json
from handarm.geometry.arm import MESH_SIZE

GEOMETRY = {"name": "bench_geometry", "model": {"kind": "fe", "condition": "shoulder_motion", "mesh_size": 0.012},
            "design": {"kind": "lhs", "n": 24, "seed": 5},
            "inputs": [{"name": "subject.forearm_length"}, {"name": "subject.upper_arm_length"},
                       {"name": "elbow_angle", "low": 150.0, "high": 180.0}]}


def _tracked(out: Path) -> np.ndarray:
    t = pq.read_table(out / "samples.parquet")
    return np.column_stack([np.array(t.column(c).to_pylist(), float) for c in t.column_names
                            if c.startswith("mode_") and c.endswith("_hz")])


def run(out: str | Path = "results/bench/study.json") -> dict:
    st = study_of(GEOMETRY)
    times, freqs = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for w in (2, 1):  # the 2-worker run first: any warm-up favours the baseline
            r = run_study(st, Path(tmp) / f"w{w}", workers=w, progress=False)
            times[w], freqs[w] = r.seconds, _tracked(Path(tmp) / f"w{w}")
        t0 = time.perf_counter()
        state = FEGeometry({"mesh_size": MESH_SIZE}, []).prepare([], {})
        FEGeometry.evaluate(state, {})
        sample_s = time.perf_counter() - t0
        mat = run_study(load_study(Path(__file__).parents[1] / "studies" / "table2_materials_shoulder_motion.toml"),
                        Path(tmp) / "mat", workers=2, progress=False)
    a, b = freqs[1], freqs[2]
    both = np.isfinite(a) & np.isfinite(b)
    result = {"name": "study", "baseline_s": times[1], "handarm_s": times[2], "speedup": times[1] / times[2],
              "max_rel_error": float(np.max(np.abs(a[both] / b[both] - 1))),
              "same_lost_modes": bool(np.array_equal(np.isfinite(a), np.isfinite(b))),
              "samples": int(a.shape[0]), "baseline": "the same geometry study on a LocalCluster of 1 worker",
              "geometry_sample_s": sample_s, "geometry_sample_mesh_m": MESH_SIZE,
              "material_study_runs": mat.computed, "material_study_s": mat.seconds,
              "material_check_max_rel_error": mat.check.get("max_rel_error")}
    write_json(out, result)
    return result
