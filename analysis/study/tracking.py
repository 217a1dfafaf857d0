"""Mode tracking: pair each sample's modes with a reference sample's by the modal assurance criterion.

Across a study the modes change order (a stiffer trunk lifts a trunk mode above an arm mode), so "mode 5" of two
samples is not the same mode. Each reference mode is paired, one to one, with the sample mode of highest MAC
(an assignment over the whole MAC matrix, ``scipy.optimize.linear_sum_assignment``, so two reference modes never
share a partner); a pair below the threshold leaves the reference mode ``lost`` in that sample.

The MAC (Allemang & Brown 1982) is mass-weighted when the two samples share a mesh: ``(a^T M b)^2 / ((a^T M a)
(b^T M b))`` with the reference's mass matrix (on a reduced arm, its reduced mass matrix). When the mesh changes,
the shapes are read at corresponding probe points (:func:`handarm.fem.probes.tracking_points`) and the MAC is the
plain one of those displacements.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment


def mac_matrix(ref: np.ndarray, shapes: np.ndarray, weight: np.ndarray | None = None) -> np.ndarray:
    """MAC of every reference mode (columns of ``ref``) with every sample mode (columns of ``shapes``)."""
    W = (lambda x: x) if weight is None else (lambda x: weight @ x)
    cross = ref.T @ W(shapes)
    na = np.einsum("ik,ik->k", ref, W(ref))
    nb = np.einsum("ik,ik->k", shapes, W(shapes))
    return cross**2 / np.maximum(np.outer(na, nb), 1e-300)


@dataclass(frozen=True)
class Tracked:
    """The partner of each reference mode: sample mode index (-1 when lost), its MAC, and the lost flags."""

    index: np.ndarray
    mac: np.ndarray

    @property
    def lost(self) -> np.ndarray:
        return self.index < 0


def track(ref: np.ndarray, shapes: np.ndarray, weight: np.ndarray | None = None, threshold: float = 0.8) -> Tracked:
    """Pair reference modes with sample modes (module docstring)."""
    mac = mac_matrix(ref, shapes, weight)
    rows, cols = linear_sum_assignment(-mac)
    index = -np.ones(ref.shape[1], int)
    best = np.zeros(ref.shape[1])
    best[rows] = mac[rows, cols]
    ok = best[rows] >= threshold
    index[rows[ok]] = cols[ok]
    return Tracked(index=index, mac=best)


def tracked_values(values: np.ndarray, tracked: Tracked) -> np.ndarray:
    """The sample's values (e.g. frequencies) per reference mode, NaN where the mode is lost."""
    out = np.full(tracked.index.size, np.nan)
    ok = ~tracked.lost
    out[ok] = np.asarray(values)[tracked.index[ok]]
    return out
