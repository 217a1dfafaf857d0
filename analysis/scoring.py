"""One honest score of a model's resonances against measured ones: recall, precision and the chance level.

A bare "matched of 21" rewards modal density: a model with many resonances matches many measured ones by luck.
:func:`score` therefore reports, for a model's resonance list against a measured one:

- **matched**: a one-to-one assignment (each model resonance pairs with at most one measured one and vice versa,
  :func:`scipy.optimize.linear_sum_assignment`) in which a pair counts when the model frequency falls inside the
  measured *interval* widened by ``slack`` (5 %). A measured value is the interval ``[f, f]`` (so within 5 % of
  ``f``, the project's matching rule, :func:`~handarm.analysis.resonances.match_frequencies`); a measured range
  over subjects (the first paper's Table 4) is ``[low, high]``;
- **recall** (measured matched / measured) and **precision** (model matched / model resonances), the count of
  model resonances left without a partner, and the RMS relative error of the matched pairs (the distance from the
  model frequency to the measured interval, 0 inside it, relative to the interval's geometric centre);
- **chance**: the same score for random lists of the same length, drawn log-uniformly over the measured band
  (2-500 Hz by default), seeded: its mean, its standard deviation and the probability ``p_chance`` that a random
  list matches at least as many (one-sided, with the +1 correction of a Monte Carlo p-value, Davison & Hinkley
  1997, eq. 4.11).

:func:`shift_chance` is a harder chance level: the model's own resonances moved together, circularly in
log-frequency over the band by a random amount per group, which keeps their number, spacing and pattern and
destroys only where they lie.

Scores may be split into groups (a location and axis of Table 4): each group is matched on its own, the random
lists keep each group's length, and the totals add up.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from handarm.core.errors import ParameterError

SLACK = 0.05
#: The measured band of the paper's resonances (Table 4 and 5 list 2.3-450 Hz): chance lists are drawn in it.
BAND_HZ = (2.0, 500.0)
N_RANDOM = 2000


@dataclass(frozen=True)
class Score:
    """The score of one model list against one measured list (or a sum of groups)."""

    matched: int
    n_measured: int
    n_model: int
    chance_mean: float
    chance_std: float
    p_chance: float
    rms_relative_error: float = float("nan")
    groups: dict[str, dict] = field(default_factory=dict)

    @property
    def recall(self) -> float:
        return self.matched / self.n_measured if self.n_measured else float("nan")

    @property
    def precision(self) -> float:
        return self.matched / self.n_model if self.n_model else float("nan")

    @property
    def unmatched_model(self) -> int:
        return self.n_model - self.matched

    def as_dict(self) -> dict:
        return {"matched": self.matched, "n_measured": self.n_measured, "n_model": self.n_model,
                "recall": self.recall, "precision": self.precision, "unmatched_model": self.unmatched_model,
                "rms_relative_error": self.rms_relative_error, "chance_mean": self.chance_mean,
                "chance_std": self.chance_std, "p_chance": self.p_chance, "groups": self.groups}


def format_p(p: float) -> str:
    """A Monte Carlo p-value as printed: three decimals, or "< 0.001" at the resolution of the draws."""
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def chance_cells(s: dict) -> str:
    """The markdown cells ``precision | chance mean +- sd | p`` of a score (:meth:`Score.as_dict`), as every report
    prints them."""
    return f"{s['precision']:.2f} | {s['chance_mean']:.1f} +- {s['chance_std']:.1f} | {format_p(s['p_chance'])}"


def shift_cells(s: dict) -> str:
    """The markdown cells ``shifted mean +- sd | p`` of a score carrying its :func:`shift_chance` (``s["shift"]``;
    dashes without)."""
    x = s.get("shift")
    return "- | -" if not x else f"{x['shift_mean']:.1f} +- {x['shift_std']:.1f} | {format_p(x['p_shift'])}"


def _intervals(measured) -> np.ndarray:
    """(n, 2) intervals from values (n,) or (low, high) pairs (n, 2)."""
    a = np.asarray(measured, float)
    if a.size == 0:
        return np.zeros((0, 2))
    a = np.column_stack([a, a]) if a.ndim == 1 else a.reshape(-1, 2)
    if not np.all(np.isfinite(a)) or np.any(a <= 0) or np.any(a[:, 1] < a[:, 0]):
        raise ParameterError("measured", "frequencies must be positive and finite, ranges low <= high")
    return a


def assign(model, measured, slack: float = SLACK) -> list[tuple[int, float, float]]:
    """The one-to-one assignment: ``(measured index, model frequency, relative error)`` per matched pair, the error
    being the distance to the measured interval (0 inside) over its geometric centre."""
    f = np.asarray([x for x in np.asarray(model, float).ravel() if np.isfinite(x)])
    iv = _intervals(measured)
    if f.size == 0 or iv.shape[0] == 0:
        return []
    lo, hi = iv[:, 0] * (1 - slack), iv[:, 1] * (1 + slack)
    inside = (f[None, :] >= lo[:, None]) & (f[None, :] <= hi[:, None])
    if not inside.any():
        return []
    centre = np.sqrt(iv[:, 0] * iv[:, 1])
    cost = np.where(inside, np.abs(np.log(f[None, :] / centre[:, None])), 1e6)
    r, c = linear_sum_assignment(cost)
    gap = np.maximum(iv[:, 0][:, None] - f[None, :], 0) + np.maximum(f[None, :] - iv[:, 1][:, None], 0)
    return [(int(i), float(f[j]), float(gap[i, j] / centre[i])) for i, j in zip(r, c) if inside[i, j]]


def match_count(model, measured, slack: float = SLACK) -> int:
    """Size of the one-to-one assignment of ``model`` frequencies to ``measured`` values or ranges."""
    return len(assign(model, measured, slack))


def score(model: Mapping[str, Sequence[float]] | Sequence[float], measured, *, slack: float = SLACK,
          band_hz: tuple[float, float] = BAND_HZ, n_random: int = N_RANDOM, seed: int = 0) -> Score:
    """Score ``model`` resonances against ``measured`` values or ranges, with the chance level.

    Parameters
    ----------
    model, measured
        Either one list each, or mappings ``group -> list`` with the same keys (a group missing from ``model``
        has no model resonances). Measured entries are frequencies (Hz) or ``(low, high)`` ranges.
    slack
        Relative widening of each measured interval.
    band_hz
        Band of the random lists (log-uniform); model resonances outside it are not counted.
    n_random
        Random lists drawn for the chance level (seeded by ``seed``).
    """
    if not 0 < slack < 1:
        raise ParameterError("slack", f"must be in (0, 1), got {slack!r}")
    if not 0 < band_hz[0] < band_hz[1]:
        raise ParameterError("band_hz", f"need 0 < low < high, got {band_hz!r}")
    if not isinstance(measured, Mapping):
        model, measured = {"all": model}, {"all": measured}
    extra = set(model) - set(measured)
    if extra:
        raise ParameterError("model", f"groups {sorted(extra)} have no measured resonances to score against")
    rng = np.random.default_rng(seed)
    lo, hi = np.log(band_hz[0]), np.log(band_hz[1])
    total, chance, groups, errors = 0, np.zeros(n_random), {}, []
    n_meas = n_mod = 0
    for g in measured:
        f = np.asarray(model.get(g, []), float)
        f = f[(f >= band_hz[0]) & (f <= band_hz[1])]
        iv = _intervals(measured[g])
        pairs = assign(f, iv, slack)
        k = len(pairs)
        errors += [e for _, _, e in pairs]
        draws = np.exp(rng.uniform(lo, hi, (n_random, f.size)))
        c = np.array([match_count(d, iv, slack) for d in draws]) if f.size else np.zeros(n_random)
        groups[g] = {"matched": k, "n_measured": int(iv.shape[0]), "n_model": int(f.size),
                     "chance_mean": float(c.mean())}
        total, chance, n_meas, n_mod = total + k, chance + c, n_meas + iv.shape[0], n_mod + f.size
    p = float((1 + np.sum(chance >= total)) / (n_random + 1))
    rms = float(np.sqrt(np.mean(np.square(errors)))) if errors else float("nan")
    return Score(int(total), int(n_meas), int(n_mod), float(chance.mean()), float(chance.std()), p, rms, groups)


def shift_chance(model: Mapping[str, Sequence[float]] | Sequence[float], measured, *, slack: float = SLACK,
                 band_hz: tuple[float, float] = BAND_HZ, n_random: int = N_RANDOM, seed: int = 0) -> dict:
    """The score of the model's own resonances shifted at random.

    Each group's list moves by one random offset, uniform on the band's width, circularly in log-frequency (a
    resonance pushed past the top re-enters at the bottom), and by at least twice the slack either way (a
    smaller move is the model itself, not a shift). Unlike :func:`score`'s random lists this keeps the model's
    count, spacing and pattern, so a model whose spacing happens to suit the measured one gains nothing from it
    here. Returns the matched count, the shifted lists' mean and standard deviation, and ``p_shift``, the
    probability that a shift matches at least as many (with the +1 Monte Carlo correction).
    """
    if not isinstance(measured, Mapping):
        model, measured = {"all": model}, {"all": measured}
    lo, hi = np.log(band_hz[0]), np.log(band_hz[1])
    rng = np.random.default_rng(seed)
    m = 2 * np.log1p(slack)  # the smallest move either way
    total, shifted = 0, np.zeros(n_random)
    for g in measured:
        f = np.asarray(model.get(g, []), float)
        x = np.log(f[(f >= band_hz[0]) & (f <= band_hz[1])]) - lo
        iv = _intervals(measured[g])
        total += match_count(np.exp(x + lo), iv, slack)
        u = rng.uniform(m, hi - lo - m, n_random)
        shifted += [match_count(np.exp(np.mod(x + d, hi - lo) + lo), iv, slack) for d in u]
    return {"matched": int(total), "shift_mean": float(shifted.mean()), "shift_std": float(shifted.std()),
            "p_shift": float((1 + np.sum(shifted >= total)) / (n_random + 1))}


def score_line(name: str, v: dict) -> str:
    """A score (:meth:`Score.as_dict`) in one line: matched, precision, chance level and RMS error."""
    return (f"{name}: {v['matched']} of {v['n_measured']} matched (precision {v['precision']:.2f}; chance "
            f"{v['chance_mean']:.1f} +- {v['chance_std']:.1f}, p {format_p(v['p_chance'])}), RMS "
            f"{100 * v['rms_relative_error']:.2f} %")
