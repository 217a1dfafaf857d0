"""Typed run parameters for the solvers with many options (OMA, diagnosis, calibration).

In the style of pyOMA-2's run parameters (``SSIRunParams``, pydantic with ``extra="forbid"``): each algorithm owns
a frozen dataclass of its settings; an unknown key or a bad value raises :class:`~handarm.core.errors.ParameterError`
naming it, and a result object records the settings it ran with (``asdict``).
"""

from __future__ import annotations

import dataclasses
import numbers
from collections.abc import Mapping
from typing import Any, TypeVar

from handarm.core.errors import ParameterError

S = TypeVar("S", bound="Settings")


@dataclasses.dataclass(frozen=True)
class Settings:
    """Base of the settings dataclasses: validated on construction, copied with :meth:`replace`."""

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Raise :class:`ParameterError` for a bad value (subclasses check their fields)."""

    @classmethod
    def of(cls: type[S], values: Mapping[str, Any] | None = None, **more: Any) -> S:
        """Settings from a mapping and keywords; an unknown key is an error naming it."""
        kw = {**(values or {}), **more}
        known = {f.name for f in dataclasses.fields(cls)}
        for key in kw:
            if key not in known:
                raise ParameterError(key, f"not a setting of {cls.__name__}; known: {', '.join(sorted(known))}")
        return cls(**kw)

    def replace(self: S, **changes: Any) -> S:
        """A copy with some settings changed (checked like :meth:`of`)."""
        return type(self).of({f.name: getattr(self, f.name) for f in dataclasses.fields(self)} | changes)

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def require_int(name: str, value: Any, low: int) -> None:
    """``value`` must be an integer >= ``low``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        raise ParameterError(name, f"must be an integer >= {low}, got {value!r}")


def require_in(name: str, value: Any, low: float, high: float) -> None:
    """``value`` must be a number in the open interval ``(low, high)``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not low < value < high:
        raise ParameterError(name, f"must be a number in ({low:g}, {high:g}), got {value!r}")
