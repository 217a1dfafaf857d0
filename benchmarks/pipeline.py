"""The main job (``make results``) with the store of solved modes vs without it, step by step.

The Makefile stays the one owner of what the main job runs: a copy of the working tree (the virtual environment
linked, not copied) runs ``make -B results`` three times, with ``HANDARM`` pointing at :mod:`benchmarks.timed`,
which times each command and appends it to a log:

1. ``HANDARM_CACHE=off``: every step solves every eigenproblem it needs (the baseline);
2. an empty cache folder: a fresh clone's first run, where steps share what an earlier step solved;
3. the same folder again: a rerun after a change outside the FE solution (a report, a score, a figure).

``speedup`` is the baseline over the first run with the cache (what a new user waits), ``speedup_rerun`` over
the third. ``max_rel_error``: the largest relative difference, between the baseline and either cached run, of
every frequency in ``results/modal/*/modes.csv`` and every impedance modulus in
``results/biodynamics/*/impedance.csv`` (the cache's round-off: a served solution is an earlier ARPACK solution
with more modes).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from handarm.core.io import read_csv, write_json

ROOT = Path(__file__).resolve().parent.parent
KEEP_OUT = {".venv", ".git", "cache", "__pycache__", ".pytest_cache", ".ruff_cache"}


def _copy_tree(dst: Path) -> None:
    shutil.copytree(ROOT, dst, ignore=lambda d, names: [n for n in names if n in KEEP_OUT], symlinks=True)
    (dst / ".venv").symlink_to(ROOT / ".venv")


def _run(tree: Path, cache: str, log: Path) -> tuple[float, list[dict]]:
    env = dict(os.environ, HANDARM_CACHE=cache, HANDARM_TIMING_LOG=str(log))
    log.unlink(missing_ok=True)
    t0 = time.perf_counter()
    subprocess.run(["make", "-B", "-o", ".venv/.installed", "results",
                    f"HANDARM={sys.executable} -m benchmarks.timed"], cwd=tree, env=env, check=True,
                   stdout=subprocess.DEVNULL)
    total = time.perf_counter() - t0
    return total, [json.loads(line) for line in log.read_text().splitlines()]


def _numbers(tree: Path) -> dict[str, np.ndarray]:
    out = {}
    for pattern, column in (("modal/*/modes.csv", "frequency_hz"), ("biodynamics/*/impedance.csv", "modulus_ns_per_m")):
        for f in sorted((tree / "results").glob(pattern)):
            out[str(f.relative_to(tree))] = np.array([float(r[column]) for r in read_csv(f)])
    return out


def _max_rel(a: dict, b: dict) -> float:
    worst = 0.0
    for k in a:
        x, y = a[k], b[k]
        worst = max(worst, float(np.nanmax(np.abs(y - x) / np.maximum(np.abs(x), 1e-300))) if x.size else 0.0)
    return worst


def run(out: str | Path = "results/bench/pipeline.json") -> dict:
    with tempfile.TemporaryDirectory(prefix="handarm-bench-") as tmp:
        tree = Path(tmp) / "tree"
        _copy_tree(tree)
        log = Path(tmp) / "timing.jsonl"
        base_s, base_steps = _run(tree, "off", log)
        base = _numbers(tree)
        cache = str(Path(tmp) / "cache")
        cold_s, cold_steps = _run(tree, cache, log)
        cold = _numbers(tree)
        warm_s, warm_steps = _run(tree, cache, log)
        warm = _numbers(tree)
    steps = [{"command": b["command"], "baseline_s": b["seconds"], "first_run_s": c["seconds"],
              "rerun_s": w["seconds"]} for b, c, w in zip(base_steps, cold_steps, warm_steps, strict=True)]
    r = {"name": "pipeline", "baseline_s": base_s, "handarm_s": cold_s, "speedup": base_s / cold_s,
         "rerun_s": warm_s, "speedup_rerun": base_s / warm_s,
         "max_rel_error": max(_max_rel(base, cold), _max_rel(base, warm)), "n_compared_files": len(base),
         "steps": steps, "cpus": os.cpu_count(),
         "baseline": "make -B results with HANDARM_CACHE=off (every step solves its own eigenproblems)"}
    write_json(out, r)
    return r


if __name__ == "__main__":
    print(json.dumps({k: v for k, v in run().items() if k != "steps"}, indent=1))
