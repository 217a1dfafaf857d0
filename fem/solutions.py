"""One eigensolution per system: a content-addressed store of solved modes, shared by every step and every run.

Every pipeline step that needs an arm's modes (calibration, modal, harmonic, impedance, power, fidelity, diagnosis,
OMA check, laboratory) asks :func:`~handarm.fem.modal.modal_analysis` or :func:`~handarm.fem.modal.modes_up_to`
for them; both look here first. A solution is stored under a key made of

- the system's matrices themselves (``K`` and ``M`` in canonical CSR form, hashed with BLAKE2b), so a changed mesh,
  parameter set, boundary condition, grip or assembly code gives a new key by construction: a stale result is
  impossible, not merely unlikely;
- the eigensolver's settings (shift, tolerance, factorisation) and the code version of the FE package: a hash of every
  ``fem/*.py`` source file, so an edited FE module also gives a new key (conservative: an edit anywhere in ``fem/``
  solves again);
- the versions of numpy and scipy (ARPACK's round-off is theirs).

What is stored is free of factorisations (modes, eigenvalues and residuals; a factor cannot be saved and costs a
second or less to remake). One entry per key holds the most modes solved so far: a request for fewer modes, or for
the modes below a lower cut-off, is served from it (the first ``n`` of an ARPACK solution for more modes equal those
of a solution for ``n`` to its tolerance, 1e-10 relative on the eigenvalues: the cache's round-off).

Two tiers: a small in-process memory (:data:`MEMORY_BYTES`) and, when a folder is set, files ``<key>.npz`` there,
written atomically (an interrupted write leaves no entry; a damaged file is ignored and solved again). The
pipeline sets ``results/cache/`` (not in git); a library user sets a folder with :func:`use_folder` or the
environment variable ``HANDARM_CACHE`` (``HANDARM_CACHE=off`` turns both tiers off). The folder can be deleted at
any time: it only ever saves work.
"""

from __future__ import annotations

import functools
import hashlib
import os
from collections import OrderedDict
from pathlib import Path

import numpy as np
import scipy
import scipy.sparse as sp

from handarm.core.io import atomic_path

#: Bytes of mode shapes kept in memory (least recently used entries leave first).
MEMORY_BYTES = 1_000_000_000
#: Bytes of entries kept in the folder (oldest files removed first when a new entry is stored).
FOLDER_BYTES = 4_000_000_000
#: The environment variable naming the folder (or ``off``).
ENV = "HANDARM_CACHE"

_memory: OrderedDict[str, tuple] = OrderedDict()
_state: dict = {"folder": None, "enabled": True, "solves": 0, "hits": 0}


def use_folder(folder: str | os.PathLike | None) -> None:
    """Store solutions in ``folder`` from now on (``None``: memory only)."""
    _state["folder"] = None if folder is None else Path(folder)


def enable(on: bool = True) -> None:
    """Turn the cache on or off (off: every request solves; the benchmark's baseline)."""
    _state["enabled"] = bool(on)
    if not on:
        _memory.clear()


def clear_memory() -> None:
    """Forget the in-process tier (the folder stays)."""
    _memory.clear()


def statistics() -> dict[str, int]:
    """How many requests solved and how many were served from the store, since the process started."""
    return {"solves": _state["solves"], "hits": _state["hits"]}


def _folder() -> Path | None:
    env = os.environ.get(ENV)
    if env:
        return None if env.lower() == "off" else Path(env)
    return _state["folder"]


def enabled() -> bool:
    return _state["enabled"] and os.environ.get(ENV, "").lower() != "off"


def sources_hash(folder: str | os.PathLike) -> str:
    """A hash of the names and contents of the ``*.py`` files in ``folder`` and of the numeric libraries' versions."""
    h = hashlib.blake2b(digest_size=16)
    for f in sorted(Path(folder).glob("*.py")):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    h.update(f"numpy {np.__version__} scipy {scipy.__version__}".encode())
    return h.hexdigest()


@functools.cache
def code_version() -> str:
    """The code version of the FE package: :func:`sources_hash` of its folder (read once per process)."""
    return sources_hash(Path(__file__).parent)


def _update(h, A) -> None:
    if sp.issparse(A):
        A = sp.csr_matrix(A, dtype=float, copy=True)
        A.sum_duplicates()
        A.sort_indices()
        A.eliminate_zeros()
        h.update(np.asarray(A.shape, np.int64).tobytes())
        for a in (A.indptr.astype(np.int64), A.indices.astype(np.int64), A.data):
            h.update(np.ascontiguousarray(a).tobytes())
    else:
        A = np.ascontiguousarray(A, dtype=float)
        h.update(np.asarray(A.shape, np.int64).tobytes())
        h.update(A.tobytes())


def system_key(K, M, **settings) -> str:
    """The key of the eigenproblem ``K phi = lambda M phi`` solved with ``settings`` (module docstring)."""
    h = hashlib.blake2b(digest_size=20)
    _update(h, K)
    _update(h, M)
    h.update(repr(sorted(settings.items())).encode())
    h.update(code_version().encode())
    return h.hexdigest()


def lookup(key: str) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The stored ``(eigenvalues, shapes, residuals)`` of ``key``, or ``None``."""
    if not enabled():
        return None
    if key in _memory:
        _memory.move_to_end(key)
        return _memory[key]
    folder = _folder()
    if folder is None or not (folder / f"{key}.npz").is_file():
        return None
    try:
        with np.load(folder / f"{key}.npz") as z:
            hit = (z["eigenvalues"], z["shapes"], z["residuals"])
    except (OSError, ValueError, KeyError):  # a damaged entry only costs a solve
        return None
    _remember(key, hit)
    return hit


def store(key: str, eigenvalues: np.ndarray, shapes: np.ndarray, residuals: np.ndarray) -> None:
    """Keep a solution unless the store already holds at least as many modes of ``key``."""
    if not enabled():
        return
    old = _memory.get(key)
    if old is not None and old[0].size >= eigenvalues.size:
        return
    hit = (eigenvalues, shapes, residuals)
    _remember(key, hit)
    folder = _folder()
    if folder is None:
        return
    folder.mkdir(parents=True, exist_ok=True)
    with atomic_path(folder / f"{key}.npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, eigenvalues=eigenvalues, shapes=shapes, residuals=residuals)
    _trim(folder)


def count(hit: bool) -> None:
    _state["hits" if hit else "solves"] += 1


def _remember(key: str, hit: tuple) -> None:
    _memory[key] = hit
    _memory.move_to_end(key)
    while len(_memory) > 1 and sum(v[1].nbytes for v in _memory.values()) > MEMORY_BYTES:
        _memory.popitem(last=False)


def _trim(folder: Path) -> None:
    files = sorted(folder.glob("*.npz"), key=lambda f: f.stat().st_mtime)
    total = sum(f.stat().st_size for f in files)
    while len(files) > 1 and total > FOLDER_BYTES:
        f = files.pop(0)
        total -= f.stat().st_size
        f.unlink(missing_ok=True)
