"""Diagnose a measured set: read the files, build the model family of the measured subject, run the loop.

Reads measurement files only, never a ground-truth file (``tests/test_architecture.py``).
"""

from __future__ import annotations

from pathlib import Path

from handarm.analysis.diagnosis.loop import Diagnosis, DiagnosisSettings, diagnose
from handarm.analysis.diagnosis.observation import observe
from handarm.analysis.measurement.format import Measurement, measurement_files, read
from handarm.core.errors import DataFileError, ParameterError
from handarm.geometry.arm import STUDY_MESH_SIZE

MODELS = ("fe", "glove")


def read_set(data: str | Path) -> list[Measurement]:
    """Every measurement file of a folder (or its ``measurements/`` subfolder)."""
    return [read(p) for p in measurement_files(data)]


def fe_family_for(m: Measurement, *, mesh_size: float = STUDY_MESH_SIZE, params=None,
                  condition: str = "shoulder_motion", work_dir: str | Path | None = None, f_basis: float | None = None):
    """The FE family of the measured subject: its anthropometry from the file's metadata (``anthropometry``, m and
    kg), else the mean subject of Table 1."""
    from handarm.analysis.diagnosis.fe_family import FEFamily
    from handarm.fem.materials import default_parameters
    from handarm.fem.model import ArmModel
    from handarm.fem.reduced_basis import F_BASIS_HZ, BasisData
    from handarm.geometry.anthropometry import subject

    dims = m.meta.get("anthropometry") or {}
    if not isinstance(dims, dict):
        raise DataFileError(m.source, "metadata 'anthropometry' must be a mapping of dimension -> value")
    try:
        subj = subject("mean").replace(name=str(m.meta.get("subject", "measured")),
                                       **{k: float(v) for k, v in dims.items()})
    except (ParameterError, TypeError, ValueError) as exc:
        raise DataFileError(m.source, f"metadata 'anthropometry': {exc}") from None
    model = ArmModel.of_subject(subj, mesh_size=mesh_size, work_dir=work_dir)
    params = params or default_parameters()
    return FEFamily(model, params, condition, data=BasisData(model, params, condition, f_basis=f_basis or F_BASIS_HZ))


def family_for(model: str, m: Measurement, **kw):
    """The model family ``model`` (``fe`` or ``glove``) for a measured set whose first file is ``m``."""
    if model not in MODELS:
        raise ParameterError("model", f"unknown model family {model!r}; known: {', '.join(MODELS)}")
    if model == "glove":
        from handarm.analysis.diagnosis.glove_family import GloveFamily

        return GloveFamily()
    return fe_family_for(m, **kw)


def diagnose_set(data: str | Path, model: str = "fe", *, family=None, settings: DiagnosisSettings | None = None,
                 progress: bool = True, **family_kw) -> tuple[Diagnosis, object]:
    """Read a measurement set, build (or take) the model family, diagnose; returns the diagnosis and the family."""
    s = settings or DiagnosisSettings()
    ms = read_set(data)
    family = family or family_for(model, ms[0], **family_kw)
    obs = observe(ms, channels=family.channels, fmin=s.fmin, fmax=s.fmax, nperseg=s.nperseg,
                  smooth_bins=s.smooth_bins)
    return diagnose(obs, family, s, progress=progress), family
