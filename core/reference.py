"""The papers' tables, parsed once: the single owner of every packaged reference table (``core/data``).

Sources (``core/data/SOURCES.md``): the first paper, *Modal parameters of the human hand-arm using finite
element and operational modal analysis* (Adewusi, Thomas, Vu & Li), Tables 1-5; the second paper, *Biodynamic
modelling of the glove-arm system* (Ji), Tables 2 and 3; ISO 8041-1 Annex B (the Wh weighting factors); GOST
12.4.094-88 Table 23 (hand-arm driving-point impedance).

Every table is read on first use and cached; callers get typed rows (SI units where a unit conversion is part of
the table's meaning), never CSV dictionaries.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from functools import cache
from importlib import resources

import numpy as np

from handarm.core.errors import DataFileError, ParameterError

DATA = resources.files("handarm.core") / "data"


def _rows(name: str) -> list[dict[str, str]]:
    with resources.as_file(DATA / name) as path:
        if not path.exists():
            raise DataFileError(path, "packaged reference table not found")
        with open(path, newline="") as fh:
            return list(csv.DictReader(fh))


def _num(v: str) -> float | None:
    return float(v) if v not in ("", None) else None


# --- first paper ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Table1Row:
    """One anthropometric dimension of Table 1 (six subjects), in the table's unit."""

    parameter: str
    unit: str
    low: float
    high: float
    mean: float
    std: float


@cache
def table1() -> dict[str, Table1Row]:
    """Table 1: hand-arm dimensions (range, mean, std over the six subjects), by parameter name."""
    return {r["parameter"]: Table1Row(r["parameter"], r["unit"], float(r["range_low"]), float(r["range_high"]),
                                      float(r["mean"]), float(r["std"])) for r in _rows(
        "table1_anthropometry_six_subjects.csv")}


@cache
def table2() -> dict[str, dict[str, tuple[float, float]]]:
    """Table 2: ``material -> {"E"|"rho"|"nu": (low, high)}`` in SI units (Pa, kg/m^3)."""
    scale = {"MPa": 1e6, "kg/m3": 1.0, "-": 1.0}
    key = {"youngs_modulus": "E", "density": "rho", "poisson_ratio": "nu"}
    out: dict[str, dict[str, tuple[float, float]]] = {}
    for r in _rows("table2_material_property_ranges.csv"):
        k = scale[r["unit"]]
        out.setdefault(r["material"], {})[key[r["property"]]] = (float(r["low"]) * k, float(r["high"]) * k)
    return out


@dataclass(frozen=True)
class Table3Row:
    """One mode of the paper's ANSYS model (Table 3), both boundary conditions."""

    mode: int
    fixed_shoulder_hz: float
    fixed_shoulder_remark: str
    shoulder_motion_hz: float
    shoulder_motion_remark: str


@cache
def table3() -> tuple[Table3Row, ...]:
    """Table 3: the first 20 natural frequencies of the paper's FE model with its remarks."""
    return tuple(Table3Row(int(r["mode"]), float(r["fixed_shoulder_hz"]), r["fixed_shoulder_remark"],
                           float(r["shoulder_motion_hz"]), r["shoulder_motion_remark"])
                 for r in _rows("table3_paper_fe_natural_frequencies.csv"))


@dataclass(frozen=True)
class MeasuredRange:
    """A measured transmissibility resonance of Table 4: range and mean over the six subjects."""

    location: str
    axis: str
    low_hz: float
    high_hz: float
    mean_hz: float


@cache
def table4_measured() -> tuple[MeasuredRange, ...]:
    """Table 4, measured part: resonance ranges per location (wrist, elbow, shoulder) and axis (z, y)."""
    return tuple(MeasuredRange(r["location"], r["axis"], float(r["range_low_hz"]), float(r["range_high_hz"]),
                               float(r["mean_hz"])) for r in _rows("table4_measured_transmissibility_resonances.csv"))


@cache
def table4_paper_fe() -> dict[tuple[str, str, str], tuple[float, ...]]:
    """Table 4, the paper's FE harmonic resonances: ``(location, condition, axis) -> frequencies``."""
    out: dict[tuple[str, str, str], list[float]] = {}
    for r in _rows("table4_paper_fe_harmonic_resonances.csv"):
        out.setdefault((r["location"], r["boundary_condition"], r["axis"]), []).append(float(r["resonance_hz"]))
    return {k: tuple(v) for k, v in out.items()}


#: Table 5's columns: the measured transmissibility resonances, the paper's FE (both conditions), OMA-ARMA.
TABLE5_COLUMNS = ("measured_transmissibility_hz", "paper_fe_shoulder_motion_hz", "paper_fe_fixed_shoulder_hz",
                  "oma_arma_hz")


@cache
def table5() -> tuple[dict[str, float | None], ...]:
    """Table 5 rows: ``column -> frequency`` (None where the paper gives no value)."""
    return tuple({c: _num(r[c]) for c in TABLE5_COLUMNS} for r in _rows("table5_resonance_comparison.csv"))


def table5_column(column: str = "oma_arma_hz") -> np.ndarray:
    """The values of one Table 5 column (blanks dropped), in the table's order."""
    if column not in TABLE5_COLUMNS:
        raise ParameterError("column", f"unknown Table 5 column {column!r}; known: {list(TABLE5_COLUMNS)}")
    return np.array([r[column] for r in table5() if r[column] is not None])


@cache
def table5_sources() -> tuple[MeasuredRange, ...]:
    """The Table 4 row each of Table 5's measured values is, in Table 5's order.

    Table 5's measured column is not a second measurement: each of its 21 values is the six-subject mean of one
    Table 4 row (2.6 Hz is the wrist's z_h mean, 23.5 Hz the elbow's, ...; found by equality to 0.05 Hz, the
    tables' rounding). A fit on one and a score on the other is therefore in sample; the values' locations let a
    leave-one-location-out protocol score Table 5 out of sample.
    """
    out = []
    for f in table5_column("measured_transmissibility_hz"):
        rows = [r for r in table4_measured() if abs(r.mean_hz - f) <= 0.05]
        if len(rows) != 1:
            raise DataFileError(DATA / "table5_resonance_comparison.csv", f"measured value {f:g} Hz is the mean of "
                                f"{len(rows)} Table 4 rows, not of exactly one")
        out.append(rows[0])
    return tuple(out)


# --- second paper and ISO 8041 -------------------------------------------------------------------------------
@cache
def glove_table2() -> dict[str, float]:
    """Second paper, Table 2: the Air1 glove's masses ``mg1..mg7`` (kg)."""
    return {r["mass"]: float(r["kg"]) for r in _rows("glove_arm_table2_glove_masses_air1.csv")}


@cache
def glove_table3() -> dict[str, float]:
    """Second paper, Table 3: the PSO-identified stiffness and damping values (SI units)."""
    return {r["parameter"]: float(r["value"]) for r in _rows("glove_arm_table3_identified_parameters.csv")}


@cache
def iso8041_wh() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ISO 8041-1 Annex B: exact band centres (Hz), |Wh| and its phase (deg)."""
    rows = _rows("iso8041_wh_weighting_factors.csv")
    return tuple(np.array([float(r[k]) for r in rows]) for k in ("exact_centre_hz", "wh_factor", "phase_deg"))


# --- driving-point impedance ---------------------------------------------------------------------------------
#: GOST 12.4.094-88, Table 23: hand-arm impedance along y_h (push 25 N, grip 50 N, elbow 90 deg), the one public
#: driving-point table found; read by :func:`handarm.analysis.biodynamics.read_reference`.
GOST_IMPEDANCE_YH = "gost_12_4_094_table23_impedance_yh.csv"


#: ISO 10068:2012 Annex A: the reference driving-point impedance of the male hand-arm along x_h, y_h and z_h
#: (modulus and phase, mean and range, at the 18 one-third-octave centres 10-500 Hz; source in ``SOURCES.md``).
ISO10068 = "iso10068_2012_annexA_reference_impedance.csv"


@dataclass(frozen=True)
class ImpedanceReference:
    """A reference impedance on one axis: modulus (N s/m) and phase (deg), each a mean and a range."""

    axis: str
    frequency_hz: np.ndarray
    modulus: np.ndarray
    modulus_lower: np.ndarray
    modulus_upper: np.ndarray
    phase_deg: np.ndarray
    phase_lower: np.ndarray
    phase_upper: np.ndarray


@cache
def iso10068() -> dict[str, ImpedanceReference]:
    """ISO 10068:2012 Annex A per hand axis (``x``, ``y``, ``z``), frequencies increasing."""
    rows = _rows(ISO10068)
    cols = ("freq_Hz", "modulus_mean_Ns_per_m", "modulus_lower_Ns_per_m", "modulus_upper_Ns_per_m",
            "phase_mean_deg", "phase_lower_deg", "phase_upper_deg")
    out = {}
    for axis in ("x", "y", "z"):
        sel = sorted((r for r in rows if r["direction"] == f"{axis}h"), key=lambda r: float(r["freq_Hz"]))
        if len(sel) != 18:
            raise DataFileError(reference_path(ISO10068), f"{axis}h has {len(sel)} rows, expected 18")
        out[axis] = ImpedanceReference(axis, *(np.array([float(r[c]) for r in sel]) for c in cols))
    return out


def reference_path(name: str):
    """The file system path of a packaged reference table (for readers that take a path)."""
    with resources.as_file(DATA / name) as path:
        if not path.exists():
            raise DataFileError(path, "packaged reference table not found")
        return path
