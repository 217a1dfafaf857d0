"""Operational modal analysis of any structure: analytic systems with known modes (OMA-ARMA and SSI-cov), any
channels and units, the band, decimation and order rule, per-file tables, and the errors a user meets."""

from __future__ import annotations

import json

import numpy as np
import pytest

from handarm.analysis.measurement import format as mio
from handarm.analysis.measurement.arma import ar_r_factor, coefficients, companion_poles
from handarm.analysis.measurement.oma import OMASettings, decimate, identify, oma_arma
from handarm.analysis.measurement.stability import mpc
from handarm.cli import main
from handarm.core.errors import DataFileError, ParameterError
from handarm.core.io import read_csv
from handarm.lab.ambient import ambient_record, chain

# Damping 0.5-5 % mixed over the modes; 600-1200 s of displacement at 2 % sensor noise. The records are long
# enough that the statistical scatter of the estimates stays well inside the tolerances for every mode.
SYSTEMS = {
    "2dof": (chain([1.0, 1.0], [1.28e5, 6.4e4]), [0.05, 0.005], 600.0),
    "3dof": (chain([1.0, 1.5, 2.0], [3.2e5, 1.6e5, 1.6e5]), [0.005, 0.02, 0.05], 1200.0),
    "5dof": (chain([1.0] * 5, [1.92e5] * 5), [0.01, 0.005, 0.05, 0.02, 0.03], 600.0),
}


@pytest.fixture(scope="module", params=list(SYSTEMS))
def analytic(request):
    (M, K), zeta, duration = SYSTEMS[request.param]
    return ambient_record(M, K, zeta, fs=400.0, duration_s=duration, quantity="displacement", noise=0.02, seed=4)


@pytest.mark.parametrize("method", ["arma", "ssi-cov"])
def test_known_modes_within_tolerances(analytic, method):
    """Every mode within 0.2 % in frequency and 10 % in damping, by both estimators, default order rule."""
    rec = analytic
    r = identify(rec.y, rec.fs_hz, OMASettings(method=method, fmax=min(1.2 * rec.frequency_hz[-1], 160.0)))
    found = np.array([m["frequency_hz"] for m in r.modes])
    assert len(r.modes) == rec.frequency_hz.size  # and nothing else
    for f, z in zip(rec.frequency_hz, rec.damping_ratio):
        j = int(np.argmin(np.abs(found - f)))
        assert abs(found[j] / f - 1) < 0.002, (f, found[j])
        assert abs(r.modes[j]["damping_ratio"] / z - 1) < 0.10, (f, z, r.modes[j]["damping_ratio"])
        assert r.modes[j]["mpc"] > 0.95 and r.modes[j]["mac_mean"] > 0.98  # classical damping: real modes
    assert r.settings["p_max"] == max(20, int(np.ceil(1.25 * r.settings["p_bic"])))


def test_one_factorisation_equals_separate_fits():
    (M, K), zeta, _ = SYSTEMS["3dof"]
    y = ambient_record(M, K, zeta, fs=400.0, duration_s=30.0, quantity="displacement").y
    y = (y - y.mean(0)) / y.std(0)
    p_max, n = 25, y.shape[0]
    R = ar_r_factor(y, p_max, block=4096)  # blocked TSQR
    for p in (3, 11, 25):
        A1, _ = coefficients(R, 3, p, p_max)
        X = np.stack([y[p_max - i:n - i] for i in range(1, p + 1)], axis=1).reshape(n - p_max, -1)
        theta = np.linalg.lstsq(X, y[p_max:], rcond=None)[0]
        A2 = theta.T.reshape(3, p, 3).transpose(1, 0, 2)
        np.testing.assert_allclose(np.sort_complex(companion_poles(A1, 400.0).z),
                                   np.sort_complex(companion_poles(A2, 400.0).z), rtol=1e-6)


def test_mpc_and_staged_decimation():
    assert mpc(np.array([1.0, -0.5, 0.2]) * np.exp(0.7j)) == pytest.approx(1.0)
    assert mpc(np.array([1.0, 1j])) == pytest.approx(0.0, abs=1e-12)
    t = np.arange(40000) / 1000.0
    x = np.column_stack([np.sin(2 * np.pi * 3.0 * t), np.sin(2 * np.pi * 300.0 * t)])  # 300 Hz must go
    y = decimate(x, 20)  # stages 10 x 2
    assert y.shape == (2000, 2)
    assert np.std(y[200:-200, 0]) == pytest.approx(np.sqrt(0.5), rel=1e-2)  # FIR passband ripple < 1 %
    assert np.std(y[200:-200, 1]) < 1e-3


def test_oma_bad_input():
    with pytest.raises(ParameterError, match="NaN"):
        oma_arma(np.full((100, 2), np.nan), 100.0)
    with pytest.raises(ParameterError, match="p_max"):
        oma_arma(np.random.default_rng(0).standard_normal((50, 3)), 100.0, OMASettings(p_max=40, fmin=1.0, decimate=1))
    with pytest.raises(ParameterError, match="p_max"):
        OMASettings(p_max=1)
    with pytest.raises(ParameterError, match="fmin"):
        OMASettings(fmin=700.0, fmax=600.0)
    with pytest.raises(ParameterError, match="order"):
        OMASettings.of({"order": 60})
    with pytest.raises(ParameterError, match="method"):
        OMASettings(method="fdd")
    with pytest.raises(ParameterError, match="decimate"):
        OMASettings(decimate=2, fs_target=50.0)
    with pytest.raises(ParameterError, match="decimate"):  # the band would reach the anti-alias transition
        identify(np.random.default_rng(0).standard_normal((5000, 2)), 100.0, OMASettings(fmax=30.0, decimate=2))
    with pytest.raises(ParameterError, match="constant"):
        identify(np.column_stack([np.ones(500), np.arange(500.0)]), 100.0)


def _building(tmp_path, name, *, storeys=3, seed=0, scale=1.0, unit="mm", duration=1800.0):
    """A shear frame with modes below 1 Hz, displacement in ``unit`` per floor, as a CSV file."""
    M, K = chain([2e5] * storeys, [4e6 * scale] * storeys)
    rec = ambient_record(M, K, 0.015, fs=20.0, duration_s=duration, quantity="displacement", noise=0.02, seed=seed)
    factor = {"mm": 1e3, "m": 1.0, "um": 1e6}[unit]
    chans = {f"floor{i + 1}.x": rec.y[:, i] * factor for i in range(storeys)}
    m = mio.Measurement(20.0, chans, {"subject": name.split("_")[0]})
    path = mio.write(m, tmp_path / f"{name}.csv")
    text = path.read_text().replace("# units: m/s^2", f"# units: {unit}")
    path.write_text(text)
    return path, rec


def test_any_channels_low_frequencies_displacement_single_file(tmp_path, capsys):
    """Three floors of a building, displacement in mm, modes at 0.2-0.6 Hz, one file, channels by glob."""
    path, rec = _building(tmp_path, "tower")
    m = mio.read(path)
    assert m.quantity("floor1.x") == "displacement" and m.unit("floor2.x") == "m"
    out = tmp_path / "oma"
    assert main(["oma", str(path), "--channels", "floor*", "--fmax", "1.5", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["quantities"] == dict.fromkeys(["floor1.x", "floor2.x", "floor3.x"], "displacement")
    assert summary["settings_last_file"]["fmin"] < 0.05 < rec.frequency_hz[0]  # 20 cycles of 30 min
    modes = _rows(out / "modes.csv")
    assert len(modes) == 3 and f"{len(modes)} modes" in printed
    np.testing.assert_allclose([r["frequency_hz"] for r in modes], rec.frequency_hz, rtol=2e-3)
    assert (out / "stability.png").exists()
    assert not (out / "per_file").exists() and not (out / "modes_per_measurement.csv").exists()  # one table
    assert summary["warnings"] == []  # a band given, an order found below the cap, no mode at the edge


def test_a_run_without_a_band_or_at_the_order_cap_warns_on_stderr_and_in_the_summary(tmp_path, capsys):
    """No --fmin/--fmax on a non-hand-arm record: the default band is said; a mode at the band's edge is said;
    with --order given the printed line says the orders were given, not a BIC order."""
    path, rec = _building(tmp_path, "tower", duration=600.0)
    out = tmp_path / "oma"
    assert main(["oma", str(path), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert any(w.startswith("tower.csv: no band given") for w in summary["warnings"])
    assert "warning: tower.csv: no band given" in err
    edge = rec.frequency_hz[-1] * 1.04  # the highest mode 4 % below the band's top
    assert main(["oma", str(path), "--fmin", "0.05", "--fmax", f"{edge:g}", "--order", "12", "--out",
                 str(tmp_path / "edge")]) == 0
    printed = capsys.readouterr()
    assert "orders 1..12 (given)" in printed.out
    summary = json.loads((tmp_path / "edge" / "summary.json").read_text())
    assert not any("no band given" in w for w in summary["warnings"])
    assert any("band's edge" in w for w in summary["warnings"]), summary["warnings"]


def _rows(path):
    """A CSV table as dicts, the numeric columns as floats (handarm's one CSV reader)."""
    def value(v):
        try:
            return float(v)
        except ValueError:
            return v

    return [{k: value(v) for k, v in r.items()} for r in read_csv(path)]


def test_single_file_never_merges_close_modes(tmp_path):
    """Two modes 3 % apart (closer than the 10 % between-subject grouping) stay two modes in one file's table."""
    M = np.diag([1.0, 1.0])
    K = np.array([[2.0e4, -0.6e3], [-0.6e3, 2.0e4]]) * 2.0  # split pair: sqrt((k+c)/(k-c)) = 1.030
    rec = ambient_record(M, K, 0.01, fs=100.0, duration_s=900.0, quantity="velocity", noise=0.02, seed=2)
    path = mio.write(mio.Measurement(100.0, {"a.x": rec.y[:, 0], "b.x": rec.y[:, 1]}), tmp_path / "pair.npz")
    out = tmp_path / "oma"
    assert main(["oma", str(path), "--fmax", "40", "--out", str(out)]) == 0
    modes = _rows(out / "modes.csv")
    assert rec.frequency_hz[1] / rec.frequency_hz[0] - 1 == pytest.approx(0.030, abs=1e-3)
    assert len(modes) == 2
    np.testing.assert_allclose([r["frequency_hz"] for r in modes], rec.frequency_hz, rtol=2e-3)


def test_five_channels_several_subjects_and_both_methods(tmp_path, capsys):
    """Two subjects x two repetitions of a 5-channel record: per-subject and overall modes; ARMA vs SSI-cov."""
    for subj, scale in (("s1", 1.0), ("s2", 1.03)):
        for rep in (0, 1):
            _building(tmp_path, f"{subj}_r{rep}", storeys=5, seed=10 * rep + int(scale * 100), scale=scale,
                      unit="m", duration=900.0)
    out = tmp_path / "oma"
    assert main(["oma", str(tmp_path), "--method", "both", "--fmax", "2.5", "--out", str(out)]) == 0
    for method in ("arma", "ssi-cov"):
        per_subject = (out / method / "modes_per_subject.csv").read_text()
        assert "s1" in per_subject and "s2" in per_subject
        overall = _rows(out / method / "modes.csv")
        assert len(overall) == 5 and all(r["n_files"] == 2 for r in overall)
        assert len(list((out / method / "per_file").glob("*.csv"))) == 4
    rows = _rows(out / "comparison.csv")
    pairs = [r for r in rows if r["frequency_rel_diff"] == r["frequency_rel_diff"]]
    assert len(pairs) >= 16 and max(abs(r["frequency_rel_diff"]) for r in pairs) < 0.005
    # a mode found by one method only is said once on stderr, for each unpaired row
    assert capsys.readouterr().err.count("only\n") == len(rows) - len(pairs)


def test_channel_and_unit_errors_name_the_file_and_what_was_expected(tmp_path, capsys):
    path, _ = _building(tmp_path, "a", duration=120.0)
    with pytest.raises(DataFileError, match=r"no channel matches 'wrist\.\*'; the file has floor1.x"):
        from handarm.steps.measurement import oma_step

        oma_step(path, tmp_path / "x", channels=["wrist.*"])
    other = mio.write(mio.Measurement(20.0, {"floor1.x": np.ones(10), "floor3.x": np.ones(10)}), tmp_path / "b.npz")
    assert other.exists()
    assert main(["oma", str(tmp_path), "--out", str(tmp_path / "y")]) == 2
    err = capsys.readouterr().err
    assert "b.npz" in err and "missing channel 'floor2.x'" in err and "expected floor1.x, floor2.x, floor3.x" in err
    assert not (tmp_path / "y" / "modes.csv").exists()
    bad = tmp_path / "c.csv"
    bad.write_text('# fs_hz: 10\n# units: {"p.x": "mm", "q.x": "m"}\np.x\n1\n2\n')
    with pytest.raises(DataFileError, match="'units' names 'q.x', which is not a channel"):
        mio.read(bad)
    mixed = mio.Measurement(100.0, {"handle.z": np.ones(4), "wrist.z": np.ones(4)}, units={"wrist.z": "m"})
    from handarm.analysis.measurement.transmissibility import h1

    with pytest.raises(DataFileError, match="one quantity"):
        h1(mixed, "wrist.z", fmin=1.0, fmax=10.0, nperseg=2)


def test_units_roundtrip_per_channel(tmp_path):
    m = mio.Measurement(50.0, {"a": np.arange(5.0), "b": np.arange(5.0)}, units={"b": "m/s"})
    for ext in ("csv", "npz", "uff"):
        r = mio.read(mio.write(m, tmp_path / f"u.{ext}"))
        assert r.quantity("a") == "acceleration" and r.quantity("b") == "velocity", ext


def test_ssi_cov_shows_labelled_progress_and_none_when_asked_not_to(capsys):
    """pyOMA-2's loops over the orders carry handarm's labels with progress on, and print nothing with it off."""
    from handarm.analysis.measurement.ssi import PHASES
    from handarm.lab.ambient import ambient_record, chain

    M, K = chain([1.0] * 2, [4e3] * 2)
    rec = ambient_record(M, K, 0.02, fs=50.0, duration_s=120.0, quantity="acceleration", noise=0.02, seed=1)
    s = OMASettings(method="ssi-cov", fmin=1.0, fmax=15.0, p_max=8)
    identify(rec.y, rec.fs_hz, s, progress=True)
    err = capsys.readouterr().err
    assert all(label in err for label in PHASES), err[-500:]
    identify(rec.y, rec.fs_hz, s, progress=False)
    assert not any(label in capsys.readouterr().err for label in PHASES)
