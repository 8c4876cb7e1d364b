"""Cost of the batch step per env-step by the stage a rover starts the control period in.

    python scripts/stage_cost.py [--envs 4096] [--periods 250] [--seed 0]

Random uniform actions on default scenarios, one thread (the serial kernel). Each control
period the active rovers are split by their stage at its start (air, sinkage, stuck) and each
group is stepped in its own call of the kernel, timed; accepted Runge-Kutta steps, Runge-Kutta
steps computed (accepted, rejected and those of event location) and stage/bump events are
counted per group. Prints a Markdown table (us per env-step, share of the time, those counts
per env-step).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from rover_soil_env.envs import EnvConfig, RoverBatch, sample_scenarios
from rover_soil_env.kernel import STAGE_NAMES


def stage_cost(envs: int, periods: int, seed: int) -> str:
    cfg = EnvConfig()
    rng = np.random.default_rng(seed)
    batch = RoverBatch(cfg, envs, num_threads=1)
    idx = np.arange(envs)
    batch.reset(idx, *sample_scenarios(rng, envs, cfg))
    warm = np.ones(envs, dtype=np.bool_)
    batch.step(rng.uniform(-1, 1, envs), warm)  # compile / warm
    batch.reset(idx, *sample_scenarios(rng, envs, cfg))
    n = len(STAGE_NAMES)
    t, count, rk, rke, ev = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    for _ in range(periods):
        actions = rng.uniform(-1, 1, envs)
        stage = batch.stage_index()
        rk0, rke0, ev0 = batch.rk_step_count(), batch.rk_evaluation_count(), batch.event_count()
        done = np.zeros(envs, dtype=np.bool_)
        for s in range(n):
            mask = stage == s
            if not mask.any():
                continue
            start = time.perf_counter()
            batch.step(actions, mask)
            t[s] += time.perf_counter() - start
            count[s] += mask.sum()
            rk[s] += (batch.rk_step_count() - rk0)[mask].sum()
            rke[s] += (batch.rk_evaluation_count() - rke0)[mask].sum()
            ev[s] += (batch.event_count() - ev0)[mask].sum()
            done |= mask & batch.terminated()
        if done.any():
            d = np.nonzero(done)[0]
            batch.reset(d, *sample_scenarios(rng, d.size, cfg))
    total = t.sum()
    lines = [
        f"{envs} rovers, {periods} control periods of random actions, 1 thread; "
        f"{1e6 * total / count.sum():.3f} us per env-step overall; "
        f"{rke.sum() / count.sum():.3f} Runge-Kutta steps computed per env-step.",
        "",
        "| stage at the start of the period | share of env-steps | us per env-step | share of time | "
        "RK steps per env-step | RK steps computed per env-step | events per env-step |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in range(n):
        if count[s]:
            lines.append(
                f"| {STAGE_NAMES[s]} | {count[s] / count.sum():.3f} | {1e6 * t[s] / count[s]:.3f} | "
                f"{t[s] / total:.3f} | {rk[s] / count[s]:.3f} | {rke[s] / count[s]:.3f} | {ev[s] / count[s]:.3f} |"
            )
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", type=int, default=4096)
    p.add_argument("--periods", type=int, default=250)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    print(stage_cost(a.envs, a.periods, a.seed))


if __name__ == "__main__":
    main()
