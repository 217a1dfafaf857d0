"""Operational modal analysis of any measured structure: band, decimation, model order, estimator, modes.

Output-only: this module imports nothing from the FE code. :func:`identify` takes signals (n_samples, d) of any d
channels in any one quantity (acceleration, velocity, displacement or arbitrary units: every channel is
standardised to unit variance first, so units and channel scales do not matter) and returns the stabilisation
diagram and the modes of one record. The estimators are OMA-ARMA (:mod:`~handarm.analysis.measurement.arma`,
the first paper's method and the default) and covariance-driven SSI by pyOMA-2
(:mod:`~handarm.analysis.measurement.ssi`); the stabilisation rule is shared
(:mod:`~handarm.analysis.measurement.stability`).

The band
--------
``fmin``..``fmax`` bounds the modes reported. Defaults: ``fmax = 0.4 fs`` (what the record holds clear of the
anti-alias transition), ``fmin = 20 / T`` (the lowest frequency of which a record of T seconds holds 20 cycles;
below that neither frequency nor damping is estimable).

Decimation
----------
Before the model is fitted the record is decimated by an integer factor q (``decimate``; or the q that brings
the rate nearest ``fs_target``; default: the largest q with ``fs / q >= 2.5 fmax``). The model then spends its
poles on the band instead of on the empty spectrum above it, and the regression is q times shorter. Anti-alias
filter: scipy's ``decimate`` (FIR, Hamming window, order 20 q per stage, cutoff at the new Nyquist frequency,
run forwards and backwards so the phase is zero), in stages of at most 10 (scipy's advice for large factors). A
band with ``fmax > 0.4 fs / q`` is refused: it would reach into the filter's transition.

The model order
---------------
``p_max`` is the largest order of the diagram (AR order for ARMA; block rows ``p_max + 1`` and state orders
``d, 2d, ..., d p_max`` for SSI-cov, the same state dimensions). Default rule, from an information criterion: the
order ``p_BIC`` that minimises Schwarz's criterion over ``1..min(120, N / (10 d))`` (computed from the QR
factorisation of the AR regression; :func:`~handarm.analysis.measurement.arma.information_criteria`) is the
order the record supports; the diagram runs to ``1.25 p_BIC`` (a physical pole must stay stable over a range
of orders to be recognised), and to at least 20 orders. Measured: a 5-storey shear frame (5 channels,
displacement, 90 min) gives ``p_BIC`` 8-9 -> 20; a 5-DOF chain in acceleration 23-39; the FE virtual laboratory
(6 channels, 60 s, 5 % noise) 50 -> 63, where p = 60 was found best by hand ("Choice of p_max" below). Akaike's
criterion keeps falling on the laboratory data (it chose 106), which is why it is reported and not used. BIC
is not settled either on long hand-arm records, which are no finite AR process: at 240 s the rule gave 93 and
ARMA 10 spurious modes (SSI-cov at the rule's order: none); give ``--order 60`` for ARMA on such records.

Known limit of the all-pole model: acceleration spectra vanish at 0 Hz (the s^2 of a second derivative), which
an AR model represents only at high order, so the lowest, weakly excited modes of acceleration records are
missed at the default order (a 6-storey frame in acceleration: ARMA 4 of 6 modes at p = 30, 6 of 6 at p = 45-60;
SSI-cov 6 of 6 at p = 30; ``results/bench/oma_vs_ssi.json``). Displacement and velocity records do not have it.

Choice of p_max on hand-arm data. In the hand-arm experiment one handle drives every channel, so the outputs'
spectral matrix has rank one plus sensor noise; a multichannel AR model of such data is ill-determined at high
order and puts stable, lightly damped poles evenly along the band (measured on the FE virtual lab at 5 % noise:
0-4 spurious modes at p_max = 60, 8-15 at 80, dozens at 100 before the MPC criterion of the stabilisation rule).
Less sensor noise makes it worse too, as the noise is what regularises the rank-deficient regression. The
paper's order 220 is kept as ``--order 220`` for comparison only.

Minimum poles: a mode needs ``min_poles`` stable poles (default 20 % of the orders: a physical mode, once it
appears, persists to ``p_max``; a noise-model pole is stable over a few orders only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.signal as ss

from handarm.analysis.measurement.stability import Poles, cluster, stable_poles
from handarm.core.errors import ParameterError
from handarm.core.settings import Settings, require_in, require_int

METHODS = ("arma", "ssi-cov")
ORDER_CAP, ORDER_FLOOR, ORDER_MARGIN = 120, 20, 1.25


@dataclass(frozen=True)
class OMASettings(Settings):
    """Run parameters of :func:`identify` (module docstring for their meaning and defaults).

    ``method``: ``"arma"`` or ``"ssi-cov"``; ``fmin``/``fmax``: the band of the modes (Hz, None: default);
    ``decimate``: integer factor (1: none) or ``fs_target`` (Hz), not both (None: from ``fmax``); ``p_max``:
    largest order (None: the BIC rule); ``df``, ``dzeta``, ``mac_min``, ``mpc_min``: the stability criteria
    between successive orders; ``zeta_max``: largest damping ratio of a physical pole; ``cluster_tol``: relative
    frequency within which stable poles may form one mode; ``min_poles``: poles a mode needs (default 20 % of the
    orders); ``workers``: threads (default the CPU count; results do not depend on it).
    """

    method: str = "arma"
    fmin: float | None = None
    fmax: float | None = None
    decimate: int | None = None
    fs_target: float | None = None
    p_max: int | None = None
    df: float = 0.01
    dzeta: float = 0.05
    mac_min: float = 0.98
    mpc_min: float = 0.5
    zeta_max: float = 0.5
    cluster_tol: float = 0.01
    min_poles: int | None = None
    workers: int | None = None

    def validate(self) -> None:
        if self.method not in METHODS:
            raise ParameterError("method", f"one of {', '.join(METHODS)}, got {self.method!r}")
        for name in ("fmin", "fmax", "fs_target"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < math.inf):
                raise ParameterError(name, f"must be a positive number (Hz), got {v!r}")
        if self.fmin is not None and self.fmax is not None and not self.fmin < self.fmax:
            raise ParameterError("fmin", f"need fmin < fmax, got {self.fmin!r}, {self.fmax!r}")
        if self.decimate is not None:
            require_int("decimate", self.decimate, 1)
            if self.fs_target is not None:
                raise ParameterError("decimate", "give decimate or fs_target, not both")
        if self.p_max is not None:
            require_int("p_max", self.p_max, 2)
        for name in ("df", "dzeta", "cluster_tol"):
            require_in(name, getattr(self, name), 0.0, 1.0)
        for name in ("mac_min", "mpc_min", "zeta_max"):
            require_in(name, getattr(self, name), -1e-12, 1.0 + 1e-12)
        if self.min_poles is not None:
            require_int("min_poles", self.min_poles, 1)
        if self.workers is not None:
            require_int("workers", self.workers, 1)


@dataclass
class OMAResult:
    """Stabilisation diagram (poles and stable masks per order), modes, order criteria and the settings used."""

    fs_hz: float
    orders: np.ndarray
    poles: list[Poles]
    stable: list[np.ndarray]  # boolean mask per order
    modes: list[dict]
    aic: np.ndarray
    best_order: int
    settings: dict = field(default_factory=dict)


def decimation_factor(fs: float, fmax: float, s: OMASettings) -> int:
    """The decimation factor q (module docstring), checked against the band."""
    if s.decimate is not None:
        q = s.decimate
    elif s.fs_target is not None:
        q = max(1, round(fs / s.fs_target))
    else:
        q = max(1, int(fs // (2.5 * fmax)))
    if fmax > 0.4 * fs / q:
        what = "decimate" if (s.decimate or s.fs_target) else "fmax"
        raise ParameterError(what, f"fmax {fmax:g} Hz exceeds 0.4 x the analysis rate {fs / q:g} Hz (fs {fs:g} Hz, "
                                   f"decimation {q}): lower fmax or the decimation")
    return q


def decimate(y: np.ndarray, q: int) -> np.ndarray:
    """Zero-phase FIR anti-alias filter and decimation by q, in stages of at most 10."""
    stages, rest = [], q
    for f in range(10, 1, -1):
        while rest % f == 0:
            stages.append(f)
            rest //= f
    stages += [rest] if rest > 1 else []
    for f in stages:
        y = ss.decimate(y, f, ftype="fir", axis=0, zero_phase=True)
    return y


def identify(y: np.ndarray, fs: float, settings: OMASettings | None = None, *, progress: bool = False) -> OMAResult:
    """Stabilisation diagram and modes of multichannel output signals ``y`` (n_samples, d), any quantity."""
    from handarm.analysis.measurement import arma

    s = settings or OMASettings()
    y = np.asarray(y, float)
    if y.ndim != 2 or y.shape[1] < 1:
        raise ParameterError("y", "signals must be an (n_samples, n_channels) array")
    if not np.all(np.isfinite(y)):
        raise ParameterError("y", "signals contain NaN or inf")
    if not fs > 0:
        raise ParameterError("fs", f"sampling frequency must be positive, got {fs!r}")
    if np.any(y.std(axis=0) == 0):
        raise ParameterError("y", f"channel {int(np.argmin(y.std(axis=0)))} is constant")
    fmax = s.fmax if s.fmax is not None else 0.4 * fs
    fmin = s.fmin if s.fmin is not None else 20.0 * fs / y.shape[0]
    if not fmin < fmax:
        raise ParameterError("fmin", f"the band {fmin:g}-{fmax:g} Hz is empty (a {y.shape[0] / fs:g} s record holds "
                                     f"20 cycles from {20 * fs / y.shape[0]:g} Hz)")
    q = decimation_factor(fs, fmax, s)
    y = decimate(y, q) if q > 1 else y
    fs_a = fs / q
    y = (y - y.mean(axis=0)) / y.std(axis=0)
    n, d = y.shape
    R, ic, p_layout = _factorise(y, s, q)
    p_bic = int(np.argmin(ic["bic"]) + 1)
    p_max = s.p_max or min(p_layout, max(ORDER_FLOOR, math.ceil(ORDER_MARGIN * p_bic)))
    if s.method == "arma":
        poles, shape = arma.arma_poles(R, d, p_max, fs_a, p_layout, workers=s.workers, progress=progress)
    else:
        from handarm.analysis.measurement.ssi import ssi_cov_poles

        poles, shape = ssi_cov_poles(y, fs_a, p_max, s.zeta_max, progress=progress)
    shape = shape if d > 1 else None
    stable = stable_poles(poles, s, shape, (fmin, fmax))
    min_poles = s.min_poles or max(3, int(0.2 * p_max))
    modes = cluster(poles, stable, s.cluster_tol, min_poles, shape)
    aic = ic["aic"][:p_max]
    used = s.as_dict() | {"fmin": fmin, "fmax": fmax, "decimate": q, "fs_analysis": fs_a, "p_max": p_max,
                          "p_bic": p_bic, "order_rule": "user" if s.p_max else
                          f"max({ORDER_FLOOR}, ceil({ORDER_MARGIN} p_BIC)), p_BIC of orders 1..{p_layout}",
                          "min_poles": min_poles, "channels": d,
                          "order_criterion": "BIC = log det(Sigma_e) + p d^2 log(N) / N"}
    used["warnings"] = identification_warnings(s, used, p_layout, modes)
    return OMAResult(fs_a, np.arange(1, p_max + 1), poles, stable, modes, aic, p_bic, used)


#: A mode within this fraction of the band's edge is reported as at the edge (its poles may lie partly outside).
EDGE_FRACTION = 0.05


def identification_warnings(s: OMASettings, used: dict, p_searched: int, modes: list[dict]) -> list[str]:
    """What a user should know about a run: no band given, the BIC order at the top of the orders searched (the
    record may ask for more than the cap), modes at the band's edge."""
    out = []
    if s.fmin is None and s.fmax is None:
        out.append(f"no band given: {used['fmin']:.3g}-{used['fmax']:.3g} Hz by default (20 cycles of the record to "
                   "0.4 fs); give --fmin and --fmax for the band of interest")
    if not s.p_max and used["p_bic"] >= 0.8 * p_searched:
        out.append(f"the BIC order ({used['p_bic']}) lies at the top of the orders searched (1..{p_searched}, the "
                   f"cap {ORDER_CAP} or N / (10 d)): give --order, a narrower band or a longer record")
    lo, hi = used["fmin"], used["fmax"]
    edge = [m["frequency_hz"] for m in modes
            if m["frequency_hz"] < lo * (1 + EDGE_FRACTION) or m["frequency_hz"] > hi * (1 - EDGE_FRACTION)]
    if edge:
        out.append(f"mode(s) at {', '.join(f'{f:.4g}' for f in edge)} Hz within {100 * EDGE_FRACTION:g} % of the "
                   f"band's edge ({lo:.3g}-{hi:.3g} Hz): widen the band to see them whole")
    return out


def _factorise(y: np.ndarray, s: OMASettings, q: int):
    """The AR regression's R factor and the order criteria: for the user's order, or for the BIC rule over
    ``1..cap`` with ``cap`` doubled from ``2 ORDER_FLOOR`` while the BIC minimum lies in its top fifth (the QR cost
    grows as ``cap^2``; most records settle at the first cap), up to ``min(ORDER_CAP, N / (10 d))``."""
    from handarm.analysis.measurement import arma

    n, d = y.shape
    limit = min(ORDER_CAP, n // (10 * d))
    cap = s.p_max or min(2 * ORDER_FLOOR, limit)
    while True:
        if cap < 2 or n <= cap * (d + 1) + d:
            raise ParameterError("p_max", f"{n} samples after decimation by {q} are too few for order "
                                          f"{max(cap, 2)} with {d} channels")
        R = arma.ar_r_factor(y, cap, workers=s.workers)
        ic = arma.information_criteria(R, d, cap, n - cap)
        if s.p_max or cap >= limit or np.argmin(ic["bic"]) + 1 < 0.8 * cap:
            return R, ic, cap
        cap = min(2 * cap, limit)


def oma_arma(y: np.ndarray, fs: float, settings: OMASettings | None = None, *, progress: bool = False) -> OMAResult:
    """:func:`identify` with OMA-ARMA, the first paper's estimator (Vu et al. 2011)."""
    return identify(y, fs, (settings or OMASettings()).replace(method="arma"), progress=progress)
