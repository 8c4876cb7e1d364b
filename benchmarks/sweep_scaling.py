"""Scaling of ``rover-soil sweep`` with the CPUs given to Ray: the same study with 1, then 2 CPUs.

    python -m benchmarks.sweep_scaling [--seeds 4] [--timesteps 20000] [--cpus 1 2] [--out DIR]

Each run is a fresh ``rover-soil sweep`` process (its own embedded Ray instance, ``--cpus N``)
on one generated study: PPO (``configs/ppo.yml`` on 8 native envs) with ``--seeds`` seeds of
``--timesteps`` steps, one CPU per trial, held-out evaluation on 50 scenarios, no baselines
and no report. Prints, per CPU count, the study's wall time [s] (from the process start: Ray's
start-up included) and trials per hour, then the wall-time ratio of the first count to each other.
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def study_file(folder: Path, seeds: int, timesteps: int) -> Path:
    """The generated sweep file of the measurement."""
    doc = {
        "name": "scaling",
        "seeds": seeds,
        "algorithms": {
            "ppo": {
                "config": "ppo",
                "timesteps": timesteps,
                "eval_freq": max(timesteps // 2, 1),
                "hyperparameters": {"n_envs": 8, "n_steps": 256, "batch_size": 512},
            }
        },
        "resources": {"cpus_per_trial": 1},
        "failure": {"max_failures": 0},
        "evaluation": {"episodes": 20, "scenarios": 50, "seed": 2024, "baselines": []},
    }
    path = folder / "scaling.yml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def measure(config: Path, out: Path, cpus: int) -> tuple[float, int]:
    """Wall time [s] of one ``rover-soil sweep --cpus cpus`` and its number of finished trials."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "agents.studies.sweep", "--config", str(config), "--out", str(out), "--cpus", str(cpus)]
        + ["--no-report"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"sweep with --cpus {cpus} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    rows = list(csv.DictReader((out / "results.csv").open()))
    return wall, sum(r["status"] == "TERMINATED" for r in rows)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.sweep_scaling", description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=4, help="trials of the study (>= 1)")
    p.add_argument("--timesteps", type=int, default=20_000, help="training timesteps per trial (>= 512)")
    p.add_argument("--cpus", type=int, nargs="+", default=[1, 2], help="CPU counts given to Ray, in order")
    p.add_argument("--out", default="results/sweep_scaling", help="folder of the studies")
    args = p.parse_args(argv)
    if args.seeds < 1 or args.timesteps < 512 or any(c < 1 for c in args.cpus):
        p.error("--seeds >= 1, --timesteps >= 512 and every --cpus >= 1 are required")
    out = Path(args.out) / time.strftime("%Y%m%d-%H%M%S")
    out.mkdir(parents=True)
    config = study_file(out, args.seeds, args.timesteps)
    walls = {}
    for cpus in args.cpus:
        print(f"sweep: {args.seeds} trials x {args.timesteps} steps, Ray with {cpus} CPU(s) ...", flush=True)
        wall, done = measure(config, out / f"cpus{cpus}", cpus)
        walls[cpus] = wall
        print(
            f"  {cpus} CPU(s): {wall:.1f} s wall, {done} trials, {3600 * done / wall:.0f} trials per hour", flush=True
        )
    first = args.cpus[0]
    for cpus in args.cpus[1:]:
        print(f"wall time {first} CPU(s) / {cpus} CPU(s): {walls[first] / walls[cpus]:.2f}")
    print(f"studies in {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
