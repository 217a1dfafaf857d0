"""What a diagnosis that stops short asks for next.

When no candidate of a library moves the model onto the measured resonances it leaves without a partner, the
missing effect is one the library does not hold: a resonance the model has no structure for. Which structure?
A model that has more of it answers by its own modes: a measured resonance that falls on one of that model's
modes (within a tolerance) points at the part of the body that mode moves.

The FE arm is compared with the second source paper's lumped hand-arm model (Ji, the glove-hand-arm model,
bare hand, :func:`handarm.fem.glove_arm.hand_arm_modes`): its palm, forearm and finger masses move along z_h on
the wrist, elbow and skin springs, motions that the 2D arm's continuous bone and tissue do not have at those
frequencies. Its posture (elbow at 90 deg) and subjects are not the first paper's, so a coincidence within the
tolerance is a pointer to the next structural candidate, not a fit.

A few modes with a 10 % slack cover much of a decade, so coincidences come cheap: :func:`next_step` says how many
of the values a reference list of the same modes would catch by chance, each value drawn log-uniformly over the
band (:data:`handarm.analysis.scoring.BAND_HZ`, a range keeping its log-width), and the probability that chance
catches at least as many (exact, from each value's own probability).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from handarm.analysis.diagnosis.frequencies import PAIRING_TOL
from handarm.analysis.scoring import BAND_HZ
from handarm.core.errors import ParameterError

#: Relative slack between a measured resonance and a reference mode: the frequency diagnosis's pairing slack.
TOLERANCE = PAIRING_TOL
#: The reference model by default, in words.
REFERENCE_NAME = "the second paper's bare-hand model"
#: The next step when the reference is no pointer either: structure neither source paper's model has. The first
#: paper's arm is a 2D plane-stress model in the z_h-y_h plane (its ANSYS x and y are z_h and y_h), so it has no
#: x_h bending and no forearm torsion, motions a real arm couples into its y_h and z_h sensors (the out-of-plane
#: slab, :mod:`handarm.fem.plate`); soft tissue vibrates on the bone at 10-50 Hz (Wakeling & Nigg 2001, J Appl
#: Physiol 90:412, the leg; the closed loop's ``tissue`` and ``wobble`` candidates); the fingers close a second path
#: from the handle to the palm (:mod:`handarm.fem.finger`). The closed loop's report on the measured tables tests
#: each and says whether the evidence asks for it (``results/fidelity/loop.md``); a 3D arm (round bones in muscle,
#: the radius and ulna side by side) is the one this project does not build.
OUTSIDE_BOTH = ("structure neither paper's model has: out-of-plane motion, which a 2D arm in the z_h-y_h plane "
                "lacks (x_h bending, forearm torsion: `handarm.fem.plate`), soft tissue vibrating on the bone "
                "(the closed loop's `tissue@` and `wobble@` candidates) or the fingers around the handle "
                "(`fingers`), each tested on the measured tables in `results/fidelity/loop.md`, which says whether "
                "the evidence asks for it; else a 3D arm (round bones in muscle, the radius and ulna side by side), "
                "which this project does not build")


def reference_modes() -> list[dict]:
    """The default reference: the second paper's bare-hand modes (:func:`handarm.fem.glove_arm.hand_arm_modes`)."""
    from handarm.fem.glove_arm import hand_arm_modes

    return hand_arm_modes()


def _bounds(v) -> tuple[float, float]:
    lo, hi = (float(v), float(v)) if isinstance(v, (int, float)) else (float(v[0]), float(v[1]))
    if not 0 < lo <= hi:
        raise ParameterError("unexplained", f"need frequencies or ranges low <= high in Hz, got {v!r}")
    return lo, hi


def chance_near(value, modes_hz: Sequence[float], tol: float, band: tuple[float, float] = BAND_HZ) -> float:
    """The probability that a value of ``value``'s log-width, placed log-uniformly in ``band``, has one of
    ``modes_hz`` within its slack: the measure of the union of ``ln low`` intervals that catch a mode."""
    lo, hi = _bounds(value)
    w = np.log(hi / lo)
    a, b = np.log(band[0]), np.log(band[1]) - w
    if b <= a:
        return 1.0
    iv = sorted((max(np.log(m) - np.log1p(tol) - w, a), min(np.log(m) - np.log1p(-tol), b)) for m in modes_hz)
    total, end = 0.0, a
    for x, y in iv:
        x = max(x, end)
        if y > x:
            total, end = total + y - x, y
    return float(total / (b - a))


def _at_least(q: Sequence[float], k: int) -> float:
    """P(at least ``k`` successes) of independent trials with probabilities ``q`` (Poisson-binomial, exact)."""
    dist = np.zeros(len(q) + 1)
    dist[0] = 1.0
    for qi in q:
        dist[1:] = dist[1:] * (1 - qi) + dist[:-1] * qi
        dist[0] *= 1 - qi
    return float(dist[k:].sum())


def next_step(unexplained: Sequence[float | tuple[float, float]], reference: Sequence[dict] | None = None,
              tol: float = TOLERANCE) -> dict:
    """Set the measured resonances a model leaves without a partner against a reference model's modes.

    Parameters
    ----------
    unexplained
        Measured resonances (Hz) or measured ranges ``(low, high)`` (Hz) without a partner.
    reference
        The reference model's modes: dicts with ``frequency_hz`` and ``label`` (what the mode moves); by default
        :func:`reference_modes`.
    tol
        A mode explains a value when it lies within ``[low (1 - tol), high (1 + tol)]``.

    Returns
    -------
    dict
        ``by_mode``: per reference mode that explains at least one value, its label, frequency and the values
        (in input order, each given to the nearest such mode); ``without_counterpart``: the values no mode is
        near; ``tolerance``; ``n_near``, ``chance_mean`` (values a same-mode list catches by chance) and
        ``p_chance`` (chance catches at least ``n_near``), ``chance_each`` (each value's probability of a mode
        near it by chance).
    """
    if not 0 < tol < 1:
        raise ParameterError("tol", f"must be a relative tolerance in (0, 1), got {tol!r}")
    reference = reference_modes() if reference is None else reference
    groups: dict[int, list] = {}
    alone = []
    for v in unexplained:
        lo, hi = _bounds(v)
        near = [(abs(m["frequency_hz"] - min(max(m["frequency_hz"], lo), hi)), i) for i, m in enumerate(reference)
                if lo * (1 - tol) <= m["frequency_hz"] <= hi * (1 + tol)]
        if near:
            groups.setdefault(min(near)[1], []).append(v)
        else:
            alone.append(v)
    by_mode = [{"label": reference[i]["label"], "frequency_hz": float(reference[i]["frequency_hz"]), "values": vals}
               for i, vals in sorted(groups.items(), key=lambda kv: reference[kv[0]]["frequency_hz"])]
    modes = [m["frequency_hz"] for m in reference]
    q = [chance_near(v, modes, tol) for v in unexplained]
    n_near = len(unexplained) - len(alone)
    return {"by_mode": by_mode, "without_counterpart": alone, "tolerance": tol, "n_near": n_near,
            "chance_mean": float(sum(q)), "p_chance": _at_least(q, n_near), "chance_each": q}


def next_step_by_group(unexplained: Mapping[str, Sequence[float | tuple[float, float]]],
                       reference: Mapping[str, Sequence[dict]], tol: float = TOLERANCE) -> dict:
    """:func:`next_step` group by group (a sensor location's unexplained values against the reference modes seen
    at that location), pooled: the same keys, the values near a mode and the chance level summed over groups,
    and the probability that chance catches at least as many (exact over every value's own probability). A group
    without reference modes catches nothing."""
    parts = [next_step(v, list(reference.get(g, ())), tol) for g, v in unexplained.items() if v]
    q = [x for part in parts for x in part["chance_each"]]
    n_near = sum(part["n_near"] for part in parts)
    return {"by_mode": sorted((m for part in parts for m in part["by_mode"]), key=lambda m: m["frequency_hz"]),
            "without_counterpart": [v for part in parts for v in part["without_counterpart"]], "tolerance": tol,
            "n_near": n_near, "chance_mean": float(sum(q)), "p_chance": _at_least(q, n_near), "chance_each": q}


def _hz(v) -> str:
    return f"{v:g}" if isinstance(v, (int, float)) else f"{v[0]:g}-{v[1]:g}"


def next_step_text(ns: dict, reference_name: str = REFERENCE_NAME, alpha: float = 0.05) -> str:
    """:func:`next_step` in a sentence: the reference model's modes the unexplained values fall on (the structure
    to add next) when they catch more than chance would (p below ``alpha``), else that they are no pointer."""
    tol = f"within {100 * ns['tolerance']:.0f} %"
    if not ns["by_mode"]:
        return f"no mode of {reference_name} lies near them ({tol}); the next step is {OUTSIDE_BOTH}"
    modes = "; ".join(f"the {m['label']} mode at {m['frequency_hz']:.0f} Hz ({', '.join(_hz(v) for v in m['values'])}"
                      " Hz)" for m in ns["by_mode"])
    odds = (f"{ns['n_near']} of {ns['n_near'] + len(ns['without_counterpart'])} near a mode ({tol}), against "
            f"{ns['chance_mean']:.1f} for values placed at random, p {ns['p_chance']:.2g}")
    if ns["p_chance"] >= alpha:
        return f"{reference_name}'s modes are no pointer: {odds} ({modes}); the next step is {OUTSIDE_BOTH}"
    alone = ns["without_counterpart"]
    return (f"add the structure behind {reference_name}'s {modes} ({odds})"
            + (f"; {', '.join(_hz(v) for v in alone)} Hz have no counterpart in it" if alone else ""))


def frequency_next_step(d, max_effects: int | None = None) -> dict | None:
    """The next step of a frequency diagnosis that leaves targets without a partner (None when it explains
    them): its unpartnered targets against the second paper's bare-hand modes, in a sentence (``text``).

    ``d``: a :class:`~handarm.analysis.diagnosis.loop.Diagnosis` of frequencies (``unpartnered``, ``verdict``,
    ``steps``); ``max_effects``: the loop's step limit (default :data:`~handarm.analysis.diagnosis.loop.MAX_EFFECTS`).
    """
    if max_effects is None:
        from handarm.analysis.diagnosis.loop import MAX_EFFECTS as max_effects
    if not d.unpartnered or d.verdict.startswith("explained"):
        return None
    ns = next_step(d.unpartnered)
    last = d.steps[-1] if d.steps else None
    why = (f"the library's best further step, `{last['candidate']}`, lowers BIC by {last['delta_bic']:.1f} only"
           if last and not last["accepted"] else f"the loop stopped at its limit of {max_effects} effects")
    return ns | {"text": f"{len(d.unpartnered)} targets have no model partner within {100 * ns['tolerance']:.0f} % "
                         f"({', '.join(f'{v:g}' for v in d.unpartnered)} Hz) and {why}; "
                         f"{next_step_text(ns)}"}
