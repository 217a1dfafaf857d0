"""Run a study: design -> samples missing from the store -> tasks on dask -> rows streamed to the store.

The reference sample is the study's median point (every input at its distribution's median); its modes are the
tracked modes (``mode_01`` is the reference's first mode, whatever its index in another sample). A sample whose
evaluation raises an input error (e.g. a measurement the layout cannot build) is stored with its message in
``error`` and NaN outputs, so one bad sample never stops a study; anything else is a bug and stops it.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from handarm.analysis.study.design import quantile, samples
from handarm.analysis.study.evaluators import evaluator_for
from handarm.analysis.study.executor import client, map_unordered
from handarm.analysis.study.spec import Study
from handarm.analysis.study.store import SampleStore
from handarm.analysis.study.tracking import track, tracked_values
from handarm.core.errors import HandarmError
from handarm.core.io import write_json


def centre(study: Study, xs: list[dict[str, float]]) -> dict[str, float]:
    """The median point of the study's inputs (the first sample's values for a population design)."""
    if study.design.kind == "subjects":
        return dict(xs[study.design.subjects.index("mean")] if "mean" in study.design.subjects else xs[0])
    return {i.name: float(quantile(i, 0.5)) for i in study.inputs}


def evaluate_chunk(chunk: list[tuple[int, dict]], shared: Mapping) -> list[dict]:
    """Rows of one task's samples (runs on a worker; module docstring)."""
    evaluate, state, ref, thr = shared["evaluate"], shared["state"], shared["ref"], shared["threshold"]
    n_ref = ref.shape[1]
    rows = []
    for sid, x in chunk:
        t0 = time.perf_counter()
        row: dict = {"sample": int(sid), **x, "error": ""}
        try:
            out = evaluate(state, x)
            tr = track(ref, out.shapes, state.get("weight"), thr)
            f = out.frequencies
            row.update({f"f_{k + 1:02d}": float(f[k]) for k in range(f.size)})
            ft = tracked_values(f, tr)
            row.update({f"mode_{k + 1:02d}_hz": float(ft[k]) for k in range(n_ref)})
            row.update({f"mode_{k + 1:02d}_mac": float(tr.mac[k]) for k in range(n_ref)})
            row.update({k: float(v) for k, v in out.values.items()})
        except HandarmError as exc:
            row["error"] = str(exc)
        row["seconds"] = time.perf_counter() - t0
        rows.append(row)
    return rows


@dataclass
class StudyRun:
    """What a run did: the store, how many samples it computed now and before, the reference and the check."""

    store: SampleStore
    computed: int
    reused: int
    reference_hz: np.ndarray
    check: dict
    seconds: float


def run_study(study: Study, out_dir: str | Path, *, scheduler: str | None = None, workers: int | None = None,
              progress: bool = True, flush_s: float = 5.0) -> StudyRun:
    """Evaluate every sample of ``study`` not yet in ``out_dir``'s store, on dask (module docstring).

    ``flush_s``: the longest time finished rows wait in memory before they are written (a killed run loses at
    most that much work, never a stored sample).
    """
    t0 = time.perf_counter()
    xs = samples(study)
    ev = evaluator_for(study)  # every model setting validated before the store's first write
    store = SampleStore(out_dir, study.as_dict(), flush_s=flush_s)
    done = store.done()
    todo = [(i, x) for i, x in enumerate(xs) if i not in done]
    mid = centre(study, xs)
    need_ref = bool(todo) or not (store.root / "reference.json").exists()
    state = ev.prepare(xs, mid) if need_ref else {}
    ref = ev.evaluate(state, mid) if need_ref else None
    if need_ref:  # before any task: a run killed after its last row still has its reference
        write_json(store.root / "reference.json", {"centre": mid, "frequencies_hz": ref.frequencies.tolist(),
                                                   "check": ev.check})
    if todo:
        size = study.chunk or (1 if ev.heavy else max(1, min(64, len(todo) // (8 * (workers or 2)))))
        chunks = [todo[i:i + size] for i in range(0, len(todo), size)]
        shared = {"evaluate": type(ev).evaluate, "state": state, "ref": ref.shapes,
                  "threshold": study.track_threshold}
        with client(scheduler, workers) as c:
            for rows in map_unordered(c, evaluate_chunk, chunks, shared, progress=progress,
                                      desc=f"study {study.name}"):
                store.add(rows)
        store.flush()
    store.consolidate()
    saved = json.loads((store.root / "reference.json").read_text())
    return StudyRun(store, len(todo), len(xs) - len(todo), np.array(saved["frequencies_hz"]), saved["check"],
                    time.perf_counter() - t0)
