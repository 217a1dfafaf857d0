"""The measured-data format: one measurement = synchronous acceleration signals plus metadata.

This module imports nothing from the FE code: it reads whatever a laboratory produces.

Format
------
Channels are named ``<location>.<axis>``: ``handle.z`` (the handle acceleration, the input) and the responses
``wrist.y``, ``wrist.z``, ``elbow.y``, ``elbow.z``, ``shoulder.y``, ``shoulder.z`` (ISO 5349-1 hand axes, as in
the paper's section 2.2); more channels are allowed. Units: ``m/s^2`` (default) or ``g`` (converted on read).
Metadata: ``fs_hz`` (sampling frequency), ``units``, ``subject``, ``posture``, ``grip_force_n``,
``push_force_n``, ``repetition``, and optionally ``anthropometry`` (the subject's Table 1 row: a mapping of dimension
name to value in m and kg), which model-based analyses build the subject's model from.

- **CSV**: ``# key: value`` header lines for the metadata, then a header row ``time_s,<channel>,...`` and one row
  per sample. The time column must be uniform; ``fs_hz`` is checked against it.
- **NPZ**: one array per channel (named as the channel), ``fs_hz`` and ``meta`` (a JSON string).
- **UFF type 58** (via ``pyuff``), as measurement systems export: one time-response dataset per channel, the
  channel name in ``id1``, units in ``ordinate_axis_units_lab``, metadata as ``key=value`` pairs on ``id2``/``id3``
  (UFF ID lines hold 80 characters: ``anthropometry`` does not travel in UFF).

CSV and NPZ carry mappings and lists as JSON.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from handarm.core.errors import DataFileError
from handarm.core.io import atomic_path
from handarm.geometry.sensors import REQUIRED_CHANNELS

SUFFIXES = (".npz", ".csv", ".uff", ".unv")
# unit -> (quantity, SI unit, factor to SI)
UNITS = {"m/s^2": ("acceleration", "m/s^2", 1.0), "m/s2": ("acceleration", "m/s^2", 1.0),
         "g": ("acceleration", "m/s^2", 9.80665), "m/s": ("velocity", "m/s", 1.0),
         "mm/s": ("velocity", "m/s", 1e-3), "m": ("displacement", "m", 1.0), "mm": ("displacement", "m", 1e-3),
         "um": ("displacement", "m", 1e-6), "arbitrary": ("arbitrary", "arbitrary", 1.0)}
SI_QUANTITY = {si: q for q, si, _ in UNITS.values()}
META_KEYS = ("subject", "posture", "grip_force_n", "push_force_n", "repetition")


@dataclass(frozen=True)
class Measurement:
    """Synchronous signals sampled at ``fs_hz``, in SI units: ``units`` maps a channel to its SI unit (a key of
    ``UNITS``' SI column; a channel not named is an acceleration in m/s^2)."""

    fs_hz: float
    channels: dict[str, np.ndarray]
    meta: dict = field(default_factory=dict)
    source: str = "<memory>"
    units: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        src = self.source
        if self.fs_hz is None or not np.isfinite(self.fs_hz) or self.fs_hz <= 0:
            raise DataFileError(src, f"sampling frequency must be positive, got {self.fs_hz!r}")
        if isinstance(self.fs_hz, bool) or not isinstance(self.fs_hz, (int, float, np.number)):
            raise DataFileError(src, f"sampling frequency must be a number, got {self.fs_hz!r}")
        n = None
        channels = {}
        for name, x in self.channels.items():
            try:
                x = np.asarray(x, dtype=float)
            except (TypeError, ValueError):
                raise DataFileError(src, f"channel {name!r} is not numeric") from None
            channels[name] = x
            if x.ndim != 1:
                raise DataFileError(src, f"channel {name!r} must be one-dimensional")
            if not np.all(np.isfinite(x)):
                raise DataFileError(src, f"channel {name!r} contains NaN or inf")
            if n is not None and x.size != n:
                raise DataFileError(src, f"channel {name!r} has {x.size} samples, others {n}")
            n = x.size
        object.__setattr__(self, "channels", channels)
        for name, unit in self.units.items():
            if name not in channels:
                raise DataFileError(src, f"units given for {name!r}, which is not a channel")
            if unit not in SI_QUANTITY:
                raise DataFileError(src, f"channel {name!r}: unit {unit!r} is not one of {', '.join(SI_QUANTITY)}")

    def unit(self, name: str) -> str:
        """SI unit of a channel (``m/s^2`` unless the file said otherwise)."""
        return self.units.get(name, "m/s^2")

    def quantity(self, name: str) -> str:
        """``acceleration``, ``velocity``, ``displacement`` or ``arbitrary``."""
        return SI_QUANTITY[self.unit(name)]

    @property
    def n_samples(self) -> int:
        return next(iter(self.channels.values())).size if self.channels else 0

    @property
    def duration_s(self) -> float:
        return self.n_samples / self.fs_hz

    def require(self, names=REQUIRED_CHANNELS, min_duration_s: float = 0.0) -> None:
        """Raise if a channel is missing or the record is shorter than ``min_duration_s``."""
        for name in names:
            if name not in self.channels:
                raise DataFileError(self.source, f"missing channel {name!r}")
        if self.duration_s < min_duration_s:
            raise DataFileError(self.source, f"record of {self.duration_s:.2f} s is too short for the analysis "
                                             f"(needs {min_duration_s:.2f} s)")

    def data(self, names) -> np.ndarray:
        """(n_samples, len(names)) array of the named channels."""
        self.require(names)
        return np.stack([np.asarray(self.channels[n], float) for n in names], axis=1)


def _unit_scale(units, src: str) -> tuple[str, float]:
    """SI unit and factor of one unit name."""
    if not isinstance(units, str) or units not in UNITS:
        raise DataFileError(src, f"unknown unit {units!r}; known: {', '.join(UNITS)}")
    return UNITS[units][1], UNITS[units][2]


def _convert(chans: dict[str, np.ndarray], units, src: str) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Channels in SI and their SI units, from ``units`` (one unit name, or a mapping channel -> unit name)."""
    if isinstance(units, dict):
        for name in units:
            if name not in chans:
                raise DataFileError(src, f"'units' names {name!r}, which is not a channel")
        per = {n: units.get(n, "m/s^2") for n in chans}
    else:
        per = dict.fromkeys(chans, units)
    out, si = {}, {}
    for n, x in chans.items():
        si[n], scale = _unit_scale(per[n], f"{src}:{n}" if isinstance(units, dict) else src)
        out[n] = x * scale
    return out, {n: u for n, u in si.items() if u != "m/s^2"}


def _check_names(names: list[str], src: str) -> None:
    seen = set()
    for n in names:
        if n in seen:
            raise DataFileError(src, f"duplicated channel {n!r}")
        seen.add(n)


def write(m: Measurement, path: str | Path) -> Path:
    """Write a measurement as CSV, NPZ or UFF (by extension), atomically."""
    path = Path(path)
    suffix = path.suffix.lower()
    units = {n: m.unit(n) for n in m.channels}
    meta = {"fs_hz": m.fs_hz, "units": units if len(set(units.values())) > 1 else next(iter(units.values()), "m/s^2"),
            **m.meta}
    names = list(m.channels)
    with atomic_path(path) as tmp:
        if suffix == ".csv":
            t = np.arange(m.n_samples) / m.fs_hz
            with open(tmp, "w") as fh:
                for k, v in meta.items():
                    fh.write(f"# {k}: {json.dumps(v) if isinstance(v, (dict, list)) else v}\n")
                fh.write(",".join(["time_s", *names]) + "\n")
                # the time column with every digit of a float (%.17g round-trips it exactly): at %.9g an hour at
                # 51.2 kHz would round t by half a sample; the channels keep 9 significant digits
                np.savetxt(fh, np.column_stack([t, *[m.channels[n] for n in names]]), delimiter=",",
                           fmt=["%.17g"] + ["%.9g"] * len(names))
        elif suffix == ".npz":
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, fs_hz=m.fs_hz, meta=json.dumps(meta), **m.channels)
        elif suffix in (".uff", ".unv"):
            import pyuff

            sets = []
            # UFF ID lines hold 80 characters: metadata as key=value pairs on id2 and id3.
            id2 = ";".join(f"{k}={m.meta[k]}" for k in ("subject", "posture") if k in m.meta)[:80]
            id3 = ";".join(f"{k}={m.meta[k]}" for k in ("grip_force_n", "push_force_n", "repetition")
                           if k in m.meta)[:80]
            for n in names:
                sets.append(pyuff.prepare_58(
                    func_type=1, id1=n, id2=id2 or "NONE", id3=id3 or "NONE", rsp_node=1, rsp_dir=1, ref_node=1,
                    ref_dir=1, data=np.asarray(m.channels[n], float), x=np.arange(m.n_samples) / m.fs_hz,
                    ord_data_type=4, abscissa_spacing=1, abscissa_min=0.0, abscissa_inc=1.0 / m.fs_hz,
                    abscissa_spec_data_type=17, abscissa_len_unit_exp=0, abscissa_force_unit_exp=0,
                    abscissa_temp_unit_exp=0, abscissa_axis_units_lab="s", ordinate_spec_data_type=12,
                    ordinate_len_unit_exp=1, ordinate_force_unit_exp=0, ordinate_temp_unit_exp=0,
                    ordinate_axis_units_lab=m.unit(n), orddenom_spec_data_type=0, orddenom_len_unit_exp=0,
                    orddenom_force_unit_exp=0, orddenom_temp_unit_exp=0, orddenom_axis_units_lab="NONE",
                    z_axis_spec_data_type=0, z_axis_len_unit_exp=0, z_axis_force_unit_exp=0, z_axis_temp_unit_exp=0,
                    z_axis_value=0.0, z_axis_axis_units_lab="NONE"))
            tmp.unlink()
            pyuff.UFF(str(tmp)).write_sets(sets, mode="overwrite")
        else:
            raise DataFileError(path, "unknown measurement format (use .csv, .npz or .uff)")
    return path


def read(path: str | Path) -> Measurement:
    """Read a measurement (CSV, NPZ or UFF 58), validating it; errors name the file and channel."""
    path = Path(path)
    if not path.is_file():
        raise DataFileError(path, "measurement file not found")
    suffix = path.suffix.lower()
    readers = {".csv": _read_csv, ".npz": _read_npz, ".uff": _read_uff, ".unv": _read_uff}
    if suffix not in readers:
        raise DataFileError(path, "unknown measurement format (use .csv, .npz or .uff)")
    return readers[suffix](path)


def _read_npz(path: Path) -> Measurement:
    src = str(path)
    try:
        z = np.load(path, allow_pickle=False)
        files = list(z.files)
    except Exception as exc:  # numpy raises many types for a file that is not an NPZ archive
        raise DataFileError(path, f"not a valid NPZ file ({exc})") from None
    if "fs_hz" not in files:
        raise DataFileError(path, "no sampling frequency 'fs_hz'")
    meta = _npz_meta(z, path)
    units = meta.pop("units", "m/s^2")
    meta.pop("fs_hz", None)
    _numeric_meta(meta, path)
    try:
        fs = z["fs_hz"]
        chans = {k: z[k] for k in files if k not in ("fs_hz", "meta")}
    except ValueError as exc:  # object arrays need pickle, which is refused
        raise DataFileError(path, f"holds an array that is not plain data ({exc})") from None
    if fs.shape != () or fs.dtype.kind not in "iuf":
        raise DataFileError(path, f"'fs_hz' must be one number, got {fs!r}")
    chans, si = _convert({k: _numeric_array(v, path, k) for k, v in chans.items()}, units, src)
    return Measurement(float(fs), chans, meta, src, si)


def _numeric_array(v: np.ndarray, path, name: str) -> np.ndarray:
    if v.dtype.kind not in "iuf":
        raise DataFileError(path, f"channel {name!r} is not numeric")
    return v.astype(float)


def _read_uff(path: Path) -> Measurement:
    import pyuff

    src = str(path)
    try:
        sets = pyuff.UFF(src).read_sets()
    except Exception as exc:  # pyuff raises many types for a malformed file
        raise DataFileError(path, f"not a readable UFF file ({exc})") from None
    sets = sets if isinstance(sets, list) else [sets]
    sets = [s for s in sets if isinstance(s, dict) and s.get("type") == 58]
    if not sets:
        raise DataFileError(path, "no type-58 datasets")
    try:
        names = [str(s["id1"]).strip() for s in sets]
        inc = {float(s["abscissa_inc"]) for s in sets}
        data = [np.asarray(s["data"], float) for s in sets]
    except (KeyError, TypeError, ValueError) as exc:
        raise DataFileError(path, f"malformed type-58 dataset ({exc})") from None
    _check_names(names, src)
    if len(inc) != 1 or not next(iter(inc)) > 0:
        raise DataFileError(path, "channels do not share one positive sampling interval")
    meta: dict = {}
    for line in (sets[0].get("id2", ""), sets[0].get("id3", "")):
        for item in str(line).strip().split(";"):
            if "=" in item:
                k, v = item.split("=", 1)
                meta[k.strip()] = v.strip()
    _numeric_meta(meta, path)
    units = {n: str(s.get("ordinate_axis_units_lab", "m/s^2")).strip() or "m/s^2" for n, s in zip(names, sets)}
    chans, si = _convert(dict(zip(names, data)), units, src)
    return Measurement(1.0 / next(iter(inc)), chans, meta, src, si)


def _npz_meta(z, path: Path) -> dict:
    """The NPZ ``meta`` entry: a JSON object (a corrupt one names the file)."""
    if "meta" not in z.files:
        return {}
    try:
        meta = json.loads(str(z["meta"]))
    except (json.JSONDecodeError, ValueError) as exc:
        raise DataFileError(path, f"metadata 'meta' is not valid JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise DataFileError(path, "metadata 'meta' must be a JSON object")
    return meta


def measurement_files(data: str | Path) -> list[Path]:
    """The measurement files of a folder (or of its ``measurements/`` subfolder), or ``[data]`` for a file."""
    data = Path(data)
    folder = data / "measurements" if (data / "measurements").is_dir() else data
    if not folder.exists():
        raise DataFileError(data, "no such file or folder")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in SUFFIXES) if folder.is_dir() else [data]
    if not files:
        raise DataFileError(data, "no measurement files (.npz, .csv, .uff)")
    return files


def _meta_value(v: str, path, key: str):
    if v[:1] in "{[":
        try:
            return json.loads(v)
        except json.JSONDecodeError:
            raise DataFileError(path, f"metadata {key!r} is not valid JSON") from None
    return v


def _number(v, path, key: str, kind=float):
    """A numeric metadata value (``kind`` float or int); anything else is an error naming the file and the key."""
    try:
        x = float(v)
        if kind is int:
            if not np.isfinite(x) or x != int(x):
                raise ValueError
            return int(x)
        return x
    except (TypeError, ValueError, OverflowError):
        raise DataFileError(path, f"metadata {key!r} must be {'an integer' if kind is int else 'a number'}, "
                                  f"got {v!r}") from None


def _read_csv(path: Path) -> Measurement:
    src = str(path)
    try:
        lines = path.read_text().splitlines()
    except UnicodeDecodeError:
        raise DataFileError(path, "not a UTF-8 text file") from None
    meta: dict = {}
    header, body = None, []
    for i, line in enumerate(lines):
        if line.startswith("#"):
            if ":" in line:
                k, v = line[1:].split(":", 1)
                meta[k.strip()] = _meta_value(v.strip(), path, k.strip())
            continue
        header, body = [h.strip() for h in line.strip().split(",")], [b for b in lines[i + 1:] if b.strip()]
        break
    if header is None:
        raise DataFileError(path, "no header row")
    if not body:
        raise DataFileError(path, "no data rows")
    try:
        data = np.loadtxt(body, delimiter=",", ndmin=2, comments=None)
    except ValueError as exc:
        raise DataFileError(path, f"non-numeric data or ragged rows ({exc})") from None
    _check_names(header, src)
    if data.shape[1] != len(header):
        raise DataFileError(path, f"{data.shape[1]} columns of data for {len(header)} names")
    cols = dict(zip(header, data.T))
    fs = meta.pop("fs_hz", None)
    fs = _number(fs, path, "fs_hz") if fs not in (None, "") else None
    if "time_s" in cols:
        fs_t = time_column_rate(cols.pop("time_s"), path)
        if fs is not None and not abs(fs_t / fs - 1) <= 1e-4:
            raise DataFileError(path, f"fs_hz {fs} disagrees with the time column ({fs_t:.6g} Hz)")
        fs = fs or fs_t
    if fs is None:
        raise DataFileError(path, "no sampling frequency (give '# fs_hz: ...' or a time_s column)")
    units = meta.pop("units", "m/s^2")
    _numeric_meta(meta, path)
    chans, si = _convert(cols, units, src)
    return Measurement(fs, chans, meta, src, si)


#: How far a sample's time may lie from a uniform clock, as a fraction of the sample interval: far above the
#: rounding of a printed time column (9 significant digits at 30 s and 6400 Hz: 3e-4 of a sample), far below a
#: dropped or repeated sample (1).
TIME_TOLERANCE = 0.02


def time_column_rate(t: np.ndarray, path) -> float:
    """The sampling rate of a ``time_s`` column, judged uniform when every time lies within
    :data:`TIME_TOLERANCE` of a sample interval of the straight line through its first and last values."""
    if t.size < 2:
        raise DataFileError(path, "too few samples")
    dt = (t[-1] - t[0]) / (t.size - 1)
    if not np.all(np.isfinite(t)) or not dt > 0 or np.any(np.diff(t) <= 0) or \
            np.max(np.abs(t - (t[0] + dt * np.arange(t.size)))) > TIME_TOLERANCE * dt:
        raise DataFileError(path, "time column 'time_s' is not uniform (a dropped, repeated or shifted sample)")
    return 1.0 / dt


def _numeric_meta(meta: dict, path) -> None:
    """The numeric metadata keys, converted in place."""
    for k, kind in (("grip_force_n", float), ("push_force_n", float), ("repetition", int)):
        if k in meta:
            meta[k] = _number(meta[k], path, k, kind)
