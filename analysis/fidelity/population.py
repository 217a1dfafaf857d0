"""The standard's curve is a mean over people: a model's driving-point impedance averaged over a population whose
natural frequencies scatter about the modelled subject's.

Problem
-------
ISO 10068:2012 Annex A gives, per one-third-octave band, the mean modulus and phase of the male hand-arm's
impedance and a range: values over many subjects (the data sets behind them were not read here; that the range is
the population's spread, +-2 sd, is this project's reading, ``docs/assumptions.md``). A single subject's curve has
resonance peaks at that subject's frequencies; averaged over people whose peaks lie at other frequencies the peaks
flatten. A model of one person compared with the mean of many has to produce that flatness by itself, and a fit
then buys it with tissue loss the person does not have: the first paper's measured transmissibility (Table 4) shows
resonance peaks in each subject that a loss factor of 0.6 removes.

Population
----------
A member ``s`` of the population is the modelled subject with every natural frequency ``s`` times its own, the same
mass, mode shapes and modal damping ratios (every stiffness times ``s^2``, every dashpot times ``s``, a hysteretic
loss factor unchanged). Its impedance is exactly

    Z_s(f) = s Z(f / s),

(the dynamic stiffness ``s^2 K (1 + i eta) - w^2 M + i w s C`` at ``w = s w'`` is ``s^2`` times the subject's at
``w'``). ``ln s`` is normal with mean 0 and standard deviation ``sd`` (the population's frequency spread); the mean
is taken as the standard takes it, on the log-modulus and the phase: the geometric mean ``exp(E[ln Z_s])``, by
Gauss-Hermite quadrature on :data:`NODES` points. A spread of the members' masses at fixed frequencies adds a
constant to ``ln |Z_s|`` of mean 0 and leaves the mean unchanged, so it is left out. ``sd = 0`` is the subject.

The spread is a property of the population, so it is read from the data that measure a population's scatter, not
from the mean curve (which it flattens as loss does, the two confounded): :func:`spread_chi2` compares the
members' scatter of log-modulus and phase per band with the reference range's (read as +-2 sd).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np

from handarm.core.errors import ParameterError

#: Gauss-Hermite points of the population average: 5 (exact for polynomials of degree 9 in ``ln s``).
NODES = 5
#: The largest spread the basis is built for: the members' frequencies ``f / s`` reach ``f exp(2.86 SD_MAX)``.
SD_MAX = 0.25
#: Relative uncertainty of a range's sd read as a population's (a few data sets pooled: ``1 / sqrt(2 (n - 1))``
#: at n = 5), the spread residual's unit.
SPREAD_UNCERTAINTY = 0.35


@functools.cache
def _nodes() -> tuple[np.ndarray, np.ndarray]:
    """The standard normal's Gauss-Hermite points and weights (summing to 1), computed once: a fit asks for them at
    every evaluation."""
    x, w = np.polynomial.hermite_e.hermegauss(NODES)
    x.flags.writeable = False
    w = w / w.sum()
    w.flags.writeable = False
    return x, w


def members(sd: float) -> tuple[np.ndarray, np.ndarray]:
    """``(scales, weights)`` of the population of spread ``sd`` (module docstring): ``NODES`` points, weights
    summing to 1; ``sd = 0`` gives the subject alone."""
    if not 0.0 <= sd <= SD_MAX:
        raise ParameterError("population_sd", f"must be in [0, {SD_MAX:g}], got {sd!r}")
    if sd == 0.0:
        return np.ones(1), np.ones(1)
    x, w = _nodes()
    return np.exp(sd * x), w


def max_scale_factor(sd: float = SD_MAX) -> float:
    """How far above the band the members' frequencies reach at spread ``sd`` (``f / s`` for the smallest ``s``)."""
    return float(1.0 / members(sd)[0].min())


def member_frequencies(f_hz, sd: float) -> np.ndarray:
    """The subject's frequencies the members at ``f_hz`` ask for, member by member (``f / s``), concatenated."""
    f = np.asarray(f_hz, float)
    return np.concatenate([f / s for s in members(sd)[0]])


def member_log_impedance(f_hz, impedance: Callable[[np.ndarray], np.ndarray],
                         sd: float) -> tuple[np.ndarray, np.ndarray]:
    """``(ln Z_s(f), weights)``, shape ``(n_members, n_f)``; ``impedance(f')`` is the subject's impedance.
    The subject's frequencies of all members are asked for in one call (one solve on a projected basis)."""
    return _logs(f_hz, impedance(member_frequencies(f_hz, sd)), sd)


def _logs(f_hz, z_members, sd: float) -> tuple[np.ndarray, np.ndarray]:
    scales, weights = members(sd)
    z = np.asarray(z_members).reshape(scales.size, np.size(f_hz))
    return np.log(scales[:, None] * z), weights


def mean_of_members(f_hz, z_members: np.ndarray, sd: float) -> np.ndarray:
    """The population's mean impedance ``exp(E[ln Z_s])`` on ``f_hz`` from the subject's impedance already
    solved on :func:`member_frequencies` ``(f_hz, sd)``."""
    logs, w = _logs(f_hz, z_members, sd)
    return np.exp(w @ logs)


def population_mean(f_hz, impedance: Callable[[np.ndarray], np.ndarray], sd: float) -> np.ndarray:
    """The population's mean impedance ``exp(E[ln Z_s])`` on ``f_hz`` (module docstring); ``impedance(f')`` is the
    subject's."""
    return mean_of_members(f_hz, impedance(member_frequencies(f_hz, sd)), sd)


def spread(f_hz, impedance: Callable[[np.ndarray], np.ndarray], sd: float) -> tuple[np.ndarray, np.ndarray]:
    """The members' standard deviation of ``ln |Z|`` and of the phase (deg) per frequency."""
    logs, w = member_log_impedance(f_hz, impedance, sd)
    mean = w @ logs
    return np.sqrt(w @ (logs.real - mean.real) ** 2), np.degrees(np.sqrt(w @ (logs.imag - mean.imag) ** 2))


def spread_chi2(sd_modulus: np.ndarray, sd_phase_deg: np.ndarray, ref) -> float:
    """Chi-square of the members' scatter against a reference range read as +-2 sd
    (:class:`~handarm.analysis.biodynamics.Reference`): the log ratio of the sds over
    :data:`SPREAD_UNCERTAINTY`, modulus and phase."""
    rm = np.log(np.maximum(sd_modulus, 1e-3) / (np.log(ref.upper / ref.lower) / 4))
    rp = np.log(np.maximum(sd_phase_deg, 1e-2) / ((ref.phase_upper - ref.phase_lower) / 4))
    r = np.r_[rm, rp] / SPREAD_UNCERTAINTY
    return float(r @ r)
