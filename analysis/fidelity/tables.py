"""Fidelity: where a model resonates, counted the way the experiment counted, and scored against the measurements.

The first paper measured transmissibility from the handle (driven along z_h) to accelerometers on the wrist,
elbow and shoulder, along z_h and y_h (section 2.2), and tabulated the resonances of those curves per location and
axis (Table 4: ranges over six subjects) and over all channels (Table 5). A model is compared with that on equal
terms here:

- :func:`model_resonances`: the FE arm driven as in the experiment (enforced palm motion, :mod:`handarm.fem.reduced`:
  within 2e-4 of full FE solutions), its transmissibility at the six measured channels, and the peaks picked by the
  rule that picks measured peaks (:func:`handarm.analysis.measurement.transmissibility.resonances`);
- :func:`table4_score` and :func:`table5_score`: the one honest score (:mod:`handarm.analysis.scoring`) against
  Table 4's ranges per location and axis, and against Table 5's measured and OMA columns;
- :func:`measured_as_model`: the measurement's own resonances scored as a model's, the ceiling of every score
  (on Table 5 its precision is 0.41, not 1: Table 5 lists 21 of the 51 distinct resonances Table 4 measured);
- :func:`table4_in_excitation` and :func:`table5_in_excitation`: the measured resonances whose subject range lies
  inside the experiment's excitation band (2.5-2500 Hz), for a score that does not rest on the band's edge;
- :func:`mode_character`: whether a model keeps the paper's three characteristic modes (a fit that matches more
  resonances by turning the arm into another structure is no better model).
"""

from __future__ import annotations

import numpy as np

from handarm.analysis.measurement.transmissibility import TransmissibilityCurve, resonances
from handarm.analysis.resonances import merge_close
from handarm.analysis.scoring import BAND_HZ, Score, score, shift_chance
from handarm.core.reference import table4_measured, table4_paper_fe, table5_column, table5_sources
from handarm.fem.harmonic import default_damping
from handarm.fem.reduced import Modification, ReducedArm
from handarm.fem.reduced_basis import BasisData
from handarm.fem.support import SUPPORT_REGIONS
from handarm.geometry.sensors import CHANNEL_PROBES, channel_name, channel_parts

#: Modes kept for the transmissibility: twice the band (the reduced arm's static vectors carry the rest). On the
#: pipeline's mesh the peaks agree with a 1500 Hz basis to 4e-5 (measured) in half the time, and with the
#: laboratory's noise-free H1 within 2 % (tests/test_fidelity.py).
F_BASIS_HZ = 1000.0


def model_resonances(model, params, condition: str, *, grip: str = "held", damping=None, n: int = 4000,
                     data: BasisData | None = None, masses: dict[str, float] | None = None,
                     mounts: dict | None = None, segment_mounts=(), fingers=()) -> list[dict]:
    """Resonances of the model's handle-to-sensor transmissibility, per measured channel (``location``, ``axis``,
    ``frequency_hz``, ``damping_ratio``), on ``n`` log-spaced frequencies over :data:`BAND_HZ`; ``grip``: how the
    handle holds the palm (:mod:`handarm.fem.base_excitation`); ``masses``: point masses (kg) at sensor locations
    (the basis holds each sensor's static attachment vectors, :mod:`handarm.fem.reduced`); ``mounts``: location ->
    :class:`~handarm.fem.mount.Mount`, sensors on a compliant mount; ``segment_mounts``: ``(segment, fraction,
    Mount)``, sprung masses on the segments (the basis then holds those segments' station vectors); ``fingers``:
    :class:`~handarm.fem.finger.Finger` s between the handle and the palm."""
    data = data or BasisData(model, params, condition, f_basis=F_BASIS_HZ, grip=grip)
    segments = tuple(sorted({seg for seg, _, _ in segment_mounts}))
    arm = ReducedArm(data, damping or default_damping(), segments=segments, fingers=bool(fingers))
    f = np.geomspace(*BAND_HZ, n)
    T = arm.transmissibility(Modification(masses=dict(masses or {}), mounts=dict(mounts or {}),
                                          segment_mounts=tuple(segment_mounts), fingers=tuple(fingers)), f)
    return curve_resonances(f, T)


def curve_resonances(f: np.ndarray, T: np.ndarray) -> list[dict]:
    """The resonances of ``(n_f, 6)`` transmissibility curves at the measured channels
    (:data:`~handarm.geometry.sensors.CHANNEL_PROBES`' order), picked by the rule that picks measured peaks: rows
    ``location, axis, frequency_hz, damping_ratio``."""
    rows = []
    for i, ch in enumerate(CHANNEL_PROBES):
        location, axis = channel_parts(ch)
        for r in resonances(TransmissibilityCurve(f, T[:, i], np.ones(f.size), ch)):
            rows.append({"location": location, "axis": axis, "frequency_hz": r["frequency_hz"],
                         "damping_ratio": r["damping_ratio"]})
    return rows


def variant_resonances(model, v, **kw) -> list[dict]:
    """:func:`model_resonances` of a :class:`~handarm.fem.variant.Variant` on ``model`` (built with its structure):
    its parameters, condition, grip, damping, sensors, wobbling masses and fingers; ``kw``: ``n``, ``data``."""
    return model_resonances(model, v.params, v.condition, grip=v.grip, masses=v.sensor_masses,
                            mounts=v.sensor_mounts, damping=v.damping(), segment_mounts=v.segment_mounts,
                            fingers=v.fingers, **kw)


def _by_group(rows) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {}
    for r in rows:
        out.setdefault(channel_name(r["location"], r["axis"]), []).append(float(r["frequency_hz"]))
    return out


def table4_ranges() -> dict[str, list[tuple[float, float]]]:
    """Table 4's measured ranges per ``location.axis``."""
    out: dict[str, list[tuple[float, float]]] = {}
    for r in table4_measured():
        out.setdefault(channel_name(r.location, r.axis), []).append((r.low_hz, r.high_hz))
    return out


def paper_table4(condition: str) -> dict[str, list[float]]:
    """The paper's FE resonances of Table 4 for one condition, per ``location.axis``."""
    fe = table4_paper_fe()
    return {g: list(fe.get((channel_parts(g)[0], condition, channel_parts(g)[1]), ())) for g in table4_ranges()}


def table4_score(resonance_rows: list[dict] | dict[str, list[float]], **kw) -> Score:
    """Score per location and axis against Table 4's subject ranges (a resonance counts inside a range widened by
    the slack, one to one per location and axis)."""
    model = resonance_rows if isinstance(resonance_rows, dict) else _by_group(resonance_rows)
    ranges = table4_ranges()
    return score({g: model.get(g, []) for g in ranges}, ranges, **kw)


def table5_score(frequencies, column: str = "measured_transmissibility_hz", **kw) -> Score:
    """Score a list of model resonances (all channels merged within 1 %) against a Table 5 column."""
    return score(merge_close(frequencies), table5_column(column), **kw)


def table4_shift(resonance_rows: list[dict] | dict[str, list[float]], **kw) -> dict:
    """:func:`table4_score`'s harder chance level: the model's resonances shifted at random per location and axis
    (:func:`handarm.analysis.scoring.shift_chance`)."""
    model = resonance_rows if isinstance(resonance_rows, dict) else _by_group(resonance_rows)
    ranges = table4_ranges()
    return shift_chance({g: model.get(g, []) for g in ranges}, ranges, **kw)


def table5_shift(frequencies, column: str = "measured_transmissibility_hz", **kw) -> dict:
    """:func:`table5_score`'s harder chance level: the merged list shifted at random."""
    return shift_chance(merge_close(frequencies), table5_column(column), **kw)


def measured_as_model() -> dict[str, list[float]]:
    """The measurement's own resonances as a model's: each Table 4 row's six-subject mean, per ``location.axis``.

    Scored like a model (:func:`table4_score`, :func:`table5_score` of the values pooled) it is the best a model
    can do that resonates wherever the measured transmissibility does. On Table 4 it matches every range at
    precision 1. On Table 5 it matches all 21 values, but its precision is only the share of the measured
    resonances that Table 5 lists: the first paper's Table 5 prints 21 of Table 4's rows
    (:func:`handarm.core.reference.table5_sources`), and a model resonance at any of the others (366 Hz at the wrist,
    278 Hz at the elbow, ...) has no Table 5 partner although the measurement shows it. Precision on Table 5 is
    therefore capped below 1 for a faithful model, and the unpartnered count it measures is read on Table 4, where
    each channel's resonances are all listed.
    """
    out: dict[str, list[float]] = {}
    for r in table4_measured():
        out.setdefault(channel_name(r.location, r.axis), []).append(r.mean_hz)
    return out


#: The first paper's excitation (section 2.2): broadband random vibration of the handle along z_h, 2.5-2500 Hz.
#: Table 4's ranges that start below 2.5 Hz (2.3 Hz: five of the six channels) are peaks at, or beyond, the lower
#: edge of what was excited, where a transmissibility estimate loses its input; they may be real or an artefact
#: of that edge, and the tables cannot tell which.
EXCITATION_HZ = (2.5, 2500.0)
#: The band of a score that leaves the excitation's edge out: from its lower limit to the top of the scored band.
IN_EXCITATION_HZ = (EXCITATION_HZ[0], BAND_HZ[1])


def table4_in_excitation() -> dict[str, list[tuple[float, float]]]:
    """Table 4's ranges per ``location.axis`` whose low end is at or above the excitation's lower limit
    (:data:`EXCITATION_HZ`); score against them with ``band_hz=IN_EXCITATION_HZ``."""
    return {g: [r for r in v if r[0] >= EXCITATION_HZ[0]] for g, v in table4_ranges().items()}


def table5_in_excitation() -> list[float]:
    """Table 5's measured values whose Table 4 row (:func:`handarm.core.reference.table5_sources`) starts at or above
    the excitation's lower limit."""
    return [r.mean_hz for r in table5_sources() if r.low_hz >= EXCITATION_HZ[0]]


#: The band of the z_h mode that only shoulder motion gives: the first paper's 13.4 Hz (Table 3, "all parts along
#: z_h"; section 3.1: absent with the shoulder fixed) and its measured 10-15 Hz z_h resonances (Table 4), widened.
SWAY_BAND_HZ = (8.0, 18.0)


def mode_character(frequencies_hz, descriptions, condition: str) -> dict:
    """The first paper's three characteristic modes (Table 3 and section 3.1) in a model's modes, in order:
    the rigid rotation about the shoulder along y_h first; with shoulder motion a z_h mode in
    :data:`SWAY_BAND_HZ` second, with the shoulder fixed no z_h mode below 20 Hz; and a mode deforming most in
    the elbow joint among the first three. ``descriptions``: :func:`handarm.fem.modal.describe_modes`. A mode that
    deforms most in the body's support (:mod:`handarm.fem.support`) and is no rotation about the shoulder is the
    body rocking on the support, not one of the arm's modes, and is skipped (the rigid rotation itself may strain
    the soft support most: the support is then its spring)."""
    arm = [(float(f), d) for f, d in zip(frequencies_hz, descriptions)
           if d.strain_region not in SUPPORT_REGIONS or d.rigid_rotation]
    first = arm[:3]
    rigid = bool(first) and first[0][1].rigid_rotation and first[0][1].axis == "y_h"
    if condition == "shoulder_motion":
        sway = len(first) > 1 and first[1][1].axis == "z_h" and SWAY_BAND_HZ[0] <= first[1][0] <= SWAY_BAND_HZ[1]
    else:
        sway = not any(d.axis == "z_h" and f < 20.0 for f, d in arm)
    elbow = any(d.strain_region == "elbow_joint" for _, d in first)
    return {"condition": condition, "modes": [{"frequency_hz": f, "remark": d.remark} for f, d in first],
            "rigid_rotation": bool(rigid), "sway": bool(sway), "elbow": bool(elbow),
            "kept": bool(rigid and sway and elbow)}


def scores(table4: list[dict] | dict[str, list[float]], fitted_to: str, table5=None) -> dict:
    """The three scores of resonances given as rows (``location``, ``axis``, ``frequency_hz``) or per
    ``location.axis``; Table 5 scores them pooled, or the ``table5`` list where one is printed for it."""
    if table5 is None:
        table5 = ([f for v in table4.values() for f in v] if isinstance(table4, dict)
                  else [r["frequency_hz"] for r in table4])
    oma = "oma_arma_hz"
    return {"fitted_to": fitted_to, "table4": table4_score(table4).as_dict() | {"shift": table4_shift(table4)},
            "table5_measured": table5_score(table5).as_dict() | {"shift": table5_shift(table5)},
            "table5_oma": table5_score(table5, oma).as_dict() | {"shift": table5_shift(table5, oma)}}
