"""The 9-DOF glove-hand-arm model (second paper; :mod:`handarm.fem.glove_arm`) as a diagnosis family.

Glove family (:class:`GloveFamily`; the 9-DOF model of :mod:`handarm.fem.glove_arm`)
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

from handarm.analysis.diagnosis.family import LOG3, Candidate, compatible, physical, strap_candidate
from handarm.fem.glove_arm import OUTPUT_LOCATIONS, SEGMENT_DOF, topology, values
from handarm.fem.lumped import mount_transmissibility, transmissibility_modal
from handarm.geometry.sensors import channel_name


class GloveFamily:
    """The 9-DOF glove-hand-arm model as a diagnosis family (bare-hand base); see the module docstring."""

    name = "glove"
    model_accuracy = 0.0
    base_names = ("arm_stiffness_factor", "arm_damping_factor", "gain")
    DOF_OF = SEGMENT_DOF
    JOINT_SPRINGS = {"wrist": ("k10",), "elbow": ("k11",), "shoulder": ("k12",)}
    GLOVE_KC = ("k5", "k6", "k7", "k9", "c5", "c6", "c7", "c9")
    ARM_K = ("k1", "k2", "k3", "k4", "k8", "k10", "k11", "k12", "Ka", "Ks", "Kb")
    ARM_C = ("c1", "c2", "c3", "c4", "c8", "c10", "c11", "c12", "Ca", "Cs", "Cb")

    def __init__(self, params: dict | None = None):
        self.top = topology()
        self.bare = values(params, glove="bare")
        self.air1 = values(params, glove="air1")
        self.locations = OUTPUT_LOCATIONS
        self.channels = tuple(channel_name(loc, "z") for loc in OUTPUT_LOCATIONS)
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
        out += [strap_candidate(loc) for loc in ("palm", "wrist", "elbow", "shoulder")]
        out += [Candidate("joint_stiffness", j, ("log_k_factor",), (0.0,), (-np.log(10.0),), (np.log(10.0),),
                          ((np.log(0.3),), (np.log(3.0),)), "joint spring changed") for j in self.JOINT_SPRINGS]
        return out

    compatible = staticmethod(compatible)
    physical = staticmethod(physical)

    def predict(self, base_x, effects, f_hz) -> np.ndarray:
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
            T[:, self.channels.index(channel_name(loc, "z"))] *= mount_transmissibility(f_hz, f0, z)
        return T
