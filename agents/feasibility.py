"""Feasibility labels: the oracle's per-scenario results, stored, shipped and matched.

    rover-soil oracle [--suspension damped|undamped] [--scenarios 200] [--seed 2024]
                      [--workers N] [--out DIR]

plans the :mod:`agents.oracle` on an evaluation set and writes ``<suspension>.json`` (the
labels: per scenario, success, return, time, energy, closest approach; the settings, command
and wall time) and ``<suspension>.npz`` (the scenarios and the plans, plain arrays without
pickle). The package ships the labels of the default evaluation set (200 scenarios, seed
2024) for both suspensions in ``agents/data/oracle``; ``rover-soil evaluate`` replays them for
the ``oracle`` row when its scenario set and env settings are exactly those, and plans anew
otherwise. Regenerate the shipped labels with::

    rover-soil oracle --suspension damped --out agents/data/oracle
    rover-soil oracle --suspension undamped --out agents/data/oracle
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rover_soil_env.envs.config import EnvConfig, Scenarios

from .oracle import OraclePlan, OracleSettings, available_workers, plan_scenarios

#: The two suspension settings of the evaluation: env arguments of each.
SUSPENSIONS: dict[str, dict[str, Any]] = {
    "damped": {"damping_ratio": 0.3},
    "undamped": {"damping_ratio": 0.0},
}
#: What each setting means, for tables.
SUSPENSION_TITLES = {
    "damped": "damping ratio 0.3 with the 200 N actuator",
    "undamped": "damping ratio 0 with the 200 N actuator",
}
SHIPPED_LABELS = Path(__file__).parent / "data" / "oracle"
LABELS_FORMAT = 1


def check_suspension(name: str) -> str:
    """``name`` if it is a suspension setting, else ``ValueError`` naming the known ones."""
    if name not in SUSPENSIONS:
        raise ValueError(f"suspension must be one of {list(SUSPENSIONS)}, got {name!r}")
    return name


@dataclass
class Labels:
    """The oracle's results on one scenario set.

    Attributes:
        scenarios: The scenario set (arrays of shape (S,)).
        actions: (S, 250) float32 plans.
        results: Per scenario: the outcome fields of :class:`agents.oracle.Outcome`, ``source``
            and ``rollouts``.
        env_kwargs: Env arguments of the plans.
        meta: Settings, command, wall time, seed and count of the set.
    """

    scenarios: Scenarios
    actions: np.ndarray
    results: list[dict[str, Any]]
    env_kwargs: dict[str, Any]
    meta: dict[str, Any]

    @property
    def success(self) -> np.ndarray:
        """Oracle-feasible scenarios (a success was found), shape (S,)."""
        return np.array([r["success"] for r in self.results], dtype=bool)

    @property
    def returns(self) -> np.ndarray:
        """The oracle's return per scenario, shape (S,)."""
        return np.array([r["ret"] for r in self.results])

    def matches(self, scenarios: Scenarios, env_kwargs: dict[str, Any]) -> bool:
        """True when ``scenarios`` and ``env_kwargs`` are exactly those the plans were made for."""
        if EnvConfig(**env_kwargs) != EnvConfig(**self.env_kwargs):
            return False
        return all(
            np.asarray(a).shape == np.asarray(b).shape and np.array_equal(np.asarray(a, float), np.asarray(b, float))
            for a, b in zip(scenarios, self.scenarios)
        )


def labels_from_plans(
    plans: Sequence[OraclePlan], scenarios: Scenarios, env_kwargs: dict[str, Any], meta: dict[str, Any]
) -> Labels:
    results = [{**p.outcome, "source": p.source, "rollouts": p.rollouts} for p in plans]
    return Labels(scenarios, np.stack([p.actions for p in plans]), results, dict(env_kwargs), dict(meta))


def save_labels(labels: Labels, out: Path, name: str) -> tuple[Path, Path]:
    """Write ``out/<name>.json`` and ``out/<name>.npz``."""
    out.mkdir(parents=True, exist_ok=True)
    doc = {
        "format": LABELS_FORMAT,
        **labels.meta,
        "env_kwargs": labels.env_kwargs,
        "successes": int(labels.success.sum()),
        "count": len(labels.results),
        "results": [{"index": i, **r} for i, r in enumerate(labels.results)],
    }
    jpath, npath = out / f"{name}.json", out / f"{name}.npz"
    jpath.write_text(json.dumps(doc, indent=1, allow_nan=True) + "\n")
    arrays: dict[str, Any] = {f: np.asarray(x) for f, x in zip(Scenarios._fields, labels.scenarios)}
    arrays["actions"] = labels.actions.astype(np.float32)
    np.savez_compressed(npath, **arrays)
    return jpath, npath


def load_labels(folder: Path, name: str) -> Labels | None:
    """The labels ``folder/<name>.json`` + ``.npz``, or None when either is missing (no pickle)."""
    jpath, npath = folder / f"{name}.json", folder / f"{name}.npz"
    if not (jpath.is_file() and npath.is_file()):
        return None
    doc = json.loads(jpath.read_text())
    if doc.get("format") != LABELS_FORMAT:
        raise ValueError(f"{jpath}: labels format {doc.get('format')!r}, this version reads {LABELS_FORMAT}")
    with np.load(npath, allow_pickle=False) as data:
        scenarios = Scenarios(*(data[f].astype(float) for f in Scenarios._fields))
        actions = data["actions"].astype(np.float32)
    results = [{k: v for k, v in r.items() if k != "index"} for r in doc["results"]]
    meta = {k: v for k, v in doc.items() if k not in ("results", "env_kwargs", "format", "successes", "count")}
    if actions.shape[0] != len(results) or scenarios.n.shape[0] != len(results):
        raise ValueError(
            f"{npath}: {actions.shape[0]} plans and {scenarios.n.shape[0]} scenarios, {len(results)} labels"
        )
    return Labels(scenarios, actions, results, doc.get("env_kwargs", {}), meta)


def shipped_labels(suspension: str) -> Labels | None:
    """The packaged labels of ``suspension`` (the default evaluation set), if present."""
    return load_labels(SHIPPED_LABELS, check_suspension(suspension))


def oracle_labels(
    scenarios: Scenarios,
    env_kwargs: dict[str, Any],
    settings: OracleSettings | None = None,
    workers: int | None = None,
    progress: bool = False,
    meta: dict[str, Any] | None = None,
) -> Labels:
    """Plan the oracle on ``scenarios`` and return its labels (timed)."""
    import os

    settings = settings or OracleSettings()
    workers = workers or available_workers()
    load_start = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    start = time.perf_counter()
    plans = plan_scenarios(scenarios, env_kwargs, settings, workers=workers, progress=progress)
    info = {
        **(meta or {}),
        "settings": asdict(settings),
        "wall_time_s": round(time.perf_counter() - start, 1),
        "workers": workers,
        "load_average_1min_start_end": [load_start, os.getloadavg()[0] if hasattr(os, "getloadavg") else None],
    }
    return labels_from_plans(plans, scenarios, env_kwargs, info)


def build_parser() -> argparse.ArgumentParser:
    from .cli import command_parser

    p = command_parser(
        "oracle", "Plan the oracle (an upper bound that knows the soil) on an evaluation set and write its labels."
    )
    p.add_argument("--suspension", default="damped", choices=list(SUSPENSIONS), help="damped: damping 0.3; undamped: 0")
    p.add_argument("--scenarios", type=int, default=200, help="size of the evaluation set")
    p.add_argument("--seed", type=int, default=2024, help="evaluation seed (the set of rover-soil evaluate)")
    p.add_argument("--workers", type=int, help="processes (default: every core)")
    p.add_argument("--out", help="folder of the labels (default: a new results/oracle-<time>)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    defaults = OracleSettings()
    for name in ("population", "rounds", "hard_rounds", "refine_passes"):
        p.add_argument(
            f"--{name.replace('_', '-')}",
            type=int,
            default=getattr(defaults, name),
            help="search budget (agents.oracle.OracleSettings)",
        )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    from .evaluate import scenario_arrays, scenario_set

    parser = build_parser()
    args = parser.parse_args(argv)
    if args.scenarios < 1:
        parser.error(f"--scenarios must be >= 1, got {args.scenarios}")
    if args.workers is not None and args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    try:
        settings = OracleSettings(
            population=args.population,
            rounds=args.rounds,
            hard_rounds=args.hard_rounds,
            refine_passes=args.refine_passes,
        )
    except ValueError as exc:
        parser.error(str(exc))
    env_kwargs = SUSPENSIONS[args.suspension]
    scen = scenario_arrays(scenario_set(args.scenarios, args.seed, env_kwargs))
    command = "rover-soil oracle " + " ".join(sys.argv[1:] if argv is None else argv)
    meta = {"suspension": args.suspension, "scenario_count": args.scenarios, "scenario_seed": args.seed}
    meta["command"] = command.strip()
    labels = oracle_labels(scen, env_kwargs, settings, args.workers, not args.no_progress, meta)
    out = Path(args.out) if args.out else Path("results") / f"oracle-{time.strftime('%Y%m%d-%H%M%S')}"
    jpath, _ = save_labels(labels, out, args.suspension)
    ok = int(labels.success.sum())
    print(f"oracle, {SUSPENSION_TITLES[args.suspension]}: {ok}/{len(labels.results)} scenarios solved")
    print(f"wall time {labels.meta['wall_time_s']} s; labels written to {jpath} (+ .npz)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
