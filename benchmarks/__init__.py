"""Benchmarks: each writes results/bench/<name>.json (name, baseline_s, handarm_s, speedup, max_rel_error).

They time the solvers themselves, so the store of solved modes (:mod:`handarm.fem.solutions`) is off while they
run, except in :mod:`benchmarks.pipeline`, which measures it.
"""

from handarm.fem import solutions

solutions.enable(False)
