"""The biodynamic protocol: the FE arm with the hand-handle interface fitted on one data set and scored on the
others — ISO 10068's driving-point impedance on three axes and the first paper's Table 4 — and the file of the
chosen set.

The variants, side by side (:func:`cross_validation`):

- the bonded palm, the closed loop's structure (its leave-one-out variants were fitted on Table 4; their damping
  floor below 12 Hz is left out here, a driving point has no modes to floor): scored on ISO 10068;
- fitted on ISO z_h + y_h (x_h through the radial interface): scored on ISO x_h and on Table 4;
- fitted on ISO's three axes (x_h its own interface): scored on Table 4;
- ``biodynamic``, fitted jointly (:func:`joint_fit`): the one set the project ships.

Each parameter is read from the data that measure it. ISO 10068's mean curve is a population's
(:mod:`handarm.analysis.fidelity.population`): its smoothness measures the tissue loss and the population's spread
together, which the mean alone cannot tell apart. The spread is set by ISO's range widths (:data:`POPULATION_SD`,
checked by :func:`spread_check`); the interfaces by ISO's mean; the soft tissue's loss factor, a property of each
person, by the resonances measured in each person (Table 4).

Library: :mod:`handarm.analysis.fidelity.impedance` (the structure, the residuals, the least squares).
"""

from __future__ import annotations

import dataclasses
import functools
import json
from dataclasses import dataclass

import numpy as np

from handarm.analysis.fidelity.impedance import (
    AXES,
    Arms,
    BiodynamicSet,
    fit_impedance,
    impedance_scores,
    parameter_rows,
    transmissibility_rows,
)
from handarm.core.errors import ParameterError

#: The joint variant's name: its file ``results/fidelity/biodynamic.toml`` and its resonances'
#: folder ``results/transmissibility/model/biodynamic/`` (which the fidelity step keeps).
NAME = "biodynamic"
#: The loss grid of the soft tissue's loss factor: the interfaces fitted on ISO 10068 at each point; ISO's own
#: choice (the ISO variants) is taken over all of it, over the fit's range 0-0.6.
JOINT_ETA = (0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.45, 0.6)
#: The loss factors the shipped set may take: soft tissue's documented range, about 0.1-0.3 (``docs/assumptions.md``;
#: a plausible-parameter rule, the joint choice's only restriction).
TISSUE_ETA = (0.1, 0.3)
#: The spread of ``ln s`` of the population ISO 10068 averages: where the members' scatter matches ISO's range
#: widths best (the spread check's minimum at 0.2 over 0.1-0.25 on this arm, every loss factor of the grid but
#: 0.6, measured when the structure was added; :func:`spread_check` reports it for the shipped set). One study's
#: six subjects spread less (Table 4's ranges, read as six draws: 0.08 median), as expected of a pool of studies,
#: grips and handles.
POPULATION_SD = 0.2
#: The spreads :func:`spread_check` compares.
SPREAD_GRID = (0.0, 0.1, 0.15, 0.2, 0.25)


@dataclass
class VariantScore:
    """One variant's scores: ISO 10068 per axis, Table 4 at the extended arm, what it was fitted to."""

    name: str
    fitted_to: str
    bset: BiodynamicSet | None
    iso: dict[str, dict]
    table4: dict
    chi2: float | None = None
    rows: list[dict] = dataclasses.field(default_factory=list, repr=False)
    #: the ISO 10068 axes it was fitted on (the others held out)
    fitted_axes: tuple[str, ...] = ()

    def as_dict(self) -> dict:
        return {"name": self.name, "fitted_to": self.fitted_to, "fitted_axes": list(self.fitted_axes),
                "set": self.bset.as_dict() if self.bset else None, "iso": self.iso, "table4": self.table4,
                "chi2_iso": self.chi2}


def score_variant(arms: Arms, name: str, fitted_to: str, bset: BiodynamicSet | None,
                  chi2: float | None = None, fitted_axes: tuple[str, ...] = ()) -> VariantScore:
    """Score a set (``None``: the bonded palm) on ISO 10068's three axes and on Table 4."""
    from handarm.analysis.fidelity.tables import table4_score

    rows = transmissibility_rows(arms, bset)
    return VariantScore(name, fitted_to, bset, impedance_scores(arms, bset), table4_score(rows).as_dict(), chi2, rows,
                        fitted_axes)


#: What the joint variant was fitted to, as its rows and file say.
JOINT_FITTED_TO = "ISO 10068 x_h, y_h, z_h (mean, range widths) + Table 4 (loss factor)"


def iso_start(eta: float = 0.2) -> BiodynamicSet:
    """Where every ISO fit starts: the loss factor ``eta`` and the population of :data:`POPULATION_SD`."""
    return BiodynamicSet(eta_soft=eta, population_sd=POPULATION_SD)


def loss_grid(arms: Arms, axes: tuple[str, ...] = AXES, progress: bool = False) -> list:
    """The interfaces fitted on ISO's ``axes`` (x_h its own interface when fitted) at each loss factor of
    :data:`JOINT_ETA`: the fits every variant is chosen from. The loss factor is held at each point rather than
    fitted with the rest: a free loss factor makes every step of the least squares solve the arm again."""
    from tqdm import tqdm

    return [fit_impedance(arms, axes, own_normal="x" in axes, eta_fixed=eta, start=iso_start(eta))
            for eta in tqdm(JOINT_ETA, desc=f"ISO {'+'.join(axes)} fits", unit="loss factor",
                            disable=not progress)]


def iso_choice(fits: list):
    """ISO's own choice on a loss grid: the lowest chi-square."""
    return min(fits, key=lambda fit: fit.chi2)


def joint_fit(arms: Arms, progress: bool = False, fits: list | None = None) -> tuple[VariantScore, list[dict]]:
    """ISO 10068 (three axes, x_h its own interface, the population of :data:`POPULATION_SD`) and Table 4
    together (module docstring): at each loss factor of :data:`JOINT_ETA` the interfaces are fitted on ISO by least
    squares (:func:`loss_grid`, or ``fits``) and the subject's transmissibility scored on Table 4; the loss factor
    with the most matched resonances among those in soft tissue's range (:data:`TISSUE_ETA`) is chosen (the closed
    loop's likelihood, :mod:`handarm.analysis.fidelity.loop`), a tie going to the lower ISO chi-square."""
    from handarm.analysis.fidelity.tables import table4_score

    grid, best = [], None
    for fit in fits or loss_grid(arms, progress=progress):
        t4 = table4_score(transmissibility_rows(arms, fit.bset), n_random=200)
        eligible = TISSUE_ETA[0] <= fit.bset.eta_soft <= TISSUE_ETA[1]
        grid.append({"eta_soft": fit.bset.eta_soft, "radial_stiffness": fit.bset.radial.stiffness,
                     "chi2_iso": fit.chi2, "table4_matched": t4.matched, "table4_n_model": t4.n_model,
                     "table4_p_chance": t4.p_chance, "eligible": eligible})
        if eligible and (best is None or (t4.matched, -fit.chi2) > best[0]):
            best = ((t4.matched, -fit.chi2), fit)
    if best is None:
        raise ParameterError("JOINT_ETA", f"no loss factor of the grid lies in soft tissue's range {TISSUE_ETA}")
    fit = best[1]
    return score_variant(arms, NAME, JOINT_FITTED_TO, fit.bset, fit.chi2, AXES), grid


def spread_check(arms: Arms, chosen: VariantScore) -> list[dict]:
    """Per spread of :data:`SPREAD_GRID` (the chosen loss factor held, the interfaces fitted on ISO's mean
    again): the mean's chi-square and the members' scatter against ISO's range widths
    (:func:`~handarm.analysis.fidelity.population.spread_chi2`, summed over the axes; the subject alone has none)."""
    from handarm.analysis.biodynamics import iso10068_reference
    from handarm.analysis.fidelity.population import spread, spread_chi2

    rows = []
    for sd in SPREAD_GRID:
        bset, chi2 = chosen.bset, chosen.chi2
        if sd != bset.population_sd:
            fit = fit_impedance(arms, AXES, own_normal=True, eta_fixed=bset.eta_soft,
                                start=dataclasses.replace(bset, population_sd=sd))
            bset, chi2 = fit.bset, fit.chi2
        widths = 0.0
        for a in AXES:
            ref = iso10068_reference(a)
            subject = functools.partial(arms.impedance, a, bset=bset.subject)
            widths += spread_chi2(*spread(ref.frequency_hz, subject, sd), ref)
        rows.append({"population_sd": sd, "chi2_mean": chi2, "chi2_widths": widths,
                     "chosen": sd == chosen.bset.population_sd})
    return rows


#: The evidence a structure element needs: the closed loop's rule (a log-likelihood gain of 2, a Bayes factor of
#: e^2), here after a BIC penalty of ``ln(n) / 2`` per parameter (Schwarz 1978; n the residuals).
EVIDENCE = 2.0


def structure_evidence(arms: Arms, chosen: VariantScore, fits: list) -> list[dict]:
    """Does ISO 10068 ask for each element of the chosen structure? Each is removed in turn (the rest fitted again on
    ISO's three axes, the chosen loss factor held) and its gain ``(chi2_without - chi2_with) / 2 -
    (k_removed / 2) ln n`` set against :data:`EVIDENCE`; ``chi2_with`` is the better of the chosen fit and the full
    structure fitted again from the nested fit's set. The loss factor's row asks ISO alone, on the loss grid
    ``fits`` (:func:`loss_grid`): no loss against the loss ISO chooses itself, beside the grid that asks Table 4."""
    b = chosen.bset
    held = {"eta_fixed": b.eta_soft, "start": b}
    fingers = {f"{s}.finger_mass": 0.0 for s in ("radial", "axial", "normal")}
    nested = {
        "the fingers' path (3 interfaces x mass, spring, dashpot)": (9, fit_impedance(
            arms, AXES, own_normal=True, fixed=fingers, **held)),
        "x_h's own interface (x_h takes z_h's)": (6, fit_impedance(arms, AXES, eta_fixed=b.eta_soft,
                                                                 start=dataclasses.replace(b, normal=None))),
        "the population ISO averages (its curve a mean over people)": (1, fit_impedance(
            arms, AXES, own_normal=True, eta_fixed=b.eta_soft, start=b.subject)),
    }
    rows = []

    def row(what, k, without, with_chi2, n):
        gain = (without - with_chi2) / 2 - k / 2 * np.log(n)
        rows.append({"element": what, "parameters": k, "chi2_without": without, "chi2_with": with_chi2,
                     "gain": float(gain), "asked_for": bool(gain >= EVIDENCE)})

    for what, (k, fit) in nested.items():
        # the nested fit's set is a point of the full structure: the full fit started there too, the better kept
        # (least squares is local: a nested fit can land lower than the full one's first optimum)
        start = dataclasses.replace(fit.bset, eta_soft=b.eta_soft, population_sd=b.population_sd,
                                    normal=fit.bset.normal or fit.bset.radial)
        again = fit_impedance(arms, AXES, own_normal=True, eta_fixed=b.eta_soft, start=start).chi2
        row(what, k, fit.chi2, min(chosen.chi2, again), fit.n_residuals)
    no_loss = min(fits, key=lambda f: f.bset.eta_soft)  # the grid's first point, 0
    row("the soft tissue's hysteretic loss (ISO's own choice on the grid)", 1, no_loss.chi2,
        iso_choice(fits).chi2, no_loss.n_residuals)
    return rows


def cross_validation(arms: Arms, progress: bool = False, *, checks: bool = True) -> dict:
    """The variants side by side (module docstring): the bonded palm (the closed loop's structure, fitted on
    Table 4), fitted on ISO z_h + y_h (x_h and Table 4 held out), on ISO's three axes (Table 4 held out), and
    jointly (:func:`joint_fit`), each ISO variant at ISO's own choice of the loss on the grid; with ``checks``, the
    structure's evidence, the population's spread check, the joint set's subject alone and its interface
    parameters against their documented ranges (:func:`~handarm.analysis.fidelity.impedance.parameter_rows`)."""
    zy = iso_choice(loss_grid(arms, ("z", "y"), progress))
    fits = loss_grid(arms, progress=progress)
    xyz = iso_choice(fits)
    joint, grid = joint_fit(arms, progress, fits)
    variants = [score_variant(arms, "bonded palm", "Table 4 (the closed loop's leave-one-out structure)", None),
                score_variant(arms, "iso_zy", "ISO 10068 z_h + y_h", zy.bset, zy.chi2, zy.fitted_on),
                score_variant(arms, "iso_xyz", "ISO 10068 x_h, y_h, z_h", xyz.bset, xyz.chi2, xyz.fitted_on), joint]
    out = {"variants": variants, "joint_grid": grid}
    if checks:
        out |= {"evidence": structure_evidence(arms, joint, fits), "spread": spread_check(arms, joint),
                "subject": impedance_scores(arms, joint.bset.subject), "bounds": parameter_rows(joint.bset)}
    return out


def biodynamic_toml(name: str, params, bset: BiodynamicSet, *, mesh_size: float, fitted_to: str, note: str) -> str:
    """The file of a biodynamic set: the FE arm's parameters (as a parameter file), the mesh it was fitted on, and
    the loss factor and interfaces (``[biodynamic]``; read by :func:`load_biodynamic`)."""
    def table(head: str, d: dict) -> list[str]:
        return [f"[{head}]", *(f"{k} = {v!r}" for k, v in d.items()), ""]

    d = bset.as_dict()
    lines = [f"# {note}", "", "[biodynamic]", f"fitted_to = {json.dumps(fitted_to)}",  # a TOML basic string
             f"mesh_size = {mesh_size!r}", f"eta_soft = {d['eta_soft']!r}",
             f"population_sd = {d['population_sd']!r}", ""]
    for slot in ("radial", "axial", "normal"):
        if slot in d:
            lines += table(f"biodynamic.{slot}", d[slot])
    return params.to_toml().replace(f'name = "{params.name}"', f'name = "{name}"', 1) + "\n" + "\n".join(lines)


def load_biodynamic(path) -> tuple[object, BiodynamicSet, float]:
    """``(parameters, set, mesh size)`` of a biodynamic set's file; a bad entry names the file."""
    from pathlib import Path

    from handarm.core.errors import DataFileError
    from handarm.core.io import read_toml
    from handarm.fem.materials import parameters_of

    path = Path(path)
    data = read_toml(path, "biodynamic set file")
    b = data.get("biodynamic")
    if not isinstance(b, dict):
        raise DataFileError(path, "needs a [biodynamic] table")
    try:
        bset = BiodynamicSet.from_dict({k: v for k, v in b.items() if k not in ("fitted_to", "mesh_size")})
        mesh_size = float(b["mesh_size"])
    except (ParameterError, KeyError, TypeError, ValueError) as exc:
        raise DataFileError(path, f"[biodynamic]: {exc}") from None
    return parameters_of(data, path, extra=("biodynamic",)), bset, mesh_size
