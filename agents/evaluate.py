"""Rank controllers against the paper's passive, undamped suspension on fixed scenarios.

    rover-soil evaluate [--controllers passive-undamped passive pump capacity-pump ppo sac
                         ppo:RUN_DIR sac:RUN_DIR] [--scenarios 200] [--seed 2024] [--out DIR]

Every controller runs the same scenario set: soils and drop heights drawn once from the
evaluation stream ``numpy.random.default_rng([seed, 0x5EED])`` (a two-word seed, which no
training env uses: those are seeded with single integers), passed to ``reset(options=...)``.
Trained policies act deterministically with their VecNormalize statistics frozen. ``ppo``
and ``sac`` alone mean the policies shipped in the package.

Metrics per controller (each also as a ratio to ``passive-undamped``):
success rate; time to pull-out, median and 90th percentile over successes [s]; impact
sinkage, the rut depth when the first sinkage stage ends [m] (before a controller can do much;
it shows the damping); peak body acceleration, the largest control-period mean [m/s^2];
actuator energy, ``int |u d'| dt`` [J]; final rut depth [m]. Means over scenarios except the
time percentiles. Written as ``results.md``, ``results.csv``, ``success_vs_soil.png`` and
``timeseries.png`` in ``--out``.
"""

from __future__ import annotations

import argparse
import csv
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import rover_soil_env  # noqa: F401  (registers the env)
from rover_soil_env.envs.config import EnvConfig, resolve_soil, sample_scenarios
from rover_soil_env.envs.spec import observation_index

from .config import ConfigError, load_project_config, tuned_controller_params
from .controllers import Controller, make_controller

BODY_ACCELERATION = observation_index("body_acceleration")
POLICY_DIR = Path(__file__).parent / "policies"
DEFAULT_CONTROLLERS = ("passive-undamped", "passive", "pump", "capacity-pump", "ppo", "sac")
REFERENCE = "passive-undamped"


@dataclass
class Scenario:
    """One evaluation scenario: soil (n, k1 [Pa], k2 [N/m^3]) and drop height [m]."""

    n: float
    k1: float
    k2: float
    drop_height: float

    def options(self) -> dict[str, Any]:
        return {"soil": {"n": self.n, "k1": self.k1, "k2": self.k2}, "drop_height": self.drop_height}


def scenario_set(count: int, seed: int, env_kwargs: dict[str, Any] | None = None, soil: Any = None) -> list[Scenario]:
    """``count`` scenarios from the evaluation stream ``default_rng([seed, 0x5EED])``.

    ``soil`` (a preset name, a soil file, a SoilParameters...) fixes the soil of every scenario;
    the drop heights are still drawn.
    """
    if count < 1:
        raise ValueError(f"--scenarios must be >= 1, got {count}")
    cfg = EnvConfig(**(env_kwargs or {}))
    rng = np.random.default_rng([int(seed), 0x5EED])
    fixed = resolve_soil(soil, cfg.rover.width) if soil is not None else None
    n, k1, k2, h = sample_scenarios(rng, count, cfg, soil=fixed)
    return [Scenario(float(a), float(b), float(c), float(d)) for a, b, c, d in zip(n, k1, k2, h)]


@dataclass
class EpisodeResult:
    success: bool
    time: float
    impact_sinkage: float
    peak_accel: float
    energy: float
    final_rut: float
    buried: bool
    trace: dict[str, list] | None = field(default=None, repr=False)


def run_batch(
    ctl: Controller,
    make: Callable[[], Controller],
    scenarios: Sequence[Scenario],
    env_kwargs: dict[str, Any],
    showcase: int | None = None,
    progress: str | None = None,
) -> list[EpisodeResult]:
    """One episode of ``ctl`` on every scenario at once, in one native vector env.

    Every env starts its own scenario (``reset(options={"scenarios": ...})``); a trained policy
    acts on the whole batch of observations in one call, a classical controller through one
    copy per scenario (``make()``). An env's episode ends at its first termination or
    truncation (250 steps); what it does afterwards is not recorded. ``showcase`` keeps the
    time series of that scenario; ``progress`` is the label of a progress bar.
    """
    from rover_soil_env.envs import RoverSoilDropVectorEnv, Scenarios
    from rover_soil_env.envs.spec import DEFAULT_MAX_EPISODE_STEPS

    from .controllers import PolicyController

    count = len(scenarios)
    venv = RoverSoilDropVectorEnv(num_envs=count, max_episode_steps=DEFAULT_MAX_EPISODE_STEPS, **env_kwargs)
    arrays = Scenarios(*(np.array([getattr(s, f) for s in scenarios]) for f in Scenarios._fields))
    obs, info = venv.reset(seed=0, options={"scenarios": arrays})
    if isinstance(ctl, PolicyController):
        ctl.reset(venv.config)
        copies: list[Controller] = []
    else:
        copies = [make() for _ in range(count)]
        for c in copies:
            c.reset(venv.config)
    done = np.zeros(count, dtype=bool)
    results: list[EpisodeResult | None] = [None] * count
    impact = np.full(count, np.nan)
    peak_acc = np.zeros(count)
    was_sinking = np.zeros(count, dtype=bool)
    keys = ("t", "z_s", "z_us", "soil_force", "stage", "rut_depth")
    trace: dict[str, list] | None = None
    if showcase is not None:
        trace = {k: [info[k][showcase]] for k in keys}
        trace["action"] = [0.0]
    steps: Iterable[int] = range(DEFAULT_MAX_EPISODE_STEPS)
    if progress:
        from tqdm.auto import tqdm

        steps = tqdm(steps, desc=progress, unit="step", leave=False)
    for _ in steps:
        if copies:
            actions = np.stack(
                [c.act(o) if not d else np.zeros(1, dtype=np.float32) for c, o, d in zip(copies, obs, done)]
            )
        else:
            actions = ctl.policy.predict(obs)  # type: ignore[attr-defined]
        obs, _, terminated, truncated, info = venv.step(actions)
        live = ~done
        peak_acc[live] = np.maximum(peak_acc[live], np.abs(obs[live, BODY_ACCELERATION].astype(float)))
        sinking = info["stage"] == "sinkage"
        first_end = live & was_sinking & ~sinking & np.isnan(impact)
        impact[first_end] = info["rut_depth"][first_end]
        was_sinking |= sinking & live
        if trace is not None and showcase is not None and live[showcase]:
            for k in keys:
                trace[k].append(info[k][showcase])
            trace["action"].append(float(np.clip(actions[showcase, 0], -1, 1)))
        ending = live & (terminated | truncated)
        for i in np.nonzero(ending)[0]:
            results[i] = EpisodeResult(
                success=bool(info["pulled_out"][i]),
                time=float(info["t"][i]),
                impact_sinkage=float(impact[i] if not np.isnan(impact[i]) else info["rut_depth"][i]),
                peak_accel=float(peak_acc[i]),
                energy=float(info["actuator_work"][i]),
                final_rut=float(info["rut_depth"][i]),
                buried=bool(info["buried"][i]),
                trace=trace if i == showcase else None,
            )
        done |= ending
        if done.all():
            break
    venv.close()
    assert all(r is not None for r in results), "every episode ends within the time limit"
    return [r for r in results if r is not None]


def summarise(results: list[EpisodeResult]) -> dict[str, float]:
    times = np.array([r.time for r in results if r.success])
    return {
        "success_rate": float(np.mean([r.success for r in results])),
        "time_median_s": float(np.median(times)) if times.size else math.nan,
        "time_p90_s": float(np.percentile(times, 90)) if times.size else math.nan,
        "impact_sinkage_m": float(np.mean([r.impact_sinkage for r in results])),
        "peak_accel_mps2": float(np.mean([r.peak_accel for r in results])),
        "energy_J": float(np.mean([r.energy for r in results])),
        "final_rut_m": float(np.mean([r.final_rut for r in results])),
        "buried": float(np.sum([r.buried for r in results])),
    }


METRICS = (
    ("success_rate", "success", "{:.1%}"),
    ("time_median_s", "t pull-out median [s]", "{:.2f}"),
    ("time_p90_s", "t pull-out p90 [s]", "{:.2f}"),
    ("impact_sinkage_m", "impact sinkage [mm]", "mm"),
    ("peak_accel_mps2", "peak body accel [m/s^2]", "{:.1f}"),
    ("energy_J", "actuator energy [J]", "{:.1f}"),
    ("final_rut_m", "final rut [mm]", "mm"),
)


def _fmt(value: float, fmt: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{1e3 * value:.1f}" if fmt == "mm" else fmt.format(value)


def _ratio(value: float, ref: float) -> str:
    if ref is None or math.isnan(ref) or math.isnan(value) or ref == 0:
        return "-"
    return f"{value / ref:.2f}"


def markdown_table(summary: dict[str, dict[str, float]], descriptions: dict[str, str]) -> str:
    ref = summary.get(REFERENCE, {})
    head = "| controller | " + " | ".join(f"{label} (x ref)" for _, label, _ in METRICS) + " |"
    lines = [head, "|" + "---|" * (len(METRICS) + 1)]
    for name, s in summary.items():
        cells = [f"{_fmt(s[k], f)} ({_ratio(s[k], ref.get(k, math.nan))})" for k, _, f in METRICS]
        lines.append(f"| {descriptions.get(name, name)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def controller_label(spec: str) -> str:
    """Table label of a resolved spec: the classical name, ``ppo (shipped)`` or ``ppo (RUN_DIR name)``."""
    if ":" not in spec:
        return spec
    algo, run_dir = spec.split(":", 1)
    shipped = Path(run_dir).resolve() == (POLICY_DIR / algo).resolve()
    return f"{algo} ({'shipped' if shipped else Path(run_dir).name})"


def resolve_specs(specs: Sequence[str]) -> list[str]:
    out = []
    for spec in specs:
        if spec in ("ppo", "sac"):
            path = POLICY_DIR / spec
            if not (path / "model.zip").is_file():
                raise ConfigError(f"no shipped {spec.upper()} policy in {path}; train one or pass {spec}:RUN_DIR")
            out.append(f"{spec}:{path}")
        else:
            out.append(spec)
    return out


@dataclass
class Evaluation:
    """What :func:`run_evaluation` measured.

    Attributes:
        summary: ``{label: metrics}`` (see :data:`METRICS`), in controller order.
        descriptions: ``{label: description}`` (the controller and its parameters).
        per_scenario: ``{label: [EpisodeResult per scenario]}``.
        traces: ``{label: time series of the showcase scenario}``.
        scenarios: The scenario set.
        seed: Evaluation seed.
        showcase: Index of the scenario kept as time series.
    """

    summary: dict[str, dict[str, float]]
    descriptions: dict[str, str]
    per_scenario: dict[str, list[EpisodeResult]]
    traces: dict[str, dict[str, list]]
    scenarios: list[Scenario]
    seed: int
    showcase: int


def run_evaluation(
    controllers: Sequence[str] = DEFAULT_CONTROLLERS,
    scenarios: int = 200,
    seed: int = 2024,
    project_config: str | Path | None = None,
    showcase: int = 0,
    progress: bool = True,
    trust_pickle: bool = False,
    env_kwargs: dict[str, Any] | None = None,
    soil: Any = None,
) -> Evaluation:
    """Run every controller on the same scenario set; nothing is written.

    ``env_kwargs`` are merged over the project config's; ``soil`` fixes every scenario's soil.
    """
    project = load_project_config(project_config)
    ev_cfg = project.get("evaluation", {})
    env_kwargs = {**ev_cfg.get("env_kwargs", {}), **(env_kwargs or {})}
    params = tuned_controller_params()
    params.update(project.get("controllers", {}))
    scen = scenario_set(scenarios, seed, env_kwargs, soil)
    if not 0 <= showcase < len(scen):
        raise ValueError(f"--showcase must index a scenario in [0, {len(scen) - 1}], got {showcase}")
    result = Evaluation({}, {}, {}, {}, scen, seed, showcase)
    import torch

    torch.set_num_threads(1)  # small MLPs on 200 observations: threads only add overhead
    for spec in resolve_specs(controllers):
        ctl = make_controller(spec, params, trust_pickle=trust_pickle)
        label = controller_label(spec)
        result.descriptions[label] = ctl.describe() if ":" not in spec else label

        def make(spec: str = spec) -> Controller:
            return make_controller(spec, params, trust_pickle=trust_pickle)

        results = run_batch(
            ctl,
            make,
            scen,
            {**env_kwargs, **ctl.env_overrides},
            showcase,
            label if progress else None,
        )
        trace = results[showcase].trace
        assert trace is not None
        result.traces[label] = trace
        result.per_scenario[label] = results
        result.summary[label] = summarise(results)
    return result


def evaluate(
    controllers: Sequence[str] = DEFAULT_CONTROLLERS,
    scenarios: int = 200,
    seed: int = 2024,
    out: str | Path | None = None,
    project_config: str | Path | None = None,
    showcase: int = 0,
    progress: bool = True,
    force: bool = False,
    trust_pickle: bool = False,
    soil: Any = None,
    env_kwargs: dict[str, Any] | None = None,
) -> dict[str, dict[str, float]]:
    """Run the evaluation; returns ``{controller: metrics}`` and writes the files into ``out``.

    ``out`` defaults to a new ``results/eval-<time>`` folder; an existing results or run folder
    is refused unless ``force``. ``env_kwargs`` are merged over the project config's (a sweep
    trial evaluates on its own env setting).
    """
    from .runs import looks_like_run

    out = Path(out) if out is not None else default_out()
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out}: exists and is not a folder")
    if looks_like_run(out) and not force:
        raise ValueError(f"--out {out}: already holds results or a run; pass --force to overwrite its results")
    result = run_evaluation(
        controllers, scenarios, seed, project_config, showcase, progress, trust_pickle, env_kwargs=env_kwargs, soil=soil
    )
    out.mkdir(parents=True, exist_ok=True)
    _write(out, result)
    return result.summary


def default_out() -> Path:
    """A new results folder ``results/eval-<YYYYmmdd-HHMMSS>`` under the current directory."""
    import time

    return Path("results") / f"eval-{time.strftime('%Y%m%d-%H%M%S')}"


def _write(out: Path, result: Evaluation) -> None:
    from .plots import success_vs_soil, timeseries

    summary, per_scenario, scen, seed = result.summary, result.per_scenario, result.scenarios, result.seed
    descriptions, traces, showcase = result.descriptions, result.traces, result.showcase

    table = markdown_table(summary, descriptions)
    (out / "results.md").write_text(
        f"Evaluation on {len(scen)} scenarios (seed {seed}); ratios to {REFERENCE} in parentheses.\n\n{table}\n"
    )
    with (out / "results.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        keys = [k for k, _, _ in METRICS] + ["buried"]
        ref = summary.get(REFERENCE, {})
        w.writerow(["controller", *keys, *[f"{k}_ratio" for k, _, _ in METRICS]])
        for name, s in summary.items():
            ratios = [
                s[k] / ref[k] if ref and ref.get(k) not in (0, None) and not math.isnan(ref[k]) else ""
                for k, _, _ in METRICS
            ]
            w.writerow([name, *[s[k] for k in keys], *ratios])
    title = f"RoverSoilDrop-v0 evaluation, {len(scen)} scenarios, seed {seed}"
    success_vs_soil(
        {name: [r.success for r in res] for name, res in per_scenario.items()},
        scen,
        out / "success_vs_soil.png",
        title=f"Success rate against soil and drop height: {title}",
    )
    pullout = {name: res[showcase].time if res[showcase].success else None for name, res in per_scenario.items()}
    timeseries(traces, scen[showcase], out / "timeseries.png", pullout, title=f"Scenario {showcase} of the {title}")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="rover-soil evaluate",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument(
        "--controllers",
        nargs="+",
        default=list(DEFAULT_CONTROLLERS),
        metavar="NAME",
        help="classical: passive, passive-undamped, pump, capacity-pump; trained: ppo, sac (shipped), "
        "ppo:RUN_DIR, sac:RUN_DIR",
    )
    p.add_argument("--scenarios", type=int, help="number of scenarios (default: project config, else 200)")
    p.add_argument("--seed", type=int, help="evaluation seed (default: project config, else 2024)")
    p.add_argument("--out", help="results folder (default: a new results/eval-<time>)")
    p.add_argument("--force", action="store_true", help="overwrite the results already in --out")
    p.add_argument(
        "--trust-pickle", action="store_true", help="allow pickled files in policy folders (runs their code)"
    )
    p.add_argument("--project-config", help="project config (default: configs/project.yml when present)")
    p.add_argument("--showcase", type=int, default=0, help="index of the scenario plotted as time series")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--soil", help="fix every scenario's soil: a preset name or a soil file (.yml/.json)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    for name in ("scenarios", "seed"):
        value = getattr(args, name)
        if value is not None and value < (1 if name == "scenarios" else 0):
            parser.error(f"--{name} must be >= {1 if name == 'scenarios' else 0}, got {value}")
    out = Path(args.out) if args.out else default_out()
    try:
        ev_cfg = load_project_config(args.project_config).get("evaluation", {})
        evaluate(
            args.controllers,
            args.scenarios if args.scenarios is not None else int(ev_cfg.get("scenarios", 200)),
            args.seed if args.seed is not None else int(ev_cfg.get("seed", 2024)),
            out,
            args.project_config,
            args.showcase,
            progress=not args.no_progress,
            force=args.force,
            trust_pickle=args.trust_pickle,
            soil=args.soil,
        )
    except (ConfigError, ValueError) as exc:
        raise SystemExit(f"error: {exc}") from None
    print((out / "results.md").read_text())
    print(f"written to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
