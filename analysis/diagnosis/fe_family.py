"""The FE arm as a diagnosis family (the reduced arm of :mod:`handarm.fem.reduced`).

FE family (:class:`FEFamily`; the reduced arm of :mod:`handarm.fem.reduced`)
    Base: the project's (calibrated) material parameters; the fit adjusts Rayleigh ``alpha`` and ``beta``
    (no measurement-independent source gives the damping). Library:

    - ``shoulder_mobility`` (fixed-shoulder base only): release the clamped trunk, trunk modulus factor free
      (first paper, section 2.1.2: the fixed-shoulder model lacks the ~12 Hz mode);
    - ``point_mass@<palm|wrist|elbow|shoulder>``: mass (kg) at the sensor node (accelerometer + strap);
    - ``strap@<wrist|elbow|shoulder>``: the sensor on a compliant mount, a base-excited oscillator
      (frequency, damping ratio) between skin and accelerometer (ISO 5349-2 warns of strap/skin resonances);
    - ``upstream``: the same oscillator on every channel, a resonance between the recorded handle and the arm;
    - ``joint_stiffness@<wrist|elbow|shoulder>_joint``: modulus factor of one joint band;
    - ``stiffening@<palm|forearm|upper_arm>_muscle``: modulus factor of one muscle region (grip and push
      force stiffen the contracted muscles; Adewusi et al. 2010, Aldien et al. 2006);
    - ``tissue_damping``: a constant loss factor added to every mode (hysteretic, frequency-independent tissue
      loss instead of Rayleigh's frequency-dependent one).
"""

from __future__ import annotations

import numpy as np

from handarm.analysis.diagnosis.family import Candidate, compatible, physical, strap_candidate, upstream_candidate
from handarm.fem.harmonic import default_damping
from handarm.fem.lumped import mount_transmissibility
from handarm.fem.reduced import BasisData, Modification, ReducedArm
from handarm.fem.system import Rayleigh
from handarm.geometry.layout import JOINT_REGIONS, MUSCLE_REGIONS
from handarm.geometry.sensors import CHANNEL_PROBES, LOCATIONS


class FEFamily:
    """The FE arm (reduced) as a diagnosis family; see the module docstring."""

    name = "fe"
    #: relative accuracy of the reduced arm against full FE solutions (95th percentile 1-2e-3 over modifications)
    model_accuracy = 2e-3
    base_names = ("rayleigh_alpha", "rayleigh_beta", "gain")

    def __init__(self, model, params, condition: str = "shoulder_motion", damping=None, *, data=None):
        self.model, self.params, self.condition = model, params, condition
        self.damping = damping or default_damping()
        self.data = data or BasisData(model, params, condition)
        self.channels = tuple(CHANNEL_PROBES)
        self._arms: dict[frozenset, object] = {}
        self.n_predictions = 0
        # base: log alpha, log beta (Rayleigh), log gain (accelerometer calibration, +-10 %)
        self.base_x0 = np.array([np.log(self.damping.alpha), np.log(self.damping.beta), 0.0])
        self.base_lower = self.base_x0 - np.array([np.log(10.0), np.log(10.0), 0.1])
        self.base_upper = self.base_x0 + np.array([np.log(10.0), np.log(10.0), 0.1])

    def arm(self, regions=()):
        key = frozenset(regions)
        if key not in self._arms:
            self._arms[key] = ReducedArm(self.data, self.damping, regions=tuple(sorted(key)))
        return self._arms[key]

    def candidates(self) -> list[Candidate]:
        out = []
        if self.condition == "fixed_shoulder":
            out.append(Candidate("shoulder_mobility", "", ("log_trunk_E_factor",), (0.0,), (-np.log(4.0),),
                                 (np.log(4.0),), description="the shoulder moves: trunk released"))
        out += [Candidate("point_mass", loc, ("mass_kg",), (0.02,), (0.0,), (0.5,),
                          ((0.01,), (0.05,), (0.15,)), "mass at the sensor node") for loc in LOCATIONS]
        out += [strap_candidate(loc) for loc in ("wrist", "elbow", "shoulder")] + [upstream_candidate()]
        out += [Candidate("joint_stiffness", j, ("log_E_factor",), (0.0,), (-np.log(10.0),), (np.log(10.0),),
                          ((np.log(0.4),), (0.0,), (np.log(2.5),)), "joint band modulus changed")
                for j in JOINT_REGIONS]
        out += [Candidate("stiffening", r, ("log_E_factor",), (0.0,), (-np.log(2.0),), (np.log(4.0),),
                          ((np.log(0.7),), (np.log(1.5),)), "muscle region stiffened (grip/push)")
                for r in MUSCLE_REGIONS]
        out.append(Candidate("tissue_damping", "", ("eta",), (0.02,), (0.0,), (0.5,),
                             description="constant loss factor on every mode"))
        return out

    compatible = staticmethod(compatible)
    physical = staticmethod(physical)

    @staticmethod
    def _structure(effects) -> tuple[list[str], dict]:
        """Regions needing derivative vectors and the structural part of a :class:`Modification`."""
        regions, kw = [], {"E_factor": {}, "masses": {}, "motion": False}
        for c, x in effects:
            if c.family == "shoulder_mobility":
                kw["motion"] = True
                regions.append("trunk")
                kw["E_factor"]["trunk"] = float(np.exp(x[0]))
            elif c.family == "point_mass":
                kw["masses"][c.location] = float(x[0])
            elif c.family in ("joint_stiffness", "stiffening"):
                regions.append(c.location)
                kw["E_factor"][c.location] = float(np.exp(x[0]))
        return regions, kw

    def predict(self, base_x, effects, f_hz) -> np.ndarray:
        self.n_predictions += 1
        alpha, beta, gain = np.exp(base_x)
        regions, kw = self._structure(effects)
        eta = sum(float(x[0]) for c, x in effects if c.family == "tissue_damping")
        mod = Modification(**kw, damping=Rayleigh(float(alpha), float(beta)), eta=eta)
        T = gain * self.arm(regions).transmissibility(mod, f_hz)
        for c, x in effects:
            if c.family in ("strap", "upstream"):
                tf = mount_transmissibility(f_hz, float(np.exp(x[0])), float(np.exp(x[1])))
                for i, ch in enumerate(self.channels):
                    if c.family == "upstream" or ch.startswith(c.location + "."):
                        T[:, i] *= tf
        return T

    def frequencies(self, effects, n_max: int = 60) -> np.ndarray:
        """Natural frequencies (Hz) of the base model with effects (damping and straps do not change them)."""
        regions, kw = self._structure(effects)
        f, _ = self.arm(regions).modes(Modification(**kw))
        return f[:n_max]
