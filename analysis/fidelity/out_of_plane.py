"""The out-of-plane hypothesis, tested: does the arm's x_h motion explain the resonances the in-plane loop leaves?

The closed loop (:mod:`handarm.analysis.fidelity.loop`) runs on the 2D arm, which moves in the z_h-y_h plane only.
Its reports named out-of-plane motion (x_h bending, forearm torsion) as the one hypothesis left. A real arm couples
that motion into its z_h and y_h sensors (the limbs are no plane body, the straps do not align the accelerometers
with it), so a resonance of the out-of-plane arm could show in a measured z_h or y_h channel at that location.

This module gives the out-of-plane arm's resonances as the experiment would see them, the peaks of the handle-to-
sensor transmissibility along x_h (:meth:`handarm.fem.plate.PlateArm.transmissibility`, the handle moving the grip,
peaks picked by the rule the in-plane model's are, :func:`handarm.analysis.measurement.transmissibility.resonances`),
and tests them two ways:

- as a pointer (:func:`handarm.analysis.diagnosis.next_step.next_step_by_group`): the measured resonances left
  unexplained at a location against the out-of-plane resonances at that location, with the chance level of values
  placed at random;
- as an upper bound (:func:`with_out_of_plane`): every out-of-plane resonance added to the in-plane model's list at
  its location, as if the coupling were strong enough for each to stand out as a peak in the measured channels
  (``z_h`` only: the plane tilted about y_h, the forearm's axis rotated out of the plane; or both axes). A coupling
  of any size mixes the two responses, ``cos^2 T_in + sin^2 T_out`` for a tilt, whose peaks are those of either
  (up to the small shifts where two peaks of the two motions overlap): the resonances a coupling adds are at most
  these. If they raise recall no more than a random list of their density would, no coupling strength makes the
  hypothesis explain the measurements.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from handarm.analysis.measurement.transmissibility import TransmissibilityCurve, resonances
from handarm.analysis.scoring import BAND_HZ
from handarm.geometry.sensors import RESPONSE_LOCATIONS, channel_parts


def out_of_plane_resonances(plate, params, condition: str, damping, *, n: int = 4000) -> dict[str, list[dict]]:
    """Per sensor location, the peaks of the x_h transmissibility of ``plate`` (a
    :class:`~handarm.fem.plate.PlateArm`) over :data:`~handarm.analysis.scoring.BAND_HZ` on ``n`` log-spaced
    frequencies: ``frequency_hz``, ``damping_ratio`` and ``label`` (the out-of-plane mode nearest the peak)."""
    f = np.geomspace(*BAND_HZ, n)
    modes = plate.modes(params, condition, f_cut_hz=1.5 * BAND_HZ[1])
    T = plate.transmissibility(params, condition, f, damping, modes=modes.modes)
    out = {}
    for loc in RESPONSE_LOCATIONS:
        rows = resonances(TransmissibilityCurve(f, T[loc], np.ones(f.size), f"{loc}.x"))
        out[loc] = [{"frequency_hz": float(r["frequency_hz"]), "damping_ratio": float(r["damping_ratio"]),
                     "label": f"{modes.labels[int(np.argmin(np.abs(modes.frequencies_hz - r['frequency_hz'])))]}"
                              f" ({loc})"} for r in rows]
    return out


def by_location(unexplained: Mapping[str, Sequence]) -> dict[str, list]:
    """Unexplained measured resonances keyed by channel (``wrist.z``) regrouped by location."""
    out: dict[str, list] = {}
    for channel, values in unexplained.items():
        out.setdefault(channel_parts(channel)[0], []).extend(values)
    return out


def with_out_of_plane(rows: Mapping[str, Sequence[float]], oop: Mapping[str, Sequence[dict]],
                      axes: Sequence[str] = ("z",)) -> dict[str, list[float]]:
    """An in-plane model's resonances per channel with every out-of-plane resonance of the channel's location
    added to the channels of ``axes`` (the upper bound of the module docstring)."""
    return {g: list(v) + ([r["frequency_hz"] for r in oop.get(channel_parts(g)[0], [])]
                          if channel_parts(g)[1] in axes else []) for g, v in rows.items()}
