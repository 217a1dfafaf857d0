"""Property-based tests (hypothesis) of every reader of user files: measured data (CSV, NPZ, UFF), material
parameter files and subject files. Whatever a file holds, the reader returns a valid object or raises the
project's own error naming the file (or the parameter), never a raw exception; and reading writes nothing."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from handarm.analysis.measurement import format as mio
from handarm.core.errors import DataFileError, HandarmError, ParameterError
from handarm.fem.materials import load_parameters
from handarm.geometry.anthropometry import load_subject

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
NAMES = st.sampled_from(["handle.z", "wrist.z", "wrist.y", "elbow.z", "time_s", "fs_hz", "meta", "units", "x", ""])
SCALARS = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
                    st.booleans())


def _read_checked(path: Path, reader):
    """Read ``path``; a failure must be the project's error naming the file; nothing may be written beside it."""
    before = sorted(p.name for p in path.parent.iterdir())
    try:
        out = reader(path)
    except DataFileError as exc:
        assert path.name in str(exc), exc
        out = None
    except ParameterError as exc:
        assert str(exc).startswith("parameter '"), exc
        out = None
    assert sorted(p.name for p in path.parent.iterdir()) == before
    return out


def _check_measurement(m) -> None:
    if m is not None:
        assert m.fs_hz > 0 and all(np.all(np.isfinite(x)) for x in m.channels.values())


@SETTINGS
@given(header=st.lists(st.text(alphabet="#: =,.\n0123456789abcdefhsz_-", max_size=30), max_size=5),
       names=st.lists(NAMES, min_size=1, max_size=4),
       rows=st.lists(st.lists(st.one_of(st.floats(allow_nan=True), st.text(alphabet="0123456789.-e", max_size=5)),
                              min_size=0, max_size=5), max_size=6))
def test_measurement_csv_reader_never_raises_raw(tmp_path, header, names, rows):
    text = "".join(f"# {h}\n" for h in header) + ",".join(names) + "\n"
    text += "".join(",".join(str(v) for v in r) + "\n" for r in rows)
    path = tmp_path / "m.csv"
    path.write_text(text)
    _check_measurement(_read_checked(path, mio.read))


@SETTINGS
@given(data=st.binary(max_size=300))
@pytest.mark.parametrize("suffix", [".csv", ".npz", ".uff"])
def test_measurement_readers_on_arbitrary_bytes(tmp_path, suffix, data):
    path = tmp_path / f"m{suffix}"
    path.write_bytes(data)
    _check_measurement(_read_checked(path, mio.read))


@SETTINGS
@given(entries=st.dictionaries(NAMES.filter(bool), st.one_of(
           st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=8),
           st.lists(st.text(max_size=3), min_size=1, max_size=3),
           st.floats(allow_nan=True), st.text(max_size=20),
           st.dictionaries(st.text(max_size=5), SCALARS, max_size=3).map(json.dumps)), max_size=5))
def test_measurement_npz_reader_never_raises_raw(tmp_path, entries):
    path = tmp_path / "m.npz"
    buf = io.BytesIO()
    np.savez(buf, **{k: np.asarray(v) for k, v in entries.items()})
    path.write_bytes(buf.getvalue())
    _check_measurement(_read_checked(path, mio.read))


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) and np.isfinite(v) else (str(v) if isinstance(v, int) else
                                                                               "nan")
    return json.dumps(str(v))


TABLE = st.dictionaries(st.sampled_from(["E_MPa", "rho", "nu", "E", "density"]),
                        st.one_of(st.floats(-1e4, 1e5), st.integers(-10, 10**5), st.text(max_size=4), st.booleans()),
                        max_size=4)


@SETTINGS
@given(name=st.one_of(st.none(), st.text(alphabet="abc _", max_size=8)),
       sections=st.dictionaries(st.sampled_from(["materials", "overrides", "extra"]),
                                st.dictionaries(st.sampled_from(["trunk", "joint", "muscle_tissue", "bone",
                                                                 "forearm_muscle"]), TABLE, max_size=3), max_size=3))
def test_parameter_files_never_raise_raw(tmp_path, name, sections):
    lines = [] if name is None else [f"name = {json.dumps(name)}"]
    for sec, tables in sections.items():
        for mat, props in tables.items():
            lines.append(f"[{sec}.{mat}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in props.items()]
    path = tmp_path / "p.toml"
    path.write_text("\n".join(lines) + "\n")
    p = _read_checked(path, load_parameters)
    if p is not None:  # every material the file sets is what the file says
        for mat, props in sections.get("materials", {}).items():
            assert p.materials[mat].E == pytest.approx(float(props["E_MPa"]) * 1e6)


@SETTINGS
@given(values=st.dictionaries(st.sampled_from(["forearm_length", "hand_length", "weight", "height", "shoe_size",
                                               "name", "wrist_width"]),
                              st.one_of(st.floats(-50, 300), st.integers(-5, 300), st.text(max_size=4),
                                        st.booleans()), max_size=4))
def test_subject_files_never_raise_raw(tmp_path, values):
    path = tmp_path / "s.toml"
    path.write_text("\n".join(f"{k} = {_toml_value(v)}" for k, v in values.items()) + "\n")
    s = _read_checked(path, load_subject)
    if s is not None and isinstance(values.get("forearm_length"), (int, float)):
        assert s.forearm_length == pytest.approx(0.01 * float(values["forearm_length"]))


VALUES = st.one_of(st.floats(-1e3, 1e10), st.integers(-3, 300), st.text(alphabet="abfeglovcinsd_.", max_size=8),
                   st.booleans(), st.lists(st.floats(0.1, 3), max_size=3))


@SETTINGS
@given(model=st.dictionaries(st.sampled_from(["kind", "condition", "mesh_size", "n_modes", "n_dof", "colour"]),
                             st.one_of(st.sampled_from(["fe", "glove", "chain", "shoulder_motion", "x"]), VALUES),
                             max_size=4),
       design=st.dictionaries(st.sampled_from(["kind", "n", "seed", "subjects", "size"]),
                              st.one_of(st.sampled_from(["saltelli", "sobol", "lhs", "grid", "subjects"]), VALUES),
                              max_size=3),
       inputs=st.lists(st.dictionaries(st.sampled_from(["name", "dist", "low", "high", "mean", "sd", "scale", "x"]),
                                       st.one_of(st.sampled_from(["trunk.E", "k10", "m1", "subject.hand_length",
                                                                  "elbow_angle", "normal", "loguniform"]), VALUES),
                                       max_size=4), max_size=3))
def test_study_files_never_raise_raw(tmp_path, model, design, inputs):
    from handarm.analysis.study.design import samples
    from handarm.analysis.study.evaluators import evaluator_for
    from handarm.analysis.study.spec import load_study

    lines = []
    for name, table in (("model", model), ("design", design)):
        lines.append(f"[{name}]")
        lines += [f"{k} = {json.dumps(v) if isinstance(v, list) else _toml_value(v)}" for k, v in table.items()]
    for entry in inputs:
        lines.append("[[inputs]]")
        lines += [f"{k} = {json.dumps(v) if isinstance(v, list) else _toml_value(v)}" for k, v in entry.items()]
    path = tmp_path / "study.toml"
    path.write_text("\n".join(lines) + "\n")

    def read(p):
        st_ = load_study(p)
        evaluator_for(st_)
        if st_.design.runs(len(st_.inputs)) <= 2000:
            xs = samples(st_)
            assert len(xs) == st_.design.runs(len(st_.inputs))
            for inp in st_.inputs:  # every value inside its bounds
                lo, hi = inp.low if inp.low is not None else -np.inf, inp.high if inp.high is not None else np.inf
                assert all(lo - 1e-9 * abs(lo) <= x[inp.name] <= hi + 1e-9 * abs(hi) for x in xs)
        return st_

    _read_checked(path, read)


def test_corrupt_npz_metadata_names_the_file(tmp_path):
    path = tmp_path / "bad.npz"
    np.savez(path, fs_hz=100.0, meta="{not json", **{"handle.z": np.ones(10)})
    with pytest.raises(DataFileError, match="bad.npz.*meta"):
        mio.read(path)


def test_errors_are_the_projects_own():
    assert issubclass(DataFileError, HandarmError) and issubclass(ParameterError, HandarmError)


def test_prune_removes_only_an_earlier_runs_leftovers(tmp_path):
    """A step's folder keeps what this run wrote and loses the entries of an earlier run (files or folders), and
    nothing outside the pattern."""
    from handarm.core.io import prune, write_text

    for name in ("a.toml", "old.toml", "notes.txt"):
        write_text(tmp_path / "v" / name, "x")
    for name in ("keep", "stale"):
        write_text(tmp_path / "m" / name / "resonances.csv", "x")
    assert [p.name for p in prune(tmp_path / "v", {"a.toml"}, "*.toml")] == ["old.toml"]
    assert sorted(p.name for p in (tmp_path / "v").iterdir()) == ["a.toml", "notes.txt"]
    prune(tmp_path / "m", {"keep"}, "*/")
    assert [p.name for p in (tmp_path / "m").iterdir()] == ["keep"]
    assert prune(tmp_path / "absent", set(), "*") == []
