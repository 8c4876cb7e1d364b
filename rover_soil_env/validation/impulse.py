"""The impulse contact model against the full, event-exact one over seeded default scenarios.

    python -m rover_soil_env.validation.impulse [--scenarios 1000] [--seed 2024]

Scenario ``k`` of a damping ratio is the ``k``-th draw of ``RoverSoilDrop-v0``'s default ranges
(n, k1, k2, drop height) from ``default_rng([seed, IMPULSE_STREAM])``; the rover is the env's at
that damping. Each scenario is simulated twice with :func:`~rover_soil_env.dynamics.simulate`
(dropped from rest, zero actuator force, 5 s, samples every 1 ms plus every event), once per
contact model, and played once per model in the vector env with zero actions for its success
label. Figures are over scenarios, with 95 % percentile-bootstrap intervals (scipy, seeded).

Measured per scenario:

* peak sinkage: the rut depth when the wheel first rises above the undisturbed surface after
  landing (or at the end), so a hop inside the rut is not a pull-out;
* final rut depth after 5 s (re-landings included);
* pull-out time: the wheel's last departure from the rut bottom before it first rises above the
  surface;
* body peak acceleration: ``max |g - P / m_s|`` over the samples (a 1 kHz accelerometer);
* the success label of ``RoverSoilDrop-v0`` with zero actions;
* the sinkage-stage Runge-Kutta steps (the integrator's work).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..dynamics import BuriedWheelError, RoverParameters, Trajectory, simulate
from ..extras import quiet_broken_pipe
from ..soil import SoilParameters

#: Second word of the comparison's scenario stream (neither the evaluation's nor a level's).
IMPULSE_STREAM = 0x1A9
#: The damping ratios compared: the env's default and the paper's undamped suspension.
DAMPING_RATIOS: tuple[float, ...] = (0.3, 0.0)
DURATION = 5.0  # [s], the env's 250 periods of 0.02 s
OUTPUT_DT = 1e-3  # [s]
BOOTSTRAP_RESAMPLES = 2000
METRICS: tuple[str, ...] = ("peak_sinkage", "rut_depth", "pullout_time", "body_peak_acceleration", "rk_steps")


class Outcome(NamedTuple):
    """One simulated scenario: the :data:`METRICS` (NaN where absent) and whether it was buried."""

    peak_sinkage: float  #: [m]
    rut_depth: float  #: [m]
    pullout_time: float  #: [s], NaN: no pull-out
    body_peak_acceleration: float  #: [m/s^2]
    rk_steps: float  #: [-]
    buried: bool


def outcome(traj: Trajectory) -> Outcome:
    """The :class:`Outcome` of a finished trajectory (zero actuator force)."""
    r = traj.rover
    t_land = next((t for t, a, b in traj.events if a == "air"), 0.0)
    above = np.flatnonzero((traj.t > t_land) & (traj.z_us < 0.0))
    t_out = None
    peak = traj.rut_depth[-1]
    if above.size:
        t_clear = traj.t[above[0]]
        peak = traj.rut_depth[above[0]]
        t_out = max(t for t, a, b in traj.events if b == "air" and a != "air" and t <= t_clear)
    d = traj.z_s - traj.z_us
    over = np.clip(d - r.stroke_max, 0.0, None) + np.clip(d - r.stroke_min, None, 0.0)
    push = r.k_s * d + r.c_s * (traj.v_s - traj.v_us) + r.bump_stiffness * over
    accel = np.abs(r.gravity - push / r.m_s)
    pull = math.nan if t_out is None else t_out
    return Outcome(float(peak), float(traj.rut_depth[-1]), pull, float(accel.max()), float(traj.rk_steps), False)


def simulate_outcomes(rover: RoverParameters, scenarios: np.ndarray, contact_model: str) -> list[Outcome]:
    """:class:`Outcome` per row ``(n, k1 [Pa], k2 [N/m^3], drop height [m])`` of ``scenarios``."""
    rows = []
    for n, k1, k2, h in scenarios:
        try:
            traj = simulate(
                rover,
                SoilParameters(n=n, k1=k1, k2=k2),
                drop_height=h,
                start="rest",
                duration=DURATION,
                output_dt=OUTPUT_DT,
                contact_model=contact_model,
            )
        except BuriedWheelError:
            rows.append(Outcome(math.nan, rover.radius, math.nan, math.nan, math.nan, True))
            continue
        rows.append(outcome(traj))
    return rows


def success_labels(damping_ratio: float, scenarios: np.ndarray, contact_model: str) -> np.ndarray:
    """Success of each scenario's first episode of ``RoverSoilDrop-v0`` with zero actions, shape (k,)."""
    from ..envs.config import Scenarios
    from ..envs.vector import RoverSoilDropVectorEnv

    k = scenarios.shape[0]
    env = RoverSoilDropVectorEnv(num_envs=k, damping_ratio=damping_ratio, contact_model=contact_model)
    given = Scenarios(*(np.ascontiguousarray(scenarios[:, j]) for j in range(4)))
    env.reset(options={"scenarios": given})
    done = np.zeros(k, dtype=bool)
    success = np.zeros(k, dtype=bool)
    zero = np.zeros((k, 1), dtype=np.float32)
    while not done.all():
        _, _, terminated, truncated, info = env.step(zero)
        ended = (terminated | truncated) & ~done
        success[ended] = info["pulled_out"][ended]
        done |= ended
    env.close()
    return success


def draw(count: int, seed: int, damping_ratio: float) -> tuple[RoverParameters, np.ndarray]:
    """The env's rover at ``damping_ratio`` and ``count`` scenarios, shape (count, 4)."""
    from ..envs.config import EnvConfig, sample_scenarios

    cfg = EnvConfig(damping_ratio=damping_ratio)
    s = sample_scenarios(np.random.default_rng([seed, IMPULSE_STREAM]), count, cfg)
    return cfg.rover, np.stack([s.n, s.k1, s.k2, s.drop_height], axis=1)


def _chunk(args: tuple[RoverParameters, np.ndarray, str]) -> list[Outcome]:
    return simulate_outcomes(*args)


class Comparison(NamedTuple):
    """Both models on one damping ratio's scenarios: (k, len(METRICS)) arrays and (k,) labels."""

    damping_ratio: float
    scenarios: np.ndarray
    full: np.ndarray
    impulse: np.ndarray
    buried_full: np.ndarray
    buried_impulse: np.ndarray
    success_full: np.ndarray
    success_impulse: np.ndarray


def compare(count: int = 1000, seed: int = 2024, damping_ratio: float = 0.3, workers: int = 2) -> Comparison:
    """Simulate ``count`` scenarios with both contact models (``workers`` processes)."""
    rover, scen = draw(count, seed, damping_ratio)
    parts = np.array_split(scen, max(1, workers))
    results: dict[str, list[Outcome]] = {}
    with ProcessPoolExecutor(max_workers=max(1, workers)) as pool:
        for model in ("full", "impulse"):
            results[model] = [o for part in pool.map(_chunk, [(rover, p, model) for p in parts]) for o in part]
    arrays = {m: np.array([o[: len(METRICS)] for o in results[m]], dtype=float) for m in results}
    buried = {m: np.array([o.buried for o in results[m]]) for m in results}
    return Comparison(
        damping_ratio,
        scen,
        arrays["full"],
        arrays["impulse"],
        buried["full"],
        buried["impulse"],
        success_labels(damping_ratio, scen, "full"),
        success_labels(damping_ratio, scen, "impulse"),
    )


def _ci(values: np.ndarray, statistic, seed: int) -> tuple[float, float, float]:
    """``(statistic, low, high)``: the value and its 95 % percentile-bootstrap interval."""
    from scipy.stats import bootstrap

    values = values[np.isfinite(values)]
    if values.size < 2:
        return math.nan, math.nan, math.nan
    res = bootstrap(
        (values,),
        statistic,
        n_resamples=BOOTSTRAP_RESAMPLES,
        confidence_level=0.95,
        method="percentile",
        rng=np.random.default_rng(seed),
        vectorized=True,
    )
    return float(statistic(values, axis=-1)), float(res.confidence_interval.low), float(res.confidence_interval.high)


def errors(c: Comparison) -> dict[str, np.ndarray]:
    """Per-scenario errors of the impulse model: relative for depths and accelerations [-], in
    ms for the pull-out time; NaN where either model has no value."""
    f, i = c.full, c.impulse
    out = {}
    for j, name in enumerate(METRICS):
        if name == "pullout_time":
            out[name] = 1e3 * (i[:, j] - f[:, j])
        else:
            out[name] = (i[:, j] - f[:, j]) / f[:, j]
    return out


def _fmt(v: tuple[float, float, float], scale: float, digits: int) -> str:
    if not math.isfinite(v[0]):
        return "-"
    return f"{scale * v[0]:+.{digits}f} [{scale * v[1]:+.{digits}f}, {scale * v[2]:+.{digits}f}]"


LABELS = {
    "peak_sinkage": ("peak sinkage", "%", 100.0),
    "rut_depth": ("rut depth after 5 s", "%", 100.0),
    "pullout_time": ("pull-out time", "ms", 1.0),
    "body_peak_acceleration": ("body peak acceleration", "%", 100.0),
    "rk_steps": ("Runge-Kutta steps", "%", 100.0),
}


def error_rows(c: Comparison, seed: int) -> list[str]:
    """Markdown rows: per metric, the mean signed error and the median absolute error, with CIs."""
    rows = []
    for name, err in errors(c).items():
        label, unit, scale = LABELS[name]
        mean = _ci(err, np.mean, seed)
        med = _ci(np.abs(err), np.median, seed)
        p95 = float(np.nanpercentile(np.abs(err), 95)) if np.isfinite(err).any() else math.nan
        n = int(np.isfinite(err).sum())
        rows.append(
            f"| {c.damping_ratio:g} | {label} [{unit}] | {_fmt(mean, scale, 1)} | {_fmt(med, scale, 1)} "
            f"| {scale * p95:.1f} | {n} |"
        )
    return rows


def agreement_row(c: Comparison, seed: int) -> str:
    """Markdown row: the success rates of both models and how often their labels agree."""
    agree = _ci((c.success_full == c.success_impulse).astype(float), np.mean, seed)
    one_pull = np.isfinite(c.full[:, 2]) != np.isfinite(c.impulse[:, 2])
    return (
        f"| {c.damping_ratio:g} | {100 * c.success_full.mean():.1f} | {100 * c.success_impulse.mean():.1f} "
        f"| {100 * agree[0]:.1f} [{100 * agree[1]:.1f}, {100 * agree[2]:.1f}] | {int(one_pull.sum())} "
        f"| {int(c.buried_full.sum())} / {int(c.buried_impulse.sum())} |"
    )


def tertile_rows(c: Comparison) -> list[str]:
    """Markdown rows: the median absolute error of the peak sinkage and the label agreement per
    tertile of the drop height and of the soil's stiffness ``k1 + k2 b`` (at the default wheel)."""
    err = np.abs(errors(c)["peak_sinkage"])
    agree = c.success_full == c.success_impulse
    width = RoverParameters().width
    rows = []
    for what, values in (
        ("drop height [m]", c.scenarios[:, 3]),
        ("k1 + k2 b [kPa]", c.scenarios[:, 1] + c.scenarios[:, 2] * width),
    ):
        edges = np.quantile(values, [0.0, 1 / 3, 2 / 3, 1.0])
        scale = 1e-3 if "kPa" in what else 1.0
        for j in range(3):
            mask = (
                (values >= edges[j]) & (values <= edges[j + 1])
                if j == 2
                else (values >= edges[j]) & (values < edges[j + 1])
            )
            rows.append(
                f"| {c.damping_ratio:g} | {what} | {scale * edges[j]:.3g} - {scale * edges[j + 1]:.3g} "
                f"| {100 * np.nanmedian(err[mask]):.1f} | {100 * agree[mask].mean():.1f} |"
            )
    return rows


def impulse_table(
    count: int = 1000, seed: int = 2024, workers: int = 2, comparisons: Sequence[Comparison] | None = None
) -> str:
    """The three Markdown tables of the comparison (the docs block ``impulse``); ``comparisons``:
    those of :func:`compare` for :data:`DAMPING_RATIOS` (default: computed here)."""
    if comparisons is None:
        comparisons = [compare(count, seed, z, workers) for z in DAMPING_RATIOS]
    lines = [
        f"Errors of the impulse model against the full one ({count} scenarios per damping ratio, seed {seed}): "
        "impulse minus full, relative to full (pull-out time in ms).",
        "",
        "| damping | quantity | mean error [95 % CI] | median abs. error [95 % CI] | 95th pct abs. error | scenarios |",
        "|---|---|---|---|---|---|",
    ]
    for c in comparisons:
        lines += error_rows(c, seed)
    lines += [
        "",
        "Success labels of `RoverSoilDrop-v0` with zero actions, per contact model:",
        "",
        "| damping | success full [%] | success impulse [%] | labels agree [%, 95 % CI] "
        "| pull-out in one model only | buried full / impulse |",
        "|---|---|---|---|---|---|",
    ]
    lines += [agreement_row(c, seed) for c in comparisons]
    lines += [
        "",
        "Where it fails: the peak-sinkage error and the label agreement per tertile:",
        "",
        "| damping | binned by | range | median abs. peak-sinkage error [%] | labels agree [%] |",
        "|---|---|---|---|---|",
    ]
    for c in comparisons:
        lines += tertile_rows(c)
    return "\n".join(lines)


#: The time series of the figure: a dry-sand drop of 0.3 m from rest.
FIGURE_SOIL, FIGURE_DROP = "dry_sand", 0.3


def impulse_figure(path: Path, comparisons: Sequence[Comparison]) -> Path:
    """Both models side by side: a drop's wheel depth and body displacement at each damping ratio,
    and the peak-sinkage error of every compared scenario against the soil's stiffness."""
    from ..extras import pyplot
    from ..soil import soil_preset

    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.6))
    for ax, c in zip(axes[:2], comparisons):
        rover = draw(1, 0, c.damping_ratio)[0]
        soil = soil_preset(FIGURE_SOIL, rover.width)
        for model, style in (("full", "-"), ("impulse", "--")):
            t = simulate(
                rover, soil, drop_height=FIGURE_DROP, start="rest", duration=2.0, output_dt=2e-4, contact_model=model
            )
            ax.plot(t.t, 1e3 * t.z_us, "C1" + style, label=f"wheel $z_{{us}}$, {model}")
            ax.plot(t.t, 1e3 * t.z_s, "C0" + style, label=f"body $z_s$, {model}")
        ax.axhline(0.0, color="k", lw=0.6)
        ax.invert_yaxis()
        ax.set_title(f"{FIGURE_SOIL}, drop {FIGURE_DROP} m from rest, damping ratio {c.damping_ratio:g}", fontsize=10)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("displacement, down [mm]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    width = draw(1, 0, 0.3)[0].width
    limit = 40.0  # [%]: the axis; the few scenarios beyond it are counted in the title
    outside = 0
    for c, marker in zip(comparisons, ("o", "^")):
        err = 100 * errors(c)["peak_sinkage"]
        outside += int((np.abs(err) > limit).sum())
        stiffness = 1e-3 * (c.scenarios[:, 1] + c.scenarios[:, 2] * width)
        axes[2].scatter(
            stiffness, np.clip(err, -limit, limit), s=6, marker=marker, alpha=0.5, label=f"damping {c.damping_ratio:g}"
        )
    axes[2].set_xscale("log")
    axes[2].set_ylim(-limit * 1.05, limit * 1.05)
    axes[2].set_xlabel("soil stiffness k1 + k2 b [kPa]")
    axes[2].set_ylabel("peak sinkage, impulse vs full [%]")
    axes[2].set_title(
        f"{comparisons[0].scenarios.shape[0]} default scenarios per damping ratio\n({outside} beyond +-{limit:g} %, drawn on the edge)",
        fontsize=10,
    )
    axes[2].grid(alpha=0.3)
    axes[2].legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenarios", type=int, default=1000, help="scenarios per damping ratio (>= 2)")
    p.add_argument("--seed", type=int, default=2024, help="seed of the scenario stream")
    p.add_argument("--workers", type=int, default=2, help="processes")
    p.add_argument("--figure", type=Path, help="also draw the comparison figure there (the plot extra)")
    args = p.parse_args(argv)
    if args.scenarios < 2:
        p.error(f"--scenarios must be >= 2, got {args.scenarios}")
    if args.workers < 1:
        p.error(f"--workers must be >= 1, got {args.workers}")
    comparisons = [compare(args.scenarios, args.seed, z, args.workers) for z in DAMPING_RATIOS]
    print(impulse_table(args.scenarios, args.seed, comparisons=comparisons))
    if args.figure is not None:
        print(f"figure: {impulse_figure(args.figure, comparisons)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(quiet_broken_pipe(main))
