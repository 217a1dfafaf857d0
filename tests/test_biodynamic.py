"""The FE arm through the hand-handle interface as a biodynamic model: its fit recovers a known set, the
interface's limits, the shipped file reads back, the joint rule, and passivity."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from handarm.analysis.biodynamics import Reference
from handarm.analysis.fidelity import biodynamic as bd
from handarm.analysis.fidelity.impedance import AXES, Arms, BiodynamicSet, fit_impedance
from handarm.core.errors import DataFileError, ParameterError
from handarm.fem.hand_interface import HandInterface

F = np.array([10.0, 12.5, 16, 20, 25, 31.5, 40, 50, 63, 80, 100, 125, 160, 200, 250, 315, 400, 500])
#: The population spread of the tests' sets (the arms are built for it: the shipped 0.2 needs a larger basis).
SD = 0.1
KNOWN = BiodynamicSet(eta_soft=0.25, radial=HandInterface(0.012, 3e4, 80.0, 0.02, 1.5e4, 30.0),
                      axial=HandInterface(0.005, 8e3, 60.0))


@pytest.fixture(scope="module")
def arms(params):
    return Arms.build(params, mesh_size=0.03, sd_max=SD)


def synthetic(arms, axis, bset) -> Reference:
    """A reference made by the model itself (mean and a +-25 % / +-20 deg range around it)."""
    z = arms.impedance(axis, F, bset)
    ph = np.degrees(np.angle(z))
    return Reference("synthetic", F, np.abs(z), ph, np.abs(z) * 0.8, np.abs(z) * 1.25, ph - 20, ph + 20)


def test_the_fit_recovers_a_set_that_made_its_target(arms):
    refs = {a: synthetic(arms, a, KNOWN) for a in ("z", "y")}
    fit = fit_impedance(arms, ("z", "y"), references=refs, start=BiodynamicSet(eta_soft=0.1))
    assert fit.chi2 < 1e-3 * fit.n_residuals  # the target reproduced
    assert fit.bset.eta_soft == pytest.approx(0.25, rel=0.1)
    for a in ("z", "y"):
        np.testing.assert_allclose(arms.impedance(a, F, fit.bset), arms.impedance(a, F, KNOWN), rtol=1e-2)
    # a parameter held is held
    held = fit_impedance(arms, ("z",), references=refs, fixed={"radial.stiffness": 1e4}, eta_fixed=0.2)
    assert held.bset.radial.stiffness == pytest.approx(1e4) and held.bset.eta_soft == pytest.approx(0.2)
    with pytest.raises(ParameterError, match="fixed"):
        fit_impedance(arms, ("z",), fixed={"axial.stiffness": 1e4})


def test_a_stiff_interface_bonds_the_palm_and_every_set_is_passive(arms):
    """Through the interface each sensor's transmissibility is the bonded palm's times one factor, the palm's
    motion per handle motion (``Z_c / (Z_c + Z_a)``, the limits tested in ``tests/test_hand_interface.py``)."""
    f = np.geomspace(10.0, 300.0, 40)
    stiff = HandInterface(0.0, 2.2e5, 260.0)
    bonded = BiodynamicSet(eta_soft=0.0, radial=stiff, axial=stiff)
    za = arms.posture_180.response(f, None, {})[0]
    expected = stiff.impedance(2 * np.pi * f, za)[1]
    ratio = arms.transmissibility(f, bonded) / arms.transmissibility(f, None)
    np.testing.assert_allclose(ratio, np.repeat(expected[:, None], ratio.shape[1], axis=1), rtol=1e-9)
    for bset in (KNOWN, bonded, dataclasses.replace(KNOWN, normal=HandInterface()),
                 dataclasses.replace(KNOWN, population_sd=SD)):
        for a in AXES:
            z = arms.impedance(a, np.geomspace(10, 500, 60), bset)
            assert np.all(z.real >= 0) and np.all(np.abs(np.degrees(np.angle(z))) <= 90 + 1e-9), a


def test_the_joint_fit_takes_the_loss_factor_table_4_asks_for_and_the_rest_from_iso(arms, monkeypatch):
    """The loss factor with the most Table 4 resonances matched (a tie to the lower ISO chi2), the interfaces
    fitted on ISO's mean with the population of the documented spread; each structure element weighed."""
    monkeypatch.setattr(bd, "JOINT_ETA", (0.0, 0.15, 0.25))
    monkeypatch.setattr(bd, "POPULATION_SD", SD)
    fits = bd.loss_grid(arms)
    assert [f.bset.eta_soft for f in fits] == [0.0, 0.15, 0.25]  # held exactly
    best, grid = bd.joint_fit(arms, fits=fits)
    assert len(grid) == 3 and [g["eligible"] for g in grid] == [False, True, True]  # 0: no tissue's loss
    top = max((g for g in grid if g["eligible"]), key=lambda g: (g["table4_matched"], -g["chi2_iso"]))
    assert best.bset.eta_soft == pytest.approx(top["eta_soft"]) and best.chi2 == pytest.approx(top["chi2_iso"])
    assert best.bset.radial.stiffness == pytest.approx(top["radial_stiffness"])
    assert best.bset.population_sd == bd.POPULATION_SD
    assert best.table4["n_measured"] == 54 and set(best.iso) == set(AXES)
    assert best.table4["matched"] == top["table4_matched"]  # Table 4 scores the subject's own resonances
    # each structure element removed in turn and its evidence weighed with the BIC penalty
    ev = bd.structure_evidence(arms, best, fits)
    assert len(ev) == 4 and all(e["chi2_without"] >= e["chi2_with"] - 1e-6 for e in ev)
    assert ev[-1]["chi2_without"] == pytest.approx(fits[0].chi2)  # the loss row: ISO's own grid
    assert ev[-1]["chi2_with"] == pytest.approx(min(f.chi2 for f in fits))
    monkeypatch.setattr(bd, "TISSUE_ETA", (0.7, 0.8))
    with pytest.raises(ParameterError, match="JOINT_ETA"):
        bd.joint_fit(arms, fits=fits)
    for e in ev:
        assert e["gain"] == pytest.approx((e["chi2_without"] - e["chi2_with"]) / 2 - e["parameters"] / 2 * np.log(108))
        assert e["asked_for"] == (e["gain"] >= bd.EVIDENCE)


def test_the_population_mean_is_the_geometric_mean_of_the_scaled_subjects(arms):
    """The set's impedance with a population is ``exp(E[ln(s Z(f / s))])`` of the subject's
    (:mod:`handarm.analysis.fidelity.population`), on each axis; Table 4's transmissibility is the subject's."""
    from handarm.analysis.fidelity.population import members

    bset = dataclasses.replace(KNOWN, population_sd=SD)
    scales, w = members(SD)
    for a in AXES:
        subject = np.array([np.log(s * arms.impedance(a, F / s, bset.subject)) for s in scales])
        np.testing.assert_allclose(arms.impedance(a, F, bset), np.exp(w @ subject), rtol=1e-10)
    f = np.geomspace(5.0, 300.0, 30)
    np.testing.assert_allclose(arms.transmissibility(f, bset), arms.transmissibility(f, KNOWN), rtol=1e-12)


def test_the_shipped_file_reads_back_and_a_bad_one_is_named(tmp_path, params):
    text = bd.biodynamic_toml("biodynamic", params, KNOWN, mesh_size=0.012, fitted_to="a test", note="test")
    (tmp_path / "b.toml").write_text(text)
    p, bset, size = bd.load_biodynamic(tmp_path / "b.toml")
    assert bset == KNOWN and size == 0.012 and p.materials == params.materials
    (tmp_path / "bad.toml").write_text(text.replace("eta_soft", "eta_sfot"))
    with pytest.raises(DataFileError, match="eta_sfot"):
        bd.load_biodynamic(tmp_path / "bad.toml")
    with pytest.raises(ParameterError, match="eta_soft"):
        BiodynamicSet(eta_soft=0.9)


def test_the_biodynamic_models_impedance_and_power_steps_keep_the_power_identity(tmp_path, params):
    """``handarm impedance --model fe_biodynamic_elbow90 --params SET.toml`` then ``handarm power``: the handle's
    power is what the arm's regions and the interface absorb (within 1e-3), the palm tissue absorbs a share."""
    import json

    from handarm.core.io import read_csv
    from handarm.steps.biodynamics import impedance_step, power_step

    path = tmp_path / "set.toml"
    bset = dataclasses.replace(KNOWN, population_sd=SD)
    path.write_text(bd.biodynamic_toml("biodynamic", params, bset, mesh_size=0.03, fitted_to="a test", note="t"))
    s = impedance_step(tmp_path, model="fe_biodynamic_elbow90", params=path, n=40)
    assert {r["axis"] for r in s["third_octave"]} == {"x", "y", "z"}
    # the curves are the population's, the subject's beside them (its power the one the identity holds for)
    out = tmp_path / "fe_biodynamic_elbow90"
    mean, subject = (np.array([float(r["modulus_ns_per_m"]) for r in read_csv(out / name)])
                     for name in ("impedance.csv", "impedance_subject.csv"))
    assert mean.shape == subject.shape and not np.allclose(mean, subject, rtol=1e-3)
    assert "population" in s["curves"]
    p = power_step(tmp_path, model="fe_biodynamic_elbow90")
    assert p["identity_rel_error"] < 1e-3 and p["power_share"]["palm_tissue"] > 0.01
    assert json.loads((tmp_path / "fe_biodynamic_elbow90" / "power.json").read_text())["power_share"]
    with pytest.raises(ParameterError, match="params"):
        impedance_step(tmp_path, model="fe_biodynamic_elbow90", params=None, n=40)


def test_the_impedance_fit_reports_whether_a_set_keeps_table_3s_characteristic_modes(params):
    """The paper's own set keeps the first paper's three characteristic modes with the shoulder fixed (Table 3:
    the rigid rotation along y_h first, no z_h mode below 20 Hz, an elbow-joint mode among the first three); the
    report's line says what each condition's flags say."""
    from handarm.steps.impedance_fit import impedance_markdown, table3_characters

    chars = table3_characters(params, 0.03)
    assert [c["condition"] for c in chars] == ["shoulder_motion", "fixed_shoulder"]
    fixed = chars[1]
    assert fixed["kept"] and fixed["rigid_rotation"] and fixed["modes"][0]["frequency_hz"] < 20.0
    one = {"parameters": "p", "trabecular_rho": 1.0, "variants": [], "joint_grid": [], "characters": chars,
           "seconds": 1.0, "build_s": 1.0}
    text = impedance_markdown({"mesh_size": 0.03, "sets": {"a test": one}, "seconds": 1.0})
    line = next(x for x in text.splitlines() if "characteristic modes" in x)
    for c in chars:
        assert f"{c['condition']} {'kept' if c['kept'] else 'not kept'}" in line


def test_parameter_rows_say_which_interface_parameters_sit_at_a_documented_bound():
    """The shipped set's report lists each interface parameter against its range: at the lower or upper bound when
    the fit put it there, a mass at 0 as the element absent, a fingers' spring without a fingers' mass unused."""
    from handarm.analysis.fidelity.impedance import parameter_rows
    from handarm.fem.hand_interface import RANGES

    lo_k, hi_k = RANGES["stiffness"]
    bset = BiodynamicSet(eta_soft=0.1, radial=HandInterface(0.012, hi_k * (1 - 1e-6), 80.0, 0.02, 1.5e4, 30.0),
                         axial=HandInterface(0.0, lo_k, 60.0))
    rows = {(r["interface"], r["parameter"]): r for r in parameter_rows(bset)}
    assert len(rows) == 2 * 6  # no x_h interface of its own
    assert rows["radial", "stiffness"]["at"] == "upper" and rows["radial", "stiffness"]["note"] == ""
    assert rows["radial", "skin_mass"]["at"] == "" and rows["radial", "finger_stiffness"]["note"] == ""
    assert rows["axial", "stiffness"]["at"] == "lower"
    assert rows["axial", "skin_mass"]["at"] == "lower" and rows["axial", "skin_mass"]["note"] == "absent"
    assert rows["axial", "finger_stiffness"]["note"] == "unused"  # finger_mass 0: no fingers' path
    assert rows["axial", "damping"]["at"] == "" and rows["axial", "damping"]["serves"] == "y_h"
    assert {r["low"] for r in rows.values() if r["parameter"] == "stiffness"} == {lo_k}
