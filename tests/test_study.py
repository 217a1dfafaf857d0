"""Studies at scale: designs and Sobol' indices against published values, mode tracking on constructed and
geometric cases, the reduced arm against full FE, and the store and executor under faults (a killed run, a
killed worker, a scheduler started here)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

from handarm.analysis.study.analyse import sobol_indices
from handarm.analysis.study.design import quantile, samples, unit_samples
from handarm.analysis.study.evaluators import Chain, FEGeometry
from handarm.analysis.study.run import run_study
from handarm.analysis.study.spec import Input, load_study, study_of
from handarm.analysis.study.store import SampleStore
from handarm.analysis.study.tracking import track
from handarm.core.errors import DataFileError, ParameterError

GLOVE = {"name": "glove", "model": {"kind": "glove"}, "chunk": 10,
         "inputs": [{"name": "k10", "scale": [0.5, 2.0]}, {"name": "k11", "scale": [0.5, 2.0]}],
         "design": {"kind": "lhs", "n": 400, "seed": 3}}


def glove_study(**changes):
    from handarm.analysis.study.evaluators import nominal_values

    d = {**GLOVE, **changes}
    return study_of(d, nominal_values(d["model"]))


def test_ishigami_sobol_indices_match_the_published_values():
    """Ishigami & Homma (1990), a = 7, b = 0.1: S1 = (0.3139, 0.4424, 0), ST = (0.5576, 0.4424, 0.2437)."""
    x = [Input(f"x{i}", "uniform", -np.pi, np.pi) for i in range(3)]
    U = unit_samples("saltelli", 3, 2048, seed=1)
    X = np.column_stack([quantile(xi, U[:, i]) for i, xi in enumerate(x)])
    Y = np.sin(X[:, 0]) + 7 * np.sin(X[:, 1]) ** 2 + 0.1 * X[:, 2] ** 4 * np.sin(X[:, 0])
    r = sobol_indices(["x0", "x1", "x2"], Y, seed=1)
    np.testing.assert_allclose(r["S1"], [0.3139, 0.4424, 0.0], atol=0.04)
    np.testing.assert_allclose(r["ST"], [0.5576, 0.4424, 0.2437], atol=0.04)
    assert (r["ST_conf"] < 0.1).all()


def test_a_frequency_that_depends_on_one_input_gives_it_the_whole_total_index(tmp_path):
    """2-DOF chain: the undamped frequencies depend on the stiffness, not on the dashpot; its damping ratios on
    both. Run through the whole study (LocalCluster, store, tracking, analysis)."""
    from handarm.steps.study import study_step

    st = study_of({"name": "chain", "model": {"kind": "chain"}, "design": {"kind": "saltelli", "n": 256, "seed": 2},
                   "inputs": [{"name": "k1", "scale": [0.5, 2.0]}, {"name": "c1", "scale": [0.5, 2.0]}]},
                  {"k1": 1e4, "c1": 1.0})
    s = study_step(st, tmp_path, workers=2, progress=False)
    assert s["samples"] == 256 * 4 and s["failed"] == 0
    rows = {(r["output"], r["input"]): r for r in __import__("handarm.core.io", fromlist=["x"]).read_csv(
        tmp_path / "chain" / "sobol.csv")}
    for mode in ("mode_01_hz", "mode_02_hz"):
        assert float(rows[(mode, "k1")]["ST"]) > 0.99
        assert abs(float(rows[(mode, "c1")]["ST"])) < 0.01
    assert float(rows[("zeta_01", "c1")]["ST"]) > 0.3
    # the chain itself against the closed form (equal masses and springs: w^2 = (3 -+ sqrt 5)/2 k/m)
    f = Chain({"n_dof": 2}, []).evaluate({"n": 2}, {}).frequencies
    np.testing.assert_allclose((2 * np.pi * f) ** 2, 1e4 * (3 + np.array([-1, 1]) * np.sqrt(5)) / 2, rtol=1e-12)


def test_tracking_follows_two_modes_that_swap_order_and_flags_a_lost_one():
    rng = np.random.default_rng(0)
    ref = np.linalg.qr(rng.standard_normal((12, 4)))[0]
    swapped = ref[:, [0, 2, 1, 3]] + 0.05 * rng.standard_normal((12, 4))
    t = track(ref, swapped, threshold=0.8)
    assert t.index.tolist() == [0, 2, 1, 3] and not t.lost.any()
    other = swapped.copy()
    other[:, 3] = np.linalg.qr(np.column_stack([ref, rng.standard_normal(12)]))[0][:, 4]  # orthogonal to ref
    t = track(ref, other, threshold=0.8)
    assert t.lost.tolist() == [False, False, False, True]
    M = np.diag(rng.uniform(1, 2, 12))  # mass weighting: M-orthonormal reference modes, swapped
    refm = ref / np.sqrt(np.diag(M))[:, None]
    assert track(refm, refm[:, [1, 0, 2, 3]], M).index.tolist() == [1, 0, 2, 3]


def test_a_geometry_change_keeps_the_first_six_modes_tracked():
    """Longer forearm and upper arm, elbow at 160 deg: the first six modes keep a partner (MAC >= 0.8 at the
    corresponding probe points, :mod:`handarm.fem.probes`)."""
    state = FEGeometry({"mesh_size": 0.02}, []).prepare([], {})
    ref = FEGeometry.evaluate(state, {})
    other = FEGeometry.evaluate(state, {"subject.forearm_length": 0.285, "subject.upper_arm_length": 0.30,
                                        "elbow_angle": 160.0})
    t = track(ref.shapes[:, :6], other.shapes, threshold=0.8)
    assert not t.lost.any(), t.mac
    assert abs(other.frequencies[0] / ref.frequencies[0] - 1) > 0.01  # the geometry did change the modes
    res = FEGeometry.evaluate({"settings": {"mesh_size": 0.02, "outputs": ["modes", "table4"], "grip": "free_y"}},
                              {}).values  # resonances at the sensors, scored against Table 4
    assert 0 < res["table4_matched"] <= res["table4_model_resonances"]
    assert res["table4_precision"] == res["table4_matched"] / res["table4_model_resonances"]
    assert 0 < res["table4_chance_mean"] < 54 and 0 <= res["table4_p_chance"] <= 1


def test_material_study_on_the_reduced_arm_matches_full_fe(tmp_path):
    from handarm.analysis.study.evaluators import FEMaterials, _apply_materials
    from handarm.fem.modal import modal_analysis

    st = study_of({"name": "mat", "model": {"kind": "fe", "mesh_size": 0.02, "n_modes": 10},
                   "design": {"kind": "lhs", "n": 40, "seed": 1},
                   "inputs": [{"name": "trabecular_bone.E", "dist": "loguniform"}, {"name": "trunk.E",
                                                                                   "low": 10e6, "high": 60e6}]})
    xs = samples(st)
    ev = FEMaterials(st.model, [i.name for i in st.inputs])
    state = ev.prepare(xs, {"trabecular_bone.E": 2.15e8, "trunk.E": 2.45e7})
    assert ev.check["passed"] and ev.check["max_rel_error"] < 1e-3
    x = xs[7]
    full = modal_analysis(ev.arm.system(_apply_materials(ev.base, x), "shoulder_motion"), 10).frequencies_hz
    np.testing.assert_allclose(ev.evaluate(state, x).frequencies, full, rtol=1e-3)


@pytest.mark.parametrize("d, name", [
    ({"model": {"kind": "fe", "mesh": 1}, "inputs": [{"name": "trunk.E"}]}, "model.mesh"),
    ({"model": {"kind": "fe"}, "inputs": [{"name": "trunk.E", "dist": "gamma"}]}, "trunk.E.dist"),
    ({"model": {"kind": "fe"}, "inputs": [{"name": "k10"}]}, "k10"),
    ({"model": {"kind": "fe"}, "inputs": [{"name": "subject.nose_length"}]}, "subject.nose_length"),
    ({"model": {"kind": "glove"}, "inputs": [{"name": "k10"}]}, "k10"),
    ({"model": {"kind": "fe"}, "design": {"kind": "saltelli", "n": 0}, "inputs": [{"name": "trunk.E"}]}, "design.n"),
    ({"model": {"kind": "fe"}, "inputs": [{"name": "trunk.E"}], "outputs": 1}, "outputs"),
    ({"model": {"kind": "fe"}, "inputs": [{"name": "trunk.E", "low": 5e7, "high": 1e7}]}, "trunk.E")])
def test_study_files_name_what_is_wrong(tmp_path, d, name):
    path = tmp_path / "bad.toml"
    path.write_text(_toml(d))
    with pytest.raises(DataFileError) as e:
        st = load_study(path)
        from handarm.analysis.study.evaluators import evaluator_for

        try:
            evaluator_for(st)
        except ParameterError as exc:
            raise DataFileError(path, str(exc)) from None
    assert str(path) in str(e.value) and f"'{name}'" in str(e.value)


def test_a_store_refuses_rows_of_another_study_and_keeps_each_sample_once(tmp_path):
    store = SampleStore(tmp_path, {"name": "a"}, flush_rows=1)
    store.add([{"sample": 1, "f": 1.0}])
    store.add([{"sample": 0, "f": 2.0}, {"sample": 1, "f": 3.0}])  # sample 1 finished twice: the first row wins
    assert store.done() == {0, 1}
    assert pq.read_table(store.consolidate()).to_pydict() == {"sample": [0, 1], "f": [2.0, 1.0]}
    with pytest.raises(DataFileError, match="different study"):
        SampleStore(tmp_path, {"name": "b"})


def _ids(out) -> list[int]:
    return pq.read_table(out / "samples.parquet", columns=["sample"]).column("sample").to_pylist()


def test_a_study_killed_midway_resumes_and_has_each_sample_once(tmp_path):
    """The whole process group (client, scheduler, workers) gets SIGKILL once some rows are stored; the rerun
    computes only the missing samples."""
    study = tmp_path / "glove.toml"
    study.write_text(_toml({**GLOVE, "name": "glove"}))
    out = tmp_path / "glove"
    code = ("from handarm.analysis.study.spec import load_study; from handarm.analysis.study.run import run_study\n"
            f"if __name__ == '__main__': run_study(load_study({str(study)!r}), {str(out)!r}, workers=1, "
            "progress=False, flush_s=0.0)")
    proc = subprocess.Popen([sys.executable, "-c", code], start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while len(list((out / "parts").glob("part-*.parquet"))) < 3 and time.monotonic() < deadline:
            assert proc.poll() is None, "the study finished before it could be killed"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    stored = len(SampleStore(out, load_study(study).as_dict()).done())
    assert 0 < stored < 400
    assert (out / "reference.json").exists()  # written before the first task
    r = run_study(load_study(study), out, workers=2, progress=False)
    assert r.reused == stored and r.computed == 400 - stored
    assert _ids(out) == list(range(400))


def test_a_killed_worker_loses_no_sample_on_a_scheduler_started_here(tmp_path):
    """A LocalCluster started by the test; the study reaches it through its address (the ``--scheduler`` path);
    one worker process is killed with SIGKILL while tasks run."""
    from distributed import Client, LocalCluster

    st = glove_study(chunk=5)
    out = tmp_path / "glove"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as c:
        pids = sorted(c.run(os.getpid).values())
        result = {}
        t = threading.Thread(target=lambda: result.update(r=run_study(st, out, scheduler=cluster.scheduler_address,
                                                                       progress=False, flush_s=0.0)))
        t.start()
        deadline = time.monotonic() + 120
        while len(list((out / "parts").glob("part-*.parquet"))) < 3 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert t.is_alive(), "the study finished before a worker could be killed"
        os.kill(pids[0], signal.SIGKILL)
        t.join(timeout=300)
        assert not t.is_alive()
        assert pids[0] not in c.run(os.getpid).values()  # the worker really died (its nanny started another)
    assert result["r"].computed == 400
    assert _ids(out) == list(range(400))


def test_an_unreachable_scheduler_is_an_error_naming_it():
    from handarm.analysis.study.executor import client

    with pytest.raises(ParameterError, match="scheduler"), client("tcp://127.0.0.1:9", timeout_s=1.0):
        pass


def _toml(d: dict) -> str:
    """Just enough TOML for the test's study files."""
    def val(v):
        return f'"{v}"' if isinstance(v, str) else (f"[{', '.join(val(x) for x in v)}]" if isinstance(v, list)
                                                   else repr(v))
    lines = [f"{k} = {val(v)}" for k, v in d.items() if not isinstance(v, (dict, list)) or
             (isinstance(v, list) and v and not isinstance(v[0], dict))]
    for k, v in d.items():
        if isinstance(v, dict):
            lines += [f"[{k}]"] + [f"{a} = {val(b)}" for a, b in v.items()]
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                lines += [f"[[{k}]]"] + [f"{a} = {val(b)}" for a, b in item.items()]
    return "\n".join(lines) + "\n"


def test_the_virtual_lab_writes_the_same_files_on_two_workers(tmp_path):
    """``make lab``'s subjects as executor tasks: the records do not depend on where they ran (to rounding: a
    worker's BLAS runs one thread, this process's two, so sums are taken in another order)."""
    import json

    from handarm.analysis.measurement.format import read
    from handarm.fem.materials import default_parameters
    from handarm.lab.dataset import _simulate_subject, simulate_dataset

    kw = {"n_subjects": 2, "n_reps": 1, "duration_s": 2.0, "mesh_size": 0.03, "seed": 4, "f_modes": 600.0}
    b = simulate_dataset(tmp_path / "b", workers=2, progress=False, **kw)
    assert [p.name for p in b.files] == ["subject_1_rep1.npz", "subject_2_rep1.npz"]
    dims = json.loads((tmp_path / "b" / "truth.json").read_text())["subjects"]["subject_2"]
    conf = {"out": str(tmp_path / "a"), "mesh_size": 0.03, "params": default_parameters(), "effects": (),
            "condition": "shoulder_motion", "n_reps": 1, "duration_s": 2.0, "snr_db": 40.0, "seed": 4,
            "f_modes": 600.0}
    (pa,) = _simulate_subject((2, dims), conf)  # the same subject in this process
    ma, mb = read(pa), read(b.files[1])
    assert list(ma.channels) == list(mb.channels)
    for ch in ma.channels:
        np.testing.assert_allclose(ma.channels[ch], mb.channels[ch], rtol=1e-9, atol=1e-12)


def test_a_rejected_study_leaves_nothing_behind(tmp_path):
    """A model setting is validated before the study's store writes anything: a typo'd key under ``[model]`` is an
    error naming it, and ``<out>/<name>/`` (``study.json``, ``parts/``) is never created."""
    from handarm.analysis.study.run import run_study

    path = tmp_path / "typo.toml"
    path.write_text(_toml({"name": "typo", "model": {"kind": "fe", "mesh_sise": 0.02},
                           "inputs": [{"name": "trunk.E"}]}))
    st = load_study(path)
    with pytest.raises(ParameterError, match="mesh_sise"):
        run_study(st, tmp_path / "out" / st.name, workers=1, progress=False)
    assert not (tmp_path / "out").exists()
