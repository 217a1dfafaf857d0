"""The population a reference impedance averages: each member is the subject with its frequencies scaled, exactly;
power laws keep their geometric mean and spread as the scaling law says; a resonance flattens; passivity holds."""

from __future__ import annotations

import numpy as np
import pytest

from handarm.analysis.biodynamics import Reference
from handarm.analysis.fidelity import population as pop
from handarm.analysis.fidelity.impedance import BiodynamicSet
from handarm.core.errors import ParameterError

F = np.geomspace(10.0, 500.0, 60)


def oscillator(m=0.5, k=4e4, c=30.0, eta=0.1):
    """A mass driven through a spring and dashpot with hysteretic loss: ``Z = i w m k* / (k* - w^2 m)``,
    ``k* = k (1 + i eta) + i w c``."""
    def z(f):
        w = 2 * np.pi * np.asarray(f)
        kc = k * (1 + 1j * eta) + 1j * w * c
        return 1j * w * m * kc / (kc - w**2 * m)
    return z


def test_each_member_is_the_subject_with_every_frequency_scaled_exactly():
    """``s Z(f / s)`` is the impedance of the oscillator with its spring times ``s^2``, its dashpot times ``s``,
    its mass and loss factor unchanged (the module's scaling law)."""
    logs, w = pop.member_log_impedance(F, oscillator(), 0.2)
    scales = pop.members(0.2)[0]
    assert w.sum() == pytest.approx(1.0) and scales.size == pop.NODES
    for s, row in zip(scales, logs):
        np.testing.assert_allclose(np.exp(row), oscillator(k=4e4 * s**2, c=30.0 * s)(F), rtol=1e-12)
    # the subject alone is the subject
    np.testing.assert_allclose(pop.population_mean(F, oscillator(), 0.0), oscillator()(F), rtol=1e-14)


@pytest.mark.parametrize(("law", "spread"), [(lambda f: 1j * 2 * np.pi * f * 0.3, 0.0),  # a mass: no spread
                                             (lambda f: 3e4 / (1j * 2 * np.pi * f), 2.0),  # a spring: 2 sd
                                             (lambda f: 50.0 + 0 * f, 1.0)])  # a dashpot: 1 sd
def test_power_laws_keep_their_geometric_mean_and_spread_as_the_scaling_law_says(law, spread):
    """``s Z(f / s)`` of ``Z ~ f^p`` is ``s^(1 - p) Z(f)``: its geometric mean over ``ln s ~ N(0, sd^2)`` is ``Z``
    and its log-modulus spreads by ``|1 - p| sd`` (Gauss-Hermite is exact for these)."""
    sd = 0.15
    np.testing.assert_allclose(pop.population_mean(F, law, sd), law(F), rtol=1e-12)
    sdm, sdp = pop.spread(F, law, sd)
    np.testing.assert_allclose(sdm, spread * sd, atol=1e-12)
    np.testing.assert_allclose(sdp, 0.0, atol=1e-9)


def test_a_resonance_flattens_in_the_population_and_the_mean_stays_passive():
    """A lightly damped oscillator's peak falls and its phase swing shrinks in the mean; every member and the
    mean are passive (``Re Z >= 0``, ``|phase| <= 90 deg``)."""
    z = oscillator(eta=0.02, c=2.0)
    one, many = z(F), pop.population_mean(F, z, 0.2)
    assert np.abs(many).max() < 0.6 * np.abs(one).max()
    assert np.ptp(np.angle(many)) < np.ptp(np.angle(one))
    assert np.all(many.real >= 0) and np.all(np.abs(np.angle(many)) <= np.pi / 2 + 1e-12)
    sdm, sdp = pop.spread(F, z, 0.2)
    assert sdm.max() > 0.5 and sdp.max() > 20  # near the peak the members differ most


def test_the_spread_check_is_zero_at_the_reference_width_and_grows_away_from_it():
    sd_m, sd_p = np.full(4, 0.2), np.full(4, 10.0)
    f = np.array([10.0, 20, 40, 80])
    ref = Reference("test", f, np.ones(4), np.zeros(4), np.full(4, np.exp(-0.4)), np.full(4, np.exp(0.4)),
                    np.full(4, -20.0), np.full(4, 20.0))
    assert pop.spread_chi2(sd_m, sd_p, ref) == pytest.approx(0.0, abs=1e-20)
    wider = pop.spread_chi2(2 * sd_m, sd_p, ref)
    assert wider == pytest.approx(4 * (np.log(2) / pop.SPREAD_UNCERTAINTY) ** 2)


def test_a_spread_outside_its_range_is_named():
    with pytest.raises(ParameterError, match="population_sd"):
        pop.members(pop.SD_MAX * 1.5)
    with pytest.raises(ParameterError, match="population_sd"):
        BiodynamicSet(population_sd=-0.1)
    assert pop.max_scale_factor() == pytest.approx(1 / pop.members(pop.SD_MAX)[0].min())
    assert BiodynamicSet(population_sd=0.2).subject.population_sd == 0.0
