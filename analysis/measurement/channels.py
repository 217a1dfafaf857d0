"""Which channels of a measurement an output-only analysis uses.

The input is not an output: channels matching ``INPUT_PATTERNS`` (the hand-arm handle, ``handle.*``) and those
the file lists in its ``inputs`` metadata are left out by default; every other channel is a response. A user
picks channels by name or glob (``fnmatch``: ``floor*.x``, ``wrist.*``), in the order given. For hand-arm files
the default is therefore the six response channels of the first paper (wrist, elbow, shoulder along y_h and z_h).
"""

from __future__ import annotations

from fnmatch import fnmatchcase

from handarm.core.errors import DataFileError

INPUT_PATTERNS = ("handle.*",)


def input_channels(m) -> set[str]:
    """The channels of a measurement that are inputs (excitation), not responses."""
    listed = m.meta.get("inputs", [])
    listed = [listed] if isinstance(listed, str) else list(listed)
    return {c for c in m.channels if c in listed or any(fnmatchcase(c, p) for p in INPUT_PATTERNS)}


def select_channels(m, patterns=None) -> list[str]:
    """The response channels of ``m`` named by ``patterns`` (names or globs; None: every response channel)."""
    inputs = input_channels(m)
    if not patterns:
        chosen = [c for c in m.channels if c not in inputs]
        if not chosen:
            raise DataFileError(m.source, f"no response channel: every channel ({', '.join(m.channels)}) is an input")
        return chosen
    chosen = []
    for p in patterns:
        hits = [c for c in m.channels if fnmatchcase(c, p) and c not in chosen]
        if not hits and not any(fnmatchcase(c, p) for c in m.channels):
            raise DataFileError(m.source, f"no channel matches {p!r}; the file has {', '.join(m.channels)}")
        chosen += hits
    return chosen


def require_same_channels(m, expected: list[str], first: str) -> None:
    """Every file of a set must hold the channels chosen on the first one, in one quantity."""
    for c in expected:
        if c not in m.channels:
            raise DataFileError(m.source, f"missing channel {c!r}: expected {', '.join(expected)} (the channels "
                                          f"chosen on {first}); the file has {', '.join(m.channels)}")
