"""Before and after in one run: this source tree against an earlier one, measured alternately.

    python -m benchmarks.baseline BASELINE_TREE [--rounds 5] [--envs 4096] [--periods 250]
    python -m benchmarks.run --baseline BASELINE_TREE ...   (section 8)

``BASELINE_TREE`` is a source tree of an earlier version (for example ``git worktree add
--detach ../before <commit>``). Each round runs one probe process on the baseline
(``PYTHONPATH=BASELINE_TREE``) and one on this tree, one after the other, so both see the same
machine; the table gives the medians over the rounds and the median of the per-round ratios
(after / before). The probe uses only API that both trees have: ``RoverBatch`` (one thread) on
``sample_scenarios`` of the default ``EnvConfig``, random actions, rovers reset when their
episode ends. It times the whole batch per control period (the env-step rate) and, in a second
pass over the same seed, each group of rovers by the stage it starts the period in (as
``scripts/stage_cost.py``), with CPU time of the process. Then it times the vector env through
``gym.make_vec`` at the same size on one thread and on every thread (wall time, as
``benchmarks.run`` section 2), and last the single env through ``gym.make`` (default wrappers,
random actions, autoreset) next to ``Pendulum-v1`` in the same process.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

THIS_TREE = Path(__file__).resolve().parents[1]

PROBE = r"""
import json, sys, time
import numpy as np
from rover_soil_env.envs import EnvConfig, RoverBatch, sample_scenarios
from rover_soil_env.kernel import STAGE_NAMES

envs, periods = int(sys.argv[1]), int(sys.argv[2])
cfg = EnvConfig()


def start(seed):
    rng = np.random.default_rng(seed)
    batch = RoverBatch(cfg, envs, num_threads=1)
    batch.reset(np.arange(envs), *sample_scenarios(rng, envs, cfg))
    return rng, batch


def renew(rng, batch, done):
    idx = np.nonzero(done)[0]
    if idx.size:
        batch.reset(idx, *sample_scenarios(rng, idx.size, cfg))


rng, batch = start(1)
batch.step(rng.uniform(-1, 1, envs), np.ones(envs, dtype=np.bool_))  # compile or load the cache
rng, batch = start(0)
every = np.ones(envs, dtype=np.bool_)
cpu = 0.0
for _ in range(periods):
    actions = rng.uniform(-1, 1, envs)
    t0 = time.process_time()
    batch.step(actions, every)
    cpu += time.process_time() - t0
    renew(rng, batch, batch.terminated())
out = {"env_steps_per_s": envs * periods / cpu}
rng, batch = start(0)
n = len(STAGE_NAMES)
t, count, rke = np.zeros(n), np.zeros(n), np.zeros(n)
counted = hasattr(batch, "rk_evaluation_count")
for _ in range(periods):
    actions = rng.uniform(-1, 1, envs)
    stage = batch.stage_index()
    rke0 = batch.rk_evaluation_count() if counted else None
    done = np.zeros(envs, dtype=np.bool_)
    for s in range(n):
        mask = stage == s
        if mask.any():
            t0 = time.process_time()
            batch.step(actions, mask)
            t[s] += time.process_time() - t0
            count[s] += mask.sum()
            if counted:
                rke[s] += (batch.rk_evaluation_count() - rke0)[mask].sum()
            done |= mask & batch.terminated()
    renew(rng, batch, done)
for s in range(n):
    out[f"us_{STAGE_NAMES[s]}"] = 1e6 * t[s] / max(count[s], 1)
    out[f"share_{STAGE_NAMES[s]}"] = count[s] / count.sum()
    if counted:
        out[f"rk_computed_{STAGE_NAMES[s]}"] = rke[s] / max(count[s], 1)
out["us_overall"] = 1e6 * t.sum() / count.sum()
if counted:
    out["rk_computed_overall"] = rke.sum() / count.sum()

import gymnasium as gym
import rover_soil_env  # noqa: F401  (registers the env)
from rover_soil_env.envs.spec import ENV_ID


def single_env_rate(env_id, steps=20000):
    env = gym.make(env_id)
    env.reset(seed=0)
    env.action_space.seed(0)
    acts = [env.action_space.sample() for _ in range(steps)]
    for a in acts[:1000]:  # warm-up
        if any(env.step(a)[2:4]):
            env.reset()
    t0 = time.process_time()
    for a in acts:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps / (time.process_time() - t0)


def vector_env_rate(threads, steps=250):
    # gym.make_vec at `envs` envs, random actions, wall time (as benchmarks.run, section 2)
    venv = gym.make_vec(ENV_ID, num_envs=envs, num_threads=threads)
    venv.reset(seed=0)
    venv.action_space.seed(0)
    acts = [venv.action_space.sample() for _ in range(16)]
    for k in range(20):  # warm-up
        venv.step(acts[k % 16])
    t0 = time.perf_counter()
    for k in range(steps):
        venv.step(acts[k % 16])
    rate = steps * envs / (time.perf_counter() - t0)
    venv.close()
    return rate


from rover_soil_env.kernel import available_threads

out["vector_1_thread"] = vector_env_rate(1)
out["vector_every_thread"] = vector_env_rate(available_threads())
out["single_steps_per_s"] = single_env_rate(ENV_ID)
out["pendulum_steps_per_s"] = single_env_rate("Pendulum-v1")
out["single_over_pendulum"] = out["single_steps_per_s"] / out["pendulum_steps_per_s"]
print(json.dumps(out))
"""


def probe(tree: Path, envs: int, periods: int) -> dict[str, float]:
    """One probe process on ``tree``; returns its measurements."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    done = subprocess.run(
        [sys.executable, "-c", PROBE, str(envs), str(periods)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        cwd=str(tree),
    )
    result: dict[str, float] = json.loads(done.stdout.strip().splitlines()[-1])
    return result


def before_after_table(baseline: Path, rounds: int = 5, envs: int = 4096, periods: int = 250) -> str:
    """Markdown table of this tree against ``baseline``, measured alternately over ``rounds``."""
    baseline = Path(baseline).resolve()
    if not (baseline / "rover_soil_env").is_dir():
        raise ValueError(f"baseline {baseline} is not a source tree of rover-soil-env (no rover_soil_env/ in it)")
    runs = []
    for _ in range(rounds):
        runs.append((probe(baseline, envs, periods), probe(THIS_TREE, envs, periods)))
    stages = ("air", "sinkage", "stuck")
    rows = [("batch step, env-steps/s (whole batch)", "env_steps_per_s", "{:,.0f}")]
    rows += [("batch step, us per env-step (split by stage)", "us_overall", "{:.3f}")]
    rows += [(f"us per env-step, rovers starting the period in {s}", f"us_{s}", "{:.3f}") for s in stages]
    rows += [(f"Runge-Kutta steps computed per env-step, {s}", f"rk_computed_{s}", "{:.3f}") for s in stages]
    rows += [("Runge-Kutta steps computed per env-step, overall", "rk_computed_overall", "{:.3f}")]
    rows += [(f"vector env (gym.make_vec, {envs} envs), 1 thread, env-steps/s", "vector_1_thread", "{:,.0f}")]
    rows += [(f"vector env (gym.make_vec, {envs} envs), every thread, env-steps/s", "vector_every_thread", "{:,.0f}")]
    rows += [("single env (gym.make, random actions), steps/s", "single_steps_per_s", "{:,.0f}")]
    rows += [("Pendulum-v1 (gym.make) in the same probe, steps/s", "pendulum_steps_per_s", "{:,.0f}")]
    rows += [("single env / Pendulum-v1", "single_over_pendulum", "{:.2f}")]
    lines = [
        f"{envs} rovers (one thread), {periods} control periods of random actions, {rounds} rounds alternating "
        f"baseline and this tree; CPU time of each probe process (the vector env rows: wall time). Baseline: `{baseline}`; load average "
        f"{os.getloadavg()[0]:.2f} at the end.",
        "",
        "| quantity | before (median) | after (median) | after / before (median of the rounds) |",
        "|---|---|---|---|",
    ]
    for label, key, fmt in rows:
        after = [a[key] for _, a in runs if key in a]
        before = [b[key] for b, _ in runs if key in b]
        ratio = [a[key] / b[key] for b, a in runs if key in a and key in b and b[key] > 0]
        cell_b = fmt.format(statistics.median(before)) if before else "not counted"
        cell_a = fmt.format(statistics.median(after)) if after else "not counted"
        cell_r = f"{statistics.median(ratio):.3f}" if ratio else "-"
        lines.append(f"| {label} | {cell_b} | {cell_a} | {cell_r} |")
    share = " / ".join(f"{s} {statistics.median(a[f'share_{s}'] for _, a in runs):.3f}" for s in stages)
    lines += ["", f"Share of env-steps by the stage at the start of the period (this tree): {share}."]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("baseline", type=Path, help="source tree of the earlier version")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--envs", type=int, default=4096)
    p.add_argument("--periods", type=int, default=250)
    a = p.parse_args(argv)
    print(before_after_table(a.baseline, a.rounds, a.envs, a.periods))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
