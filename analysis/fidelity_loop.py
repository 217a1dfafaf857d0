"""The closed loop on the measured resonance tables: residual -> the effect that best explains it -> add it -> score
on data it was not fitted to -> repeat while the evidence supports a further step.

The first paper's measurements reach this project only as resonance lists (Table 4's ranges per location and
axis, Table 5's measured and OMA columns), so the loop works on those:

- **Candidates** (:func:`candidates`): one parameter each, a region's modulus factor on the reduced arm
  (:class:`~handarm.fem.reduced.Modification`): the body's support below the pelvis (:mod:`handarm.fem.support`,
  when the model has one), each joint band, each segment's muscle and the trunk block, each within its documented
  range (:data:`handarm.fem.materials.RANGES`; the muscle within Table 2).
- **Fit** (:func:`fit_candidate`): a scan of the factor over a log grid spanning the range, scored by a maximum
  a posteriori rule: ``matched(fit set) + ln prior``. The prior is log-normal about the current value, with a
  standard deviation of a quarter of the documented log-range (the range is then +-2 sd): a change the range
  calls large costs ``(ln f)^2 / (2 sd^2)`` matches. Each extra matched resonance counts as a likelihood ratio
  of e (the score is a count; this is its Poisson-like weight).
- **Evidence rule** (:data:`EVIDENCE`): a step is accepted only when its log posterior gain is at least 2 (a
  Bayes factor of e^2 = 7.4, "positive" to "strong" on Kass & Raftery's 1995 scale). The rule sees only the fit
  set; the held-out score is reported, never used.
- **Fit and score sets** (:data:`SPLITS`): fit on Table 5's measured column and score on Table 4 (their
  resonances come from the same experiment, but Table 4 is per location and axis and was never fitted), and
  leave one location out: fit on two sensor locations' Table 4 ranges, score on the third's.

Each accepted step is a :class:`~handarm.fem.variant.Variant`, a file the fidelity step reads back.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from handarm.analysis.fidelity import BAND_HZ, table4_ranges
from handarm.analysis.measurement.transmissibility import TransmissibilityCurve, resonances
from handarm.analysis.resonances import merge_close
from handarm.analysis.scoring import match_count
from handarm.fem.materials import RANGES
from handarm.fem.reduced import Modification, ReducedArm
from handarm.geometry.layout import JOINT_REGIONS, MUSCLE_REGIONS
from handarm.geometry.sensors import CHANNEL_PROBES, channel_name, channel_parts
from handarm.reference import table5_column

#: The smallest log posterior gain that accepts a step (module docstring).
EVIDENCE = 2.0
#: Grid points per candidate scan (log-spaced over the documented range).
N_GRID = 13
LOCATIONS = ("wrist", "elbow", "shoulder")


@dataclass(frozen=True)
class Candidate:
    """One physical effect with one parameter: a factor on ``region``'s modulus within ``[low, high]``."""

    name: str
    region: str
    low: float
    high: float
    source: str

    @property
    def prior_sd(self) -> float:
        return np.log(self.high / self.low) / 4.0


def candidates(regions, moduli) -> list[Candidate]:
    """The library for a model of these regions and their current moduli (module docstring; each range relative
    to the current value): ``arm.regions, arm.E0`` of a reduced arm, or ``model.region_names,
    model.weights(params)[0]`` before one is built."""
    out = []
    E = dict(zip(regions, moduli))

    def add(name, region, material, source):
        r = RANGES[material]["E"]
        out.append(Candidate(name, region, r.low / E[region], r.high / E[region], source))

    if "pelvis_support" in E:
        add("support", "pelvis_support", "support", "the body's support below the pelvis (handarm.fem.support)")
    for reg in JOINT_REGIONS:
        add(f"joint_band@{reg.removesuffix('_joint')}", reg, "joint", "joint band: cartilage to capsule")
    for reg in MUSCLE_REGIONS:
        add(f"muscle@{reg.removesuffix('_muscle')}", reg, "muscle_tissue", "Table 2 muscle/tissue range")
    add("trunk", "trunk", "trunk", "trunk block: disc modulus to 2x muscle")
    return out


def model_rows(arm: ReducedArm, mod: Modification, n: int = 2000) -> dict[str, list[float]]:
    """Resonances per measured channel of the reduced arm under ``mod`` (the experiment's peak rule)."""
    f = np.geomspace(*BAND_HZ, n)
    T = arm.transmissibility(mod, f)
    out: dict[str, list[float]] = {}
    for i, ch in enumerate(CHANNEL_PROBES):
        loc, ax = channel_parts(ch)
        out[channel_name(loc, ax)] = [r["frequency_hz"] for r in resonances(TransmissibilityCurve(
            f, T[:, i], np.ones(f.size), ch))]
    return out


def table4_subset(locations) -> dict[str, list[tuple[float, float]]]:
    return {g: v for g, v in table4_ranges().items() if channel_parts(g)[0] in locations}


def fit_score(rows: dict[str, list[float]], fit) -> int:
    """Matched count on a fit set: ``table5_measured``, ``table5_oma``, ``table4:<loc>+<loc>``, or a mapping
    ``location.axis -> measured ranges`` of the caller's own."""
    if not isinstance(fit, str):
        return sum(match_count(rows.get(g, []), r) for g, r in fit.items())
    if fit.startswith("table5"):
        column = "measured_transmissibility_hz" if fit == "table5_measured" else "oma_arma_hz"
        return match_count(merge_close([f for v in rows.values() for f in v]), table5_column(column))
    ranges = table4_subset(fit.split(":")[1].split("+"))
    return sum(match_count(rows.get(g, []), r) for g, r in ranges.items())


@dataclass
class Step:
    """One loop step: the candidate chosen, its factor, the fit-set score and the log posterior gain."""

    candidate: str
    region: str
    factor: float
    fit_matched: int
    gain: float
    accepted: bool
    scans: dict = field(default_factory=dict)


def fit_candidate(arm, base: Modification, c: Candidate, fit, current: int) -> tuple[float, int, float]:
    """The MAP factor of one candidate on top of ``base``: (factor, fit-set matches, log posterior gain)."""
    best = (1.0, current, 0.0)
    for fac in np.geomspace(c.low, c.high, N_GRID):
        E = dict(base.E_factor)
        E[c.region] = E.get(c.region, 1.0) * fac
        m = fit_score(model_rows(arm, Modification(E_factor=E, rho_factor=base.rho_factor)), fit)
        gain = (m - current) - np.log(fac) ** 2 / (2 * c.prior_sd**2)
        if gain > best[2]:
            best = (float(fac), m, float(gain))
    return best


def closed_loop(arm: ReducedArm, fit, *, max_steps: int = 4, progress=None) -> tuple[Modification,
                                                                                                   list[Step]]:
    """Greedy steps while the evidence rule accepts one (module docstring); returns the final modification."""
    mod = Modification()
    current = fit_score(model_rows(arm, mod), fit)
    steps: list[Step] = []
    used: set[str] = set()
    for _ in range(max_steps):
        trials = []
        for c in candidates(arm.regions, arm.E0):
            if c.name in used:
                continue
            fac, m, gain = fit_candidate(arm, mod, c, fit, current)
            trials.append((gain, c, fac, m))
            if progress is not None:
                progress(c.name)
        gain, c, fac, m = max(trials, key=lambda t: t[0])
        ok = gain >= EVIDENCE
        steps.append(Step(c.name, c.region, fac, m, gain, ok, {t[1].name: round(t[0], 2) for t in trials}))
        if not ok:
            break
        used.add(c.name)
        E = dict(mod.E_factor)
        E[c.region] = E.get(c.region, 1.0) * fac
        mod, current = Modification(E_factor=E), m
    return mod, steps


#: (name, fit set, score set): the out-of-sample protocols of the report.
SPLITS = (("table5_to_table4", "table5_measured", "table4"),
          *((f"loo_{loc}", "table4:" + "+".join(x for x in LOCATIONS if x != loc), f"table4:{loc}")
            for loc in LOCATIONS))
