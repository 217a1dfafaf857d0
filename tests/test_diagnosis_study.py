"""Blind diagnosis studies on coarse settings: virtual-lab sets with an undeclared effect, diagnosed from the
measurement files alone and scored against the truth afterwards (``make diagnosis`` runs the full-size study).

Apart from ``tests/test_diagnosis.py`` so that the two test processes share the suite's longest fixtures evenly.
"""

from __future__ import annotations

import json

import pytest

from handarm.analysis.diagnosis import DiagnosisSettings


@pytest.fixture(scope="module")
def glove_study(tmp_path_factory):
    from handarm.steps.lab import diagnose_study_step

    out = tmp_path_factory.mktemp("glove_study")
    kinds = ("none", "mount", "upstream", "upstream2", "absorber", "wobble", "pair", "strap")
    summary = diagnose_study_step(out, n_fe=0, n_glove=len(kinds), seed=11, lab_kw={"duration_s": 15.0},
                                  glove_kinds=kinds,
                                  settings=DiagnosisSettings(nperseg=4096), progress=False, workers=1)
    return summary["glove"], out


def test_glove_study_finds_library_effects_and_never_forces_an_attribution(glove_study):
    s, out = glove_study
    assert s["cases"] == 8 and s["no_effect_cases"] == 1 and s["outside_cases"] == 1
    cases = json.loads((out / "study.json").read_text())["cases"]
    # every library effect in the candidates' form is found; a form-mismatched one is found or left
    # unexplained, never attributed to something else (the study in results/diagnosis gives the rates)
    assert all(c["right"] for c in cases if c["truth"] not in ("none", "outside") and not c["form_mismatch"]), \
        (out / "study.md").read_text()
    assert not any(c["claimed"] and not c["right"] for c in cases if c["form_mismatch"])
    assert s["error_halved"] == s["right_effect_and_location"]
    assert s["no_effect_false_claims"] == 0
    assert s["outside_misattributed"] == 0
    assert (out / "study.md").read_text().startswith("# Diagnosis study")
    assert {"family", "truth_kind", "form_mismatch", "verdict", "right", "false_claim"} <= set(cases[0])
    assert {c["verdict"] for c in cases} <= {"explained", "mostly_explained", "unexplained", "no_effect"}
    assert not any(c["false_claim"] for c in cases)
    kind = {c["kind"]: c for c in cases}
    # a mount whose mass acts back on the arm is the library's strap with mass (lab and family implement it
    # independently), its frequency recovered and its mass within two of its reported sds (a mount on the
    # palm, next to the handle, loads the arm little: its mass is the least identified)
    mount = kind["mount"]
    truth = mount["truth_detail"][0]
    claim = json.loads((out / "cases" / mount["case"] / "diagnosis.json").read_text())["claimed"][0]
    assert mount["verdict"] == "explained"
    assert abs(claim["mass_kg"] - truth["value"]) < 2 * claim["mass_kg_sd"]
    assert claim["f_hz"] == pytest.approx(truth["f_hz"], rel=0.03)
    # a two-mass excitation path on rubber, when claimed, is claimed as the path's resonances (never as a strap
    # at each sensor in turn)
    assert kind["upstream2"]["claimed"] in ([], ["upstream"], ["upstream", "upstream@2nd"])
    # an absorber on the hand, outside the library, is claimed as nothing
    assert not kind["absorber"]["claimed"]
    # a mass wobbling on a finger's soft tissue (above the band) is mostly the finger's point mass
    assert kind["wobble"]["right"] and kind["wobble"]["verdict"] in ("explained", "mostly_explained")


@pytest.fixture(scope="module")
def fe_case_study(tmp_path_factory):
    """Eight FE cases on a coarse mesh: none, a mounted sensor with its mass, a mass between the sensors, joint
    stiffness, the shoulder's mobility (the lab's free shoulder diagnosed from the fixed-shoulder model, the
    first paper's situation), a sensor turned in its mount, a sensor away from its recorded place and a mass on
    the skin off the segment's axis."""
    from handarm.steps.lab import diagnose_study_step

    out = tmp_path_factory.mktemp("fe_study")
    summary = diagnose_study_step(out, n_fe=8, n_glove=0, seed=5, mesh_size=0.02, lab_kw={"duration_s": 15.0},
                                  fe_kinds=("none", "mount", "segment_mass", "joint", "shoulder", "misaligned",
                                            "position", "skin_mass"),
                                  fe_kw={"f_modes": 800.0, "family": {"f_basis": 800.0}},
                                  settings=DiagnosisSettings(nperseg=4096, fmax=400.0), progress=False, workers=1)
    return summary["fe"], out


def test_fe_study_cases(fe_case_study):
    s, out = fe_case_study
    assert s["cases"] == 8 and s["with_library_effect"] == 7
    assert s["right_effect_and_location"] == 7, (out / "study.md").read_text()
    assert s["no_effect_false_claims"] == 0
    assert s["error_halved"] == 7
    cases = {c["kind"]: c for c in json.loads((out / "study.json").read_text())["cases"]}
    # the mass between the sensors is found on its segment, within a tenth of the segment of where it sits
    assert cases["segment_mass"]["position_error"] < 0.1
    # the turned sensor: its angle within a degree, the residual localised at it (the base fitted to the other
    # sensors is at noise there), and the verdict names a bench check, not an effect on the arm; an effect on
    # the arm itself (a stiffer joint) is localised nowhere
    turned = cases["misaligned"]
    assert turned["angle_error_deg"] < 1.0
    assert turned["localised_at"] == turned["truth"].split("@")[1]
    assert "check its mount" in turned["verdict_text"] and "measurement's description" in turned["verdict_text"]
    assert cases["joint"]["localised_at"] == "spread" and "check" not in cases["joint"]["verdict_text"]
    moved = cases["position"]  # the moved sensor: its place within 5 mm, named as a bench check
    assert moved["shift_error_cm"] < 0.5 and moved["localised_at"] == moved["truth"].split("@")[1]
    assert "check where it sits" in moved["verdict_text"]
    # the mass on the skin: found on its segment (not on the axis), its place within a tenth of the area
    assert cases["skin_mass"]["skin_error"] < 0.1 and "check" not in cases["skin_mass"]["verdict_text"]
