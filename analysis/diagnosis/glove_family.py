"""The 9-DOF glove-hand-arm model (second paper; :mod:`handarm.fem.glove_arm`) as a diagnosis family.

Glove family (:class:`GloveFamily`; the 9-DOF model of :mod:`handarm.fem.glove_arm`)
    Base: the bare-hand model with the paper's Table 3 values; the fit adjusts one stiffness and one damping
    factor on every arm connection. Library: ``glove_layer`` (the Air1 glove's elements with a stiffness/damping
    factor and a mass factor), ``point_mass@<index_finger|middle_finger|palm|wrist>``,
    ``strap@<palm|wrist|elbow|shoulder>`` (the sensor on a mount with its mass, its reaction on the arm: a DOF
    on a spring-dashpot at the sensor point, read by the channel; mass 0 is the massless strap filter),
    ``upstream`` (one oscillator on every channel: a resonance between the recorded handle and the arm;
    ``upstream@2nd`` the path's next one),
    ``joint_stiffness@<wrist|elbow|shoulder>`` (factor on that connection's spring(s)). The frequency-dependent
    damping candidate is FE-only (the lumped model has one dashpot per connection already).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from handarm.analysis.diagnosis.family import (
    LOG3,
    MIN_MOUNT_KG,
    Candidate,
    compatible,
    mount_candidate,
    physical,
    upstream_candidate,
)
from handarm.fem.glove_arm import OUTPUT_LOCATIONS, SEGMENT_DOF, topology, values
from handarm.fem.lumped import Connection, Dof, mount_transmissibility, transmissibility_modal
from handarm.geometry.sensors import channel_name


def _with_mount(top, v: dict, location: str, m: float, f0: float, zeta: float):
    """The topology with a mount at ``location``: a DOF of mass ``m`` on a spring-dashpot of frequency ``f0``
    and damping ratio ``zeta`` to the sensor point, which the location's channel now reads."""
    w = 2 * np.pi * f0
    name = f"z_mount_{location}"
    dofs = top.dofs + (Dof(name, "translation", f"m_{name}"),)
    cons = top.connections + (Connection(f"mount_{location}", f"k_{name}", f"c_{name}", {name: 1.0},
                                         dict(top.outputs[location])),)
    v = {**v, f"m_{name}": np.asarray(m), f"k_{name}": np.asarray(m * w**2), f"c_{name}": np.asarray(2 * zeta * m * w)}
    return dataclasses.replace(top, dofs=dofs, connections=cons, outputs={**top.outputs, location: {name: 1.0}}), v


class GloveFamily:
    """The 9-DOF glove-hand-arm model as a diagnosis family (bare-hand base); see the module docstring."""

    name = "glove"
    model_accuracy = 0.0
    base_names = ("arm_stiffness_factor", "arm_damping_factor", "gain")
    #: share of the excess error for "mostly explained": set between what a 60-case blind glove study's
    #: out-of-library cases reached (an absorber on the wrist or palm: at most 0.23) and its form-mismatched
    #: cases (two-resonance excitation paths 0.56-0.70, a mass wobbling on a finger 0.69-0.89)
    mostly = 0.5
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
        out += [mount_candidate(loc) for loc in ("palm", "wrist", "elbow", "shoulder")]
        out += [upstream_candidate(), upstream_candidate(second=True)]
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
            elif cand.family == "strap" and float(x[0]) >= MIN_MOUNT_KG:
                top, v = _with_mount(top, v, cand.location, float(x[0]), float(np.exp(x[1])), float(np.exp(x[2])))
            elif cand.family in ("strap", "upstream"):
                straps.append((cand.location if cand.family == "strap" else "", float(np.exp(x[-2])),
                               float(np.exp(x[-1]))))
        T = gain * transmissibility_modal(top, v, f_hz)[0]
        for loc, f0, z in straps:
            cols = [self.channels.index(channel_name(loc, "z"))] if loc else list(range(len(self.channels)))
            T[:, cols] *= mount_transmissibility(f_hz, f0, z)[:, None]  # one channel, or every one (upstream)
        return T
