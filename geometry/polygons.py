"""Plane polygons for the layout: areas, rectangles, limb outlines, rotations and convex hulls (numpy only)."""

from __future__ import annotations

import numpy as np


# --- polygons ------------------------------------------------------------------------------------------------
def area(poly: np.ndarray) -> float:
    """Signed area (shoelace formula; positive counter-clockwise)."""
    x, y = poly.T
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def rect(x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
    """Axis-aligned rectangle, counter-clockwise."""
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


def outline(stations: list[tuple[float, float]]) -> np.ndarray:
    """Symmetric limb outline through (x, width) stations, counter-clockwise."""
    lower = [(x, -w / 2) for x, w in stations]
    upper = [(x, w / 2) for x, w in reversed(stations)]
    return np.array(lower + upper, dtype=float)


def width_at(poly: np.ndarray, x: float) -> float:
    """Width at ``x`` of a polygon symmetric about y = 0."""
    upper = poly[poly[:, 1] > 0]
    upper = upper[np.argsort(upper[:, 0])]
    return 2 * float(np.interp(x, upper[:, 0], upper[:, 1]))


def rotate(points: np.ndarray, pivot: tuple[float, float], angle: float) -> np.ndarray:
    """Points rotated by ``angle`` (rad, counter-clockwise) about ``pivot``."""
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    return (np.asarray(points, float) - pivot) @ rot.T + pivot


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (monotone chain), collinear points dropped."""
    pts = sorted({(round(float(x), 12), round(float(y), 12)) for x, y in points})

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def chain(seq):
        out: list = []
        for p in seq:
            while len(out) >= 2 and cross(out[-2], out[-1], p) <= 1e-15:
                out.pop()
            out.append(p)
        return out

    return np.array(chain(pts)[:-1] + chain(reversed(pts))[:-1], dtype=float)
