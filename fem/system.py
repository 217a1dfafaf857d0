"""One linear second-order system type for every model in handarm.

``M x'' + C x' + K x = B u``,  ``y = S x``

The FE arm (for a given parameter set and boundary condition) and the lumped glove-hand-arm model both produce a
:class:`LinearSystem`; modal analysis, harmonic response and the virtual laboratory work on either through the same
code. Damping is either an explicit matrix ``C`` or Rayleigh coefficients (``C = alpha M + beta K``), kept symbolic
so that modal solvers can use the exact modal damping ratios.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from handarm.core.errors import ParameterError


@dataclass(frozen=True)
class Rayleigh:
    """Rayleigh damping ``C = alpha M + beta K``: modal damping ``zeta(w) = alpha / (2 w) + beta w / 2``."""

    alpha: float = 0.0
    beta: float = 0.0

    def __post_init__(self) -> None:
        for name in ("alpha", "beta"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise ParameterError(name, f"Rayleigh coefficient must be finite and >= 0, got {v!r}")

    def zeta(self, f_hz: np.ndarray | float) -> np.ndarray:
        """Damping ratio at frequency ``f_hz`` (Hz)."""
        return self.zeta_omega(2 * np.pi * np.asarray(f_hz, float))

    def zeta_omega(self, w: np.ndarray | float) -> np.ndarray:
        """Damping ratio at angular frequency ``w`` (rad/s): the one definition every modal solver uses."""
        return self.alpha / (2 * w) + self.beta * w / 2


@dataclass(frozen=True)
class FlooredRayleigh(Rayleigh):
    """Rayleigh damping whose modal damping ratio is held at ``floor_zeta`` below ``floor_hz`` and, optionally, at
    most ``cap_zeta`` above ``cap_hz``.

    Why the floor: Rayleigh's mass term ``alpha / (2 w)`` grows without bound below the lower frequency its
    coefficients were set at, so it overdamps every slower mode (Hall 2006, "Problems encountered from the use (or
    misuse) of Rayleigh damping", Earthquake Engng Struct. Dyn. 35, 525-545). With the project's pairs (12 Hz, 0.12)
    and (250 Hz, 0.08) the supported body's sway modes at 3.2 and 5.7 Hz get 0.43 and 0.25 and vanish from every
    transmissibility, while the first paper's Table 4 lists resonances at 2.3-3.9 Hz and 5-9 Hz on its channels.
    Below ``floor_hz`` the ratio is constant instead (a frequency-independent tissue loss).

    Why the cap: the stiffness term ``beta w / 2`` grows without bound above the upper pair just as the mass term
    does below the lower one (0.11 at 350 Hz, 0.14 at 450 Hz with the project's pairs: the textbook caveat of
    Rayleigh damping, e.g. Chopra, *Dynamics of Structures*, on Rayleigh damping; Hall 2006 bounds the stiffness
    term's damping forces, "capped" damping, for related reasons), so it may hide the modes near Table 4's
    264-452 Hz resonances. Above ``cap_hz`` the ratio is at most ``cap_zeta`` (``cap_hz`` infinite: no cap).
    Between the two this is Rayleigh.

    Modal solvers read it through :meth:`zeta_omega`; the damping forces of an enforced base motion keep Rayleigh's
    ``alpha M + beta K`` (the reduced arm's forcing terms), and there is no damping matrix, so a direct solve
    refuses it (:meth:`LinearSystem.damping_matrix`).
    """

    floor_hz: float = 0.0
    floor_zeta: float = 0.0
    cap_hz: float = float("inf")
    cap_zeta: float = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("floor_hz", "floor_zeta"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise ParameterError(name, f"must be finite and >= 0, got {v!r}")
        if self.floor_zeta >= 1:
            raise ParameterError("floor_zeta", f"a damping ratio below 1, got {self.floor_zeta!r}")
        if not self.cap_hz > self.floor_hz:
            raise ParameterError("cap_hz", f"must lie above floor_hz ({self.floor_hz!r}), got {self.cap_hz!r}")
        if np.isfinite(self.cap_hz) and not 0 < self.cap_zeta < 1:
            raise ParameterError("cap_zeta", f"a damping ratio in (0, 1), got {self.cap_zeta!r}")

    @property
    def is_rayleigh(self) -> bool:
        """Whether neither the floor nor the cap changes Rayleigh's ratio (then a damping matrix exists)."""
        return self.floor_hz == 0 and not np.isfinite(self.cap_hz)

    def zeta_omega(self, w: np.ndarray | float) -> np.ndarray:
        w = np.asarray(w, float)
        z = np.where(w < 2 * np.pi * self.floor_hz, self.floor_zeta, super().zeta_omega(w))
        return np.where(w > 2 * np.pi * self.cap_hz, np.minimum(z, self.cap_zeta), z)


@dataclass(frozen=True)
class LinearSystem:
    """``M x'' + C x' + K x = B u``, ``y = S x`` with named inputs (columns of B) and outputs (rows of S).

    Attributes
    ----------
    M, K
        Symmetric mass and stiffness matrices (sparse or dense, n x n), boundary conditions already applied.
    inputs
        ``name -> load vector`` (n,) for a unit input (a unit force distributed over its surface).
    outputs
        ``name -> row vector`` (n,) (sparse or dense) reading one displacement.
    damping
        :class:`Rayleigh` coefficients, or None when ``C`` is given.
    C
        Explicit damping matrix (n x n), or None.
    meta
        Free-form labels (model family, condition, ...).
    """

    M: sp.spmatrix | np.ndarray
    K: sp.spmatrix | np.ndarray
    inputs: Mapping[str, np.ndarray] = field(default_factory=dict)
    outputs: Mapping[str, np.ndarray] = field(default_factory=dict)
    damping: Rayleigh | None = None
    C: sp.spmatrix | np.ndarray | None = None
    meta: Mapping[str, object] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.M.shape[0]

    def damping_matrix(self) -> sp.spmatrix | np.ndarray:
        """The damping matrix ``C`` (explicit, Rayleigh, or zero)."""
        if self.C is not None:
            return self.C
        r = self.damping or Rayleigh()
        if isinstance(r, FlooredRayleigh) and not r.is_rayleigh:
            raise ParameterError("damping", "a Rayleigh damping with a low-frequency floor or a high-frequency cap "
                                            "has no damping matrix; use a modal solver")
        return r.alpha * self.M + r.beta * self.K

    def with_damping(self, damping: Rayleigh | None = None, C=None) -> LinearSystem:
        """Copy with other damping."""
        return dataclasses.replace(self, damping=damping, C=C)

    def output_matrix(self, names: list[str] | None = None) -> sp.csr_matrix:
        """Stack the output rows ``names`` (all by default) into a sparse matrix S."""
        names = list(self.outputs) if names is None else names
        rows = []
        for name in names:
            if name not in self.outputs:
                raise ParameterError("output", f"unknown probe {name!r}; known: {', '.join(self.outputs)}")
            rows.append(sp.csr_matrix(np.asarray(self.outputs[name]).reshape(1, -1))
                        if not sp.issparse(self.outputs[name]) else sp.csr_matrix(self.outputs[name]))
        return sp.vstack(rows, format="csr")

    def input_vector(self, name: str) -> np.ndarray:
        """The load vector of input ``name``."""
        if name not in self.inputs:
            raise ParameterError("input", f"unknown input {name!r}; known: {', '.join(self.inputs)}")
        return np.asarray(self.inputs[name], float)
