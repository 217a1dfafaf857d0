"""Anthropometry: the body measurements a hand-arm model is built from.

The segment dimensions come from Table 1 of Adewusi, Thomas, Vu & Li (the first source paper), the mean of the six
subjects whose transmissibility was measured. The paper publishes only the range, mean and standard deviation, not
the individual subjects, so the named subjects are ``mean`` (the paper's model), ``low`` and ``high`` (the lower and
upper ends of every range: the smallest and the largest arm consistent with the table). Any other person is given
as a TOML file with the same keys (in centimetres and kilograms, as in Table 1), or as overrides on the command line.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields
from pathlib import Path

from handarm.core.errors import DataFileError, ParameterError, require_positive
from handarm.core.io import read_toml
from handarm.core.reference import table1

#: Table 1 keys used by the model, with the unit conversion to SI (cm -> m).
_TABLE1_KEYS = {
    "height": 0.01,
    "weight": 1.0,
    "hand_length": 0.01,
    "hand_width_at_metacarpal": 0.01,
    "hand_thickness": 0.01,
    "wrist_width": 0.01,
    "forearm_width": 0.01,
    "elbow_width": 0.01,
    "forearm_length": 0.01,
    "upper_arm_width": 0.01,
    "upper_arm_length": 0.01,
}

SUBJECTS = ("mean", "low", "high")
#: The Table 1 measurements a model is built from, and their factor from Table 1's unit to SI (cm -> m).
MEASUREMENT_SCALE: dict[str, float] = dict(_TABLE1_KEYS)


@dataclass(frozen=True)
class Subject:
    """Body measurements of one person, in SI units (m, kg).

    Widths are the projected widths of Table 1 (in the model plane); lengths are segment lengths
    (upper arm: acromion to elbow; forearm: elbow to wrist; hand: wrist crease to the tip of the middle finger).
    """

    name: str
    height: float
    weight: float
    hand_length: float
    hand_width_at_metacarpal: float
    hand_thickness: float
    wrist_width: float
    forearm_width: float
    elbow_width: float
    forearm_length: float
    upper_arm_width: float
    upper_arm_length: float

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name != "name":
                require_positive(f.name, getattr(self, f.name))

    def replace(self, **changes: float) -> Subject:
        """Return a copy with some measurements changed (SI units); unknown keys raise ParameterError."""
        known = {f.name for f in fields(self)}
        for key in changes:
            if key not in known:
                raise ParameterError(key, f"not a subject measurement; known: {sorted(known - {'name'})}")
        return dataclasses.replace(self, **changes)


def subject(name: str = "mean") -> Subject:
    """Return a named subject built from Table 1 (``mean``, ``low`` or ``high``)."""
    columns = {"mean": "mean", "low": "low", "high": "high"}
    if name not in columns:
        raise ParameterError("subject", f"unknown subject {name!r}; known: {', '.join(SUBJECTS)} or a TOML file")
    rows = table1()
    values = {key: getattr(rows[key], columns[name]) * scale for key, scale in _TABLE1_KEYS.items()}
    return Subject(name=name, **values)


def load_subject(path: str | Path) -> Subject:
    """Read a subject from a TOML file of Table 1 keys (lengths in cm, weight in kg).

    Missing keys take the Table 1 mean, so a file may give only the measurements that differ.
    """
    path = Path(path)
    data = read_toml(path, "subject file")
    data = data.get("subject", data)
    base = subject("mean")
    changes: dict[str, float] = {}
    for key, value in data.items():
        if key == "name":
            continue
        if key not in _TABLE1_KEYS:
            raise DataFileError(path, f"unknown measurement {key!r}; known: {sorted(_TABLE1_KEYS)}")
        if not isinstance(value, (int, float)):
            raise DataFileError(path, f"measurement {key!r} must be a number, got {value!r}")
        changes[key] = require_positive(key, value) * _TABLE1_KEYS[key]
    return base.replace(name=str(data.get("name", path.stem)), **changes)


def resolve_subject(spec: str | Path) -> Subject:
    """A subject from a name (``mean``/``low``/``high``) or a path to a TOML file."""
    spec = str(spec)
    if spec in SUBJECTS:
        return subject(spec)
    if spec.endswith(".toml"):
        return load_subject(spec)
    raise ParameterError("subject", f"unknown subject {spec!r}; known: {', '.join(SUBJECTS)} or a .toml file")
