"""The literate demos (``tests/demos/demo_*.py``, in the style of the dolfinx demos) run as part of the suite, as
scikit-fem's ``tests/test_examples.py`` runs its examples: each executes top to bottom and its numbers are pinned."""

from __future__ import annotations

import runpy
from pathlib import Path

DEMOS = Path(__file__).parent / "demos"


def test_demo_modes_of_a_subject():
    ns = runpy.run_path(str(DEMOS / "demo_modes_of_a_subject.py"), run_name="__main__")
    # the rigid rotation about the shoulder (paper, Table 3: 8.2 Hz fixed, 5.3 Hz with shoulder motion) and the
    # z_h sway of the paper's 13.4 Hz mode, for a subject with a longer arm than the mean
    assert 3.0 < ns["FIRST_MODE_HZ"]["shoulder_motion"] < ns["FIRST_MODE_HZ"]["fixed_shoulder"] < 15.0
    assert 8.0 <= ns["SWAY_MODE_HZ"] <= 18.0


def test_demo_diagnose_a_measured_set():
    ns = runpy.run_path(str(DEMOS / "demo_diagnose_a_measured_set.py"), run_name="__main__")
    assert ns["CLAIMED"] == ["point_mass@wrist"]
    assert abs(ns["MASS_KG"] - 0.04) < 0.008


def test_demo_score_resonances_honestly():
    ns = runpy.run_path(str(DEMOS / "demo_score_resonances_honestly.py"), run_name="__main__")
    # the paper's FE columns: 8 of 54 at precision 0.53, no better than chance (the fidelity report's row)
    assert (ns["PAPER"].matched, ns["PAPER"].n_model) == (8, 15)
    # a dense list and a perfect one both match all 54; only the chance level tells them apart
    assert ns["EXCESS"]["dense, every 10 %"] < 5 < 30 < ns["EXCESS"]["perfect"]


def test_demo_out_of_plane_motion():
    ns = runpy.run_path(str(DEMOS / "demo_out_of_plane_motion.py"), run_name="__main__")
    # the slab moved along x_h is the in-plane arm's mass; the wrist sees the first out-of-plane mode as a peak
    assert abs(ns["MASS_KG"] / ns["TABLE_MASS_KG"] - 1) < 1e-9
    assert 5.0 < ns["FIRST_FIXED_HZ"] < 60.0 and len(ns["PEAKS"]["wrist"]) >= 2
