"""Model-discrepancy diagnosis: statistics, the reduced FE arm, blind studies on undeclared effects.

The studies here run on coarse settings (short records, a coarse mesh) so the suite stays fast; ``make
diagnosis`` runs the full-size study.
"""

from __future__ import annotations

import builtins
import json

import numpy as np
import pytest

from handarm.analysis.diagnosis import DiagnosisSettings, diagnose, observe
from handarm.analysis.diagnosis.glove_family import GloveFamily
from handarm.analysis.diagnosis.observation import as_estimated, fine_grid, residual, window_kernel
from handarm.core.errors import DataFileError, ParameterError
from handarm.lab.effects import Effect
from handarm.lab.experiment import measure
from handarm.lab.pole_residue import oscillator


def test_window_kernel_is_a_normalised_symmetric_lobe():
    k = window_kernel(4096, oversample=4, half_width=3)
    assert k.size == 25 and abs(k.sum() - 1) < 1e-12
    np.testing.assert_allclose(k, k[::-1], rtol=1e-9, atol=1e-12 * k.max())
    assert np.argmax(k) == 12


def test_window_bias_model_explains_h1_at_a_sharp_resonance():
    """Noise-free H1 of a lightly damped oscillator: the window-convolved model matches it far better than the
    model itself (estimator bias, not model error)."""
    pr = oscillator(40.0, 0.01)
    m = measure(pr, duration_s=20.0, snr_db=200, seed=1, channel_map={"x": "wrist.z"}, method="periodic")
    obs = observe([m], channels=["wrist.z"], nperseg=4096, fmax=200.0)
    f = fine_grid(obs)
    predicted = as_estimated(pr.frf(f), obs)[:, 0]
    raw = pr.frf(obs.f_hz)[:, 0]
    err_pred = np.abs(predicted - obs.H[:, 0]) / np.abs(obs.H[:, 0])
    err_raw = np.abs(raw - obs.H[:, 0]) / np.abs(obs.H[:, 0])
    assert err_raw.max() > 0.05  # the bias is real at a 0.8 Hz half-power band with 1.56 Hz bins
    assert err_pred.max() < 0.2 * err_raw.max()


def test_noise_estimate_agrees_with_repetition_scatter_and_true_model_is_noise():
    from handarm.lab.lumped import lumped_base_model

    fam = GloveFamily()
    pr = lumped_base_model(fam.top, fam.bare)
    ms = [measure(pr, duration_s=15.0, snr_db=30, seed=s, channel_map={o: f"{o}.z" for o in pr.outputs},
                  method="periodic") for s in (1, 2, 3)]
    obs = observe(ms, channels=fam.channels, nperseg=4096)
    assert 0.6 < obs.scatter_ratio < 1.5
    P = as_estimated(fam.predict(fam.base_x0, [], fine_grid(obs)), obs)
    chi2_per = np.sum(residual(obs, P) ** 2) / obs.n_data
    assert 0.7 < chi2_per < 1.15


def test_diagnosis_refuses_channels_the_model_does_not_have():
    m = measure(oscillator(40.0, 0.02), duration_s=4.0, seed=1, channel_map={"x": "wrist.z"}, method="periodic")
    obs = observe([m], channels=["wrist.z"], nperseg=2048)
    with pytest.raises(ParameterError, match="index_finger"):
        diagnose(obs, GloveFamily())
    with pytest.raises(ParameterError, match="alpha"):
        DiagnosisSettings(alpha=1.5)


def test_observe_names_the_missing_channel_and_the_file(tmp_path):
    m = measure(oscillator(40.0, 0.02), duration_s=4.0, seed=1, channel_map={"x": "wrist.z"}, method="periodic")
    with pytest.raises(DataFileError, match="elbow.z"):
        observe([m], channels=["wrist.z", "elbow.z"], nperseg=2048)


def test_cli_diagnose_errors_cleanly_on_an_empty_folder(tmp_path, capsys):
    from handarm.cli import main

    (tmp_path / "empty").mkdir()
    assert main(["diagnose", str(tmp_path / "empty"), "--model", "glove", "--out", str(tmp_path / "o")]) == 2
    assert "no measurement files" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_cli_diagnose_refuses_a_parameter_set_for_the_glove_model(tmp_path, capsys):
    from handarm.cli import main

    assert main(["diagnose", str(tmp_path), "--model", "glove", "--params", "x.toml"]) == 2
    assert "--params" in capsys.readouterr().err


def test_diagnose_uses_the_calibrated_set_when_one_exists_and_says_so(tmp_path, monkeypatch):
    from handarm.fem.materials import default_parameters
    from handarm.steps.diagnose import CALIBRATED, diagnosis_parameters

    monkeypatch.chdir(tmp_path)
    p, source = diagnosis_parameters()
    assert p.name == default_parameters().name and "does not exist" in source
    CALIBRATED.parent.mkdir(parents=True)
    CALIBRATED.write_text(default_parameters().to_toml().replace('name = "paper_bones"', 'name = "calibrated_x"'))
    p, source = diagnosis_parameters()
    assert p.name == "calibrated_x" and "calibrated" in source
    assert diagnosis_parameters("default")[0].name == default_parameters().name


def test_base_parameters_at_a_bound_are_flagged():
    from types import SimpleNamespace

    from handarm.analysis.diagnosis.summary import at_bounds

    fam = SimpleNamespace(base_names=("gain", "alpha"), base_lower=np.log([0.9, 1.0]), base_upper=np.log([1.1, 100]))
    flagged = at_bounds(fam, np.log([0.9, 10.0]))
    assert [(b["parameter"], b["bound"]) for b in flagged] == [("gain", "lower")]
    assert at_bounds(fam, np.log([1.0, 10.0])) == []


def test_noise_bumps_are_not_resonances_but_a_real_one_is():
    """A 1-DOF transmissibility (10 Hz, 5 %) with 2 % relative noise: the plain prominence rule finds bumps all
    along the curve (the largest near 6 noise sds); with the noise given, only the resonance stands out."""
    from handarm.analysis.resonances import find_resonances

    f = np.geomspace(2, 500, 3000)
    r = f / 10.0
    T = np.abs((1 + 2j * 0.05 * r) / (1 - r**2 + 2j * 0.05 * r))
    noisy = T * (1 + 0.02 * np.random.default_rng(0).standard_normal(f.size))
    assert len(find_resonances(f, noisy, min_prominence=0.002)) > 20
    peaks = find_resonances(f, noisy, min_prominence=0.002, noise=np.full(f.size, 0.02))
    assert len(peaks) == 1 and abs(peaks[0].frequency_hz / 10.0 - 1) < 0.03


def test_diagnosis_code_never_reads_ground_truth(tmp_path, monkeypatch):
    """Runtime: a diagnosis with ``open`` patched to fail on any truth file works (the structure, that the blind
    side never imports the lab, is ``tests/test_architecture.py``)."""
    from handarm.analysis.diagnosis.session import diagnose_set
    from handarm.lab.blind_study import Lab

    lab = Lab("glove", duration_s=8.0)
    data = lab.simulate_case(tmp_path / "case", [Effect("point_mass", "wrist", 0.04)], seed=3)
    real_open = builtins.open

    def guarded(file, *a, **k):
        if "truth" in str(file):
            raise AssertionError(f"diagnosis opened {file}")
        return real_open(file, *a, **k)

    monkeypatch.setattr(builtins, "open", guarded)
    d, _ = diagnose_set(data, "glove", progress=False, settings=DiagnosisSettings(nperseg=4096))
    assert [c["effect"] for c in d.claimed] == ["point_mass@wrist"]
    # every step reports the error its best candidate leaves, claimed or not
    assert d.steps[0]["error_after"] < d.steps[0]["error_before"]


def _clamped_palm_frequencies(model, params, condition: str, n: int) -> np.ndarray:
    """Full-FE natural frequencies with the palm contact held (the enforced-motion model the reduced arm is)."""
    from handarm.fem.modal import modal_analysis
    from handarm.fem.system import LinearSystem

    K, M = model.matrices(params)
    free = np.setdiff1d(model.free_dofs(condition), model.basis.get_dofs("palm_contact").flatten())
    return modal_analysis(LinearSystem(M=M[free][:, free].tocsc(), K=K[free][:, free].tocsc()), n).frequencies_hz


@pytest.fixture(scope="module")
def fixed_family(arm_model, params):
    from handarm.analysis.diagnosis.fe_family import FEFamily
    from handarm.fem.reduced_basis import BasisData

    return FEFamily(arm_model, params, "fixed_shoulder",
                    data=BasisData(arm_model, params, "fixed_shoulder", f_basis=800.0))


def test_reduced_arm_is_the_fe_model_for_both_conditions_and_a_stiffer_joint(fixed_family, arm_model, params):
    from handarm.fem.reduced import Modification

    n = 12
    fixed = _clamped_palm_frequencies(arm_model, params, "fixed_shoulder", n)
    np.testing.assert_allclose(fixed_family.arm().modes(Modification())[0][:n], fixed, rtol=1e-6)
    motion = _clamped_palm_frequencies(arm_model, params, "shoulder_motion", n)
    np.testing.assert_allclose(fixed_family.arm().modes(Modification(motion=True))[0][:n], motion, rtol=2e-3)
    import dataclasses

    joint = params.material_of("elbow_joint", "joint")
    stiff = dataclasses.replace(params, overrides={**params.overrides,
                                                   "elbow_joint": dataclasses.replace(joint, E=joint.E * 2.5)},
                                allow_out_of_range=True)
    full = _clamped_palm_frequencies(arm_model, stiff, "fixed_shoulder", n)
    red = fixed_family.arm(("elbow_joint",)).modes(Modification(E_factor={"elbow_joint": 2.5}))[0][:n]
    np.testing.assert_allclose(red, full, rtol=3e-3)


def test_table5_residual_is_traced_to_shoulder_motion(fixed_family):
    """The paper's own conclusion, by evidence: from the fixed-shoulder model, shoulder mobility is the
    candidate the measured frequencies ask for first, by a wide margin."""
    from handarm.analysis.diagnosis import diagnose_frequencies
    from handarm.core.reference import table5_column

    d = diagnose_frequencies(table5_column("oma_arma_hz"), fixed_family, sigma=0.022, max_effects=1)
    first = d.ranking[0]
    assert first[0]["candidate"] == "shoulder_mobility"
    assert first[0]["delta_bic"] > 10 and first[0]["delta_bic"] > 2 * first[1]["delta_bic"]
    assert d.score_after["matched_5pct"] > d.score_before["matched_5pct"]


def test_a_resumed_study_reuses_a_case_only_from_the_same_plan_and_code(tmp_path):
    """An interrupted study scores its finished cases again without recomputing them; a case finished by other
    code (or for another plan) is recomputed, never silently reused."""
    from handarm.lab.blind_study import plan_cases, run_case

    case = plan_cases(n_fe=0, n_glove=1, seed=3, glove_kinds=("none",))[0]
    conf = {"out_dir": str(tmp_path), "mesh_size": 0.02, "fe_kw": None, "lab_kw": {"duration_s": 15.0},
            "settings": DiagnosisSettings(nperseg=4096)}
    first = run_case(case, conf)
    done = tmp_path / "cases" / case.name / "diagnosis.json"
    stamp = done.stat().st_mtime_ns
    assert run_case(case, conf) == first and done.stat().st_mtime_ns == stamp  # scored again, not recomputed
    truth_file = tmp_path / "cases" / case.name / "truth.json"
    truth = json.loads(truth_file.read_text())
    truth_file.write_text(json.dumps({**truth, "code": "other"}))
    assert run_case(case, conf)["truth"] == "none" and done.stat().st_mtime_ns != stamp


def test_a_screening_fit_holds_the_accepted_effects_and_counts_their_parameters():
    """The step's screening (:func:`handarm.analysis.diagnosis.loop.fit_effects` with ``fixed_x``): the
    accepted effect keeps its values exactly, its parameters still count in BIC, and a candidate that can
    vanish (a mass of 0 kg) cannot make the fit worse than the one it starts from."""
    from handarm.analysis.diagnosis.loop import fit_effects
    from handarm.lab.lumped import lumped_base_model

    fam = GloveFamily()
    pr = lumped_base_model(fam.top, fam.bare)
    strap = Effect("strap", "elbow", f_hz=120.0, zeta=0.1)
    ms = [measure(pr, duration_s=15.0, snr_db=30, seed=s, channel_map={o: f"{o}.z" for o in pr.outputs},
                  effects=[strap], method="periodic") for s in (1, 2, 3)]
    obs = observe(ms, channels=fam.channels, nperseg=4096)
    cands = {c.label: c for c in fam.candidates()}
    current = fit_effects(obs, fam, [cands["strap@elbow"]])
    held = current.effects[0][1]
    screen = fit_effects(obs, fam, [cands["strap@elbow"], cands["point_mass@wrist"]], base_x0=current.base_x,
                         fit_base=False, fixed_x=[held])
    np.testing.assert_array_equal(screen.effects[0][1], held)
    np.testing.assert_array_equal(screen.base_x, current.base_x)
    assert screen.k == current.k + 1  # base and strap fitted earlier, plus the new mass
    assert np.all(np.isnan(screen.uncertainty[0]))
    assert screen.chi2 <= current.chi2 * (1 + 1e-3)
    assert np.exp(held[1]) == pytest.approx(120.0, rel=0.02)


def test_a_paths_second_resonance_comes_after_its_first_and_acts_on_every_channel():
    from handarm.analysis.diagnosis.family import upstream_candidate

    fam = GloveFamily()
    first, second = upstream_candidate(), upstream_candidate(second=True)
    assert second.label == "upstream@2nd"
    assert not fam.compatible(second, []) and fam.compatible(second, [first])
    assert not fam.compatible(first, [first])
    f = np.linspace(5.0, 500.0, 200)
    x = np.array([np.log(200.0), np.log(0.1)])
    np.testing.assert_allclose(fam.predict(fam.base_x0, [(second, x)], f), fam.predict(fam.base_x0, [(first, x)], f))
    bare = fam.predict(fam.base_x0, [], f)
    both = fam.predict(fam.base_x0, [(first, x), (second, x + [np.log(1.6), 0.0])], f)
    assert np.all(np.abs(both / bare - 1).max(axis=0) > 0.5)  # every channel filtered


@pytest.mark.parametrize("excesses, expected", [
    ([100.0, 35.0], False),             # a large step, much left: the next step may be claimed
    ([100.0, 30.0, 7.0], False),        # nothing more can be claimed, but one step of the last size reaches noise
    ([100.0, 30.0, 7.0, 5.5], True),    # a small step after the claims: what is left exceeds it
    ([100.0, 99.6], True),              # a first step that cannot be claimed: nothing ever will be
    ([100.0, 61.0, 36.0], False),       # steps still large
    ([100.0, 61.0, 36.0, 26.4], True),  # the run of claimable steps broke at 9.6 %
    ([0.0, 0.0], False),                # no excess error: the noise test ends the loop, not this rule
])
def test_the_loop_settles_only_when_later_steps_cannot_change_the_claims(excesses, expected):
    from handarm.analysis.diagnosis.verdict import settled

    assert settled(excesses) is expected


def test_candidate_fits_in_two_processes_give_the_serial_diagnosis(tmp_path):
    """``DiagnosisSettings(workers=2)`` fits each step's candidates in forked processes: the same steps, the same
    numbers, the same verdict as in this process (a glove set with two effects, so that the stepping goes on)."""
    from handarm.analysis.diagnosis.session import diagnose_set
    from handarm.lab.blind_study import Lab

    effects = [Effect("point_mass", "wrist", 0.04), Effect("strap", "elbow", f_hz=140.0, zeta=0.06)]
    data = Lab("glove", duration_s=8.0).simulate_case(tmp_path / "case", effects, seed=5)
    runs = [diagnose_set(data, "glove", progress=False,
                         settings=DiagnosisSettings(nperseg=4096, max_effects=2, workers=w))[0] for w in (1, 2)]
    serial, parallel = ([(s["candidate"], s["delta_bic"]) for s in d.steps] for d in runs)
    assert len(serial) >= 2 and [c for c, _ in serial] == [c for c, _ in parallel]
    np.testing.assert_allclose([b for _, b in serial], [b for _, b in parallel], rtol=1e-9)
    assert runs[0].verdict == runs[1].verdict and runs[0].stop == runs[1].stop
    with pytest.raises(ParameterError, match="workers"):
        DiagnosisSettings(workers=0)


def test_a_turned_sensor_mixes_its_own_two_channels_as_the_lab_turns_it(fixed_family):
    """``orientation@<location>``: the lab's turned accelerometer (:mod:`handarm.lab.experiment`) reads
    ``(c z + s y, -s z + c y)``; the candidate reads the model the same way, leaves every other channel as it was,
    and turning back by the same angle gives the model's own reading."""
    from handarm.analysis.diagnosis.family import turned

    fam = fixed_family
    cands = {c.label: c for c in fam.candidates()}
    assert {"orientation@wrist", "orientation@elbow", "orientation@shoulder"} <= set(cands)
    f = np.linspace(5.0, 400.0, 60)
    base = fam.predict(fam.base_x0, [], f)
    T = fam.predict(fam.base_x0, [(cands["orientation@elbow"], np.array([20.0]))], f)
    iz, iy = fam.channels.index("elbow.z"), fam.channels.index("elbow.y")
    c, s = np.cos(np.radians(20.0)), np.sin(np.radians(20.0))
    np.testing.assert_allclose(T[:, iz], c * base[:, iz] + s * base[:, iy], rtol=1e-12)
    np.testing.assert_allclose(T[:, iy], -s * base[:, iz] + c * base[:, iy], rtol=1e-12)
    others = [i for i in range(len(fam.channels)) if i not in (iz, iy)]
    np.testing.assert_array_equal(T[:, others], base[:, others])
    np.testing.assert_allclose(turned(T.copy(), fam.channels, "elbow", -20.0), base, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("effect, where", [(Effect("strap", "elbow", f_hz=120.0, zeta=0.1), "elbow"),
                                           (Effect("point_mass", "wrist", 0.05), "spread"),
                                           (None, "noise")])
def test_the_residual_is_localised_at_a_faulty_sensor_and_nowhere_for_an_effect_on_the_arm(effect, where):
    """Leave one location out (:mod:`handarm.analysis.diagnosis.localise`): a strap resonance filters one
    sensor's channel only, so the base fitted to the others is at noise and that sensor is named; a mass on the
    wrist changes every channel, so no location's removal helps ("spread"); the lab's own model is noise."""
    from handarm.analysis.diagnosis.localise import localise
    from handarm.analysis.diagnosis.loop import fit_effects
    from handarm.fem.glove_arm import SEGMENT_DOF
    from handarm.lab.lumped import lumped_base_model, lumped_with_effects

    fam = GloveFamily()
    effects = [effect] if effect is not None else []
    top, v = lumped_with_effects(fam.top, fam.bare, [e for e in effects if e.kind != "strap"], SEGMENT_DOF)
    pr = lumped_base_model(top, v, outputs=list(fam.top.outputs))
    ms = [measure(pr, duration_s=15.0, snr_db=30, seed=s, channel_map={o: f"{o}.z" for o in pr.outputs},
                  effects=[e for e in effects if e.kind == "strap"], method="periodic") for s in (1, 2, 3)]
    obs = observe(ms, channels=fam.channels, nperseg=4096)
    full = fit_effects(obs, fam, [])
    loc = localise(obs, fam, full, lambda o, f: fit_effects(o, f, []), 0.01)
    assert loc.where == where, loc.rows
    if where == "elbow":
        row = next(r for r in loc.rows if r["held_out"] == "elbow")
        # the base over every channel spread the elbow's misfit onto channels the strap never touched
        spread_before = max(v for k, v in loc.rows[0]["channels"].items() if not k.startswith("elbow"))
        spread_after = max(v for k, v in row["channels"].items() if not k.startswith("elbow"))
        assert spread_after < 2.0 < spread_before and loc.base_x is not None
        # the whole loop: localised, the strap named, and the report says where the residual was
        from handarm.steps.diagnose import markdown

        d = diagnose(obs, fam, DiagnosisSettings(nperseg=4096))
        assert d.localisation.where == "elbow" and [c["effect"] for c in d.claimed] == ["strap@elbow"]
        assert "The residual sits at the elbow sensor" in markdown(d, fam)


@pytest.fixture(scope="module")
def off_node_arm(arm_model, params):
    """A reduced arm with sensor lines and the forearm's skin, and the lab's FE arm it is checked against."""
    from handarm.fem.harmonic import default_damping
    from handarm.fem.reduced import ReducedArm
    from handarm.fem.reduced_basis import BasisData
    from handarm.lab.fe import fe_base_model

    data = BasisData(arm_model, params, "shoulder_motion", f_basis=800.0)
    arm = ReducedArm(data, default_damping(), sensor_lines=True, skins=("forearm",))
    return arm, fe_base_model(arm_model, params, "shoulder_motion", f_modes=800.0)


F_OFF = np.linspace(5.0, 400.0, 300)


def test_a_moved_sensor_reads_the_fe_field_where_it_sits(off_node_arm, arm_model, params):
    """``position@<location>``: the reduced arm's sensor lines give the lab's FE reading at the moved point
    (:func:`handarm.lab.fe.fe_base_model` with a ``position`` effect: the FE interpolation there) as well as it
    reads the unmoved sensor, and a move changes the channel by far more than that agreement."""
    from handarm.fem.reduced import Modification
    from handarm.lab.fe import fe_base_model

    arm, lab0 = off_node_arm
    base = arm.transmissibility(Modification(), F_OFF)
    unmoved = np.abs(base - lab0.frf(F_OFF)).max(axis=0) / np.abs(base).max(axis=0)
    for shift in (0.03, -0.01):
        lab = fe_base_model(arm_model, params, "shoulder_motion", effects=[Effect("position", "wrist", shift)],
                            f_modes=800.0).frf(F_OFF)
        red = arm.transmissibility(Modification(sensor_shifts={"wrist": shift}), F_OFF)
        err = np.abs(red - lab).max(axis=0) / np.abs(lab).max(axis=0)
        assert err[:2].max() < max(1.5 * unmoved[:2].max(), 1e-3), (err, unmoved)
        np.testing.assert_allclose(err[2:], unmoved[2:], rtol=1e-3)
        np.testing.assert_array_equal(red[:, 2:], base[:, 2:])  # the other sensors untouched
        change = np.abs(red - base).max(axis=0) / np.abs(base).max(axis=0)
        assert change[:2].max() > 5 * err[:2].max(), (change, err)
    with pytest.raises(ParameterError, match="sensor_shifts"):
        arm.transmissibility(Modification(sensor_shifts={"wrist": 0.2}), F_OFF)


def test_a_mass_anywhere_on_a_segments_skin_is_the_fe_arm_with_that_point_mass(off_node_arm, arm_model, params):
    """``skin_mass@<segment>``: the reduced arm with the segment's skin vectors and its exact point rows is the
    lab's FE arm with ``m P^T P`` at that point (:func:`handarm.geometry.segments.skin_point`), off the axis too,
    within a small share of what the mass itself changes."""
    from handarm.fem.reduced import Modification
    from handarm.lab.fe import fe_base_model

    arm, lab0 = off_node_arm
    base = lab0.frf(F_OFF)
    for along, across, kg in ((0.3, -0.7, 0.08), (0.6, 0.85, 0.05)):
        lab = fe_base_model(arm_model, params, "shoulder_motion", f_modes=800.0,
                            effects=[Effect("skin_mass", "forearm", kg, position=along, across=across)]).frf(F_OFF)
        red = arm.transmissibility(Modification(skin_masses=(("forearm", along, across, kg),)), F_OFF)
        err = (np.abs(red - lab).max(axis=0) / np.abs(lab).max(axis=0)).max()
        change = (np.abs(lab - base).max(axis=0) / np.abs(lab).max(axis=0)).max()
        assert err < 3e-3 and change > 10 * err, (err, change)
    with pytest.raises(ParameterError, match="skins"):
        arm.transmissibility(Modification(skin_masses=(("palm", 0.5, 0.0, 0.05),)), F_OFF)
