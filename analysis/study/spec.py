"""What a study is: the model, the varied inputs with their distributions, the design and the outputs.

A study file (TOML) names them; :func:`load_study` reads it and :class:`Study` checks every field, so a typo is an
error naming the field and the file, never a silently ignored key. Example::

    name = "table2_materials_shoulder_motion"

    [model]
    kind = "fe"                  # fe | glove | chain
    condition = "shoulder_motion"

    [design]
    kind = "saltelli"            # saltelli | sobol | lhs | grid | subjects
    n = 128                      # Saltelli: base samples N (N (d + 2) model runs); sobol, lhs: runs; grid: levels
    seed = 1

    [[inputs]]
    name = "cortical_bone.E"     # material.E / material.rho, region.E / region.rho, subject.<Table 1 key>,
    dist = "loguniform"          # elbow_angle (deg), or a glove-arm parameter (k10, c10, mg3, ...)

Bounds that are not given default to the documented range of the input: Table 2 (and the documented trunk and
joint ranges of :mod:`handarm.fem.materials`) for material properties, Table 1's range for a body measurement,
90-180 deg for the elbow. A glove-arm parameter has no documented range: give ``low``/``high`` or ``scale`` (a
pair of factors on its Table 3 value).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from handarm.core.errors import DataFileError, ParameterError
from handarm.core.io import read_toml
from handarm.core.reference import table1
from handarm.fem.conditions import CONDITIONS
from handarm.fem.materials import MATERIALS, RANGES
from handarm.geometry.anthropometry import MEASUREMENT_SCALE

DISTRIBUTIONS = ("uniform", "loguniform", "normal")
DESIGNS = ("saltelli", "sobol", "lhs", "grid", "subjects")
MODELS = ("fe", "glove", "chain")
#: The most model runs one study may ask for (a guard against a typo in ``n``: a grid grows as n^d).
MAX_RUNS = 10**7
#: Elbow angles the layout builds (deg): the paper's extended arm to the ISO 10068 right angle.
ELBOW_RANGE = (90.0, 180.0)


@dataclass(frozen=True)
class Input:
    """One varied input: its name, distribution and bounds (SI units; degrees for the elbow).

    ``normal`` uses ``mean`` and ``sd`` and is truncated to ``[low, high]`` when they are given.
    """

    name: str
    dist: str = "uniform"
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    sd: float | None = None

    @property
    def kind(self) -> str:
        """``material``, ``region``, ``subject``, ``elbow`` or ``parameter`` (glove and chain models)."""
        head, _, tail = self.name.partition(".")
        if self.name == "elbow_angle":
            return "elbow"
        if head == "subject":
            return "subject"
        if tail in ("E", "rho"):
            return "material" if head in MATERIALS else "region"
        return "parameter"

    @property
    def geometric(self) -> bool:
        """Whether the input changes the mesh (so each sample re-meshes)."""
        return self.kind in ("subject", "elbow")


def documented_bounds(name: str) -> tuple[float, float] | None:
    """The documented range of an input (module docstring), or None when there is none."""
    head, _, tail = name.partition(".")
    if name == "elbow_angle":
        return ELBOW_RANGE
    if head == "subject":
        if tail not in MEASUREMENT_SCALE:
            raise ParameterError(name, f"not a Table 1 measurement; known: {', '.join(MEASUREMENT_SCALE)}")
        row = table1()[tail]
        return row.low * MEASUREMENT_SCALE[tail], row.high * MEASUREMENT_SCALE[tail]
    if head in MATERIALS and tail in ("E", "rho"):
        r = RANGES[head][tail]
        return r.low, r.high
    return None


def make_input(d: Mapping[str, Any], nominal: Mapping[str, float] | None = None, where: str = "input") -> Input:
    """An :class:`Input` from a study file's ``[[inputs]]`` entry (``scale`` multiplies ``nominal[name]``)."""
    known = {"name", "dist", "low", "high", "mean", "sd", "scale"}
    extra = sorted(set(d) - known)
    if extra:
        raise ParameterError(f"{where}.{extra[0]}", f"unknown key; known: {', '.join(sorted(known))}")
    if not isinstance(d.get("name"), str):
        raise ParameterError(f"{where}.name", "every input needs a name")
    name, dist = d["name"], d.get("dist", "uniform")
    if dist not in DISTRIBUTIONS:
        raise ParameterError(f"{name}.dist", f"unknown {dist!r}; known: {', '.join(DISTRIBUTIONS)}")
    vals = {k: d.get(k) for k in ("low", "high", "mean", "sd")}
    for k, v in vals.items():
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)):
            raise ParameterError(f"{name}.{k}", f"must be a finite number, got {v!r}")
    if "scale" in d:
        s = d["scale"]
        base = (nominal or {}).get(name)
        if base is None:
            raise ParameterError(f"{name}.scale", "a scale needs a nominal value; this input has none")
        if not (isinstance(s, list) and len(s) == 2 and all(isinstance(x, (int, float)) and x > 0 for x in s)):
            raise ParameterError(f"{name}.scale", f"must be two positive factors [low, high], got {s!r}")
        vals["low"], vals["high"] = base * min(s), base * max(s)
    if dist != "normal" and (vals["low"] is None or vals["high"] is None):
        doc = documented_bounds(name)
        if doc is None:
            raise ParameterError(name, "has no documented range: give low and high (or scale)")
        vals["low"] = doc[0] if vals["low"] is None else vals["low"]
        vals["high"] = doc[1] if vals["high"] is None else vals["high"]
    if dist == "normal" and (vals["mean"] is None or vals["sd"] is None or vals["sd"] <= 0):
        raise ParameterError(name, "a normal input needs mean and a positive sd")
    lo, hi = vals["low"], vals["high"]
    if lo is not None and hi is not None and not lo < hi:
        raise ParameterError(name, f"low ({lo:g}) must be below high ({hi:g})")
    if dist == "loguniform" and lo <= 0:
        raise ParameterError(f"{name}.low", "a log-uniform input needs positive bounds")
    return Input(name, dist, **vals)


@dataclass(frozen=True)
class Design:
    """How the input space is sampled (:mod:`handarm.analysis.study.design`)."""

    kind: str = "saltelli"
    n: int = 64
    seed: int = 0
    subjects: tuple[str, ...] = ("low", "mean", "high")

    def __post_init__(self) -> None:
        if self.kind not in DESIGNS:
            raise ParameterError("design.kind", f"unknown {self.kind!r}; known: {', '.join(DESIGNS)}")
        if isinstance(self.n, bool) or not isinstance(self.n, int) or self.n < (0 if self.kind == "subjects" else 1):
            raise ParameterError("design.n", f"must be a positive integer, got {self.n!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError("design.seed", f"must be an integer >= 0, got {self.seed!r}")
        from handarm.geometry.anthropometry import SUBJECTS

        bad = [x for x in self.subjects if x not in SUBJECTS]
        if bad:
            raise ParameterError("design.subjects", f"unknown subject {bad[0]!r}; known: {', '.join(SUBJECTS)}")

    def runs(self, d: int) -> int:
        """How many model runs the design makes over ``d`` inputs."""
        return {"saltelli": self.n * (d + 2), "grid": self.n ** d,
                "subjects": len(self.subjects) + self.n}.get(self.kind, self.n)


@dataclass(frozen=True)
class Study:
    """A whole study: ``model`` settings (:mod:`handarm.analysis.study.evaluators`), inputs, design, tracking.

    ``track_threshold``: the smallest MAC at which a sample's mode counts as the reference mode's partner (below
    it the mode is ``lost`` in that sample). ``chunk``: samples per task (0: chosen from the model, one per task
    when each re-meshes).
    """

    name: str
    model: Mapping[str, Any]
    inputs: tuple[Input, ...]
    design: Design = field(default_factory=Design)
    track_threshold: float = 0.8
    chunk: int = 0

    def __post_init__(self) -> None:
        if not self.name or not all(c.isalnum() or c in "_-" for c in self.name):
            raise ParameterError("name", f"must be letters, digits, '_' or '-', got {self.name!r}")
        kind = self.model.get("kind")
        if kind not in MODELS:
            raise ParameterError("model.kind", f"unknown {kind!r}; known: {', '.join(MODELS)}")
        if kind == "fe" and self.model.get("condition", "shoulder_motion") not in CONDITIONS:
            raise ParameterError("model.condition", f"unknown; known: {', '.join(CONDITIONS)}")
        names = [i.name for i in self.inputs]
        if len(set(names)) != len(names):
            raise ParameterError("inputs", "an input is listed twice")
        if not self.inputs and self.design.kind != "subjects":
            raise ParameterError("inputs", "a study needs at least one varied input")
        if self.design.runs(len(self.inputs)) > MAX_RUNS:
            raise ParameterError("design.n", f"{self.design.runs(len(self.inputs))} model runs; at most {MAX_RUNS:g}")
        if not 0.0 < self.track_threshold < 1.0:
            raise ParameterError("track_threshold", f"must be in (0, 1), got {self.track_threshold!r}")
        if isinstance(self.chunk, bool) or not isinstance(self.chunk, int) or self.chunk < 0:
            raise ParameterError("chunk", f"must be an integer >= 0, got {self.chunk!r}")

    @property
    def geometric(self) -> bool:
        return self.design.kind == "subjects" or any(i.geometric for i in self.inputs)

    def as_dict(self) -> dict:
        """JSON-serialisable form (written beside the store; a resumed run must match it)."""
        import dataclasses

        return {"name": self.name, "model": dict(self.model), "inputs": [dataclasses.asdict(i) for i in self.inputs],
                "design": {**dataclasses.asdict(self.design), "subjects": list(self.design.subjects)},
                "track_threshold": self.track_threshold, "chunk": self.chunk}


def study_of(data: Mapping[str, Any], nominal: Mapping[str, float] | None = None) -> Study:
    """A :class:`Study` from the mapping a study file holds (see the module docstring)."""
    known = {"name", "model", "inputs", "design", "track_threshold", "chunk"}
    extra = sorted(set(data) - known)
    if extra:
        raise ParameterError(extra[0], f"unknown entry; known: {', '.join(sorted(known))}")
    design = data.get("design", {})
    if not isinstance(design, Mapping) or set(design) - {"kind", "n", "seed", "subjects"}:
        raise ParameterError("design", "must be a table with kind, n, seed (and subjects for kind = 'subjects')")
    raw = data.get("inputs", [])
    if not isinstance(raw, list) or not all(isinstance(d, Mapping) for d in raw):
        raise ParameterError("inputs", "must be an array of tables ([[inputs]])")
    model = data.get("model")
    if not isinstance(model, Mapping):
        raise ParameterError("model", "a study needs a [model] table with its kind")
    d = {k: v for k, v in design.items() if k != "subjects"}
    if "subjects" in design:
        if not isinstance(design["subjects"], list):
            raise ParameterError("design.subjects", "must be a list of subject names")
        d["subjects"] = tuple(design["subjects"])
    thr = data.get("track_threshold", 0.8)
    if isinstance(thr, bool) or not isinstance(thr, (int, float)):
        raise ParameterError("track_threshold", f"must be a number in (0, 1), got {thr!r}")
    return Study(name=str(data.get("name", "study")), model=dict(model),
                 inputs=tuple(make_input(x, nominal, f"inputs[{i}]") for i, x in enumerate(raw)),
                 design=Design(**d), track_threshold=float(thr), chunk=data.get("chunk", 0))


def load_study(path: str | Path) -> Study:
    """Read a study file; every error names the file and the field."""
    from handarm.analysis.study.evaluators import nominal_values

    path = Path(path)
    data = read_toml(path, "study file")
    data.setdefault("name", path.stem)
    try:
        model = data.get("model")
        return study_of(data, nominal_values(model if isinstance(model, Mapping) else {}))
    except (ValueError, TypeError) as exc:  # HandarmError is a ValueError
        raise DataFileError(path, str(exc)) from None
