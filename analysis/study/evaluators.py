"""The models a study runs, each split into a heavy ``prepare`` (once, on the client; its state is scattered once
to every worker) and a light ``evaluate(state, x)`` (one sample, on a worker).

- :class:`FEMaterials`: an FE condition whose samples change only material properties. They share one mesh and
  its unit region matrices, so every sample is a dense eigenproblem on a Ritz basis (:class:`~handarm.fem.
  reduced_modal.ModalRitz`) built at the median sample. Table 2's ranges are wider than the basis's derivative
  vectors reach (a trabecular modulus range of 24x), so the basis is grown greedily: the full modes of the
  design's extreme samples join it, then full FE solves of further samples check it, and a sample that misses the
  tolerance joins it too, until the checks pass. The checked samples that never joined the basis are the honest
  validation, reported as ``check`` (frequencies within ``tolerance``, 1e-3 by default).
- :class:`FEGeometry`: samples that change the subject's measurements or the elbow angle re-mesh, assemble and
  solve 20 modes with the sparse-Cholesky shift-invert; shapes are compared at corresponding probe points. With
  ``outputs = ["modes", "table4"]`` each sample also gets its resonances at the sensors, counted as the experiment
  counted them (:func:`handarm.analysis.fidelity.model_resonances`: handle-driven transmissibility to the six
  measured channels, ``grip`` held or free_y), and their score against Table 4 (matched, model resonances,
  precision, chance mean and p); a material study that asks for them runs on this full evaluator.
- :class:`Glove`: the glove-hand-arm lumped model of the second paper (undamped modes, ISO 10819-style TR_M and
  TR_H at the palm).
- :class:`Chain`: a fixed-free spring-mass chain, a verification model with closed-form frequencies.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla

from handarm.core.errors import ParameterError
from handarm.fem.materials import MATERIALS, Parameters, resolve_parameters


@dataclass
class Output:
    """One sample's result: frequencies (Hz, ascending), the vectors its modes are tracked by (columns), and
    further scalar outputs."""

    frequencies: np.ndarray
    shapes: np.ndarray
    values: dict[str, float] = dataclasses.field(default_factory=dict)


def _apply_materials(params: Parameters, x: Mapping[str, float]) -> Parameters:
    """``params`` with the ``material.E`` / ``region.E`` (and ``rho``) inputs of ``x`` applied."""
    overrides = dict(params.overrides)
    for name, v in x.items():
        head, _, prop = name.partition(".")
        if prop not in ("E", "rho") or head == "subject":
            continue
        if head in MATERIALS:
            params = params.with_material(head, **{prop: v})
        else:
            base = overrides.get(head) or params.materials[_region_material(head)]
            overrides[head] = dataclasses.replace(base, **{prop: v})
    return dataclasses.replace(params, overrides=overrides) if overrides else params


def _region_material(region: str) -> str:
    from handarm.geometry.anthropometry import subject
    from handarm.geometry.layout import build_layout

    regions = build_layout(subject("mean")).by_name
    if region not in regions:
        raise ParameterError(region, f"neither a material nor a region; regions: {', '.join(regions)}")
    return regions[region].material


class Evaluator:
    """What every model of a study shares: its settings, its input names, the check its ``prepare`` reports, and
    whether one sample takes seconds (``heavy``: one sample per task)."""

    heavy = False

    def __init__(self, model: Mapping[str, Any], inputs: Sequence[str]):
        self.settings, self.inputs = dict(model), list(inputs)
        self.check: dict = {}

    def prepare(self, samples: list[dict[str, float]], centre: dict[str, float]) -> dict:
        """The state every worker receives once (the default: only the MAC weight, none)."""
        return {"settings": self.settings, "weight": None}


class FEMaterials(Evaluator):
    """An FE condition on a greedily grown Ritz basis (module docstring)."""

    def __init__(self, model: Mapping[str, Any], inputs: Sequence[str]):
        super().__init__(model, inputs)
        self.n_modes = int(model.get("n_modes", 20))
        self.tolerance = float(model.get("tolerance", 1e-3))

    def prepare(self, samples: list[dict[str, float]], centre: dict[str, float]) -> dict:
        from handarm.fem.modal import modal_analysis
        from handarm.fem.model import ArmModel
        from handarm.fem.reduced_modal import ModalRitz
        from handarm.geometry.anthropometry import resolve_subject

        s = self.settings
        cond = s.get("condition", "shoulder_motion")
        arm = ArmModel.of_subject(resolve_subject(s.get("subject", "mean")), mesh_size=float(s.get("mesh_size", 0.012)),
                                  elbow_angle_deg=float(s.get("elbow_angle", 180.0)))
        base = resolve_parameters(s.get("params"))
        self.arm, self.condition, self.base = arm, cond, base
        centre_params = _apply_materials(base, centre)
        groups = [self._regions(arm, name) for name in self.inputs]
        ritz = ModalRitz(arm, centre_params, cond, groups, n_modes=self.n_modes, n_extra=self.n_modes)
        E0, rho0 = arm.weights(centre_params)
        state = {"Kr": ritz.Kr, "Mr": ritz.Mr, "E0": E0, "rho0": rho0, "groups": groups, "inputs": self.inputs,
                 "n_modes": self.n_modes}

        def full(i):
            return modal_analysis(arm.system(_apply_materials(base, samples[i]), cond), self.n_modes + 5)

        def error(i, modes) -> float:
            f = evaluate_materials(state, samples[i]).frequencies
            return float(np.max(np.abs(f / modes.frequencies_hz[: self.n_modes] - 1)))

        t0 = time.perf_counter()
        u = np.array([[np.log(samples[j][n] / centre[n]) for n in self.inputs] for j in range(len(samples))])
        span = np.maximum(np.ptp(u, axis=0), 1e-12)
        far = list(np.argsort(-np.abs(u / span).sum(axis=1))[:2])
        for i in far:
            ritz.enrich(full(i).shapes)
        state["Kr"], state["Mr"] = ritz.Kr, ritz.Mr
        rng = np.random.default_rng(0)
        order = [int(i) for i in rng.permutation(len(samples)) if i not in far]
        checked, joined, passed = [], [int(i) for i in far], 0
        for i in order[: 4 * max(int(s.get("checks", 4)), 1)]:
            modes = full(i)
            e = error(i, modes)
            if e > self.tolerance:
                ritz.enrich(modes.shapes)
                state["Kr"], state["Mr"] = ritz.Kr, ritz.Mr
                joined.append(i)
                passed = 0
            else:
                checked.append((i, e))
                passed += 1
            if passed >= int(s.get("checks", 4)):
                break
        self.check = {"basis_size": int(ritz.size), "joined_basis": joined,
                      "checked": [{"sample": i, "max_rel_error": e} for i, e in checked],
                      "max_rel_error": max((e for _, e in checked), default=float("nan")),
                      "tolerance": self.tolerance, "passed": passed >= int(s.get("checks", 4)),
                      "seconds": time.perf_counter() - t0}
        state["weight"] = np.tensordot(rho0, ritz.Mr, 1)
        return state

    @staticmethod
    def _regions(arm, name: str) -> list[int]:
        head = name.partition(".")[0]
        idx = [i for i, (r, m) in enumerate(zip(arm.region_names, arm.region_materials)) if head in (r, m)]
        if not idx:
            raise ParameterError(name, f"no region of this model is {head!r}")
        return idx

    @staticmethod
    def evaluate(state: dict, x: Mapping[str, float]) -> Output:
        return evaluate_materials(state, x)


def evaluate_materials(state: dict, x: Mapping[str, float]) -> Output:
    """One material sample on the reduced arm: the region weights set from ``x``, then a dense eigenproblem."""
    E, rho = state["E0"].copy(), state["rho0"].copy()
    for name, g in zip(state["inputs"], state["groups"]):
        (E if name.endswith(".E") else rho)[g] = x[name]
    K = np.tensordot(E, state["Kr"], 1)
    M = np.tensordot(rho, state["Mr"], 1)
    lam, q = sla.eigh(K, M, subset_by_index=(0, state["n_modes"] - 1), check_finite=False)
    return Output(np.sqrt(np.maximum(lam, 0)) / (2 * np.pi), q)


class FEGeometry(Evaluator):
    """An FE condition re-meshed per sample (module docstring)."""

    heavy = True

    @staticmethod
    def evaluate(state: dict, x: Mapping[str, float]) -> Output:
        from handarm.fem.modal import modal_analysis
        from handarm.fem.model import ArmModel
        from handarm.fem.probes import probe_matrix
        from handarm.geometry.anthropometry import resolve_subject

        s = state["settings"]
        subj = resolve_subject(s.get("subject", "mean"))
        subj = subj.replace(**{k.partition(".")[2]: v for k, v in x.items() if k.startswith("subject.")})
        arm = ArmModel.of_subject(subj, elbow_angle_deg=float(x.get("elbow_angle", s.get("elbow_angle", 180.0))),
                                  mesh_size=float(s.get("mesh_size", 0.012)))
        cond = s.get("condition", "shoulder_motion")
        params = _apply_materials(resolve_parameters(s.get("params")), x)
        modes = modal_analysis(arm.system(params, cond), int(s.get("n_modes", 20)))
        values = {"dofs": float(arm.basis.N)}
        if "table4" in s.get("outputs", ()):
            from handarm.analysis.fidelity.tables import model_resonances, table4_score

            rows = model_resonances(arm, params, cond, grip=s.get("grip", "held"))
            sc = table4_score(rows, n_random=500)
            values.update({"table4_matched": float(sc.matched), "table4_model_resonances": float(sc.n_model),
                           "table4_precision": float(sc.precision), "table4_chance_mean": sc.chance_mean,
                           "table4_p_chance": sc.p_chance})
        return Output(modes.frequencies_hz, probe_matrix(arm, cond) @ modes.shapes, values)


class Glove(Evaluator):
    """The glove-hand-arm model (second paper): ``params`` inputs are Table 3 names or glove masses ``mg1-5``."""

    def prepare(self, samples, centre) -> dict:
        from handarm.fem.glove_arm import topology, values

        M = topology().assemble(values(glove=self.settings.get("glove", "air1")))[0][0]
        return {"glove": self.settings.get("glove", "air1"), "weight": M}

    @staticmethod
    def evaluate(state: dict, x: Mapping[str, float]) -> Output:
        from handarm.analysis.inverse.glove_fit import iso10819_ratios
        from handarm.fem.glove_arm import air1_masses, topology, values

        glove = state["glove"]
        masses = {k: v for k, v in x.items() if k.startswith("mg")}
        params = {k: v for k, v in x.items() if not k.startswith("mg")}
        if masses:
            glove = {**(air1_masses() if glove == "air1" else {}), **masses}
        M, K = topology().assemble(values(params, glove=glove))[:2]
        lam, phi = sla.eigh(K[0], M[0])
        tr = iso10819_ratios(params, glove=glove) if glove != "bare" else {}
        return Output(np.sqrt(np.maximum(lam, 0)) / (2 * np.pi), phi, tr)


class Chain(Evaluator):
    """A fixed-free chain ``ground -k1,c1- m1 -k2,c2- m2 ...`` (inputs ``k1..kn`` N/m, ``m1..mn`` kg, ``c1..cn``
    N s/m; nominal 1e4, 1 and 1). Outputs: undamped frequencies and each mode's damping ratio
    ``phi^T C phi / (2 omega)`` (mass-normalised ``phi``; the modal damping of a lightly damped chain)."""

    def prepare(self, samples, centre) -> dict:
        return {"n": int(self.settings.get("n_dof", 2)), "weight": None}

    @staticmethod
    def evaluate(state: dict, x: Mapping[str, float]) -> Output:
        n = state["n"]

        def matrix(p: str, nominal: float) -> np.ndarray:
            v = np.array([x.get(f"{p}{i + 1}", nominal) for i in range(n)])
            return np.diag(v + np.append(v[1:], 0.0)) - np.diag(v[1:], 1) - np.diag(v[1:], -1)

        m = np.array([x.get(f"m{i + 1}", 1.0) for i in range(n)])
        lam, phi = sla.eigh(matrix("k", 1e4), np.diag(m))
        w = np.sqrt(lam)
        zeta = np.einsum("ik,ij,jk->k", phi, matrix("c", 1.0), phi) / (2 * w)
        return Output(w / (2 * np.pi), phi * np.sqrt(m)[:, None], {f"zeta_{k + 1:02d}": float(z)
                                                                  for k, z in enumerate(zeta)})


def nominal_values(model: Mapping[str, Any]) -> dict[str, float]:
    """Nominal values that ``scale`` bounds multiply: Table 3 for the glove model, the chain's defaults."""
    if model.get("kind") == "glove":
        from handarm.fem.glove_arm import air1_masses, paper_parameters

        return {**paper_parameters(), **air1_masses()}
    if model.get("kind") == "chain":
        n = model.get("n_dof", 2)
        n = n if isinstance(n, int) and not isinstance(n, bool) and 0 < n <= 100 else 2
        return {f"{p}{i + 1}": v for p, v in (("k", 1e4), ("m", 1.0), ("c", 1.0)) for i in range(n)}
    return {}


#: The settings each model takes in a study file's ``[model]`` table.
MODEL_KEYS = {"fe": ("kind", "condition", "subject", "elbow_angle", "mesh_size", "n_modes", "params", "tolerance",
                     "checks", "outputs", "grip"),
              "glove": ("kind", "glove"), "chain": ("kind", "n_dof")}


def evaluator_for(study):
    """The evaluator of a study's model (module docstring); the FE model re-meshes when an input needs it.

    Every model setting and input name is checked here: an unknown one is an error naming it.
    """
    names = [i.name for i in study.inputs]
    kind = study.model["kind"]
    extra = sorted(set(study.model) - set(MODEL_KEYS[kind]))
    if extra:
        raise ParameterError(f"model.{extra[0]}", f"not a setting of the {kind} model; known: "
                             f"{', '.join(MODEL_KEYS[kind])}")
    from handarm.core.settings import require_int

    for key in ("n_modes", "checks", "n_dof"):
        if key in study.model:
            require_int(f"model.{key}", study.model[key], 1)
    for key in ("mesh_size", "tolerance", "elbow_angle"):
        v = study.model.get(key, 1.0)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
            raise ParameterError(f"model.{key}", f"must be a positive number, got {v!r}")
    outputs = study.model.get("outputs", ["modes"])
    if not isinstance(outputs, list) or set(outputs) - {"modes", "table4"} or (kind != "fe" and outputs != ["modes"]):
        raise ParameterError("model.outputs", f"must be a list of 'modes'{', table4' if kind == 'fe' else ''}, "
                             f"got {outputs!r}")
    if study.model.get("grip", "held") not in ("held", "free_y"):
        raise ParameterError("model.grip", "must be 'held' or 'free_y'")
    allowed = {"fe": lambda i: i.kind != "parameter",
               "glove": lambda i: i.name in nominal_values(study.model),
               "chain": lambda i: i.name in nominal_values(study.model)}[kind]
    for i in study.inputs:
        if not allowed(i):
            raise ParameterError(i.name, f"not an input of the {kind} model")
    if kind == "fe":
        full = study.geometric or "table4" in outputs
        return FEGeometry(study.model, names) if full else FEMaterials(study.model, names)
    return {"glove": Glove, "chain": Chain}[kind](study.model, names)
