"""Covariance-driven stochastic subspace identification (SSI-cov) by pyOMA-2, the cross-check of OMA-ARMA.

SSI-cov (Peeters & De Roeck, MSSP 13, 1999) builds the block Hankel matrix of the output covariances for lags
1..2 br, factorises it by SVD and reads the state matrix of each model order n from the shifted observability
matrix; its eigenvalues are the discrete poles. It shares nothing with the AR regression of
:mod:`~handarm.analysis.measurement.arma` but the data, so where both find a mode the two estimates are
independent. The algorithm is pyOMA-2's (``pyoma2.algorithms.SSI`` with ``method="cov"``; Pasca et al.,
SoftwareX 2024), not rewritten here.

The model orders are aligned with ARMA's: a diagram order p is the state order ``n = d p`` (d channels), the
companion dimension of an AR model of order p, with ``br = p_max + 1`` block rows (pyOMA-2 needs
``n <= d (br - 1)``). pyOMA-2's own hard criteria are switched off (its damping limit is set to ``zeta_max``)
so that the stabilisation rule of :mod:`~handarm.analysis.measurement.stability` is the one applied to both
estimators.
"""

from __future__ import annotations

import logging
from contextlib import contextmanager

import numpy as np

from handarm.analysis.measurement.stability import Poles

#: The labels of pyOMA-2's two loops over the state orders, in the order it runs them.
PHASES = ("SSI-cov (pyOMA-2): state matrix per order", "SSI-cov (pyOMA-2): modal parameters per order")


@contextmanager
def _labelled_phases(progress: bool):
    """pyOMA-2's progress bars with labels (its own are unlabelled), or none: its ``trange`` replaced while it
    runs (``pyoma2.functions.ssi.trange``, the loops named in :data:`PHASES`)."""
    import pyoma2.functions.ssi as ssi
    from tqdm import trange

    labels = iter(PHASES)
    original = ssi.trange
    ssi.trange = lambda *a, **k: trange(*a, desc=next(labels, "SSI-cov (pyOMA-2)"), disable=not progress,
                                        leave=False, **k)
    try:
        yield
    finally:
        ssi.trange = original


def ssi_cov_poles(y: np.ndarray, fs: float, p_max: int, zeta_max: float, *, progress: bool = False):
    """Poles of diagram orders 1..p_max (state orders d..d p_max) and the mode shape of pole j at order index k;
    ``progress``: labelled bars for pyOMA-2's loops over the orders."""
    from pyoma2.algorithms import SSI, SSIRunParams
    from pyoma2.setup import SingleSetup
    from threadpoolctl import threadpool_limits

    d = y.shape[1]
    params = SSIRunParams(br=p_max + 1, method="cov", ordmin=0, ordmax=d * p_max, step=d, calc_unc=False,
                          hc={"xi_max": zeta_max, "mpc_lim": None, "mpd_lim": None, "CoV_max": None})
    algorithm = SSI(name="ssi_cov", run_params=params)
    setup = SingleSetup(y, fs=fs)
    setup.add_algorithms(algorithm)
    level = logging.getLogger("pyoma2").level
    logging.getLogger("pyoma2").setLevel(logging.WARNING)
    try:  # one BLAS thread: pyOMA-2 solves one small eigenproblem per order, which threads only slow down (a
        # 222 x 222 eig measured 3.2 s on a busy 2-core machine multithreaded, 0.06 s on one thread)
        with threadpool_limits(limits=1, user_api="blas"), _labelled_phases(progress):
            setup.run_by_name("ssi_cov")
    finally:
        logging.getLogger("pyoma2").setLevel(level)
    res = algorithm.result
    poles, shapes = [], []
    for p in range(1, p_max + 1):  # column p holds state order d p
        f, z, phi = res.Fn_poles[:, p], res.Xi_poles[:, p], res.Phi_poles[:, p, :]
        keep = np.isfinite(f) & np.isfinite(z)
        poles.append(Poles(p, f[keep], z[keep], res.Lambds[:, p][keep]))
        shapes.append(phi[keep])

    def shape(k: int, j: int) -> np.ndarray:
        v = shapes[k][j]
        return v / v[np.argmax(np.abs(v))]

    return poles, shape
