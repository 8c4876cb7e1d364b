"""Feasibility labels: the oracle's per-scenario results, stored, shipped, cached and matched.

Usage::

    rover-soil oracle [--suspension damped|undamped] [--scenarios 200] [--seed 2024]
                      [--workers N] [--out DIR]

plans the :mod:`agents.control.oracle` on an evaluation set and writes ``<suspension>.json`` (the
labels: their recipe, and per scenario success, return, steps, time, energy, closest approach;
the settings, command and wall time) and ``<suspension>.npz`` (the scenarios and the plans,
plain arrays without pickle). The package ships the labels of the default evaluation set (200
scenarios, seed 2024) for both suspensions in ``agents/data/oracle``.

How labels are matched (portable across CPUs). A label file records its :class:`Recipe`:
the tier (env id), the scenario seed and count, the fixed soil if any, and the format
version, next to the env arguments. It is used for a scenario set when the recipe and the
env configuration are equal and every scenario value agrees to the relative tolerance
:data:`SCENARIO_RTOL` (1e-9). Values are never compared bit for bit: the sampler draws k1
and k2 through numpy's ``exp``, whose last bit depends on the CPU's SIMD path (AVX-512 or
not), so the same recipe gives values 1 ulp apart on different machines.

A replay is checked by outcome (:func:`check_replay`): success, the termination step, and
the return to :data:`RETURN_ATOL` + :data:`RETURN_RTOL`. A last-bit change can flip an edge
case, so differences are reported ("188 labelled, 187 reproduced on this machine"), not
raised; only when more than :data:`STALE_FRACTION` of the scenarios differ are the labels
stale (a change of the physics or the reward) and the replay refused.

Plans made for a set without shipped labels are cached under the user's cache directory
(:func:`cache_dir`, ``ROVER_SOIL_CACHE_DIR`` overrides it), keyed by recipe, env
configuration, oracle settings and package version, so the second run replays them. Regenerate
the shipped labels with::

    rover-soil oracle --suspension damped --out agents/data/oracle
    rover-soil oracle --suspension undamped --out agents/data/oracle
    rover-soil oracle --suspension hard --out agents/data/oracle
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import reprlib
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents import paths
from agents.commandline import command_parser, run_command
from agents.control.oracle import OraclePlan, OracleSettings, plan_scenarios
from agents.control.scenarios import scenario_set
from agents.control.suspensions import SETTINGS, SUSPENSION_TITLES, check_suspension, tier_of
from agents.files import atomic_save, atomic_write_text
from agents.processes import available_workers
from rover_soil_env import __version__
from rover_soil_env.envs.config import SCENARIO_FIELDS, EnvConfig, Scenarios, resolve_soil
from rover_soil_env.envs.hard import VARIANT_FIELDS
from rover_soil_env.envs.spec import ENV_ID
from rover_soil_env.files import FileFormatError, check_zip, load_json, short

SHIPPED_LABELS = paths.ORACLE_LABELS
#: Version 3: each result has its task cost and task return, and the closest approach is measured
#: once the impact is over (the centre of mass no longer falling); version 2 recorded and matched
#: the recipe (version 1 matched the values bit for bit).
LABELS_FORMAT = 3
#: Relative tolerance on scenario values (n, k1, k2, drop height) for labels to match a set:
#: far above the 1-ulp (2.2e-16) differences between CPUs' SIMD paths, far below any change of
#: the recipe (the sampler's draws differ in the first digits).
SCENARIO_RTOL = 1e-9
#: Tolerance on a replayed return against its label: ``|R - R_label| <= RETURN_ATOL + RETURN_RTOL |R_label|``.
#: Round-off in the event times moves a return by about 1e-12; an edge case whose stage
#: sequence flips moves it by far more, and is counted as not reproduced.
RETURN_RTOL = 1e-6
RETURN_ATOL = 1e-6
#: Labels whose replay differs on more than this fraction of the scenarios are stale.
STALE_FRACTION = 0.05


@dataclass(frozen=True)
class Recipe:
    """How a scenario set was drawn: what identifies a label file (with the env configuration).

    Attributes:
        tier: The env id whose ranges and physics the set is for.
        seed: Evaluation seed (the stream ``default_rng([seed, 0x5EED])``).
        count: Number of scenarios.
        soil: The fixed soil of every scenario, ``{"n", "k1" [Pa], "k2" [N/m^3]}``, or None (drawn).
    """

    tier: str
    seed: int
    count: int
    soil: dict[str, float] | None = None

    def to_json(self) -> dict[str, Any]:
        return {"format": LABELS_FORMAT, "tier": self.tier, "seed": self.seed, "count": self.count, "soil": self.soil}

    @classmethod
    def from_json(cls, doc: Any, where: str) -> Recipe:
        if not isinstance(doc, dict) or doc.get("format") != LABELS_FORMAT:
            raise ValueError(
                f"{where}: no recipe of labels format {LABELS_FORMAT} (regenerate: rover-soil oracle --help)"
            )
        try:
            soil = doc["soil"]
            return cls(
                str(doc["tier"]),
                int(doc["seed"]),
                int(doc["count"]),
                None if soil is None else {k: float(soil[k]) for k in ("n", "k1", "k2")},
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{where}: malformed recipe {reprlib.repr(doc)} ({exc!r})") from None

    def same_as(self, other: Recipe) -> bool:
        """Equal, fixed soils compared to :data:`SCENARIO_RTOL`."""
        if (self.tier, self.seed, self.count) != (other.tier, other.seed, other.count):
            return False
        if self.soil is None or other.soil is None:
            return self.soil is other.soil
        return all(math.isclose(self.soil[k], other.soil[k], rel_tol=SCENARIO_RTOL) for k in ("n", "k1", "k2"))


def scenario_recipe(
    count: int, seed: int, env_kwargs: dict[str, Any] | None = None, soil: Any = None, tier: str = ENV_ID
) -> Recipe:
    """The :class:`Recipe` of :func:`agents.control.scenarios.scenario_set` with the same arguments."""
    fixed = None
    if soil is not None:
        s = resolve_soil(soil, EnvConfig(**(env_kwargs or {})).rover.width)
        fixed = {"n": float(s.n), "k1": float(s.k1), "k2": float(s.k2)}
    return Recipe(tier, int(seed), int(count), fixed)


@dataclass
class Labels:
    """The oracle's results on one scenario set.

    Attributes:
        recipe: How the scenario set was drawn.
        scenarios: The scenario set (arrays of shape (S,)).
        actions: (S, 250) float32 plans.
        results: Per scenario: the outcome fields of :class:`agents.control.rollout.Outcome`, ``source``
            and ``rollouts``.
        env_kwargs: Env arguments of the plans.
        meta: Settings, command, wall time of the planning.
        origin: Where they came from: ``"shipped plans"``, ``"cached plans"`` or ``"planned now"``.
    """

    recipe: Recipe
    scenarios: Scenarios
    actions: np.ndarray
    results: list[dict[str, Any]]
    env_kwargs: dict[str, Any]
    meta: dict[str, Any]
    origin: str = "planned now"

    @property
    def success(self) -> np.ndarray:
        """Oracle-feasible scenarios (a success was found), shape (S,)."""
        return np.array([r["success"] for r in self.results], dtype=bool)

    @property
    def returns(self) -> np.ndarray:
        """The oracle's return per scenario, shape (S,)."""
        return self.values("ret")

    def values(self, key: str) -> np.ndarray:
        """The oracle's ``key`` (a numeric :data:`RESULT_KEYS` entry) per scenario, shape (S,)."""
        return np.array([float(r[key]) for r in self.results])

    def mismatch(self, recipe: Recipe, scenarios: Scenarios, env_kwargs: dict[str, Any]) -> str | None:
        """Why these labels are not for ``recipe``, ``scenarios`` and ``env_kwargs``; None when they are.

        The recipe and the env configuration must be equal, and every scenario value within
        :data:`SCENARIO_RTOL` of the labelled one (never bit for bit: see the module docstring).
        """
        if not self.recipe.same_as(recipe):
            return f"recipe {self.recipe} is not {recipe}"
        if EnvConfig(**env_kwargs) != EnvConfig(**self.env_kwargs):
            return f"env arguments {self.env_kwargs} are not {env_kwargs}"
        if (scenarios.variant is None) != (self.scenarios.variant is None):
            return "one set has rover variants (the hard tier), the other not"
        for name, a, b in zip(Scenarios._fields, scenarios, self.scenarios):
            if a is None:
                continue
            a, b = np.asarray(a, float), np.asarray(b, float)
            if a.shape != b.shape:
                return f"{name}: {b.shape[0]} labelled scenarios, {a.shape[0]} asked"
            if not np.allclose(a, b, rtol=SCENARIO_RTOL, atol=0.0):
                rel = np.abs(a - b) / np.maximum(np.abs(b), np.finfo(float).tiny)
                worst = np.unravel_index(int(np.argmax(np.where(np.isnan(rel), 0.0, rel))), rel.shape)
                return f"{name} of scenario {int(worst[0])}: {a[worst]!r} against the labelled {b[worst]!r}"
        return None

    def matches(self, recipe: Recipe, scenarios: Scenarios, env_kwargs: dict[str, Any]) -> bool:
        """True when the labels are for this set (see :meth:`mismatch`)."""
        return self.mismatch(recipe, scenarios, env_kwargs) is None


@dataclass(frozen=True)
class ReplayCheck:
    """How the labels' plans replayed on this machine.

    Attributes:
        labelled: Scenarios the labels solve.
        reproduced: Of them, those that replay to a success at the labelled step.
        differing: Indices whose replay differs from its label in success, termination step
            or return (beyond :data:`RETURN_ATOL` + :data:`RETURN_RTOL` ``|R|``).
        count: Scenarios replayed.
    """

    labelled: int
    reproduced: int
    differing: tuple[int, ...]
    count: int

    def summary(self) -> str:
        text = f"{self.labelled} labelled, {self.reproduced} reproduced on this machine"
        if self.differing:
            shown = ", ".join(map(str, self.differing[:10])) + (", ..." if len(self.differing) > 10 else "")
            text += f"; {len(self.differing)} replayed differently (scenarios {shown})"
        return text


class StaleLabels(ValueError):
    """The replay of labels differs from them on more than :data:`STALE_FRACTION` of the scenarios."""


def check_replay(labels: Labels, results: Sequence[Any]) -> ReplayCheck:
    """Compare replayed episodes (with ``success``, ``steps`` and ``ret``) with the labels, by outcome.

    Raises:
        StaleLabels: more than :data:`STALE_FRACTION` of the scenarios replay differently.
    """
    if len(results) != len(labels.results):
        raise ValueError(f"{len(results)} replayed episodes for {len(labels.results)} labels")
    differing, reproduced = [], 0
    for i, (lab, res) in enumerate(zip(labels.results, results)):
        same = (
            bool(lab["success"]) == bool(res.success)
            and int(lab["steps"]) == int(res.steps)
            and math.isclose(float(lab["ret"]), float(res.ret), rel_tol=RETURN_RTOL, abs_tol=RETURN_ATOL)
        )
        if not same:
            differing.append(i)
        elif lab["success"]:
            reproduced += 1
    check = ReplayCheck(int(labels.success.sum()), reproduced, tuple(differing), len(results))
    if len(differing) > STALE_FRACTION * len(results):
        i = differing[0]
        lab, res = labels.results[i], results[i]
        raise StaleLabels(
            f"oracle labels are stale: {len(differing)} of {len(results)} scenarios replay differently; scenario {i} "
            f"replays to success={res.success}, {res.steps} steps, return {res.ret:.6f}, labelled "
            f"success={lab['success']}, {int(lab['steps'])} steps, return {lab['ret']:.6f}; regenerate them "
            "(rover-soil oracle --help, agents/evaluation/labels.py)"
        )
    return check


def labels_from_plans(
    plans: Sequence[OraclePlan], recipe: Recipe, scenarios: Scenarios, env_kwargs: dict[str, Any], meta: dict[str, Any]
) -> Labels:
    results = [{**p.outcome, "source": p.source, "rollouts": p.rollouts} for p in plans]
    return Labels(recipe, scenarios, np.stack([p.actions for p in plans]), results, dict(env_kwargs), dict(meta))


def save_labels(labels: Labels, out: Path, name: str) -> tuple[Path, Path]:
    """Write ``out/<name>.json`` and ``out/<name>.npz`` (each atomically: a reader never sees half a file)."""
    out.mkdir(parents=True, exist_ok=True)
    doc = {
        "format": LABELS_FORMAT,
        "recipe": labels.recipe.to_json(),
        **labels.meta,
        "env_kwargs": labels.env_kwargs,
        "successes": int(labels.success.sum()),
        "count": len(labels.results),
        "results": [{"index": i, **r} for i, r in enumerate(labels.results)],
    }
    jpath, npath = out / f"{name}.json", out / f"{name}.npz"
    arrays: dict[str, Any] = {f: np.asarray(x) for f, x in zip(Scenarios._fields, labels.scenarios) if x is not None}
    arrays["actions"] = labels.actions.astype(np.float32)
    atomic_save(npath, lambda tmp: np.savez_compressed(tmp, **arrays))
    atomic_write_text(jpath, json.dumps(doc, indent=1, allow_nan=True) + "\n")  # last: it makes the set visible
    return jpath, npath


def load_labels(folder: Path, name: str, origin: str = "shipped plans") -> Labels | None:
    """The labels ``folder/<name>.json`` + ``.npz``, or None when either is missing (no pickle)."""
    jpath, npath = folder / f"{name}.json", folder / f"{name}.npz"
    if not (jpath.is_file() and npath.is_file()):
        return None
    try:
        return _read_labels(jpath, npath, origin)
    except FileFormatError:
        raise
    except (KeyError, TypeError, AttributeError, ValueError, OSError) as exc:
        raise FileFormatError(f"labels {str(jpath)!r} / {npath.name}: malformed ({short(exc)})") from None


#: Largest label file read [bytes]; the shipped ones are under 200 kB (json) and 1 MB (npz).
LABELS_MAX_BYTES = 32 * 2**20
#: What every labelled result holds: the flags, then the numbers the scores read (finite, >= 0).
RESULT_FLAGS = ("success", "buried")
RESULT_KEYS = ("ret", "task_return", "task_cost", "steps", "time", "energy")


def _check_results(results: list[dict[str, Any]], where: str) -> None:
    for i, r in enumerate(results):
        for key in RESULT_FLAGS:
            if not isinstance(r.get(key), bool):
                raise FileFormatError(
                    f"labels {where}: result {i}: {key!r} must be true or false, got {short(r.get(key))}"
                )
        for key in RESULT_KEYS:
            value = r.get(key)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise FileFormatError(
                    f"labels {where}: result {i}: {key!r} must be a finite number, got {short(value)}"
                )
            if key not in ("ret", "task_return") and value < 0:
                raise FileFormatError(f"labels {where}: result {i}: {key!r} must be >= 0, got {value!r}")


def _read_labels(jpath: Path, npath: Path, origin: str) -> Labels:
    doc = load_json(jpath, "labels", max_bytes=LABELS_MAX_BYTES)
    if not isinstance(doc, dict) or doc.get("format") != LABELS_FORMAT:
        got = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise FileFormatError(f"labels {str(jpath)!r}: format {short(got)}, this version reads {LABELS_FORMAT}")
    recipe = Recipe.from_json(doc.get("recipe"), str(jpath))
    entries = check_zip(npath, "labels", max_bytes=LABELS_MAX_BYTES, max_entry_bytes=LABELS_MAX_BYTES)
    needed = [f"{f}.npy" for f in (*SCENARIO_FIELDS, "actions")]
    missing = [e[:-4] for e in needed if e not in entries]
    if missing:
        raise FileFormatError(f"labels {str(npath)!r}: missing array(s) {missing}")
    with np.load(npath, allow_pickle=False) as data:
        scenarios = Scenarios(*(data[f].astype(float) for f in SCENARIO_FIELDS))
        if "variant.npy" in entries:
            variant = data["variant"].astype(float)
            if variant.shape != (scenarios.n.shape[0], len(VARIANT_FIELDS)) or not np.all(np.isfinite(variant[:, :-1])):
                raise FileFormatError(
                    f"labels {str(npath)!r}: 'variant' must be finite of shape ({scenarios.n.shape[0]}, "
                    f"{len(VARIANT_FIELDS)}), got {variant.shape}"
                )
            scenarios = scenarios._replace(variant=variant)
        actions = data["actions"].astype(np.float32)
    if not isinstance(doc.get("results"), list) or not all(isinstance(r, dict) for r in doc["results"]):
        raise FileFormatError(f"labels {str(jpath)!r}: 'results' must be a list of mappings")
    results = [{k: v for k, v in r.items() if k != "index"} for r in doc["results"]]
    _check_results(results, repr(str(jpath)))
    skip = ("results", "env_kwargs", "format", "recipe", "successes", "count")
    meta = {k: v for k, v in doc.items() if k not in skip}
    if actions.shape[0] != len(results) or scenarios.n.shape[0] != len(results):
        raise FileFormatError(
            f"labels {str(npath)!r}: {actions.shape[0]} plans and {scenarios.n.shape[0]} scenarios, {len(results)} labels"
        )
    env_kwargs = doc.get("env_kwargs", {})
    if not isinstance(env_kwargs, dict):
        raise FileFormatError(f"labels {str(jpath)!r}: 'env_kwargs' must be a mapping")
    return Labels(recipe, scenarios, actions, results, env_kwargs, meta, origin)


def shipped_labels(suspension: str) -> Labels | None:
    """The packaged labels of ``suspension`` (the default evaluation set), if present."""
    return load_labels(SHIPPED_LABELS, check_suspension(suspension))


def cache_dir() -> Path:
    """Where plans made anew are kept: ``$ROVER_SOIL_CACHE_DIR``, else the user's cache directory.

    That is ``~/.cache/rover-soil-env`` on Linux (``$XDG_CACHE_HOME`` honoured), the platform's
    own elsewhere (platformdirs); ``oracle/`` below it holds the labels.
    """
    env = os.environ.get("ROVER_SOIL_CACHE_DIR")
    if env:
        return Path(env)
    import platformdirs

    return Path(platformdirs.user_cache_dir("rover-soil-env", appauthor=False))


def cache_name(name: str, recipe: Recipe, env_kwargs: dict[str, Any], settings: OracleSettings) -> str:
    """File stem of cached labels: ``name`` and a digest of everything the plans depend on."""

    key = {
        "recipe": recipe.to_json(),
        "env": repr(EnvConfig(**env_kwargs)),
        "settings": asdict(settings),
        "version": __version__,
    }
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
    safe = "".join(c if c.isalnum() or c in "._-" else "-" for c in name)[:80]
    return f"{safe}-{digest}"


def oracle_labels(
    recipe: Recipe,
    scenarios: Scenarios,
    env_kwargs: dict[str, Any],
    settings: OracleSettings | None = None,
    workers: int | None = None,
    progress: bool = False,
    meta: dict[str, Any] | None = None,
) -> Labels:
    """Plan the oracle on ``scenarios`` (drawn by ``recipe``) and return its labels (timed)."""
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
    return labels_from_plans(plans, recipe, scenarios, env_kwargs, info)


def build_parser() -> argparse.ArgumentParser:
    p = command_parser(
        "oracle", "Plan the oracle (an upper bound that knows the soil) on an evaluation set and write its labels."
    )
    p.add_argument(
        "--suspension",
        default="damped",
        choices=list(SETTINGS),
        help="damped: damping 0.3; undamped: 0; hard: the RoverSoilDropHard-v0 set",
    )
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
            help="search budget (agents.control.oracle.OracleSettings)",
        )
    return p


def main(argv: Sequence[str] | None = None) -> int:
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
    env_kwargs = SETTINGS[args.suspension]
    tier = tier_of(args.suspension)
    scen = scenario_set(args.scenarios, args.seed, env_kwargs, tier=tier)
    recipe = scenario_recipe(args.scenarios, args.seed, env_kwargs, tier=tier)
    command = "rover-soil oracle " + " ".join(sys.argv[1:] if argv is None else argv)
    meta = {"suspension": args.suspension, "scenario_count": args.scenarios, "scenario_seed": args.seed}
    meta["command"] = command.strip()
    labels = oracle_labels(recipe, scen, env_kwargs, settings, args.workers, not args.no_progress, meta)
    out = Path(args.out) if args.out else Path("results") / f"oracle-{time.strftime('%Y%m%d-%H%M%S')}"
    jpath, _ = save_labels(labels, out, args.suspension)
    ok = int(labels.success.sum())
    print(f"oracle, {SUSPENSION_TITLES[args.suspension]}: {ok}/{len(labels.results)} scenarios solved")
    print(f"wall time {labels.meta['wall_time_s']} s; labels written to {jpath} (+ .npz)")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_command("oracle", main))
