"""The closed loop on the measured resonance tables: residual -> the effect that best explains it -> add it -> score
on data it was not fitted to -> repeat while the evidence supports a further step.

The first paper's measurements reach this project only as resonance lists (Table 4's ranges per location and
axis, Table 5's measured and OMA columns), so the loop works on those:

- **Candidates** (:func:`~handarm.analysis.fidelity.candidates.candidates`): one parameter each, the library of
  :mod:`handarm.analysis.fidelity.candidates` (each effect, its range and its source).
- **Fit** (:func:`fit_candidate`): a scan of the parameter over a log grid spanning the range, scored by a maximum
  a posteriori rule: ``matched(fit set) + ln prior``. The prior is log-normal about the current value (a
  modulus) or the range's geometric middle (a mass), with a standard deviation of a quarter of the documented
  log-range (the range is then +-2 sd): a change the range calls large costs ``(ln f)^2 / (2 sd^2)`` matches.
  Each extra matched resonance counts as a likelihood ratio of e (the score is a count; this is its
  Poisson-like weight).
- **Structures**: the loop runs from each starting structure a caller gives (the palm clamped in the handle, or
  on the compliant contact); the fit set's log posterior (:func:`log_posterior`) picks one, never the held-out
  score, and an alternative replaces the reference structure only when it is higher by :data:`EVIDENCE`.
- **Rebased steps** (``rebase``, optional): after an accepted modulus step the loop goes on from the reduced
  arm solved again at the accepted moduli (:meth:`~handarm.fem.reduced.ReducedArm.rebased`) and scores the
  accepted model there: a reduced arm is exact at its basis and first-order away from it (1.7e-5 at a joint
  band 2.4x stiffer, 1e-3 at 11x, measured against the rebased arm). Each rebase is a basis solve, costly where
  a step softens the model a lot (more modes below the basis cut-off).
- **Evidence rule** (:data:`EVIDENCE`): a step is accepted only when its log posterior gain is at least 2 (a
  Bayes factor of e^2 = 7.4, "positive" to "strong" on Kass & Raftery's 1995 scale). The rule sees only the fit
  set; the held-out score is reported, never used.
- **Fit and score sets** (:data:`SPLITS`): fit on Table 5's OMA-ARMA column (natural frequencies identified
  from the measured responses by another method) and score on Table 4's transmissibility resonances; and leave
  one location out: fit on two sensor locations' Table 4 ranges, score on the third's (the three held-out scores
  pooled are a cross-validated score of the loop on all of Table 4). Table 5's measured column is no fit or score
  set of its own against Table 4: each of its values is one Table 4 row's mean
  (:func:`handarm.core.reference.table5_sources`), so it is scored out of sample by the same two protocols: the OMA
  fit, and each value against the leave-one-out variant that did not see its location.

Each accepted step is a :class:`~handarm.fem.variant.Variant`, a file the fidelity step reads back.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from handarm.analysis.fidelity.candidates import DAMPING_KINDS, LOCATIONS, MOUNTED, Candidate
from handarm.analysis.fidelity.candidates import library as candidate_library
from handarm.analysis.fidelity.tables import BAND_HZ, table4_ranges
from handarm.analysis.measurement.transmissibility import TransmissibilityCurve, resonances
from handarm.analysis.resonances import merge_close
from handarm.analysis.scoring import match_count
from handarm.core.reference import table5_column
from handarm.fem.reduced import Modification, ReducedArm
from handarm.geometry.sensors import CHANNEL_PROBES, channel_name, channel_parts

#: The smallest log posterior gain that accepts a step (module docstring).
EVIDENCE = 2.0
#: Grid points per candidate scan (log-spaced over the documented range).
N_GRID = 13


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


def table5_of(name: str) -> str:
    """The Table 5 column a list name (``table5_measured``, ``table5_oma``) stands for."""
    return "measured_transmissibility_hz" if name == "table5_measured" else "oma_arma_hz"


def table4_of(name: str) -> dict[str, list[tuple[float, float]]]:
    """The Table 4 ranges a list name (``table4``, ``table4:<loc>+<loc>``) stands for, per location and axis."""
    return table4_ranges() if name == "table4" else table4_subset(name.split(":")[1].split("+"))


def fit_score(rows: dict[str, list[float]], fit) -> int:
    """Matched count on a fit set: ``table5_measured``, ``table5_oma``, ``table4:<loc>+<loc>``, or a mapping
    ``location.axis -> measured ranges`` of the caller's own."""
    if not isinstance(fit, str):
        return sum(match_count(rows.get(g, []), r) for g, r in fit.items())
    if fit.startswith("table5"):
        return match_count(merge_close([f for v in rows.values() for f in v]), table5_column(table5_of(fit)))
    ranges = table4_of(fit)
    return sum(match_count(rows.get(g, []), r) for g, r in ranges.items())


@dataclass
class Step:
    """One loop step: the candidate chosen, its value (a factor, or kg), the fit-set score and the log posterior
    gain."""

    candidate: str
    target: str
    value: float
    fit_matched: int
    gain: float
    accepted: bool
    scans: dict = field(default_factory=dict)
    #: with a rebased loop, the fit-set score of the accepted model on the arm rebased there (exact)
    fit_confirmed: int | None = None


def cached_rows(arm: ReducedArm, mod: Modification, cache: dict | None) -> dict[str, list[float]]:
    """:func:`model_rows` through ``cache`` (keyed by :meth:`~handarm.fem.reduced.Modification.key`): loops on several
    fit sets from one start evaluate the same modifications."""
    if cache is None:
        return model_rows(arm, mod)
    key = mod.key()
    if key not in cache:
        cache[key] = model_rows(arm, mod)
    return cache[key]


def fit_candidate(arm, base: Modification, c: Candidate, fit, current: int,
                  cache: dict | None = None) -> tuple[float, int, float]:
    """The MAP value of one candidate on top of ``base``: (value, fit-set matches, log posterior gain). The scan
    runs on one BLAS thread: a reduced arm's dense eigenproblem of a few hundred unknowns is faster there than on
    two (14 against 36 ms per eigensolution on this 2-core machine, where two BLAS libraries' pools compete)."""
    from threadpoolctl import threadpool_limits

    best = (c.centre, current, 0.0 if c.kind == "modulus" else -np.inf)
    with threadpool_limits(limits=1):
        for value in np.geomspace(c.low, c.high, N_GRID):
            m = fit_score(cached_rows(arm, c.apply(base, value), cache), fit)
            gain = (m - current) + c.log_prior(value)
            if gain > best[2]:
                best = (float(value), m, float(gain))
    return best


class Loop(NamedTuple):
    """A closed loop's result: the final modification (relative to the arm it started on), its steps, the reduced
    arm it ended on (the start, or one rebased at its accepted moduli) and the final modification relative to
    that arm."""

    mod: Modification
    steps: list[Step]
    arm: ReducedArm
    arm_mod: Modification

    def rows(self) -> dict[str, list[float]]:
        """The final model's resonances per channel on the arm the loop ended on."""
        return model_rows(self.arm, self.arm_mod)


def closed_loop(arm: ReducedArm, fit, *, max_steps: int = 4, progress=None,
                cache: dict | None = None, rebase: bool = False) -> Loop:
    """Greedy steps while the evidence rule accepts one (module docstring). ``cache``: a dict shared by loops on
    the same arm (:func:`cached_rows`). ``rebase``: after each accepted modulus step, go on from the arm rebased
    at the accepted moduli (:meth:`~handarm.fem.reduced.ReducedArm.rebased`): the next steps are then scanned
    where the reduced arm is exact, not first-order far from its basis (one basis solve per such step)."""
    mod = cur_mod = Modification()
    cur = arm
    current = fit_score(cached_rows(cur, cur_mod, cache), fit)
    steps: list[Step] = []
    used: set[str] = set()
    for _ in range(max_steps):
        library = {c.name: c for c in candidate_library(cur)}  # ranges: current moduli
        trials = []
        for c in library.values():
            if c.name in used:
                continue
            value, m, gain = fit_candidate(cur, cur_mod, c, fit, current, cache if cur is arm else None)
            trials.append((gain, c, value, m))
            if progress is not None:
                progress(c.name)
        gain, c, value, m = max(trials, key=lambda t: t[0])
        ok = gain >= EVIDENCE
        steps.append(Step(c.name, c.target, value, m, gain, ok, {t[1].name: round(t[0], 2) for t in trials}))
        if not ok:
            break
        used.add(c.name)
        mod, cur_mod, current = c.apply(mod, value), c.apply(cur_mod, value), m
        if rebase and c.kind == "modulus":
            cur, cur_mod = arm.rebased(mod.E_factor), dataclasses.replace(mod, E_factor={})
            current = steps[-1].fit_confirmed = fit_score(model_rows(cur, cur_mod), fit)  # scored where exact
    return Loop(mod, steps, cur, cur_mod)


def log_posterior(steps: list[Step], start: int) -> float:
    """The fit set's log posterior of a loop's final model relative to a score of ``start`` matches (the
    accepted steps' gains added to the start's advantage): what compares two starting structures. A step scored
    again on a rebased arm (``fit_confirmed``) counts with that score."""
    return sum(s.gain + (s.fit_confirmed - s.fit_matched if s.fit_confirmed is not None else 0)
               for s in steps if s.accepted) + start


def identifiability(arm: ReducedArm, n_modes: int = 20, slack: float = 0.05) -> list[dict]:
    """How far each candidate can move the first ``n_modes`` natural frequencies over its range: the largest
    relative shift at either end. Below ``slack`` (the 5 % matching slack of :mod:`handarm.analysis.scoring`) no
    resonance can leave or reach a measured partner, so no resonance table can identify the candidate. A sensor
    mount, the tissue under it or a wobbling mass adds a resonance of its own that moves over its whole range
    (``high / low - 1``; the fingers' resonances move as the square root of their springs' factor); a damping
    ratio moves no natural frequency but decides which slow modes show a peak
    (``max_shift`` None; identifiable when the resonance lists at the two ends differ)."""
    f0 = arm.modes(Modification())[0][:n_modes]
    out = []
    for c in candidate_library(arm):
        if c.kind in DAMPING_KINDS:
            lo, hi = (model_rows(arm, c.apply(Modification(), v)) for v in (c.low, c.high))
            out.append({"candidate": c.name, "low": c.low, "high": c.high, "kind": c.kind, "max_shift": None,
                        "identifiable": sum(map(len, lo.values())) != sum(map(len, hi.values()))})
            continue
        shift = _own_resonance_shift(c)
        if shift is None:
            shift = max(float(np.max(np.abs(arm.modes(c.apply(Modification(), v))[0][:n_modes] / f0 - 1)))
                        for v in (c.low, c.high))
        out.append({"candidate": c.name, "low": c.low, "high": c.high, "kind": c.kind, "max_shift": shift,
                    "identifiable": shift > slack})
    return out


def _own_resonance_shift(c: Candidate) -> float | None:
    """How far a candidate that adds a resonance of its own moves it over its range (``None`` for the others): a
    mount's, tissue's or wobbling mass's frequency is the parameter; the fingers' goes as its square root."""
    if c.kind in (*MOUNTED, "wobble"):
        return c.high / c.low - 1
    return float(np.sqrt(c.high / c.low)) - 1 if c.kind == "fingers" else None


#: (name, fit set, score set): the out-of-sample protocols of the report.
SPLITS = (("oma_to_table4", "table5_oma", "table4"),
          *((f"loo_{loc}", "table4:" + "+".join(x for x in LOCATIONS if x != loc), f"table4:{loc}")
            for loc in LOCATIONS))
