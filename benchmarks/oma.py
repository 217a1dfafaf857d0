"""OMA-ARMA stability diagram: one QR for all orders vs a separate least-squares fit per order.

Data: 6 channels of a 3-DOF-like synthetic response (exact discrete simulation), 30 s at 1600 Hz, p = 1..100.
Baseline: what a plain script does, ``np.linalg.lstsq`` per order on the same rows and the companion eigenvalues
order after order. handarm: one QR for all orders (:func:`ar_r_factor`), then the orders' eigenvalues in a thread
pool (:func:`poles_all_orders`). Also recorded: the split of handarm's time (QR, eigenvalues), the speedup with the
eigenvalues computed serially as in the baseline (the one-factorisation gain alone), and the seconds of the
default p = 1..220 diagram on 60 s of data. max_rel_error: largest relative pole difference between the two.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import scipy.signal as ss
from threadpoolctl import threadpool_limits

from handarm.analysis.measurement.arma import ar_r_factor, coefficients, companion_poles, poles_all_orders
from handarm.analysis.measurement.oma import OMASettings, oma_arma
from handarm.core.io import write_json


def _signals(duration: float, fs: float = 1600.0, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = int(duration * fs)
    y = np.zeros((n, 6))
    for f0, z in ((12.0, 0.1), (37.0, 0.06), (98.0, 0.05), (165.0, 0.04), (240.0, 0.03), (440.0, 0.03)):
        b, a = ss.cont2discrete(([(2 * np.pi * f0) ** 2], [1, 2 * z * 2 * np.pi * f0, (2 * np.pi * f0) ** 2]),
                                1 / fs, method="zoh")[:2]
        x = ss.lfilter(b.ravel(), a, rng.standard_normal(n))
        y += np.outer(x / x.std(), rng.standard_normal(6))
    return y + 0.01 * rng.standard_normal(y.shape)


def run(out: str | Path = "results/bench/oma.json", p_max: int = 100) -> dict:
    fs = 1600.0
    y = _signals(30.0, fs)
    y = (y - y.mean(0)) / y.std(0)
    n, d = y.shape
    t0 = time.perf_counter()
    R = ar_r_factor(y, p_max)
    qr_s = time.perf_counter() - t0
    fast = [pl.z for pl in poles_all_orders(R, d, p_max, fs)[0]]
    handarm_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"):
        for p in range(1, p_max + 1):
            companion_poles(coefficients(R, d, p, p_max)[0], fs)
    serial_eig_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    slow = []
    Y = y[p_max:]
    lstsq_s = 0.0
    for p in range(1, p_max + 1):
        t1 = time.perf_counter()
        X = np.stack([y[p_max - i:n - i] for i in range(1, p + 1)], axis=1).reshape(n - p_max, -1)
        theta = np.linalg.lstsq(X, Y, rcond=None)[0]
        lstsq_s += time.perf_counter() - t1
        with threadpool_limits(limits=1, user_api="blas"):  # numpy's eig is fastest on one BLAS thread here
            slow.append(companion_poles(theta.T.reshape(d, p, d).transpose(1, 0, 2), fs).z)
    baseline_s = time.perf_counter() - t0
    err = max(float(np.max(np.abs(np.sort_complex(a) - np.sort_complex(b)) / np.abs(b).max()))
              for a, b in zip(fast, slow))
    t0 = time.perf_counter()
    oma_arma(_signals(60.0, fs, seed=1), fs, OMASettings(fmax=600.0, p_max=220, decimate=1))
    default_s = time.perf_counter() - t0
    result = {"name": "oma", "baseline_s": baseline_s, "handarm_s": handarm_s, "speedup": baseline_s / handarm_s,
              "max_rel_error": err, "p_max": p_max, "channels": d, "seconds_default_p220_60s": default_s,
              "handarm_qr_s": qr_s, "handarm_eigenvalues_s": handarm_s - qr_s, "serial_eigenvalues_s": serial_eig_s,
              "speedup_serial_eigenvalues": baseline_s / (qr_s + serial_eig_s),
              "baseline_least_squares_s": lstsq_s, "least_squares_speedup": lstsq_s / qr_s,
              "baseline": "np.linalg.lstsq per order on the same rows, companion eigenvalues order by order",
              "handarm": "one QR for all orders; companion eigenvalues of the orders in a thread pool"}
    write_json(out, result)
    return result
