"""The model families a diagnosis fits, and their libraries of candidate effects.

A family provides ``name``, ``channels``, the base (nuisance) parameters ``base_x0/base_lower/base_upper``,
``candidates()``, ``compatible(candidate, accepted)``, ``predict(base_x, effects, f_hz)`` (complex
transmissibility per channel) and ``physical(candidate, x, sd)`` (parameters in physical units). Fit units are
logarithms for factors, frequencies and damping ratios (relative scale, positivity) and kg or loss factor where
zero must be reachable.

FE family (:class:`FEFamily`; the reduced arm of :mod:`handarm.fem.reduced`)
    Base: the project's (calibrated) material parameters; the fit adjusts Rayleigh ``alpha`` and ``beta``
    (no measurement-independent source gives the damping). Library:

    - ``shoulder_mobility`` (fixed-shoulder base only): release the clamped trunk, trunk modulus factor free
      (first paper, section 2.1.2: the fixed-shoulder model lacks the ~12 Hz mode);
    - ``point_mass@<palm|wrist|elbow|shoulder>``: mass (kg) at the sensor node (accelerometer + strap);
    - ``strap@<wrist|elbow|shoulder>``: the sensor on a compliant mount, a base-excited oscillator
      (frequency, damping ratio) between skin and accelerometer (ISO 5349-2 warns of strap/skin resonances);
    - ``joint_stiffness@<wrist|elbow|shoulder>_joint``: modulus factor of one joint band;
    - ``stiffening@<palm|forearm|upper_arm>_muscle``: modulus factor of one muscle region (grip and push
      force stiffen the contracted muscles; Adewusi et al. 2010, Aldien et al. 2006);
    - ``tissue_damping``: a constant loss factor added to every mode (hysteretic, frequency-independent tissue
      loss instead of Rayleigh's frequency-dependent one).

Glove family (:class:`GloveFamily`; the 9-DOF model of :mod:`handarm.analysis.glove`)
    Base: the bare-hand model with the paper's Table 3 values; the fit adjusts one stiffness and one damping
    factor on every arm connection. Library: ``glove_layer`` (the Air1 glove's elements with a stiffness/damping
    factor and a mass factor), ``point_mass@<index_finger|middle_finger|palm|wrist>``,
    ``strap@<palm|wrist|elbow|shoulder>``, ``joint_stiffness@<wrist|elbow|shoulder>`` (factor on that
    connection's spring(s)). The frequency-dependent damping candidate is FE-only (the lumped model has one
    dashpot per connection already).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from handarm.analysis.diagnosis import Candidate
from handarm.fem.lumped import mount_transmissibility as strap_tf

LOG3 = float(np.log(3.0))
STRAP_STARTS = tuple((float(np.log(f)), float(np.log(0.1))) for f in np.geomspace(15.0, 600.0, 14))


def _strap(location: str) -> Candidate:
    return Candidate("strap", location, ("log_f_hz", "log_zeta"), (float(np.log(100.0)), float(np.log(0.1))),
                     (float(np.log(8.0)), float(np.log(0.01))), (float(np.log(1500.0)), float(np.log(0.7))),
                     STRAP_STARTS, "sensor on a compliant mount (strap/skin resonance)")


def _physical(c: Candidate, x, sd) -> dict:
    out = {"effect": c.label}
    for name, v, s in zip(c.names, np.asarray(x, float), np.asarray(sd, float)):
        if name.startswith("log_"):
            # a log parameter: value and a multiplicative one-sigma factor
            out[name[4:]] = float(np.exp(v))
            out[name[4:] + "_sd_factor"] = float(np.exp(min(s, 50.0))) if np.isfinite(s) else None
        else:
            out[name] = float(v)
            out[name + "_sd"] = float(s) if np.isfinite(s) else None
    return out


def _compatible(c: Candidate, accepted: list[Candidate]) -> bool:
    # one effect per family and location; one strap per location; one glove layer, one damping model
    return all(a.label != c.label for a in accepted)


class FEFamily:
    """The FE arm (reduced) as a diagnosis family; see the module docstring."""

    name = "fe"
    #: relative accuracy of the reduced arm against full FE solutions (95th percentile 1-2e-3 over modifications)
    model_accuracy = 2e-3
    LOCATIONS = ("palm", "wrist", "elbow", "shoulder")
    JOINTS = ("wrist_joint", "elbow_joint", "shoulder_joint")
    MUSCLES = ("palm_muscle", "forearm_muscle", "upper_arm_muscle")

    def __init__(self, model, params, condition: str = "shoulder_motion", damping=None, *, data=None):
        from handarm.fem.harmonic import default_damping
        from handarm.fem.reduced import CHANNEL_PROBES, BasisData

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
        from handarm.fem.reduced import ReducedArm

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
                          ((0.01,), (0.05,), (0.15,)), "mass at the sensor node") for loc in self.LOCATIONS]
        out += [_strap(loc) for loc in ("wrist", "elbow", "shoulder")]
        out += [Candidate("joint_stiffness", j, ("log_E_factor",), (0.0,), (-np.log(10.0),), (np.log(10.0),),
                          ((np.log(0.4),), (0.0,), (np.log(2.5),)), "joint band modulus changed")
                for j in self.JOINTS]
        out += [Candidate("stiffening", r, ("log_E_factor",), (0.0,), (-np.log(2.0),), (np.log(4.0),),
                          ((np.log(0.7),), (np.log(1.5),)), "muscle region stiffened (grip/push)")
                for r in self.MUSCLES]
        out.append(Candidate("tissue_damping", "", ("eta",), (0.02,), (0.0,), (0.5,),
                             description="constant loss factor on every mode"))
        return out

    compatible = staticmethod(_compatible)
    physical = staticmethod(_physical)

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
        from handarm.fem.reduced import Modification
        from handarm.fem.system import Rayleigh

        self.n_predictions += 1
        alpha, beta, gain = np.exp(base_x)
        regions, kw = self._structure(effects)
        eta = sum(float(x[0]) for c, x in effects if c.family == "tissue_damping")
        mod = Modification(**kw, damping=Rayleigh(float(alpha), float(beta)), eta=eta)
        T = gain * self.arm(regions).transmissibility(mod, f_hz)
        for c, x in effects:
            if c.family == "strap":
                tf = strap_tf(f_hz, float(np.exp(x[0])), float(np.exp(x[1])))
                for i, ch in enumerate(self.channels):
                    if ch.startswith(c.location + "."):
                        T[:, i] *= tf
        return T

    def frequencies(self, effects, n_max: int = 60) -> np.ndarray:
        """Natural frequencies (Hz) of the base model with effects (damping and straps do not change them)."""
        from handarm.fem.reduced import Modification

        regions, kw = self._structure(effects)
        f, _ = self.arm(regions).modes(Modification(**kw))
        return f[:n_max]


class GloveFamily:
    """The 9-DOF glove-hand-arm model as a diagnosis family (bare-hand base); see the module docstring."""

    name = "glove"
    model_accuracy = 0.0
    DOF_OF = {"index_finger": "z_f1", "middle_finger": "z_f2", "palm": "z_tp", "wrist": "z_fa"}
    JOINT_SPRINGS = {"wrist": ("k10",), "elbow": ("k11",), "shoulder": ("k12",)}
    GLOVE_KC = ("k5", "k6", "k7", "k9", "c5", "c6", "c7", "c9")
    ARM_K = ("k1", "k2", "k3", "k4", "k8", "k10", "k11", "k12", "Ka", "Ks", "Kb")
    ARM_C = ("c1", "c2", "c3", "c4", "c8", "c10", "c11", "c12", "Ca", "Cs", "Cb")

    def __init__(self, params: dict | None = None):
        from handarm.analysis.glove import LOCATIONS, topology, values

        self.top = topology()
        self.bare = values(params, glove="bare")
        self.air1 = values(params, glove="air1")
        self.locations = LOCATIONS
        self.channels = tuple(f"{loc}.z" for loc in LOCATIONS)
        # base: log stiffness factor, log damping factor (arm connections), log gain (calibration, +-10 %)
        self.base_x0 = np.zeros(3)
        self.base_lower = np.array([-LOG3, -LOG3, -0.1])
        self.base_upper = np.array([LOG3, LOG3, 0.1])

    def candidates(self) -> list[Candidate]:
        out = [Candidate("glove_layer", "", ("log_kc_factor", "log_mass_factor"), (0.0, 0.0), (-LOG3, -LOG3),
                         (LOG3, LOG3), ((0.0, 0.0), (np.log(0.5), 0.0), (np.log(2.0), 0.0)),
                         "a glove between hand and handle (Air1 elements, scaled)")]
        out += [Candidate("point_mass", loc, ("mass_kg",), (0.01,), (0.0,), (0.3,), ((0.005,), (0.02,), (0.08,)),
                          "mass on the segment") for loc in self.DOF_OF]
        out += [_strap(loc) for loc in ("palm", "wrist", "elbow", "shoulder")]
        out += [Candidate("joint_stiffness", j, ("log_k_factor",), (0.0,), (-np.log(10.0),), (np.log(10.0),),
                          ((np.log(0.3),), (np.log(3.0),)), "joint spring changed") for j in self.JOINT_SPRINGS]
        return out

    compatible = staticmethod(_compatible)
    physical = staticmethod(_physical)

    def predict(self, base_x, effects, f_hz) -> np.ndarray:
        from handarm.fem.lumped import transmissibility_modal

        v = dict(self.bare)
        sk, sc, gain = np.exp(base_x)
        for k in self.ARM_K:
            v[k] = v[k] * sk
        for c in self.ARM_C:
            v[c] = v[c] * sc
        top, straps = self.top, []
        for cand, x in effects:
            if cand.family == "glove_layer":
                f_kc, f_m = np.exp(x)
                for k in self.GLOVE_KC:
                    v[k] = self.air1[k] * f_kc
                for i in range(1, 6):
                    v[f"mg{i}"] = self.air1[f"mg{i}"] * f_m
            elif cand.family == "point_mass":
                name = f"m_add_{cand.location}"
                top = dataclasses.replace(top, attached={**top.attached, name: self.DOF_OF[cand.location]})
                v[name] = np.asarray(float(x[0]))
            elif cand.family == "joint_stiffness":
                for k in self.JOINT_SPRINGS[cand.location]:
                    v[k] = v[k] * np.exp(x[0])
            elif cand.family == "strap":
                straps.append((cand.location, float(np.exp(x[0])), float(np.exp(x[1]))))
        T = gain * transmissibility_modal(top, v, f_hz)[0]
        for loc, f0, z in straps:
            T[:, self.channels.index(loc + ".z")] *= strap_tf(f_hz, f0, z)
        return T
