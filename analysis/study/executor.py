"""The one executor of the project's embarrassingly parallel work: dask.distributed.

:func:`client` gives a ``distributed.Client``: on a ``LocalCluster`` of process workers on this machine by default
(one single-threaded worker per core; process workers because gmsh is a process-wide singleton that must not run
in two threads, and because the BLAS and CHOLMOD threads of two workers would otherwise oversubscribe the cores:
dask's nanny starts each worker with ``OMP_NUM_THREADS=1`` and friends, and :func:`map_unordered` caps the BLAS
pools inside each task with threadpoolctl as well), or on any running scheduler given by its address.

:func:`map_unordered` submits one task per item with the shared state scattered **once per worker**
(``broadcast=True``: a worker deserialises it once and keeps it, however many tasks it runs), retries a task that
fails or whose worker dies (dask reschedules the tasks of a lost worker on the others), shows a progress bar and
yields results as they finish.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from typing import Any

from handarm.core.errors import ParameterError


@contextmanager
def client(scheduler: str | None = None, workers: int | None = None, *, timeout_s: float = 10.0) -> Iterator[Any]:
    """A dask client on ``scheduler`` (an address such as ``tcp://host:8786``, which must answer within
    ``timeout_s``) or on a new ``LocalCluster`` of ``workers`` processes (default: the CPU count), closed on
    exit."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        if workers is not None:
            raise ParameterError("workers", "applies to the local cluster only; a running scheduler has its own")
        try:
            c = Client(scheduler, timeout=f"{timeout_s}s")
        except (OSError, TimeoutError) as exc:
            raise ParameterError("scheduler", f"no dask scheduler answers at {scheduler!r} ({exc})") from None
        try:
            yield c
        finally:
            c.close()
        return
    n = workers or os.cpu_count() or 1
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ParameterError("workers", f"must be a positive integer, got {workers!r}")
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as c:
        yield c


def _call(fn: Callable, item: Any, shared: Any) -> Any:
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return fn(item, shared)


def map_unordered(c, fn: Callable[[Any, Any], Any], items: Iterable[Any], shared: Any = None, *, retries: int = 2,
                  progress: bool = True, desc: str = "tasks") -> Iterator[Any]:
    """``fn(item, shared)`` for every item on the cluster of client ``c``, yielded as each finishes."""
    from distributed import as_completed
    from tqdm import tqdm

    items = list(items)
    if not items:
        return
    state = c.scatter(shared, broadcast=True) if shared is not None else None
    futures = c.map(_call, [fn] * len(items), items, shared=state, retries=retries, pure=False)
    with tqdm(total=len(items), desc=desc, unit="task", disable=not progress) as bar:
        for fut in as_completed(futures):
            result = fut.result()
            fut.release()
            bar.update()
            yield result
