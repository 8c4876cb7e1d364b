"""Cold compile time of the kernel: a fresh numba cache, then the serial vector step, the single env
and the parallel vector step, each timed to its first results.

    python -m benchmarks.compile_time [--baseline TREE]

Each tree is timed in a fresh process with an empty ``NUMBA_CACHE_DIR`` of its own (the imports
are part of the first figure). Compilation happens once per machine and numba version; every
later process loads the cache.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

THIS_TREE = Path(__file__).resolve().parents[1]

PROBE = r"""
import json, time
t0 = time.perf_counter()
import gymnasium as gym
import rover_soil_env
from rover_soil_env.envs.spec import ENV_ID


def first_steps(env, steps):
    env.reset(seed=0)
    for _ in range(steps):
        env.step(env.action_space.sample())
    return time.perf_counter()


t1 = first_steps(gym.make_vec(ENV_ID, num_envs=64, num_threads=1), 50)
t2 = first_steps(gym.make(ENV_ID), 50)
t3 = first_steps(gym.make_vec(ENV_ID, num_envs=512, num_threads=2), 5)
print(json.dumps({"serial": t1 - t0, "single": t2 - t1, "parallel": t3 - t2, "total": t3 - t0}))
"""


def compile_times(tree: Path) -> dict[str, float]:
    """Seconds to the first results of each step in a fresh process on ``tree`` with an empty cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=cache)
        done = subprocess.run(
            [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True, cwd=cache
        )
    result: dict[str, float] = json.loads(done.stdout.strip().splitlines()[-1])
    return result


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--baseline", type=Path, help="source tree of an earlier version, timed first")
    args = p.parse_args(argv)
    trees = ([("before", args.baseline.resolve())] if args.baseline else []) + [("this tree", THIS_TREE)]
    print("| tree | serial vector step [s] | single env [s] | parallel vector step [s] | total [s] |")
    print("|---|---|---|---|---|")
    for label, tree in trees:
        t = compile_times(tree)
        print(f"| {label} | {t['serial']:.1f} | {t['single']:.1f} | {t['parallel']:.1f} | {t['total']:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
