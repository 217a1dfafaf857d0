# # Score a model's resonances against the measured ones, honestly
#
# This demo illustrates how to:
#
# - score a list of model resonances against the first paper's measured transmissibility resonances (Table 4:
#   ranges over six subjects, per sensor location and axis), one to one, within 5 % of a range,
# - read the score the way it is meant: recall (measured matched), precision (model resonances matched) and the
#   chance level (what random lists of the same density match),
# - see why a bare "matched of 54" is never reported alone: a dense list matches many by luck.
#
# The measurements are those of Adewusi, Rakheja, Marcotte and Boutin, *Vibration transmissibility
# characteristics of the human hand-arm system under different postures, hand forces and excitation levels*
# (Table 4), copied into the package (``handarm.core.reference``).
#
# ## Problem
#
# Three resonance lists per location and axis: the paper's own FE model (its Table 4 columns, shoulder motion),
# a dense list with one resonance every 10 % from 2 to 500 Hz, and a list with one resonance at the middle of each
# measured range (what a perfect model would give).

import numpy as np

from handarm.analysis.fidelity.tables import paper_table4, table4_ranges, table4_score
from handarm.analysis.scoring import format_p

ranges = table4_ranges()  # "location.axis" -> [(low, high), ...]
dense = list(np.geomspace(2.0, 500.0, int(np.log(250.0) / np.log(1.1)) + 1))
lists = {
    "paper FE, shoulder motion": paper_table4("shoulder_motion"),
    "dense, every 10 %": {g: dense for g in ranges},
    "perfect": {g: [float(np.sqrt(lo * hi)) for lo, hi in r] for g, r in ranges.items()},
}

# ## Score
#
# ``table4_score`` matches each location and axis on its own (a linear assignment: no model resonance counts twice)
# and draws 2000 random lists of the same length per location and axis, log-uniform on 2-500 Hz, seeded, for the
# chance level; ``p_chance`` is the share of random lists that match at least as many.

scores = {name: table4_score(model) for name, model in lists.items()}

# ## Post-process

for name, s in scores.items():
    print(f"{name:28s} {s.matched:2d} of {s.n_measured}, {s.n_model:3d} model resonances, precision "
          f"{s.precision:.2f}, chance {s.chance_mean:.1f} +- {s.chance_std:.1f}, p {format_p(s.p_chance)}")

# ## Sanity check
#
# The perfect list matches every measured resonance, 33 more than chance. The dense list matches every one too, but
# with 6 model resonances per measured one its precision is 0.16 and random lists of its length match almost as
# many: it beats them by about four. The count alone would have called it perfect; the precision and the chance
# level say it explains almost nothing. The paper's FE model matches few, no more than chance (p 0.47).

PAPER, DENSE, PERFECT = (scores[name] for name in lists)
assert PERFECT.matched == PERFECT.n_measured == 54 and PERFECT.p_chance < 0.001
assert PERFECT.matched - PERFECT.chance_mean > 30
assert DENSE.matched == 54 and DENSE.precision < 0.2 and DENSE.matched - DENSE.chance_mean < 5
assert PAPER.p_chance > 0.05
EXCESS = {name: s.matched - s.chance_mean for name, s in scores.items()}
