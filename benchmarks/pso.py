"""PSO identification of the glove-arm model: batched state-space modal synthesis vs a dynamic-stiffness solve
per particle at every frequency (numpy-batched over frequencies), same seeded run (50 particles x 300
generations, 6 locations x 400 frequencies, no polish). max_rel_error: the two runs' final objective values."""

from __future__ import annotations

import time
from pathlib import Path

from handarm.analysis.inverse.glove_fit import fit, synthetic_targets
from handarm.core.io import write_json


def run(out: str | Path = "results/bench/pso.json") -> dict:
    t = synthetic_targets()
    t0 = time.perf_counter()
    fast = fit(t, pop_size=50, n_gen=300, seed=1, polish=False, progress=False, solver="modal")
    handarm_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    slow = fit(t, pop_size=50, n_gen=300, seed=1, polish=False, progress=False, solver="direct")
    baseline_s = time.perf_counter() - t0
    result = {"name": "pso", "baseline_s": baseline_s, "handarm_s": handarm_s, "speedup": baseline_s / handarm_s,
              "max_rel_error": abs(fast.error_pso / slow.error_pso - 1), "evaluations": fast.evaluations,
              "baseline": "per-particle dynamic-stiffness solve at every frequency (batched over frequencies)"}
    write_json(out, result)
    return result
