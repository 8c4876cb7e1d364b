"""Rank controllers against the paper's passive, undamped suspension and against the oracle.

    rover-soil evaluate [--controllers passive-undamped passive pump capacity-pump ppo sac oracle
                         ppo:RUN_DIR sac:RUN_DIR] [--suspension damped undamped]
                        [--scenarios 200] [--seed 2024] [--out DIR]

Every controller runs the same scenario set: soils and drop heights drawn once from the
evaluation stream ``numpy.random.default_rng([seed, 0x5EED])`` (a two-word seed, which no
training env uses: those are seeded with single integers), passed to ``reset(options=...)``.
Trained policies act deterministically with their VecNormalize statistics frozen. ``ppo``
and ``sac`` alone mean the policies shipped in the package for the suspension evaluated.

Two suspension settings (``--suspension``, default both): ``damped``, damping ratio 0.3 with
the 200 N actuator, and ``undamped``, damping ratio 0 with the actuator; each table also has
the paper's reference, the passive undamped rover (no actuator), and the ``oracle``
(:mod:`agents.oracle`: an upper bound that knows the soil and plans the episode; its shipped
per-scenario results, :mod:`agents.feasibility`, are replayed when the scenario set is the
default one, and planned anew otherwise).

Metrics per controller:

* success on all scenarios, and on the oracle-feasible ones (those where the oracle succeeds);
* the normalised score ``(R - R_passive) / (R_oracle - R_passive)`` per scenario
  (:mod:`agents.scores`; R the episode return, R_passive that of zero force on the same
  rover), aggregated as mean and interquartile mean with 95 % bootstrap intervals;
* time to pull-out, actuator energy ``int |u d'| dt`` [J], peak body acceleration (the largest
  control-period mean) [m/s^2] and final rut depth [m], as medians over the scenarios that
  every actuated controller of the table and the oracle solve (zero-force rows over those of
  them they solve too), so that failures do not leak into the figures;
* against the oracle: on the scenarios both solve, the ratio of median energies and the
  difference of median times.

Written to ``--out``: ``results.md``, ``results.csv`` (one row per suspension and controller,
also the older means over all scenarios), ``per_scenario.csv`` (one row per suspension,
scenario and controller), ``success_vs_soil.png`` and ``timeseries.png`` per suspension.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import warnings
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import rover_soil_env  # noqa: F401  (registers the env)
from rover_soil_env.envs.config import EnvConfig, Scenarios, resolve_soil, sample_scenarios
from rover_soil_env.envs.spec import ENV_ID, observation_index
from rover_soil_env.extras import BAD_INPUT

from .config import ConfigError, load_project_config, tuned_controller_params
from .controllers import Controller, make_controller
from .episodes import EpisodeMetrics
from .feasibility import (
    SHIPPED_LABELS,
    SUSPENSION_TITLES,
    SUSPENSIONS,
    Labels,
    Recipe,
    ReplayCheck,
    StaleLabels,
    cache_dir,
    cache_name,
    check_replay,
    check_suspension,
    load_labels,
    oracle_labels,
    save_labels,
)
from .oracle import OracleSettings
from .processes import available_workers, process_pool, stop_pool
from .scores import bootstrap_interval, normalized_scores, sample_mean, score_summary

BODY_ACCELERATION = observation_index("body_acceleration")
POLICY_DIR = Path(__file__).parent / "policies"
DEFAULT_CONTROLLERS = ("passive-undamped", "passive", "pump", "capacity-pump", "ppo", "sac", "oracle")
REFERENCE = "passive-undamped"
ORACLE = "oracle"
#: Controllers that apply no force: left out of the common solved set.
ZERO_FORCE = ("passive", "passive-undamped")
#: Shipped policy folder of each algorithm per suspension.
SHIPPED_POLICIES = {"damped": {"ppo": "ppo", "sac": "sac"}, "undamped": {"ppo": "ppo-undamped", "sac": "sac-undamped"}}


@dataclass
class Scenario:
    """One evaluation scenario: soil (n, k1 [Pa], k2 [N/m^3]) and drop height [m]."""

    n: float
    k1: float
    k2: float
    drop_height: float

    def options(self) -> dict[str, Any]:
        return {"soil": {"n": self.n, "k1": self.k1, "k2": self.k2}, "drop_height": self.drop_height}


def scenario_set(count: int, seed: int, env_kwargs: dict[str, Any] | None = None, soil: Any = None) -> list[Scenario]:
    """``count`` scenarios from the evaluation stream ``default_rng([seed, 0x5EED])``.

    ``soil`` (a preset name, a soil file, a SoilParameters...) fixes the soil of every scenario;
    the drop heights are still drawn.
    """
    if count < 1:
        raise ValueError(f"--scenarios must be >= 1, got {count}")
    cfg = EnvConfig(**(env_kwargs or {}))
    rng = np.random.default_rng([int(seed), 0x5EED])
    fixed = resolve_soil(soil, cfg.rover.width) if soil is not None else None
    n, k1, k2, h = sample_scenarios(rng, count, cfg, soil=fixed)
    return [Scenario(float(a), float(b), float(c), float(d)) for a, b, c, d in zip(n, k1, k2, h)]


def scenario_recipe(count: int, seed: int, env_kwargs: dict[str, Any] | None = None, soil: Any = None) -> Recipe:
    """The :class:`agents.feasibility.Recipe` of :func:`scenario_set` with the same arguments."""
    fixed = None
    if soil is not None:
        s = resolve_soil(soil, EnvConfig(**(env_kwargs or {})).rover.width)
        fixed = {"n": float(s.n), "k1": float(s.k1), "k2": float(s.k2)}
    return Recipe(ENV_ID, int(seed), int(count), fixed)


def suspension_for(env_kwargs: dict[str, Any] | None) -> str:
    """The suspension setting whose damping ``env_kwargs`` has (``undamped`` for a damping ratio of 0)."""
    zeta = (env_kwargs or {}).get("damping_ratio", SUSPENSIONS["damped"]["damping_ratio"])
    return "undamped" if float(zeta) == 0.0 else "damped"


def scenario_arrays(scenarios: Sequence[Scenario]) -> Scenarios:
    """The scenarios as the arrays of :class:`rover_soil_env.envs.Scenarios`."""
    return Scenarios(*(np.array([getattr(s, f) for s in scenarios], dtype=float) for f in Scenarios._fields))


@dataclass
class EpisodeResult:
    """One episode's outcome: ``steps`` control periods to its end, ``time`` [s] to it, energy [J], ..."""

    success: bool
    steps: int
    time: float
    impact_sinkage: float
    peak_accel: float
    energy: float
    final_rut: float
    buried: bool
    ret: float = 0.0
    trace: dict[str, list] | None = field(default=None, repr=False)


class PlanReplay(Controller):
    """Replays fixed action plans open loop, one per scenario (the oracle's plans)."""

    name = ORACLE

    def __init__(self, labels: Labels, description: str) -> None:
        self.labels = labels
        self.description = description

    def actions(self, step: int) -> np.ndarray:
        """Actions of every scenario at control period ``step``, shape (S, 1)."""
        plans = self.labels.actions
        col = plans[:, step] if step < plans.shape[1] else np.zeros(plans.shape[0], dtype=np.float32)
        return col.reshape(-1, 1).astype(np.float32)

    def act(self, obs: np.ndarray) -> np.ndarray:
        raise TypeError("the oracle replays a plan per scenario: run it through run_batch")

    def describe(self) -> str:
        return self.description


def run_batch(
    ctl: Controller,
    make: Callable[[], Controller],
    scenarios: Sequence[Scenario],
    env_kwargs: dict[str, Any],
    showcase: int | None = None,
    progress: str | None = None,
) -> list[EpisodeResult]:
    """One episode of ``ctl`` on every scenario at once, in one native vector env.

    Every env starts its own scenario (``reset(options={"scenarios": ...})``); a trained policy
    (and any ``batched`` controller) acts on the whole batch of observations in one call, a plan
    replay on its plans, any other controller through one copy per scenario (``make()``). An env's episode ends at
    its first termination or truncation (250 steps); what it does afterwards is not recorded.
    ``showcase`` keeps the time series of that scenario; ``progress`` is the label of a
    progress bar.
    """
    from rover_soil_env.envs import RoverSoilDropVectorEnv
    from rover_soil_env.envs.spec import DEFAULT_MAX_EPISODE_STEPS

    count = len(scenarios)
    venv = RoverSoilDropVectorEnv(num_envs=count, max_episode_steps=DEFAULT_MAX_EPISODE_STEPS, **env_kwargs)
    obs, info = venv.reset(seed=0, options={"scenarios": scenario_arrays(scenarios)})
    copies: list[Controller] = []
    if isinstance(ctl, PlanReplay) or ctl.batched:
        ctl.reset(venv.config)
    else:
        copies = [make() for _ in range(count)]
        for c in copies:
            c.reset(venv.config)
    done = np.zeros(count, dtype=bool)
    results: list[EpisodeResult | None] = [None] * count
    metrics = EpisodeMetrics(count)
    keys = ("t", "z_s", "z_us", "soil_force", "stage", "rut_depth")
    trace: dict[str, list] | None = None
    if showcase is not None:
        trace = {k: [info[k][showcase]] for k in keys}
        trace["action"] = [0.0]
    steps: Iterable[int] = range(DEFAULT_MAX_EPISODE_STEPS)
    if progress:
        from tqdm.auto import tqdm

        steps = tqdm(steps, desc=progress, unit="step", leave=False)
    for t in steps:
        if isinstance(ctl, PlanReplay):
            actions = ctl.actions(t)
        elif ctl.batched:
            actions = ctl.act_batch(obs)
        else:
            actions = np.stack(
                [c.act(o) if not d else np.zeros(1, dtype=np.float32) for c, o, d in zip(copies, obs, done)]
            )
        obs, rew, terminated, truncated, info = venv.step(actions)
        live = ~done
        metrics.update(
            live, rew, obs[:, BODY_ACCELERATION].astype(float), info["stage"] == "sinkage", info["rut_depth"]
        )
        if trace is not None and showcase is not None and live[showcase]:
            for k in keys:
                trace[k].append(info[k][showcase])
            trace["action"].append(float(np.clip(actions[showcase, 0], -1, 1)))
        ending = live & (terminated | truncated)
        impact_sinkage = metrics.impact_sinkage(info["rut_depth"])
        for i in np.nonzero(ending)[0]:
            results[i] = EpisodeResult(
                success=bool(info["pulled_out"][i]),
                steps=t + 1,
                time=float(info["t"][i]),
                impact_sinkage=float(impact_sinkage[i]),
                peak_accel=float(metrics.peak_accel[i]),
                energy=float(info["actuator_work"][i]),
                final_rut=float(info["rut_depth"][i]),
                buried=bool(info["buried"][i]),
                ret=float(metrics.ret[i]),
                trace=trace if i == showcase else None,
            )
        done |= ending
        if done.all():
            break
    venv.close()
    assert all(r is not None for r in results), "every episode ends within the time limit"
    return [r for r in results if r is not None]


def summarise(results: list[EpisodeResult]) -> dict[str, float]:
    """Means over all scenarios (times over successes): the figures of the older table."""
    times = np.array([r.time for r in results if r.success])
    return {
        "success_rate": float(np.mean([r.success for r in results])),
        "time_median_s": float(np.median(times)) if times.size else math.nan,
        "time_p90_s": float(np.percentile(times, 90)) if times.size else math.nan,
        "impact_sinkage_m": float(np.mean([r.impact_sinkage for r in results])),
        "peak_accel_mps2": float(np.mean([r.peak_accel for r in results])),
        "energy_J": float(np.mean([r.energy for r in results])),
        "final_rut_m": float(np.mean([r.final_rut for r in results])),
        "buried": float(np.sum([r.buried for r in results])),
        "return_mean": float(np.mean([r.ret for r in results])),
    }


#: Medians over the common solved set: (key, EpisodeResult field).
COMMON_METRICS = (
    ("time_common_s", "time"),
    ("energy_common_J", "energy"),
    ("peak_accel_common_mps2", "peak_accel"),
    ("final_rut_common_m", "final_rut"),
)


def _fmt(value: float | None, fmt: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{1e3 * value:.1f}" if fmt == "mm" else fmt.format(value)


def controller_label(spec: str) -> str:
    """Table label of a resolved spec: the classical name, ``ppo (shipped)`` or ``ppo (RUN_DIR name)``."""
    if ":" not in spec:
        return spec
    algo, run_dir = spec.split(":", 1)
    shipped = Path(run_dir).resolve().parent == POLICY_DIR.resolve()
    return f"{algo} ({'shipped' if shipped else Path(run_dir).name})"


def resolve_specs(specs: Sequence[str], suspension: str = "damped") -> list[str]:
    """``ppo``/``sac`` become the shipped policy of ``suspension``; other specs stay as they are."""
    out = []
    for spec in specs:
        if spec in ("ppo", "sac"):
            path = POLICY_DIR / SHIPPED_POLICIES[suspension][spec]
            if not (path / "model.zip").is_file():
                raise ConfigError(f"no shipped {spec.upper()} policy in {path}; train one or pass {spec}:RUN_DIR")
            out.append(f"{spec}:{path}")
        else:
            out.append(spec)
    return out


@dataclass
class Evaluation:
    """What :func:`run_evaluation` measured on one suspension setting.

    Attributes:
        summary: ``{label: metrics}``, in controller order (see :func:`summarise`, the score
            and common-set keys, and ``success_feasible``).
        descriptions: ``{label: description}`` (the controller and its parameters).
        per_scenario: ``{label: [EpisodeResult per scenario]}``.
        traces: ``{label: time series of the showcase scenario}``.
        scenarios: The scenario set.
        seed: Evaluation seed.
        showcase: Index of the scenario kept as time series.
        suspension: The setting (:data:`agents.feasibility.SUSPENSIONS`).
        env_kwargs: Env arguments of the setting (controllers may override some).
        passive_returns: Return of zero force per scenario on this setting's rover.
        oracle: The oracle's labels used for the scores (None when not available).
        oracle_replay: How its plans replayed on this machine (None when the oracle was not run).
        scores: ``{label: normalised score per scenario}`` (NaN: no headroom; empty without oracle).
        common: Scenarios every actuated controller and the oracle solve, shape (S,).
    """

    summary: dict[str, dict[str, float]]
    descriptions: dict[str, str]
    per_scenario: dict[str, list[EpisodeResult]]
    traces: dict[str, dict[str, list]]
    scenarios: list[Scenario]
    seed: int
    showcase: int
    suspension: str = "damped"
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    passive_returns: np.ndarray = field(default_factory=lambda: np.zeros(0))
    oracle: Labels | None = None
    oracle_replay: ReplayCheck | None = None
    scores: dict[str, np.ndarray] = field(default_factory=dict)
    common: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))


def find_oracle(
    recipe: Recipe,
    scenarios: Sequence[Scenario],
    env_kwargs: dict[str, Any],
    labels_name: str,
    plan: bool,
    progress: bool,
    labels_dir: Path = SHIPPED_LABELS,
    save: bool = False,
    replan: bool = False,
) -> Labels | None:
    """The oracle's labels for this set: shipped, else cached, else planned now.

    ``labels_dir/<labels_name>`` (the shipped labels) is used when it matches
    (:meth:`agents.feasibility.Labels.mismatch`), then the user's cache (:func:`agents.feasibility.cache_dir`).
    Otherwise plans are made only if ``plan`` (else None) and kept in the cache, or written to
    ``labels_dir`` if ``save``. ``replan`` skips the cache (its plans replayed stale).
    """
    arrays = scenario_arrays(scenarios)
    stored = load_labels(labels_dir, labels_name)
    if stored is not None and stored.matches(recipe, arrays, env_kwargs):
        return stored
    settings = OracleSettings()
    folder = cache_dir() / "oracle"
    stem = cache_name(labels_name, recipe, env_kwargs, settings)

    def cached() -> Labels | None:
        try:
            found = load_labels(folder, stem, origin="cached plans")
        except (OSError, ValueError):
            return None  # an unreadable cache entry is planned again
        return found if found is not None and found.matches(recipe, arrays, env_kwargs) else None

    if not save and not replan and (hit := cached()) is not None:
        return hit
    if not plan:
        return None
    from filelock import FileLock

    folder.mkdir(parents=True, exist_ok=True)
    with FileLock(str(folder / f"{stem}.lock")):  # one process plans, another waiting replays its plans
        if not save and not replan and (hit := cached()) is not None:
            return hit
        labels = oracle_labels(
            recipe, arrays, env_kwargs, settings=settings, progress=progress, meta={"labels": labels_name}
        )
        save_labels(labels, labels_dir if save else folder, labels_name if save else stem)
    return labels


def run_evaluation(
    controllers: Sequence[str] | None = None,
    scenarios: int = 200,
    seed: int = 2024,
    project_config: str | Path | None = None,
    showcase: int = 0,
    progress: bool = True,
    trust_pickle: bool = False,
    env_kwargs: dict[str, Any] | None = None,
    soil: Any = None,
    suspension: str = "damped",
    labels_name: str | None = None,
    labels_dir: Path = SHIPPED_LABELS,
    save_labels: bool = False,
) -> Evaluation:
    """Run every controller on the same scenario set of one suspension setting.

    The suspension's env arguments are merged over the project config's, and ``env_kwargs``
    over both;
    ``soil`` fixes every scenario's soil. ``controllers`` defaults to
    :data:`DEFAULT_CONTROLLERS` (without ``passive`` for ``undamped``, where it is the reference).
    The oracle's labels are ``labels_dir/<labels_name>`` (default: the shipped labels of the
    suspension) when they are for this set; otherwise they are planned (and, with
    ``save_labels``, written there). Nothing else is written. :func:`start_evaluation` is the
    same in two steps, which lets the trained policies run in worker processes.
    """
    return start_evaluation(
        controllers,
        scenarios,
        seed,
        project_config,
        showcase,
        progress,
        trust_pickle,
        env_kwargs,
        soil,
        suspension,
        labels_name,
        labels_dir,
        save_labels,
    ).finish()


def is_policy(spec: str) -> bool:
    """Whether a resolved controller spec is a trained policy (``ppo:RUN_DIR``, ``sac:RUN_DIR``)."""
    return spec.split(":", 1)[0] in ("ppo", "sac") and ":" in spec


def _evaluate_here(
    spec: str,
    params: dict[str, dict[str, Any]],
    trust_pickle: bool,
    scen: Sequence[Scenario],
    env_kwargs: dict[str, Any],
    showcase: int,
    progress: str | None,
) -> tuple[list[EpisodeResult], str]:
    """One controller on every scenario (:func:`run_batch`) and its description."""
    if is_policy(spec):
        import torch

        torch.set_num_threads(1)  # small MLPs on 200 observations: threads only add overhead
    ctl = make_controller(spec, params, trust_pickle=trust_pickle)

    def make() -> Controller:
        return make_controller(spec, params, trust_pickle=trust_pickle)

    results = run_batch(ctl, make, scen, {**env_kwargs, **ctl.env_overrides}, showcase, progress)
    return results, ctl.describe() if ":" not in spec else controller_label(spec)


def evaluate_controller(
    spec: str,
    params: dict[str, dict[str, Any]],
    trust_pickle: bool,
    scen: Sequence[Scenario],
    env_kwargs: dict[str, Any],
    showcase: int,
) -> list[EpisodeResult]:
    """:func:`_evaluate_here` without a progress bar, for a worker process."""
    return _evaluate_here(spec, params, trust_pickle, scen, env_kwargs, showcase, None)[0]


@dataclass
class PendingEvaluation:
    """An :class:`Evaluation` whose rows are results or, for policies run by an executor, futures."""

    result: Evaluation
    rows: list[tuple[str, list[EpisodeResult] | Future[list[EpisodeResult]], tuple[Any, ...]]] = field(
        default_factory=list
    )

    def add(
        self,
        label: str,
        results: list[EpisodeResult] | Future[list[EpisodeResult]],
        job: tuple[Any, ...] = (),
    ) -> None:
        self.rows.append((label, results, job))

    def finish(self, score: bool = True) -> Evaluation:
        """The evaluation, its rows in controller order; scored unless ``score=False``.

        A row whose worker died (a broken pool) is evaluated here instead, with a warning.
        """
        result = self.result
        for label, rows, job in self.rows:
            if isinstance(rows, Future):
                try:
                    rows = rows.result()
                except BrokenProcessPool as exc:
                    warnings.warn(f"the worker evaluating {label} stopped ({exc}); evaluating it here", stacklevel=2)
                    rows = evaluate_controller(*job)
            trace = rows[result.showcase].trace
            assert trace is not None
            result.traces[label] = trace
            result.per_scenario[label] = rows
            result.summary[label] = summarise(rows)
        return scored(result) if score else result


def start_evaluation(
    controllers: Sequence[str] | None = None,
    scenarios: int = 200,
    seed: int = 2024,
    project_config: str | Path | None = None,
    showcase: int = 0,
    progress: bool = True,
    trust_pickle: bool = False,
    env_kwargs: dict[str, Any] | None = None,
    soil: Any = None,
    suspension: str = "damped",
    labels_name: str | None = None,
    labels_dir: Path = SHIPPED_LABELS,
    save_labels: bool = False,
    executor: Executor | None = None,
) -> PendingEvaluation:
    """Start :func:`run_evaluation` (its arguments): everything is run here except, with an
    ``executor`` (a process pool), the trained policies, which are submitted to it
    (:func:`evaluate_controller`; the same results, as each controller's episodes depend only
    on the controller and the scenarios); :meth:`PendingEvaluation.finish` collects them. With
    ``finish(score=False)`` the scores, feasible-only success and common-set medians are left to
    :func:`scored` (its bootstrap intervals need ``scipy.stats``, whose import alone takes 1-2 s;
    :func:`evaluate` computes them in a worker process)."""
    check_suspension(suspension)
    if controllers is None:
        controllers = [c for c in DEFAULT_CONTROLLERS if not (suspension == "undamped" and c == "passive")]
    project = load_project_config(project_config)
    ev_cfg = project.get("evaluation", {})
    env_kwargs = {**ev_cfg.get("env_kwargs", {}), **SUSPENSIONS[suspension], **(env_kwargs or {})}
    params = tuned_controller_params()
    params.update(project.get("controllers", {}))
    scen = scenario_set(scenarios, seed, env_kwargs, soil)
    if not 0 <= showcase < len(scen):
        raise ValueError(f"--showcase must index a scenario in [0, {len(scen) - 1}], got {showcase}")
    result = Evaluation({}, {}, {}, {}, scen, seed, showcase, suspension, env_kwargs)
    from .oracle import rollout

    cfg = EnvConfig(**env_kwargs)
    arrays = scenario_arrays(scen)
    zero = np.zeros((len(scen), 1))
    result.passive_returns = rollout(cfg, arrays, zero).ret
    recipe = scenario_recipe(scenarios, seed, env_kwargs, soil)
    name = labels_name or suspension

    def oracle(replan: bool = False) -> Labels | None:
        return find_oracle(
            recipe, scen, env_kwargs, name, ORACLE in controllers, progress, labels_dir, save_labels, replan
        )

    result.oracle = oracle()
    pending = PendingEvaluation(result)
    for spec in resolve_specs(controllers, suspension):
        label = controller_label(spec)
        if spec == ORACLE:
            assert result.oracle is not None
            try:
                results, result.oracle_replay = _replay(result.oracle, scen, env_kwargs, showcase, progress)
            except StaleLabels:
                if result.oracle.origin != "cached plans":
                    raise
                result.oracle = oracle(replan=True)  # cached plans of an older physics: plan them again
                assert result.oracle is not None
                results, result.oracle_replay = _replay(result.oracle, scen, env_kwargs, showcase, progress)
            result.descriptions[label] = f"oracle (knows the soil; {result.oracle.origin})"
            pending.add(label, results)
            continue
        if executor is not None and is_policy(spec):
            job = (spec, params, trust_pickle, scen, env_kwargs, showcase)
            try:
                pending.add(label, executor.submit(evaluate_controller, *job), job)
                result.descriptions[label] = label
                continue
            except BrokenProcessPool:  # a worker died: evaluated here
                pass
        results, result.descriptions[label] = _evaluate_here(
            spec, params, trust_pickle, scen, env_kwargs, showcase, label if progress else None
        )
        pending.add(label, results)
    return pending


def _replay(
    labels: Labels, scen: Sequence[Scenario], env_kwargs: dict[str, Any], showcase: int, progress: bool
) -> tuple[list[EpisodeResult], ReplayCheck]:
    """The oracle's plans replayed open loop, and how they compare with their labels."""
    ctl = PlanReplay(labels, f"oracle (knows the soil; {labels.origin})")
    results = run_batch(ctl, lambda: ctl, scen, env_kwargs, showcase, ORACLE if progress else None)
    return results, check_replay(labels, results)


def scored(result: Evaluation) -> Evaluation:
    """``result`` with the feasible-only success, normalised scores and common-set medians of
    every row added (in place; returned, so that a worker process can send it back)."""
    success = {k: np.array([r.success for r in v]) for k, v in result.per_scenario.items()}
    feasible = result.oracle.success if result.oracle is not None else None
    actuated = [k for k in success if k not in ZERO_FORCE]
    common = np.ones(len(result.scenarios), dtype=bool)
    for k in actuated:
        common &= success[k]
    if feasible is not None:
        common &= feasible
    result.common = common
    ref_success = success.get(REFERENCE)
    for label, res in result.per_scenario.items():
        s = result.summary[label]
        if ref_success is not None:  # paired over scenarios: does this controller beat the reference?
            diff = success[label].astype(float) - ref_success.astype(float)
            s["success_vs_ref"] = float(diff.mean())
            s["success_vs_ref_lo"], s["success_vs_ref_hi"] = bootstrap_interval(diff, sample_mean)
        s["success_feasible"] = (
            float(success[label][feasible].mean()) if feasible is not None and feasible.any() else math.nan
        )
        rows = common & success[label]
        s["common_count"] = float(rows.sum())
        for key, attr in COMMON_METRICS:
            values = np.array([getattr(r, attr) for r in res])[rows]
            s[key] = float(np.median(values)) if values.size else math.nan
        if result.oracle is not None:
            sc = normalized_scores(np.array([r.ret for r in res]), result.passive_returns, result.oracle.returns)
            result.scores[label] = sc
            s.update(score_summary(sc))
        if result.oracle is not None and ORACLE in result.per_scenario:
            both = success[label] & success[ORACLE]
            mine = np.array([r.energy for r in res])[both]
            ref = np.array([r.energy for r in result.per_scenario[ORACLE]])[both]
            t_mine = np.array([r.time for r in res])[both]
            t_ref = np.array([r.time for r in result.per_scenario[ORACLE]])[both]
            s["both_with_oracle"] = float(both.sum())
            med_ref = float(np.median(ref)) if both.any() else math.nan
            s["energy_vs_oracle"] = float(np.median(mine)) / med_ref if both.any() and med_ref > 0 else math.nan
            s["time_vs_oracle_s"] = float(np.median(t_mine) - np.median(t_ref)) if both.any() else math.nan
    return result


def _ci(s: dict[str, float], key: str, percent: bool = False) -> str:
    if math.isnan(s.get(key, math.nan)):
        return "-"
    if percent:
        return f"{100 * s[key]:+.1f} [{100 * s[key + '_lo']:+.1f}, {100 * s[key + '_hi']:+.1f}]"
    return f"{s[key]:.2f} [{s[key + '_lo']:.2f}, {s[key + '_hi']:.2f}]"


def markdown_table(result: Evaluation) -> str:
    """The main table of one suspension setting (Markdown)."""
    n_feasible = int(result.oracle.success.sum()) if result.oracle is not None else None
    n_common = int(result.common.sum())
    n_scored = int(np.isfinite(next(iter(result.scores.values()))).sum()) if result.scores else 0
    feas = f"success on oracle-feasible ({n_feasible})" if n_feasible is not None else "success on oracle-feasible"
    head = [
        "controller",
        "success",
        "vs reference [points, 95 % CI]",
        feas,
        f"score mean [95 % CI] ({n_scored} scored)",
        "score IQM [95 % CI]",
        f"t pull-out [s] ({n_common} common)",
        "energy [J]",
        "peak accel [m/s^2]",
        "final rut [mm]",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, s in result.summary.items():
        star = " *" if name in ZERO_FORCE and s["common_count"] < n_common else ""
        cells = [
            result.descriptions.get(name, name),
            f"{s['success_rate']:.1%}",
            _ci(s, "success_vs_ref", percent=True) if name != REFERENCE else "(reference)",
            _fmt(s["success_feasible"], "{:.1%}"),
            _ci(s, "score_mean"),
            _ci(s, "score_iqm"),
            _fmt(s["time_common_s"], "{:.2f}") + star,
            _fmt(s["energy_common_J"], "{:.1f}"),
            _fmt(s["peak_accel_common_mps2"], "{:.1f}"),
            _fmt(s["final_rut_common_m"], "mm"),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def oracle_table(result: Evaluation) -> str:
    """Each controller against the oracle on the scenarios both solve (Markdown)."""
    lines = [
        "| controller | solved by both | median energy / oracle's | median time - oracle's [s] |",
        "|---|---|---|---|",
    ]
    for name, s in result.summary.items():
        if name == ORACLE or "both_with_oracle" not in s:
            continue
        lines.append(
            f"| {name} | {int(s['both_with_oracle'])} | {_fmt(s['energy_vs_oracle'], '{:.2f}')} | "
            f"{_fmt(s['time_vs_oracle_s'], '{:+.3f}')} |"
        )
    return "\n".join(lines)


def report_markdown(results: Sequence[Evaluation]) -> str:
    """``results.md``: per suspension, the main table, notes and the oracle comparison."""
    parts = []
    for ev in results:
        n = len(ev.scenarios)
        parts.append(f"#### {SUSPENSION_TITLES[ev.suspension]} ({ev.suspension})\n")
        parts.append(f"{n} scenarios, seed {ev.seed}.\n")
        parts.append(markdown_table(ev))
        notes = [
            "Score: (R - R_passive) / (R_oracle - R_passive) per scenario, R_passive = zero force on this rover; "
            "mean and interquartile mean over the scored scenarios (those where the oracle gains at least "
            "0.5 over zero force; agents/scores.py) with 95 % percentile bootstrap intervals.",
            f"vs reference: success minus that of {REFERENCE} (no actuator, damping 0), paired over the scenarios, "
            "in percentage points with a 95 % bootstrap interval: an interval above 0 beats the paper's rover.",
            f"Time, energy, peak acceleration and final rut: medians over the {int(ev.common.sum())} scenarios that "
            "every actuated controller and the oracle solve (* a zero-force row: over those of them it solves).",
        ]
        if ev.oracle is not None:
            replay = f" ({ev.oracle.origin}: {ev.oracle_replay.summary()})" if ev.oracle_replay is not None else ""
            notes.append(
                f"Oracle: {ev.summary.get(ORACLE, {}).get('success_rate', float('nan')):.1%} success; "
                f"{int(ev.oracle.success.sum())}/{n} scenarios feasible{replay}."
            )
        parts.append("\n" + "\n".join(f"- {x}" for x in notes) + "\n")
        if ORACLE in ev.summary:
            parts.append("Against the oracle, on the scenarios both solve:\n")
            parts.append(oracle_table(ev) + "\n")
    return "\n".join(parts)


def evaluate(
    controllers: Sequence[str] | None = None,
    scenarios: int = 200,
    seed: int = 2024,
    out: str | Path | None = None,
    project_config: str | Path | None = None,
    showcase: int = 0,
    progress: bool = True,
    force: bool = False,
    trust_pickle: bool = False,
    soil: Any = None,
    suspensions: Sequence[str] = tuple(SUSPENSIONS),
    env_kwargs: dict[str, Any] | None = None,
    figure_workers: int = 1,
) -> dict[str, dict[str, dict[str, float]]]:
    """Run the evaluation; returns ``{suspension: {controller: metrics}}`` and writes the files into ``out``.

    ``out`` defaults to a new ``results/eval-<time>`` folder; an existing results or run folder
    is refused unless ``force``. ``env_kwargs`` are merged over the project config's and the
    setting's (a sweep trial evaluates on its own env setting; see :func:`suspension_for`).

    ``figure_workers`` (1 or 2): with 2, two worker processes import matplotlib while the first
    setting is evaluated and draw each setting's figures while the next one is evaluated (the
    same files; ``rover-soil evaluate`` does this when it has two cores). They are
    ``forkserver`` processes, which import the caller's main module: a script that passes 2
    must guard its entry point with ``if __name__ == "__main__":``, as for any
    ``multiprocessing`` code. With 1, the figures are drawn in this process after the evaluation.
    """
    if figure_workers not in (1, 2):
        raise ValueError(f"figure_workers must be 1 or 2, got {figure_workers!r}")
    from .loading import looks_like_run

    for name in suspensions:
        check_suspension(name)
    out = Path(out) if out is not None else default_out()
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out}: exists and is not a folder")
    if looks_like_run(out) and not force:
        raise ValueError(f"--out {out}: already holds results or a run; pass --force to overwrite its results")
    # The figures take half of the main job's time on one core.
    workers = FigureWorkers(out) if figure_workers > 1 and main_reimportable() else None
    results: list[Evaluation] = []
    try:
        # Every setting is started before any is finished: with workers, this process evaluates
        # the classical controllers and the oracle of each while the workers run the policies.
        pending = [
            start_evaluation(
                controllers,
                scenarios,
                seed,
                project_config,
                showcase,
                progress,
                trust_pickle,
                env_kwargs=env_kwargs,
                soil=soil,
                suspension=name,
                executor=workers.pool if workers is not None else None,
            )
            for name in suspensions
        ]
        for started in pending:
            ev = started.finish(score=workers is None)
            results.append(ev)
            out.mkdir(parents=True, exist_ok=True)  # once an evaluation has succeeded
            if workers is not None:
                workers.submit(ev)
        if workers is not None:
            results = workers.collect(results)
        else:
            draw_figures(out, results)
        _write(out, results)
    except BaseException:  # Ctrl-C or a failure: stop the workers now
        if workers is not None:
            workers.stop()
        raise
    return {ev.suspension: ev.summary for ev in results}


def default_out() -> Path:
    """A new results folder ``results/eval-<YYYYmmdd-HHMMSS>`` under the current directory."""
    import time

    return Path("results") / f"eval-{time.strftime('%Y%m%d-%H%M%S')}"


#: Columns of results.csv after ``suspension`` and ``controller``.
SUMMARY_COLUMNS = (
    "success_rate",
    "success_feasible",
    "success_vs_ref",
    "success_vs_ref_lo",
    "success_vs_ref_hi",
    "score_mean",
    "score_mean_lo",
    "score_mean_hi",
    "score_iqm",
    "score_iqm_lo",
    "score_iqm_hi",
    "scored",
    "common_count",
    *[k for k, _ in COMMON_METRICS],
    "both_with_oracle",
    "energy_vs_oracle",
    "time_vs_oracle_s",
    "time_median_s",
    "time_p90_s",
    "impact_sinkage_m",
    "peak_accel_mps2",
    "energy_J",
    "final_rut_m",
    "buried",
    "return_mean",
)
#: Columns of per_scenario.csv.
PER_SCENARIO_COLUMNS = (
    "suspension",
    "scenario",
    "controller",
    "n",
    "k1_Pa",
    "k2_N_per_m3",
    "drop_height_m",
    "success",
    "oracle_feasible",
    "oracle_clearance_shortfall_mm",
    "oracle_cm_shortfall_mm",
    "return",
    "passive_return",
    "score",
    "time_s",
    "energy_J",
    "peak_accel_mps2",
    "impact_sinkage_m",
    "final_rut_m",
    "buried",
    "in_common_set",
)


def _shortfall_mm(labels: Labels | None, i: int, key: str) -> float | str:
    return "" if labels is None else 1e3 * float(labels.results[i][key])


def per_scenario_rows(ev: Evaluation) -> list[dict[str, Any]]:
    """One row per scenario and controller (the columns of :data:`PER_SCENARIO_COLUMNS`)."""
    rows = []
    feasible = ev.oracle.success if ev.oracle is not None else None
    for label, res in ev.per_scenario.items():
        scores = ev.scores.get(label)
        for i, (sc, r) in enumerate(zip(ev.scenarios, res)):
            rows.append(
                {
                    "suspension": ev.suspension,
                    "scenario": i,
                    "controller": label,
                    "n": sc.n,
                    "k1_Pa": sc.k1,
                    "k2_N_per_m3": sc.k2,
                    "drop_height_m": sc.drop_height,
                    "success": int(r.success),
                    "oracle_feasible": "" if feasible is None else int(feasible[i]),
                    # the oracle's closest approach (0 where it succeeds) [mm]
                    "oracle_clearance_shortfall_mm": _shortfall_mm(ev.oracle, i, "clearance_shortfall"),
                    "oracle_cm_shortfall_mm": _shortfall_mm(ev.oracle, i, "cm_shortfall"),
                    "return": r.ret,
                    "passive_return": float(ev.passive_returns[i]),
                    "score": "" if scores is None or not np.isfinite(scores[i]) else float(scores[i]),
                    "time_s": r.time,
                    "energy_J": r.energy,
                    "peak_accel_mps2": r.peak_accel,
                    "impact_sinkage_m": r.impact_sinkage,
                    "final_rut_m": r.final_rut,
                    "buried": int(r.buried),
                    "in_common_set": int(ev.common[i]),
                }
            )
    return rows


def _write(out: Path, results: Sequence[Evaluation]) -> None:
    """The tables: ``results.md``, ``results.csv`` and ``per_scenario.csv``."""
    (out / "results.md").write_text(report_markdown(results))
    with (out / "results.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["suspension", "controller", *SUMMARY_COLUMNS])
        for ev in results:
            for name, s in ev.summary.items():
                w.writerow([ev.suspension, name, *[s.get(k, "") for k in SUMMARY_COLUMNS]])
    with (out / "per_scenario.csv").open("w", newline="") as fh:
        dw = csv.DictWriter(fh, fieldnames=list(PER_SCENARIO_COLUMNS))
        dw.writeheader()
        for ev in results:
            dw.writerows(per_scenario_rows(ev))


def figure_jobs(out: Path, ev: Evaluation) -> list[tuple[Callable[..., Path], dict[str, Any]]]:
    """The figures of one setting as ``(function of agents.plots, keyword arguments)``: plain data,
    so a worker process can draw them (``success_vs_soil_<setting>.png``, ``timeseries_<setting>.png``)."""
    from .plots import success_vs_soil, timeseries

    scen, showcase = list(ev.scenarios), ev.showcase
    title = f"RoverSoilDrop-v0 evaluation ({ev.suspension}), {len(scen)} scenarios, seed {ev.seed}"
    pullout = {name: res[showcase].time if res[showcase].success else None for name, res in ev.per_scenario.items()}
    return [
        (
            success_vs_soil,
            {
                "successes": {name: [r.success for r in res] for name, res in ev.per_scenario.items()},
                "scenarios": scen,
                "out": out / f"success_vs_soil_{ev.suspension}.png",
                "title": f"Success rate against soil and drop height: {title}",
            },
        ),
        (
            timeseries,
            {
                "traces": ev.traces,
                "scenario": scen[showcase],
                "out": out / f"timeseries_{ev.suspension}.png",
                "pullout": pullout,
                "title": f"Scenario {showcase} of the {title}",
            },
        ),
    ]


def draw_figures(out: Path, results: Sequence[Evaluation]) -> None:
    """Draw every setting's figures in this process."""
    for draw, kwargs in (job for ev in results for job in figure_jobs(out, ev)):
        draw(**kwargs)


def main_reimportable() -> bool:
    """Whether a ``forkserver`` worker can import this process's main module: a module run with
    ``-m``, a script file, or none (``-c``, the interpreter, a notebook); not a script read from
    standard input (``python - < script.py``)."""
    main = sys.modules.get("__main__")
    if getattr(getattr(main, "__spec__", None), "name", None):
        return True
    path = getattr(main, "__file__", None)
    return path is None or Path(path).is_file()


class FigureWorkers:
    """Scores each evaluated setting and draws its figures in two worker processes
    (:func:`figure_pool`) while the next setting is evaluated.

    If the pool breaks (a worker killed, say by the out-of-memory killer), :meth:`collect` warns
    and does the work in this process: the same files, only later.
    """

    def __init__(self, out: Path) -> None:
        self.out = out
        self.pool: ProcessPoolExecutor | None = figure_pool()
        self.scoring: list[Future[Evaluation]] = []
        self.figures: list[Future[Path]] = []

    def submit(self, ev: Evaluation) -> None:
        """Queue the scoring and the figures of ``ev`` (evaluated with ``score=False``)."""
        if self.pool is None:
            return
        try:
            self.scoring.append(self.pool.submit(scored, ev))
            self.figures += [self.pool.submit(draw, **kwargs) for draw, kwargs in figure_jobs(self.out, ev)]
        except BrokenProcessPool:
            self.stop()

    def collect(self, results: Sequence[Evaluation]) -> list[Evaluation]:
        """The scored ``results``, once every figure is drawn."""
        try:
            if self.pool is None:
                raise BrokenProcessPool("stopped")
            done = [future.result() for future in self.scoring]
            for future in self.figures:
                future.result()
        except BrokenProcessPool as exc:
            warnings.warn(f"the figure workers stopped ({exc}); scoring and drawing in this process", stacklevel=2)
            self.stop()
            done = [scored(ev) for ev in results]
            draw_figures(self.out, done)
            return done
        self.pool.shutdown(wait=True)
        self.pool = None
        return done

    def stop(self) -> None:
        """Stop the workers now (Ctrl-C, a failure, a broken pool)."""
        if self.pool is not None:
            stop_pool(self.pool)
            self.pool = None


def figure_pool() -> ProcessPoolExecutor:
    """Two workers that score the settings and draw their figures, started now (the executor
    would start them only when the first job is submitted).

    The forkserver that forks them preloads :mod:`agents.worker_preload` (torch, SB3, scipy.stats,
    pyplot, fonts) unless it is running already, so they start with it in memory.
    """
    import multiprocessing
    import threading

    multiprocessing.set_forkserver_preload(["agents.worker_preload"])
    pool = process_pool(2)

    def start() -> None:
        for _ in range(2):
            pool.submit(warm_up_worker)

    # Starting a worker waits for the forkserver's preload (4 s); the evaluation goes on meanwhile.
    threading.Thread(target=start, name="figure-workers", daemon=True).start()
    return pool


def warm_up_worker() -> None:
    """Import what a worker of :func:`figure_pool` needs (nothing to do when it was preloaded)."""
    from . import worker_preload  # noqa: F401


def build_parser() -> argparse.ArgumentParser:
    from .cli import command_parser

    p = command_parser("evaluate", __doc__.split("\n\n")[0])
    p.add_argument(
        "--controllers",
        nargs="+",
        metavar="NAME",
        help="classical: passive, passive-undamped, pump, capacity-pump; trained: ppo, sac (shipped), "
        "ppo:RUN_DIR, sac:RUN_DIR; oracle (default: all of "
        + ", ".join(DEFAULT_CONTROLLERS)
        + "; passive is the reference in the undamped setting)",
    )
    p.add_argument(
        "--suspension",
        nargs="+",
        choices=list(SUSPENSIONS),
        default=list(SUSPENSIONS),
        help="damped: damping 0.3 with the actuator; undamped: damping 0 with the actuator",
    )
    p.add_argument("--scenarios", type=int, help="number of scenarios (default: project config, else 200)")
    p.add_argument("--seed", type=int, help="evaluation seed (default: project config, else 2024)")
    p.add_argument("--out", help="results folder (default: a new results/eval-<time>)")
    p.add_argument("--force", action="store_true", help="overwrite the results already in --out")
    p.add_argument(
        "--trust-pickle", action="store_true", help="allow pickled files in policy folders (runs their code)"
    )
    p.add_argument("--project-config", help="project config (default: configs/project.yml when present)")
    p.add_argument("--showcase", type=int, default=0, help="index of the scenario plotted as time series")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--soil", help="fix every scenario's soil: a preset name or a soil file (.yml/.json)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    for name in ("scenarios", "seed"):
        value = getattr(args, name)
        if value is not None and value < (1 if name == "scenarios" else 0):
            parser.error(f"--{name} must be >= {1 if name == 'scenarios' else 0}, got {value}")
    out = Path(args.out) if args.out else default_out()
    try:
        ev_cfg = load_project_config(args.project_config).get("evaluation", {})
        evaluate(
            args.controllers,
            args.scenarios if args.scenarios is not None else int(ev_cfg.get("scenarios", 200)),
            args.seed if args.seed is not None else int(ev_cfg.get("seed", 2024)),
            out,
            args.project_config,
            args.showcase,
            progress=not args.no_progress,
            force=args.force,
            trust_pickle=args.trust_pickle,
            soil=args.soil,
            suspensions=list(dict.fromkeys(args.suspension)),
            figure_workers=min(2, available_workers()),
        )
    except (ConfigError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return BAD_INPUT
    print((out / "results.md").read_text())
    print(f"written to {out}")
    return 0


if __name__ == "__main__":
    from .cli import run_module

    raise SystemExit(run_module("agents.evaluate"))
