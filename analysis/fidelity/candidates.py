"""The closed loop's candidate library (:mod:`handarm.analysis.fidelity.loop`): physical effects with one parameter
each, evaluated on the reduced arm (:class:`~handarm.fem.reduced.Modification`), each with its range and source:

- a region's modulus factor: the body's support below the pelvis (:mod:`handarm.fem.support`, when the model has
  one: its fore-aft and vertical springs together, and each alone), the compliant bands of a banded trunk
  (``trunk_band@lumbar_band``, ``trunk_band@shoulder_girdle``, :class:`~handarm.geometry.anatomy.Anatomy`, when
  the model has them), the hand-handle contact springs along z_h and y_h (:mod:`handarm.fem.contact`, when the
  model has them), each joint band, each segment's muscle and the trunk block, each within its documented range
  (:data:`handarm.fem.materials.RANGES`; the muscle within Table 2);
- the strapped sensor's mass at each location (:data:`SENSOR_MASS_KG`);
- the sensor on the soft tissue over the bone at each location (``sensor_mount@<loc>``: the sensor's mass on a
  compliant layer, its natural frequency in :data:`SENSOR_MOUNT_HZ`, :mod:`handarm.fem.mount`): a resonance of
  the measuring chain, not of the arm, that a strapped accelerometer's transmissibility shows all the same;
- the soft tissue under the strap moving on the bone with the sensor on it (``tissue@<loc>``: a wobbling mass of
  :data:`TISSUE_MASS_KG`, its natural frequency in :data:`TISSUE_HZ`), which, unlike the sensor's 10 g, loads
  the arm;
- soft tissue wobbling along a whole segment (``wobble@<segment>``: :data:`WOBBLE_SHARE` of the segment's muscle
  mass taken from the muscle onto a sprung mass at mid-segment, its natural frequency in :data:`WOBBLE_HZ`;
  offered when the reduced arm holds the segment's station vectors);
- the fingers around the handle (``fingers``: the second paper's index and middle fingers between the handle and
  the palm's distal edge, :mod:`handarm.fem.finger`, their springs scaled by one factor over
  :data:`FINGER_FACTOR`; offered when the reduced arm is built with ``fingers=True``);
- the damping of the slow modes (``low_frequency_damping``: the modal damping ratio held constant below
  Rayleigh's lower pair instead of Rayleigh's ``alpha / (2 w)``, :class:`~handarm.fem.system.FlooredRayleigh`,
  over :data:`DAMPING_FLOOR`), and of the fast ones (``high_frequency_damping``: the ratio above Rayleigh's upper
  pair held at most at a value of :data:`DAMPING_CAP` instead of growing as ``beta w / 2``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from handarm.fem.contact import CONTACT_REGIONS
from handarm.fem.finger import scaled_fingers
from handarm.fem.harmonic import damping_floor_and_cap, floored_damping
from handarm.fem.materials import RANGES
from handarm.fem.mount import Mount
from handarm.fem.reduced import Modification, ReducedArm
from handarm.fem.support import SUPPORT_REGIONS
from handarm.geometry.layout import JOINT_REGIONS, MUSCLE_REGIONS, TRUNK_BAND_REGIONS
from handarm.geometry.sensors import RESPONSE_LOCATIONS

#: The sensor locations the library's sensor and tissue candidates act at.
LOCATIONS = RESPONSE_LOCATIONS


@dataclass(frozen=True)
class Candidate:
    """One physical effect with one parameter within ``[low, high]``: a factor on ``target``'s modulus
    (``kind="modulus"``, a region; the current value is 1) or a point mass in kg at a sensor location
    (``kind="mass"``) or the natural frequency in Hz of the sensor on the tissue at a location (``kind="mount"``)
    or of the tissue under the strap, with the sensor, on the bone (``kind="tissue"``) or of a share of a
    segment's muscle wobbling at mid-segment (``kind="wobble"``, its mass ``kg``) or a factor on the fingers'
    springs (``kind="fingers"``) or the damping ratio of the modes below Rayleigh's lower pair
    (``kind="damping"``) or the most that of the modes above its upper pair may be (``kind="damping_cap"``);
    for a mass, a mount, the tissue, the fingers or a damping ratio the prior centre is the range's geometric
    middle."""

    name: str
    target: str  # a region (several joined by "+": one factor on each), a location, or "" for the damping
    low: float
    high: float
    source: str
    kind: str = "modulus"
    kg: float = 0.0

    @property
    def prior_sd(self) -> float:
        return np.log(self.high / self.low) / 4.0

    @property
    def centre(self) -> float:
        return 1.0 if self.kind == "modulus" else float(np.sqrt(self.low * self.high))

    def log_prior(self, value: float) -> float:
        """``-(ln value/centre)^2 / (2 sd^2)``: 0 at the prior centre."""
        return -np.log(value / self.centre) ** 2 / (2 * self.prior_sd**2)

    def apply(self, mod: Modification, value: float) -> Modification:
        """``mod`` with this effect at ``value`` on top."""
        if self.kind == "mass":
            return dataclasses.replace(mod, masses={**mod.masses, self.target: mod.masses.get(self.target, 0.0)
                                                    + value})
        if self.kind in MOUNTED:  # the sensor's support at a location: the sensor alone, or with the tissue
            kg, zeta = MOUNTED[self.kind]
            return dataclasses.replace(mod, mounts={**mod.mounts, self.target: Mount(kg, float(value), zeta)})
        if self.kind in DAMPING_KINDS:  # the floor and the cap: each keeps the other
            floor, cap = damping_floor_and_cap(mod.damping)
            floor, cap = (value, cap) if self.kind == "damping" else (floor, value)
            return dataclasses.replace(mod, damping=floored_damping(floor, cap))
        if self.kind == "fingers":
            return dataclasses.replace(mod, fingers=scaled_fingers(value))
        if self.kind == "wobble":  # the wobbling share leaves the muscle: the segment's mass is kept
            reg = f"{self.target}_muscle"
            return dataclasses.replace(
                mod, rho_factor={**mod.rho_factor, reg: mod.rho_factor.get(reg, 1.0) * (1 - WOBBLE_SHARE)},
                segment_mounts=mod.segment_mounts + ((self.target, WOBBLE_AT, Mount(self.kg, float(value),
                                                                                   WOBBLE_ZETA)),))
        E = dict(mod.E_factor)
        for region in self.regions:
            E[region] = E.get(region, 1.0) * value
        return dataclasses.replace(mod, E_factor=E)

    @property
    def regions(self) -> tuple[str, ...]:
        """The regions whose modulus a ``modulus`` candidate scales (none for the other kinds)."""
        return tuple(self.target.split("+")) if self.kind == "modulus" else ()


#: The strapped sensors' mass (kg): the first paper's tri-axial PCB accelerometers on Velcro strips fastened near
#: each joint (section 2.2). A tri-axial PCB accelerometer weighs about 4-10 g, a strip with its mount some more;
#: the range 3-30 g holds both, its geometric middle (9.5 g) is the prior centre.
SENSOR_MASS_KG = (0.003, 0.030)
#: The sensor on the soft tissue over the bone: the accelerometer (the geometric middle of
#: :data:`SENSOR_MASS_KG`) on the skin and muscle between strap and bone, a mount whose natural frequency is
#: scanned over 20-600 Hz (ISO 5349-2:2001 asks for a mounting resonance well above the band of interest,
#: which a Velcro strip over muscle need not meet; the range spans the band of the measurements) with an
#: assumed damping ratio of 0.2 (soft tissue is lossy; no source in this project measures it).
SENSOR_MOUNT_HZ = (20.0, 600.0)
SENSOR_MOUNT_ZETA = 0.2
#: The soft tissue under a strapped sensor as a wobbling mass on the bone, the sensor reading its motion (the
#: wobbling-mass idea of impact biomechanics, Gruber et al. 1998, J. Biomech. 31:439-444; skin-mounted sensors
#: on muscle measure soft-tissue vibration at 10-50 Hz, Wakeling & Nigg 2001, J. Biomech. 34:539-543). Its
#: mass: the soft tissue of a 3 cm slice (a Velcro strip's width) of a limb about 8 cm across, muscle density
#: 1060 kg/m^3: pi 0.04^2 0.03 1060 = 0.16 kg, less the bone's share, 0.15 kg (an estimate; no source in this
#: project weighs it). Its frequency is scanned over 10-200 Hz: Wakeling & Nigg's band for relaxed muscle, up to
#: the stiffer tissue of a gripping, pushing arm (an assumption); its damping ratio 0.3 is assumed (soft tissue
#: vibration decays within a few cycles).
TISSUE_MASS_KG = 0.15
TISSUE_HZ = (10.0, 200.0)
TISSUE_ZETA = 0.3
#: Soft tissue wobbling along a whole segment: a share of the forearm's or the upper arm's muscle mass moving on
#: the bone as one sprung mass at mid-segment (the wobbling masses of Gruber et al. 1998 are most of a segment's
#: soft tissue; here a quarter, the most that keeps the remaining muscle's density within Table 2's 750-1200
#: kg/m^3 from the 1200 of the project's parameter sets: an assumption, not a measured share). Its frequency is
#: scanned over 5-150 Hz (Wakeling & Nigg's 10-50 Hz soft-tissue band, widened both ways), its damping ratio 0.3
#: assumed as for :data:`TISSUE_ZETA`.
WOBBLE_SEGMENTS = ("forearm", "upper_arm")
WOBBLE_SHARE, WOBBLE_AT = 0.25, 0.5
WOBBLE_HZ = (5.0, 150.0)
WOBBLE_ZETA = 0.3
#: The fingers' springs, scaled together relative to the second paper's bare-hand values (its Table 3, identified
#: by PSO for the bent arm; the paper gives no uncertainty, and several of its stiffnesses are round values of
#: 100-300 N/m, k4, k6, k12 and Kb, as a search's bounds would be): a decade either way (an assumption), the
#: paper's values the prior centre. The finger resonances
#: (280 and 369 Hz at the paper's values) then span 89-1170 Hz.
FINGER_FACTOR = (0.1, 10.0)
#: The candidate kinds that put a mass on a spring at a sensor location: kind -> (mass in kg, damping ratio).
MOUNTED = {"mount": (float(np.sqrt(np.prod(SENSOR_MASS_KG))), SENSOR_MOUNT_ZETA),
           "tissue": (TISSUE_MASS_KG, TISSUE_ZETA)}
#: The candidate kinds that set a modal damping ratio (they move no natural frequency, only which peaks show).
DAMPING_KINDS = ("damping", "damping_cap")
#: The damping ratio of the modes below Rayleigh's lower pair (12 Hz): from lightly damped (0.05) to the 0.43 that
#: Rayleigh's mass term gives the supported body's 3.2 Hz sway mode (the model as it starts); the geometric
#: middle, 0.15, is the prior centre. No source in this project measures the hand-arm's damping below 10 Hz.
DAMPING_FLOOR = (0.05, 0.43)
#: The most the damping ratio of the modes above Rayleigh's upper pair (250 Hz) may be: from lightly damped (0.02)
#: to the 0.08 Rayleigh gives at 250 Hz itself (no cap there); Rayleigh's stiffness term gives 0.11 at 350 Hz and
#: 0.14 at 450 Hz. The geometric middle, 0.04, is the prior centre. An assumption: no source in this project
#: measures the hand-arm's damping above 250 Hz (the first paper's Table 4 lists peaks there, so it is light
#: enough for them to show).
DAMPING_CAP = (0.02, 0.08)


def candidates(regions, moduli, muscle_kg: dict[str, float] | None = None, *,
               fingers: bool = False) -> list[Candidate]:
    """The library for a model of these regions and their current moduli (module docstring; each range relative
    to the current value): ``arm.regions, arm.E0`` of a reduced arm, or ``model.region_names,
    model.weights(params)[0]`` before one is built; ``muscle_kg``: segment -> muscle mass of the segments whose
    soft tissue may wobble (:func:`muscle_kg`); ``fingers``: offer the fingers (the arm can carry them)."""
    out = []
    E = dict(zip(regions, moduli))

    def add(name, region, material, source):
        r, e = RANGES[material]["E"], max(E[x] for x in region.split("+"))
        out.append(Candidate(name, region, r.low / e, r.high / e, source))

    if all(r in E for r in SUPPORT_REGIONS):
        add("support", "+".join(SUPPORT_REGIONS), "support", "the body's support below the pelvis, both directions "
            "(handarm.fem.support)")
        add("support_fore_aft", "pelvis_support_h", "support", "the support's fore-aft (shear) spring")
        add("support_vertical", "pelvis_support_v", "support", "the support's vertical (compression) spring")
    for region, (material, axis) in CONTACT_REGIONS.items():
        if region in E:
            add(f"contact_{axis}", region, material, f"hand-handle contact along {axis}_h (handarm.fem.contact)")
    for reg in JOINT_REGIONS:
        add(f"joint_band@{reg.removesuffix('_joint')}", reg, "joint", "joint band: cartilage to capsule")
    for reg in MUSCLE_REGIONS:
        add(f"muscle@{reg.removesuffix('_muscle')}", reg, "muscle_tissue", "Table 2 muscle/tissue range")
    add("trunk", "trunk", "trunk", "trunk block (a banded trunk's core): disc modulus to 2x muscle")
    for reg in TRUNK_BAND_REGIONS:
        if reg in E:
            add(f"trunk_band@{reg}", reg, "trunk", "a banded trunk's compliant band (handarm.geometry.anatomy)")
    for loc in LOCATIONS:
        out.append(Candidate(f"sensor_mass@{loc}", loc, *SENSOR_MASS_KG, "strapped tri-axial accelerometer "
                             "(first paper, section 2.2)", kind="mass"))
        out.append(Candidate(f"sensor_mount@{loc}", loc, *SENSOR_MOUNT_HZ, "the sensor on the soft tissue over "
                             "the bone (handarm.fem.mount)", kind="mount"))
        out.append(Candidate(f"tissue@{loc}", loc, *TISSUE_HZ, "the soft tissue under the strap wobbling on the "
                             "bone, the sensor on it (Gruber et al. 1998; Wakeling & Nigg 2001)", kind="tissue"))
    for seg, kg in (muscle_kg or {}).items():
        out.append(Candidate(f"wobble@{seg}", seg, *WOBBLE_HZ, f"{WOBBLE_SHARE:g} of the {seg}'s muscle wobbling "
                             "on the bone at mid-segment (Gruber et al. 1998)", kind="wobble", kg=WOBBLE_SHARE * kg))
    if fingers:
        out.append(Candidate("fingers", "", *FINGER_FACTOR, "the index and middle fingers between the handle and "
                             "the palm (the second paper's Table 3; handarm.fem.finger)", kind="fingers"))
    out.append(Candidate("low_frequency_damping", "", *DAMPING_FLOOR, "modal damping held below Rayleigh's lower "
                         "pair (Hall 2006; handarm.fem.system.FlooredRayleigh)", kind="damping"))
    out.append(Candidate("high_frequency_damping", "", *DAMPING_CAP, "modal damping capped above Rayleigh's upper "
                         "pair (handarm.fem.system.FlooredRayleigh)", kind="damping_cap"))
    return out


def muscle_kg(arm: ReducedArm) -> dict[str, float]:
    """The muscle mass (kg) of each of :data:`WOBBLE_SEGMENTS` whose station vectors ``arm`` holds: the mass of
    a rigid translation of the segment's muscle region, ``rho e_x^T M_r e_x``."""
    model = arm.data.model
    ex = np.zeros(model.basis.N)
    ex[model.components[0]] = 1.0
    out = {}
    for seg in WOBBLE_SEGMENTS:
        if seg in arm.station_Q:
            i = arm.regions.index(f"{seg}_muscle")
            out[seg] = float(arm.rho0[i] * ex @ (arm.data.region_M[i] @ ex))
    return out


def library(arm: ReducedArm) -> list[Candidate]:
    """The library of a reduced arm at its current moduli: its regions, the wobbling segments it holds stations
    of, the fingers where it was built for them."""
    return candidates(arm.regions, arm.E0, muscle_kg(arm), fingers=arm.edge_Q is not None)


def varied_regions(regions, moduli) -> tuple[str, ...]:
    """Every region a :func:`candidates` library scales: the ``regions`` a reduced arm for the loop needs."""
    return tuple(dict.fromkeys(r for c in candidates(regions, moduli) for r in c.regions))
