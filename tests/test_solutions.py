"""The store of solved modes (handarm.fem.solutions): one eigensolution per system, never a stale one."""

from __future__ import annotations

import shutil

import numpy as np
import pytest


@pytest.fixture
def store(tmp_path, monkeypatch):
    """A fresh, empty store in its own folder."""
    from handarm.fem import solutions

    monkeypatch.setenv(solutions.ENV, str(tmp_path / "cache"))
    solutions.clear_memory()
    yield solutions
    solutions.clear_memory()


def _counts(solutions):
    s = solutions.statistics()
    return s["solves"], s["hits"]


def test_a_second_request_is_served_and_equals_a_fresh_solve(store, arm_model, params):
    from handarm.fem.modal import modal_analysis, modes_up_to

    system = arm_model.system(params, "shoulder_motion")
    s0, h0 = _counts(store)
    first = modal_analysis(system, 12)
    assert _counts(store) == (s0 + 1, h0)
    again = modal_analysis(system, 8)  # fewer modes: served from the stored 12
    assert _counts(store) == (s0 + 1, h0 + 1)
    np.testing.assert_array_equal(again.eigenvalues, first.eigenvalues[:8])
    np.testing.assert_array_equal(again.shapes, first.shapes[:, :8])
    upto = modes_up_to(system, 0.5 * first.frequencies_hz[-1])  # a cut-off below the stored modes: served too
    assert _counts(store)[0] == s0 + 1
    assert upto.frequencies_hz[-2] <= 0.5 * first.frequencies_hz[-1] <= upto.frequencies_hz[-1]
    again.shapes[:] = 0.0  # what is handed out is a copy: changing it leaves the store intact
    np.testing.assert_array_equal(modal_analysis(system, 8).shapes, first.shapes[:, :8])
    store.enable(False)  # the cache off: a fresh solve, equal to the stored one to ARPACK's tolerance
    try:
        fresh = modal_analysis(system, 8)
    finally:
        store.enable(True)
    assert _counts(store)[0] == s0 + 2
    np.testing.assert_allclose(fresh.eigenvalues, first.eigenvalues[:8], rtol=1e-9)


def test_a_changed_parameter_file_or_condition_gives_a_new_key_and_a_fresh_solve(store, arm_model, params,
                                                                                   tmp_path):
    from handarm.fem.materials import load_parameters
    from handarm.fem.modal import modal_analysis

    base = arm_model.system(params, "shoulder_motion")
    f0 = modal_analysis(base, 6).frequencies_hz
    muscle = params.materials["muscle_tissue"]
    (tmp_path / "stiffer.toml").write_text(params.with_material("muscle_tissue", E=1.2 * muscle.E).to_toml())
    changed = arm_model.system(load_parameters(tmp_path / "stiffer.toml"), "shoulder_motion")
    (tmp_path / "same.toml").write_text(params.to_toml())
    same = arm_model.system(load_parameters(tmp_path / "same.toml"), "shoulder_motion")
    fixed = arm_model.system(params, "fixed_shoulder")
    keys = [store.system_key(s.K, s.M) for s in (base, changed, fixed, same)]
    assert len(set(keys[:3])) == 3 and keys[3] == keys[0]  # the same values from a file: the same key
    s0, _ = _counts(store)
    f1 = modal_analysis(changed, 6).frequencies_hz
    assert _counts(store)[0] == s0 + 1
    assert np.all(f1 > f0 * (1 + 1e-4))  # a stiffer muscle: every mode rises (nothing stale served)


def test_a_changed_fe_module_gives_a_new_key_and_a_fresh_solve(store, arm_model, params, tmp_path, monkeypatch):
    from pathlib import Path

    import handarm.fem.modal as modal
    from handarm.fem.modal import modal_analysis

    copy = tmp_path / "fem"
    shutil.copytree(Path(modal.__file__).parent, copy, ignore=shutil.ignore_patterns("__pycache__"))
    before = store.sources_hash(copy)
    (copy / "harmonic.py").write_text((copy / "harmonic.py").read_text() + "\n# an edit\n")
    assert store.sources_hash(copy) != before  # an edited FE source changes the code version
    assert store.code_version() == before  # and the installed sources are the ones hashed
    system = arm_model.system(params, "fixed_shoulder")
    old_key = store.system_key(system.K, system.M)
    modal_analysis(system, 5)
    monkeypatch.setattr(store, "code_version", lambda: store.sources_hash(copy))
    assert store.system_key(system.K, system.M) != old_key
    s0, _ = _counts(store)
    modal_analysis(system, 5)
    assert _counts(store)[0] == s0 + 1


def test_the_folder_serves_a_new_process_and_a_damaged_entry_is_solved_again(store, arm_model, params, tmp_path):
    from handarm.fem.modal import modal_analysis

    system = arm_model.system(params, "fixed_shoulder")
    first = modal_analysis(system, 7)
    files = list((tmp_path / "cache").glob("*.npz"))
    assert len(files) == 1 and not list((tmp_path / "cache").glob(".*"))  # one entry, no temporary left
    store.clear_memory()  # as a new process would start
    s0, h0 = _counts(store)
    np.testing.assert_array_equal(modal_analysis(system, 7).shapes, first.shapes)
    assert _counts(store) == (s0, h0 + 1)
    store.clear_memory()
    files[0].write_bytes(b"not an npz")
    again = modal_analysis(system, 7)
    assert _counts(store)[0] == s0 + 1
    np.testing.assert_allclose(again.eigenvalues, first.eigenvalues, rtol=1e-9)


def test_the_command_line_picks_the_folder_and_off(monkeypatch, tmp_path):
    import os

    from handarm.cli import main
    from handarm.fem import solutions

    monkeypatch.delenv(solutions.ENV, raising=False)
    assert main(["--cache", "off", "deps", "--out", str(tmp_path / "d.mk")]) == 0
    assert os.environ[solutions.ENV] == "off" and not solutions.enabled()
    monkeypatch.setenv(solutions.ENV, str(tmp_path / "c"))
    assert main(["deps", "--out", str(tmp_path / "d.mk")]) == 0
    assert os.environ[solutions.ENV] == str(tmp_path / "c") and solutions.enabled()
