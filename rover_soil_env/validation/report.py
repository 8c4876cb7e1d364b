"""Accuracy tables of the physics core, printed as Markdown (tables of docs/physics.md).

Usage::

    python -m rover_soil_env.validation.report            # all tables
    python -m rover_soil_env.validation.report --quick    # skip the integrator comparison
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Sequence

import numpy as np

from ..dynamics import RoverParameters, Trajectory, simulate
from ..extras import quiet_broken_pipe
from ..soil import SoilParameters, soil_preset
from ..terramechanics import clamped_wheel_force, driven_wheel_forces, stress_areas
from .reference import ReferenceResult, simulate_reference

RADIUS, WIDTH = 0.13, 0.16
N_GRID = np.round(np.linspace(0.2, 1.6, 8), 2)


def _test_soil(n: float) -> SoilParameters:
    return SoilParameters(n=float(n), k1=5e3, k2=8e5, c=800.0, phi=math.radians(30.0), K=0.012)


def clamped_table() -> str:
    """Worst relative error over z/r in [0.01, 0.5] of each closed form against Eq. (17)."""
    zr = np.linspace(0.01, 0.5, 99)
    lines = [
        "| n | paper Eqs. (24)-(26) | triangle Eq. (18) | series (4 terms, default) |",
        "|---|---|---|---|",
    ]
    for n in N_GRID:
        soil = _test_soil(n)
        ref = clamped_wheel_force(zr * RADIUS, soil, RADIUS, WIDTH, "integral")
        cells = []
        for method in ("paper", "triangle", "series"):
            err = clamped_wheel_force(zr * RADIUS, soil, RADIUS, WIDTH, method) / ref - 1
            k = int(np.argmax(np.abs(err)))
            cells.append(f"{100 * err[k]:+.3g} % (z/r = {zr[k]:.2f})")
        lines.append(f"| {n:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def triangular_table(sinkage: float = 0.03) -> str:
    """Worst relative error over slip in [0, 0.6] of the triangular method against the integral."""
    slips = np.linspace(0.0, 0.6, 13)
    lines = [
        "| n | normal-stress area | shear-stress area | F_z | T | F_x error / F_z |",
        "|---|---|---|---|---|---|",
    ]
    for n in N_GRID:
        soil = _test_soil(n)
        a_ref = stress_areas(sinkage, slips, soil, RADIUS, WIDTH)
        a_tri = stress_areas(sinkage, slips, soil, RADIUS, WIDTH, method="triangular")
        f_ref = driven_wheel_forces(sinkage, slips, soil, RADIUS, WIDTH)
        f_tri = driven_wheel_forces(sinkage, slips, soil, RADIUS, WIDTH, method="triangular")

        def worst(x):
            return f"{100 * x[int(np.argmax(np.abs(x)))]:+.2f} %"

        cells = [
            worst(a_tri[0] / a_ref[0] - 1),
            worst(a_tri[1] / a_ref[1] - 1),
            worst(f_tri[1] / f_ref[1] - 1),
            worst(f_tri[2] / f_ref[2] - 1),
            worst((f_tri[0] - f_ref[0]) / f_ref[1]),
        ]
        lines.append(f"| {n:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _integrator_cases(
    drop_height: float, duration: float
) -> list[tuple[float, float, Trajectory, ReferenceResult, float, float]]:
    """(zeta, n, trajectory, reference, library s, solve_ivp s) for damping 0-1.5 and n 0.2-1.6 on dry sand."""
    rover0 = RoverParameters()
    simulate(rover0, soil_preset("dry_sand", rover0.width), drop_height=drop_height, duration=0.6)  # compile / load
    cases = []
    for zeta in (0.0, 0.3, 0.7, 1.5):
        for n in (0.2, 0.8, 1.6):
            rover = rover0.with_damping_ratio(zeta)
            soil = soil_preset("dry_sand", rover.width).with_(n=n)
            t0 = time.perf_counter()
            traj = simulate(rover, soil, drop_height=drop_height, duration=duration)
            t1 = time.perf_counter()
            ref = simulate_reference(rover, soil, drop_height=drop_height, duration=duration)
            t2 = time.perf_counter()
            cases.append((zeta, n, traj, ref, t1 - t0, t2 - t1))
    return cases


#: The accuracy the integrator table shows and ``test_matches_solve_ivp_dop853`` asserts: every
#: stage change within this many seconds of the reference, and the peak sinkage within this
#: relative error. The errors themselves live at round-off (measured on an Intel Xeon with
#: AVX-512: at most 4.6e-10 s and 1.3e-8; an AMD EPYC with AVX2 gave 3.5e-12 s at damping 0.7
#: where the Xeon gave 4.6e-10 s), so the table states the bound, which holds on any machine.
EVENT_TIME_BOUND = 1e-7  # [s]
PEAK_SINKAGE_BOUND = 1e-7  # relative


def _bounded(value: float, bound: float, digits: bool) -> str:
    """``"< bound"`` when ``abs(value)`` is within it (or the value, with ``digits``), else the value, flagged."""
    limit = f"{bound:.0e}".replace("e-0", "e-")
    if abs(value) >= bound:
        return f"{value:+.1e} (EXCEEDS {limit})"
    return f"{value:+.1e}" if digits else f"< {limit}"


def integrator_table(drop_height: float = 0.3, duration: float = 1.5, digits: bool = False) -> str:
    """Event-exact integrator against solve_ivp (DOP853, rtol 1e-10): stage sequence, event times, peak sinkage.

    The stage-change counts are exact; the errors are shown against :data:`EVENT_TIME_BOUND`
    and :data:`PEAK_SINKAGE_BOUND`, or as digits with ``digits`` (which depend on the CPU).
    """
    lines = [
        "| damping ratio | n | stage changes | max event-time error [s] | peak-sinkage rel. error |",
        "|---|---|---|---|---|",
    ]
    for zeta, n, traj, ref, _, _ in _integrator_cases(drop_height, duration):
        same = [e[1:] for e in traj.events] == [e[1:] for e in ref.events]
        dt = max((abs(a[0] - b[0]) for a, b in zip(traj.events, ref.events)), default=0.0)
        rel = traj.peak_sinkage / ref.peak_sinkage - 1
        count = f"{len(traj.events)}" + ("" if same else f" (reference {len(ref.events)}: MISMATCH)")
        lines.append(
            f"| {zeta:g} | {n:g} | {count} | {_bounded(dt, EVENT_TIME_BOUND, digits)} | {_bounded(rel, PEAK_SINKAGE_BOUND, digits)} |"
        )
    return "\n".join(lines)


def integrator_timing_table(drop_height: float = 0.3, duration: float = 1.5) -> str:
    """CPU time per simulated second of this library and of solve_ivp on the cases of :func:`integrator_table`."""
    lines = ["| damping ratio | n | this library [s per sim. s] | solve_ivp [s per sim. s] |", "|---|---|---|---|"]
    for zeta, n, _, _, t_lib, t_ref in _integrator_cases(drop_height, duration):
        lines.append(f"| {zeta:g} | {n:g} | {t_lib / duration:.3f} | {t_ref / duration:.3f} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Print the physics accuracy tables as Markdown.")
    parser.add_argument("--quick", action="store_true", help="skip the integrator comparison")
    parser.add_argument(
        "--bounds", action="store_true", help="show the integrator errors as the asserted bounds (as in the docs)"
    )
    args = parser.parse_args(argv)
    print("### Clamped wheel: closed forms against Eq. (17), worst over z/r in [0.01, 0.5]\n")
    print(clamped_table())
    print("\n### Driven wheel: triangular method against the integral, worst over slip in [0, 0.6], z = 0.03 m\n")
    print(triangular_table())
    if not args.quick:
        print("\n### Integrator against solve_ivp (DOP853, rtol 1e-10), drop 0.3 m from rest, 1.5 s\n")
        if not args.bounds:
            print("(errors at round-off: their digits depend on the CPU)\n")
        print(integrator_table(digits=not args.bounds))
        print("\n### Time per simulated second (output every 1 ms; machine-dependent)\n")
        print(integrator_timing_table())
    return 0


if __name__ == "__main__":
    raise SystemExit(quiet_broken_pipe(main))
