"""The stabilisation diagram shared by the OMA estimators: stable poles, their grouping into modes, mode values.

Every estimator (OMA-ARMA in :mod:`~handarm.analysis.measurement.arma`, covariance-driven SSI in
:mod:`~handarm.analysis.measurement.ssi`) delivers the same thing: for each model order p, the poles
(frequency, damping ratio) and a way to get a pole's mode shape over the channels. From there on the rule is
one, so that two estimators' modes differ by the estimator, never by the bookkeeping.

- A pole of order p is *valid* when ``0 < zeta <= zeta_max`` and ``fmin <= f <= fmax``.
- It is *stable* when a valid pole of order p-1 lies within ``df`` (relative frequency) and ``dzeta`` (relative
  damping), their shapes agree (MAC >= ``mac_min``) and its own shape is nearly real (MPC >= ``mpc_min``). The
  modal phase collinearity MPC (Pappa, Elliott & Schenk, J. Guid. Control Dyn. 16, 1993) is 1 for a classically
  damped (real) mode and small for the complex, phase-scattered vectors of noise-model poles; the hand-arm
  model's Rayleigh damping is classical, and so is the damping of most structures OMA is used on.
- Stable poles are grouped into modes by :func:`cluster`, one pole per order per mode.
- A mode's frequency and damping ratio are the **medians** over its stable poles, with the robust spread
  ``1.4826 MAD`` as uncertainty. A mean lets the low orders, where a lightly damped mode first stabilises with
  too much damping, pull the estimate up; the median over the orders where the mode is stable does not.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

ShapeFn = Callable[[int, int], np.ndarray]


@dataclass(frozen=True)
class Poles:
    """The poles of one model order: frequencies (Hz), damping ratios and, for ARMA, the discrete poles z."""

    order: int
    frequency_hz: np.ndarray
    damping: np.ndarray
    z: np.ndarray


def mac(a: np.ndarray, b: np.ndarray) -> float:
    """Modal assurance criterion of two (complex) shapes."""
    return float(np.abs(np.vdot(a, b)) ** 2 / (np.vdot(a, a).real * np.vdot(b, b).real))


def mpc(phi: np.ndarray) -> float:
    """Modal phase collinearity: ``((l1 - l2) / (l1 + l2))^2`` of the eigenvalues of the real-imaginary
    covariance of the shape (1: all components in phase or antiphase)."""
    x, y = np.real(phi), np.imag(phi)
    S = np.array([[x @ x, x @ y], [x @ y, y @ y]])
    l2, l1 = np.linalg.eigvalsh(S)
    return float(((l1 - l2) / (l1 + l2)) ** 2) if l1 + l2 > 0 else 0.0


def stable_poles(poles: list[Poles], s, shape: ShapeFn | None, band: tuple[float, float]) -> list[np.ndarray]:
    """Per order, which poles are stable (module docstring): ``s`` holds the criteria (``OMASettings``),
    ``band`` the analysed ``(fmin, fmax)`` in Hz."""
    valid = [(pl.damping > 0) & (pl.damping <= s.zeta_max) & (pl.frequency_hz >= band[0])
             & (pl.frequency_hz <= band[1]) for pl in poles]
    stable = [np.zeros(pl.frequency_hz.size, bool) for pl in poles]
    for k in range(1, len(poles)):
        prev, cur = poles[k - 1], poles[k]
        if prev.frequency_hz.size == 0:
            continue
        for j in np.flatnonzero(valid[k]):
            rel = np.abs(prev.frequency_hz - cur.frequency_hz[j]) / cur.frequency_hz[j]
            i = int(np.argmin(rel))
            if rel[i] > s.df or not valid[k - 1][i]:
                continue
            if abs(prev.damping[i] - cur.damping[j]) / cur.damping[j] > s.dzeta:
                continue
            if shape is not None:
                phi = shape(k, j)
                if mac(phi, shape(k - 1, i)) < s.mac_min or mpc(phi) < s.mpc_min:
                    continue
            stable[k][j] = True
    return stable


def cluster(poles: list[Poles], stable: list[np.ndarray], tol: float, min_poles: int,
            shape: ShapeFn | None = None) -> list[dict]:
    """Group stable poles into modes: agglomeration with one pole per model order per mode.

    Pairs of stable poles within ``tol`` in frequency are merged closest first (distance: relative frequency
    difference plus ``1 - MAC`` of their shapes where ``shape(k, j)`` is given), and two groups are merged only if
    they hold no pole of the same order: the same physical mode is estimated once per order, so two poles of one
    order are two modes (the "avoid same order" rule of Kvåle & Øiseth 2020 and of Neu et al. 2017). This keeps a
    mode whose estimate drifts by more than ``tol`` over the orders in one group and keeps two close modes apart.
    Groups of at least ``min_poles`` poles are modes (:func:`mode_values`), in ascending frequency.
    """
    items = [(float(pl.frequency_hz[j]), float(pl.damping[j]), k, int(j))
             for k, (pl, st) in enumerate(zip(poles, stable)) for j in np.flatnonzero(st)]
    if not items:
        return []
    items.sort()
    f = np.array([it[0] for it in items])
    pairs = []
    for a in range(f.size):  # candidate pairs: neighbours in frequency within tol
        b = a + 1
        while b < f.size and (f[b] - f[a]) / f[b] <= tol:
            if items[a][2] != items[b][2]:
                dist = (f[b] - f[a]) / f[b]
                if shape is not None:
                    dist += 1.0 - mac(shape(items[a][2], items[a][3]), shape(items[b][2], items[b][3]))
                pairs.append((dist, a, b))
            b += 1
    parent = list(range(f.size))
    orders = [{it[2]} for it in items]

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for _, a, b in sorted(pairs):
        ra, rb = root(a), root(b)
        if ra != rb and not (orders[ra] & orders[rb]):
            parent[rb] = ra
            orders[ra] |= orders[rb]
    groups: dict[int, list] = {}
    for i, it in enumerate(items):
        groups.setdefault(root(i), []).append(it)
    modes = [mode_values(g, poles, shape) for g in groups.values() if len(g) >= min_poles]
    return sorted(modes, key=lambda m: m["frequency_hz"])


def mode_values(group: list[tuple], poles: list[Poles], shape: ShapeFn | None) -> dict:
    """Median frequency and damping of a group of stable poles ``(f, zeta, order index, pole index)``, their
    robust spreads, the orders spanned, and the shape (from the highest-order pole) with its MPC and the mean MAC
    of the group's shapes to it."""
    fg = np.array([x[0] for x in group])
    zg = np.array([x[1] for x in group])
    last = max(group, key=lambda x: x[2])
    out = {"frequency_hz": float(np.median(fg)), "frequency_std_hz": _robust_std(fg),
           "damping_ratio": float(np.median(zg)), "damping_std": _robust_std(zg), "n_poles": len(group),
           "order_min": poles[min(x[2] for x in group)].order, "order_max": poles[last[2]].order,
           "mpc": float("nan"), "mac_mean": float("nan"), "shape": None}
    if shape is not None:
        phi = shape(last[2], last[3])
        out |= {"shape": phi, "mpc": mpc(phi),
                "mac_mean": float(np.mean([mac(phi, shape(x[2], x[3])) for x in group]))}
    return out


def _robust_std(x: np.ndarray) -> float:
    """``1.4826 median(|x - median x|)``: the standard deviation for normal scatter, blind to a few outliers."""
    return float(1.4826 * np.median(np.abs(x - np.median(x))))
