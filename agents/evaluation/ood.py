"""Out-of-distribution evaluation: every controller on soils, drops and gravities outside training.

Usage::

    python -m agents.evaluation.ood [--scenarios 100] [--seed 2024]

Each case changes one thing against the default evaluation (damping 0.3, Mars, the default
soil and drop ranges) and runs every default controller on ``--scenarios`` scenarios of the
evaluation stream. The table gives the success rate per case and controller.

Reading it: every case has an ``oracle`` column, an upper bound that knows the soil and
plans the episode (:mod:`agents.control.oracle`). A case that the oracle fails too is a physics limit
of this rover (as far as the oracle's search can tell); one that the oracle solves and the
controllers fail is a controller limit. The oracle's plans for every case ship as labels
(``agents/data/oracle/ood-*.json``); ``--plan-oracle`` plans missing or stale ones and writes
them there (about 20 minutes on 2 cores for the whole table).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from agents.evaluation.evaluate import run_evaluation
from agents.evaluation.labels import SHIPPED_LABELS
from agents.evaluation.results import DEFAULT_CONTROLLERS
from rover_soil_env.soil import SOIL_PRESETS

#: name -> (env kwargs, fixed soil or None, what changes)
CASES: dict[str, tuple[dict[str, Any], str | None, str]] = {
    **{f"preset {name}": ({}, name, f"soil fixed to the {name} preset") for name in SOIL_PRESETS},
    "n = 0.3": ({"n_range": (0.3, 0.3)}, None, "sinkage exponent below the training range (0.5-1.1)"),
    "n = 1.5": ({"n_range": (1.5, 1.5)}, None, "sinkage exponent above the training range"),
    "k2 = 1.25e5 N/m^3": ({"k2_range": (1.25e5, 1.25e5)}, None, "half the lowest trained k2 (2.5e5)"),
    "drop 0.6-0.8 m": ({"drop_height_range": (0.6, 0.8)}, None, "drops above the trained 0.05-0.5 m"),
    "Moon gravity": ({"gravity": "moon"}, None, "1.62 m/s^2 instead of Mars' 3.71"),
    "Earth gravity": ({"gravity": "earth"}, None, "9.81 m/s^2"),
}


def case_slug(case: str) -> str:
    """File-name form of a case: ``ood-preset-dry_sand``, ``ood-n-0.3``, ..."""
    keep = "".join(c if c.isalnum() or c in "._-" else "-" for c in case.replace(" = ", "-").replace("^", ""))
    return "ood-" + "-".join(part for part in keep.split("-") if part)


def ood_table(
    scenarios: int = 100,
    seed: int = 2024,
    controllers: Sequence[str] = DEFAULT_CONTROLLERS,
    plan_oracle: bool = False,
    progress: bool = False,
) -> str:
    """Markdown table: one row per case, the success rate of each controller and of the oracle.

    The oracle's shipped labels are replayed; with ``plan_oracle``, missing or stale labels are
    planned and written to the package's label folder (without it they are planned, not kept).
    """
    header: list[str] | None = None
    lines: list[str] = []
    for case, (env_kwargs, soil, what) in CASES.items():
        if progress:
            print(f"ood: {case}", flush=True)
        result = run_evaluation(
            controllers,
            scenarios,
            seed,
            progress=False,
            env_kwargs=env_kwargs,
            soil=soil,
            labels_name=case_slug(case),
            labels_dir=SHIPPED_LABELS,
            save_labels=plan_oracle,
        )
        if header is None:
            header = list(result.summary)
            lines = [
                "| case | what changes | " + " | ".join(header) + " |",
                "|---|---|" + "---|" * len(header),
            ]
        cells = [f"{100 * result.summary[name]['success_rate']:.0f} %" for name in header]
        lines.append(f"| {case} | {what} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    p.add_argument("--scenarios", type=int, default=100, help="scenarios per case (>= 1)")
    p.add_argument("--seed", type=int, default=2024, help="evaluation seed")
    p.add_argument(
        "--plan-oracle", action="store_true", help="plan missing or stale oracle labels and ship them (slow)"
    )
    args = p.parse_args(argv)
    if args.scenarios < 1:
        p.error(f"--scenarios must be >= 1, got {args.scenarios}")
    print(ood_table(args.scenarios, args.seed, plan_oracle=args.plan_oracle, progress=args.plan_oracle))
    return 0


if __name__ == "__main__":
    from rover_soil_env.extras import quiet_broken_pipe

    raise SystemExit(quiet_broken_pipe(main))
