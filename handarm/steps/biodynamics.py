"""Pipeline steps ``handarm impedance`` and ``handarm power``: the driving-point impedance and apparent mass, the
absorbed power per segment and tissue, the weightings derived from it and the daily exposures with them, one
folder per model under ``results/biodynamics/<model>/`` (libraries: :mod:`handarm.fem.driving_point`,
:func:`handarm.fem.glove_arm.driving_point`, :mod:`handarm.analysis.biodynamics`).

Models: ``fe_<condition>_elbow<angle>`` (the FE arm of the mean subject, or of ``--subject``; the pipeline's mesh
when its posture matches, otherwise meshed in memory at the same size; driven along z_h and y_h in plane and along
x_h out of plane, :mod:`handarm.fem.plate`) and ``glove_bare`` / ``glove_air1`` (the
glove-hand-arm lumped model, z_h only). ``impedance`` writes the driving-point curves and the solved powers
(``driving_point.npz``, not committed); ``power`` reads them.
"""

from __future__ import annotations

import dataclasses
import json
import re
import time
from pathlib import Path

import numpy as np

from handarm.analysis.biodynamics import (
    ISO10068_BAND_HZ,
    daily_exposure,
    derived_weighting,
    interpolate,
    read_reference,
    reference_score,
    third_octave_centres,
    third_octave_spectrum,
    weighted_rms,
)
from handarm.analysis.resonances import find_resonances
from handarm.analysis.weighting import wh
from handarm.core.errors import DataFileError, ParameterError
from handarm.core.io import atomic_path, write_csv, write_json
from handarm.fem.conditions import CONDITIONS
from handarm.geometry.arm import MESH_SIZE
from handarm.geometry.layout import SEGMENTS, TISSUE_CLASSES, tissue_class

#: The pipeline's models (``make biodynamics``): both conditions in the standard's posture (elbow 90 deg) and the
#: paper's (180 deg), and the glove-hand-arm model bare and with the Air1 glove.
PIPELINE_MODELS = tuple(f"fe_{c}_elbow{a}" for a in (90, 180) for c in CONDITIONS) + ("glove_bare", "glove_air1")
GLOVES = {"glove_bare": "bare", "glove_air1": "air1"}
#: Segments absorbing less than this share of the input (over the band, log-frequency average) get no weighting.
MIN_SHARE = 1e-4
#: The default handle signal of the exposure table: 1 m/s^2 rms in every one-third-octave band of the band.
FLAT_BAND_RMS = 1.0


def parse_model(name: str) -> tuple[str, str | None, float | None]:
    """``("fe", condition, elbow angle)``, ``("biodynamic", "shoulder_motion", elbow angle)`` or ``("glove", glove,
    None)`` of a model name."""
    if name in GLOVES:
        return "glove", GLOVES[name], None
    m = re.fullmatch(r"fe_biodynamic_elbow(\d+(?:\.\d+)?)", name)
    if m:
        return "biodynamic", "shoulder_motion", float(m.group(1))
    m = re.fullmatch(r"fe_(\w+?)_elbow(\d+(?:\.\d+)?)", name)
    if not m or m.group(1) not in CONDITIONS:
        raise ParameterError("model", f"unknown model {name!r}; use fe_<{'|'.join(CONDITIONS)}>_elbow<angle> "
                                      f"or {' | '.join(GLOVES)}")
    return "fe", m.group(1), float(m.group(2))


def _grid(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The fine log grid over the band with the one-third-octave centres in it; and the centres."""
    exact, nominal = third_octave_centres(*ISO10068_BAND_HZ)
    f = np.unique(np.r_[np.geomspace(*ISO10068_BAND_HZ, n), exact])
    return f, exact, nominal


def _arm(mesh, elbow: float, subject: str, mesh_size: float):
    """The model of the pipeline's mesh when its layout (read first, without the mesh) has this posture and
    subject; otherwise a mesh of the subject in memory."""
    from handarm.fem.model import ArmModel
    from handarm.geometry.anthropometry import resolve_subject
    from handarm.geometry.layout import Layout

    meta = Path(mesh).with_suffix(".json") if mesh else None
    if meta is not None and meta.exists() and Path(mesh).exists():
        try:
            layout = Layout.from_dict(json.loads(meta.read_text()), source=str(meta))
        except json.JSONDecodeError:
            raise DataFileError(meta, "not valid JSON") from None
        if layout.elbow_angle_deg == elbow and layout.subject == resolve_subject(subject):
            return ArmModel.from_file(mesh), str(mesh)
    return ArmModel.of_subject(resolve_subject(subject), elbow_angle_deg=elbow, mesh_size=mesh_size), \
        f"{subject} subject, elbow {elbow:g} deg, {1000 * mesh_size:g} mm (in memory)"


def _solve(name: str, f: np.ndarray, *, mesh, params, subject, mesh_size) -> tuple[dict, dict, dict, dict, dict]:
    """Force per axis, power and strain energy per part (z_h drive), the part -> segment/tissue maps, and the force
    per axis of the population a biodynamic set averages (empty for every other model)."""
    kind, what, elbow = parse_model(name)
    if kind == "glove":
        from handarm.fem.glove_arm import driving_point

        if params is not None:
            raise ParameterError("params", f"{name} uses the second paper's Table 3; --params is for FE models")
        force, power = driving_point(f, glove=what)
        return {"z": force}, power, {}, {"source": "glove-hand-arm lumped model (second paper)", "parameters":
                                         "Table 3", "segment": {k: k for k in power}, "tissue": {},
                                         "order": list(power)}, {}
    from handarm.fem.driving_point import driving_point, driving_points
    from handarm.fem.materials import resolve_parameters
    from handarm.fem.plate import PlateArm

    population = {}
    if kind == "biodynamic":
        dps, population, model, source, p = _biodynamic(params, f, elbow, subject)
    else:
        model, source = _arm(mesh, elbow, subject, mesh_size)
        p = resolve_parameters(params)
        dps = driving_points(model, p, what, f)
        dps["x"] = driving_point(PlateArm(model), p, what, f, axis="x")  # the same slab out of plane
    regions = model.layout.by_name
    parts = {r: (regions[r].segment, tissue_class(regions[r])) if r in regions else (r, r) for r in dps["z"].power}
    parts |= {k: (k.split(":")[1], "interface") for k in parts if k.startswith("interface:")}
    meta = {"source": source, "parameters": p.name, "n_dofs": int(model.basis.N),
            "segment": {r: s for r, (s, _) in parts.items()}, "tissue": {r: t for r, (_, t) in parts.items()},
            "order": ["palm_tissue", "fingers", *SEGMENTS, *TISSUE_CLASSES, "interface"]}
    return {a: d.force for a, d in dps.items()}, dict(dps["z"].power), dict(dps["z"].strain_energy), meta, population


def _sliced(d, i: np.ndarray):
    """A driving point on the frequencies ``d.frequencies_hz[i]``."""
    return dataclasses.replace(d, frequencies_hz=d.frequencies_hz[i], force=d.force[i],
                               power={k: v[i] for k, v in d.power.items()},
                               strain_energy={k: v[i] for k, v in d.strain_energy.items()})


def _biodynamic(params, f, elbow: float, subject: str):
    """The ``biodynamic`` set's driving points (its file is ``params``): the arm on its support with the soft
    tissue's loss, through the hand-handle interface of each axis (:mod:`handarm.analysis.fidelity.impedance`);
    the subject's, and the force per axis of the population the set averages
    (:mod:`handarm.analysis.fidelity.population`; empty for a set of the subject alone). Both come from one solve
    on the union of the subject's frequencies and the members'."""
    from handarm.analysis.fidelity.biodynamic import load_biodynamic
    from handarm.analysis.fidelity.impedance import CUTOFF_FACTOR, soft_loss
    from handarm.analysis.fidelity.population import mean_of_members, member_frequencies
    from handarm.fem.driving_point import driving_point, driving_points
    from handarm.fem.hand_interface import with_interface
    from handarm.fem.model import ArmModel
    from handarm.fem.plate import PlateArm
    from handarm.geometry.anthropometry import resolve_subject

    if params is None:
        raise ParameterError("params", "the biodynamic model needs its set's file (results/fidelity/biodynamic.toml,"
                             " written by handarm impedance-fit)")
    p, bset, size = load_biodynamic(params)
    model = ArmModel.of_subject(resolve_subject(subject), elbow_angle_deg=elbow, mesh_size=size, support=True)
    plate = PlateArm(model)
    kw = {"cutoff_factor": CUTOFF_FACTOR}
    sd = bset.population_sd
    fm = member_frequencies(f, sd)
    f_all = np.unique(np.r_[f, fm])
    dps = driving_points(model, p, "shoulder_motion", f_all, eta=soft_loss(model, bset.eta_soft), **kw)
    dps["x"] = driving_point(plate, p, "shoulder_motion", f_all, axis="x", eta=soft_loss(plate, bset.eta_soft),
                             **kw)
    dps = {a: with_interface(d, bset.interface(a)) for a, d in dps.items()}
    source = f"{subject} subject, elbow {elbow:g} deg, {1000 * size:g} mm, on the support, through the interface"
    mine, theirs = np.searchsorted(f_all, f), np.searchsorted(f_all, fm)
    population = {} if sd == 0 else {a: 2j * np.pi * f * mean_of_members(f, d.impedance[theirs], sd)
                                     for a, d in dps.items()}
    if population:
        source += f", ISO's population mean (spread {sd:g})"
    return {a: _sliced(d, mine) for a, d in dps.items()}, population, model, source, p


def _curve_rows(f, forces, quantity) -> list[dict]:
    w = 2 * np.pi * f
    rows = []
    for axis, F in forces.items():
        v = F / (1j * w) if quantity == "impedance" else F / -(w**2)
        key = "modulus_ns_per_m" if quantity == "impedance" else "modulus_kg"
        rows += [{"frequency_hz": float(fi), "axis": axis, key: float(abs(x)), "phase_deg": float(np.degrees(
            np.angle(x)))} for fi, x in zip(f, v)]
    return rows


def impedance_step(out_root="results/biodynamics", *, model: str, mesh="results/mesh/arm.msh", params=None,
                   subject: str = "mean", mesh_size: float = MESH_SIZE, reference=None, reference_axis: str = "y",
                   n: int = 300) -> dict:
    """Driving-point impedance and apparent mass of one model; the solved powers for :func:`power_step`."""
    from handarm.analysis.plots import impedance_figure

    out = Path(out_root) / model
    f, _, _ = _grid(n)
    t0 = time.perf_counter()
    forces, power, energy, meta, population = _solve(model, f, mesh=mesh, params=params, subject=subject,
                                                     mesh_size=mesh_size)
    seconds = time.perf_counter() - t0
    if population:  # the curves are the population's (ISO's reference is one), the power the subject's
        _write_impedance(out / "impedance_subject.csv", f, forces)
    Z, third = write_curves(out, f, population or forces, power, energy, meta, npz_forces=forces)
    summary = {"model": model, **{k: meta[k] for k in ("source", "parameters") if k in meta},
               "curves": "the population mean (ISO 10068's reference is one); impedance_subject.csv and the "
                         "power: the subject" if population else "the subject",
               "band_hz": list(ISO10068_BAND_HZ), "seconds": round(seconds, 2), "third_octave": third,
               # where |Z| peaks per axis (the rule that picks a model curve's resonances): what studies report
               "modulus_peaks_hz": {a: [round(r.frequency_hz, 1) for r in find_resonances(f, np.abs(z))]
                                    for a, z in Z.items()}}
    ref = None
    if reference:
        if reference_axis not in Z:
            raise ParameterError("reference_axis", f"model {model} has no {reference_axis}_h drive; has "
                                                   f"{', '.join(Z)}")
        ref = read_reference(reference)
        summary["reference"] = {"file": Path(reference).name, "axis": reference_axis,
                                **reference_score(f, Z[reference_axis], ref)}
    impedance_figure(f, Z, out / "impedance.png", title=f"driving-point impedance: {model}", reference=ref,
                     reference_axis=reference_axis)
    write_json(out / "impedance.json", summary)
    return summary


def _write_impedance(path: Path, f: np.ndarray, forces: dict) -> None:
    write_csv(path, _curve_rows(f, forces, "impedance"), ["frequency_hz", "axis", "modulus_ns_per_m", "phase_deg"])


def write_curves(out: Path, f: np.ndarray, forces: dict, power: dict, energy: dict, meta: dict, *,
                 npz_forces: dict | None = None):
    """The impedance and apparent-mass curves, their one-third-octave values and the solved powers
    (``driving_point.npz``, for :func:`power_step`, with ``npz_forces`` when the powers' forces are not the curves'
    own); returns the impedance per axis and the band rows."""
    _write_impedance(out / "impedance.csv", f, forces)
    write_csv(out / "apparent_mass.csv", _curve_rows(f, forces, "apparent_mass"),
              ["frequency_hz", "axis", "modulus_kg", "phase_deg"])
    w = 2 * np.pi * f
    exact, nominal = third_octave_centres(*ISO10068_BAND_HZ)
    Z = {a: F / (1j * w) for a, F in forces.items()}
    third = [{"nominal_hz": float(fn), "axis": a, "modulus_ns_per_m": float(abs(z)),
              "phase_deg": float(np.degrees(np.angle(z))), "apparent_mass_kg": float(abs(z) / (2 * np.pi * fe))}
             for a in Z for fn, fe, z in zip(nominal, exact, interpolate(f, Z[a], exact))]
    write_csv(out / "impedance_third_octave.csv", third)
    with atomic_path(out / "driving_point.npz") as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, frequency_hz=f, **{f"force_{a}": v for a, v in (npz_forces or forces).items()},
                            **{f"power:{k}": v for k, v in power.items()},
                            **{f"energy:{k}": v for k, v in energy.items()}, meta=json.dumps(meta))
    return Z, third


def segment_weightings(seg_p: dict, seg_e: dict, share: dict) -> dict[str, np.ndarray]:
    """Each segment's weightings derived from its absorbed power and its strain energy; a segment that absorbs
    (next to) nothing (a clamped trunk, the bare hand's rigid contact) gets none."""
    weights = {f"{s}_power": derived_weighting(v) for s, v in seg_p.items() if share[s] > MIN_SHARE}
    return weights | {f"{s}_strain_energy": derived_weighting(v) for s, v in seg_e.items()
                      if share.get(s, 1) > MIN_SHARE and np.max(v) > 0}


def exposures(f: np.ndarray, weights: dict, signal, channel: str, hours: float) -> tuple[list[dict], str]:
    """The handle signal's weighted rms and A(8) under Wh and each derived weighting."""
    exact, _ = third_octave_centres(*ISO10068_BAND_HZ)
    bands, label = _handle_bands(signal, channel, exact)
    exposure = [{"weighting": "wh", "a_w_ms2": weighted_rms(bands, wh(exact))}]
    exposure += [{"weighting": k, "a_w_ms2": weighted_rms(bands, np.interp(np.log(exact), np.log(f), v))}
                 for k, v in weights.items()]
    for r in exposure:
        r["a8_ms2"] = daily_exposure(r["a_w_ms2"], hours)
    return exposure, label


def _load(out: Path) -> tuple[np.ndarray, dict, dict, dict, dict]:
    path = out / "driving_point.npz"
    if not path.exists():
        raise DataFileError(path, f"not found: run `handarm impedance --model {out.name}` first")
    with np.load(path) as z:
        meta = json.loads(str(z["meta"]))
        power = {k.split(":", 1)[1]: z[k] for k in z.files if k.startswith("power:")}
        energy = {k.split(":", 1)[1]: z[k] for k in z.files if k.startswith("energy:")}
        return z["frequency_hz"], {"z": z["force_z"]}, power, energy, meta


def _group(parts: dict[str, np.ndarray], groups: dict[str, str], order: list[str]) -> dict[str, np.ndarray]:
    """Sum parts (regions, connections) into groups, in ``order`` (distal first); unmapped parts (discrete
    dashpots) keep their own name and come last."""
    out: dict[str, np.ndarray] = {}
    for k, v in parts.items():
        g = groups.get(k, k)
        out[g] = out.get(g, 0) + v
    rank = {g: i for i, g in enumerate(order)}
    return dict(sorted(out.items(), key=lambda kv: rank.get(kv[0], len(rank))))


def _handle_bands(signal, channel: str, exact) -> tuple[np.ndarray, str]:
    if signal is None:
        return np.full(exact.size, FLAT_BAND_RMS), f"flat: {FLAT_BAND_RMS:g} m/s^2 rms in every one-third-octave band"
    from handarm.analysis.measurement.format import read

    m = read(signal)
    m.require([channel])
    return third_octave_spectrum(m.channels[channel], m.fs_hz, exact), f"{Path(signal).name}, channel {channel}"


def power_step(out_root="results/biodynamics", *, model: str, signal=None, channel: str = "handle.z",
               hours: float = 4.0) -> dict:
    """Absorbed power per segment (and tissue), derived weightings and daily exposures of one model (z_h drive)."""
    from handarm.analysis.plots import absorbed_power_figure, weightings_figure

    parse_model(model)
    out = Path(out_root) / model
    f, forces, power, energy, meta = _load(out)
    w = 2 * np.pi * f
    input_w = (forces["z"] / (1j * w)).real / w**2
    seg_p, seg_e = (_group(x, meta["segment"], meta.get("order", [])) for x in (power, energy))
    write_csv(out / "absorbed_power.csv", [{"frequency_hz": float(fi), "input_w": float(input_w[i]),
                                            **{f"{s}_w": float(v[i]) for s, v in seg_p.items()}}
                                           for i, fi in enumerate(f)])
    if meta["tissue"]:
        tis = _group(power, meta["tissue"], meta.get("order", []))
        write_csv(out / "absorbed_power_tissue.csv", [{"frequency_hz": float(fi), "input_w": float(input_w[i]),
                                                       **{f"{t}_w": float(v[i]) for t, v in tis.items()}}
                                                      for i, fi in enumerate(f)])
    share = {s: float(np.trapezoid(v, np.log(f)) / np.trapezoid(input_w, np.log(f))) for s, v in seg_p.items()}
    weights = segment_weightings(seg_p, seg_e, share)
    wh_abs = np.abs(wh(f))
    write_csv(out / "weightings.csv", [{"frequency_hz": float(fi), "wh": float(wh_abs[i]),
                                        **{k: float(v[i]) for k, v in weights.items()}} for i, fi in enumerate(f)])
    maxima = {"wh": float(f[np.argmax(wh_abs)]), **{k: float(f[np.argmax(v)]) for k, v in weights.items()}}
    exposure, label = exposures(f, weights, signal, channel, hours)
    write_csv(out / "exposure.csv", exposure, ["weighting", "a_w_ms2", "a8_ms2"])
    absorbed_power_figure(f, seg_p, input_w, out / "absorbed_power.png", title=f"absorbed power: {model} (z_h)")
    weightings_figure(f, {k: v for k, v in weights.items() if k.endswith("_power")}, wh_abs,
                      out / "weightings.png", title=f"weightings derived from absorbed power: {model}")
    identity = float(np.max(np.abs(sum(power.values()) - input_w) / np.abs(input_w)))
    summary = {"model": model, "weighting_maximum_hz": maxima, "power_share": share, "identity_rel_error": identity,
               "signal": label, "hours": hours, "exposure": exposure}
    write_json(out / "power.json", summary)
    return summary
