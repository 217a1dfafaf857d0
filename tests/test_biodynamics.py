"""Driving-point impedance, apparent mass, absorbed power and derived weightings against closed forms and
physical identities (ISO 10068's quantities; the energy-based exposure measure)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from handarm.core.errors import DataFileError, ParameterError
from handarm.fem.lumped import GROUND, HANDLE, Connection, Dof, Topology
from handarm.fem.lumped import driving_point as lumped_driving_point

F = np.geomspace(2.0, 500.0, 60)
W = 2 * np.pi * F


def _chain(n: int) -> Topology:
    """Handle - k1,c1 - m1 (- k2,c2 - m2): a mass chain hanging on the handle."""
    dofs = tuple(Dof(f"x{i}", "translation", f"m{i}") for i in range(1, n + 1))
    cons = [Connection("c1", "k1", "c1", {HANDLE: 1.0}, {"x1": 1.0})]
    cons += [Connection(f"c{i}", f"k{i}", f"c{i}", {f"x{i - 1}": 1.0}, {f"x{i}": 1.0}) for i in range(2, n + 1)]
    return Topology(dofs, tuple(cons))


def test_single_mass_spring_and_two_dof_chain_match_their_closed_forms():
    # a single mass on a near-rigid link (w^2 m / k < 1e-4 at 500 Hz): apparent mass = m, impedance = i w m
    force, _ = lumped_driving_point(_chain(1), {"m1": 0.8, "k1": 1e11, "c1": 0.0}, F)
    np.testing.assert_allclose(force[0] / -(W**2), 0.8, rtol=1e-4)
    np.testing.assert_allclose(force[0] / (1j * W), 1j * W * 0.8, rtol=1e-4)
    # a single spring and dashpot to ground: Z = c + k / (i w)
    top = Topology((Dof("x", "translation", "m"),), (Connection("s", "k", "c", {HANDLE: 1.0}, {GROUND: 1.0}),))
    force, _ = lumped_driving_point(top, {"m": 1.0, "k": 5e3, "c": 30.0}, F)
    np.testing.assert_allclose(force[0] / (1j * W), 30.0 + 5e3 / (1j * W), rtol=1e-12)
    # the 2-DOF chain by Cramer's rule
    v = {"m1": 0.4, "m2": 1.5, "k1": 2e5, "k2": 8e3, "c1": 60.0, "c2": 25.0}
    force, power = lumped_driving_point(_chain(2), v, F)
    z1, z2 = v["k1"] + 1j * W * v["c1"], v["k2"] + 1j * W * v["c2"]
    a11, a22 = z1 + z2 - W**2 * v["m1"], z2 - W**2 * v["m2"]
    x1 = z1 * a22 / (a11 * a22 - z2**2)
    x2 = z2 * x1 / a22
    np.testing.assert_allclose(force[0], z1 * (1 - x1), rtol=1e-10)
    np.testing.assert_allclose(force[0] / -(W**2), z1 * (1 - x1) / -(W**2), rtol=1e-10)
    # power: each dashpot's share, and their sum is the input power Re(Z) / w^2
    np.testing.assert_allclose(power["c2"][0], v["c2"] * np.abs(x1 - x2) ** 2 / W**2, rtol=1e-10)
    np.testing.assert_allclose(power["c1"][0] + power["c2"][0], (force[0] / (1j * W)).real / W**2, rtol=1e-10)


@pytest.mark.parametrize("glove", ["bare", "air1"])
def test_glove_arm_power_per_segment_sums_to_the_input(glove):
    from handarm.fem.glove_arm import SEGMENTS, driving_point

    force, power = driving_point(F, glove=glove)
    assert set(power) == set(SEGMENTS)
    z = force / (1j * W)
    np.testing.assert_allclose(sum(power.values()), z.real / W**2, rtol=1e-9)
    assert np.all(z.real > 0)  # a passive system absorbs power at every frequency
    if glove == "bare":  # the rigid contact (1e8 N/m) of the bare hand leaves the glove layers nothing to damp
        assert np.all(power["glove"] < 1e-4 * sum(power.values()))


def test_derived_weighting_of_a_single_dof_model_is_its_inverse_equal_power_contour():
    """Base-excited SDOF: absorbed power per unit rms acceleration ``P = w^2 c m^2 / |k - w^2 m + i w c|^2``; the
    acceleration that dissipates a fixed power is ``1 / sqrt(P)`` and the weighting is its inverse, normalised."""
    from handarm.analysis.biodynamics import derived_weighting

    m, k, c = 1.2, 2.0e4, 35.0
    f = np.geomspace(2.0, 500.0, 4001)
    w = 2 * np.pi * f
    _, power = lumped_driving_point(_chain(1), {"m1": m, "k1": k, "c1": c}, f)
    closed = w**2 * c * m**2 / np.abs(k - w**2 * m + 1j * w * c) ** 2
    np.testing.assert_allclose(power["c1"][0], closed, rtol=1e-10)
    a_eq = 1 / np.sqrt(closed)
    np.testing.assert_allclose(derived_weighting(power["c1"][0]), a_eq.min() / a_eq, rtol=1e-9)
    f_n = np.sqrt(k / m) / (2 * np.pi)
    assert abs(f[np.argmax(derived_weighting(closed))] / f_n - 1) < 2e-3  # maximal at the natural frequency
    with pytest.raises(ParameterError, match="quantity"):
        derived_weighting(np.zeros(3))


def _dashpot(model, c: float) -> sp.csr_matrix:
    """A dashpot between the wrist and elbow tissue probes along x."""
    a, b = model.sensor_dofs["Wrist_m"][0], model.sensor_dofs["Elbow_m"][0]
    C = sp.lil_matrix((model.basis.N, model.basis.N))
    C[a, a] = C[b, b] = c
    C[a, b] = C[b, a] = -c
    return C.tocsr()


@pytest.mark.parametrize("condition,axis", [("shoulder_motion", "z"), ("fixed_shoulder", "y")])
def test_fe_impedance_modal_matches_direct_and_power_sums_to_the_input(arm_model, params, condition, axis):
    from handarm.fem.driving_point import driving_point

    f = np.array([8.0, 31.5, 100.0, 250.0, 480.0] if condition == "fixed_shoulder" else [8.0, 31.5, 100.0, 250.0])
    kw = dict(eta=0.05, dashpots={"wrist_elbow": _dashpot(arm_model, 40.0)})
    direct = driving_point(arm_model, params, condition, f, axis=axis, solver="direct", **kw)
    modal = driving_point(arm_model, params, condition, f, axis=axis, **kw)
    np.testing.assert_allclose(modal.impedance, direct.impedance, rtol=5e-3)
    np.testing.assert_allclose(modal.apparent_mass, direct.apparent_mass, rtol=5e-3)
    for dp in (direct, modal):
        total = sum(dp.power.values())
        np.testing.assert_allclose(total, dp.input_power, rtol=1e-6)
        assert dp.power["dashpot:wrist_elbow"].max() > 0
        assert all(np.all(p >= -1e-12 * total.max()) for p in dp.power.values())


def test_fe_driving_force_tends_to_the_static_stiffness(arm_model, params):
    """At 0.05 Hz the clamped arm is a spring: F / U equals ``r^T (K_bb - K_bF K_FF^-1 K_Fb) r`` and Z's phase is
    -90 deg (stiffness-controlled)."""
    from handarm.fem.base_excitation import enforced_motion, palm_partition
    from handarm.fem.driving_point import driving_point
    from handarm.fem.system import Rayleigh

    K, M = arm_model.matrices(params)
    part = palm_partition(arm_model, "fixed_shoulder")
    em = enforced_motion(K, M, part)
    K = K.tocsr()
    k_static = part.r @ (K[part.palm][:, part.palm] @ part.r + K[part.palm][:, part.free] @ em.psi)
    dp = driving_point(arm_model, params, "fixed_shoulder", [0.05], damping=Rayleigh(0.0, 0.0), solver="direct")
    assert dp.force[0].real == pytest.approx(k_static, rel=1e-4)
    assert np.degrees(np.angle(dp.impedance[0])) == pytest.approx(-90.0, abs=1e-6)


def test_hand_axes_follow_the_elbow_flexion():
    from handarm.geometry.anthropometry import subject
    from handarm.geometry.layout import build_layout

    for angle, z in ((180.0, (1.0, 0.0)), (90.0, (0.0, 1.0)), (135.0, (np.cos(np.pi / 4), np.sin(np.pi / 4)))):
        axes = build_layout(subject("mean"), elbow_angle_deg=angle).hand_axes()
        np.testing.assert_allclose(axes["z"], z, atol=1e-12)
        assert abs(axes["z"] @ axes["y"]) < 1e-12


def test_reference_file_is_read_checked_and_scored(tmp_path):
    from handarm.analysis.biodynamics import read_reference, reference_score

    f = np.array([10.0, 20.0, 40.0, 80.0])
    z = 100 * np.exp(1j * np.deg2rad([40.0, 50.0, 30.0, 10.0]))
    p = tmp_path / "ref.csv"
    p.write_text("frequency_hz,modulus,phase_deg,lower,upper\n10,100,40,90,110\n20,100,50,,\n40,200,30,180,220\n"
                 "80,100,10,,\n")
    ref = read_reference(p)
    s = reference_score(f, z, ref)
    assert (s["n_compared"], s["n_with_band"], s["inside_band"]) == (4, 2, 1)
    assert s["rms_error_db"] == pytest.approx(np.sqrt((20 * np.log10(0.5)) ** 2 / 4))
    assert s["rms_error_deg"] == pytest.approx(0.0, abs=1e-9)
    ref_db = 20 * np.log10([100.0, 100.0, 200.0, 100.0])  # the best constant modulus misses by their spread
    assert s["constant_rms_error_db"] == pytest.approx(np.std(ref_db))
    bad = {"no_phase.csv": "frequency_hz,modulus\n10,1\n", "text.csv": "frequency_hz,modulus,phase_deg\n10,x,0\n",
           "band.csv": "frequency_hz,modulus,phase_deg,lower,upper\n10,5,0,6,7\n",
           "extra.csv": "frequency_hz,modulus,phase_deg,weight\n10,5,0,1\n"}
    for name, text in bad.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(DataFileError, match=name):
            read_reference(tmp_path / name)


def test_third_octave_weighting_and_daily_exposure_of_a_sine():
    from handarm.analysis.biodynamics import daily_exposure, third_octave_centres, third_octave_spectrum, weighted_rms
    from handarm.analysis.weighting import wh

    exact, nominal = third_octave_centres(10.0, 500.0)
    assert nominal[0] == 10.0 and nominal[-1] == 500.0 and nominal.size == 18 and 80.0 in nominal
    fs, t = 4096.0, np.arange(0, 20.0, 1 / 4096.0)
    x = 5.0 * np.sqrt(2) * np.sin(2 * np.pi * 80.0 * t)  # 5 m/s^2 rms at 80 Hz
    bands = third_octave_spectrum(x, fs, exact)
    assert bands[list(nominal).index(80.0)] == pytest.approx(5.0, rel=0.01)
    assert np.sum(bands**2) == pytest.approx(25.0, rel=0.01)
    a_w = weighted_rms(bands, wh(exact))
    assert a_w == pytest.approx(5.0 * abs(wh(exact[list(nominal).index(80.0)])), rel=0.02)
    assert daily_exposure(4.0, 2.0) == pytest.approx(2.0)
    with pytest.raises(ParameterError, match="hours"):
        daily_exposure(4.0, 0.0)


def test_impedance_and_power_steps_write_the_documented_tables(tmp_path, arm_mesh, capsys):
    from handarm.cli import main
    from handarm.core.io import read_csv
    from handarm.core.reference import GOST_IMPEDANCE_YH, reference_path
    from handarm.geometry.layout import SEGMENTS

    out, ref = tmp_path / "bio", str(reference_path(GOST_IMPEDANCE_YH))
    assert main(["power", "--model", "glove_bare", "--out", str(out)]) == 2  # impedance has not run
    assert "handarm impedance --model glove_bare" in capsys.readouterr().err
    assert main(["impedance", "--model", "fe_elbow90", "--out", str(out)]) == 2
    assert "model" in capsys.readouterr().err
    for model, axes in (("glove_air1", {"z"}), ("fe_fixed_shoulder_elbow180", {"z", "y", "x"})):
        axis = "y" if "y" in axes else "z"
        assert main(["impedance", "--model", model, "--mesh", str(arm_mesh), "--reference", ref,
                     "--reference-axis", axis, "--out", str(out)]) == 0
        assert main(["power", "--model", model, "--out", str(out)]) == 0
        d = out / model
        imp, am = read_csv(d / "impedance.csv"), read_csv(d / "apparent_mass.csv")
        assert list(imp[0]) == ["frequency_hz", "axis", "modulus_ns_per_m", "phase_deg"]
        assert list(am[0]) == ["frequency_hz", "axis", "modulus_kg", "phase_deg"]
        assert {r["axis"] for r in imp} == axes
        for r, m in zip(imp, am):  # |M| = |Z| / w
            assert float(m["modulus_kg"]) == pytest.approx(float(r["modulus_ns_per_m"]) /
                                                           (2 * np.pi * float(r["frequency_hz"])), rel=1e-5)
        rows = read_csv(d / "absorbed_power.csv")
        segs = [c for c in rows[0] if c.endswith("_w") and c != "input_w"]
        if model.startswith("fe"):
            assert segs == [f"{s}_w" for s in SEGMENTS]
            assert (d / "absorbed_power_tissue.csv").exists()
        for r in rows:
            assert sum(float(r[c]) for c in segs) == pytest.approx(float(r["input_w"]), rel=1e-4)
        weights = read_csv(d / "weightings.csv")
        assert max(float(r["palm_power"]) for r in weights) == pytest.approx(1.0)
        for name in ("impedance.png", "absorbed_power.png", "weightings.png", "exposure.csv"):
            assert (d / name).stat().st_size > 0
        import json

        s = json.loads((d / "impedance.json").read_text())
        assert s["reference"]["n_compared"] > 0 and s["reference"]["axis"] == axis
        assert s["reference"]["constant_rms_error_db"] > 0
        assert json.loads((d / "power.json").read_text())["identity_rel_error"] < 1e-6
        assert set(s["modulus_peaks_hz"]) == axes  # where |Z| peaks, per axis
