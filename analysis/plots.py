"""Figures, kept apart from the algorithms and imported lazily by the pipeline steps.

Every figure is drawn here and saved through :func:`handarm.core.io.save_figure` (off-screen, atomic). Mode-shape images
(pyvista) are :mod:`handarm.analysis.render`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from handarm.core.io import pyplot, save_figure
from handarm.fem.lumped import GROUND, HANDLE
from handarm.geometry.sensors import LOCATIONS, TISSUES, probe_name

plt = pyplot()


def stability_figure(result, path, title: str = "", reference=(), reference_label: str = "reference") -> Path:
    """Frequency and damping stability diagrams (Fig. 3 of the first paper), stable poles marked.

    ``reference``: frequencies to mark for comparison (e.g. a model's natural frequencies), dashed.
    """
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(13, 5))
    for pl, st in zip(result.poles, result.stable):
        o = np.full(pl.frequency_hz.size, pl.order)
        a1.plot(pl.frequency_hz[~st], o[~st], ".", ms=1.5, color="0.75")
        a1.plot(pl.frequency_hz[st], o[st], "o", ms=2.5, mfc="none", color="C0")
        a2.plot(pl.frequency_hz[st], 100 * pl.damping[st], "o", ms=2.5, mfc="none", color="C0")
    for f in reference:
        a1.axvline(f, color="k", lw=0.8, ls="--", alpha=0.7)
    for m in result.modes:
        a1.axvline(m["frequency_hz"], color="C3", lw=0.6, alpha=0.6)
        a2.errorbar(m["frequency_hz"], 100 * m["damping_ratio"], yerr=100 * m["damping_std"], fmt="s", color="C3")
    band = (result.settings["fmin"], result.settings["fmax"])
    method = result.settings.get("method", "arma")
    given = result.settings.get("order_rule") == "user"
    order = f"orders 1..{result.settings['p_max']} given" if given else f"BIC order {result.best_order}"
    a1.set(xlim=band, xlabel="frequency (Hz)",
           ylabel="AR order p" if method == "arma" else f"order p (state order {result.settings['channels']} p)",
           title=f"{method} stability diagram {title} ({order})"
           + (f"\nred: OMA modes, dashed: {reference_label}" if len(reference) else ""))
    # the damping axis scaled to the modes (1-5 % modes are not squashed at the bottom of 0-50 %)
    top = max([m["damping_ratio"] + m["damping_std"] for m in result.modes], default=result.settings["zeta_max"])
    a2.set(xlim=band, ylim=(0, 100 * min(result.settings["zeta_max"], 2.0 * top)), xlabel="frequency (Hz)",
           ylabel="damping ratio (%)", title="damping of stable poles; modes (red) with std")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)


def transmissibility_figure(curves: dict[str, dict[str, object]], path) -> Path:
    """|H1| per channel (one panel each), one line per subject: ``curves[subject][channel]`` has ``f_hz``, ``T``."""
    channels = sorted({ch for chans in curves.values() for ch in chans})
    fig, axs = plt.subplots(2, (len(channels) + 1) // 2, figsize=(14, 7), sharex=True, squeeze=False)
    for chans in curves.values():
        for k, ch in enumerate(channels):
            if ch in chans:
                axs.flat[k].plot(chans[ch].f_hz, np.abs(chans[ch].T), lw=0.8)
    for k, ch in enumerate(channels):
        axs.flat[k].set(title=ch, xscale="log", xlabel="frequency (Hz)", ylabel="|T|")
        axs.flat[k].grid(alpha=0.3, which="both")
    fig.tight_layout()
    return save_figure(fig, path, dpi=100)


def response_figures(frfs: dict, condition: str, out_dir: Path, force_n: float) -> list[Path]:
    """First paper's Fig. 5: displacement magnitude at X1-X4, bone (solid) vs muscle (dashed), linear and log."""
    paths = []
    for axis, frf in frfs.items():
        fig, axs = plt.subplots(1, 2, figsize=(12, 4.5))
        for ax, log in zip(axs, (False, True)):
            for i, loc in enumerate(LOCATIONS):
                for tissue, ls in zip(TISSUES, ("-", "--")):
                    name = probe_name(loc, tissue)
                    ax.plot(frf.frequencies_hz, 1e3 * np.abs(frf.column(f"{name}.{axis}")), ls=ls, color=f"C{i}",
                            label=name)
            ax.set_xscale("log")
            if log:
                ax.set_yscale("log")
            ax.set_xlabel("frequency (Hz)")
            ax.set_ylabel(f"|{axis}_h displacement| (mm) for {force_n:.0f} N")
            ax.grid(True, which="both", alpha=0.3)
        axs[0].set_title(f"{condition.replace('_', ' ')}: force along {axis}_h (linear)")
        axs[1].set_title("(logarithmic)")
        axs[1].legend(fontsize=7, ncol=2)
        fig.tight_layout()
        paths.append(save_figure(fig, Path(out_dir) / f"response_{axis}.png"))
    return paths


def diagnosis_figure(d, path) -> Path:
    """Measured |T| per channel with the base model and the final model (after the claimed effects)."""
    o = d.observation
    n = len(o.channels)
    fig, axes = plt.subplots((n + 1) // 2, 2, figsize=(10, 2.4 * ((n + 1) // 2)), sharex=True, squeeze=False)
    for i, ch in enumerate(o.channels):
        ax = axes.flat[i]
        ax.loglog(o.f_hz, np.abs(o.H[:, i]), ".", ms=2, color="0.3", label="measured (mean)")
        ax.loglog(o.f_hz, np.abs(d.base.predicted[:, i]), lw=1.2, label="base model")
        if d.claimed:
            ax.loglog(o.f_hz, np.abs(d.final.predicted[:, i]), lw=1.2, ls="--", label="with claimed effects")
        ax.set_title(ch, fontsize=9)
        ax.set_ylabel("|T|")
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("frequency (Hz)")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(d.verdict[:110], fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


#: Drawing positions of the glove-hand-arm DOFs and the two references (data for the figure only).
POS = {HANDLE: (0.0, 0.5), "z_tf": (1.0, 0.85), "z_tp": (1.0, 0.15), "z_f1": (2.0, 1.0), "z_f2": (2.0, 0.7),
       "z_p": (3.0, 0.35), "z_fa": (4.0, 0.35), "z_ua": (5.0, 0.9), "th_ua": (5.0, 1.35), "th_b": (6.0, 1.35),
       GROUND: (6.0, 0.1)}


def glove_topology_figure(top, path) -> Path:
    """Draw a declared lumped topology: DOFs as boxes, each connection as a line labelled with its k and c."""
    fig, ax = plt.subplots(figsize=(12, 5))
    for con in top.connections:
        a = next(iter(k for k in con.a if k in POS), GROUND)
        b = next(iter(k for k in con.b if k in POS), GROUND)
        (xa, ya), (xb, yb) = POS[a], POS[b]
        if a == b:
            continue
        ax.plot([xa, xb], [ya, yb], "-", color="0.4", lw=1.2, zorder=1)
        ax.text((xa + xb) / 2, (ya + yb) / 2 + 0.03, f"{con.k}, {con.c}", fontsize=8, ha="center", color="C3")
    labels = {d.name: f"{d.name}\n{d.inertia}" for d in top.dofs}
    labels.update({HANDLE: "handle\nz_hh (input)", GROUND: "ground"})
    glove = {v: k for k, v in top.attached.items()}
    for name, (x, y) in POS.items():
        text = labels[name] + (f"\n+ {glove[name]}" if name in glove else "")
        ax.text(x, y, text, ha="center", va="center", fontsize=9, zorder=2,
                bbox={"boxstyle": "round", "fc": "#ddeeff" if name not in (HANDLE, GROUND) else "#eeeeee"})
    ax.set_xlim(-0.5, 6.6)
    ax.set_ylim(-0.1, 1.6)
    ax.axis("off")
    ax.set_title("Glove-hand-arm model (9 DOF, bent arm): declared topology; glove masses mg1-mg5 attached to the "
                 "DOFs shown", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def glove_fit_figure(f_hz, target, identified, paper, location: str, rms: float, path) -> Path:
    """Target |T| at one location with the identified model and the model at the paper's Table 3 values."""
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(f_hz, target, ".", ms=3, color="0.5", label="target")
    ax.plot(f_hz, identified, "-", color="C0", label="identified model")
    ax.plot(f_hz, paper, "--", color="C3", lw=1, label="paper Table 3 values")
    ax.set_xscale("log")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(f"|T| {location.replace('_', ' ')}")
    ax.set_title(f"{location.replace('_', ' ')}: RMS error {rms:.3g}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def impedance_figure(f_hz, impedance: dict[str, np.ndarray], path, *, title: str = "", reference=None,
                     reference_axis: str | None = None) -> Path:
    """Modulus and phase of the driving-point impedance per drive axis (``axis -> complex Z``); a
    :class:`~handarm.analysis.biodynamics.Reference` drawn as points with its band where it has one."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for i, (axis, z) in enumerate(impedance.items()):
        a1.loglog(f_hz, np.abs(z), color=f"C{i}", label=f"model, {axis}_h")
        a2.semilogx(f_hz, np.degrees(np.angle(z)), color=f"C{i}")
    if reference is not None:
        c = f"C{list(impedance).index(reference_axis)}" if reference_axis in impedance else "k"
        lab = f"reference, {reference_axis}_h" if reference_axis else "reference"
        a1.plot(reference.frequency_hz, reference.modulus, "s", mfc="none", color=c, label=lab)
        b = ~np.isnan(reference.lower)
        a1.errorbar(reference.frequency_hz[b], reference.modulus[b], fmt="none", ecolor=c, capsize=4,
                    yerr=[reference.modulus[b] - reference.lower[b], reference.upper[b] - reference.modulus[b]])
        a2.plot(reference.frequency_hz, reference.phase_deg, "s", mfc="none", color=c)
    return _impedance_axes(fig, a1, a2, title, path)


def _impedance_axes(fig, a1, a2, title: str, path) -> Path:
    """Label, grid and save an impedance figure's modulus (``a1``) and phase (``a2``) axes."""
    a1.set_ylabel("|Z| (N s/m)")
    a2.set_ylabel("phase (deg)")
    a2.set_xlabel("frequency (Hz)")
    a2.set_ylim(-100, 100)
    a1.legend(fontsize=8)
    a1.set_title(title)
    for a in (a1, a2):
        a.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)


def impedance_overlay_figure(f_hz, curves: dict[str, np.ndarray], reference, path, *, title: str = "") -> Path:
    """One axis's impedance of several variants (``name -> complex Z`` on ``f_hz``) over a reference's mean and
    range (modulus and phase, shaded)."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    r = reference
    a1.fill_between(r.frequency_hz, r.lower, r.upper, color="0.85", label="reference range")
    a1.plot(r.frequency_hz, r.modulus, "ks", mfc="none", label="reference mean")
    if r.phase_lower is not None:
        a2.fill_between(r.frequency_hz, r.phase_lower, r.phase_upper, color="0.85")
    a2.plot(r.frequency_hz, r.phase_deg, "ks", mfc="none")
    for i, (name, z) in enumerate(curves.items()):
        a1.loglog(f_hz, np.abs(z), color=f"C{i}", label=name)
        a2.semilogx(f_hz, np.degrees(np.angle(z)), color=f"C{i}")
    return _impedance_axes(fig, a1, a2, title, path)


def absorbed_power_figure(f_hz, power: dict[str, np.ndarray], input_w, path, *, title: str = "") -> Path:
    """Absorbed power per segment, stacked, with the driving-point input power (which their sum equals); below,
    each segment's share of the input."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 8), sharex=True)
    labels = [k.replace("_", " ") for k in power]
    a1.stackplot(f_hz, *power.values(), labels=labels, alpha=0.85)
    a1.plot(f_hz, input_w, "k--", lw=1, label="input (driving point)")
    a2.stackplot(f_hz, *[v / input_w for v in power.values()], alpha=0.85)
    a1.set_xscale("log")
    a1.set_ylabel("power per (1 m/s$^2$ rms)$^2$ (W)")
    a2.set_ylabel("share of the input")
    a2.set_ylim(0, 1)
    a2.set_xlabel("frequency (Hz)")
    a1.set_title(title)
    a1.legend(fontsize=8, ncol=2)
    for a in (a1, a2):
        a.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)


def weightings_figure(f_hz, weightings: dict[str, np.ndarray], wh_abs, path, *, title: str = "") -> Path:
    """Weightings derived from absorbed power per segment beside ISO 5349-1's Wh."""
    fig, ax = plt.subplots(figsize=(8, 5))
    for name, w in weightings.items():
        ax.loglog(f_hz, w, label=name.replace("_", " "))
    ax.loglog(f_hz, wh_abs, "k", lw=2.5, label="Wh (ISO 5349-1)")
    ax.set_ylim(1e-3, 1.5)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("weighting factor")
    ax.set_title(title)
    ax.legend(fontsize=8, ncol=2)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)


def matched_mask(f: np.ndarray, measured) -> np.ndarray:
    """Which of the model frequencies ``f`` the one-to-one score pairs with a measured value or range."""
    from handarm.analysis.scoring import assign

    return np.isin(f, [x for _, x, _ in assign(f, measured)])


def resonance_map_figure(ranges: dict[str, list[tuple[float, float]]], models: dict[str, dict[str, list[float]]],
                         path, *, title: str = "", band_hz=(2.0, 500.0)) -> Path:
    """Where each model resonates against where the measurement does, per location and axis: the measured ranges
    as grey bars (their matching slack lighter), and a row of markers per model, filled where the one-to-one
    score matches the resonance (:func:`handarm.analysis.scoring.assign`), hollow where it has no partner."""
    from handarm.analysis.scoring import SLACK

    groups, rows = list(ranges), len(models) + 1
    fig, ax = plt.subplots(figsize=(11, 1.2 + 0.28 * rows * len(groups)))
    for k, g in enumerate(groups):
        top = -k * (rows + 0.6)
        for lo, hi in ranges[g]:
            ax.plot([lo * (1 - SLACK), hi * (1 + SLACK)], [top, top], color="0.8", lw=6, solid_capstyle="butt")
            ax.plot([lo, hi], [top, top], color="0.45", lw=6, solid_capstyle="butt")
        for i, (name, res) in enumerate(models.items()):
            f = np.array([x for x in res.get(g, []) if band_hz[0] <= x <= band_hz[1]])
            hit = matched_mask(f, ranges[g])
            y = np.full(f.size, top - 1 - i)
            ax.plot(f[hit], y[hit], "o", color=f"C{i}", ms=6, label=name if k == 0 else None)
            ax.plot(f[~hit], y[~hit], "o", mfc="none", color=f"C{i}", ms=6)
        ax.text(band_hz[0] * 0.93, top - (rows - 1) / 2, g.replace(".", " ") + "_h", ha="right", va="center")
    ax.set_xscale("log")
    ticks = [t for t in (2, 5, 10, 20, 50, 100, 200, 500) if band_hz[0] <= t <= band_hz[1]]
    ax.set(xlim=band_hz, yticks=[], xticks=ticks, xticklabels=[str(t) for t in ticks], xlabel="frequency (Hz)",
           title=title)
    ax.grid(True, which="both", axis="x", alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1 if len(groups) > 3 else -0.2), ncol=len(models),
              fontsize=8, title="filled: in a measured range (grey, slack lighter); hollow: no partner",
              title_fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)
