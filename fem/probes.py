"""Probe points that correspond between arms of different size and posture, for comparing mode shapes.

Two subjects' meshes share no nodes, but anatomical landmarks correspond: the sensor points (palm, wrist, elbow,
shoulder; on the bone axis and the muscle surface, :mod:`handarm.geometry.sensors`), the quarter points of the
bone axis between consecutive landmarks (they follow the segment however long it is and however the elbow is
bent), and four points down the trunk's mid-line. The displacement at each point is read in its segment's frame
(along the bone axis and across it: the hand and forearm frame turns with the elbow angle, the upper arm's and the
trunk's are the model's), so a mode shape read at these points is a vector that means the same thing on every mesh
and posture, which is what mode tracking across a geometry study needs (:mod:`handarm.analysis.study.tracking`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from handarm.core.errors import ParameterError
from handarm.geometry.layout import Layout
from handarm.geometry.segments import bone_axis
from handarm.geometry.sensors import LOCATIONS, probe_name

#: Fractions along the bone axis between consecutive landmarks, and down the trunk's height.
SEGMENT_FRACTIONS = (0.25, 0.5, 0.75)
TRUNK_FRACTIONS = (0.2, 0.4, 0.6, 0.8)


def tracking_points(layout: Layout) -> tuple[np.ndarray, np.ndarray]:
    """``(n, 2)`` corresponding points of a layout (module docstring) in a fixed order, and the unit vector along
    the bone axis of each point's segment (``(n, 2)``)."""
    palm, wrist = (np.asarray(layout.sensors[probe_name(loc, "b")]) for loc in ("palm", "wrist"))
    fa = bone_axis(layout, "forearm", wrist)
    ua = bone_axis(layout, "upper_arm", fa[0])
    forearm, upper = ((b - a) / np.linalg.norm(b - a) for a, b in (fa, ua))
    pts = [layout.sensors[probe_name(loc, t)] for loc in LOCATIONS for t in ("b", "m")]
    dirs = [forearm] * 4 + [upper] * 4
    for (a, b), d in (((wrist, palm), forearm), (fa, forearm), (ua, upper)):
        pts += [tuple(a + f * (b - a)) for f in SEGMENT_FRACTIONS]
        dirs += [d] * len(SEGMENT_FRACTIONS)
    trunk = layout.region("trunk").polygon
    (x0, y0), (x1, y1) = trunk.min(axis=0), trunk.max(axis=0)
    pts += [(0.5 * (x0 + x1), y0 + f * (y1 - y0)) for f in TRUNK_FRACTIONS]
    dirs += [np.array([1.0, 0.0])] * len(TRUNK_FRACTIONS)
    return np.asarray(pts, float), np.asarray(dirs, float)


def probe_matrix(model, condition: str) -> sp.csr_matrix:
    """Rows reading the displacement along, then across, the segment axis at each tracking point from a
    condensed DOF vector of ``condition``."""
    points, d = tracking_points(model.layout)
    try:
        P = sp.csr_matrix(model.basis.probes(points.T))  # x rows of every point, then y rows
    except ValueError:
        raise ParameterError("points", "a probe point lies outside the mesh") from None
    n = len(points)
    Px, Py = P[:n], P[n:]
    along = sp.diags(d[:, 0]) @ Px + sp.diags(d[:, 1]) @ Py
    across = sp.diags(-d[:, 1]) @ Px + sp.diags(d[:, 0]) @ Py
    return sp.vstack([along, across]).tocsr()[:, model.free_dofs(condition)]
