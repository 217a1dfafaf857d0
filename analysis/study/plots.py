"""Figures of a study (matplotlib through :func:`handarm.core.io.pyplot`, imported only when a figure is drawn)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from handarm.core.io import pyplot, save_figure


def bands(cols: dict[str, np.ndarray], rows: list[dict], path: Path) -> Path:
    """Violin of each tracked mode's frequency over the samples, as a change from the reference sample (%)."""
    plt = pyplot()
    data = [100 * (cols[f"{r['mode']}_hz"] / r["reference_hz"] - 1) for r in rows]
    data = [d[np.isfinite(d)] for d in data]
    keep = [i for i, d in enumerate(data) if d.size > 1 and np.ptp(d) > 0]
    fig, ax = plt.subplots(figsize=(max(6, 0.5 * len(rows)), 4))
    if keep:
        ax.violinplot([data[i] for i in keep], positions=[i + 1 for i in keep], widths=0.8, showextrema=True,
                      showmedians=True)
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xticks(np.arange(1, len(rows) + 1))
    ax.set_xticklabels([f"{k + 1}\n{r['reference_hz']:.0f}" + ("" if not r["lost"] else f"\n{r['lost']} lost")
                        for k, r in enumerate(rows)], fontsize=7)
    ax.set_xlabel("tracked mode (by MAC to the reference) / reference frequency (Hz)")
    ax.set_ylabel("change from the reference (%)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)


def sobol_bars(rows: list[dict], path: Path) -> Path:
    """One panel per output: first-order and total Sobol' indices per input with 95 % intervals."""
    plt = pyplot()
    outs = list(dict.fromkeys(r["output"] for r in rows))
    inputs = list(dict.fromkeys(r["input"] for r in rows))
    nc = min(4, len(outs))
    nr = -(-len(outs) // nc)
    fig, axes = plt.subplots(nr, nc, figsize=(3.2 * nc, 2.4 * nr), squeeze=False, sharey=True)
    x = np.arange(len(inputs))
    for ax, out in zip(axes.flat, outs):
        rs = {r["input"]: r for r in rows if r["output"] == out}
        for dx, key, label in ((-0.2, "S1", "first order"), (0.2, "ST", "total")):
            ax.bar(x + dx, [rs[i][key] for i in inputs], 0.4, yerr=[rs[i][f"{key}_conf"] for i in inputs],
                   label=label, capsize=2)
        ax.set_title(out.replace("_hz", ""), fontsize=9)
        ax.set_xticks(x)
        ax.set_xticklabels(inputs, rotation=60, ha="right", fontsize=7)
        ax.set_ylim(-0.05, 1.1)
    for ax in list(axes.flat)[len(outs):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, path)


def scatter(cols: dict[str, np.ndarray], inputs: list[str], outputs: list[str], path: Path) -> Path:
    """Each output against each input (the first six tracked modes)."""
    plt = pyplot()
    fig, axes = plt.subplots(len(outputs), len(inputs), figsize=(2.2 * len(inputs), 1.8 * len(outputs)),
                             squeeze=False, sharex="col")
    for i, out in enumerate(outputs):
        for j, inp in enumerate(inputs):
            ax = axes[i, j]
            ax.plot(cols[inp], cols[out], ".", ms=2 if cols[inp].size > 200 else 5, alpha=0.6)
            if i == len(outputs) - 1:
                ax.set_xlabel(inp, fontsize=7)
            if j == 0:
                ax.set_ylabel(out.replace("_hz", " (Hz)"), fontsize=7)
            ax.tick_params(labelsize=6)
    fig.tight_layout()
    return save_figure(fig, path)
