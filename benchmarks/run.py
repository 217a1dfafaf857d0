"""Run every benchmark (``make bench``)."""

from __future__ import annotations

from benchmarks import (
    calibration,
    diagnosis,
    harmonic,
    impedance,
    modal,
    oma,
    oma_vs_ssi,
    pipeline,
    pso,
    reduced_arm,
    study,
)

if __name__ == "__main__":
    benches = (modal, harmonic, impedance, reduced_arm, calibration, pso, oma, oma_vs_ssi, diagnosis, study, pipeline)
    for bench in benches:
        r = bench.run()
        print(f"{r['name']}: baseline {r['baseline_s']:.1f} s, handarm {r['handarm_s']:.1f} s, "
              f"speedup {r['speedup']:.1f}x, max rel error {r['max_rel_error']:.2e}")
