"""The trunk of the 2D model: the block behind the shoulder, each segment's out-of-plane thickness, and the
optional compliant bands of a banded trunk (dimensions and sources in :class:`~handarm.geometry.anatomy.Anatomy`).

Pure geometry (numpy only); :mod:`handarm.geometry.layout` turns the polygons into named regions.
"""

from __future__ import annotations

import numpy as np

from handarm.core.errors import ParameterError
from handarm.geometry.anatomy import REFERENCE_STATURE, SEGMENT_DENSITY, SEGMENT_MASS_FRACTION, Anatomy
from handarm.geometry.anthropometry import Subject
from handarm.geometry.polygons import area, rect


def trunk_and_thickness(s: Subject, a: Anatomy, outlines: dict) -> tuple[np.ndarray, dict[str, float]]:
    """The trunk block and each segment's out-of-plane thickness.

    Each segment's 2D area times its thickness times Dempster's density equals Dempster's segment mass (Winter
    2009, Table 4.1). The palm's thickness is measured (Table 1). The trunk block is half the trunk.
    """
    def mass_thickness(seg: str, poly: np.ndarray, share: float = 1.0) -> float:
        return share * SEGMENT_MASS_FRACTION[seg] * s.weight / (SEGMENT_DENSITY[seg] * area(poly))

    t_ua, t_fa, t_pa = mass_thickness("upper_arm", outlines["upper_arm"]), \
        mass_thickness("forearm", outlines["forearm"]), s.hand_thickness
    trunk_len = a.trunk_length_ratio * s.height
    trunk_depth = a.trunk_depth * s.height / REFERENCE_STATURE
    trunk = rect(-trunk_depth, 0.0, -trunk_len, s.upper_arm_width / 2 + a.shoulder_cap)
    thickness = {"trunk": mass_thickness("trunk", trunk, share=0.5), "upper_arm": t_ua, "forearm": t_fa,
                 "palm": t_pa, "shoulder": t_ua, "elbow": 0.5 * (t_ua + t_fa), "wrist": 0.5 * (t_fa + t_pa)}
    return trunk, thickness


def trunk_bands(a: Anatomy, trunk: np.ndarray) -> dict[str, np.ndarray]:
    """Polygons of the compliant ``lumbar_band`` and ``shoulder_girdle`` of a banded trunk (none by default)."""
    if not a.trunk_bands:
        return {}
    x0, x1 = float(trunk[:, 0].min()), float(trunk[:, 0].max())
    y0, y1 = float(trunk[:, 1].min()), float(trunk[:, 1].max())
    depth, length = x1 - x0, y1 - y0
    if a.girdle_depth >= depth / 2 or a.scapula_height + a.lumbar_band_fraction * length >= length:
        raise ParameterError("girdle_depth", "the trunk bands do not fit inside the trunk block")
    return {"lumbar_band": rect(x0, x1, y0, y0 + a.lumbar_band_fraction * length),
            "shoulder_girdle": rect(x1 - a.girdle_depth, x1, y1 - a.shoulder_cap - a.scapula_height, y1)}
