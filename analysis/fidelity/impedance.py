"""The FE arm as a biodynamic model of a person: one parameter set scored on ISO 10068's driving-point impedance
and on the first paper's measured transmissibility (Table 4), fitted on one and scored on the other.

Structure
---------
The loop's structure (the mean subject's shoulder-motion arm, the pelvis on its compliant support, the calibrated
parameters) with two additions that a bonded palm lacks:

- **the hand-handle interface** (:mod:`handarm.fem.hand_interface`): the skin under the handle, the palm tissue
  (spring and dashpot) in series with the arm, the fingers' tissue on its own path; one interface per direction
  of the grip. ISO 10068 treats the three directions as independent, and its Model 2 has its own parameters per
  axis; here ``radial`` serves z_h and, unless fitted on its own (``normal``), x_h: both directions are radial to
  the cylindrical handle, whose axis is y_h (``axial``) — an assumption the cross-validation tests;
- **a hysteretic loss factor of the soft tissue** (muscle, joints, trunk; a complex modulus ``E (1 + i eta)``):
  a loss that does not grow with frequency as Rayleigh's stiffness term does, nor explode at low frequency as its
  mass term does. Soft tissue's loss factor is about 0.1-0.3 (``docs/assumptions.md``); the fit's range is 0-0.6;
- **the population the standard averages** (:mod:`handarm.analysis.fidelity.population`): ISO 10068's curve is a
  mean over people, so the model's impedance compared with it is the mean over members whose natural frequencies
  scatter about the subject's (``population_sd``, the spread of ``ln s``; 0: the subject alone). Table 4 lists
  each subject's resonances (ranges over six subjects), so the transmissibility is the subject's own.

The impedance is the standard's posture (elbow 90 deg, palm held along z_h and y_h; x_h through the out-of-plane
slab, :mod:`handarm.fem.plate`); the transmissibility is the first paper's (elbow 180 deg, the handle driving along
z_h, palm free along y_h as the loop's best structure), through the same z_h interface: the palm moves at
``v_p / v = Z_c / (Z_c + Z_a)`` of the handle, so each sensor's transmissibility is the bonded palm's times it.

Residuals
---------
Per axis and one-third-octave band: the log-modulus error over its sd, and the phase error over its sd. ISO
10068 gives a range per band, not an sd: the range is read as +-2 sd (``sd = ln(upper / lower) / 4`` for the
modulus, ``(upper - lower) / 4`` for the phase), an assumption.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from handarm.analysis.biodynamics import Reference, iso10068_reference, reference_score
from handarm.analysis.fidelity.population import SD_MAX, max_scale_factor, mean_of_members, member_frequencies
from handarm.analysis.fidelity.tables import curve_resonances
from handarm.analysis.scoring import BAND_HZ
from handarm.core.errors import ParameterError
from handarm.fem.driving_point import ProjectedDrive, drive_projections
from handarm.fem.hand_interface import RANGES, HandInterface
from handarm.fem.harmonic import default_damping
from handarm.geometry.layout import tissue_class
from handarm.geometry.sensors import CHANNEL_PROBES

#: The tissue classes the soft-tissue loss factor acts on.
SOFT_TISSUE = ("muscle", "joint", "trunk")
#: The soft tissue's loss factor range of the fit.
ETA_RANGE = (0.0, 0.6)
#: Hand axes of ISO 10068.
AXES = ("x", "y", "z")
#: The drives' normal modes up to this many times 500 Hz (with the loss corrections in the basis: within 1e-2 of a
#: direct complex solve at the soft tissue's loss factors, ``tests/test_biodynamic.py``).
CUTOFF_FACTOR = 1.5
#: Bonded-palm impedance curves an :class:`Arms` keeps (a few KB each).
ARM_KEPT = 4096


@dataclass(frozen=True)
class BiodynamicSet:
    """The parameters the fit adds to the FE arm: the soft tissue's loss factor, the interfaces, and the spread of
    the population a reference impedance averages (module docstring)."""

    eta_soft: float = 0.0
    radial: HandInterface = HandInterface()
    axial: HandInterface = HandInterface()
    normal: HandInterface | None = None
    population_sd: float = 0.0

    def __post_init__(self) -> None:
        if not ETA_RANGE[0] <= self.eta_soft <= ETA_RANGE[1]:
            raise ParameterError("eta_soft", f"must be in [{ETA_RANGE[0]:g}, {ETA_RANGE[1]:g}], got "
                                             f"{self.eta_soft!r}")
        if not 0.0 <= self.population_sd <= SD_MAX:
            raise ParameterError("population_sd", f"must be in [0, {SD_MAX:g}], got {self.population_sd!r}")

    def interface(self, axis: str) -> HandInterface:
        """The interface of a hand axis: ``axial`` for y_h, ``radial`` for z_h (and x_h without ``normal``)."""
        if axis not in AXES:
            raise ParameterError("axis", f"unknown hand axis {axis!r}; known: {', '.join(AXES)}")
        return self.axial if axis == "y" else (self.normal or self.radial) if axis == "x" else self.radial

    def as_dict(self) -> dict:
        out = {"eta_soft": self.eta_soft, "population_sd": self.population_sd, "radial": self.radial.as_dict(),
               "axial": self.axial.as_dict()}
        return out | ({"normal": self.normal.as_dict()} if self.normal else {})

    @property
    def subject(self) -> BiodynamicSet:
        """The same set for the subject alone (no population average)."""
        return dataclasses.replace(self, population_sd=0.0)

    @classmethod
    def from_dict(cls, d: Mapping) -> BiodynamicSet:
        known = {"eta_soft", "population_sd", "radial", "axial", "normal"}
        extra = sorted(set(d) - known)
        if extra:
            raise ParameterError(extra[0], f"not a field of the biodynamic set; known: {', '.join(sorted(known))}")
        try:
            ifaces = {k: HandInterface(**d[k]) for k in ("radial", "axial", "normal") if d.get(k)}
        except TypeError as exc:
            raise ParameterError("interface", str(exc)) from None
        return cls(float(d.get("eta_soft", 0.0)), population_sd=float(d.get("population_sd", 0.0)), **ifaces)


def soft_regions(model) -> tuple[str, ...]:
    """The soft tissue's regions of ``model`` (not the bones, nor the support's and contact's springs, which are no
    layout regions); ``model`` an :class:`~handarm.fem.model.ArmModel` or its :class:`~handarm.fem.plate.PlateArm`."""
    regions = model.layout.by_name if hasattr(model, "layout") else model.model.layout.by_name
    return tuple(r for r in model.region_names if r in regions and tissue_class(regions[r]) in SOFT_TISSUE)


def soft_loss(model, eta: float) -> dict[str, float]:
    """Region -> loss factor: ``eta`` on the soft tissue's regions of ``model`` (:func:`soft_regions`)."""
    return dict.fromkeys(soft_regions(model), eta)


@dataclass
class Arms:
    """The solved arms: the standard's posture projected per axis, the paper's posture with the sensor channels."""

    posture_90: Mapping[str, ProjectedDrive]
    posture_180: ProjectedDrive
    soft_90: Mapping[str, tuple[str, ...]]
    soft_180: tuple[str, ...]
    #: (axis, loss factor, frequencies) -> the bonded palm's impedance: what every fit at one loss factor asks for
    _arm: dict = field(default_factory=dict, repr=False)

    @classmethod
    def build(cls, params, *, subject="mean", mesh_size: float, condition: str = "shoulder_motion",
              sd_max: float = SD_MAX) -> Arms:
        """Mesh both postures of ``subject`` and project their drives (the only costly part); the standard's
        posture for populations up to spread ``sd_max`` (its members ask for frequencies above the band)."""
        from handarm.fem.model import ArmModel
        from handarm.fem.plate import PlateArm
        from handarm.geometry.anthropometry import resolve_subject

        s = resolve_subject(subject)
        m90 = ArmModel.of_subject(s, elbow_angle_deg=90.0, mesh_size=mesh_size, support=True)
        plate = PlateArm(m90)
        m180 = ArmModel.of_subject(s, elbow_angle_deg=180.0, mesh_size=mesh_size, support=True)
        soft = {"x": soft_regions(plate), "y": soft_regions(m90), "z": soft_regions(m90)}
        kw = {"cutoff_factor": CUTOFF_FACTOR, "lossy": soft["z"]}
        fmax = max(BAND_HZ[1], 500.0)
        f90 = 500.0 * max_scale_factor(sd_max)  # the population's members reach up to f / s_min
        p90 = dict(drive_projections(m90, params, condition, f90, **kw))
        p90 |= drive_projections(plate, params, condition, f90, axes=("x",), **kw)
        outputs = {ch: int(m180.sensor_dofs[probe][comp]) for ch, (probe, comp) in CHANNEL_PROBES.items()}
        p180 = drive_projections(m180, params, condition, fmax, axes=("z",), grip="free_y", outputs=outputs,
                                 **kw)["z"]
        return cls(p90, p180, soft, soft_regions(m180))

    def arm_impedance(self, axis: str, f_hz, eta: float) -> np.ndarray:
        """The bonded palm's impedance along ``axis`` at elbow 90 deg with the soft tissue's loss ``eta`` (kept:
        the protocol's fits ask for ISO's bands at each loss factor of its grid again and again; a read-only
        array)."""
        f = np.ascontiguousarray(f_hz, float)
        key = (axis, float(eta), f.tobytes())
        if key not in self._arm:
            z = self.posture_90[axis].impedance(f, default_damping(), dict.fromkeys(self.soft_90[axis], eta))
            z.flags.writeable = False
            self._arm[key] = z
            while len(self._arm) > ARM_KEPT:
                self._arm.pop(next(iter(self._arm)))
        return self._arm[key]

    def impedance(self, axis: str, f_hz, bset: BiodynamicSet | None, arm: np.ndarray | None = None) -> np.ndarray:
        """The handle's impedance along ``axis`` (elbow 90 deg) through the interface, the mean over the set's
        population (``None``: the bonded palm, no soft-tissue loss, the subject); ``arm``: the bonded palm's
        impedance at the set's loss on the members' frequencies
        (:func:`~handarm.analysis.fidelity.population.member_frequencies`), when the caller has it."""
        f = np.asarray(f_hz, float)
        if bset is None:
            return self.arm_impedance(axis, f, 0.0)
        fm = member_frequencies(f, bset.population_sd)
        arm = self.arm_impedance(axis, fm, bset.eta_soft) if arm is None else arm
        return mean_of_members(f, bset.interface(axis).impedance(2 * np.pi * fm, arm)[0], bset.population_sd)

    def transmissibility(self, f_hz, bset: BiodynamicSet | None) -> np.ndarray:
        """``(n_f, 6)`` handle-to-sensor transmissibility at elbow 180 deg (z_h drive; ``None``: bonded palm)."""
        f = np.asarray(f_hz, float)  # the subject's own: Table 4 lists each subject's resonances
        eta = bset.eta_soft if bset else 0.0
        za, t = self.posture_180.response(f, default_damping(), dict.fromkeys(self.soft_180, eta))
        if bset is None:
            return t
        return t * bset.radial.impedance(2 * np.pi * f, za)[1][:, None]


def transmissibility_rows(arms: Arms, bset: BiodynamicSet | None, n: int = 2000) -> list[dict]:
    """The resonances of the transmissibility per channel at the extended arm
    (:func:`handarm.analysis.fidelity.tables.curve_resonances`)."""
    f = np.geomspace(*BAND_HZ, n)
    return curve_resonances(f, arms.transmissibility(f, bset))


def band_residuals(Z: np.ndarray, ref: Reference) -> np.ndarray:
    """Log-modulus and phase residuals over their sds (module docstring), the modulus's first."""
    sd_m = np.log(ref.upper / ref.lower) / 4
    sd_p = (ref.phase_upper - ref.phase_lower) / 4
    dm = np.log(np.abs(Z) / ref.modulus) / sd_m
    dp = ((np.degrees(np.angle(Z)) - ref.phase_deg + 180) % 360 - 180) / sd_p
    return np.r_[dm, dp]


# --- the fit: each interface's six parameters, and the loss factor, on bounded coordinates ------------------
_LOG = ("stiffness", "damping", "finger_stiffness", "finger_damping")
_FIELDS = tuple(f.name for f in dataclasses.fields(HandInterface))


def _bounds(name: str) -> tuple[float, float]:
    lo, hi = RANGES[name]
    return (np.log(lo), np.log(hi)) if name in _LOG else (lo, hi)


#: The hand axes each interface serves (:meth:`BiodynamicSet.interface`).
SERVES = {"radial": "z_h (x_h without its own)", "axial": "y_h", "normal": "x_h"}


def parameter_rows(bset: BiodynamicSet) -> list[dict]:
    """Each interface parameter of ``bset`` against its documented range (:data:`~handarm.fem.hand_interface.
    RANGES`, twice the sources' span so that a fit there says so): ``at`` is ``"lower"``, ``"upper"`` or ``""``
    (within 1e-3 of the range in the fit's coordinates, logarithmic for stiffness and damping). A mass at its
    lower bound 0 is the element left out (``"absent"``), and a fingers' spring and dashpot without a fingers'
    mass do nothing (``"unused"``)."""
    rows = []
    for slot in ("radial", "axial", "normal"):
        iface = getattr(bset, slot)
        if iface is None:
            continue
        no_fingers = iface.finger_mass <= 1e-9
        for name in _FIELDS:
            v, (lo, hi) = float(getattr(iface, name)), RANGES[name]
            x, (a, b) = (np.log(v) if name in _LOG else v), _bounds(name)
            at = "lower" if abs(x - a) <= 1e-3 * (b - a) else "upper" if abs(x - b) <= 1e-3 * (b - a) else ""
            note = ("unused" if no_fingers and name in ("finger_stiffness", "finger_damping")
                    else "absent" if at == "lower" and lo == 0.0 else "")
            rows.append({"interface": slot, "serves": SERVES[slot], "parameter": name, "value": v, "low": lo,
                         "high": hi, "at": at, "note": note})
    return rows


def _encode(bset: BiodynamicSet, slots: tuple[str, ...]) -> np.ndarray:
    x = [bset.eta_soft]
    for slot in slots:
        iface = getattr(bset, slot) or bset.radial
        x += [np.log(getattr(iface, k)) if k in _LOG else getattr(iface, k) for k in _FIELDS]
    return np.array(x)


def _decode(x: np.ndarray, slots: tuple[str, ...], start: BiodynamicSet) -> BiodynamicSet:
    """``start`` with the loss factor and the ``slots``' interfaces of ``x``."""
    kw, i = {"eta_soft": float(np.clip(x[0], *ETA_RANGE))}, 1
    for slot in slots:
        vals = {}
        for k in _FIELDS:
            lo, hi = RANGES[k]
            vals[k] = float(np.clip(np.exp(x[i]) if k in _LOG else x[i], lo, hi))
            i += 1
        kw[slot] = HandInterface(**vals)
    return dataclasses.replace(start, **kw)


@dataclass(frozen=True)
class ImpedanceFit:
    """A fitted set, what it was fitted on, and its residual's chi-square."""

    bset: BiodynamicSet
    fitted_on: tuple[str, ...]
    chi2: float
    n_residuals: int
    n_parameters: int


def fit_impedance(arms: Arms, axes: tuple[str, ...], *, own_normal: bool = False,
                  start: BiodynamicSet | None = None, eta_fixed: float | None = None,
                  fixed: Mapping[str, float] | None = None,
                  references: Mapping[str, Reference] | None = None) -> ImpedanceFit:
    """Least squares of :func:`band_residuals` on ISO 10068's ``axes``; the interfaces those axes use (and, with
    ``own_normal``, x_h's own) and the soft tissue's loss factor (held at ``eta_fixed`` when given); ``fixed``:
    ``"<slot>.<field>" -> value`` held too (e.g. ``{"radial.stiffness": 1e4}``); ``references``: axis ->
    reference other than ISO 10068's (a test's synthetic target, another standard's table)."""
    if not axes or set(axes) - set(AXES):
        raise ParameterError("axes", f"fit on a non-empty subset of {AXES}, got {axes!r}")
    free = {"radial": "z" in axes or ("x" in axes and not own_normal), "axial": "y" in axes,
            "normal": own_normal and "x" in axes}
    slots = tuple(k for k, used in free.items() if used)
    refs = {a: (references or {}).get(a) or iso10068_reference(a) for a in axes}
    start = start or BiodynamicSet(eta_soft=0.2)
    x0 = _encode(start, slots)
    lo = np.array([ETA_RANGE[0]] + [_bounds(k)[0] for _ in slots for k in _FIELDS])
    hi = np.array([ETA_RANGE[1]] + [_bounds(k)[1] for _ in slots for k in _FIELDS])
    held = {0: eta_fixed} if eta_fixed is not None else {}
    for key, value in (fixed or {}).items():
        slot, name = key.split(".", 1)
        if slot not in slots or name not in _FIELDS:
            raise ParameterError("fixed", f"{key!r} is not a fitted field; fitted: {', '.join(slots)} x {_FIELDS}")
        held[1 + slots.index(slot) * len(_FIELDS) + _FIELDS.index(name)] = np.log(value) if name in _LOG else value
    for i, v in held.items():
        x0[i], lo[i], hi[i] = v, v - 1e-12 * max(1.0, abs(v)), v + 1e-12 * max(1.0, abs(v))
    x0 = np.clip(x0, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
    arm: dict = {}  # the bonded palm's impedance depends on the loss factor only: cached by it, per axis

    def res(x):
        bset = _decode(x, slots, start)
        out = []
        for a in axes:
            f, key = refs[a].frequency_hz, (a, round(bset.eta_soft, 12))
            if key not in arm:
                arm[key] = arms.arm_impedance(a, member_frequencies(f, bset.population_sd), bset.eta_soft)
            out.append(band_residuals(arms.impedance(a, f, bset, arm[key]), refs[a]))
        return np.concatenate(out)

    sol = least_squares(res, x0, bounds=(lo, hi), x_scale="jac", max_nfev=400)
    best = _decode(sol.x, slots, start)
    if eta_fixed is not None:  # held exactly, not within the bounds' 1e-12 around it
        best = dataclasses.replace(best, eta_soft=float(eta_fixed))
    r = res(sol.x)
    return ImpedanceFit(best, tuple(axes), float(r @ r), int(r.size), int(sol.x.size - len(held)))


def impedance_scores(arms: Arms, bset: BiodynamicSet | None) -> dict[str, dict]:
    """Per ISO axis: modulus and phase bands in range, rms dB and deg errors, the best constant's (the floor);
    ``None``: the bonded palm; a set's population mean (its ``subject`` for the subject alone)."""
    out = {}
    for a in AXES:
        ref = iso10068_reference(a)
        out[a] = reference_score(ref.frequency_hz, arms.impedance(a, ref.frequency_hz, bset), ref)
    return out
