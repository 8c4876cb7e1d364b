"""Reproduce the paper's Figs. 6 and 8-11 as PNG files.

Usage::

    rover-soil-figures --out docs/figures          # or: python -m rover_soil_env.validation.figures

Scenario of Figs. 8-11: the default MER-class quarter rover (:class:`RoverParameters`) without
stroke limits (the paper has none), dry sand (Wong) at the wheel width, first contact at the
free-fall speed from 0.3 m on Mars (the paper's start: zero positions, equal velocities),
the paper's soil law (Eq. 26). The paper does not give its parameters, so the curves match its
figures in shape and stage sequence, not in numbers.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..dynamics import RoverParameters, Trajectory, simulate
from ..extras import pyplot, quiet_broken_pipe
from ..soil import SoilParameters, soil_preset
from ..terramechanics import ClampedMethod, clamped_wheel_force

STAGE_COLOURS = {"air": "#dceefc", "sinkage": "#fde2cf", "stuck": "#e3f3dc"}
DAMPING_CASES = ((0.0, "undamped"), (0.3, "damping ratio 0.3"), (0.7, "damping ratio 0.7"), (1.5, "overdamped (1.5)"))


def shade_stages(ax, traj: Trajectory, legend: bool = False) -> None:
    """Shade the three contact stages of ``traj`` on a time axis."""
    seen = set()
    for a, b, name in traj.stage_intervals():
        label = name if legend and name not in seen else None
        seen.add(name)
        ax.axvspan(a, b, color=STAGE_COLOURS[name], lw=0, label=label, zorder=0)


def paper_scenario(zeta: float, law: str = "paper", drop_height: float = 0.3, duration: float = 2.0) -> Trajectory:
    """The scenario of Figs. 8-11 at damping ratio ``zeta``."""
    rover = RoverParameters(stroke_min=-math.inf, stroke_max=math.inf).with_damping_ratio(zeta)
    soil = soil_preset("dry_sand", rover.width)
    return simulate(rover, soil, drop_height=drop_height, start="contact", duration=duration, law=law, output_dt=2e-4)


def figure_6(path: Path, width: float = 0.16, radius: float = 0.13) -> None:
    """F_z against sinkage for several n: the paper's Eq. (26) and the exact Eq. (17)."""
    plt = pyplot()
    z = np.linspace(0.0, 0.5 * radius, 300)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for n in (0.2, 0.5, 0.8, 1.1, 1.4, 1.6):
        soil = SoilParameters(n=n, k1=1e3, k2=1.2e6)
        methods: tuple[ClampedMethod, ...] = ("paper", "series")
        for ax, method in zip(axes, methods, strict=True):
            ax.plot(z * 1e3, clamped_wheel_force(z, soil, radius, width, method) / 1e3, label=f"n = {n}")
    axes[0].set_title("Paper, Eq. (26): $k_z z^{n+1/2}$, f = 2.0408")
    axes[1].set_title("Eq. (17) integrated (series closed form)")
    for ax in axes:
        ax.axvline(width * 1e3, color="0.5", ls=":", lw=1)
        ax.set_xlabel("sinkage z [mm]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("normal force $F_z$ [kN]")
    axes[0].legend()
    fig.suptitle(f"Clamped wheel r = {radius} m, b = {width} m, k1 = 1 kPa, k2 = 1.2 MN/m$^3$ (dotted: z = b)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def figure_response(path: Path, cases: Sequence[tuple[float, str]], quantity: str) -> None:
    """Displacements (Fig. 8), velocities (Fig. 9) or soil force (Figs. 10-11) vs time."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(cases), figsize=(5.5 * len(cases), 4), squeeze=False)
    for ax, (zeta, title) in zip(axes[0], cases):
        traj = paper_scenario(zeta)
        shade_stages(ax, traj, legend=True)
        if quantity == "displacement":
            ax.plot(traj.t, traj.z_s * 1e3, label="$z_s$ body")
            ax.plot(traj.t, traj.z_us * 1e3, label="$z_{us}$ wheel")
            ax.plot(traj.t, traj.rut_depth * 1e3, "k--", lw=0.8, label="rut bottom")
            ax.set_ylabel("displacement, down [mm]")
            ax.invert_yaxis()
        elif quantity == "velocity":
            ax.plot(traj.t, traj.v_s, label="$v_s$ body")
            ax.plot(traj.t, traj.v_us, label="$v_{us}$ wheel")
            ax.set_ylabel("velocity, down [m/s]")
        else:
            ax.plot(traj.t, traj.soil_force, "C3", label="$F_z$ soil")
            ax.set_ylabel("soil force [N]")
        ax.set_title(title)
        ax.set_xlabel("time from first contact [s]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def make_all(out: Path) -> list[Path]:
    """Write all figures into ``out`` and return their paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = {
        "fig6_force_sinkage.png": lambda p: figure_6(p),
        "fig8_displacements.png": lambda p: figure_response(p, DAMPING_CASES[:2], "displacement"),
        "fig9_velocities.png": lambda p: figure_response(p, DAMPING_CASES[:2], "velocity"),
        "fig10_soil_force.png": lambda p: figure_response(p, DAMPING_CASES[:2], "force"),
        "fig11_soil_force_damped.png": lambda p: figure_response(p, DAMPING_CASES[2:], "force"),
    }
    written = []
    for name, fn in paths.items():
        fn(out / name)
        written.append(out / name)
    return written


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("docs/figures"), help="output folder")
    args = parser.parse_args(argv)
    for path in make_all(args.out):
        print(path)
    return 0


__all__ = ["make_all", "paper_scenario", "shade_stages", "figure_6", "figure_response", "main"]

if __name__ == "__main__":
    raise SystemExit(quiet_broken_pipe(main))
