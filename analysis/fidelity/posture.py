"""The posture of the "extended" arm as a hypothesis: is the measured arm straight at the elbow?

The first paper models and measures the extended arm, 180 deg at the elbow (its Fig. 2), and notes that road-breaker
operators hold about 155 deg (section 2.1). A subject told to extend the arm and push 50 N on a handle holds it
somewhere between; a slightly bent elbow turns axial compliance into bending compliance and moves the arm's modes.
The posture changes the mesh, so the reduced arm's one-parameter candidates cannot scan it: each angle here is a
new mesh and a full transmissibility solve (:func:`handarm.analysis.fidelity.model_resonances`).

- :func:`posture_rows`: a variant's resonances per channel at each elbow angle of :data:`ANGLES_DEG`;
- :func:`leave_one_location_out`: the angle chosen on two locations' Table 4 ranges (ties: the paper's 180 deg),
  its resonances at the third, pooled: the out-of-sample score of the hypothesis, as the closed loop's.
"""

from __future__ import annotations

from handarm.analysis.fidelity.tables import table4_ranges, variant_resonances
from handarm.analysis.scoring import match_count
from handarm.fem.variant import Variant, variant_subject_model
from handarm.geometry.sensors import channel_name, channel_parts

#: Elbow angles scanned (deg): the paper's extended arm first, down to about the road breaker's 155 deg.
ANGLES_DEG = (180.0, 170.0, 160.0, 150.0)


def posture_rows(v: Variant, subject, mesh_size: float, angles=ANGLES_DEG) -> dict[float, dict[str, list[float]]]:
    """The variant's model resonances per ``location.axis`` at each elbow angle (its structure, parameters,
    damping and sensors; the subject's layout meshed at ``mesh_size`` per angle)."""
    out = {}
    for a in angles:
        model = variant_subject_model(v, subject, mesh_size=mesh_size, elbow_angle_deg=a)
        rows = variant_resonances(model, v)
        out[a] = {}
        for r in rows:
            out[a].setdefault(channel_name(r["location"], r["axis"]), []).append(float(r["frequency_hz"]))
    return out


def leave_one_location_out(scans: dict[str, dict[float, dict[str, list[float]]]]) -> dict:
    """``scans``: held-out location -> :func:`posture_rows` of the variant fitted without it. For each location
    the angle whose resonances match most of the other two locations' Table 4 ranges (the first angle, 180 deg,
    on ties), and that angle's resonances at the held-out location, pooled into one set of rows."""
    ranges = table4_ranges()
    chosen, rows = {}, {}
    for loc, by_angle in scans.items():
        fit = {a: sum(match_count(r.get(g, []), ranges[g]) for g in ranges if channel_parts(g)[0] != loc)
               for a, r in by_angle.items()}
        best = max(fit, key=lambda a: (fit[a], a == next(iter(by_angle))))
        chosen[loc] = {"angle_deg": best, "fit_matched": fit}
        rows.update({g: f for g, f in by_angle[best].items() if channel_parts(g)[0] == loc})
    return {"chosen": chosen, "rows": rows}
