"""Small I/O helpers shared by every pipeline step: atomic writes and the one place figures are saved.

Results are always written to a temporary file in the destination folder and renamed into place, so an
interrupted run never leaves a half-written file that a later step (or ``make``) would trust. Figures go through
:func:`pyplot` (matplotlib with the off-screen Agg backend, selected here once) and :func:`save_figure`.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from handarm.core.errors import DataFileError


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically and return the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_json(path: str | os.PathLike, obj: object) -> Path:
    """Write ``obj`` as indented JSON atomically."""
    return write_text(path, json.dumps(obj, indent=2, sort_keys=False) + "\n")


def read_csv(path: str | os.PathLike) -> list[dict[str, str]]:
    """Rows of a CSV file with a header row; a missing or unreadable file names itself."""
    path = Path(path)
    if not path.is_file():
        raise DataFileError(path, "not found")
    try:
        with open(path, newline="") as fh:
            return list(csv.DictReader(fh))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise DataFileError(path, f"not a CSV file ({exc})") from None


def _tomllib():
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    return tomllib


def parse_toml(text: str) -> dict:
    """The tables of a TOML text."""
    return _tomllib().loads(text)


def read_toml(path: str | os.PathLike, what: str = "file") -> dict:
    """The tables of a TOML file; a missing file or bad TOML raises :class:`DataFileError` naming it (``what``:
    the kind of file, for the message)."""
    path = Path(path)
    if not path.is_file():
        raise DataFileError(path, f"{what} not found")
    try:
        return parse_toml(path.read_text())
    except (_tomllib().TOMLDecodeError, UnicodeDecodeError) as exc:
        raise DataFileError(path, f"not valid TOML ({exc})") from None


def write_csv(path: str | os.PathLike, rows: list[dict], columns: list[str] | None = None) -> Path:
    """Write rows (dicts) as CSV atomically; floats keep 6 significant digits."""
    columns = columns or (list(rows[0]) if rows else [])
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return Path(path)


def pyplot():
    """``matplotlib.pyplot`` on the off-screen Agg backend (figures are files; no display is needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | os.PathLike, *, dpi: int = 110) -> Path:
    """Save a matplotlib figure as PNG atomically and close it."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    pyplot().close(fig)
    return Path(path)


def prune(folder: str | os.PathLike, keep, pattern: str) -> list[Path]:
    """Remove what a step wrote in an earlier run and not in this one: the entries of ``folder`` matching
    ``pattern`` whose names are not in ``keep`` (files, or folders with their files). Returns what was removed."""
    folder, keep, gone = Path(folder), set(keep), []
    for p in sorted(folder.glob(pattern)) if folder.is_dir() else []:
        if p.name not in keep:
            shutil.rmtree(p) if p.is_dir() else p.unlink()
            gone.append(p)
    return gone

