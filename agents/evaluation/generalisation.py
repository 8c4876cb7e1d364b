"""The generalisation split, as in Procgen (Cobbe et al. 2020): what a controller trained on a
finite set of levels keeps on scenarios it never saw.

Usage::

    python -m agents.evaluation.generalisation --controllers ppo:RUN_DIR [ppo ...]
        [--levels 500] [--scenarios 200] [--seed 2024]

A controller trained with the env argument ``levels=L`` (``configs/ppo_levels.yml``) played one
of the scenarios 0 to L-1 of the level stream at every reset. Each controller is evaluated, on
the damped setting (damping 0.3, the 200 N actuator), on:

* **train**: levels 0 to ``min(L, scenarios) - 1``, the scenarios it trained on;
* **(a) unseen**: the default evaluation set (``scenarios`` scenarios of seed ``seed``), the same
  ranges, never a training level (another stream);
* **(b) soil families**: each literature preset and the measured ``cmu_sandbox_sand``, 100
  scenarios each (the out-of-distribution cases' sets and shipped labels), pooled;
* **(c) rover variants**: the unseen set's soils and drops on rovers it never trained on: the
  hard tier's masses, spring, strokes and force limit (:func:`rover_soil_env.envs.hard.sample_variants`),
  with damping 0.3, Mars gravity, an ideal actuator and no noise.

Per set: success and SWC (:mod:`agents.evaluation.scores`; the oracle's labels of each set, shipped
or planned once and cached) with 95 % intervals, and the **generalisation gap** train minus set,
with 95 % intervals of rliable's bootstrap resampling the two sets independently. A positive gap
is what training on finite levels cost there.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from agents.control.scenarios import EVALUATION_STREAM, scenario_set
from agents.control.suspensions import SUSPENSIONS
from agents.evaluation.evaluate import run_evaluation
from agents.evaluation.labels import SHIPPED_LABELS, Recipe
from agents.evaluation.ood import case_slug
from agents.evaluation.results import ORACLE, Evaluation
from agents.evaluation.scores import BOOTSTRAP_RESAMPLES, interval_estimates
from rover_soil_env.envs.config import EnvConfig, level_scenarios
from rover_soil_env.envs.hard import HardRanges, sample_variants, variant_rows
from rover_soil_env.envs.spec import ENV_ID
from rover_soil_env.soil import SOIL_PRESETS

#: The sets in table order: (key, title).
SETS = (
    ("train", "train levels"),
    ("unseen", "(a) unseen scenarios"),
    ("soils", "(b) soil families"),
    ("rovers", "(c) rover variants"),
)
#: Scenarios per soil family (the out-of-distribution cases' sets).
FAMILY_SCENARIOS = 100
#: The ranges of the rover variants of set (c): the hard tier's rover, the default tier's damping,
#: gravity and ideal actuator.
ROVER_VARIANTS = HardRanges(
    damping_ratio_range=(0.3, 0.3),
    gravity_range=(3.71, 3.71),
    actuator_lag_range=(0.0, 0.0),
    delay_range=(0, 0),
    energy_budget_range=(math.inf, math.inf),
    force_limit_range=(150.0, 250.0),
)


def _rover_variants(count: int, seed: int) -> tuple[Any, Recipe]:
    env_kwargs = SUSPENSIONS["damped"]
    base = scenario_set(count, seed, env_kwargs)
    rng = np.random.default_rng([int(seed), EVALUATION_STREAM, 0xC])
    rows = variant_rows(sample_variants(rng, count, ROVER_VARIANTS, EnvConfig(**env_kwargs).rover))
    return base._replace(variant=rows), Recipe(f"{ENV_ID} rover variants", int(seed), int(count))


def _train_levels(levels: int, count: int) -> tuple[Any, Recipe]:
    cfg = EnvConfig(**SUSPENSIONS["damped"], levels=levels)
    k = min(levels, count)
    return level_scenarios(np.arange(k), cfg), Recipe(f"{ENV_ID} levels", 0, k)


def split_evaluations(
    controllers: Sequence[str], levels: int, scenarios: int = 200, seed: int = 2024, plan_oracle: bool = False
) -> dict[str, list[Evaluation]]:
    """The evaluations of every set (the soil families: one per family), the oracle included.

    The oracle's labels of the train and rover sets ship as ``agents/data/oracle/levels`` and
    ``rovers`` (for 500 levels, 200 scenarios, seed 2024); other sets are planned once and cached,
    or with ``plan_oracle`` written to the package's label folder."""
    names = [*controllers, ORACLE]
    damped = SUSPENSIONS["damped"]
    out: dict[str, list[Evaluation]] = {}
    out["train"] = [
        run_evaluation(
            names, progress=False, given=_train_levels(levels, scenarios), labels_name="levels", save_labels=plan_oracle
        )
    ]
    out["unseen"] = [run_evaluation(names, scenarios, seed, progress=False, suspension="damped")]
    out["soils"] = [
        run_evaluation(
            names,
            FAMILY_SCENARIOS,
            seed,
            progress=False,
            env_kwargs=damped,
            soil=name,
            labels_name=case_slug(f"preset {name}"),
            labels_dir=SHIPPED_LABELS,
        )
        for name in SOIL_PRESETS
    ]
    out["rovers"] = [
        run_evaluation(
            names, progress=False, given=_rover_variants(scenarios, seed), labels_name="rovers", save_labels=plan_oracle
        )
    ]
    return out


def _pooled(evs: list[Evaluation], label: str) -> tuple[np.ndarray, np.ndarray]:
    """Success on every scenario and the SWC term on every feasible one, pooled over ``evs``."""
    success = np.concatenate([[r.success for r in ev.per_scenario[label]] for ev in evs]).astype(float)
    swc = np.concatenate([ev.terms[label]["swc"] for ev in evs]) if all(ev.terms for ev in evs) else np.zeros(0)
    return success, swc


def gap_table(split: dict[str, list[Evaluation]], reps: int = BOOTSTRAP_RESAMPLES) -> tuple[str, list[dict[str, Any]]]:
    """Markdown table and rows: per controller and set, success and SWC with 95 % intervals, and the
    gaps train minus set."""
    labels = list(split["train"][0].per_scenario)
    rows: list[dict[str, Any]] = []
    head = [
        "controller",
        "metric",
        *(title for _, title in SETS),
        *(f"gap {title}" for key, title in SETS if key != "train"),
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for label in labels:
        for metric, index in (("success", 0), ("SWC", 1)):
            samples = {key: _pooled(split[key], label)[index] for key, _ in SETS}
            cells: list[str] = []
            row: dict[str, Any] = {"controller": label, "metric": metric}
            points, cis = interval_estimates(
                {k: v.reshape(-1, 1) for k, v in samples.items() if v.size > 1}, np.mean, reps
            )
            for key, _ in SETS:
                if key in points:
                    row[key], (row[f"{key}_lo"], row[f"{key}_hi"]) = float(points[key][0]), cis[key][:, 0]
                    cells.append(f"{row[key]:.2f} [{row[f'{key}_lo']:.2f}, {row[f'{key}_hi']:.2f}]")
                else:
                    cells.append("-")
            pairs = {
                key: [samples["train"].reshape(-1, 1), samples[key].reshape(-1, 1)]
                for key, _ in SETS
                if key != "train" and samples[key].size > 1 and samples["train"].size > 1
            }
            gaps, gap_cis = interval_estimates(pairs, lambda a, b: np.mean(a) - np.mean(b), reps) if pairs else ({}, {})
            for key, _ in SETS[1:]:
                if key in gaps:
                    g, (lo, hi) = float(gaps[key][0]), gap_cis[key][:, 0]
                    row[f"gap_{key}"], row[f"gap_{key}_lo"], row[f"gap_{key}_hi"] = g, float(lo), float(hi)
                    cells.append(f"{g:+.2f} [{lo:+.2f}, {hi:+.2f}]")
                else:
                    cells.append("-")
            rows.append(row)
            lines.append(
                f"| {split['train'][0].descriptions.get(label, label)} | {metric} | " + " | ".join(cells) + " |"
            )
    return "\n".join(lines), rows


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--controllers", nargs="+", required=True, help="ALGO:RUN_DIR of runs trained on --levels levels, ..."
    )
    p.add_argument("--levels", type=int, default=500, help="the training levels of the runs (env argument levels)")
    p.add_argument("--scenarios", type=int, default=200, help="scenarios of the train, unseen and rover sets")
    p.add_argument("--seed", type=int, default=2024, help="evaluation seed")
    p.add_argument("--plan-oracle", action="store_true", help="plan missing labels and ship them (slow)")
    args = p.parse_args(argv)
    if args.levels < 1 or args.scenarios < 2:
        p.error("--levels must be >= 1 and --scenarios >= 2")
    table, _ = gap_table(split_evaluations(args.controllers, args.levels, args.scenarios, args.seed, args.plan_oracle))
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
