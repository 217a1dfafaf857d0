"""OMA-ARMA checked against the model that made the data (the FE virtual laboratory's criterion).

Problem: the virtual laboratory measures the FE arm of one subject (handle-driven, sensor noise at ``noise``
relative rms); the OMA sees only the six response channels. Which FE modes does it find, how well, and what does
it invent?

- FE modes and what a measurement can show of them: :func:`handarm.lab.experiment.mode_visibility`
  (peak above the noise floor; "separated" = half-power band overlapping no comparable mode's).
- Criterion: every mode above the noise found within 1 % in frequency and 30 % in damping, at most one spurious
  mode per 100 Hz. A found mode is *spurious* when it matches no FE mode in those tolerances.

This module is lab-side (it builds the FE model and knows the truth); the OMA code it checks imports nothing from
here or from the FE code. The step that writes its table, figure and report is ``handarm oma-check``
(:mod:`handarm.steps.lab`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from handarm.analysis.measurement.oma import OMAResult, OMASettings, identify
from handarm.fem.materials import default_parameters
from handarm.fem.model import ArmModel
from handarm.geometry.anthropometry import subject
from handarm.geometry.arm import STUDY_MESH_SIZE
from handarm.lab.experiment import measure, mode_visibility
from handarm.lab.fe import fe_base_model

F_TOL, ZETA_TOL, VISIBLE_DB = 0.01, 0.30, 10.0


@dataclass
class OMACheck:
    """The scored identification: ``summary`` (counts, criterion), ``rows`` (one per FE mode shown or found) and
    the OMA result."""

    summary: dict
    rows: list[dict]
    oma: OMAResult

    @property
    def visible_hz(self) -> list[float]:
        """The FE modes above the noise (marked on the stability diagram)."""
        return [x["frequency_hz"] for x in self.rows if x["visible"]]


def check_oma(*, params=None, mesh_size: float = STUDY_MESH_SIZE, noise: float = 0.05, duration_s: float = 60.0,
              p_max: int | None = 60, fmax: float = 600.0, seed: int = 1, method: str = "arma") -> OMACheck:
    """Simulate the mean subject, run the OMA (``method``: ``arma`` or ``ssi-cov``; ``p_max`` None: the order
    rule) on the responses, score the modes against the FE modes."""
    params = params or default_parameters()
    # Problem: the mean subject's FE arm, shoulder free, measured for duration_s at the given noise.
    model = ArmModel.of_subject(subject("mean"), mesh_size=mesh_size)
    pr = fe_base_model(model, params)
    snr_db = -20 * np.log10(noise)
    m = measure(pr, duration_s=duration_s, snr_db=snr_db, seed=seed, method="periodic")
    # Solve: output-only identification on the six response channels.
    t0 = time.perf_counter()
    r = identify(np.column_stack([m.channels[c] for c in pr.outputs]), m.fs_hz,
                 OMASettings(method=method, fmax=fmax, p_max=p_max))
    seconds = time.perf_counter() - t0
    # Post-process: match found modes to FE modes.
    fe = mode_visibility(pr, snr_db=snr_db, fmax=fmax)
    found = np.array([[x["frequency_hz"], x["damping_ratio"]] for x in r.modes]).reshape(-1, 2)
    rows, used = _score(fe, found)
    spurious = [float(found[j, 0]) for j in range(len(found)) if j not in used]
    f_fe = np.array([x["frequency_hz"] for x in fe])
    offsets = [float(100 * (f / f_fe[np.argmin(np.abs(f_fe - f))] - 1)) for f in spurious]
    visible = [x for x in rows if x["visible"]]
    required = [x for x in visible if x["separated"]]
    summary = {"method": method, "noise": noise, "duration_s": duration_s, "p_max": r.settings["p_max"],
               "fmax_hz": fmax, "mesh_size": mesh_size,
               "oma_seconds": seconds, "modes_found": len(found), "visible": len(visible),
               "visible_found": sum(x["found"] for x in visible), "separated_visible": len(required),
               "separated_visible_found": sum(x["found"] for x in required), "spurious": spurious,
               "spurious_offset_from_nearest_fe_mode_percent": offsets, "spurious_allowed": fmax / 100.0,
               "criterion_met": bool(all(x["found"] for x in visible) and len(spurious) <= fmax / 100.0),
               "separated_criterion_met": bool(all(x["found"] for x in required)
                                               and len(spurious) <= fmax / 100.0)}
    return OMACheck(summary, rows, r)


def _score(fe: list[dict], found: np.ndarray) -> tuple[list[dict], set]:
    """Each FE mode with the OMA mode that matches it (within F_TOL / ZETA_TOL) or the nearest within 5 %."""
    rows, used = [], set()
    for x in fe:
        ok = (np.abs(found[:, 0] / x["frequency_hz"] - 1) <= F_TOL) & \
             (np.abs(found[:, 1] / x["damping_ratio"] - 1) <= ZETA_TOL)
        near = int(np.argmin(np.abs(found[:, 0] - x["frequency_hz"]))) if found.size else -1
        j = int(np.flatnonzero(ok)[0]) if ok.any() else near
        if not ok.any() and j >= 0 and abs(found[j, 0] / x["frequency_hz"] - 1) > 0.05:
            j = -1  # nothing found near it
        used |= set(np.flatnonzero(ok).tolist())
        if x["visibility_db"] < 0 and not ok.any():
            continue  # below the noise floor and not found: nothing to report
        rows.append(x | {"visible": x["visibility_db"] >= VISIBLE_DB, "found": bool(ok.any()),
                         "oma_frequency_hz": float(found[j, 0]) if j >= 0 else float("nan"),
                         "oma_damping_ratio": float(found[j, 1]) if j >= 0 else float("nan")})
    return rows, used
