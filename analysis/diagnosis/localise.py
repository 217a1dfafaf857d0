"""Where the residual is: the base model fitted without each sensor location in turn.

A fault at one sensor (a turned or moved accelerometer, a strap resonance) leaves the other sensors' channels
consistent with the base model, but a base fit over every channel absorbs part of that one sensor's misfit in its
shared parameters (damping, gain) and spreads it: the report then shows errors on channels the fault never touched
and sends the user to the wrong place. An effect on the arm itself (a mass, a stiffer region) changes every
sensor's reading, so no single location's removal brings the rest to noise.

Method: for each location ``L`` of the family's channels, fit the base parameters to the channels *not* at ``L``
(:func:`~handarm.analysis.diagnosis.loop.fit_effects` on the sub-observation) and test them for noise (the F test
of :func:`~handarm.analysis.diagnosis.observation.chi2_stats` on those channels alone); then read every channel's
mean square under that base. The residual is **at** ``L`` when the full base fit fails the noise test, the fit
without ``L`` passes it on the other channels, and ``L``'s own channels fail it under that base; it is **spread**
when no location's removal brings the rest to noise. A location is a leave-one-out *sensor* location, so at least
two locations are needed. Where the model itself is off as well (a real arm, another mesh), no removal brings the
rest to noise; the location whose removal lowers the other channels' mean square most is then reported as
**leading** when it lowers it at least :data:`LEADING_RATIO` times (the first step still screens on the full base).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from handarm.analysis.diagnosis.observation import Observation, as_estimated, chi2_stats, fine_grid, residual
from handarm.geometry.sensors import channel_parts

#: Leaving a location out must lower the other channels' mean square this many times for it to be "leading".
LEADING_RATIO = 2.0


@dataclass
class Localisation:
    """The leave-one-location-out base fits and the verdict on where the residual sits."""

    where: str  # a location, "spread" or "noise"
    rows: list[dict]  # one per held-out location (and "" for the fit over every channel)
    base_x: np.ndarray | None  # the base fitted to the agreeing channels when ``where`` is a location
    leading: str = ""  # when spread: the location whose removal lowers the others' mean square most (if enough)
    leading_ratio: float = 1.0  # by how many times

    def summary(self) -> dict:
        return {"where": self.where, "leading": self.leading, "leading_ratio": self.leading_ratio,
                "rows": self.rows}


class _Subset:
    """A family seen through some of its channels (the other attributes are the family's)."""

    def __init__(self, family, cols: list[int]):
        self._family, self._cols = family, cols
        self.channels = tuple(family.channels[i] for i in cols)

    def __getattr__(self, name):
        return getattr(self._family, name)

    def predict(self, base_x, effects, f_hz):
        return self._family.predict(base_x, effects, f_hz)[:, self._cols]


def _sub(obs: Observation, cols: list[int]) -> Observation:
    return dataclasses.replace(obs, H=obs.H[:, cols], var=obs.var[:, cols],
                               channels=tuple(obs.channels[i] for i in cols))


def _mean_square(obs: Observation, P: np.ndarray, cols: list[int]) -> tuple[float, float]:
    """Mean square (1 = noise) and noise-test p of ``P`` on channels ``cols`` (no parameter fitted there)."""
    sub = _sub(obs, cols)
    chi2 = float(np.sum(residual(sub, P[:, cols]) ** 2))
    return chi2 / sub.n_data, chi2_stats(sub, chi2, 0)[1]


def localise(obs: Observation, family, full, fit, alpha: float) -> Localisation:
    """The base fitted without each location in turn (module docstring). ``full`` is the base fit over every
    channel; ``fit(obs, family)`` makes a base-only fit (:func:`~handarm.analysis.diagnosis.loop.fit_effects` with
    no effects), passed in so that the loop's own fitter (one BLAS thread) does it."""
    locations = list(dict.fromkeys(channel_parts(c)[0] for c in obs.channels))
    f_fine = fine_grid(obs)
    every = list(range(len(obs.channels)))
    rows = [{"held_out": "", "p_noise_fitted": full.p_noise, "chi2_per_datum_fitted": full.chi2 / obs.n_data,
             "channels": {obs.channels[i]: _mean_square(obs, full.predicted, [i])[0] for i in every}}]
    if full.p_noise >= alpha:
        return Localisation("noise", rows, None)
    if len(locations) < 2:
        return Localisation("spread", rows, None)
    best = None
    for loc in locations:
        out = [i for i, c in enumerate(obs.channels) if channel_parts(c)[0] == loc]
        keep = [i for i in every if i not in out]
        f = fit(_sub(obs, keep), _Subset(family, keep))
        P = as_estimated(family.predict(f.base_x, [], f_fine), obs)
        ms_out, p_out = _mean_square(obs, P, out)
        row = {"held_out": loc, "p_noise_fitted": f.p_noise,
               "chi2_per_datum_fitted": f.chi2 / (2 * obs.H[:, keep].size),
               "held_out_mean_square": ms_out, "held_out_p_noise": p_out,
               "channels": {obs.channels[i]: _mean_square(obs, P, [i])[0] for i in every}}
        rows.append(row)
        if f.p_noise >= alpha and p_out < alpha and (best is None or f.p_noise > best[0]["p_noise_fitted"]):
            best = (row, f.base_x)
    # how many times leaving each location out lowers the other channels' mean square (under the full base: the
    # first row's per-channel values)
    ratios = {}
    for r in rows[1:]:
        others = [c for c in r["channels"] if channel_parts(c)[0] != r["held_out"]]
        ratios[r["held_out"]] = np.mean([rows[0]["channels"][c] for c in others]) / max(
            np.mean([r["channels"][c] for c in others]), 1e-300)
    lead = max(ratios, key=ratios.get)
    leading = (lead, float(ratios[lead])) if ratios[lead] >= LEADING_RATIO else ("", float(ratios[lead]))
    if best is None:
        return Localisation("spread", rows, None, *leading)
    return Localisation(best[0]["held_out"], rows, np.asarray(best[1]), *leading)
