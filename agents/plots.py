"""Plots of the agents: training curves and evaluation figures (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rover_soil_env.extras import pyplot


def training_curves(runs: dict[str, Path], out: Path) -> Path:
    """Eval mean reward and success rate against timesteps for each ``label -> evaluations.npz``."""
    plt = pyplot()
    fig, (ax_r, ax_s) = plt.subplots(1, 2, figsize=(11, 4))
    for label, path in runs.items():
        ev = np.load(path)
        steps = ev["timesteps"]
        ax_r.plot(steps, ev["results"].mean(axis=1), label=label)
        if "successes" in ev and ev["successes"].size:
            ax_s.plot(steps, 100 * ev["successes"].mean(axis=1), label=label)
    ax_r.set_xlabel("timesteps")
    ax_r.set_ylabel("eval mean episode reward")
    ax_s.set_xlabel("timesteps")
    ax_s.set_ylabel("eval success rate [%]")
    ax_s.set_ylim(-2, 102)
    for ax in (ax_r, ax_s):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def success_vs_soil(successes: dict[str, list[bool]], n: np.ndarray, k2: np.ndarray, out: Path) -> Path:
    """Success rate against the soil's n and k2 (binned) for every controller."""
    plt = pyplot()
    fig, (ax_n, ax_k) = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    n_edges = np.linspace(n.min(), n.max() + 1e-9, 6)
    k_edges = np.geomspace(k2.min(), k2.max() * (1 + 1e-9), 6)
    styles = ("-", "--", "-.", ":")
    markers = ("o", "s", "^", "D", "v", "x", "P")
    for j, (name, flags) in enumerate(successes.items()):
        ok = np.asarray(flags, dtype=float)
        for ax, x, edges in ((ax_n, n, n_edges), (ax_k, k2, k_edges)):
            idx = np.clip(np.digitize(x, edges) - 1, 0, len(edges) - 2)
            rate = [100 * ok[idx == b].mean() if np.any(idx == b) else np.nan for b in range(len(edges) - 1)]
            centres = 0.5 * (edges[:-1] + edges[1:]) if ax is ax_n else np.sqrt(edges[:-1] * edges[1:])
            ax.plot(centres, rate, ls=styles[j % 4], marker=markers[j % 7], ms=8 - j, label=name)
    ax_n.set_xlabel("soil sinkage exponent n")
    ax_k.set_xlabel("soil k2 [N/m$^3$]")
    ax_k.set_xscale("log")
    from matplotlib.ticker import NullFormatter

    ax_k.xaxis.set_minor_formatter(NullFormatter())
    ax_n.set_ylabel("success rate [%] (5 bins)")
    for ax in (ax_n, ax_k):
        ax.set_ylim(-2, 102)
        ax.grid(alpha=0.3)
    ax_k.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


STAGE_COLOURS = {"air": "#dceefc", "sinkage": "#fde2cf", "stuck": "#e3f3dc"}


def timeseries(traces: dict[str, dict[str, list]], scenario, out: Path) -> Path:
    """One scenario: body and wheel displacement, soil force and action for every controller.

    The top panel shows each controller's contact stage as a shaded ribbon.
    """
    plt = pyplot()
    names = list(traces)
    fig, axes = plt.subplots(
        5, 1, figsize=(10, 11), sharex=True, gridspec_kw={"height_ratios": [0.35 * max(len(names), 1), 1, 1, 1, 1]}
    )
    ax_stage, ax_zs, ax_zus, ax_f, ax_u = axes
    for row, name in enumerate(names):
        tr = traces[name]
        t = np.asarray(tr["t"])
        stages = tr["stage"]
        start = 0
        for i in range(1, len(stages) + 1):
            if i == len(stages) or stages[i] != stages[start]:
                end = t[min(i, len(t) - 1)]
                ax_stage.axvspan(
                    t[start],
                    end,
                    ymin=row / len(names),
                    ymax=(row + 1) / len(names),
                    color=STAGE_COLOURS[stages[start]],
                    lw=0,
                )
                start = i
        colour = f"C{row}"
        ax_zs.plot(t, 1e3 * np.asarray(tr["z_s"]), color=colour, label=name)
        ax_zus.plot(t, 1e3 * np.asarray(tr["z_us"]), color=colour)
        ax_f.plot(t, tr["soil_force"], color=colour)
        ax_u.step(t, tr["action"], where="post", color=colour)
    ax_stage.set_yticks((np.arange(len(names)) + 0.5) / len(names), names, fontsize=7)
    ax_stage.set_ylim(0, 1)
    ax_stage.set_title(
        f"soil n = {scenario.n:.2f}, k1 = {scenario.k1:.3g} Pa, k2 = {scenario.k2:.3g} N/m$^3$, drop {scenario.drop_height:.2f} m"
        "   (ribbons: air blue, sinkage orange, stuck green)",
        fontsize=9,
    )
    ax_zs.set_ylabel("body z_s, down [mm]")
    ax_zus.set_ylabel("wheel depth z_us [mm]")
    ax_f.set_ylabel("soil force [N]")
    ax_u.set_ylabel("action")
    ax_u.set_xlabel("time [s]")
    for ax in (ax_zs, ax_zus):
        ax.invert_yaxis()
    for ax in axes[1:]:
        ax.grid(alpha=0.3)
    ax_zs.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
