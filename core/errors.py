"""Errors raised for bad input.

Every check in handarm raises one of these with a message that names the offending parameter, file or channel,
so that a user never has to read a traceback from deep inside numpy or gmsh.
"""

from __future__ import annotations


class HandarmError(ValueError):
    """Base class of all input errors raised by handarm."""


class ParameterError(HandarmError):
    """A geometry, material, damping or analysis parameter is invalid."""

    def __init__(self, name: str, message: str):
        self.name = name
        super().__init__(f"parameter '{name}': {message}")


class DataFileError(HandarmError):
    """A data file is missing, malformed or inconsistent."""

    def __init__(self, path: object, message: str):
        self.path = str(path)
        super().__init__(f"file '{path}': {message}")


def require_positive(name: str, value: float) -> float:
    """Return ``value`` as float if it is finite and > 0, else raise :class:`ParameterError`."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, f"must be a number, got {value!r}") from None
    if not (v > 0.0) or v != v or v == float("inf"):
        raise ParameterError(name, f"must be a positive finite number, got {value!r}")
    return v
