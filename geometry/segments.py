"""Positions along the limb segments: the bone axis of each segment, a point at a fraction along it, and its
distance from the nearest joint.

A mass strapped on a limb between two sensors (a wrist watch, a tool-balancer cuff, a second accelerometer) is
placed on its segment's bone axis: in the plane model a strap moves with the whole cross-section, and the axis is
where the segment's bone carries it. The axis of a long bone is the principal axis of its bone polygons' vertices
(radius and ulna together for the forearm); the hand's is the line from the wrist sensor to the palm sensor on
the third metacarpal (first paper, Fig. 1). Fractions run from the distal end (0) to the proximal end (1).
"""

from __future__ import annotations

import numpy as np

from handarm.core.errors import ParameterError
from handarm.geometry.layout import Layout
from handarm.geometry.sensors import probe_name

#: Segments a mass can sit on, with the joints at their distal and proximal ends (``None``: the hand's distal
#: end is the palm sensor at the handle, not a joint).
SEGMENT_JOINTS = {"palm": (None, "wrist"), "forearm": ("wrist", "elbow"), "upper_arm": ("elbow", "shoulder")}


def bone_axis(layout: Layout, segment: str, towards: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two ends of a limb segment's bone axis (principal axis of its bone polygons' vertices), ordered so
    that the second end is the one nearer ``towards``."""
    v = np.vstack([r.polygon for r in layout.regions if r.segment == segment and r.material.endswith("_bone")])
    c = v.mean(axis=0)
    d = np.linalg.svd(v - c, full_matrices=False)[2][0]
    t = (v - c) @ d
    a, b = c + t.min() * d, c + t.max() * d
    return (a, b) if np.linalg.norm(b - towards) < np.linalg.norm(a - towards) else (b, a)


def segment_axis(layout: Layout, segment: str) -> tuple[np.ndarray, np.ndarray]:
    """Distal and proximal ends of ``segment``'s axis (one of :data:`SEGMENT_JOINTS`)."""
    if segment not in SEGMENT_JOINTS:
        raise ParameterError("segment", f"unknown segment {segment!r}; known: {', '.join(SEGMENT_JOINTS)}")
    palm, wrist = (np.asarray(layout.sensors[probe_name(loc, "b")], float) for loc in ("palm", "wrist"))
    if segment == "palm":
        return palm, wrist
    elbow_end, wrist_end = bone_axis(layout, "forearm", wrist)
    if segment == "forearm":
        return wrist_end, elbow_end
    shoulder_end, elbow_side = bone_axis(layout, "upper_arm", elbow_end)
    return elbow_side, shoulder_end


def segment_points(layout: Layout, segment: str, fractions) -> np.ndarray:
    """``(n, 2)`` points at ``fractions`` (0 distal, 1 proximal) along ``segment``'s axis."""
    f = np.atleast_1d(np.asarray(fractions, float))
    if not np.all((f >= 0) & (f <= 1)):
        raise ParameterError("fraction", f"positions along a segment are fractions in [0, 1], got {f.tolist()}")
    a, b = segment_axis(layout, segment)
    return a[None] + f[:, None] * (b - a)[None]


def _outline(layout: Layout, segment: str) -> np.ndarray:
    poly = next((r.polygon for r in layout.regions if r.name == f"{segment}_muscle"), None)
    if poly is None:
        raise ParameterError("segment", f"the layout has no {segment}_muscle region")
    return np.asarray(poly, float)


def _crossings(poly: np.ndarray, point: np.ndarray, direction: np.ndarray) -> tuple[float, float]:
    """The nearest crossings ``t < 0 < t'`` of the line ``point + t direction`` with the polygon's edges."""
    lo, hi = -np.inf, np.inf
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        e = b - a
        den = direction[0] * (-e[1]) + direction[1] * e[0]  # solve point + t direction = a + u e
        if abs(den) < 1e-15:
            continue
        d = a - point
        t, u = (d[0] * (-e[1]) + d[1] * e[0]) / den, (direction[0] * d[1] - direction[1] * d[0]) / den
        if 0.0 <= u <= 1.0:
            lo, hi = (max(lo, t), hi) if t < 0 else (lo, min(hi, t))
    return lo, hi


#: How far along a segment's tissue a mass on its skin may sit (fractions of the outline's extent along the
#: axis; the ends are the joints' bands).
ALONG_RANGE = (0.05, 0.95)
#: How far across a mass on the skin may sit, as a fraction of the way from the axis line to the outline (the
#: skin at +-1; 0.9 keeps the point inside the tissue's outermost elements).
ACROSS_MAX = 0.9


def skin_point(layout: Layout, segment: str, along: float, across: float) -> np.ndarray:
    """A point anywhere in ``segment``'s area, not only on its axis: ``along`` (0 distal to 1 proximal) of the
    extent of its tissue outline (the ``<segment>_muscle`` polygon) along its axis, then ``across`` (-1 to 1) of
    the way from the axis line to the outline along the axis's left (+) or right (-) normal (in the plane model,
    across the segment is ``y_h``). The hand's axis runs from the palm sensor to the wrist sensor, so for the palm
    the outline's extent, not the axis's, keeps the point on the palm."""
    if not ALONG_RANGE[0] <= along <= ALONG_RANGE[1] or abs(across) > 1.0:
        raise ParameterError("position", f"a skin point needs along in {ALONG_RANGE} and |across| <= 1, got "
                             f"{along}, {across}")
    a, b = segment_axis(layout, segment)
    d = (b - a) / np.linalg.norm(b - a)
    n = np.array([-d[1], d[0]])
    poly = _outline(layout, segment)
    s = (poly - a) @ d
    p = a + (s.min() + along * (s.max() - s.min())) * d
    minus, plus = _crossings(poly, p, n)
    if not (np.isfinite(minus) and np.isfinite(plus)):
        raise ParameterError("position", f"the line across the {segment} at {along} leaves its tissue outline")
    return p + across * (plus if across >= 0 else -minus) * n


#: The segment each response sensor sits on: the layout puts the wrist sensor in the forearm's tissue next to the
#: wrist and the elbow and shoulder sensors in the upper arm's next to its ends (:mod:`handarm.geometry.layout`).
SENSOR_SEGMENT = {"wrist": "forearm", "elbow": "upper_arm", "shoulder": "upper_arm"}
#: How far a strapped sensor may sit from where the measurement's description puts it, along its segment (m).
#: Assumption: a strap placed by eye over a bony landmark (styloid, epicondyle, acromion) lands within a few
#: centimetres of it; 4 cm either way.
SENSOR_SHIFT_M = 0.04


def sensor_line(layout: Layout, location: str, shifts_m) -> np.ndarray:
    """``(n, 2)`` points of the sensor at ``location`` moved by ``shifts_m`` (m, + towards the proximal end) along
    its segment's axis, at the recorded sensor's depth in the tissue (the line through it parallel to the axis)."""
    if location not in SENSOR_SEGMENT:
        raise ParameterError("location", f"no response sensor at {location!r}; known: {', '.join(SENSOR_SEGMENT)}")
    a, b = segment_axis(layout, SENSOR_SEGMENT[location])
    d = (b - a) / np.linalg.norm(b - a)
    p0 = np.asarray(layout.sensors[probe_name(location, "m")], float)
    return p0[None] + np.atleast_1d(np.asarray(shifts_m, float))[:, None] * d[None]


def shift_range(layout: Layout, location: str, limit: float = SENSOR_SHIFT_M, margin: float = 0.01) -> tuple:
    """The shifts (m) the sensor at ``location`` can take within ``limit`` while staying on its segment, ``margin``
    from either end of its axis (a sensor moved past the end of its segment would sit on a joint: another
    description fault, not a shift)."""
    a, b = segment_axis(layout, SENSOR_SEGMENT[location])
    length = float(np.linalg.norm(b - a))
    s0 = float((np.asarray(layout.sensors[probe_name(location, "m")], float) - a) @ ((b - a) / length))
    return max(-limit, margin - s0), min(limit, length - margin - s0)


def from_nearest_joint(layout: Layout, segment: str, fraction: float) -> tuple[str, float]:
    """The joint nearest a point at ``fraction`` along ``segment`` and the distance to it along the axis (m)."""
    a, b = segment_axis(layout, segment)
    length = float(np.linalg.norm(b - a))
    distal, proximal = SEGMENT_JOINTS[segment]
    if distal is None or fraction > 0.5:
        return proximal, (1.0 - fraction) * length
    return distal, fraction * length
