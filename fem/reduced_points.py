"""Where a reduced arm reads and loads the FE field off its sensor nodes: a sensor moved along its segment, a mass
anywhere in a segment's area (the diagnosis's ``position`` and ``skin_mass`` candidates,
:mod:`handarm.analysis.diagnosis.fe_family`).

Both need the basis at points that are not nodes. The modes and the static inertial vector are global, so reading
a moved sensor needs no basis vector: the basis is kept at points :data:`LINE_STEP_M` apart on the line through
each response sensor parallel to its segment's axis (:func:`~handarm.geometry.segments.sensor_line`), a point at
the recorded node, and read by linear interpolation (the piecewise-linear FE field errs only within 1 mm of an
element edge). A mass loads the arm where it sits, so its point is read exactly (the FE interpolation there, on
the kept rows of its segment's DOFs) and static attachment vectors on a grid over the area make the mass's local
flexibility (nearly) exact (:meth:`~handarm.fem.reduced_basis.BasisData.skin_vectors`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from handarm.core.errors import ParameterError
from handarm.geometry.segments import SENSOR_SEGMENT, sensor_line, shift_range, skin_point
from handarm.geometry.sensors import CHANNEL_PROBES, LOCATION_PROBES

#: Spacing of the points a moved sensor is read between (m).
LINE_STEP_M = 1e-3


class OffNode:
    """The basis rows a reduced arm keeps off its nodes: sensor lines and skin areas (module docstring)."""

    def __init__(self, model, Qfull: np.ndarray, psifull: np.ndarray, *, sensor_lines: bool, skins: tuple):
        self.model = model
        # each response sensor's line along its segment: shifts (m), basis rows (2, n, nQ), quasi-static (2, n)
        self.lines: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        for loc in SENSOR_SEGMENT if sensor_lines else ():
            lo, hi = shift_range(model.layout, loc)
            # a point at 0, the recorded sensor's own node: no shift reads exactly what the unmoved sensor reads
            shifts = np.concatenate([np.linspace(lo, 0.0, max(int(round(-lo / LINE_STEP_M)), 1) + 1)[:-1],
                                     np.linspace(0.0, hi, max(int(round(hi / LINE_STEP_M)), 1) + 1)])
            P = sp.csr_matrix(model.basis.probes(sensor_line(model.layout, loc, shifts).T))
            self.lines[loc] = (shifts, np.asarray(P @ Qfull).reshape(2, shifts.size, -1),
                               np.asarray(P @ psifull).reshape(2, shifts.size))
        # each skin segment's DOFs (those of every element of its regions), their basis rows and quasi-static motion
        self.skins: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        for seg in skins:
            names = [n for n, r in model.regions.items() if r.segment == seg and n in model.mesh.subdomains]
            elements = np.concatenate([model.mesh.subdomains[n] for n in names])
            dofs = np.unique(model.basis.element_dofs[:, elements])
            self.skins[seg] = (dofs, Qfull[dofs], psifull[dofs])

    def skin_rows(self, segment: str, along: float, across: float) -> tuple[np.ndarray, np.ndarray]:
        """``(2, nQ)`` basis rows and ``(2,)`` quasi-static motion at a point of ``segment``'s area (x, then y)."""
        if segment not in self.skins:
            raise ParameterError("skin_masses", f"segment {segment!r} is not in this reduced arm's skins "
                                 f"{list(self.skins)}")
        dofs, Q, p = self.skins[segment]
        P = sp.csr_matrix(self.model.basis.probes(skin_point(self.model.layout, segment, along, across)[:, None]))
        cols = np.searchsorted(dofs, P.indices)
        if (cols >= dofs.size).any() or (dofs[np.minimum(cols, dofs.size - 1)] != P.indices).any():
            raise ParameterError("skin_masses", f"the point {along}, {across} of the {segment} is not in its area")
        Ps = sp.csr_matrix((P.data, cols, P.indptr), shape=(2, dofs.size))
        return np.asarray(Ps @ Q), np.asarray(Ps @ p)

    def outputs(self, Qs: np.ndarray, psi_s: np.ndarray, shifts: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
        """The output channels' basis rows ``Qs`` and quasi-static motion ``psi_s`` with the shifted sensors read
        on their lines."""
        if not shifts:
            return Qs, psi_s
        Qs, psi_s = Qs.copy(), psi_s.copy()
        for loc, shift in shifts.items():
            if loc not in self.lines:
                raise ParameterError("sensor_shifts", f"no sensor line at {loc!r} (build the arm with "
                                     f"sensor_lines=True; lines: {list(self.lines)})")
            s, Q, p = self.lines[loc]
            if not s[0] - 1e-12 <= shift <= s[-1] + 1e-12:
                raise ParameterError("sensor_shifts", f"the {loc} sensor can move {s[0]:.4f} to {s[-1]:.4f} m "
                                     f"along its segment, got {shift}")
            x = np.interp(shift, s, np.arange(s.size))
            i = min(int(x), s.size - 2)
            t = x - i
            for j, (probe, comp) in enumerate(CHANNEL_PROBES.values()):
                if probe == LOCATION_PROBES[loc]:
                    Qs[j] = (1 - t) * Q[comp, i] + t * Q[comp, i + 1]
                    psi_s[j] = (1 - t) * p[comp, i] + t * p[comp, i + 1]
        return Qs, psi_s
