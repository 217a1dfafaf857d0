"""The biodynamic protocol: the FE arm with the hand-handle interface fitted on one data set and scored on the
others — ISO 10068's driving-point impedance on three axes and the first paper's Table 4 — and the file of the
chosen set.

The variants, side by side (:func:`cross_validation`):

- the bonded palm, the closed loop's structure (its leave-one-out variants were fitted on Table 4; their damping
  floor below 12 Hz is left out here, a driving point has no modes to floor): scored on ISO 10068;
- fitted on ISO z_h + y_h (x_h through the radial interface): scored on ISO x_h and on Table 4;
- fitted on ISO's three axes (x_h its own interface): scored on Table 4;
- ``biodynamic``, fitted jointly (:func:`joint_fit`): the one set the project ships.

Library: :mod:`handarm.analysis.fidelity.impedance` (the structure, the residuals, the least squares).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass

import numpy as np

from handarm.analysis.fidelity.impedance import (
    AXES,
    Arms,
    BiodynamicSet,
    fit_impedance,
    impedance_scores,
    transmissibility_rows,
)
from handarm.core.errors import ParameterError

#: The joint fit's grid: the soft tissue's loss factor and the z_h palm tissue's spring, the two parameters the
#: transmissibility depends on (the others are fitted on ISO 10068 at each point).
#: The joint variant's name: its file ``results/fidelity/biodynamic.toml`` and its resonances'
#: folder ``results/transmissibility/model/biodynamic/`` (which the fidelity step keeps).
NAME = "biodynamic"
JOINT_ETA = (0.1, 0.2, 0.3, 0.45, 0.6)
JOINT_STIFFNESS = tuple(float(k) for k in np.geomspace(4e3, 2.2e5, 7))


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


def joint_fit(arms: Arms, progress: bool = False) -> tuple[VariantScore, list[dict]]:
    """ISO 10068 (three axes, x_h its own interface) and Table 4 together: at each point of the grid
    (:data:`JOINT_ETA` x :data:`JOINT_STIFFNESS`) the other parameters are fitted on ISO by least squares, and the
    point with the highest joint log likelihood ``-chi2_ISO / 2 + matched(Table 4)`` is chosen (each matched
    resonance a likelihood ratio of e, the closed loop's weight, :mod:`handarm.analysis.fidelity.loop`)."""
    from tqdm import tqdm

    from handarm.analysis.fidelity.tables import table4_score

    grid, best = [], None
    points = [(e, k) for e in JOINT_ETA for k in JOINT_STIFFNESS]
    for eta, k in tqdm(points, desc="joint fit", unit="point", disable=not progress):
        fit = fit_impedance(arms, AXES, own_normal=True, eta_fixed=eta, fixed={"radial.stiffness": k})
        t4 = table4_score(transmissibility_rows(arms, fit.bset), n_random=200)
        logl = -fit.chi2 / 2 + t4.matched
        grid.append({"eta_soft": eta, "radial_stiffness": k, "chi2_iso": fit.chi2, "table4_matched": t4.matched,
                     "table4_n_model": t4.n_model, "log_likelihood": logl})
        if best is None or logl > best[0]:
            best = (logl, fit)
    fit = best[1]
    return score_variant(arms, NAME, "ISO 10068 x_h, y_h, z_h + Table 4 (joint)", fit.bset, fit.chi2,
                         AXES), grid


#: The evidence a structure element needs: the closed loop's rule (a log-likelihood gain of 2, a Bayes factor of
#: e^2), here after a BIC penalty of ``ln(n) / 2`` per parameter (Schwarz 1978; n the residuals).
EVIDENCE = 2.0


def structure_evidence(arms: Arms, chosen: VariantScore) -> list[dict]:
    """Does ISO 10068 ask for each element of the chosen structure? Each is removed in turn (the rest fitted again on
    ISO's three axes, the grid's loss factor and z_h spring held) and its gain ``(chi2_without - chi2_with) / 2 -
    (k_removed / 2) ln n`` set against :data:`EVIDENCE`; ``chi2_with`` is the better of the chosen fit and the full
    structure fitted again from the nested fit's set."""
    b = chosen.bset
    held = {"eta_fixed": b.eta_soft, "fixed": {"radial.stiffness": b.radial.stiffness}}
    without = {
        "the fingers' path (3 interfaces x mass, spring, dashpot)": (9, fit_impedance(
            arms, AXES, own_normal=True, **held | {"fixed": held["fixed"] | {f"{s}.finger_mass": 0.0 for s in (
                "radial", "axial", "normal")}})),
        "x_h's own interface (x_h takes z_h's)": (6, fit_impedance(arms, AXES, **held)),
        "the soft tissue's hysteretic loss": (1, fit_impedance(arms, AXES, own_normal=True, eta_fixed=0.0,
                                                             fixed=held["fixed"])),
    }
    rows = []
    for what, (k, fit) in without.items():
        # the nested fit's set is a point of the full structure: the full fit started there too, the better kept
        # (least squares is local: a nested fit can land lower than the full one's first optimum)
        start = dataclasses.replace(fit.bset, eta_soft=b.eta_soft, normal=fit.bset.normal or fit.bset.radial)
        again = fit_impedance(arms, AXES, own_normal=True, start=start, **held).chi2
        with_chi2 = min(chosen.chi2, again)
        gain = (fit.chi2 - with_chi2) / 2 - k / 2 * np.log(fit.n_residuals)
        rows.append({"element": what, "parameters": k, "chi2_without": fit.chi2, "chi2_with": with_chi2,
                     "gain": float(gain), "asked_for": bool(gain >= EVIDENCE)})
    return rows


def cross_validation(arms: Arms, progress: bool = False) -> dict:
    """The variants side by side (module docstring): the bonded palm (the closed loop's structure, fitted on
    Table 4), fitted on ISO z_h + y_h (x_h and Table 4 held out), on ISO's three axes (Table 4 held out), and
    jointly (:func:`joint_fit`)."""
    zy = fit_impedance(arms, ("z", "y"))
    xyz = fit_impedance(arms, AXES, own_normal=True)
    joint, grid = joint_fit(arms, progress)
    variants = [score_variant(arms, "bonded palm", "Table 4 (the closed loop's leave-one-out structure)", None),
                score_variant(arms, "iso_zy", "ISO 10068 z_h + y_h", zy.bset, zy.chi2, zy.fitted_on),
                score_variant(arms, "iso_xyz", "ISO 10068 x_h, y_h, z_h", xyz.bset, xyz.chi2, xyz.fitted_on), joint]
    return {"variants": variants, "joint_grid": grid, "evidence": structure_evidence(arms, joint)}


def biodynamic_toml(name: str, params, bset: BiodynamicSet, *, mesh_size: float, fitted_to: str, note: str) -> str:
    """The file of a biodynamic set: the FE arm's parameters (as a parameter file), the mesh it was fitted on, and
    the loss factor and interfaces (``[biodynamic]``; read by :func:`load_biodynamic`)."""
    def table(head: str, d: dict) -> list[str]:
        return [f"[{head}]", *(f"{k} = {v!r}" for k, v in d.items()), ""]

    d = bset.as_dict()
    lines = [f"# {note}", "", "[biodynamic]", f"fitted_to = {json.dumps(fitted_to)}",  # a TOML basic string
             f"mesh_size = {mesh_size!r}", f"eta_soft = {d['eta_soft']!r}", ""]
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
