"""What a finished study says: the band of every tracked mode over the samples, and Sobol' indices.

Sobol' first-order (S1) and total (ST) indices come from SALib's ``analyze.sobol`` on a Saltelli design (Saltelli
2002; Saltelli et al. 2010 estimators), with bootstrap confidence intervals (95 %, ``num_resamples`` resamples,
seeded). An output is analysed only when every sample has it: a tracked mode lost in some samples has no value
there, and imputing one would invent variance, so it is listed with its lost count instead.
"""

from __future__ import annotations

import numpy as np

from handarm.analysis.study.spec import Study


def columns_of(table) -> dict[str, np.ndarray]:
    """A pyarrow table as ``column -> float array`` (strings kept as object arrays)."""
    out = {}
    for name in table.column_names:
        col = table.column(name).to_pylist()
        try:
            out[name] = np.array([np.nan if v is None else v for v in col], float)
        except (TypeError, ValueError):
            out[name] = np.array(col, object)
    return out


def tracked_modes(cols: dict[str, np.ndarray], reference_hz: np.ndarray) -> list[dict]:
    """One row per tracked mode: reference frequency, spread over the samples, how often it was lost."""
    rows = []
    for k, f_ref in enumerate(reference_hz):
        key = f"mode_{k + 1:02d}"
        f, mac = cols[f"{key}_hz"], cols[f"{key}_mac"]
        ok = np.isfinite(f)
        q = np.percentile(f[ok], [5, 50, 95]) if ok.any() else [np.nan] * 3
        rows.append({"mode": key, "reference_hz": float(f_ref), "tracked": int(ok.sum()), "lost": int((~ok).sum()),
                     "mean_hz": float(np.mean(f[ok])) if ok.any() else np.nan,
                     "sd_hz": float(np.std(f[ok], ddof=1)) if ok.sum() > 1 else np.nan,
                     "p05_hz": float(q[0]), "p50_hz": float(q[1]), "p95_hz": float(q[2]),
                     "min_hz": float(np.min(f[ok])) if ok.any() else np.nan,
                     "max_hz": float(np.max(f[ok])) if ok.any() else np.nan,
                     "mac_min": float(np.nanmin(mac)), "mac_median": float(np.nanmedian(mac))})
    return rows


def sobol_indices(names: list[str], Y: np.ndarray, *, num_resamples: int = 500, seed: int = 0) -> dict:
    """S1, ST and their 95 % half-widths of one output ``Y`` of a Saltelli design over ``names`` (unit cube)."""
    from SALib.analyze import sobol

    problem = {"num_vars": len(names), "names": list(names), "bounds": [[0.0, 1.0]] * len(names)}
    r = sobol.analyze(problem, np.asarray(Y, float), calc_second_order=False, num_resamples=num_resamples,
                      conf_level=0.95, seed=seed)
    return {k: np.asarray(r[k], float) for k in ("S1", "S1_conf", "ST", "ST_conf")}


def outputs_of(cols: dict[str, np.ndarray], n_modes: int, inputs: list[str]) -> list[str]:
    """The analysed outputs: tracked modes, then any further scalar output (e.g. TR_M, TR_H, damping ratios)."""
    skip = {"sample", "error", "seconds", "dofs", *inputs}
    extra = [c for c in cols if c not in skip and not c.startswith(("f_", "mode_", "subject."))
             and cols[c].dtype != object]
    return [f"mode_{k + 1:02d}_hz" for k in range(n_modes)] + extra


def sobol_table(study: Study, cols: dict[str, np.ndarray], outputs: list[str]) -> tuple[list[dict], list[str]]:
    """Sobol' rows (output, input, S1, S1_conf, ST, ST_conf) for every complete output, and the outputs skipped
    with the reason."""
    names = [i.name for i in study.inputs]
    rows, skipped = [], []
    for out in outputs:
        Y = cols[out]
        if not np.isfinite(Y).all():
            skipped.append(f"{out}: missing in {int((~np.isfinite(Y)).sum())} samples (lost or failed)")
            continue
        cv = float(np.std(Y) / abs(np.mean(Y))) if np.mean(Y) else float(np.std(Y))
        if cv < 1e-6:  # a variance decomposition of rounding noise would be meaningless
            skipped.append(f"{out}: the same in every sample (sd/mean {cv:.1e})")
            continue
        r = sobol_indices(names, Y, seed=study.design.seed)
        rows += [{"output": out, "input": n, "S1": float(r["S1"][j]), "S1_conf": float(r["S1_conf"][j]),
                  "ST": float(r["ST"][j]), "ST_conf": float(r["ST_conf"][j]), "cv": cv} for j, n in enumerate(names)]
    return rows, skipped
