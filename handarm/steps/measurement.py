"""Pipeline steps of the measurement side: transmissibility and OMA-ARMA on a folder of measurement files.

They read only measurement files (any lab's, or the virtual laboratory's ``measurements/`` folder), never the
FE model and never a ground-truth file.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from handarm.analysis.measurement.batch import identify_files
from handarm.analysis.measurement.format import measurement_files, read
from handarm.analysis.measurement.modes import GROUP_COLUMNS, MODE_COLUMNS, aggregate_modes
from handarm.analysis.measurement.oma import OMASettings
from handarm.analysis.measurement.transmissibility import TransmissibilityCurve, h1, resonances, summarise_subjects
from handarm.core.io import write_csv, write_json
from handarm.geometry.sensors import RESPONSE_CHANNELS


def transmissibility_step(data: str | Path, out_dir: str | Path, *, fmin: float = 2.5, fmax: float = 500.0) -> dict:
    """H1 per file and channel; resonances per subject (from the subject's mean curve); Table 4-style summary."""
    from handarm.analysis.plots import transmissibility_figure

    out_dir = Path(out_dir)
    curves: dict[str, dict[str, list]] = {}
    for path in tqdm(measurement_files(data), desc="transmissibility", unit="file"):
        m = read(path)
        subj = str(m.meta.get("subject", path.stem))
        for ch in RESPONSE_CHANNELS:
            curves.setdefault(subj, {}).setdefault(ch, []).append(h1(m, ch, fmin=fmin, fmax=fmax))
    means, per_subject, rows = {}, {}, []
    for subj, chans in curves.items():
        per_subject[subj] = []
        for ch, cs in sorted(chans.items()):
            mean = TransmissibilityCurve(cs[0].f_hz, np.mean([c.T for c in cs], axis=0),
                                         np.mean([c.coherence for c in cs], axis=0), ch)
            means.setdefault(subj, {})[ch] = mean
            res = resonances(mean)
            per_subject[subj] += res
            rows += [r | {"subject": subj} for r in res]
    transmissibility_figure(means, out_dir / "transmissibility.png")
    write_csv(out_dir / "resonances_per_subject.csv", rows,
              ["subject", "channel", "frequency_hz", "damping_ratio", "magnitude"])
    write_csv(out_dir / "resonances_summary.csv", summarise_subjects(per_subject),
              ["channel", "range_low_hz", "range_high_hz", "mean_hz", "n_subjects"])
    return {"subjects": len(curves), "resonances": len(rows)}




def oma_step(data: str | Path, out_dir: str | Path, *, settings: OMASettings | None = None,
             channels: list[str] | None = None, methods: tuple[str, ...] | None = None, rep_tol: float = 0.02,
             subject_tol: float = 0.10) -> dict:
    """OMA of every measurement file in ``data`` on the chosen response channels, by one or both estimators.

    Per method (``out_dir`` itself for one method, ``out_dir/<method>/`` for several): ``per_file/<file>.csv``
    (each file's modes, never merged), ``modes_per_measurement.csv`` (all of them), ``modes.csv`` (a single
    file's modes, or the modes over repetitions and subjects), ``modes_per_subject.csv`` (several files),
    ``stability.png`` (of the last file) and ``summary.json``; with two methods ``comparison.csv`` pairs their
    modes of each file.
    """
    settings = settings or OMASettings()
    methods = tuple(methods or (settings.method,))
    out_dir = Path(out_dir)
    files = measurement_files(data)
    t0 = time.perf_counter()
    batch = identify_files(files, settings, methods, channels)
    names, quantities, rows = batch.channels, batch.quantities, batch.rows
    result = {"files": len(files), "channels": names, "quantities": quantities, "methods": {}}
    for method in methods:
        folder = out_dir if len(methods) == 1 else out_dir / method
        result["methods"][method] = _write_method(folder, method, batch, files, rep_tol, subject_tol)
    result["warnings"] = [w for m in result["methods"].values() for w in m["warnings"]]
    if len(methods) == 2:
        pairs = compare_methods(rows[methods[0]], rows[methods[1]], methods)
        write_csv(out_dir / "comparison.csv", pairs, COMPARISON_COLUMNS)
        result["warnings"] += [f"{r['file']}: a mode at {np.nanmax([r['frequency_a_hz'], r['frequency_b_hz']]):.4g} "
                               f"Hz found by {methods[0] if np.isnan(r['frequency_b_hz']) else methods[1]} only"
                               for r in pairs if np.isnan(r["frequency_a_hz"]) or np.isnan(r["frequency_b_hz"])]
    result["seconds"] = time.perf_counter() - t0
    return result


def oma_lines(s: dict) -> str:
    """What ``handarm oma`` prints: per method, the modes found, the band, channels, decimation and orders."""
    out = []
    for method, m in s["methods"].items():
        used = m["settings_last_file"]
        per_file = ", ".join(f"{k}: {v}" for k, v in list(m["modes_per_file"].items())[:6])
        order = "given" if used["order_rule"] == "user" else f"BIC order {used['p_bic']}"
        out.append(f"{method}: {m['modes']} modes{' over ' + str(m['files']) + ' files' if m['files'] > 1 else ''} "
                   f"({per_file}{', ...' if m['files'] > 6 else ''}) in {used['fmin']:.3g}-{used['fmax']:.3g} Hz, "
                   f"{len(m['channels'])} channels, decimation {used['decimate']}, orders 1..{used['p_max']} "
                   f"({order}), {m['seconds']:.1f} s")
    return "\n".join(out)


def _write_method(folder: Path, method: str, batch, files: list[Path], rep_tol: float, subject_tol: float) -> dict:
    """One estimator's tables (per file, per measurement, grouped, per subject), stability figure and summary."""
    from handarm.analysis.plots import stability_figure

    rows = batch.rows[method]
    overall, per_subject = aggregate_modes(rows, rep_tol=rep_tol, subject_tol=subject_tol)
    write_csv(folder / "modes.csv", overall, GROUP_COLUMNS if len(files) > 1 else MODE_COLUMNS + ["n_files"])
    if len(files) > 1:  # one file: modes.csv is its table (the per-file tables would repeat it)
        for path in files:
            write_csv(folder / "per_file" / f"{path.stem}.csv", [r for r in rows if r["file"] == path.name],
                      MODE_COLUMNS)
        write_csv(folder / "modes_per_measurement.csv", rows, ["file", "subject", *MODE_COLUMNS])
        write_csv(folder / "modes_per_subject.csv", per_subject, ["subject", *GROUP_COLUMNS])
    r, stem = batch.last[method]
    stability_figure(r, folder / "stability.png", title=f"({stem})")
    per_file = {p.name: sum(x["file"] == p.name for x in rows) for p in files}
    summary = {"method": method, "files": len(files), "modes": len(overall), "modes_per_file": per_file,
               "channels": batch.channels, "quantities": batch.quantities, "seconds": batch.seconds[method],
               "settings_last_file": r.settings, "rep_tol": rep_tol, "subject_tol": subject_tol,
               "warnings": batch.warnings.get(method, [])}
    write_json(folder / "summary.json", summary)
    return summary


COMPARISON_COLUMNS = ["file", "frequency_a_hz", "frequency_b_hz", "frequency_rel_diff", "damping_a",
                      "damping_b", "damping_rel_diff", "method_a", "method_b"]


def compare_methods(a: list[dict], b: list[dict], names: tuple[str, str], tol: float = 0.02) -> list[dict]:
    """Per file, each mode of method a with the nearest mode of method b within ``tol`` (else unpaired)."""
    out = []
    for file in sorted({r["file"] for r in a} | {r["file"] for r in b}):
        fa = [r for r in a if r["file"] == file]
        fb = [r for r in b if r["file"] == file]
        used = set()
        for ra in fa:
            d = [abs(rb["frequency_hz"] / ra["frequency_hz"] - 1) for rb in fb]
            j = int(np.argmin(d)) if d else -1
            ok = j >= 0 and d[j] <= tol and j not in used
            rb = fb[j] if ok else None
            used |= {j} if ok else set()
            out.append(_pair_row(file, ra, rb, names))
        out += [_pair_row(file, None, rb, names) for j, rb in enumerate(fb) if j not in used]
    return sorted(out, key=lambda r: (r["file"], np.nanmin([r["frequency_a_hz"], r["frequency_b_hz"]])))


def _pair_row(file: str, ra: dict | None, rb: dict | None, names) -> dict:
    nan = float("nan")
    fa, fb = (ra or {}).get("frequency_hz", nan), (rb or {}).get("frequency_hz", nan)
    za, zb = (ra or {}).get("damping_ratio", nan), (rb or {}).get("damping_ratio", nan)
    return {"file": file, "frequency_a_hz": fa, "frequency_b_hz": fb, "frequency_rel_diff": fb / fa - 1,
            "damping_a": za, "damping_b": zb, "damping_rel_diff": zb / za - 1, "method_a": names[0],
            "method_b": names[1]}
