"""The hand-handle interface as the field models it: the skin under the handle, the palm's soft tissue between it and
the hand's bones (a spring *and* a dashpot), and the fingers' tissue on a path of its own.

Problem
-------
A real hand couples to the handle through compressible, strongly damped soft tissue. ISO 10068:2012's lumped
models (Annex C) and Dong et al.'s five-DOF models of the fingers and palm (J. Sound Vib. 332, 2013) put 10-20 g of
skin on springs of 4e3-1.1e5 N/m with dashpots of 55-130 N s/m, in series with 0.06-0.4 kg of hand and arm
tissue. The FE arm's driving point (:mod:`handarm.fem.driving_point`) prescribes the palm-contact edge: its
impedance ``Z_a`` is that of the hand's bones and the arm behind them, driven through a rigid palm.

Per drive axis the interface is a two-terminal network between the handle (velocity ``v``) and the palm edge
(velocity ``v_p``):

- the skin mass ``m_s`` moves with the handle: ``Z_s = i w m_s``;
- the palm tissue, a Kelvin-Voigt element ``Z_c = c + k / (i w)``, in series with the arm:
  ``Z_ca = Z_c Z_a / (Z_c + Z_a)``, the palm moving at ``v_p / v = Z_c / (Z_c + Z_a)``;
- the fingers' tissue, a mass ``m_f`` on its own Kelvin-Voigt element ``Z_cf = c_f + k_f / (i w)`` from the handle,
  ``Z_f = i w m_f Z_cf / (i w m_f + Z_cf)`` (the fingers' path beside the palm's, as Dong et al.'s models have it;
  its coupling to the palm through the metacarpo-phalangeal joints is left out, an assumption).

so that ``Z = Z_s + Z_ca + Z_f``. Every element is passive, so ``Re Z >= 0`` when ``Re Z_a >= 0``.

Power
-----
Per unit rms handle acceleration (``|v| = 1 / w``), the arm's regions absorb their power at the palm's motion,
``|v_p / v|^2`` times what they absorb driven at the palm directly; the palm tissue's dashpot absorbs
``c |1 - v_p / v|^2 / w^2`` and the fingers ``Re(Z_f) / w^2``. Their sum is ``Re(Z) / w^2``, the input power (the
identity the tests check).

Assumptions: the palm-contact edge moves as a rigid body under the tissue (the metacarpals are far stiffer than
the skin); the tissue is linear (its stiffness is set by the grip and push forces, which the fit does not
separate: ISO 10068's conditions, grip 25-50 N and push <= 50 N, are the ones its values hold for).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from handarm.core.errors import ParameterError
from handarm.fem.driving_point import DrivingPoint

#: The interface's parameters and their documented ranges (SI units): the skin mass and palm tissue after ISO
#: 10068:2012 Annex C and Dong et al. 2013 as summarised above, widened by 2x at each end so that a fit at a
#: bound says so; the fingers' tissue mass up to the two fingers' soft tissue (the second paper's Table 3 finger
#: masses, about 10-30 g each, are the bound's order).
RANGES = {"skin_mass": (0.0, 0.04), "stiffness": (2e3, 2.2e5), "damping": (20.0, 260.0),
          "finger_mass": (0.0, 0.08), "finger_stiffness": (2e3, 2.2e5), "finger_damping": (5.0, 260.0)}


@dataclass(frozen=True)
class HandInterface:
    """One drive axis's interface (module docstring): ``skin_mass`` (kg), the palm tissue's ``stiffness`` (N/m)
    and ``damping`` (N s/m), and the fingers' ``finger_mass``, ``finger_stiffness`` and ``finger_damping``
    (``finger_mass = 0``: no fingers' path)."""

    skin_mass: float = 0.015
    stiffness: float = 5.7e4
    damping: float = 90.0
    finger_mass: float = 0.0
    finger_stiffness: float = 2e4
    finger_damping: float = 40.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            lo, hi = RANGES[f.name]
            if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or not lo <= v <= hi:
                raise ParameterError(f.name, f"must be a number in [{lo:g}, {hi:g}], got {v!r}")
        if self.stiffness <= 0 or self.damping <= 0:
            raise ParameterError("stiffness", "the palm tissue needs a positive spring and dashpot")

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)

    def contact(self, w: np.ndarray) -> np.ndarray:
        """``Z_c``: the palm tissue's impedance (N s/m)."""
        return self.damping + self.stiffness / (1j * w)

    def fingers(self, w: np.ndarray) -> np.ndarray:
        """``Z_f``: the fingers' path's impedance (N s/m; zero without fingers)."""
        if self.finger_mass == 0:
            return np.zeros_like(w, dtype=complex)
        zm, zc = 1j * w * self.finger_mass, self.finger_damping + self.finger_stiffness / (1j * w)
        return zm * zc / (zm + zc)

    def impedance(self, w: np.ndarray, arm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The handle's impedance ``Z`` and the palm's velocity per handle velocity, given the arm's ``Z_a``."""
        w = np.asarray(w, float)
        zc = self.contact(w)
        ratio = zc / (zc + arm)
        return 1j * w * self.skin_mass + arm * ratio + self.fingers(w), ratio


def with_interface(dp: DrivingPoint, iface: HandInterface) -> DrivingPoint:
    """``dp`` (the arm driven at its palm edge) driven through ``iface`` instead: the handle's force per unit
    displacement, each region's power and strain energy at the palm's motion, and the interface's own
    (``interface:palm_tissue``, ``interface:fingers``; strain energy of the palm tissue's spring)."""
    w = dp.omega
    z, ratio = iface.impedance(w, dp.impedance)
    r2 = np.abs(ratio) ** 2
    power = {k: v * r2 for k, v in dp.power.items()}
    power["interface:palm_tissue"] = iface.damping * np.abs(1 - ratio) ** 2 / w**2
    power["interface:fingers"] = iface.fingers(w).real / w**2
    energy = {k: v * r2 for k, v in dp.strain_energy.items()}
    # rms relative displacement |1 - ratio| / w^2 per unit rms acceleration: mean spring energy k x_rms^2 / 2
    energy["interface:palm_tissue"] = 0.5 * iface.stiffness * np.abs(1 - ratio) ** 2 / w**4
    return DrivingPoint(dp.frequencies_hz, dp.axis, z * 1j * w, power, energy)
