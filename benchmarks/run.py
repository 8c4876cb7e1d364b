"""Speed and accuracy benchmarks, measured side by side in one process and one run.

    python -m benchmarks.run [--quick] [--out benchmarks/results.md] [--training-run ppo=DIR sac=DIR]
    rover-soil benchmark ...

Prints Markdown tables and writes them to ``--out`` (docs/performance.md includes that file); a progress
line per section goes to stderr (the suite runs for minutes):

1. single env steps/s of RoverSoilDrop-v0 (random actions, autoreset) next to Pendulum-v1 and
   CartPole-v1, with ratios;
2. the native vector env at num_envs 1, 64, 1024, 4096 with one thread and with every thread
   (full episodes of random actions), next to CartPoleVectorEnv;
3. accuracy at the default step settings: peak sinkage and stage-change (pull-out) times
   against solve_ivp (DOP853, rtol 1e-10, events) on 50 seeded scenarios, and time per
   simulated second;
4. SB3 PPO training throughput (fps) on RoverSoilDrop-v0 for each ``rover-soil train
   --vec-env`` choice (native adapter, DummyVecEnv, SubprocVecEnv) next to Pendulum-v1 with
   the same PPO settings;
5. cost of the physics per step as n and the drop height vary (events and Runge-Kutta steps
   per control period);
6. time to 90 % (and 93 %) eval success of PPO and SAC, read from training runs of
   ``rover-soil train`` given with ``--training-run algo=DIR`` (the EvalCallback curve in the
   run's TensorBoard log, timed from ``DIR.start`` when the launcher wrote the command's start
   time there, else from the first log event), with the command that made each run;
7. the main job, ``rover-soil evaluate`` on its defaults in fresh processes
   (:mod:`benchmarks.main_job`);
8. (``--baseline TREE``) the batch step and the single env of this tree against an earlier source tree, measured
   alternately in one run (:mod:`benchmarks.baseline`).

Every rate is the median of several repeats after a warm-up; timings share the machine with
whatever else runs, so read the ratios, not the bare numbers.
"""

from __future__ import annotations

import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import gymnasium as gym
import numpy as np

import rover_soil_env  # noqa: F401
from benchmarks.baseline import before_after_table
from benchmarks.main_job import main_job_table
from rover_soil_env import kernel
from rover_soil_env.dynamics import simulate
from rover_soil_env.envs import ENV_ID, EnvConfig, RoverBatch, sample_scenarios
from rover_soil_env.soil import SoilParameters
from rover_soil_env.validation.reference import simulate_reference


def _median_rate(fn: Callable[[], float], repeats: int) -> float:
    """Median of ``fn()`` (a rate) over ``repeats`` runs after one warm-up run."""
    fn()
    return statistics.median(fn() for _ in range(repeats))


def single_env_rate(env_id: str, steps: int, seed: int = 0, **kwargs) -> float:
    env = gym.make(env_id, **kwargs)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    start = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - start)


def vector_env_rate(make: Callable[[], gym.vector.VectorEnv], steps: int, seed: int = 0) -> float:
    venv = make()
    venv.reset(seed=seed)
    venv.action_space.seed(seed)
    actions = [venv.action_space.sample() for _ in range(min(steps, 16))]
    start = time.perf_counter()
    for k in range(steps):
        venv.step(actions[k % len(actions)])
    rate = steps * venv.num_envs / (time.perf_counter() - start)
    venv.close()
    return rate


def table_single(repeats: int, steps: int) -> str:
    """Steps/s of each env, the repeats interleaved (env after env in every round), so that a slow
    spell of the machine falls on all of them; the ratio column is the median of the per-round ratios."""
    names = (ENV_ID, "Pendulum-v1", "CartPole-v1")
    for name in names:  # warm-up (and numba's cache)
        single_env_rate(name, steps // 10)
    rounds = [{name: single_env_rate(name, steps) for name in names} for _ in range(repeats)]
    lines = [
        f"Random actions through `gym.make` (default wrappers), autoreset; {repeats} rounds, each env once per round.",
        "",
        "| env | steps/s (median) | RoverSoilDrop-v0 / this (median of the rounds) |",
        "|---|---|---|",
    ]
    for name in names:
        rate = statistics.median(r[name] for r in rounds)
        ratio = statistics.median(r[ENV_ID] / r[name] for r in rounds)
        lines.append(f"| {name} | {rate:,.0f} | {ratio:.2f} |")
    return "\n".join(lines)


def progress(message: str) -> None:
    """One progress line on stderr (the tables go to stdout)."""
    print(f"[benchmark {time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


def table_vector(repeats: int, sizes: Sequence[int]) -> str:
    from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

    threads = kernel.available_threads()
    lines = [
        f"Random actions, at least one full episode (250 steps, 5 s: fall, impact, stuck) per repeat; "
        f"RoverSoilDrop-v0 with `num_threads=1` and `num_threads={threads}` (every core).",
        "",
        f"| num_envs | 1 thread env-steps/s | {threads} threads env-steps/s | scaling | "
        f"CartPoleVectorEnv env-steps/s | ratio, 1 thread | ratio, {threads} threads |",
        "|---|---|---|---|---|---|---|",
    ]
    for n in sizes:
        steps = max(250, 200_000 // n)
        one = _median_rate(
            lambda n=n, s=steps: vector_env_rate(lambda: gym.make_vec(ENV_ID, num_envs=n, num_threads=1), s), repeats
        )
        every = _median_rate(
            lambda n=n, s=steps: vector_env_rate(lambda: gym.make_vec(ENV_ID, num_envs=n, num_threads=threads), s),
            repeats,
        )
        cart = _median_rate(lambda n=n, s=steps: vector_env_rate(lambda: CartPoleVectorEnv(num_envs=n), s), repeats)
        lines.append(
            f"| {n} | {one:,.0f} | {every:,.0f} | {every / one:.2f} | {cart:,.0f} | {one / cart:.2f} | {every / cart:.2f} |"
        )
    return "\n".join(lines)


def table_accuracy(scenarios: int, seed: int = 0) -> str:
    """The env's step settings (RoverBatch kernel tolerances) against solve_ivp."""
    cfg = EnvConfig()
    rng = np.random.default_rng([seed, 0xACC])
    n, k1, k2, h = sample_scenarios(rng, scenarios, cfg)[:4]
    rover = cfg.rover
    batch = RoverBatch(cfg, 1)
    rtol = batch.rtol
    peak_err, time_err, n_events, cost, mismatched = [], [], 0, [], 0
    duration = 2.0
    simulate(rover, SoilParameters(n=0.8, k1=1e4, k2=1e6), drop_height=0.2, duration=0.5, rtol=rtol)  # compile
    for i in range(scenarios):
        soil = SoilParameters(n=float(n[i]), k1=float(k1[i]), k2=float(k2[i]))
        start = time.perf_counter()
        traj = simulate(
            rover, soil, drop_height=float(h[i]), duration=duration, output_dt=cfg.control_period, rtol=rtol
        )
        cost.append((time.perf_counter() - start) / duration)
        ref = simulate_reference(rover, soil, drop_height=float(h[i]), duration=duration)
        if [e[1:] for e in traj.events] != [e[1:] for e in ref.events]:
            mismatched += 1
        peak_err.append(abs(traj.peak_sinkage / ref.peak_sinkage - 1))
        for a, b in zip(traj.events, ref.events):
            time_err.append(abs(a[0] - b[0]))
        n_events += len(ref.events)
    lines = [
        f"{scenarios} scenarios of the default distribution, passive rover (damping 0.3), 2 s each, "
        f"kernel rtol {rtol:g}, output every control period ({cfg.control_period} s).",
        "",
        "| quantity | max | median |",
        "|---|---|---|",
        f"| peak sinkage, relative error | {max(peak_err):.1e} | {statistics.median(peak_err):.1e} |",
        f"| stage-change times ({n_events} events), error [s] | {max(time_err):.1e} | {statistics.median(time_err):.1e} |",
        f"| CPU time per simulated second [s] | {max(cost):.4f} | {statistics.median(cost):.4f} |",
        "",
        f"Scenarios whose stage sequence differs from the reference: {mismatched}.",
    ]
    return "\n".join(lines)


def ppo_fps(make_env: Callable[[], object], timesteps: int, seed: int = 0) -> float:
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    env = make_env()
    model = PPO("MlpPolicy", env, n_steps=128, batch_size=512, n_epochs=4, seed=seed, device="cpu", verbose=0)
    model.learn(total_timesteps=2048)  # warm-up
    start = time.perf_counter()
    model.learn(total_timesteps=timesteps, reset_num_timesteps=False)
    fps = timesteps / (time.perf_counter() - start)
    env.close()
    return fps


def table_ppo(timesteps: int, n_envs: int = 16, repeats: int = 1) -> str:
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from agents.training.vec_envs import make_envs

    subproc = {"vec_env_cls": SubprocVecEnv, "vec_env_kwargs": {"start_method": "forkserver"}}
    cases = {
        f"Pendulum-v1, make_vec_env (DummyVecEnv, {n_envs} envs)": lambda: make_vec_env(
            "Pendulum-v1", n_envs=n_envs, seed=0
        ),
        f"Pendulum-v1, make_vec_env (SubprocVecEnv, {n_envs} envs)": lambda: make_vec_env(
            "Pendulum-v1", n_envs=n_envs, seed=0, **subproc
        ),
        f"RoverSoilDrop-v0, `--vec-env native` (adapter, {n_envs} envs)": lambda: make_envs(
            n_envs, 0, {}, vec_env="native"
        ),
        f"RoverSoilDrop-v0, `--vec-env dummy` (DummyVecEnv, {n_envs} envs)": lambda: make_envs(
            n_envs, 0, {}, vec_env="dummy"
        ),
        f"RoverSoilDrop-v0, `--vec-env subproc` (SubprocVecEnv, {n_envs} envs)": lambda: make_envs(
            n_envs, 0, {}, vec_env="subproc"
        ),
    }
    fps = {name: statistics.median(ppo_fps(make, timesteps) for _ in range(repeats)) for name, make in cases.items()}
    ref = next(iter(fps.values()))
    lines = [
        "PPO (MlpPolicy 64x64, n_steps 128, batch 512, 4 epochs, CPU, 1 torch thread), same settings for every env.",
        "",
        "| case | fps | / Pendulum-v1 (DummyVecEnv) |",
        "|---|---|---|",
    ]
    for name, f in fps.items():
        lines.append(f"| {name} | {f:,.0f} | {f / ref:.2f} |")
    return "\n".join(lines)


def table_scaling(num_envs: int = 256, steps: int = 150) -> str:
    """Physics cost per control period across n and drop height, random actions."""
    lines = [
        "Kernel only (RoverBatch.step), random actions, 150 control periods from release, 256 rovers per cell.",
        "",
        "| n | drop [m] | us per env-step | stage+bump events per step | RK steps per step | RK steps computed per step |",
        "|---|---|---|---|---|---|",
    ]
    rng = np.random.default_rng(3)
    for n in (0.5, 0.8, 1.1, 1.6):
        for h in (0.05, 0.2, 0.5):
            cfg = EnvConfig(n_range=(0.2, 2.0))
            batch = RoverBatch(cfg, num_envs)
            idx = np.arange(num_envs)
            k1 = np.full(num_envs, 1e4)
            k2 = np.full(num_envs, 2e6)
            batch.reset(idx, np.full(num_envs, n), k1, k2, np.full(num_envs, h))
            active = np.ones(num_envs, dtype=np.bool_)
            actions = rng.uniform(-1, 1, size=(steps, num_envs))
            batch.step(actions[0], active)  # compile / warm
            batch.reset(idx, np.full(num_envs, n), k1, k2, np.full(num_envs, h))
            start = time.perf_counter()
            for k in range(steps):
                batch.step(actions[k], active)
            us = 1e6 * (time.perf_counter() - start) / (steps * num_envs)
            events = batch.event_count().sum() / (steps * num_envs)
            rk = batch.rk_step_count().sum() / (steps * num_envs)
            computed = batch.rk_evaluation_count().sum() / (steps * num_envs)
            lines.append(f"| {n:g} | {h:g} | {us:.2f} | {events:.3f} | {rk:.2f} | {computed:.2f} |")
    return "\n".join(lines)


def eval_curve(run: Path) -> tuple[float, list[tuple[float, int, float]]]:
    """``(start, [(wall time [s since the epoch], timesteps, eval success rate)])`` of a training run.

    The curve is the EvalCallback's ``eval/success_rate`` in the run's TensorBoard log; ``start``
    is the command's start read from ``<run>.start`` (written by the launcher) when present,
    else the first event of the log.
    """
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    points: list[tuple[float, int, float]] = []
    first = float("inf")
    for path in sorted(run.glob("tb/*/events*")):
        acc = EventAccumulator(str(path))
        acc.Reload()
        first = min(first, acc.FirstEventTimestamp())
        if "eval/success_rate" in acc.Tags()["scalars"]:
            points += [(e.wall_time, int(e.step), float(e.value)) for e in acc.Scalars("eval/success_rate")]
    marker = run.parent / f"{run.name}.start"
    start = float(marker.read_text().split()[0]) if marker.is_file() else first
    return start, sorted(points)


#: The held-out set of ``rover-soil evaluate --suspension damped`` on its defaults: scenarios, seed.
HELD_OUT = (200, 2024)


def held_out_rate(act: Callable[[np.ndarray], np.ndarray]) -> float:
    """Success of ``act`` (observations (N, n_obs) -> actions (N,)) on :data:`HELD_OUT` with the
    default env (damping 0.3)."""
    from agents.control.rollout import batched, play
    from agents.control.scenarios import scenario_set

    return float(np.mean(play(EnvConfig(), scenario_set(*HELD_OUT), batched(act)).outcome.success))


def held_out_success(run: Path) -> float:
    """Success of the run's final policy on :data:`HELD_OUT`, deterministic, through the same loader
    as the evaluation."""
    from agents.training.loading import read_run_config
    from agents.training.policies import make_controller

    ctl = make_controller(f"{read_run_config(run)['algo']}:{run}")
    ctl.reset(EnvConfig())
    return held_out_rate(lambda obs: ctl.act_batch(obs).reshape(-1))


def table_training(runs: dict[str, Path], levels: Sequence[float] = (0.90, 0.93)) -> str:
    """Time to ``levels`` eval success for each ``label -> run folder``, the final policy's held-out
    success, and the run's command and wall time."""
    head = " | ".join(f"time to {100 * lv:.0f} % [s] (steps)" for lv in levels)
    lines = [
        "Read from `rover-soil train` runs: wall time from the command's start to the first evaluation "
        "(EvalCallback, deterministic policy, 50 episodes of the training distribution) at or above the level; "
        "held-out: the final policy on the 200 scenarios of `rover-soil evaluate --suspension damped` "
        "(seed 2024; the oracle solves 94.0 %).",
        "",
        f"| run | {head} | final eval success | held-out success | run wall time [s] | command |",
        "|---|" + "---|" * len(levels) + "---|---|---|---|",
    ]
    for algo, run in runs.items():
        start, points = eval_curve(run)
        cells = []
        for lv in levels:
            hit = next(((t - start, step) for t, step, v in points if v >= lv - 1e-9), None)
            cells.append(f"{hit[0]:.0f} ({hit[1]:,})" if hit else "not reached")
        final = f"{100 * points[-1][2]:.0f} %" if points else "-"
        log = run.parent / f"{run.name}.log"
        command, wall = "-", "-"
        if log.is_file():
            for line in log.read_text().splitlines():
                if line.startswith("CMD: "):
                    command = f"`{line[5:]}`"
                if line.startswith("END: ") and "WALL: " in line:
                    wall = line.split("WALL: ")[1].split()[0]
        held_out = f"{100 * held_out_success(run):.1f} %"
        lines.append(f"| {algo} | {' | '.join(cells)} | {final} | {held_out} | {wall} | {command} |")
    return "\n".join(lines)


def run(quick: bool = False, training_runs: dict[str, Path] | None = None, baseline: Path | None = None) -> str:
    repeats = 3 if quick else 5
    sections: list[tuple[str, Callable[[], str]]] = [
        ("1. Single environment", lambda: table_single(repeats, 5_000 if quick else 20_000)),
        ("2. Native vector environment", lambda: table_vector(repeats, (1, 64, 1024, 4096))),
        ("3. Accuracy at the default step settings", lambda: table_accuracy(10 if quick else 50)),
        (
            "4. SB3 PPO training throughput",
            lambda: table_ppo(4096 if quick else 16_384, repeats=1 if quick else 3),
        ),
        ("5. Physics cost across soils and drop heights", table_scaling),
        ("7. The main job: rover-soil evaluate on defaults", lambda: main_job_table(1 if quick else 3, 1)),
    ]
    if training_runs:
        sections.append(("6. Time to success in training", lambda: table_training(training_runs)))
    if baseline is not None:
        sections.append(
            (
                "8. Before and after: the batch step and the single env against a baseline tree",
                lambda: before_after_table(baseline, 3 if quick else 5),
            )
        )
    parts = [
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, numpy {np.__version__}, gymnasium {gym.__version__}; "
        f"kernel compiled with numba: {kernel.JIT_ENABLED}; run {time.strftime('%Y-%m-%d')}, "
        f"load average at the start {os.getloadavg()[0]:.2f}.",
    ]
    for k, (title, make) in enumerate(sections, 1):
        progress(f"section {k}/{len(sections)}: {title} ...")
        start = time.perf_counter()
        parts += [f"\n### {title}\n", make()]
        progress(f"section {k}/{len(sections)} done in {time.perf_counter() - start:.0f} s")
    parts.append(f"\nLoad average at the end: {os.getloadavg()[0]:.2f}.")
    return "\n".join(parts) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    from agents.commandline import command_parser

    p = command_parser("benchmark", "Speed and accuracy benchmarks.")
    p.add_argument("--quick", action="store_true", help="fewer repeats and scenarios")
    p.add_argument(
        "--out", default="results/benchmark.md", help="Markdown file (the docs' copy is benchmarks/results.md)"
    )
    p.add_argument(
        "--training-run",
        action="append",
        default=[],
        metavar="ALGO=DIR",
        help="a `rover-soil train` run folder to read the time to 90 %% success from (repeatable)",
    )
    p.add_argument(
        "--baseline",
        type=Path,
        default=None,
        metavar="TREE",
        help="source tree of an earlier version (e.g. a git worktree) to measure against (section 8)",
    )
    args = p.parse_args(argv)
    if args.baseline is not None and not (args.baseline / "rover_soil_env").is_dir():
        p.error(f"--baseline expects a source tree of rover-soil-env, got {args.baseline}")
    runs: dict[str, Path] = {}
    for item in args.training_run:
        algo, sep, folder = item.partition("=")
        if not sep or not Path(folder).is_dir():
            p.error(f"--training-run expects ALGO=DIR with an existing DIR, got {item!r}")
        runs[algo] = Path(folder)
    text = run(args.quick, runs, args.baseline)
    print(text)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
