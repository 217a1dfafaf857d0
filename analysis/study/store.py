"""The on-disk store of a study: one row per sample, streamed as results arrive, so an interrupted study resumes.

Layout of ``<out>/``:

- ``study.json``: the study's definition. A resumed run must match it, so rows of two different studies never
  mix (a changed study needs a new folder, and the error says so);
- ``parts/part-<n>.parquet``: rows as they finished, written atomically (temporary file and rename), so a killed
  run leaves only whole parts. Rows are flushed every ``flush_rows`` rows or ``flush_s`` seconds;
- ``samples.parquet``: every part merged, one row per sample id in design order, written when all samples are in.

A sample id that appears in two parts (a task that finished twice, e.g. after a worker was lost just as it
reported) is kept once: the first row wins, so nothing is counted twice.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from handarm.core.errors import DataFileError
from handarm.core.io import atomic_path, write_json


class SampleStore:
    """Rows of one study in ``root`` (module docstring)."""

    def __init__(self, root: str | Path, definition: dict, *, flush_rows: int = 64, flush_s: float = 5.0):
        self.root = Path(root)
        self.parts = self.root / "parts"
        self.flush_rows, self.flush_s = flush_rows, flush_s
        self._buffer: list[dict] = []
        self._last = time.monotonic()
        manifest = self.root / "study.json"
        if manifest.exists():
            try:
                old = json.loads(manifest.read_text())
            except json.JSONDecodeError as exc:
                raise DataFileError(manifest, f"not valid JSON ({exc})") from None
            if old != json.loads(json.dumps(definition)):
                raise DataFileError(manifest, "holds a different study: write the new study to another folder "
                                              "(--out) or delete this one")
        else:
            write_json(manifest, definition)
        self.parts.mkdir(parents=True, exist_ok=True)

    def done(self) -> set[int]:
        """Sample ids already stored."""
        ids: set[int] = set()
        for p in sorted(self.parts.glob("part-*.parquet")):
            ids.update(pq.read_table(p, columns=["sample"]).column("sample").to_pylist())
        return ids

    def add(self, rows: list[dict]) -> None:
        """Buffer rows; flush when the buffer is large or old enough."""
        self._buffer += rows
        if len(self._buffer) >= self.flush_rows or time.monotonic() - self._last >= self.flush_s:
            self.flush()

    def flush(self) -> None:
        if not self._buffer:
            return
        n = 1 + max((int(p.stem.split("-")[1]) for p in self.parts.glob("part-*.parquet")), default=-1)
        with atomic_path(self.parts / f"part-{n:05d}.parquet") as tmp:
            pq.write_table(pa.Table.from_pylist(self._buffer), tmp)
        self._buffer, self._last = [], time.monotonic()

    def table(self) -> pa.Table:
        """Every stored row, one per sample id (first wins), sorted by id."""
        files = sorted(self.parts.glob("part-*.parquet"))
        if not files:
            raise DataFileError(self.parts, "no stored samples")
        tables = [pq.read_table(p) for p in files]
        t = pa.concat_tables(tables, promote_options="default")
        rows, seen = [], set()
        for r in t.to_pylist():
            if r["sample"] not in seen:
                seen.add(r["sample"])
                rows.append(r)
        rows.sort(key=lambda r: r["sample"])
        return pa.Table.from_pylist(rows)

    def consolidate(self) -> Path:
        """Write ``samples.parquet`` (module docstring) and return its path."""
        with atomic_path(self.root / "samples.parquet") as tmp:
            pq.write_table(self.table(), tmp)
        return self.root / "samples.parquet"
