"""The one honest score: constructed lists (a perfect list, a random list near chance, a dense list that gains
recall and loses precision), ranges, groups, and the paper's FE columns."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from handarm.analysis.scoring import format_p, match_count, score
from handarm.core.errors import ParameterError

MEASURED = [3.0, 7.4, 12.0, 22.0, 40.0, 75.0, 130.0, 210.0, 320.0]


def test_a_perfect_list_scores_everything_far_above_chance():
    s = score(MEASURED, MEASURED)
    assert s.matched == 9 and s.recall == 1.0 and s.precision == 1.0 and s.unmatched_model == 0
    assert s.chance_mean < 3 and s.p_chance < 0.001 and format_p(s.p_chance) == "< 0.001"


def test_a_random_list_scores_near_chance():
    rng = np.random.default_rng(5)
    ps = [score(np.exp(rng.uniform(np.log(2), np.log(500), 9)), MEASURED, seed=k).p_chance for k in range(20)]
    assert 0.2 < np.median(ps) < 0.8  # a random list is typical of chance, not better


def test_a_dense_list_gains_recall_and_loses_precision_and_chance_sees_it():
    dense = np.exp(np.random.default_rng(2).uniform(np.log(2), np.log(500), 60))  # a dense, unrelated spectrum
    s = score(dense, MEASURED)
    sparse = score(dense[:9], MEASURED)
    assert s.recall > 0.4 and s.precision < 0.15 and s.p_chance > 0.05  # many matches, all of them luck
    # what density buys on average: recall up (0.16 -> 0.66 expected), precision down (0.16 -> 0.10)
    assert s.chance_mean / 9 > 3 * sparse.chance_mean / 9
    assert s.chance_mean / 60 < 0.75 * sparse.chance_mean / 9
    # an evenly spaced grid (about two slacks apart) covers every measured value: better than random, but
    # precision 0.15 says what it is
    grid = score(np.geomspace(2, 500, 60), MEASURED)
    assert grid.recall == 1.0 and grid.precision == 0.15


def test_ranges_slack_and_one_to_one():
    assert match_count([10.0, 10.2], [(9.0, 11.0)]) == 1  # one to one
    assert match_count([11.5], [(9.0, 11.0)]) == 1  # 11.5 <= 1.05 * 11
    assert match_count([11.6], [(9.0, 11.0)]) == 0
    assert match_count([100.0], [95.0]) == 0 and match_count([100.0], [96.0]) == 1  # 5 % of the measured value
    # the assignment maximises the count: 10 could take either range, 12 only the second
    assert match_count([10.0, 12.0], [(9.5, 12.5), (9.0, 10.5)]) == 2


def test_groups_are_matched_separately_and_add_up():
    s = score({"wrist.z": [12.0], "elbow.z": [40.0]}, {"wrist.z": [(11.0, 13.0)], "elbow.z": [12.0, 41.0]})
    assert s.matched == 2 and s.n_measured == 3 and s.n_model == 2
    assert s.groups["wrist.z"]["matched"] == 1
    assert score({"wrist.z": [40.0]}, {"wrist.z": [12.0], "elbow.z": [40.0]}).matched == 0  # wrong group
    with pytest.raises(ParameterError, match="model"):
        score({"knee.z": [1.0]}, {"wrist.z": [12.0]})
    with pytest.raises(ParameterError, match="slack"):
        score([1.0], [1.0], slack=2.0)


def test_the_papers_columns_by_the_same_function():
    """Table 5: the paper's printed FE values match 7 (shoulder motion) and 4 (fixed) of 21, as with the one-to-one
    5 % rule; Table 4 per location and axis: 8 (shoulder motion) and 4 (fixed) of 54 in range."""
    from handarm.analysis.fidelity.tables import paper_table4, table4_score, table5_score
    from handarm.core.reference import table5_column

    assert table5_score(table5_column("paper_fe_shoulder_motion_hz")).matched == 7
    assert table5_score(table5_column("paper_fe_fixed_shoulder_hz")).matched == 4
    motion, fixed = table4_score(paper_table4("shoulder_motion")), table4_score(paper_table4("fixed_shoulder"))
    assert (motion.n_measured, motion.n_model, fixed.n_model) == (54, 15, 11)
    assert (motion.matched, fixed.matched) == (8, 4)
    assert motion.p_chance > 0.2  # not better than a random list of the same density


def test_table5_measured_values_are_table4_means_and_score_by_their_location():
    """Each of Table 5's 21 measured values is the mean of exactly one Table 4 row (11 wrist, 4 elbow, 6 shoulder),
    so Table 5 is scored out of sample per location: a value at the wrist counts only against wrist resonances,
    both axes merged within 1 %, and a list at the wrong location matches nothing."""
    from handarm.analysis.fidelity.pooling import table5_by_location
    from handarm.core.reference import table4_measured, table5_column, table5_sources

    src = table5_sources()
    assert len(src) == 21 and all(r in table4_measured() for r in src)
    np.testing.assert_allclose([r.mean_hz for r in src], table5_column("measured_transmissibility_hz"))
    assert [sum(r.location == loc for r in src) for loc in ("wrist", "elbow", "shoulder")] == [11, 4, 6]
    wrist = [r.mean_hz for r in src if r.location == "wrist"]
    rows = {"wrist.z": wrist[:5], "wrist.y": [f * 1.005 for f in wrist[:5]] + wrist[5:]}  # 1 % apart: one each
    s = table5_by_location(rows, ("wrist", "elbow", "shoulder"))
    assert (s.matched, s.n_measured, s.n_model) == (11, 21, 11)
    moved = table5_by_location({"elbow.z": wrist}, ("wrist", "elbow", "shoulder"))
    assert moved.n_measured == 21 and moved.matched <= 1  # the elbow's own four values, by chance at most one
    assert table5_by_location(rows, ("wrist",)).n_measured == 11


def test_the_measurement_scored_as_a_model_is_the_ceiling_and_caps_table5_precision():
    """Table 4's own means, scored as a model's resonances, match every range at precision 1; on Table 5 they match
    all 21 values at a precision below 0.5, because Table 5 lists 21 of the 51 distinct measured resonances. A model
    that resonates wherever the measurement does cannot reach precision 0.5 on Table 5."""
    from handarm.analysis.fidelity.tables import measured_as_model, scores, table4_score, table5_score
    from handarm.analysis.resonances import merge_close
    from handarm.steps.fidelity import MEASUREMENT, markdown

    model = measured_as_model()
    t4 = table4_score(model, n_random=200)
    assert (t4.matched, t4.n_measured, t4.n_model, t4.p_chance < 0.01) == (54, 54, 54, True)
    flat = [f for v in model.values() for f in v]
    t5 = table5_score(flat, n_random=200)
    assert (t5.matched, t5.n_measured) == (21, 21) and t5.n_model == len(merge_close(flat)) == 51
    assert t5.precision == pytest.approx(21 / 51) and t5.precision < 0.5
    d = scores(model, "nothing")
    text = markdown({"parameters": "x", "slack": 0.05, "band_hz": [2, 500], "n_random": 2000,
                     "variants": {MEASUREMENT: {k: (v.as_dict() if hasattr(v, "as_dict") else v)
                                                for k, v in d.items()}}})
    assert "precision 0.41 only" in text and "21 of the 51 distinct" in text
    from handarm.analysis.fidelity.pooling import table5_ceiling

    c = table5_ceiling()  # as loop.md scores Table 5: merged, and each value against its own location
    assert c["pooled"]["matched"] == c["by_location"]["matched"] == 21
    assert c["pooled"]["precision"] < 0.5 and c["by_location"]["precision"] < 0.5


def test_scores_without_the_excitations_edge_leave_out_the_ranges_below_it():
    """The experiment excited 2.5-2500 Hz: the five Table 4 ranges starting at 2.3 Hz (and Table 5's 2.6 Hz, the
    wrist's z_h mean) are left out, and a model resonance below 2.5 Hz no longer counts."""
    from handarm.analysis.fidelity.pooling import in_excitation
    from handarm.analysis.fidelity.tables import (
        EXCITATION_HZ,
        table4_in_excitation,
        table4_ranges,
        table5_in_excitation,
    )

    kept = table4_in_excitation()
    assert sum(map(len, kept.values())) == 49 and all(lo >= EXCITATION_HZ[0] for v in kept.values() for lo, _ in v)
    assert len(table5_in_excitation()) == 20 and 2.6 not in table5_in_excitation()
    rows = {g: [np.sqrt(lo * hi) for lo, hi in v] for g, v in table4_ranges().items()}  # every range's centre
    rows["wrist.z"][0] = 2.4  # inside 2.3-3.1, below the excitation
    splits = [SimpleNamespace(split=f"loo_{loc}", score_on=f"table4:{loc}", fit="table4:x", held_out_rows=rows)
              for loc in ("wrist", "elbow", "shoulder")]
    splits.append(SimpleNamespace(split="oma", score_on="table4", fit="table5_oma", held_out_rows={"wrist.z": [2.4]}))
    e = in_excitation(splits)
    t4 = e["table4_leave_one_out"]
    assert (t4["matched"], t4["n_measured"], t4["n_model"]) == (49, 49, 53)  # the 2.4 Hz resonance is not counted
    assert e["table5_oma_fit"]["matched"] == 0 and e["table5_oma_fit"]["n_model"] == 0


def test_the_resonance_map_marks_each_model_resonance_the_score_pairs(tmp_path):
    """The figure's filled markers are the one-to-one score's pairs: of two resonances in one range only one is
    filled, one outside every range is hollow; the figure is written for every group."""
    from handarm.analysis.plots import matched_mask, resonance_map_figure

    f = np.array([10.0, 10.2, 30.0])
    assert matched_mask(f, [(9.0, 11.0)]).tolist().count(True) == 1 and not matched_mask(f, [(9.0, 11.0)])[2]
    assert matched_mask(f, [(9.0, 11.0), (29.0, 31.0), (10.1, 10.3)]).all()
    path = resonance_map_figure({"wrist.z": [(9.0, 11.0)], "elbow.y": [(50.0, 60.0)]},
                                {"a": {"wrist.z": f.tolist()}, "b": {"elbow.y": [55.0]}}, tmp_path / "map.png")
    assert path.stat().st_size > 10_000


def test_the_shift_null_keeps_the_models_pattern_and_only_moves_it():
    """The shifted chance level: the measured list itself is far above its own shifts; a list moved off the
    measured one by 30 % matches little and its shifts match as much; a regular list (constant log spacing)
    against a regular measurement of the same spacing is far above random lists, but not above its own shifts,
    which match again wherever they move it by whole steps."""
    from handarm.analysis.scoring import score, shift_chance

    rng = np.random.default_rng(3)
    measured = np.sort(np.exp(rng.uniform(np.log(3), np.log(400), 12)))
    own = shift_chance(measured, measured, n_random=500)
    assert own["matched"] == 12 and own["shift_mean"] < 6 and own["p_shift"] < 0.01
    off = shift_chance(measured * 1.3, measured, n_random=500)
    assert off["matched"] <= 3 and off["p_shift"] > 0.2
    grid = 2.0 * 250.0 ** (np.arange(12) / 12)  # 12 equal log steps filling the 2-500 Hz band
    near = grid * 1.03  # the same pattern, 3 % off: all matched, far above random lists...
    assert score(near, grid, n_random=500).p_chance < 0.01
    s = shift_chance(near, grid, n_random=500)  # ...but shifts by a whole step match again: the spacing did it
    assert s["matched"] == 12 and s["p_shift"] > 0.05


def test_the_posture_is_chosen_on_two_locations_and_scored_on_the_third():
    """Each location's angle is the one the other two locations' Table 4 ranges favour (the first, the paper's
    180 deg, on ties), and only that angle's resonances at the held-out location are pooled."""
    from handarm.analysis.fidelity.posture import leave_one_location_out
    from handarm.analysis.fidelity.tables import table4_ranges

    ranges = table4_ranges()
    centre = {g: [float(np.sqrt(lo * hi)) for lo, hi in v] for g, v in ranges.items()}
    wrong = {g: [3.3 * f for f in v] for g, v in centre.items()}  # 3.3x off: next to nothing in a range
    wrist_only = {g: (centre[g] if g.startswith("wrist") else wrong[g]) for g in ranges}
    scans = {"wrist": {180.0: wrong, 160.0: wrong}, "elbow": {180.0: wrist_only, 160.0: centre},
             "shoulder": {180.0: centre, 160.0: wrist_only}}
    out = leave_one_location_out(scans)
    assert out["chosen"]["wrist"]["angle_deg"] == 180.0  # a tie: the straight arm
    assert out["chosen"]["elbow"]["angle_deg"] == 160.0  # wrist and shoulder favour 160 deg
    assert out["chosen"]["shoulder"]["angle_deg"] == 180.0
    assert out["rows"]["elbow.z"] == centre["elbow.z"] and out["rows"]["wrist.y"] == wrong["wrist.y"]
    assert set(out["rows"]) == set(ranges)


def test_the_loops_glance_table_names_each_familys_best_scan_and_its_accepted_steps():
    """One row per candidate family: its best gain over every scan of every split, and where it was accepted."""
    from handarm.steps.fidelity_loop_report import glance_markdown

    def step(cand, value, gain, accepted, scans):
        return {"candidate": cand, "value": value, "gain": gain, "accepted": accepted, "scans": scans}

    splits = [{"split": "a", "steps": [step("joint_band@wrist", 2.4, 2.7, True,
                                            {"joint_band@wrist": 2.7, "tissue@elbow": -0.4, "tissue@wrist": 0.3}),
                                       step("trunk", 1.0, 0.5, False, {"trunk": 0.5})]},
              {"split": "b", "steps": [step("trunk", 1.0, 1.2, False, {"trunk": 1.2, "joint_band@elbow": 0.1})]}]
    near = {"n_near": 3, "chance_each": [0.1] * 10, "chance_mean": 1.0, "p_chance": 0.02}
    splits = [SimpleNamespace(split=x["split"], steps=x["steps"]) for x in splits]
    text = "\n".join(glance_markdown(SimpleNamespace(splits=splits, evidence=2.0, next_step={
        "table4_leave_one_out": near}, pooled_leave_one_out={}, out_of_plane=None, posture=None, in_excitation=None)))
    assert "| `joint_band` (library) | best gain in any scan: +2.70 (`joint_band@wrist`, a) | accepted: " \
           "joint_band@wrist 2.4 (a) |" in text
    assert "+1.20 (`trunk`, b) | accepted: never" in text and "+0.30 (`tissue@wrist`, a)" in text
    assert "3 of 10, random 1.0, p 0.020" in text
