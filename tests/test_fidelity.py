"""Fidelity: the model's resonances counted the way the experiment counted them."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest


def test_model_resonances_are_the_peaks_a_noise_free_laboratory_measures(arm_model, params):
    """The transmissibility path (reduced arm, enforced palm motion, the measured peak rule) finds the same peaks
    as H1 of noise-free virtual-lab records of the same arm (the lab's pole-residue model, exact periodic
    simulation): every lab peak in 20-400 Hz has a model peak within 2 %, on the same channel, and vice versa
    (both models keep the modes below 1 kHz here, to keep the test short)."""
    from handarm.analysis.fidelity.tables import model_resonances
    from handarm.analysis.measurement.transmissibility import h1, resonances
    from handarm.fem.reduced_basis import BasisData
    from handarm.lab.experiment import measure
    from handarm.lab.fe import fe_base_model

    data = BasisData(arm_model, params, "shoulder_motion", f_basis=1000.0)
    model = model_resonances(arm_model, params, "shoulder_motion", data=data)
    m = measure(fe_base_model(arm_model, params, f_modes=1000.0), duration_s=30.0, snr_db=200.0, seed=4,
                method="periodic")
    for ch in ("wrist.z", "wrist.y", "elbow.z", "elbow.y", "shoulder.z", "shoulder.y"):
        lab = [r["frequency_hz"] for r in resonances(h1(m, ch, fmin=2.5, fmax=500.0))]
        ours = [r["frequency_hz"] for r in model if f"{r['location']}.{r['axis']}" == ch]
        assert lab and ours, ch
        for a, b in ((lab, ours), (ours, lab)):
            for f in a:
                if 20 < f < 400:
                    assert np.min(np.abs(np.array(b) / f - 1)) < 0.02, (ch, f, b)


def test_scores_of_a_model_list_by_location_and_axis():
    from handarm.analysis.fidelity.tables import table4_ranges, table4_score

    ranges = table4_ranges()
    assert sum(len(v) for v in ranges.values()) == 54
    # a model with one resonance at the centre of every measured range scores 54 of 54, far above chance
    centre = {g: [float(np.sqrt(lo * hi)) for lo, hi in v] for g, v in ranges.items()}
    s = table4_score(centre)
    assert s.matched == 54 and s.precision == 1.0 and s.p_chance < 0.001


def test_a_laterally_free_palm_shows_the_low_arm_modes_a_held_palm_suppresses(arm_model, params):
    """With the palm held along y_h by the handle, the arm has no transmissibility peak below 20 Hz at any sensor
    (the hand cannot move sideways, so the rigid rotation about the shoulder is blocked); with the palm free along
    y_h the rotation about the shoulder appears (5-10 Hz, the paper's Table 3 mode 1), as in Table 4's 5-9 Hz
    measured ranges. The free partition prescribes only the z_h DOFs."""
    from handarm.analysis.fidelity.tables import model_resonances
    from handarm.core.errors import ParameterError
    from handarm.fem.base_excitation import palm_partition
    from handarm.fem.reduced_basis import BasisData

    held, free = palm_partition(arm_model, "shoulder_motion"), palm_partition(arm_model, "shoulder_motion", "free_y")
    assert free.palm.size * 2 == held.palm.size and np.all(free.r == 1.0) and free.free.size > held.free.size
    low = {}
    for grip in ("held", "free_y"):
        rows = model_resonances(arm_model, params, "shoulder_motion", grip=grip,
                                data=BasisData(arm_model, params, "shoulder_motion", f_basis=600.0, grip=grip))
        low[grip] = [r["frequency_hz"] for r in rows if r["frequency_hz"] < 20]
    assert not low["held"]
    assert low["free_y"] and all(4.0 < f < 11.0 for f in low["free_y"])
    with pytest.raises(ParameterError, match="grip"):
        palm_partition(arm_model, "shoulder_motion", "glued")


def test_a_reduced_variant_is_confirmed_by_its_full_solve_or_flagged():
    """The agreement of two resonance lists per channel (a reduced arm's against its full solve), and the loop
    report flagging a variant whose reduced resonances are off by more than the tolerance."""
    from handarm.analysis.resonances import agreement
    from handarm.steps.fidelity_loop_report import CONFIRM_TOL, confirmation_markdown

    full = {"wrist.z": [10.0, 100.0], "elbow.y": [50.0]}
    a = agreement(full, {"wrist.z": [10.0, 101.0], "elbow.y": [50.0, 300.0]})
    assert a == {"max_relative_difference": pytest.approx(0.01), "pairs": 3, "unpaired": 1}
    assert agreement(full, full) == {"max_relative_difference": 0.0, "pairs": 3, "unpaired": 0}
    good = SimpleNamespace(split="a", rebased=False, confirmation={**agreement(full, full), "fit_reduced": 5,
                                                                   "fit_full": 5})
    bad = SimpleNamespace(split="b", rebased=False, confirmation={**a, "fit_reduced": 5, "fit_full": 4})
    text = "\n".join(confirmation_markdown([good, bad]))
    assert "`a`: 0.0e+00 over 3 pairs, 0 unpaired; fit set 5 -> 5 matched;" in text
    assert "`b`: 1.0e-02" in text and text.count("not within the tolerance") == 1 and CONFIRM_TOL < 0.01
    assert "does not reproduce the fit-set score" in text
    rebased = "\n".join(confirmation_markdown([SimpleNamespace(**(vars(good) | {"rebased": True}))]))
    assert "`a` (the chosen structure's loop run again, rebased where its modulus steps land): 0.0e+00" in rebased


def test_the_loop_settings_refuse_an_unknown_or_bad_switch_by_name():
    from handarm.analysis.fidelity.result import LoopSettings
    from handarm.core.errors import ParameterError

    assert LoopSettings().structures[0] == ("clamped_palm", "free_y")
    with pytest.raises(ParameterError, match="mesh_sise"):
        LoopSettings.of({"mesh_sise": 0.01})
    with pytest.raises(ParameterError, match="structures"):
        LoopSettings(structures=(("palm", "glued"),))
    with pytest.raises(ParameterError, match="rebase"):
        LoopSettings(rebase="yes")
    assert LoopSettings().replace(trunk_bands=True).trunk_bands is True


def test_the_loop_report_is_read_from_the_typed_result_of_loop_json():
    """``loop.json`` reads back into :class:`LoopResult` (every field, the splits typed), writes back the same
    JSON, and its report is the committed ``loop.md``: the report reads the result by attribute, nothing else."""
    import json
    from pathlib import Path

    from handarm.analysis.fidelity.result import LoopResult, SplitResult
    from handarm.core.errors import ParameterError
    from handarm.steps.fidelity_loop_report import loop_markdown

    folder = Path(__file__).resolve().parents[1] / "results" / "fidelity"
    raw = json.loads((folder / "loop.json").read_text())
    result = LoopResult.from_dict(raw)
    assert all(isinstance(x, SplitResult) for x in result.splits) and len(result.splits) == 4
    assert json.dumps(result.as_dict(), sort_keys=True) == json.dumps(raw, sort_keys=True)
    assert loop_markdown(result) == (folder / "loop.md").read_text()
    pooled = result.pooled_leave_one_out
    assert pooled["matched"] <= pooled["n_measured"] == 54 and 0 < pooled["precision"] <= 1
    with pytest.raises(ParameterError, match="lacks"):
        LoopResult.from_dict({k: v for k, v in raw.items() if k != "posture"})
