"""The hard tier's range study: zero force, the passive undamped rover and the oracle per range set.

Usage::

    python scripts/hard_tier_ranges.py [--scenarios 100] [--seed 2024]

Each row draws ``--scenarios`` scenarios of the evaluation stream with the hard tier's sampler
(:func:`rover_soil_env.envs.hard.sample_variants`) under the ranges of the row (the others as
:class:`~rover_soil_env.envs.hard.HardRanges`), plays zero force and the passive undamped rover,
and plans the oracle (:func:`agents.control.oracle.plan_scenarios`, default settings, every
core). It printed the table of docs/environment.md ("Thresholds"): about 1 to 2 minutes per row
on 2 cores. A long job: not part of the tests.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from agents.control.oracle import OracleSettings, plan_scenarios
from agents.control.rollout import open_loop, play
from agents.control.scenarios import EVALUATION_STREAM
from rover_soil_env.envs.config import EnvConfig, Scenarios, sample_scenarios
from rover_soil_env.envs.hard import HardRanges, hard_config, sample_variants, variant_rows

ROWS: list[dict[str, Any]] = [
    {"k2_range": (1.3e5, 8e6), "n_range": (0.4, 1.2), "force_limit_range": (150, 250), "energy_budget_range": (10, 40)},
    {"k2_range": (1.3e5, 6e5), "n_range": (0.6, 1.3), "force_limit_range": (150, 250), "energy_budget_range": (10, 40)},
    {"k2_range": (1.3e5, 6e5), "n_range": (0.6, 1.3), "force_limit_range": (250, 400), "energy_budget_range": (20, 60)},
    {},  # the shipped HardRanges
]


def hard_set(count: int, seed: int, ranges: HardRanges) -> Scenarios:
    """The scenarios of :func:`agents.control.scenarios.scenario_set` for the hard tier, under ``ranges``."""
    cfg = hard_config(ranges)
    rng = np.random.default_rng([seed, EVALUATION_STREAM])
    drawn = Scenarios(*(np.asarray(x, dtype=float) for x in sample_scenarios(rng, count, cfg)[:4]))
    return drawn._replace(variant=variant_rows(sample_variants(rng, count, ranges, cfg.rover)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenarios", type=int, default=100)
    parser.add_argument("--seed", type=int, default=2024)
    args = parser.parse_args()
    cfg = EnvConfig()
    print("| ranges | zero force | passive undamped | oracle | oracle wall [s] |\n|---|---|---|---|---|")
    for changes in ROWS:
        scen = hard_set(args.scenarios, args.seed, HardRanges(**changes))
        zero = play(cfg, scen, open_loop(np.zeros((args.scenarios, 1)))).outcome.success.mean()
        undamped = play(cfg, scen, open_loop(np.zeros((args.scenarios, 1))), damping_ratio=0.0).outcome.success.mean()
        start = time.perf_counter()
        plans = plan_scenarios(scen, {}, OracleSettings())
        oracle = np.mean([p.outcome["success"] for p in plans])
        label = ", ".join(f"{k} {v}" for k, v in changes.items()) or "shipped HardRanges"
        print(f"| {label} | {zero:.0%} | {undamped:.0%} | {oracle:.0%} | {time.perf_counter() - start:.0f} |")


if __name__ == "__main__":
    main()
