"""What a diagnosis that stops short asks for next: a lumped model's undamped modes against closed forms, the
measured resonances left without a partner set against them, and the chance level of such coincidences."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from handarm.analysis.diagnosis.next_step import chance_near, next_step, next_step_text
from handarm.core.errors import ParameterError
from handarm.fem.lumped import HANDLE, Connection, Dof, Topology, normal_modes


def _chain() -> Topology:
    """Handle - k1 - m1 - k2 - m2."""
    dofs = (Dof("x1", "translation", "m1"), Dof("x2", "translation", "m2"))
    cons = (Connection("a", "k1", "c1", {HANDLE: 1.0}, {"x1": 1.0}), Connection("b", "k2", "c2", {"x1": 1.0},
                                                                              {"x2": 1.0}))
    return Topology(dofs, cons)


def test_normal_modes_of_a_two_mass_chain_match_the_closed_form():
    v = {"m1": 0.05, "m2": 2.0, "k1": 1e5, "k2": 4e3, "c1": 10.0, "c2": 5.0}
    f, energy = normal_modes(_chain(), v)
    # det([k1 + k2 - w2 m1, -k2], [-k2, k2 - w2 m2]) = 0
    a, b, c = v["m1"] * v["m2"], -((v["k1"] + v["k2"]) * v["m2"] + v["k2"] * v["m1"]), v["k1"] * v["k2"]
    w2 = np.sort(np.roots([a, b, c]).real)
    np.testing.assert_allclose(f, np.sqrt(w2) / (2 * np.pi), rtol=1e-12)
    np.testing.assert_allclose(energy.sum(axis=1), 1.0, rtol=1e-12)
    assert energy[0, 1] > 0.9 and energy[1, 0] > 0.9  # the heavy mass moves in the slow mode, the light in the fast
    with pytest.raises(ParameterError, match="values"):
        normal_modes(_chain(), {**v, "k1": np.array([1e5, 2e5])})


def test_the_second_papers_bare_hand_has_a_palm_mode_on_its_wrist_and_skin_springs():
    from handarm.fem.glove_arm import MASSES, hand_arm_modes, paper_parameters

    modes = hand_arm_modes()
    assert [m["frequency_hz"] for m in modes] == sorted(m["frequency_hz"] for m in modes)
    palm = [m for m in modes if m["label"] == "palm"]
    assert len(palm) == 1 and palm[0]["share"] > 0.8
    # one DOF: the palm on the palm skin (k8; the skin follows the bare handle), the wrist (k10) and the finger
    # joints (k3, k4; the fingers held by their skin on the handle)
    p = paper_parameters()
    one_dof = np.sqrt((p["k8"] + p["k10"] + p["k3"] + p["k4"]) / MASSES["m_p"]) / (2 * np.pi)
    assert palm[0]["frequency_hz"] == pytest.approx(one_dof, rel=0.05)
    assert {m["label"] for m in modes if m["frequency_hz"] < 500} >= {"forearm", "palm", "index finger"}


REF = [{"frequency_hz": 50.0, "label": "forearm"}, {"frequency_hz": 200.0, "label": "palm"}]


def test_next_step_groups_values_by_the_mode_they_fall_on():
    ns = next_step([48.0, 52.0, 120.0, (185.0, 190.0), (300.0, 310.0)], REF, tol=0.10)
    assert [(m["label"], m["values"]) for m in ns["by_mode"]] == [("forearm", [48.0, 52.0]),
                                                                  ("palm", [(185.0, 190.0)])]
    assert ns["without_counterpart"] == [120.0, (300.0, 310.0)] and ns["n_near"] == 3
    assert 0 < ns["chance_mean"] < 5 and 0 < ns["p_chance"] < 1
    for bad, name in (({"tol": 1.5}, "tol"), ({"unexplained": [(20.0, 10.0)]}, "unexplained")):
        kw = {"unexplained": [48.0], "reference": REF} | bad
        with pytest.raises(ParameterError, match=name):
            next_step(**kw)


def test_the_chance_of_a_coincidence_matches_random_draws():
    rng = np.random.default_rng(5)
    modes = [14.4, 46.9, 104.7, 279.6]
    for value in (100.0, (91.4, 105.0)):
        lo, hi = (value, value) if isinstance(value, float) else value
        w = np.log(hi / lo)
        start = np.exp(rng.uniform(np.log(2.0), np.log(500.0) - w, 200_000))
        caught = np.zeros(start.size, bool)
        for m in modes:
            caught |= (start * 0.9 <= m) & (m <= start * np.exp(w) * 1.1)
        assert chance_near(value, modes, 0.10) == pytest.approx(caught.mean(), abs=0.005)
    # exact tail of the count against draws of independent values
    vals = [7.4, 52.4, 100.1, 215.0]
    ns = next_step(vals, [{"frequency_hz": m, "label": "x"} for m in modes])
    q = np.array([chance_near(v, modes, 0.10) for v in vals])
    counts = (rng.random((100_000, q.size)) < q).sum(axis=1)
    assert ns["chance_mean"] == pytest.approx(q.sum())
    assert ns["p_chance"] == pytest.approx(np.mean(counts >= ns["n_near"]), abs=0.01)


def test_a_coincidence_no_better_than_chance_is_no_pointer():
    dense = [{"frequency_hz": f, "label": f"m{i}"} for i, f in enumerate(np.geomspace(2, 500, 30))]
    weak = next_step([10.0, 33.0, 150.0], dense)
    text = next_step_text(weak, "R")
    assert weak["p_chance"] > 0.05 and "no pointer" in text and "the next step is structure neither" in text
    strong = next_step([49.0, 50.0, 51.0, 199.0, 202.0, 205.0], REF)
    assert strong["p_chance"] < 0.05 and next_step_text(strong, "R").startswith("add the structure behind R's")
    assert "no mode of R" in next_step_text(next_step([10.0], REF), "R")


def test_the_loop_report_says_what_the_evidence_asks_for_next():
    from handarm.analysis.fidelity.hypotheses import best_scan, next_steps
    from handarm.steps.fidelity_loop_report import next_step_markdown

    pooled = {"unexplained": {"wrist.z": ["93.8-127.3", "2.3-3.1"], "elbow.y": []}}
    ns = next_steps(pooled, {"unexplained": [100.1, 437.5]})
    assert ns["table4_leave_one_out"]["by_mode"][0]["label"] == "palm"
    assert ns["table5_in_sample"]["n_near"] == 1
    text = "\n".join(next_step_markdown(ns))
    assert "## What the evidence asks for next" in text and "palm" in text and "p " in text
    assert "(`tissue@<location>`)" not in text
    # how near the evidence came to the tissue under the straps: the best gain of any scan of any split
    runs = [("a", [{"scans": {"tissue@wrist": -0.5, "trunk": 3.0}}, {"scans": {"tissue@elbow": 1.25}}]),
            ("b", [{"scans": {"tissue@wrist": 0.5}}])]
    best = best_scan(runs, "tissue@")
    assert (best["best_gain"], best["candidate"], best["split"]) == (1.25, "tissue@elbow", "a")
    assert best_scan(runs, "absent@")["best_gain"] is None
    text = "\n".join(next_step_markdown(ns | {"tissue": best}))
    assert "the in-sample fit on Table 5 included, against the 2 a step needs: the soft tissue under each strap" \
        in text and "(`tissue@<location>`): +1.25 (`tissue@elbow`, a)" in text
    assert "It is not what the measurements ask for." in text
    wob = {"prefix": "wobble@", "best_gain": 0.5, "candidate": "wobble@forearm", "split": "b"}
    text = "\n".join(next_step_markdown(ns | {"tissue": best, "wobble": wob}))
    assert "+0.50 (`wobble@forearm`, b)" in text


def test_a_partly_explained_table5_diagnosis_names_its_next_step():
    from types import SimpleNamespace

    from handarm.analysis.diagnosis.next_step import frequency_next_step

    d = SimpleNamespace(unpartnered=[2.6, 100.1], verdict="partly explained: x", steps=[
        {"candidate": "shoulder_mobility", "delta_bic": 210.0, "accepted": True},
        {"candidate": "joint_stiffness@shoulder_joint", "delta_bic": 8.2, "accepted": False}])
    ns = frequency_next_step(d)
    assert ns["text"].startswith("2 targets have no model partner within 10 % (2.6, 100.1 Hz)")
    assert "`joint_stiffness@shoulder_joint`, lowers BIC by 8.2 only" in ns["text"]
    assert ns["by_mode"][0]["label"] == "palm" and ns["without_counterpart"] == [2.6]
    assert frequency_next_step(SimpleNamespace(unpartnered=[], verdict="explained: y", steps=[])) is None


def test_a_pooled_pointer_sets_each_group_against_its_own_modes():
    from handarm.analysis.diagnosis.next_step import next_step, next_step_by_group

    ref = {"wrist": [{"frequency_hz": 100.0, "label": "a"}], "elbow": [{"frequency_hz": 30.0, "label": "b"}]}
    un = {"wrist": [101.0, (28.0, 31.0)], "elbow": [(28.0, 31.0)], "shoulder": [50.0]}
    ns = next_step_by_group(un, ref)
    # the elbow's range falls on the elbow's mode, not the wrist's; the shoulder has no modes to catch its value
    assert ns["n_near"] == 2 and [m["label"] for m in ns["by_mode"]] == ["b", "a"]
    assert ns["without_counterpart"] == [(28.0, 31.0), 50.0]
    parts = [next_step(un["wrist"], ref["wrist"]), next_step(un["elbow"], ref["elbow"])]
    assert np.isclose(ns["chance_mean"], sum(p["chance_mean"] for p in parts))
    assert 0 < ns["p_chance"] < 1
    # one group: the pooled result is next_step's
    one = next_step_by_group({"wrist": un["wrist"]}, ref)
    assert one["p_chance"] == pytest.approx(parts[0]["p_chance"]) and one["n_near"] == parts[0]["n_near"]


def test_the_loop_report_tests_out_of_plane_motion_as_a_pointer_and_an_upper_bound():
    from handarm.analysis.diagnosis.next_step import next_step, next_step_by_group
    from handarm.analysis.scoring import score
    from handarm.steps.fidelity_hypotheses_report import out_of_plane_markdown, out_of_plane_verdict

    ranges = {"wrist.z": [(10.0, 11.0), (40.0, 44.0)]}
    before, after = score({"wrist.z": [10.5]}, ranges).as_dict(), score({"wrist.z": [10.5, 42.0]}, ranges).as_dict()
    t5 = score([10.5], [10.6, 42.0]).as_dict()
    res = {"wrist": [{"frequency_hz": 42.0, "damping_ratio": 0.1, "label": "out-of-plane forearm torsion (wrist)"}]}
    s = SimpleNamespace(pooled_leave_one_out=before, splits=[SimpleNamespace(fit="table5_oma", table5_measured=t5)],
                        out_of_plane={"resonances": res, "seconds": 1.0,
                                      "table4_leave_one_out": next_step_by_group({"wrist": [(40.0, 44.0)]}, res),
                                      "table5_in_sample": next_step([42.0], res["wrist"]),
                                      "upper_bound": [{"axes": ["z"], "table4_leave_one_out": after,
                                                       "oma_table5": t5}]})
    text = "\n".join(out_of_plane_markdown(s))
    assert "## Out-of-plane motion" in text and "wrist 42.0" in text
    assert "1 of 1 lie within 10 % of an out-of-plane resonance at their location" in text
    assert "| the z_h channels | 2 of 2 | 2 |" in text
    verdict = out_of_plane_verdict(s)
    assert "add 1 model resonances and 1 matches of Table 4" in verdict and "next candidate" in verdict
    # the same resonance where nothing was left to explain: no gain, so no more than chance
    s.out_of_plane["upper_bound"][0]["table4_leave_one_out"] = score({"wrist.z": [10.5, 80.0]}, ranges).as_dict()
    assert "no more than chance" in out_of_plane_verdict(s)
