"""Material properties: documented ranges and named parameter sets.

The three tissue materials and their ranges are the paper's Table 2 (packaged as
``table2_material_property_ranges.csv``). The paper gives no values for the trunk ("mechanical properties of the
trunk are not known") nor for the joints; their ranges here are argued physically, see :data:`EXTRA_RANGES`.

A :class:`Parameters` value is a small immutable mapping ``material -> Material(E, rho, nu)`` with optional
per-region overrides. The FE model combines it with the unit region matrices without reassembly (a new Poisson
ratio assembles that region's unit stiffness once). Moduli and densities are checked against the documented
ranges (:data:`RANGES`); a per-region override is checked against its region's material when the model uses it
(:meth:`handarm.fem.model.ArmModel.material`), the only place that knows the region's material. Table 2 lists
nu = 0.3 for every tissue without a range; other values in (-1, 0.5) are accepted (soft tissue is often modelled
as nearly incompressible, nu ~ 0.45-0.49) and change the stiffness, but are not range-checked.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from handarm.core.errors import DataFileError, ParameterError
from handarm.core.io import read_toml
from handarm.core.reference import table2


@dataclass(frozen=True)
class Range:
    """Allowed interval of a property (SI units) and where it comes from."""

    low: float
    high: float
    source: str

    def contains(self, value: float) -> bool:
        return self.low * (1 - 1e-12) <= value <= self.high * (1 + 1e-12)


def _table2() -> dict[str, dict[str, Range]]:
    return {mat: {prop: Range(lo, hi, "Adewusi et al., Table 2 (refs 14-16 there)") for prop, (lo, hi) in props.items()}
            for mat, props in table2().items()}


#: Ranges not in the paper's Table 2.
EXTRA_RANGES: dict[str, dict[str, Range]] = {
    # The trunk block lumps spine (bone, GPa), intervertebral discs (~5-20 MPa), rib cage, abdomen and back
    # muscle (kPa-MPa). Its effective sagittal bending modulus must lie between soft tissue and bone; the bounds
    # span the discs' modulus to twice the upper muscle/tissue value. Density: whole-trunk 1030 kg/m^3 (Dempster,
    # via Winter 2009 Table 4.1), lungs lower it, bone raises it: 900-1200.
    "trunk": {
        "E": Range(1e6, 2000e6, "physical bounds: intervertebral disc modulus to 2x Table 2 muscle/tissue"),
        "rho": Range(900.0, 1200.0, "Dempster whole-trunk density 1030 kg/m^3 +- lungs/bone"),
        "nu": Range(0.3, 0.3, "as Table 2"),
    },
    # Joint band (cartilage + capsule + ligaments + muscle crossing the joint, see geometry.layout): articular
    # cartilage 0.5-15 MPa (aggregate and dynamic moduli, Mow & Huiskes, Basic Orthopaedic Biomechanics, 3rd ed.,
    # 2005, ch. 5), ligaments and capsule stiffer; the upper bound 50 MPa. Density of cartilage ~1100 kg/m^3.
    "joint": {
        "E": Range(0.5e6, 50e6, "articular cartilage to capsule/ligament (Mow & Huiskes 2005)"),
        "rho": Range(1000.0, 1200.0, "cartilage and soft tissue"),
        "nu": Range(0.3, 0.3, "as Table 2"),
    },
    # The body's support below the pelvis (handarm.fem.support): E is its total stiffness in N/m along z_h and
    # y_h (E_MPa in a parameter file is then MN/m); it has no mass (rho is unused, held at 1). The paper's cited
    # lumped models put the first z_h natural frequency at 2.2-4.6 Hz (Adewusi et al., section 3.1, its ref. 6):
    # for the model's 24 kg (trunk block and arm, the plane model's mass) translating on the support,
    # k = (2 pi f)^2 m = 4.6e3-2.0e4 N/m. The range is a decade either side.
    "support": {
        "E": Range(4.6e2, 2.0e5, "24 kg model body at 2.2-4.6 Hz (the paper's ref. 6), a decade either side"),
        "rho": Range(1.0, 1.0, "massless: rho unused"),
        "nu": Range(0.3, 0.3, "unused"),
    },
    # The hand-handle contact (handarm.fem.contact): E is a total stiffness in N/m, one spring along each hand
    # axis, massless. z_h: the second paper's bare-hand palm skin-palm spring k8 = 5.7e4 N/m (Table 3) and ISO
    # 10068:2012 Model 2's z_h contact springs 4.4e4-1.7e5 N/m; y_h: that model's 4.9e3-1.8e4 N/m. The ranges
    # run a decade below the softest and about three times above the stiffest value.
    "contact_z": {
        "E": Range(4.4e3, 5.0e5, "palm tissue along z_h: second paper k8, ISO 10068 Model 2 k3-k4"),
        "rho": Range(1.0, 1.0, "massless: rho unused"),
        "nu": Range(0.3, 0.3, "unused"),
    },
    "contact_y": {
        "E": Range(4.9e2, 5.0e4, "palm tissue along y_h: ISO 10068 Model 2 k3-k4"),
        "rho": Range(1.0, 1.0, "massless: rho unused"),
        "nu": Range(0.3, 0.3, "unused"),
    },
}

RANGES: dict[str, dict[str, Range]] = {**_table2(), **EXTRA_RANGES}
MATERIALS = tuple(RANGES)


@dataclass(frozen=True)
class Material:
    """Isotropic linear elastic material: Young's modulus E (Pa), density rho (kg/m^3), Poisson ratio nu."""

    E: float
    rho: float
    nu: float = 0.3


@dataclass(frozen=True)
class Parameters:
    """A complete material parameter set.

    Parameters
    ----------
    materials
        ``material name -> Material`` for every material used by the mesh.
    overrides
        Optional ``region name -> Material`` (per-segment values, e.g. a stiffer ``forearm_muscle``).
    name
        Label used in reports.
    allow_out_of_range
        Accept values outside the documented ranges (refused by default).
    """

    materials: Mapping[str, Material]
    overrides: Mapping[str, Material] = field(default_factory=dict)
    name: str = "custom"
    allow_out_of_range: bool = False

    def __post_init__(self) -> None:
        for mat, m in {**self.materials, **self.overrides}.items():
            for prop in ("E", "rho", "nu"):
                v = getattr(m, prop)
                if not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise ParameterError(f"{mat}.{prop}", f"must be a finite number, got {v!r}")
                if prop in ("E", "rho") and v <= 0:
                    raise ParameterError(f"{mat}.{prop}", f"must be positive, got {v!r}")
                if prop == "nu" and not -1.0 < v < 0.5:
                    raise ParameterError(f"{mat}.nu", f"must be in (-1, 0.5), got {v!r}")
        if not self.allow_out_of_range:
            for mat, m in self.materials.items():
                check_range(mat, m, label=mat)

    def material_of(self, region: str, material: str) -> Material:
        """The material that applies to ``region`` (its override, else its material's value)."""
        if region in self.overrides:
            return self.overrides[region]
        if material not in self.materials:
            raise ParameterError(material, f"no value for material {material!r} in parameter set {self.name!r}")
        return self.materials[material]

    def with_material(self, material: str, **props: float) -> Parameters:
        """Copy with some properties of one material changed."""
        base = self.materials.get(material)
        if base is None:
            raise ParameterError(material, f"unknown material; known: {sorted(self.materials)}")
        mats = dict(self.materials)
        mats[material] = dataclasses.replace(base, **props)
        return dataclasses.replace(self, materials=mats)

    def to_toml(self) -> str:
        """TOML text that :func:`load_parameters` reads back (E in MPa, rho in kg/m^3)."""
        lines = [f'name = "{self.name}"', ""]
        for section, table in (("materials", self.materials), ("overrides", self.overrides)):
            for k, m in table.items():
                lines += [f"[{section}.{k}]", f"E_MPa = {m.E / 1e6:.10g}", f"rho = {m.rho:.10g}",
                          f"nu = {m.nu:.10g}", ""]
        return "\n".join(lines)


def check_range(material: str, m: Material, label: str | None = None) -> None:
    """Raise :class:`ParameterError` if E or rho is outside the documented range of ``material`` (nu: module
    docstring)."""
    ranges = RANGES.get(material)
    if ranges is None:
        return
    for prop in ("E", "rho"):
        r = ranges[prop]
        v = getattr(m, prop)
        if not r.contains(v):
            unit, k = ("MPa", 1e-6) if prop == "E" else ("kg/m^3", 1.0)
            raise ParameterError(f"{label or material}.{prop}",
                                 f"{v * k:g} {unit} outside the documented range [{r.low * k:g}, {r.high * k:g}] "
                                 f"({r.source}); pass allow_out_of_range=True to use it anyway")


def default_parameters() -> Parameters:
    """The named default set ``paper_bones``.

    Bones at the lower modulus and higher density of Table 2, as the paper did (section 2.1.3). Muscle/tissue
    at the lower Table 2 modulus and the upper density. Trunk and joint values are set so that the paper's
    qualitative findings hold (first mode a rigid rotation about the shoulder in both conditions, a z_h trunk
    mode near 12 Hz only when the shoulder can move); calibration against measurements is
    :mod:`handarm.analysis.inverse.calibration`'s job.
    """
    t2 = RANGES
    return Parameters(
        name="paper_bones",
        materials={
            "cortical_bone": Material(t2["cortical_bone"]["E"].low, t2["cortical_bone"]["rho"].high),
            "trabecular_bone": Material(t2["trabecular_bone"]["E"].low, t2["trabecular_bone"]["rho"].high),
            "muscle_tissue": Material(t2["muscle_tissue"]["E"].low, t2["muscle_tissue"]["rho"].high),
            "trunk": Material(25e6, 1030.0),
            "joint": Material(4.5e6, 1100.0),
            "support": Material(1e4, 1.0),  # (2 pi 3.2 Hz)^2 x 24 kg: the middle of the paper's 2.2-4.6 Hz
            "contact_z": Material(5.7e4, 1.0),  # the second paper's palm skin-palm k8 (Table 3)
            "contact_y": Material(1.8e4, 1.0),  # ISO 10068:2012 Model 2, y_h, k4 (the contact-side spring)
        },
    )


def load_parameters(path: str | Path, *, allow_out_of_range: bool = False) -> Parameters:
    """Read a parameter set written by :meth:`Parameters.to_toml` (E in MPa, rho in kg/m^3).

    Materials not in the file keep the default set's values. Every malformed or unknown entry raises
    :class:`~handarm.core.errors.DataFileError` naming the file and the entry; an out-of-range value raises
    :class:`~handarm.core.errors.ParameterError` naming the property.
    """
    path = Path(path)
    return parameters_of(read_toml(path, "parameter file"), path, allow_out_of_range=allow_out_of_range)


def parameters_of(data: Mapping, path: str | Path, *, allow_out_of_range: bool = False,
                  extra: tuple[str, ...] = ()) -> Parameters:
    """A parameter set from the mapping a parameter file holds (``extra``: further top-level tables a caller
    reads itself, e.g. a variant's ``[variant]``); errors name ``path``."""
    unknown = set(data) - {"name", "materials", "overrides", *extra}
    if unknown:
        raise DataFileError(path, f"unknown entry {sorted(unknown)[0]!r}; known: name, materials, overrides")

    def read(section: str) -> dict[str, Material]:
        table = data.get(section, {})
        if not isinstance(table, Mapping):
            raise DataFileError(path, f"[{section}] must be a table of materials")
        out = {}
        for k, v in table.items():
            if section == "materials" and k not in MATERIALS:
                raise DataFileError(path, f"unknown material {k!r}; known: {', '.join(MATERIALS)}")
            if not isinstance(v, Mapping) or set(v) - {"E_MPa", "rho", "nu"}:
                extra = sorted(set(v) - {"E_MPa", "rho", "nu"}) if isinstance(v, Mapping) else []
                raise DataFileError(path, f"{section}.{k}: " + (f"unknown property {extra[0]!r}; " if extra else "")
                                    + "give E_MPa, rho and optionally nu")
            try:
                vals = [v["E_MPa"], v["rho"], v.get("nu", 0.3)]
                if any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in vals):
                    raise TypeError
                out[k] = Material(float(vals[0]) * 1e6, float(vals[1]), float(vals[2]))
            except (KeyError, TypeError):
                raise DataFileError(path, f"{section}.{k} needs numbers E_MPa and rho (and optionally nu)") from None
        return out

    mats = {**default_parameters().materials, **read("materials")}
    return Parameters(materials=mats, overrides=read("overrides"), name=str(data.get("name", path.stem)),
                      allow_out_of_range=allow_out_of_range)


def resolve_parameters(spec: str | Path | None) -> Parameters:
    """The default parameter set (``None``, ``""`` or ``"default"``) or one read from a TOML file."""
    return default_parameters() if spec in (None, "", "default") else load_parameters(spec)
