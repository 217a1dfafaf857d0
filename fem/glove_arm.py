"""The glove-hand-arm lumped model of the second source paper (Ji, "Biodynamic modelling of the glove-arm system").

The paper's Fig. 1 and its equation 5 are not in the text; the model is reconstructed from its description and
nomenclature, and every choice is stated here.

Posture and coordinates
-----------------------
Bent arm, elbow at 90 deg: the upper arm hangs vertically from the shoulder, the forearm is horizontal along the
handle's z axis (the excitation axis), the hand grips the handle. Small motions along z; rotations are positive
when they move points above the pivot towards +z, so a point at height ``y`` above a body's pivot or centre of
mass moves ``theta * y``.

Nine degrees of freedom (paper, section 2.1)
--------------------------------------------
``z_f1`` index finger bone, ``z_f2`` middle finger bone, ``z_p`` palm (bone), ``z_tf`` finger skin tissue,
``z_tp`` palm skin tissue, ``z_fa`` forearm, ``z_ua`` upper arm (centre of mass), ``th_ua`` upper arm rotation
about its centre of mass, ``th_b`` trunk rotation about the pelvic joint.

Connections (spring ``k_i`` and dashpot ``c_i`` in parallel; Table 3's values by default)
-----------------------------------------------------------------------------------------
- glove, finger side: handle - finger skin (``k7, c7``); glove, palm side: handle - palm skin (``k9, c9``). The
  paper: "k7 and c7 characterize the glove properties associated with the index and middle fingers, while k9
  and c9 describe those related to the palm region".
- glove segments: index finger - palm (``k5, c5``; the paper couples mg1 and mg3) and middle finger - palm
  (``k6, c6``; mg2 and mg3).
- finger skin - index finger bone (``k1, c1``), finger skin - middle finger bone (``k2, c2``);
  index finger - palm (``k3, c3``), middle finger - palm (``k4, c4``) (Table 1 of the paper).
- palm skin - palm (``k8, c8``: the one tissue link Table 1 leaves unnamed).
- wrist: palm - forearm (``k10, c10``, the paper's k_w/c_w; no rotational stiffness at the wrist, as stated).
- elbow: forearm - upper arm at the elbow point ``z_ua + th_ua (h_e - h_ua)`` (``k11, c11``, k_e/c_e).
- shoulder: upper arm at the shoulder point ``z_ua + th_ua (h_s - h_ua)`` - trunk at the shoulder height
  ``h_s th_b`` (``k12, c12``, k_s/c_s).
- rotational: ``Ka, Ca`` the elbow-lumped rotational stiffness of the upper arm (to ground: it lumps the
  forearm's restraint), ``Ks, Cs`` the shoulder joint (upper arm relative to trunk), ``Kb, Cb`` the pelvic joint
  (trunk to ground).

Glove masses (Table 2, Air1): "seven mass blocks, each attached to the index finger, middle finger, palm, finger
skin, palm skin, and both sides of the tool handle": mg1 -> index finger, mg2 -> middle finger, mg3 -> palm,
mg4 -> finger skin, mg5 -> palm skin, mg6 and mg7 -> the handle (prescribed motion: they change no
transmissibility). Bare hand: glove masses zero, the glove-segment couplings k5, k6 (and c5, c6) removed and the
glove layers k7, k9 replaced by a rigid contact (1e8 N/m), so the skin follows the handle.

Arm masses (not in the paper; "based on the parameters reported by Dong"): Dempster's segment fractions of a
72.2 kg body (Table 1 of the first paper) as tabulated by Winter 2009, Table 4.1 (hand 0.006, forearm 0.016,
upper arm 0.028 with radius of gyration 0.322 L about its centre of mass at 0.436 L from the shoulder; half the
trunk 0.497 / 2 with radius of gyration ~0.5 of the 0.50 m trunk about the hip). The hand mass is split as
fingers (index 0.022 kg, middle 0.025 kg bone), finger skin 0.015 kg, palm skin 0.030 kg, palm the rest.
Heights above the pelvic joint: shoulder 0.50 m (0.288 x 1.74 m), elbow 0.215 m (upper arm 0.285 m).
"""

from __future__ import annotations

import numpy as np

from handarm.core.errors import ParameterError
from handarm.core.reference import glove_table2, glove_table3
from handarm.fem.lumped import GROUND, HANDLE, Connection, Dof, Topology, check_values, normal_modes
from handarm.fem.lumped import driving_point as lumped_driving_point

H_S = 0.50  # shoulder height above the pelvic joint (m)
L_UA = 0.285  # upper arm length (m)
H_E = H_S - L_UA  # elbow (and forearm, hand, handle) height
H_UA = H_S - 0.436 * L_UA  # upper arm centre of mass
#: The model's output points (its measurement locations), in output order.
OUTPUT_LOCATIONS = ("index_finger", "middle_finger", "palm", "wrist", "elbow", "shoulder")
#: The DOF a point mass or absorber at a hand-arm location is attached to (the finger bones, the palm skin under
#: the palm adapter, the forearm for the wrist strap).
SEGMENT_DOF = {"index_finger": "z_f1", "middle_finger": "z_f2", "palm": "z_tp", "wrist": "z_fa"}

MASSES = {
    "m_f1": 0.022, "m_f2": 0.025, "m_tf": 0.015, "m_tp": 0.030,
    "m_p": 0.006 * 72.2 - 0.022 - 0.025 - 0.015 - 0.030,
    "m_fa": 0.016 * 72.2,
    "m_ua": 0.028 * 72.2,
    "I_ua": 0.028 * 72.2 * (0.322 * L_UA) ** 2,
    "I_b": 0.5 * 0.497 * 72.2 * (0.5 * H_S) ** 2 + 0.5 * 0.497 * 72.2 * (0.5 * H_S) ** 2,
}


def topology() -> Topology:
    """The declared 9-DOF glove-hand-arm topology (see the module docstring for every choice)."""
    T, R = "translation", "rotation"
    dofs = (Dof("z_f1", T, "m_f1"), Dof("z_f2", T, "m_f2"), Dof("z_p", T, "m_p"), Dof("z_tf", T, "m_tf"),
            Dof("z_tp", T, "m_tp"), Dof("z_fa", T, "m_fa"), Dof("z_ua", T, "m_ua"), Dof("th_ua", R, "I_ua"),
            Dof("th_b", R, "I_b"))
    elbow_pt = {"z_ua": 1.0, "th_ua": H_E - H_UA}
    shoulder_pt = {"z_ua": 1.0, "th_ua": H_S - H_UA}
    cons = (
        Connection("glove_finger", "k7", "c7", {HANDLE: 1.0}, {"z_tf": 1.0}),
        Connection("glove_palm", "k9", "c9", {HANDLE: 1.0}, {"z_tp": 1.0}),
        Connection("glove_index_palm", "k5", "c5", {"z_f1": 1.0}, {"z_p": 1.0}),
        Connection("glove_middle_palm", "k6", "c6", {"z_f2": 1.0}, {"z_p": 1.0}),
        Connection("skin_index", "k1", "c1", {"z_tf": 1.0}, {"z_f1": 1.0}),
        Connection("skin_middle", "k2", "c2", {"z_tf": 1.0}, {"z_f2": 1.0}),
        Connection("index_palm", "k3", "c3", {"z_f1": 1.0}, {"z_p": 1.0}),
        Connection("middle_palm", "k4", "c4", {"z_f2": 1.0}, {"z_p": 1.0}),
        Connection("skin_palm", "k8", "c8", {"z_tp": 1.0}, {"z_p": 1.0}),
        Connection("wrist", "k10", "c10", {"z_p": 1.0}, {"z_fa": 1.0}),
        Connection("elbow", "k11", "c11", {"z_fa": 1.0}, elbow_pt),
        Connection("shoulder", "k12", "c12", shoulder_pt, {"th_b": H_S}),
        Connection("elbow_rot", "Ka", "Ca", {"th_ua": 1.0}, {GROUND: 1.0}),
        Connection("shoulder_rot", "Ks", "Cs", {"th_ua": 1.0}, {"th_b": 1.0}),
        Connection("pelvis_rot", "Kb", "Cb", {"th_b": 1.0}, {GROUND: 1.0}),
    )
    outputs = {"index_finger": {"z_f1": 1.0}, "middle_finger": {"z_f2": 1.0}, "palm": {"z_tp": 1.0},
               "wrist": {"z_fa": 1.0}, "elbow": elbow_pt, "shoulder": shoulder_pt}
    attached = {"mg1": "z_f1", "mg2": "z_f2", "mg3": "z_p", "mg4": "z_tf", "mg5": "z_tp"}
    return Topology(dofs, cons, outputs, attached)


STIFFNESS = [f"k{i}" for i in range(1, 13)] + ["Ka", "Ks", "Kb"]
DAMPING = [f"c{i}" for i in range(1, 13)] + ["Ca", "Cs", "Cb"]
IDENTIFIED = STIFFNESS + DAMPING


def paper_parameters() -> dict[str, float]:
    """Table 3 (PSO-identified stiffness and damping) of the second paper."""
    return dict(glove_table3())


def air1_masses() -> dict[str, float]:
    """Table 2 (Air1 glove masses) of the second paper; mg6, mg7 sit on the handle."""
    return dict(glove_table2())


def values(params: dict[str, float] | None = None, *, glove: str | dict = "air1") -> dict[str, np.ndarray]:
    """All model values: masses, glove masses and stiffness/damping (``params`` overrides Table 3).

    ``glove`` is ``"air1"``, ``"bare"`` or a dict of glove masses ``mg1..mg5``.
    """
    v: dict[str, np.ndarray] = {k: np.asarray(x, float) for k, x in MASSES.items()}
    p = paper_parameters()
    if params:
        unknown = set(params) - set(p)
        if unknown:
            raise ParameterError(sorted(unknown)[0], f"unknown glove-arm parameter; known: {IDENTIFIED}")
        p.update(params)
    v.update({k: np.asarray(x, float) for k, x in p.items()})
    if glove == "bare":
        v.update({f"mg{i}": np.asarray(0.0) for i in range(1, 6)})
        for k in ("k5", "k6", "c5", "c6"):
            v[k] = np.zeros_like(v[k])
        for k in ("k7", "k9"):
            v[k] = np.full_like(v[k], 1e8)
    else:
        g = air1_masses() if glove == "air1" else dict(glove)
        v.update({f"mg{i}": np.asarray(float(g.get(f"mg{i}", 0.0))) for i in range(1, 6)})
    check_values(v)
    return v


#: Where each connection's dashpot dissipates (absorbed power per segment; the glove is its own segment).
CONNECTION_SEGMENT = {
    "glove_finger": "glove", "glove_palm": "glove", "glove_index_palm": "glove", "glove_middle_palm": "glove",
    "skin_index": "fingers", "skin_middle": "fingers", "index_palm": "fingers", "middle_palm": "fingers",
    "skin_palm": "palm", "wrist": "wrist", "elbow": "elbow", "elbow_rot": "elbow", "shoulder": "shoulder",
    "shoulder_rot": "shoulder", "pelvis_rot": "trunk",
}
#: Segments of :data:`CONNECTION_SEGMENT`, distal first.
SEGMENTS = ("glove", "fingers", "palm", "wrist", "elbow", "shoulder", "trunk")


def driving_point(f_hz, params: dict[str, float] | None = None, *, glove: str | dict = "air1"
                  ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Handle force per unit handle displacement (n_f,) of the glove-hand-arm model along z_h and the power
    absorbed per segment (``segment -> (n_f,)``, W per (m/s^2 rms)^2; :func:`handarm.fem.lumped.driving_point`).

    The glove masses on the handle side (mg6, mg7; zero for Air1 in Table 2) move with the handle, so they are
    part of what the handle drives: they count in the driving-point force (unlike in a transmissibility).
    """
    v = values(params, glove=glove)
    g = {} if glove == "bare" else (air1_masses() if glove == "air1" else dict(glove))
    handle = float(g.get("mg6", 0.0)) + float(g.get("mg7", 0.0))
    force, power = lumped_driving_point(topology(), v, f_hz, handle_mass=handle)
    by_segment = {s: np.zeros(force.shape[1]) for s in SEGMENTS}
    for con, p in power.items():
        by_segment[CONNECTION_SEGMENT[con]] += p[0]
    return force[0], by_segment


#: What each DOF is, in words (its mass: the module docstring).
DOF_LABELS = {"z_f1": "index finger", "z_f2": "middle finger", "z_p": "palm", "z_tf": "finger skin",
              "z_tp": "palm skin", "z_fa": "forearm", "z_ua": "upper arm", "th_ua": "upper-arm rotation",
              "th_b": "trunk rotation"}


def hand_arm_modes(params: dict[str, float] | None = None, *, glove: str | dict = "bare") -> list[dict]:
    """The model's undamped modes with the handle held still (:func:`handarm.fem.lumped.normal_modes`): each
    mode's frequency (Hz), the DOF with the largest share of its kinetic energy, that DOF in words
    (:data:`DOF_LABELS`) and the share. With the bare hand (the default) these are the second paper's hand-arm
    modes, its Table 3 parameters on this module's masses (bent arm, elbow at 90 deg)."""
    top = topology()
    f, energy = normal_modes(top, values(params, glove=glove))
    out = []
    for fi, e in zip(f, energy):
        i = int(np.argmax(e))
        out.append({"frequency_hz": float(fi), "dof": top.dofs[i].name, "label": DOF_LABELS[top.dofs[i].name],
                    "share": float(e[i])})
    return out
