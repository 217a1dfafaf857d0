"""The graded verdict of a diagnosis and the rule that ends its stepping (statistics:
:mod:`handarm.analysis.diagnosis`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from handarm.analysis.diagnosis.family import bench_check

if TYPE_CHECKING:
    from handarm.analysis.diagnosis.loop import Fit

#: "Mostly explained": the accepted effects remove at least this share of the model error in excess of noise
#: (``sqrt(max(chi2 / n - 1, 0))``), each with delta BIC above the evidence rule. The default of a family
#: without its own (``Family.mostly``, calibrated on blind studies: the glove family's 0.5 and the FE family's
#: 0.8, see their modules); ``results/diagnosis/study.json`` reports every case's grade.
MOSTLY = 0.5
#: An accepted effect is claimed in a "mostly explained" verdict only if its own step removed this share of the
#: base model's excess error.
CLAIM_SHARE = 0.1
GRADES = ("explained", "mostly_explained", "unexplained", "no_effect")


def excess(fit: Fit, n_data: int) -> float:
    """The model error in excess of noise, in units of the noise: ``sqrt(max(chi2 / n - 1, 0))``."""
    return float(np.sqrt(max(fit.chi2 / n_data - 1.0, 0.0)))


def settled(excesses: list[float]) -> bool:
    """Whether further steps can no longer change the verdict's claims.

    ``excesses``: the error in excess of noise (:func:`excess`) of the base fit and after each accepted effect.
    The claimed set is frozen when the last step removed less than :data:`CLAIM_SHARE` of the base excess (claims
    are a run of such steps from the first, :func:`verdict`) or what is left is less than that share (no later
    step can remove it). A frozen verdict changes only if later steps take the residual all the way to noise; the
    loop gives that up when what is left is more than the last step removed (steps shrink: in the blind studies
    the steps after a frozen claim removed 1-3 % each). Saves the costliest steps, those that only absorb a
    model-form mismatch.
    """
    if len(excesses) < 2 or excesses[0] <= 0:
        return False
    e0, left, last = excesses[0], excesses[-1], excesses[-2] - excesses[-1]
    frozen = last < CLAIM_SHARE * e0 or left < CLAIM_SHARE * e0
    return bool(frozen and left > last)


def _described(claims: list[dict]) -> tuple[list[dict], str]:
    """The claims with their bench check (a fault in the measurement's description, not in the arm) and the
    sentence the verdict adds for them."""
    checks = [bench_check(c) for c in claims]
    out = [{**c, "bench_check": b} if b else c for c, b in zip(claims, checks)]
    named = [b for b in checks if b]
    return out, ("; a fault in the measurement's description, not in the arm: " + "; ".join(named)) if named else ""


def verdict(family, fits: list[Fit], accepted, steps, alpha, n_data: int,
             mostly: float = MOSTLY) -> tuple[list[dict], str, bool, str, Fit]:
    """The graded verdict (``fits``: the base fit, then the fit after each accepted effect).

    ``explained``: the residual after the accepted effects passes the noise test. ``mostly_explained``: the first
    ``k`` accepted effects, each removing at least :data:`CLAIM_SHARE` of the base model's error in excess of
    noise, remove at least ``mostly`` of it together; those ``k`` are claimed and what is left is stated (effects
    after them that remove less are what absorbs a form mismatch, not claimed). Else ``unexplained``, or
    ``no_effect`` when the base model's residual is noise. Returns the claims, the text, whether the residual is
    explained, the grade and the fit the claims come from.
    """
    base, current = fits[0], fits[-1]
    names = " + ".join(c.label for c in accepted)
    if accepted and current.p_noise >= alpha:
        claims, bench = _described(current.physical(family))
        return claims, (f"explained: the residual is traced to {names}; what is left passes the noise test "
                        f"(p = {current.p_noise:.2f}){bench}"), True, "explained", current
    if not accepted and base.p_noise >= alpha:
        return [], f"no effect: the base model's residual is what noise explains (p = {base.p_noise:.2f})", True, \
            "no_effect", base
    e0 = excess(base, n_data)
    k = 0
    while k < len(accepted) and e0 > 0 and (excess(fits[k], n_data) - excess(fits[k + 1], n_data)) / e0 >= CLAIM_SHARE:
        k += 1
    if k and 1.0 - excess(fits[k], n_data) / e0 >= mostly:
        fit, e1 = fits[k], excess(fits[k], n_data)
        claimed = " + ".join(c.label for c in accepted[:k])
        rest = f"; the later steps ({', '.join(c.label for c in accepted[k:])}) remove less and are not claimed" \
            if k < len(accepted) else ""
        claims, bench = _described(fit.physical(family))
        return claims, (
            f"mostly explained: {claimed} removes {100 * (1 - e1 / e0):.0f} % of the error in excess of noise "
            f"({e0:.1f} -> {e1:.1f} noise sds); what is left ({e1:.1f} noise sds, residual p = {fit.p_noise:.2g}) "
            f"is a model-form mismatch or an effect outside the library{rest}{bench}"), False, "mostly_explained", fit
    tried = ", ".join(s["candidate"] for s in steps) or "none"
    return [], ("unexplained: no library candidate brings the residual down to the noise level "
                f"(best tried: {tried}; p = {current.p_noise:.2g} after); no effect is attributed"), False, \
        "unexplained", base
