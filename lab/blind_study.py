"""The diagnosis study: virtual-laboratory measurement sets with an effect drawn at random (or none), diagnosed
blind, then scored against the ground truth.

Structure that keeps the diagnosis blind: :meth:`Lab.simulate_case` writes ``<case>/measurements/*.npz`` and
``<case>/truth.json``; :func:`handarm.analysis.diagnosis.session.diagnose_set` is given the ``measurements``
folder only and returns its verdict; only then :func:`handarm.lab.scoring.score_case` opens ``truth.json``. No
module of the blind side imports this package (``tests/test_architecture.py``), and a diagnosis run with ``open``
patched to fail on a truth file works (``tests/test_diagnosis.py``).

Effects drawn (seeded), per family:

- FE (mean subject, shoulder-motion model): none; ``point_mass`` 0.02-0.10 kg at palm/wrist/elbow/shoulder;
  ``strap`` 40-300 Hz, zeta 0.05-0.2 at wrist/elbow/shoulder; joint band modulus x0.4-0.6 or x1.8-3 (wrist,
  elbow, shoulder joint); muscle region modulus x1.4-2 (palm, forearm, upper arm); constant loss factor
  0.04-0.10; the shoulder's mobility itself (``shoulder``: the lab's arm has the free shoulder, as always, but
  the analyst starts from the fixed-shoulder model, the first paper's situation); a mounted sensor with its mass
  (``mount``, below) at wrist/elbow/shoulder; a mass of 0.05-0.15 kg at 25-75 % of the forearm or upper arm, on
  its axis (``segment_mass``) or, form-mismatched, spread over a 4-6 cm band like a watch or cuff (``watch``);
  a sensor turned in its mount (``misaligned``) by 8-35 degrees either way at wrist/elbow/shoulder (the library's
  ``orientation``, a fault of the measurement's description); a sensor 1.5-5.5 cm from where the files place it
  along its segment (``position``: towards the elbow for the wrist sensor, the shoulder for the elbow sensor,
  the elbow for the shoulder sensor, where the segment has room; the library's prior is 4 cm, so some draws lie
  outside it); a mass on the skin off the axis (``skin_mass``: 20-60 g on the palm or 30-100 g on the forearm
  or upper arm, 20-80 % along its tissue, 50-90 % of the way to its outline either side); and, outside the
  library, a geometry change
  (``geometry``: the forearm or upper arm 8-12 % shorter or longer than the subject's recorded length, the lab
  meshing its own arm).
- glove (bare-hand base): none; the Air1 glove with stiffness x0.7-1.4; point mass 0.01-0.06 kg on a finger,
  palm or wrist; strap 40-300 Hz at palm/wrist/elbow/shoulder; joint spring x0.4-0.6 or x1.8-3 (wrist, elbow,
  shoulder); and, outside the library, a mass-spring absorber (0.05-0.15 kg, 30-150 Hz) at the wrist or palm;
  a mounted sensor with its mass (0.01-0.04 kg, 60-250 Hz, zeta 0.05-0.12) at palm/wrist/elbow/shoulder (the
  library's ``strap`` with mass); a pair: a point mass on a hand segment with a strap elsewhere; and,
  form-mismatched, a mass on a finger that wobbles on soft tissue (``wobble``: 0.02-0.06 kg at 550-800 Hz,
  zeta 0.15; a right diagnosis names the finger's point mass).
- both: an excitation-path resonance common to every channel (``upstream``: 150-350 Hz, zeta 0.05-0.12) and
  its form-mismatched version, a two-mass path on rubber (``upstream2``: an adaptor tuned to 120-250 Hz, a grip
  sleeve of 0.3-0.7 times its mass tuned to 1.4-1.8 times that, hysteretic loss factor 0.16-0.3; the library
  has viscous path resonances in series).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib
import json
from pathlib import Path

import numpy as np
from tqdm import tqdm

from handarm.analysis.diagnosis.loop import DiagnosisSettings
from handarm.analysis.diagnosis.session import diagnose_set, fe_family_for, read_set
from handarm.analysis.diagnosis.summary import summarise
from handarm.analysis.measurement.format import write
from handarm.core.errors import ParameterError
from handarm.core.io import write_json
from handarm.fem.glove_arm import SEGMENT_DOF, topology, values
from handarm.fem.materials import default_parameters
from handarm.fem.model import ArmModel
from handarm.fem.reduced_basis import F_BASIS_HZ
from handarm.geometry.anthropometry import subject
from handarm.geometry.arm import STUDY_MESH_SIZE
from handarm.geometry.layout import JOINT_REGIONS, MUSCLE_REGIONS
from handarm.geometry.sensors import LOCATIONS, channel_name
from handarm.lab.effects import SIGNAL_EFFECTS, Effect
from handarm.lab.experiment import measure
from handarm.lab.fe import fe_base_model
from handarm.lab.lumped import lumped_base_model, lumped_with_effects
from handarm.lab.scoring import FORM_MISMATCH, score_case, tally

FE_KINDS = ("none", "point_mass", "strap", "joint", "stiffening", "damping", "misaligned", "shoulder", "upstream",
            "upstream2", "mount", "segment_mass", "watch", "geometry", "position", "skin_mass")
#: The kinds whose candidates name a fault of the measurement's description or a mass off the axis: the study's
#: first FE cases take each of them three times (every other kind once), so each is scored on at least three.
REPEATED_FE_KINDS = ("misaligned", "position", "skin_mass")
STUDY_FE_KINDS = FE_KINDS + REPEATED_FE_KINDS * 2
GLOVE_KINDS = ("none", "glove", "point_mass", "strap", "joint", "absorber", "mount", "upstream", "upstream2", "pair",
               "wobble")


def _factor(rng) -> float:
    return float(rng.uniform(0.4, 0.6) if rng.random() < 0.5 else rng.uniform(1.8, 3.0))


def draw_case(rng: np.random.Generator, family: str, kind: str | None = None) -> tuple[str, list[Effect]]:
    """One case's kind and the lab's effects (none for ``none`` and ``shoulder``; module docstring)."""
    kinds = FE_KINDS if family == "fe" else GLOVE_KINDS
    kind = kind or kinds[int(rng.integers(len(kinds)))]
    return kind, draw_effects(rng, family, kind)


def draw_effects(rng: np.random.Generator, family: str, kind: str) -> list[Effect]:
    """The lab's effects of one case of ``kind`` (module docstring): none for ``none``, and none for ``shoulder``,
    where the lab's arm is the same and the analysis model differs (see :func:`run_study`)."""
    if kind in ("none", "shoulder"):
        return []
    pick = lambda xs: xs[int(rng.integers(len(xs)))]  # noqa: E731
    strap = lambda locs: Effect("strap", pick(locs), f_hz=float(rng.uniform(40, 300)),  # noqa: E731
                                zeta=float(rng.uniform(0.05, 0.2)))
    if kind == "upstream":
        return [Effect("upstream", value=0.0, f_hz=float(rng.uniform(150, 350)), zeta=float(rng.uniform(0.05, 0.12)))]
    if kind == "upstream2":
        return [Effect("upstream", value=float(rng.uniform(1.4, 1.8)), f_hz=float(rng.uniform(120, 250)),
                       zeta=float(rng.uniform(0.08, 0.15)), mass_ratio=float(rng.uniform(0.3, 0.7)))]
    if kind == "pair":  # a mass on a hand segment and a strap at another location
        # on a finger or the wrist: 20-60 g on the palm is below the noise of this model's channels
        mass = Effect("point_mass", pick(("index_finger", "middle_finger", "wrist")), float(rng.uniform(0.02, 0.06)))
        return [mass, strap(("wrist", "elbow", "shoulder"))]
    mount = lambda locs: Effect("mount", pick(locs), float(rng.uniform(0.01, 0.04)),  # noqa: E731
                                f_hz=float(rng.uniform(60, 250)), zeta=float(rng.uniform(0.05, 0.12)))
    on_segment = lambda width: Effect("segment_mass", pick(("forearm", "upper_arm")),  # noqa: E731
                                      float(rng.uniform(0.05, 0.15)), position=float(rng.uniform(0.25, 0.75)),
                                      width=width)
    if family == "fe":
        return [{"mount": lambda: mount(("wrist", "elbow", "shoulder")),
                 "segment_mass": lambda: on_segment(0.0),
                 "watch": lambda: on_segment(float(rng.uniform(0.04, 0.06))),
                 "point_mass": lambda: Effect("point_mass", pick(LOCATIONS),
                                              float(rng.uniform(0.02, 0.10))),
                 "strap": lambda: strap(("wrist", "elbow", "shoulder")),
                 "joint": lambda: Effect("region", region=pick(JOINT_REGIONS),
                                         property="E", value=_factor(rng)),
                 "stiffening": lambda: Effect("region", region=pick(MUSCLE_REGIONS),
                                              property="E", value=float(rng.uniform(1.4, 2.0))),
                 "damping": lambda: Effect("damping", value=float(rng.uniform(0.04, 0.10))),
                 "geometry": lambda: Effect("geometry", region=pick(("forearm_length", "upper_arm_length")),
                                            value=float(rng.uniform(0.88, 0.92) if rng.random() < 0.5
                                                        else rng.uniform(1.08, 1.12))),
                 # the side with room on the segment: the wrist and elbow sensors sit near their segment's distal
                 # end, the shoulder sensor near its proximal end (handarm.geometry.segments.shift_range)
                 "position": lambda: (lambda loc: Effect("position", loc, float(
                     (-1.0 if loc == "shoulder" else 1.0) * rng.uniform(0.015, 0.055))))(
                     pick(("wrist", "elbow", "shoulder"))),
                 "skin_mass": lambda: (lambda seg: Effect(
                     "skin_mass", seg, float(rng.uniform(0.02, 0.06) if seg == "palm" else rng.uniform(0.03, 0.10)),
                     position=float(rng.uniform(0.2, 0.8)),
                     across=float(rng.choice((-1.0, 1.0)) * rng.uniform(0.5, 0.9))))(
                     pick(("palm", "forearm", "upper_arm"))),
                 "misaligned": lambda: Effect("misaligned", pick(("wrist", "elbow", "shoulder")),
                                              float(rng.choice((-1.0, 1.0)) * rng.uniform(8, 35)))}[kind]()]
    return [{"glove": lambda: Effect("glove", value=float(rng.uniform(0.7, 1.4))),
             "point_mass": lambda: Effect("point_mass", pick(tuple(SEGMENT_DOF)), float(rng.uniform(0.01, 0.06))),
             "strap": lambda: strap(("palm", "wrist", "elbow", "shoulder")),
             "joint": lambda: Effect("region", region=pick(("wrist", "elbow", "shoulder")), property="k",
                                     value=_factor(rng)),
             "absorber": lambda: Effect("absorber", pick(("wrist", "palm")), float(rng.uniform(0.05, 0.15)),
                                        f_hz=float(rng.uniform(30, 150)), zeta=0.05),
             "mount": lambda: mount(("palm", "wrist", "elbow", "shoulder")),
             "wobble": lambda: Effect("absorber", pick(("index_finger", "middle_finger")),
                                      float(rng.uniform(0.02, 0.06)), f_hz=float(rng.uniform(550, 800)),
                                      zeta=0.15)}[kind]()]


class Lab:
    """The virtual laboratory of the study (one subject, three repetitions per case, 30 dB sensor noise)."""

    def __init__(self, family: str, *, mesh_size: float = STUDY_MESH_SIZE, duration_s: float = 30.0, n_reps: int = 3,
                 snr_db: float = 30.0, f_modes: float = F_BASIS_HZ, work_dir: str | Path | None = None):
        self.family, self.duration_s, self.n_reps, self.snr_db, self.f_modes = family, duration_s, n_reps, \
            snr_db, f_modes
        self._base = None
        if family == "fe":
            self.subject = subject("mean")
            self.model = ArmModel.of_subject(self.subject, mesh_size=mesh_size, work_dir=work_dir)
            self.mesh_size, self.work_dir = mesh_size, work_dir
            self.params = default_parameters()
            self.anthropometry = {f.name: getattr(self.subject, f.name) for f in dataclasses.fields(self.subject)
                                  if f.name != "name"}

    def model_of(self, effects):
        structural = [e for e in effects if e.kind not in SIGNAL_EFFECTS]
        if not structural and self._base is not None:
            return self._base
        if self.family == "fe":
            pr = fe_base_model(self._model_for(structural), self.params, "shoulder_motion",
                               effects=[e for e in structural if e.kind != "geometry"], f_modes=self.f_modes)
        else:
            top, v = lumped_with_effects(topology(), values(glove="bare"), structural, SEGMENT_DOF)
            pr = lumped_base_model(top, v, outputs=list(topology().outputs))
        if not structural:
            self._base = pr
        return pr

    def _model_for(self, effects):
        """The lab's arm: the subject's, or, for a ``geometry`` effect, that of the subject with one Table 1
        dimension scaled (meshed anew; the files still record the subject's own dimensions: undeclared)."""
        geometry = [e for e in effects if e.kind == "geometry"]
        if not geometry:
            return self.model
        fields = {f.name for f in dataclasses.fields(self.subject)} - {"name"}
        changes = {}
        for e in geometry:
            if e.region not in fields:
                raise ParameterError("effect.region", f"a geometry effect scales a Table 1 dimension; got "
                                     f"{e.region!r}, known: {', '.join(sorted(fields))}")
            changes[e.region] = getattr(self.subject, e.region) * e.value
        return ArmModel.of_subject(self.subject.replace(**changes), mesh_size=self.mesh_size, work_dir=self.work_dir)

    def simulate_case(self, case_dir: str | Path, effects: list[Effect], seed: int,
                      analysis_condition: str = "shoulder_motion", kind: str = "") -> Path:
        """``<case>/measurements/rep<r>.npz`` and the separate ``<case>/truth.json``.

        ``analysis_condition``: the boundary condition of the model the analyst will start from (FE); the lab's
        arm always has the free shoulder, so ``fixed_shoulder`` makes the shoulder's mobility the undeclared
        effect. It goes to the truth file, for scoring.
        """
        case_dir = Path(case_dir)
        pr = self.model_of(effects)
        cmap = None if self.family == "fe" else {o: channel_name(o, "z") for o in pr.outputs}
        meta = {"subject": "virtual", "posture": "extended arm (180 deg)", "grip_force_n": 30.0,
                "push_force_n": 50.0}
        if self.family == "fe":
            meta["anthropometry"] = self.anthropometry
        for r in range(1, self.n_reps + 1):
            m = measure(pr, duration_s=self.duration_s, snr_db=self.snr_db, seed=seed * 100 + r, effects=effects,
                        meta={**meta, "repetition": r}, channel_map=cmap, method="periodic")
            write(m, case_dir / "measurements" / f"rep{r}.npz")
        write_json(case_dir / "truth.json", {"family": self.family, "seed": seed,
                                             "effects": [dataclasses.asdict(e) for e in effects],
                                             "lab_condition": "shoulder_motion", "kind": kind,
                                             "analysis_condition": analysis_condition,
                                             "code": code_fingerprint()})
        return case_dir / "measurements"


@dataclasses.dataclass(frozen=True)
class Case:
    """One planned case: its family, index, kind, the lab's effects, the simulation seed and the analysis model's
    condition (drawn on the client in plan order, so the study does not depend on how tasks are scheduled)."""

    family: str
    index: int
    kind: str
    effects: tuple
    seed: int
    condition: str

    @property
    def name(self) -> str:
        return f"{self.family}_{self.index:02d}"


def plan_cases(*, n_fe: int, n_glove: int, seed: int, fe_kinds: tuple[str, ...] = FE_KINDS,
               glove_kinds: tuple[str, ...] = GLOVE_KINDS) -> list[Case]:
    """The study's cases: the first of each family take every effect kind once, in order (``fe_kinds``,
    ``glove_kinds``),
    the rest are drawn at random, form-mismatched kinds (:data:`FORM_MISMATCH`) until they are half the cases;
    a ``shoulder`` case is diagnosed from the fixed-shoulder model."""
    rng = np.random.default_rng(seed)
    out = []
    for fam, n, kinds in (("glove", n_glove, glove_kinds), ("fe", n_fe, fe_kinds)):
        mismatched = tuple(k for k in kinds if k in FORM_MISMATCH)
        others = tuple(k for k in kinds if k not in FORM_MISMATCH)
        n_mm = 0
        for i in range(n):
            if i < len(kinds):
                kind = kinds[i]
            else:  # half the cases form-mismatched, the rest drawn from the other kinds
                pool = mismatched if mismatched and n_mm < (i + 1) / 2 else others
                kind = pool[int(rng.integers(len(pool)))]
            n_mm += kind in FORM_MISMATCH
            kind, effects = draw_case(rng, fam, kind)
            out.append(Case(fam, i, kind, tuple(effects), seed * 1000 + i + (500 if fam == "fe" else 0),
                            "fixed_shoulder" if kind == "shoulder" else "shoulder_motion"))
    return out


#: Labs and model families of this process, keyed by their settings: built once per worker, reused by its cases.
_CACHE: dict = {}


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """A hash of the source a case's result depends on (the package, less the pipeline steps and the CLI that
    only word and write the reports): a case finished by other code is not reused when a study resumes."""
    h = hashlib.sha256()
    for name in ("handarm", "handarm.geometry", "handarm.fem", "handarm.analysis", "handarm.lab"):
        root = Path(importlib.import_module(name).__file__).parent
        for f in sorted(root.rglob("*.py")):
            rel = f.relative_to(root).as_posix()
            if name == "handarm" and (rel.startswith("steps/") or rel == "cli.py"):
                continue
            h.update(f"{name}/{rel}".encode() + f.read_bytes())
    return h.hexdigest()[:16]


def run_case(case: Case, settings: dict) -> dict:
    """Simulate one case, diagnose it blind, score it (a task of :func:`run_study`; a case whose
    ``diagnosis.json`` is already there from an interrupted run of the same plan and code is only scored again)."""
    case_dir = Path(settings["out_dir"]) / "cases" / case.name
    done = case_dir / "diagnosis.json"
    if done.exists() and (case_dir / "truth.json").exists():
        truth = json.loads((case_dir / "truth.json").read_text())
        if (truth.get("seed"), truth.get("kind"), truth.get("effects"), truth.get("code")) == \
                (case.seed, case.kind, [dataclasses.asdict(e) for e in case.effects], code_fingerprint()):
            return score_case(case_dir, json.loads(done.read_text()))
    fe_kw, mesh_size = settings["fe_kw"] or {}, settings["mesh_size"]
    key = (case.family, repr(sorted(settings.items())))
    if key not in _CACHE:
        extra = {} if case.family == "glove" else {k: v for k, v in fe_kw.items() if k != "family"}
        _CACHE[key] = Lab(case.family, mesh_size=mesh_size, **(settings["lab_kw"] or {}), **extra)
    data = _CACHE[key].simulate_case(case_dir, list(case.effects), seed=case.seed, analysis_condition=case.condition,
                                     kind=case.kind)
    fkey = key + (case.condition,)
    if fkey not in _CACHE:
        _CACHE[fkey] = None if case.family == "glove" else fe_family_for(
            read_set(data)[0], mesh_size=mesh_size, condition=case.condition, **fe_kw.get("family", {}))
    d, _CACHE[fkey] = diagnose_set(data, case.family, family=_CACHE[fkey], settings=settings["settings"],
                                   progress=False)
    result = summarise(d, _CACHE[fkey])
    write_json(done, result)
    return score_case(case_dir, result)


def run_study(out_dir: str | Path, *, n_fe: int = 16, n_glove: int = 24, seed: int = 7,
              mesh_size: float = STUDY_MESH_SIZE, fe_kw: dict | None = None, lab_kw: dict | None = None,
              settings: DiagnosisSettings | None = None, fe_kinds: tuple[str, ...] = STUDY_FE_KINDS,
              glove_kinds: tuple[str, ...] = GLOVE_KINDS,
              progress: bool = True, workers: int | None = 1, scheduler: str | None = None) -> tuple[dict, list[dict]]:
    """Draw, simulate, diagnose blind, score: the study's summary and one scored row per case.

    Each case is ``<out_dir>/cases/<family>_<i>/`` (measurements, truth, the diagnosis's ``diagnosis.json``).
    ``fe_kw`` goes to the FE lab (e.g. ``f_modes``) with its ``family`` entry to the FE family (``f_basis``);
    ``lab_kw`` to both labs (``duration_s``, ``snr_db``); ``settings`` to the diagnosis (band, Welch segment).
    Cases are tasks on the project's executor (:mod:`handarm.analysis.study.executor`): ``workers`` local worker
    processes or a running ``scheduler``; one worker (the default) runs them in this process. Each worker builds
    a lab and a model family once and reuses them for its cases. An interrupted study resumes: finished cases are
    scored again from their files, not recomputed.
    """
    cases = plan_cases(n_fe=n_fe, n_glove=n_glove, seed=seed, fe_kinds=fe_kinds, glove_kinds=glove_kinds)
    conf = {"out_dir": str(out_dir), "mesh_size": mesh_size, "fe_kw": fe_kw, "lab_kw": lab_kw, "settings": settings}
    if scheduler is None and workers == 1:
        rows = [run_case(c, conf) for c in tqdm(cases, desc="diagnosis study", unit="case", disable=not progress)]
    else:
        from handarm.analysis.study.executor import client, map_unordered

        with client(scheduler, workers) as c:
            rows = list(map_unordered(c, run_case, cases, conf, progress=progress, desc="diagnosis study"))
        order = {c.name: k for k, c in enumerate(cases)}
        rows.sort(key=lambda r: order[r["case"]])
    return tally(rows), rows


