"""Step ``handarm study STUDY.toml``: run a study on dask and write what it says.

Writes ``results/studies/<name>/``: ``samples.parquet`` (one row per sample: inputs, raw frequencies ``f_NN``,
tracked frequencies ``mode_NN_hz`` with their MAC, further outputs; not in git), ``tracked_modes.csv``,
``sobol.csv`` (Saltelli designs), ``summary.json``, ``report.md`` and the figures ``bands.png``, ``sobol.png``,
``scatter.png``. Library: :mod:`handarm.analysis.study`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from handarm.analysis.study.analyse import columns_of, outputs_of, sobol_table, tracked_modes
from handarm.analysis.study.run import run_study
from handarm.analysis.study.spec import Study, load_study
from handarm.core.io import write_csv, write_json, write_text

TRACKED_COLUMNS = ["mode", "reference_hz", "tracked", "lost", "mean_hz", "sd_hz", "p05_hz", "p50_hz", "p95_hz",
                   "min_hz", "max_hz", "mac_min", "mac_median"]


def study_step(study: str | Path | Study, out_root: str | Path = "results/studies", *, scheduler: str | None = None,
               workers: int | None = None, progress: bool = True) -> dict:
    """Run (or resume) a study and write its tables, figures and report; returns the summary."""
    from handarm.analysis.study import plots

    st = study if isinstance(study, Study) else load_study(study)
    out = Path(out_root) / st.name
    run = run_study(st, out, scheduler=scheduler, workers=workers, progress=progress)
    cols = columns_of(run.store.table())
    tracked = tracked_modes(cols, run.reference_hz)
    write_csv(out / "tracked_modes.csv", tracked, TRACKED_COLUMNS)
    sobol, skipped = ([], ["the design is not a Saltelli design"])
    if st.design.kind == "saltelli":
        sobol, skipped = sobol_table(st, cols, outputs_of(cols, len(tracked), [i.name for i in st.inputs]))
        write_csv(out / "sobol.csv", sobol, ["output", "input", "S1", "S1_conf", "ST", "ST_conf", "cv"])
        if sobol:
            plots.sobol_bars(sobol, out / "sobol.png")
    plots.bands(cols, tracked, out / "bands.png")
    inputs = [i.name for i in st.inputs] or [f"subject.{k}" for k in ("forearm_length", "upper_arm_length",
                                                                        "hand_length", "weight")]
    plots.scatter(cols, inputs, [f"{r['mode']}_hz" for r in tracked[:6]], out / "scatter.png")
    failed = [(int(s), e) for s, e in zip(cols["sample"], cols["error"]) if e]
    summary = {"name": st.name, "model": dict(st.model), "design": st.design.kind, "samples": int(cols["sample"].size),
               "computed_now": run.computed, "reused": run.reused, "failed": len(failed), "seconds": run.seconds,
               "sample_seconds_median": float(np.median(cols["seconds"])), "check": run.check,
               "sobol_skipped": skipped}
    write_json(out / "summary.json", summary)
    write_text(out / "report.md", _report(st, summary, tracked, sobol, skipped, failed) + _per_sample(cols, inputs))
    return summary


def _per_sample(cols: dict, inputs: list[str], most: int = 20) -> str:
    """A table of every sample (inputs, first three tracked modes, further outputs) when there are few."""
    n = cols["sample"].size
    if n > most:
        return ""
    extra = [c for c in cols if c.startswith("table4_")]
    heads = ["sample", *inputs[:4], "mode_01_hz", "mode_02_hz", "mode_03_hz", *extra]
    lines = ["## Every sample", "", "| " + " | ".join(h.replace("subject.", "").replace("table4_", "Table 4 ")
                                                   for h in heads) + " |", "|" + "---:|" * len(heads)]
    for k in range(n):
        lines.append("| " + " | ".join(f"{cols[h][k]:.4g}" for h in heads) + " |")
    if extra:
        lines += ["", "Table 4 columns: resonances at the sensors counted as the experiment counted them, matched to "
                  "Table 4's measured ranges per location and axis (of 54), with the chance level of random lists of "
                  "the same density (`handarm.analysis.scoring`). Nothing was fitted to Table 4."]
    return "\n".join(lines) + "\n"


def _report(st: Study, s: dict, tracked: list[dict], sobol: list[dict], skipped: list[str], failed) -> str:
    lines = [f"# Study `{st.name}`", "",
             f"Model: `{dict(st.model)}`; design `{st.design.kind}` (n = {st.design.n}, seed {st.design.seed}); "
             f"{s['samples']} samples ({s['computed_now']} computed in this run, {s['reused']} from the store, "
             f"{s['failed']} failed); {s['seconds']:.1f} s, median {s['sample_seconds_median'] * 1e3:.1f} ms "
             "per sample on a worker.", "", "Inputs:", ""]
    lines += [f"- `{i.name}`: {i.dist}" + (f" [{i.low:.4g}, {i.high:.4g}]" if i.low is not None else "")
              + (f", mean {i.mean:.4g}, sd {i.sd:.4g}" if i.dist == "normal" else "") for i in st.inputs]
    if st.design.kind == "subjects":
        lines.append(f"- the subjects {', '.join(st.design.subjects)} and {st.design.n} drawn from Table 1 (mean, "
                     "sd, truncated to the range: the paper does not publish its six individuals)")
    c = s["check"]
    if c:
        lines += ["", f"Reduced arm: Ritz basis of {c['basis_size']} vectors; samples {c['joined_basis']} joined it. "
                  f"Full FE check on {len(c['checked'])} samples that did not: largest frequency error "
                  f"{c['max_rel_error']:.2e} (tolerance {c['tolerance']:g}, "
                  f"{'passed' if c['passed'] else 'NOT passed'}); basis built and checked in {c['seconds']:.1f} s."]
    lines += ["", f"## Tracked modes (MAC >= {st.track_threshold} to the reference sample)", "",
              "| mode | reference (Hz) | p5 | median | p95 | min | max | lost | min MAC |",
              "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    lines += [f"| {r['mode']} | {r['reference_hz']:.2f} | {r['p05_hz']:.2f} | {r['p50_hz']:.2f} | {r['p95_hz']:.2f} | "
              f"{r['min_hz']:.2f} | {r['max_hz']:.2f} | {r['lost']} | {r['mac_min']:.2f} |" for r in tracked]
    lines += ["", "![bands](bands.png)", ""]
    if sobol:
        lines += ["## Sobol' indices (total index, 95 % bootstrap half-width)", "",
                  "| output | spread (sd/mean) | " + " | ".join(f"`{i.name}`" for i in st.inputs) + " |",
                  "|---|---:|" + "---:|" * len(st.inputs)]
        for out in dict.fromkeys(r["output"] for r in sobol):
            rs = {r["input"]: r for r in sobol if r["output"] == out}
            cells = [f"{rs[i.name]['ST']:.2f} +- {rs[i.name]['ST_conf']:.2f}" for i in st.inputs]
            lines.append(f"| {out} | {rs[st.inputs[0].name]['cv']:.1e} | " + " | ".join(cells) + " |")
        lines += ["", "First-order indices with the total ones: `sobol.csv`, `sobol.png`.", "", "![sobol](sobol.png)",
                  ""]
    if skipped:
        lines += ["Not analysed: " + "; ".join(skipped) + ".", ""]
    if failed:
        lines += ["Failed samples: " + "; ".join(f"{i}: {e}" for i, e in failed[:10]), ""]
    lines += ["![scatter](scatter.png)", "", ""]
    return "\n".join(lines)
