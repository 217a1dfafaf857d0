"""Measurement side: file format and its errors, H1, the virtual laboratory and the OMA on its data (the OMA
on analytic systems and on any structure: ``test_oma.py``)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as ss
from hypothesis import given, settings
from hypothesis import strategies as st

from handarm.analysis.measurement import format as mio
from handarm.analysis.measurement.oma import OMASettings, oma_arma
from handarm.core.errors import DataFileError, ParameterError
from handarm.geometry.sensors import CHANNEL_PROBES, LOCATION_PROBES, REQUIRED_CHANNELS
from handarm.lab.effects import Effect
from handarm.lab.experiment import handle_signal, measure
from handarm.lab.fe import fe_base_model
from handarm.lab.lumped import lumped_base_model, lumped_with_effects
from handarm.lab.pole_residue import PoleResidue, simulate

RNG = np.random.default_rng(0)


def _meas(n=2000):
    return mio.Measurement(6400.0, {c: RNG.standard_normal(n) for c in REQUIRED_CHANNELS},
                           {"subject": "s1", "posture": "extended", "grip_force_n": 30.0, "push_force_n": 50.0,
                            "repetition": 2, "anthropometry": {"hand_length": 0.19, "weight": 81.5}})


@pytest.mark.parametrize("ext", ["csv", "npz", "uff"])
def test_roundtrip(tmp_path, ext):
    m = _meas()
    r = mio.read(mio.write(m, tmp_path / f"m.{ext}"))
    assert r.fs_hz == pytest.approx(6400.0)
    assert r.meta["repetition"] == 2 and r.meta["push_force_n"] == 50.0
    if ext != "uff":  # UFF's 80-character ID lines carry the short keys only
        assert r.meta["anthropometry"] == {"hand_length": 0.19, "weight": 81.5}
    for c in REQUIRED_CHANNELS:
        np.testing.assert_allclose(r.channels[c], m.channels[c], rtol=1e-6, atol=1e-8)


def test_the_csv_reads_back_at_the_laboratorys_rate_and_duration(tmp_path):
    """6400 Hz for 30 s (the virtual laboratory's record) and 12 Hz for 20 min: write -> read gives the rate, the
    length and the values back (the time column written at 9 digits was judged not uniform)."""
    for fs, seconds in ((6400.0, 30.0), (12.0, 1200.0)):
        n = int(fs * seconds)
        m = mio.Measurement(fs, {"a.z": np.sin(np.arange(n) * 0.37), "b.y": np.cos(np.arange(n) * 0.11)})
        r = mio.read(mio.write(m, tmp_path / f"m{fs:g}.csv"))
        assert r.fs_hz == pytest.approx(fs, rel=1e-9) and r.n_samples == n
        np.testing.assert_allclose(r.channels["a.z"], m.channels["a.z"], rtol=1e-8, atol=1e-9)


@given(fs=st.floats(1.0, 51_200.0), seconds=st.floats(0.01, 3600.0), start=st.floats(0.0, 1.0))
@settings(max_examples=150, deadline=None)
def test_the_written_time_column_is_judged_uniform_at_any_rate_and_duration(fs, seconds, start):
    """The written time column, read back, at any rate from 1 Hz to 51.2 kHz and any record up to an hour: the
    last 400 samples of the record stand for it (the check is the same at every offset; a whole hour at 51.2 kHz
    is 184 million rows); a sample dropped from it is refused."""
    n = max(int(fs * seconds), 2)
    k = np.arange(max(n - 400, 0), n) + int(start * 3)
    t = np.array([float(f"{x:.17g}") for x in k / fs])  # the writer's format, parsed as the reader parses it
    if t.size < 5:  # a record of a few samples: nothing to drop from
        return
    assert mio.time_column_rate(t, "m.csv") == pytest.approx(fs, rel=1e-9)
    with pytest.raises(DataFileError, match="not uniform"):
        mio.time_column_rate(np.delete(t, t.size // 2), "m.csv")


def test_bad_files(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("# fs_hz: 100\ntime_s,handle.z,handle.z\n0,1,1\n0.01,1,1\n")
    with pytest.raises(DataFileError, match="duplicated channel 'handle.z'"):
        mio.read(p)
    p.write_text("time_s,handle.z\n0,1\n0.01,1\n0.03,1\n")
    with pytest.raises(DataFileError, match="not uniform"):
        mio.read(p)
    p.write_text("handle.z\n1\n2\n")
    with pytest.raises(DataFileError, match="sampling frequency"):
        mio.read(p)
    p.write_text("# fs_hz: 100\n# units: furlongs\nhandle.z\n1\n2\n")
    with pytest.raises(DataFileError, match="unknown unit"):
        mio.read(p)
    p.write_text("# fs_hz: 100\nhandle.z,wrist.z\n1,nan\n2,1\n")
    with pytest.raises(DataFileError, match="'wrist.z' contains NaN"):
        mio.read(p)
    p.write_text("# fs_hz: -5\nhandle.z\n1\n2\n")
    with pytest.raises(DataFileError, match="positive"):
        mio.read(p)
    m = mio.read(mio.write(_meas(100), tmp_path / "ok.npz"))
    with pytest.raises(DataFileError, match="missing channel 'knee.z'"):
        m.require(["knee.z"])
    with pytest.raises(DataFileError, match="too short"):
        m.require(min_duration_s=10.0)
    (tmp_path / "x.npz").write_text("not a zip")
    with pytest.raises(DataFileError, match="x.npz"):
        mio.read(tmp_path / "x.npz")
    with pytest.raises(DataFileError, match="format"):
        mio.write(m, tmp_path / "m.xlsx")


def test_recursion_is_exact_for_linear_input_and_keeps_poles():
    """A first-order-hold input (a ramp) through one section matches the closed-form continuous response."""
    mu, r, fs = -3.0 + 40j, 2.0 + 1j, 500.0
    pr = PoleResidue(np.array([mu, np.conj(mu)]), np.array([[r], [np.conj(r)]]), np.zeros(1), ("y",))
    t = np.arange(1000) / fs
    y = simulate(pr, t.copy(), fs)[:, 0]
    # x' = mu x + r t, x(0) = 0: x = r (e^{mu t} - 1 - mu t) / mu^2 ; output 2 Re x
    exact = 2 * np.real(r * (np.exp(mu * t) - 1 - mu * t) / mu**2)
    np.testing.assert_allclose(y, exact, rtol=1e-9, atol=1e-12)


def test_handle_signal_band_and_rms():
    u = handle_signal(4.0, seed=3)
    assert np.sqrt(np.mean(u**2)) == pytest.approx(5.25)
    f, p = ss.welch(u, fs=6400, nperseg=4096)
    assert p[(f > 2800)].max() < 1e-6 * p.max()


def test_virtual_lab_on_lumped_model_matches_its_transmissibility():
    """Works on any model: the glove-arm lumped model through the same recursion, H1 ~ the model's T."""
    from handarm.analysis.measurement.transmissibility import h1
    from handarm.fem.glove_arm import topology, values
    from handarm.fem.lumped import transmissibility_modal

    top = topology()
    pr = lumped_base_model(top, values(), outputs=["wrist", "elbow"])
    m = measure(pr, duration_s=20.0, snr_db=60, seed=2, channel_map={"wrist": "wrist.z", "elbow": "elbow.z"})
    c = h1(m, "wrist.z", fmin=5, fmax=300)
    T = transmissibility_modal(top, values(), c.f_hz)[0, :, 3]
    assert np.median(np.abs(np.abs(c.T) / np.abs(T) - 1)) < 0.02


def test_lumped_lab_spring_and_dashpot_between_dofs():
    """A very stiff spring between palm and forearm DOFs makes them move together; a dashpot from the forearm to
    ground lowers the forearm's resonance peak (it only removes energy) and a vanishing one changes nothing."""
    from handarm.fem.glove_arm import topology, values
    from handarm.fem.lumped import transmissibility_modal

    top, vals = topology(), values()
    f = np.linspace(5.0, 400.0, 400)
    stiff = lumped_with_effects(top, vals, [Effect("spring", "z_tp", 1e9, to="z_fa")])  # palm tissue-forearm
    T = transmissibility_modal(*stiff, f)[0]
    names = list(top.outputs)
    np.testing.assert_allclose(T[:, names.index("palm")], T[:, names.index("wrist")], rtol=1e-2)  # ~1/k
    T0 = transmissibility_modal(top, vals, f)[0]
    assert np.max(np.abs(T0[:, names.index("palm")] / T0[:, names.index("wrist")] - 1)) > 0.1
    base = np.abs(T0[:, names.index("wrist")])
    damped = np.abs(transmissibility_modal(*lumped_with_effects(top, vals, [Effect("dashpot", "z_fa", 200.0)]),
                                           f)[0][:, names.index("wrist")])
    assert damped.max() < 0.97 * base.max()
    tiny = np.abs(transmissibility_modal(*lumped_with_effects(top, vals, [Effect("dashpot", "z_fa", 1e-9)]),
                                         f)[0][:, names.index("wrist")])
    np.testing.assert_allclose(tiny, base, rtol=1e-8)
    with pytest.raises(ParameterError, match="effect.to"):
        lumped_with_effects(top, vals, [Effect("spring", "z_p", 1.0, to="nowhere")])


def test_fe_virtual_lab_matches_enforced_motion_and_effects_change_it(arm_model, params):
    pr = fe_base_model(arm_model, params, f_modes=600.0)
    f = [5.0, 13.0, 60.0]
    np.testing.assert_allclose(pr.frf(f), _direct_transmissibility(arm_model, params, f), rtol=2e-3)
    heavy = fe_base_model(arm_model, params, f_modes=600.0, effects=[Effect("point_mass", "elbow", 0.2)])
    assert not np.allclose(heavy.frf([40.0]), pr.frf([40.0]), rtol=1e-3)


def _direct_transmissibility(arm_model, params, f_hz, C_extra=None, K_extra=None):
    """Sensor accelerations per handle acceleration by one complex sparse solve per frequency (no modes)."""
    import scipy.sparse.linalg as spla

    from handarm.fem.harmonic import default_damping

    d = default_damping()
    K, M = arm_model.matrices(params)
    K = K + (K_extra if K_extra is not None else 0 * K)
    C = d.alpha * M + d.beta * K + (C_extra if C_extra is not None else 0 * K)
    palm = arm_model.basis.get_dofs("palm_contact").flatten()
    free = np.setdiff1d(arm_model.free_dofs("shoulder_motion"), palm)
    rvec = np.isin(palm, arm_model.components[0]).astype(float)
    idx = -np.ones(arm_model.basis.N, int)
    idx[free] = np.arange(free.size)
    rows = [idx[arm_model.sensor_dofs[p][c]] for p, c in CHANNEL_PROBES.values()]
    out = []
    for f in f_hz:
        w = 2 * np.pi * f
        A = (K - w**2 * M + 1j * w * C).tocsr()
        out.append(-spla.spsolve(A[free][:, free].tocsc(), A[free][:, palm] @ rvec)[rows])
    return np.array(out)


def _two_point_matrix(arm_model, a, b, value):
    import scipy.sparse as sp

    X = sp.lil_matrix((arm_model.basis.N,) * 2)
    for da, db in zip(arm_model.sensor_dofs[LOCATION_PROBES[a]], arm_model.sensor_dofs[LOCATION_PROBES[b]]):
        X[da, da] += value
        X[db, db] += value
        X[da, db] -= value
        X[db, da] -= value
    return X.tocsr()


def test_fe_lab_dashpot_and_spring_between_points_match_direct_solution(arm_model, params):
    """Non-proportional damping (a 300 N s/m dashpot wrist-elbow) and a 2e4 N/m spring elbow-shoulder through the
    modal state-space path agree with direct complex solves with C = alpha M + beta K + C_x; a vanishing dashpot
    gives the proportional-damping result (the two code paths are one formula)."""
    f = np.array([8.0, 30.0, 90.0, 200.0])
    fm = 700.0  # modes to 700 Hz (3.5x the top frequency; the residual term carries the rest)
    both = fe_base_model(arm_model, params, f_modes=fm, effects=[Effect("dashpot", "wrist", 300.0, to="elbow"),
                                                                 Effect("spring", "elbow", 2e4, to="shoulder")])
    direct = _direct_transmissibility(arm_model, params, f,
                                      C_extra=_two_point_matrix(arm_model, "wrist", "elbow", 300.0),
                                      K_extra=_two_point_matrix(arm_model, "elbow", "shoulder", 2e4))
    scale = np.abs(direct).max(axis=0)
    assert np.max(np.abs(both.frf(f) - direct) / scale) < 1e-4  # with the attachment vectors (3e-6 measured)
    tiny = fe_base_model(arm_model, params, f_modes=fm, effects=[Effect("dashpot", "wrist", 1e-9)])
    base = fe_base_model(arm_model, params, f_modes=fm)
    assert np.max(np.abs(base.frf(f) - direct) / scale) > 3e-2  # the effects matter at this size
    # the same formula; the bases differ by the wrist's attachment vectors (which only improve convergence)
    np.testing.assert_allclose(tiny.frf(f), base.frf(f), rtol=0, atol=1e-5 * np.abs(base.frf(f)).max())
    with pytest.raises(ParameterError, match="effect.value"):
        Effect("dashpot", "wrist", -1.0)
    with pytest.raises(ParameterError, match="effect.to"):
        Effect("spring", "wrist", 1.0, to="wrist")


def test_mode_aggregation_per_subject_then_over_subjects():
    """Modes seen in most repetitions of most subjects survive; a one-off does not; a dense band cannot chain."""
    from handarm.analysis.measurement.modes import aggregate_modes

    rows = []
    for s in range(4):
        for r in range(3):
            f = 36.0 * (1 + 0.04 * (s - 1.5))  # subject scatter 6 %, reps identical
            rows.append({"file": f"s{s}_r{r}", "subject": f"s{s}", "frequency_hz": f, "frequency_std_hz": 0.1,
                         "damping_ratio": 0.06, "damping_std": 0.01, "n_poles": 20})
            rows += [{"file": f"s{s}_r{r}", "subject": f"s{s}", "frequency_hz": 200.0 + 3 * k,
                      "frequency_std_hz": 0.1, "damping_ratio": 0.03, "damping_std": 0.01, "n_poles": 5}
                     for k in range(30)]
    rows.append({"file": "s0_r0", "subject": "s0", "frequency_hz": 150.0, "frequency_std_hz": 0.0,
                 "damping_ratio": 0.05, "damping_std": 0.0, "n_poles": 12})
    modes, _ = aggregate_modes(rows)
    f = np.array([m["frequency_hz"] for m in modes])
    assert np.min(np.abs(f - 36.0)) < 0.05 * 36.0  # grouping from the lowest member biases the mean low
    assert not np.any(np.abs(f - 150.0) < 5)
    band = f[(f > 190) & (f < 300)]
    assert band.size >= 3 and np.all(np.diff(band) > 5)  # the 200-290 Hz band is split, not one chained mode


def test_oma_on_fe_virtual_lab_finds_the_separated_modes(arm_model, params):
    """The FE virtual laboratory's OMA criterion on its data (5 % sensor noise, 60 s, six channels, p = 1..60).

    Modes that the measurement can show (peak >= 10 dB above the noise floor) and that stand apart (half-power
    band overlapping no comparable mode's, inside the analysis band; :func:`mode_visibility`) are all found
    within 1 % in frequency and 30 % in damping; a found mode that matches no FE mode in those tolerances is
    spurious, and there is at most one per 100 Hz of the band. Overlapping, heavily damped modes above ~200 Hz
    (zeta 7-17 % from the Rayleigh beta term) are not required: one output-only AR model does not resolve them.
    """
    from handarm.lab.experiment import mode_visibility

    pr = fe_base_model(arm_model, params, f_modes=1000.0)  # modes to 1.7x the band (the residual term the rest)
    snr_db = 20 * np.log10(1 / 0.05)
    m = measure(pr, duration_s=60.0, snr_db=snr_db, seed=1, method="periodic")
    y = np.column_stack([m.channels[c] for c in pr.outputs])
    r = oma_arma(y, m.fs_hz, OMASettings(fmax=600.0, p_max=60))
    fe = mode_visibility(pr, snr_db=snr_db, fmax=600.0)
    f_fe = np.array([x["frequency_hz"] for x in fe])
    z_fe = np.array([x["damping_ratio"] for x in fe])
    found = np.array([[x["frequency_hz"], x["damping_ratio"]] for x in r.modes])

    def match(f, z):
        return (np.abs(found[:, 0] / f - 1) <= 0.01) & (np.abs(found[:, 1] / z - 1) <= 0.30)

    required = [x for x in fe if x["visibility_db"] >= 10 and x["separated"]]
    assert len(required) >= 3
    for x in required:
        assert match(x["frequency_hz"], x["damping_ratio"]).any(), x
    spurious = [f for f, z in found
                if not ((np.abs(f / f_fe - 1) <= 0.01) & (np.abs(z / z_fe - 1) <= 0.30)).any()]
    assert len(spurious) <= 600.0 / 100.0, spurious


def test_the_format_documents_example_runs(capsys):
    """docs/measurement-format.md's example (a building, not a hand-arm) reads as it says."""
    import re
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "measurement-format.md").read_text()
    block = re.search(r"```python\n(.*?)```", doc, re.S).group(1)
    exec(compile(block, "measurement-format.md", "exec"), {})
    first, peak = capsys.readouterr().out.strip().splitlines()
    assert first == "20.0 ['floor1.x', 'floor2.x', 'floor3.x'] m displacement"
    assert float(peak) == pytest.approx(1e-3, rel=1e-3)
