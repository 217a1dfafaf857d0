"""OMA of a set of measurement files: the channels chosen once, every file identified by every estimator.

Files are repetitions and subjects of one experiment: each must have the first file's response channels
(:func:`~handarm.analysis.measurement.channels.require_same_channels`), and each file's modes are kept with the file
and subject they came from, never merged here (:mod:`~handarm.analysis.measurement.modes` groups them).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from handarm.analysis.measurement.channels import require_same_channels, select_channels
from handarm.analysis.measurement.format import read
from handarm.analysis.measurement.oma import OMAResult, OMASettings, identify
from handarm.geometry.sensors import RESPONSE_CHANNELS

#: The first paper's OMA band (its Fig. 3): the default highest frequency for hand-arm channels.
HAND_ARM_FMAX_HZ = 600.0


@dataclass
class BatchResult:
    """Per method: every file's modes (rows with ``file`` and ``subject``), the last file's result (its stability
    diagram), the seconds spent and each file's warnings; the channels and their quantities."""

    channels: list[str]
    quantities: dict[str, str]
    rows: dict[str, list[dict]] = field(default_factory=dict)
    last: dict[str, tuple[OMAResult, str]] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)
    warnings: dict[str, list[str]] = field(default_factory=dict)


def identify_files(files: list[Path], settings: OMASettings, methods: tuple[str, ...],
                   channels: list[str] | None = None) -> BatchResult:
    """Identify the modes of every file by every method on the chosen ``channels`` (default: every response
    channel of the first file); hand-arm channels without an ``fmax`` get :data:`HAND_ARM_FMAX_HZ`."""
    first = read(files[0])
    names = select_channels(first, channels)
    if settings.fmax is None and set(names) <= set(RESPONSE_CHANNELS):
        settings = settings.replace(fmax=HAND_ARM_FMAX_HZ)
    out = BatchResult(names, {c: first.quantity(c) for c in names}, {m: [] for m in methods}, {},
                      dict.fromkeys(methods, 0.0))
    for path in tqdm(files, desc="OMA", unit="file", disable=len(files) == 1):
        m = first if path == files[0] else read(path)
        require_same_channels(m, names, files[0].name)
        y, subj = m.data(names), str(m.meta.get("subject", path.stem))
        for method in methods:
            t1 = time.perf_counter()
            r = identify(y, m.fs_hz, settings.replace(method=method), progress=len(files) == 1)
            out.seconds[method] += time.perf_counter() - t1
            out.rows[method] += [{k: v for k, v in md.items() if k != "shape"} | {"file": path.name,
                                                                                    "subject": subj}
                                 for md in r.modes]
            out.last[method] = (r, path.stem)
            out.warnings.setdefault(method, []).extend(f"{path.name}: {w}" for w in r.settings["warnings"])
    return out
