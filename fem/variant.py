"""A model variant: everything that makes one FE hand-arm model, in one file a user can read, reuse and share.

A variant is the boundary condition, how the handle holds the palm (``grip``, :mod:`handarm.fem.base_excitation`;
``contact``: through the compliant contact of :mod:`handarm.fem.contact`), whether the pelvis rests on a compliant
support (:mod:`handarm.fem.support`), the material parameter set with its per-region overrides
(:class:`~handarm.fem.materials.Parameters`), point masses at the sensors (``sensor_masses``, kg: the strapped
accelerometers), sensors on a compliant mount (``sensor_mounts``: location -> mass, natural frequency and damping
ratio, :mod:`handarm.fem.mount`; a resonance of the measuring chain, seen in the transmissibility, not a mode of
the arm), masses on springs at points of a segment's bone axis (``segment_mounts``: segment, fraction from its
distal joint, mass, natural frequency and damping ratio; soft tissue wobbling on the bone, read by no sensor;
the mass it takes from the muscle is in the parameter set's density override), the fingers between the handle and
the palm (``fingers_factor``: the second paper's index and middle fingers with their springs scaled by it,
:mod:`handarm.fem.finger`; absent: no fingers), the damping ratio of the modes
below Rayleigh's lower pair (``damping_floor_zeta``,
:class:`~handarm.fem.system.FlooredRayleigh`; absent: Rayleigh all the way down) and the most that of the modes
above its upper pair may be (``damping_cap_zeta``; absent: Rayleigh all the way up), whether the trunk is banded
(``trunk_bands``: a lumbar band and a shoulder-girdle band around the trunk's core,
:class:`~handarm.geometry.anatomy.Anatomy`; :func:`variant_model` meshes it), and where it came from
(``fitted_to``: what was fitted to which data; ``note``). The closed loop on the
measured tables writes one per accepted step (:mod:`handarm.analysis.fidelity.loop`); ``handarm fidelity
--variants DIR`` scores every file in a folder.

File format (TOML): the parameter file of :meth:`Parameters.to_toml` with a ``[variant]`` table::

    [variant]
    condition = "shoulder_motion"
    grip = "free_y"
    support = true
    fitted_to = "table5_measured"
    note = "support x10"
    sensor_masses = { wrist = 0.012 }
    sensor_mounts = { elbow = { mass_kg = 0.0095, f_hz = 340.0, zeta = 0.2 } }
    segment_mounts = [ { segment = "forearm", fraction = 0.5, mass_kg = 0.19, f_hz = 40.0, zeta = 0.3 } ]
    damping_floor_zeta = 0.12
    damping_cap_zeta = 0.04
    fingers_factor = 1.0
    trunk_bands = true
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from handarm.core.errors import DataFileError, ParameterError
from handarm.core.io import parse_toml, read_toml
from handarm.fem.base_excitation import GRIPS
from handarm.fem.conditions import check_condition
from handarm.fem.materials import Parameters, parameters_of
from handarm.fem.mount import Mount
from handarm.geometry.segments import SEGMENT_JOINTS
from handarm.geometry.sensors import LOCATION_PROBES


@dataclass(frozen=True)
class Variant:
    """One model variant (module docstring)."""

    name: str
    params: Parameters
    condition: str = "shoulder_motion"
    grip: str = "held"
    support: bool = False
    fitted_to: str = "nothing"
    note: str = ""
    sensor_masses: dict[str, float] = field(default_factory=dict)
    sensor_mounts: dict[str, Mount] = field(default_factory=dict)
    damping_floor_zeta: float | None = None
    damping_cap_zeta: float | None = None
    trunk_bands: bool = False
    segment_mounts: tuple[tuple[str, float, Mount], ...] = ()
    fingers_factor: float | None = None

    def __post_init__(self) -> None:
        check_condition(self.condition)
        if not isinstance(self.trunk_bands, bool):
            raise ParameterError("trunk_bands", f"must be true or false, got {self.trunk_bands!r}")
        self.damping()  # checks the floor and the cap
        if self.grip not in GRIPS:
            raise ParameterError("grip", f"unknown grip {self.grip!r}; known: {', '.join(GRIPS)}")
        for loc, m in self.sensor_masses.items():
            if loc not in LOCATION_PROBES:
                raise ParameterError("sensor_masses", f"unknown location {loc!r}; known: {', '.join(LOCATION_PROBES)}")
            if isinstance(m, bool) or not isinstance(m, (int, float)) or not 0 <= m < 1:
                raise ParameterError(f"sensor_masses.{loc}", f"must be a mass in kg in [0, 1), got {m!r}")
        for loc, m in self.sensor_mounts.items():
            if loc not in LOCATION_PROBES or not isinstance(m, Mount):
                raise ParameterError("sensor_mounts", "need location -> Mount (locations: "
                                     f"{', '.join(LOCATION_PROBES)}), got {loc!r}: {m!r}")
        for entry in self.segment_mounts:
            ok = len(entry) == 3 and entry[0] in SEGMENT_JOINTS and isinstance(entry[2], Mount)
            if not ok or isinstance(entry[1], bool) or not isinstance(entry[1], (int, float)) or \
                    not 0 <= entry[1] <= 1:
                raise ParameterError("segment_mounts", "need (segment, fraction in [0, 1], Mount) (segments: "
                                     f"{', '.join(SEGMENT_JOINTS)}), got {entry!r}")

        f = self.fingers_factor
        if f is not None and (isinstance(f, bool) or not isinstance(f, (int, float)) or not 0 < f < float("inf")):
            raise ParameterError("fingers_factor", f"must be a positive factor on the fingers' springs, got {f!r}")

    @property
    def fingers(self) -> tuple:
        """The fingers between the handle and the palm (none without ``fingers_factor``)."""
        from handarm.fem.finger import scaled_fingers

        return scaled_fingers(self.fingers_factor)

    def damping(self):
        """The model's damping: the project's Rayleigh pairs, with the floor below the lower pair and the cap
        above the upper pair where set."""
        from handarm.fem.harmonic import default_damping, floored_damping

        floor, cap = self.damping_floor_zeta, self.damping_cap_zeta
        for name, z in (("damping_floor_zeta", floor), ("damping_cap_zeta", cap)):
            if z is not None and (isinstance(z, bool) or not isinstance(z, (int, float))):
                raise ParameterError(name, f"must be a damping ratio, got {z!r}")
        if floor is None and cap is None:
            return default_damping()
        try:
            return floored_damping(floor, cap)
        except ParameterError as exc:  # name the variant's entry, not the damping's field
            raise ParameterError("damping_cap_zeta" if exc.name.startswith("cap") else "damping_floor_zeta",
                                 str(exc).split(": ", 1)[1]) from None

    @property
    def contact(self) -> bool:
        """Whether the model needs the hand-handle contact springs (the ``contact`` grip)."""
        return self.grip == "contact"

    @property
    def key(self) -> str:
        """Equal for two variants that build the same model (their names and provenance aside)."""
        masses, mounts = sorted(self.sensor_masses.items()), sorted(self.sensor_mounts.items())
        return (f"{self.condition} {self.grip} {self.support} {self.trunk_bands} {masses} {mounts} "
                f"{self.segment_mounts} {self.damping_floor_zeta} {self.fingers_factor} "
                + ("" if self.damping_cap_zeta is None else f"cap {self.damping_cap_zeta} ")
                + f"{self.params.to_toml().split(chr(10), 1)[1]}")

    def to_toml(self) -> str:
        head = ["[variant]", f'condition = "{self.condition}"', f'grip = "{self.grip}"',
                f"support = {'true' if self.support else 'false'}", f'fitted_to = "{self.fitted_to}"',
                f'note = "{self.note}"']
        if self.sensor_masses:
            head.append("sensor_masses = { " + ", ".join(f"{k} = {v:.6g}" for k, v in self.sensor_masses.items())
                        + " }")
        if self.sensor_mounts:
            head.append("sensor_mounts = { " + ", ".join(
                f"{k} = {{ mass_kg = {m.mass_kg:.6g}, f_hz = {m.f_hz:.6g}, zeta = {m.zeta:.6g} }}"
                for k, m in self.sensor_mounts.items()) + " }")
        if self.segment_mounts:
            head.append("segment_mounts = [ " + ", ".join(
                f'{{ segment = "{seg}", fraction = {x:.6g}, mass_kg = {m.mass_kg:.6g}, f_hz = {m.f_hz:.6g}, '
                f"zeta = {m.zeta:.6g} }}" for seg, x, m in self.segment_mounts) + " ]")
        if self.damping_floor_zeta is not None:
            head.append(f"damping_floor_zeta = {self.damping_floor_zeta:.6g}")
        if self.damping_cap_zeta is not None:
            head.append(f"damping_cap_zeta = {self.damping_cap_zeta:.6g}")
        if self.fingers_factor is not None:
            head.append(f"fingers_factor = {self.fingers_factor:.6g}")
        if self.trunk_bands:
            head.append("trunk_bands = true")
        head.append("")
        return self.params.to_toml().replace(f'name = "{self.params.name}"\n', f'name = "{self.name}"\n\n'
                                             + "\n".join(head), 1)


def load_variant(path: str | Path) -> Variant:
    """Read a variant file; a bad ``[variant]`` entry names the file and the entry."""
    path = Path(path)
    return variant_of(read_toml(path, "variant file"), path)


def reloaded(v: Variant) -> Variant:
    """``v`` as its file reads back: the values its TOML text holds (what every later reader of the file gets)."""
    return variant_of(parse_toml(v.to_toml()), Path(f"{v.name}.toml"))


def variant_of(data: dict, path: Path) -> Variant:
    """A variant from the tables of its file (``path`` names the file in errors)."""
    v = data.get("variant")
    keys = {"condition", "grip", "support", "fitted_to", "note", "sensor_masses", "sensor_mounts",
            "segment_mounts", "damping_floor_zeta", "damping_cap_zeta", "fingers_factor", "trunk_bands"}
    if not isinstance(v, dict) or set(v) - keys:
        extra = sorted(set(v) - keys) if isinstance(v, dict) else []
        raise DataFileError(path, "needs a [variant] table" + (f"; unknown entry {extra[0]!r}" if extra else "")
                            + f" (entries: {', '.join(sorted(keys))})")
    for flag in ("support", "trunk_bands"):
        if not isinstance(v.get(flag, False), bool):
            raise DataFileError(path, f"variant.{flag} must be true or false")
    masses = v.get("sensor_masses", {})
    if not isinstance(masses, dict):
        raise DataFileError(path, "variant.sensor_masses must be a table location = kg")
    mounts = _mounts_of(v.get("sensor_mounts", {}), path)
    segment_mounts = _segment_mounts_of(v.get("segment_mounts", []), path)
    params = parameters_of(data, path, extra=("variant",))
    try:
        return Variant(name=str(data.get("name", path.stem)), params=params,
                       condition=str(v.get("condition", "shoulder_motion")), grip=str(v.get("grip", "held")),
                       support=v.get("support", False), fitted_to=str(v.get("fitted_to", "nothing")),
                       note=str(v.get("note", "")), sensor_masses=dict(masses), sensor_mounts=mounts,
                       damping_floor_zeta=v.get("damping_floor_zeta"), damping_cap_zeta=v.get("damping_cap_zeta"),
                       trunk_bands=v.get("trunk_bands", False),
                       segment_mounts=segment_mounts, fingers_factor=v.get("fingers_factor"))
    except ParameterError as exc:
        raise DataFileError(path, str(exc)) from None


def _mounts_of(table, path: Path) -> dict[str, Mount]:
    if not isinstance(table, dict) or not all(isinstance(m, dict) for m in table.values()):
        raise DataFileError(path, "variant.sensor_mounts must be a table location = { mass_kg, f_hz, zeta }")
    out = {}
    for loc, m in table.items():
        if set(m) != {"mass_kg", "f_hz", "zeta"}:
            raise DataFileError(path, f"variant.sensor_mounts.{loc} needs exactly mass_kg, f_hz and zeta, got "
                                f"{sorted(m)}")
        try:
            out[loc] = Mount(float(m["mass_kg"]), float(m["f_hz"]), float(m["zeta"]))
        except (TypeError, ValueError, ParameterError) as exc:
            raise DataFileError(path, f"variant.sensor_mounts.{loc}: {exc}") from None
    return out


def _segment_mounts_of(rows, path: Path) -> tuple[tuple[str, float, Mount], ...]:
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        raise DataFileError(path, "variant.segment_mounts must be a list of { segment, fraction, mass_kg, f_hz, "
                            "zeta }")
    out = []
    for k, r in enumerate(rows):
        if set(r) != {"segment", "fraction", "mass_kg", "f_hz", "zeta"}:
            raise DataFileError(path, f"variant.segment_mounts[{k}] needs exactly segment, fraction, mass_kg, f_hz "
                                f"and zeta, got {sorted(r)}")
        try:
            out.append((str(r["segment"]), float(r["fraction"]), Mount(float(r["mass_kg"]), float(r["f_hz"]),
                                                                       float(r["zeta"]))))
        except (TypeError, ValueError, ParameterError) as exc:
            raise DataFileError(path, f"variant.segment_mounts[{k}]: {exc}") from None
    return tuple(out)


def load_variant_instead_of(variant: str | Path, params) -> Variant:
    """A step's ``--variant`` file, refused beside ``--params`` (a variant carries its parameters)."""
    if params not in (None, ""):
        raise ParameterError("params", "give --params or --variant, not both (a variant carries its parameters)")
    return load_variant(variant)


def variant_inputs(mesh: str | Path, variant: str | Path | None, params=None):
    """What a step needs of ``--params`` or ``--variant`` (never both): ``(model, parameters, sensor masses,
    label)``; a variant builds its structure (support, contact) on the mesh and brings its own parameters."""
    from handarm.fem.materials import resolve_parameters
    from handarm.fem.model import ArmModel

    if variant is None:
        return ArmModel.from_file(mesh), resolve_parameters(params), {}, None
    v = load_variant_instead_of(variant, params)
    if v.sensor_mounts:
        raise ParameterError("variant", f"{variant}: sensor mounts are a resonance of the measuring chain, not of the "
                             "arm; the fidelity step scores them (handarm fidelity --variants), this step does not")
    if v.segment_mounts:
        raise ParameterError("variant", f"{variant}: its wobbling soft-tissue masses are coupled by the reduced arm "
                             "only; the fidelity step scores them (handarm fidelity --variants), this step cannot "
                             "build them yet")
    if v.fingers:
        raise ParameterError("variant", f"{variant}: its fingers between the handle and the palm are coupled by the "
                             "reduced arm only; the fidelity step scores them (handarm fidelity --variants), this "
                             "step cannot build them yet")
    return variant_model(mesh, v), v.params, dict(v.sensor_masses), v.name


def variant_model(mesh: str | Path, v: Variant):
    """The FE model of a variant on the pipeline's mesh: its support and contact on that mesh, or, for a banded
    trunk on a mesh without bands, the mesh's subject, posture and element sizes meshed again with the bands
    (every other anatomical dimension the default :class:`~handarm.geometry.anatomy.Anatomy`'s, as the
    pipeline's mesh)."""
    from handarm.fem.model import ArmModel, mesh_meta
    from handarm.geometry.layout import TRUNK_BAND_REGIONS

    layout, meta = mesh_meta(mesh)
    if not v.trunk_bands or set(TRUNK_BAND_REGIONS) <= set(layout.by_name):
        return ArmModel.from_file(mesh, support=v.support, contact=v.contact)
    return variant_subject_model(v, layout.subject, mesh_size=float(meta["mesh_size"]),
                                 elbow_angle_deg=layout.elbow_angle_deg,
                                 wall_elements=int(meta.get("wall_elements", 2)))


def variant_subject_model(v: Variant, subject, *, mesh_size: float, elbow_angle_deg: float = 180.0,
                          wall_elements: int = 1):
    """One subject's FE model with a variant's structure (support, contact, banded trunk), meshed for that
    subject at ``elbow_angle_deg`` (every other anatomical dimension the default
    :class:`~handarm.geometry.anatomy.Anatomy`'s): the virtual laboratory's subjects and the posture scan."""
    from handarm.fem.model import ArmModel
    from handarm.geometry.anatomy import Anatomy
    from handarm.geometry.layout import build_layout

    layout = build_layout(subject, elbow_angle_deg=elbow_angle_deg, anatomy=Anatomy(trunk_bands=v.trunk_bands))
    return ArmModel.of_layout(layout, mesh_size=mesh_size, wall_elements=wall_elements, support=v.support,
                              contact=v.contact)
