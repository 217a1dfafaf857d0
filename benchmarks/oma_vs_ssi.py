"""OMA-ARMA against pyOMA-2's covariance-driven SSI on the same record, the same band and the same order rule.

Data: a 6-storey shear frame (:func:`handarm.lab.ambient.chain`; modes 0.6-5.2 Hz, damping 1-3 %), six channels of
floor acceleration, 30 min at 100 Hz, 2 % sensor noise (:func:`handarm.lab.ambient.ambient_record`). Both runs are
the whole :func:`~handarm.analysis.measurement.oma.identify` call with ``fmax = 6 Hz`` (decimation by 4 to 25 Hz,
the default order rule, the shared stabilisation rule): ``baseline_s`` is SSI-cov (pyOMA-2), ``handarm_s``
OMA-ARMA. ``max_rel_error``: the largest relative frequency difference of the modes both find (paired within
2 %). Also recorded: both estimators' largest errors against the true frequencies and damping ratios, and
``pyoma2_direct_s``: pyOMA-2's own recipe on the same record (its ``decimate_data`` by the same factor, then
``SSI(method="cov", br=50, ordmax=50)`` as in its examples, on one BLAS thread), the speed handarm's SSI-cov is held
to; handarm runs the state orders up to d p_max instead (module docstring of
:mod:`handarm.analysis.measurement.ssi`). ``ssi_cov_pyoma2_call_s``: the pyOMA-2 call inside handarm's SSI-cov run
alone; the rest of that run is the shared order rule (the AR regression's BIC) and the stabilisation. pyOMA-2 is
imported before any clock starts.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np

from handarm.analysis.measurement.oma import OMASettings, identify
from handarm.core.io import write_json
from handarm.lab.ambient import ambient_record, chain


def _errors(modes: list[dict], f_true: np.ndarray, z_true: np.ndarray) -> tuple[float, float, int]:
    f = np.array([m["frequency_hz"] for m in modes])
    found, ef, ez = 0, 0.0, 0.0
    for f0, z0 in zip(f_true, z_true):
        j = int(np.argmin(np.abs(f - f0))) if f.size else -1
        if j >= 0 and abs(f[j] / f0 - 1) < 0.02:
            found += 1
            ef, ez = max(ef, abs(f[j] / f0 - 1)), max(ez, abs(modes[j]["damping_ratio"] / z0 - 1))
    return ef, ez, found


def _pyoma2_direct(y: np.ndarray, fs: float, q: int) -> float:
    """Seconds of pyOMA-2's own SSI-cov recipe on ``y`` decimated by ``q``."""
    from pyoma2.algorithms import SSI, SSIRunParams
    from pyoma2.setup import SingleSetup
    from threadpoolctl import threadpool_limits

    logging.getLogger("pyoma2").setLevel(logging.WARNING)
    t0 = time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"):
        setup = SingleSetup(y.copy(), fs=fs)
        setup.decimate_data(q=q)
        setup.add_algorithms(SSI(name="ssicov", run_params=SSIRunParams(br=50, method="cov", ordmax=50)))
        setup.run_by_name("ssicov")
    return time.perf_counter() - t0


def run(out: str | Path = "results/bench/oma_vs_ssi.json") -> dict:
    M, K = chain([1.0e5] * 6, [2.0e7] * 6)
    rec = ambient_record(M, K, [0.01, 0.015, 0.02, 0.02, 0.025, 0.03], fs=100.0, duration_s=1800.0,
                         quantity="acceleration", noise=0.02, seed=3)
    settings = OMASettings(fmax=6.0)
    import pyoma2.algorithms  # noqa: F401  (imported before the clock starts: ~1 s that neither run should carry)
    import pyoma2.setup  # noqa: F401

    from handarm.analysis.measurement import ssi as ssi_module

    t0 = time.perf_counter()
    arma = identify(rec.y, rec.fs_hz, settings.replace(method="arma"))
    handarm_s = time.perf_counter() - t0
    call = {"s": 0.0}
    poles = ssi_module.ssi_cov_poles

    def timed_poles(*a, **k):  # the pyOMA-2 call inside handarm's SSI-cov, timed apart from the order rule
        t = time.perf_counter()
        try:
            return poles(*a, **k)
        finally:
            call["s"] += time.perf_counter() - t

    ssi_module.ssi_cov_poles = timed_poles
    try:
        t0 = time.perf_counter()
        ssi = identify(rec.y, rec.fs_hz, settings.replace(method="ssi-cov"))
        baseline_s = time.perf_counter() - t0
    finally:
        ssi_module.ssi_cov_poles = poles
    direct_s = _pyoma2_direct(rec.y, rec.fs_hz, int(ssi.settings["decimate"]))
    fa = np.array([m["frequency_hz"] for m in arma.modes])
    fs_ = np.array([m["frequency_hz"] for m in ssi.modes])
    diffs = [abs(f / fs_[np.argmin(np.abs(fs_ - f))] - 1) for f in fa if fs_.size]
    common = [d for d in diffs if d < 0.02]
    ea, za, na = _errors(arma.modes, rec.frequency_hz, rec.damping_ratio)
    es, zs, ns = _errors(ssi.modes, rec.frequency_hz, rec.damping_ratio)
    result = {"name": "oma_vs_ssi", "baseline_s": baseline_s, "handarm_s": handarm_s,
              "speedup": baseline_s / handarm_s, "max_rel_error": float(max(common)) if common else float("nan"),
              "modes_in_common": len(common), "true_modes": int(rec.frequency_hz.size),
              "pyoma2_direct_s": direct_s, "ssi_cov_over_pyoma2_direct": baseline_s / direct_s,
              "ssi_cov_pyoma2_call_s": call["s"], "ssi_cov_call_over_pyoma2_direct": call["s"] / direct_s,
              "arma": {"modes": len(arma.modes), "true_found": na, "max_frequency_error": ea,
                       "max_damping_error": za, "p_max": arma.settings["p_max"]},
              "ssi_cov": {"modes": len(ssi.modes), "true_found": ns, "max_frequency_error": es,
                          "max_damping_error": zs, "p_max": ssi.settings["p_max"]},
              "record": "6-storey shear frame, 6 acceleration channels, 30 min at 100 Hz, 2 % noise, fmax 6 Hz",
              "baseline": "pyOMA-2 SSI-cov (br = p_max + 1, state orders 6..6 p_max) + handarm's stabilisation",
              "handarm": "OMA-ARMA (one QR for all orders) + the same stabilisation"}
    write_json(out, result)
    return result
