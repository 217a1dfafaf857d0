"""Harmonic analysis of the arm at X1-X4 (first paper, sections 2.1.3 and 3.2, Fig. 5, Tables 4 and 5).

problem -> solve -> post-process, for each boundary condition and force axis:

1. A 50 N harmonic force on the palm contact edge (uniform traction, ``ArmModel.palm_loads``), in z_h and,
   separately, in y_h; Rayleigh damping (:data:`handarm.fem.harmonic.DEFAULT_DAMPING_PAIRS`). Along x_h, out of
   the paper's plane, on the same slab's plate model (:func:`sweep_out_of_plane`), kept apart from the Table 4
   and 5 comparisons (x_h was not measured).
2. Responses at the sixteen probes (X1-X4 = palm, wrist, elbow, shoulder; on bone ``_b`` and muscle ``_m``;
   z and y) on 1000 log-spaced frequencies in 1-500 Hz, then again on a grid refined around every peak.
3. Resonances: peaks of the displacement magnitude of the response along the force axis at every probe, with
   half-power damping (:mod:`handarm.analysis.resonances`), and the Wh-weighted response (ISO 5349-1).
4. Comparison with the paper's Tables 4 and 5 by the one matching metric (:func:`table5_scores`).
"""

from __future__ import annotations

import numpy as np

from handarm.analysis.resonances import Match, find_resonances, match_frequencies, merge_close, refine_grid
from handarm.analysis.scoring import Score, score
from handarm.analysis.weighting import wh
from handarm.core.reference import table5_column
from handarm.fem.harmonic import FRF, default_damping, frequency_grid, modal_basis, modal_frf
from handarm.fem.modal import modes_up_to
from handarm.fem.model import ArmModel
from handarm.geometry.sensors import AXES, LOCATIONS, TISSUE_NAME, TISSUES, output_name

#: The experiment's push force on the handle (first paper, section 2.2).
FORCE_N = 50.0


def sweep(model: ArmModel, params, condition: str, *, fmin=1.0, fmax=500.0, n=1000, damping=None,
          cutoff_factor: float = 1.2, masses: dict[str, float] | None = None) -> dict[str, FRF]:
    """FRFs (m per 50 N) for both force axes, each on its peak-refined grid; ``masses``: point masses (kg) at
    sensor locations (:meth:`~handarm.fem.model.ArmModel.system`)."""
    system = model.system(params, condition, damping=damping or default_damping(), masses=masses)
    return _sweep(system, AXES, fmin, fmax, n, cutoff_factor)


def sweep_out_of_plane(plate, params, condition: str, *, fmin=1.0, fmax=500.0, n=1000, damping=None,
                       cutoff_factor: float = 1.2, masses: dict[str, float] | None = None) -> dict[str, FRF]:
    """The FRF (m per 50 N) of the force along x_h on the palm, the palm free out of plane, of the same slab's
    out-of-plane motion (:class:`~handarm.fem.plate.PlateArm`); ``{"x": FRF}`` with outputs ``<probe>.x``."""
    system = plate.system(params, condition, masses, damping=damping or default_damping(), grip=False)
    return _sweep(system, ("x",), fmin, fmax, n, cutoff_factor)


def _sweep(system, axes, fmin, fmax, n, cutoff_factor) -> dict[str, FRF]:
    """Each force axis's FRF by modal superposition on a log grid refined around every peak."""
    modes = modes_up_to(system, cutoff_factor * fmax)
    out = {}
    f0 = frequency_grid(fmin, fmax, n)
    for axis in axes:
        basis = modal_basis(system, f"palm_{axis}", modes=modes, fmax=fmax, cutoff_factor=cutoff_factor)
        frf = modal_frf(basis, f0)
        peaks = [r.frequency_hz for name in frf.outputs for r in find_resonances(f0, frf.column(name))]
        frf = modal_frf(basis, refine_grid(f0, merge_close(peaks)))
        out[axis] = FRF(frf.frequencies_hz, frf.outputs, FORCE_N * frf.H)
    return out


def resonance_rows(frfs: dict[str, FRF]) -> list[dict]:
    """Resonances of the response along the force axis at every probe."""
    rows = []
    for axis, frf in frfs.items():
        for loc in LOCATIONS:
            for tissue in TISSUES:
                for r in find_resonances(frf.frequencies_hz, frf.column(output_name(loc, tissue, axis))):
                    rows.append({"location": loc, "tissue": TISSUE_NAME[tissue], "axis": axis,
                                 "frequency_hz": r.frequency_hz, "damping_ratio": r.damping_ratio,
                                 "displacement_m": r.magnitude})
    return rows


def weighted_peaks(frfs: dict[str, FRF]) -> list[dict]:
    """Frequency of the largest Wh-weighted acceleration per location and axis (bone probes)."""
    rows = []
    for axis, frf in frfs.items():
        w = 2 * np.pi * frf.frequencies_hz
        W = np.abs(wh(frf.frequencies_hz))
        for loc in LOCATIONS:
            a = (w**2) * np.abs(frf.column(output_name(loc, "b", axis)))
            i = int(np.argmax(W * a))
            rows.append({"location": loc, "axis": axis, "frequency_hz": float(frf.frequencies_hz[i]),
                         "weighted_acceleration_ms2": float(W[i] * a[i])})
    return rows


def model_resonance_set(rows: list[dict]) -> list[float]:
    """All distinct resonances of one condition (probes and axes merged within 1 %)."""
    return merge_close(r["frequency_hz"] for r in rows)


def table5_scores(resonances: dict[str, list[dict]]
                  ) -> tuple[dict[str, list[float]], dict[str, Match], dict[str, Score]]:
    """The paper's two FE columns and this model's resonance sets (per condition), each matched one-to-one
    against Table 5's measured-transmissibility column: the pairs and the score with its chance level."""
    meas = table5_column("measured_transmissibility_hz")
    cols = {"paper FE motion": table5_column("paper_fe_shoulder_motion_hz").tolist(),
            "paper FE fixed": table5_column("paper_fe_fixed_shoulder_hz").tolist(),
            "handarm motion": model_resonance_set(resonances["shoulder_motion"]),
            "handarm fixed": model_resonance_set(resonances["fixed_shoulder"])}
    return cols, {k: match_frequencies(v, meas) for k, v in cols.items()}, {k: score(v, meas) for k, v in cols.items()}
