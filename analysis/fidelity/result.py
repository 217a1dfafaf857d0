"""The closed loop's typed settings and result: what the protocol (:mod:`~handarm.analysis.fidelity.protocol`) runs
with and what the report reads by attribute.

Scores inside a result stay in the score's own dictionary form (:meth:`handarm.analysis.scoring.Score.as_dict`:
``matched``, ``n_measured``, ``n_model``, ``precision``, ``chance_mean``, ``chance_std``, ``p_chance``), the one
format every score of the project is written in; the result's own structure is typed here.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from handarm.core.errors import ParameterError
from handarm.core.settings import Settings, require_in
from handarm.fem.base_excitation import GRIPS
from handarm.geometry.arm import STUDY_MESH_SIZE

#: Starting structures (name, grip): the palm clamped in the handle along z_h and free along y_h (the best of
#: ``results/fidelity``), or on the compliant hand-handle contact (:mod:`handarm.fem.contact`). Both rest the
#: pelvis on the compliant support.
STRUCTURES = (("clamped_palm", "free_y"), ("contact", "contact"))
#: The fingers' spring factors of the in-sample scan (None: no fingers).
FINGER_SCAN = (None, 0.1, 0.316, 1.0, 3.16, 10.0)
#: The damping caps above 250 Hz of the in-sample scan (None: Rayleigh's there).
CAP_SCAN = (None, 0.08, 0.06, 0.04, 0.03, 0.02)


@dataclasses.dataclass(frozen=True)
class LoopSettings(Settings):
    """The loop protocol's switches (an unknown name is refused by :meth:`Settings.of`, naming it).

    Attributes
    ----------
    subject, mesh_size
        The subject (``mean``, ``low``, ``high`` or a measurements file) and its element size (m).
    structures
        The starting structures, ``(name, grip)`` pairs; the first is the reference that another replaces only by
        the evidence rule's margin.
    trunk_bands
        The banded trunk (a core with a lumbar and a shoulder-girdle band) instead of the paper's block. Off by
        default: with it on, the leave-one-out folds took the same steps and scored the same, no band step reached
        the evidence margin, and each evaluation cost 1.5-2.4x more (the bands' derivative vectors).
    rebase
        Whether every structure's loop goes on from an arm rebased at each accepted modulus step. Off by default:
        a 20x softer trunk step asks for hundreds of modes below 1.5 kHz (minutes and gigabytes); the report gives
        each variant's distance from its full solve instead.
    rebase_chosen
        Whether the structure a split chooses runs its loop again with rebasing when it accepted a modulus step,
        so that its variant's reduced resonances are the full solve's.
    finger_scan, cap_scan
        The in-sample scans' fingers factors and damping caps (``None``: without).
    """

    subject: str = "mean"
    mesh_size: float = STUDY_MESH_SIZE
    structures: tuple[tuple[str, str], ...] = STRUCTURES
    trunk_bands: bool = False
    rebase: bool = False
    rebase_chosen: bool = True
    finger_scan: tuple = FINGER_SCAN
    cap_scan: tuple = CAP_SCAN

    def validate(self) -> None:
        require_in("mesh_size", self.mesh_size, 0.0, 0.1)
        if not self.structures or any(len(s) != 2 or s[1] not in GRIPS for s in self.structures):
            raise ParameterError("structures", f"needs (name, grip) pairs with grip in {list(GRIPS)}, "
                                 f"got {self.structures!r}")
        for flag in ("trunk_bands", "rebase", "rebase_chosen"):
            if not isinstance(getattr(self, flag), bool):
                raise ParameterError(flag, f"must be true or false, got {getattr(self, flag)!r}")


@dataclasses.dataclass
class SplitResult:
    """One split's chosen model and its scores (``fit`` the fit set, ``score_on`` the held-out set)."""

    split: str
    fit: str
    score_on: str
    structure: str
    rebased: bool
    steps: list[dict]
    held_out_before: dict
    held_out_after: dict
    held_out_rows: dict[str, list[float]]
    table5_measured: dict | None
    unexplained: dict[str, list]
    modes: list[dict]
    confirmation: dict
    fit_before: int
    variant: str
    structures: list[dict]
    #: the chosen variant itself (not written to ``loop.json``: its file is ``variant``)
    variant_model: Any = dataclasses.field(default=None, repr=False, compare=False)

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "variant_model"}

    @property
    def accepted(self) -> list[dict]:
        return [st for st in self.steps if st["accepted"]]


@dataclasses.dataclass
class LoopResult:
    """The protocol's whole result: the splits, their pooling, the in-sample scans and the hypotheses' runs."""

    parameters: str
    mesh_size: float
    subject: str
    evidence: float
    trunk_bands: bool
    table5_ceiling: dict
    in_excitation: dict
    posture: dict
    splits: list[SplitResult]
    pooled_leave_one_out: dict
    next_step: dict
    identifiability: dict
    out_of_plane: dict
    in_sample_support_scan: list[dict]
    in_sample_contact_scan: list[dict]
    in_sample_fingers_scan: list[dict]
    in_sample_damping_cap_scan: list[dict]
    in_sample_table5: dict
    start_modes: list[dict]
    seconds: float
    #: the start's resonances per channel (the clamped-palm structure's; for the figure, not in ``loop.json``)
    start_rows: dict[str, list[float]] | None = dataclasses.field(default=None, repr=False, compare=False)

    def as_dict(self) -> dict:
        """The JSON form (``loop.json``)."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "start_rows"}
        return out | {"splits": [x.as_dict() for x in self.splits]}

    @classmethod
    def from_dict(cls, d: dict) -> LoopResult:
        """A result read back from ``loop.json`` (the report regenerates from it without running the loop)."""
        names = {f.name for f in dataclasses.fields(cls)} - {"start_rows"}
        missing = sorted(names - set(d))
        if missing:
            raise ParameterError("loop.json", f"lacks {', '.join(missing)}: written by another version")
        return cls(**({k: d[k] for k in names} | {"splits": [SplitResult(**x) for x in d["splits"]]}))
