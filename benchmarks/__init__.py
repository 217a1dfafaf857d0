"""Benchmarks: each writes results/bench/<name>.json (name, baseline_s, handarm_s, speedup, max_rel_error)."""
