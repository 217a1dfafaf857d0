"""Lumped models in the virtual laboratory: the glove-hand-arm model (second paper) with the laboratory's effects.

Its state-space eigenvectors (:func:`handarm.fem.lumped.state_space_modes`) give the poles and residues directly,
non-proportional damping included.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from handarm.core.errors import ParameterError
from handarm.fem.glove_arm import values as glove_values
from handarm.fem.lumped import GROUND, Connection, Dof, state_space_modes
from handarm.lab.effects import SIGNAL_EFFECTS
from handarm.lab.pole_residue import PoleResidue


def lumped_base_model(top, values, outputs=None) -> PoleResidue:
    """Pole-residue model of a lumped topology (``handarm.fem.lumped``), handle motion -> output motion."""
    mu, left, rk, rc, off, names = state_space_modes(top, values)
    mu, left, rk, rc = mu[0], left[0], rk[0], rc[0]
    # (rk + s rc) / (s - mu) = rc + (rk + mu rc) / (s - mu)
    R = (rk + mu * rc)[:, None] * left
    D = off + rc @ left
    keep = list(range(len(names))) if outputs is None else [names.index(o) for o in outputs]
    return PoleResidue(mu, R[:, keep].astype(complex), np.real(D[keep]), tuple(names[i] for i in keep))


def lumped_with_effects(top, values: dict, effects=(), dof_of: dict[str, str] | None = None):
    """A lumped topology and values with effects applied (lab side; the analysis model never sees these).

    ``point_mass``: ``value`` kg rigidly fixed to the DOF at ``location``; ``region``: the connection named
    ``region`` has its ``property`` (``k`` or ``c``) multiplied by ``value``; ``absorber``: a new DOF of mass
    ``value`` on a spring-dashpot (``f_hz``, ``zeta``) to the DOF at ``location``; ``mount``: the same at the
    sensor point of ``location``, which its output then reads. ``dof_of`` maps locations to
    DOF names (default: the location is a DOF name). Strap, misalignment and spring-free effects act in
    :func:`measure`.
    """
    dof_of = dof_of or {}
    values = dict(values)
    dofs, cons, attached, outputs = list(top.dofs), list(top.connections), dict(top.attached), dict(top.outputs)
    for n, e in enumerate(effects):
        dof = dof_of.get(e.location, e.location)
        if e.kind == "mount" and e.location not in outputs:
            raise ParameterError("effect.location", f"no sensor at {e.location!r}; known: {', '.join(outputs)}")
        if e.kind in ("point_mass", "absorber", "spring", "dashpot") and dof not in top.names:
            raise ParameterError("effect.location", f"unknown location {e.location!r}")
        if e.kind == "point_mass":
            attached[f"m_effect{n}"] = dof
            values[f"m_effect{n}"] = np.asarray(e.value, float)
        elif e.kind == "region":
            con = next((c for c in top.connections if c.name == e.region), None)
            if con is None or e.property not in ("k", "c"):
                raise ParameterError("effect.region", f"unknown connection {e.region!r} or property {e.property!r}")
            key = getattr(con, e.property)
            values[key] = np.asarray(values[key], float) * e.value
        elif e.kind in ("absorber", "mount"):
            w = 2 * np.pi * e.f_hz
            dofs.append(Dof(f"z_abs{n}", "translation", f"m_abs{n}"))
            point = dict(outputs[e.location]) if e.kind == "mount" else {dof: 1.0}
            cons.append(Connection(f"absorber{n}", f"k_abs{n}", f"c_abs{n}", {f"z_abs{n}": 1.0}, point))
            values |= {f"m_abs{n}": np.asarray(e.value, float), f"k_abs{n}": np.asarray(e.value * w**2),
                       f"c_abs{n}": np.asarray(2 * e.zeta * e.value * w)}
            if e.kind == "mount":  # the sensor rides on the mass
                outputs[e.location] = {f"z_abs{n}": 1.0}
        elif e.kind in ("spring", "dashpot"):
            other = dof_of.get(e.to, e.to) if e.to else GROUND
            if other != GROUND and other not in top.names:
                raise ParameterError("effect.to", f"unknown location {e.to!r}")
            cons.append(Connection(f"effect{n}", f"k_effect{n}", f"c_effect{n}", {dof: 1.0}, {other: 1.0}))
            k, c = (e.value, 0.0) if e.kind == "spring" else (0.0, e.value)
            values |= {f"k_effect{n}": np.asarray(k, float), f"c_effect{n}": np.asarray(c, float)}
        elif e.kind == "glove":
            air = glove_values(glove="air1")
            for key in ("k5", "k6", "k7", "k9", "c5", "c6", "c7", "c9"):
                values[key] = air[key] * e.value
            for i in range(1, 6):
                values[f"mg{i}"] = air[f"mg{i}"]
        elif e.kind not in SIGNAL_EFFECTS:
            raise ParameterError("effect.kind", f"{e.kind!r} is not available for lumped models")
    return dataclasses.replace(top, dofs=tuple(dofs), connections=tuple(cons), attached=attached,
                               outputs=outputs), values
