"""Pipeline steps of the measurement side: transmissibility and OMA-ARMA on a folder of measurement files.

They read only measurement files (any lab's, or the virtual laboratory's ``measurements/`` folder), never the
FE model and never a ground-truth file.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from handarm.analysis.measurement.format import measurement_files, read
from handarm.analysis.measurement.modes import MODE_COLUMNS, aggregate_modes
from handarm.analysis.measurement.oma import OMASettings, oma_arma
from handarm.analysis.measurement.transmissibility import TransmissibilityCurve, h1, resonances, summarise_subjects
from handarm.geometry.sensors import RESPONSE_CHANNELS
from handarm.io import write_csv, write_json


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


def oma_step(data: str | Path, out_dir: str | Path, *, settings: OMASettings | None = None) -> dict:
    """OMA-ARMA per measurement on the six response channels; modes per file, per subject and overall."""
    from handarm.analysis.plots import stability_figure

    settings = settings or OMASettings()
    out_dir = Path(out_dir)
    files = measurement_files(data)
    all_rows, t0, last = [], time.perf_counter(), None
    for path in tqdm(files, desc="OMA-ARMA", unit="file"):
        m = read(path)
        r = oma_arma(m.data(list(RESPONSE_CHANNELS)), m.fs_hz, settings)
        subj = str(m.meta.get("subject", path.stem))
        all_rows += [{k: v for k, v in md.items() if k != "shape"} | {"file": path.name, "subject": subj}
                     for md in r.modes]
        last = (r, path.stem)
    write_csv(out_dir / "modes_per_measurement.csv", all_rows, ["file", "subject", *MODE_COLUMNS])
    overall = aggregate_modes(out_dir)
    stability_figure(last[0], out_dir / "stability.png", title=f"({last[1]})")
    result = {"files": len(files), "modes": len(overall), "seconds": time.perf_counter() - t0,
              "settings": last[0].settings, "best_order_last_file": last[0].best_order}
    write_json(out_dir / "summary.json", result)
    return result
