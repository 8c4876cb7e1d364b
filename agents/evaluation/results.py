"""What an evaluation measured: per-episode results, per-controller summaries, and their scoring."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import rover_soil_env  # noqa: F401  (registers the env)
from agents.control.rollout import Played
from agents.evaluation.labels import (
    Labels,
    ReplayCheck,
)
from agents.evaluation.scores import SCORES, bootstrap_interval, sample_mean, score_terms, summarise_columns
from rover_soil_env.envs.config import Scenarios

DEFAULT_CONTROLLERS = ("passive-undamped", "passive", "pump", "capacity-pump", "ppo", "ppo-energy", "sac", "oracle")


REFERENCE = "passive-undamped"


ORACLE = "oracle"


#: Controllers that apply no force: left out of the common solved set.
ZERO_FORCE = ("passive", "passive-undamped")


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
    task_return: float = 0.0
    task_cost: float = 0.0
    trace: dict[str, list] | None = field(default=None, repr=False)


def episode_results(played: Played, traced: int | None = None) -> list[EpisodeResult]:
    """The episodes of :func:`agents.control.rollout.play` one by one; ``traced`` gets the trace."""
    o = played.outcome
    return [
        EpisodeResult(
            success=bool(o.success[i]),
            steps=int(o.steps[i]),
            time=float(o.time[i]),
            impact_sinkage=float(o.impact_sinkage[i]),
            peak_accel=float(o.peak_accel[i]),
            energy=float(o.energy[i]),
            final_rut=float(o.final_rut[i]),
            buried=bool(o.buried[i]),
            ret=float(o.ret[i]),
            task_return=float(o.task_return[i]),
            task_cost=float(o.task_cost[i]),
            trace=played.trace if i == traced else None,
        )
        for i in range(len(o.ret))
    ]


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
        "task_return_mean": float(np.mean([r.task_return for r in results])),
    }


#: Medians over the common solved set: (key, EpisodeResult field).
COMMON_METRICS = (
    ("time_common_s", "time"),
    ("energy_common_J", "energy"),
    ("peak_accel_common_mps2", "peak_accel"),
    ("final_rut_common_m", "final_rut"),
)


@dataclass
class Evaluation:
    """What :func:`agents.evaluation.evaluate.run_evaluation` measured on one suspension setting.

    Attributes:
        summary: ``{label: metrics}``, in controller order (see :func:`summarise`, the score
            and common-set keys, and ``success_feasible``).
        descriptions: ``{label: description}`` (the controller and its parameters).
        per_scenario: ``{label: [EpisodeResult per scenario]}``.
        traces: ``{label: time series of the showcase scenario}``.
        scenarios: The scenario set.
        seed: Evaluation seed.
        showcase: Index of the scenario kept as time series.
        suspension: The setting (:data:`agents.control.suspensions.SUSPENSIONS`).
        env_kwargs: Env arguments of the setting (controllers may override some).
        oracle: The oracle's labels used for the scores (None when not available).
        oracle_replay: How its plans replayed on this machine (None when the oracle was not run).
        terms: ``{label: {score: per-scenario term}}`` of :data:`agents.evaluation.scores.SCORES`
            over the oracle-feasible scenarios, in their order (empty without oracle labels).
        common: Scenarios every actuated controller and the oracle solve, shape (S,).
    """

    summary: dict[str, dict[str, float]]
    descriptions: dict[str, str]
    per_scenario: dict[str, list[EpisodeResult]]
    traces: dict[str, dict[str, list]]
    scenarios: Scenarios
    seed: int
    showcase: int
    suspension: str = "damped"
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    oracle: Labels | None = None
    oracle_replay: ReplayCheck | None = None
    terms: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    common: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))


def scored(result: Evaluation) -> Evaluation:
    """``result`` with the scores, the feasible-only success, paired differences and common-set
    medians of every row added (in place; returned, so that a worker process can send it back)."""
    success = {k: np.array([r.success for r in v]) for k, v in result.per_scenario.items()}
    feasible = result.oracle.success if result.oracle is not None else None
    actuated = [k for k in success if k not in ZERO_FORCE]
    common = np.ones(len(result.scenarios.n), dtype=bool)
    for k in actuated:
        common &= success[k]
    if feasible is not None:
        common &= feasible
    result.common = common
    ref_success = success.get(REFERENCE)
    if feasible is not None:
        _score(result, success, feasible)
    for label, res in result.per_scenario.items():
        s = result.summary[label]
        if ref_success is not None:  # paired over scenarios: does this controller beat the reference?
            diff = success[label].astype(float) - ref_success.astype(float)
            s["success_vs_ref"] = float(diff.mean())
            s["success_vs_ref_lo"], s["success_vs_ref_hi"] = bootstrap_interval(diff, sample_mean)
        rows = common & success[label]
        s["common_count"] = float(rows.sum())
        for key, attr in COMMON_METRICS:
            values = np.array([getattr(r, attr) for r in res])[rows]
            s[key] = float(np.median(values)) if values.size else math.nan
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


def feasible_terms(result: Evaluation) -> dict[str, dict[str, np.ndarray]]:
    """Per controller, the per-scenario terms of every :data:`~agents.evaluation.scores.SCORES`
    entry over the oracle-feasible scenarios (empty without oracle labels; numpy only)."""
    if result.oracle is None:
        return {}
    feasible = result.oracle.success
    keys = {key for key, _ in SCORES.values()}
    star = {key: result.oracle.values(key)[feasible] for key in keys}
    out = {}
    for label, res in result.per_scenario.items():
        values = {key: np.array([getattr(r, key) for r in res])[feasible] for key in keys}
        out[label] = score_terms(np.array([r.success for r in res])[feasible], values, star)
    return out


def _score(result: Evaluation, success: dict[str, np.ndarray], feasible: np.ndarray) -> None:
    """SWC, SWE, SWT and the success on the feasible scenarios, with 95 % intervals and paired
    differences to the reference and to the oracle (its labels' terms, 1 by definition, when it
    was not played), into ``result.terms`` and the summaries."""
    result.terms = feasible_terms(result)
    columns = {
        label: {"success_feasible": success[label][feasible].astype(float), **terms}
        for label, terms in result.terms.items()
    }
    ones = np.ones(int(feasible.sum()))
    oracle = columns.get(ORACLE, {"success_feasible": ones, **{name: ones for name in SCORES}})
    for label, mine in columns.items():
        paired = dict(mine)
        for other, suffix in ((columns.get(REFERENCE), "vs_ref"), (oracle, "vs_oracle")):
            if other is not None:
                paired |= {
                    f"{k}_{suffix}": mine[k] - other[k]
                    for k in mine
                    if k != "success_feasible" or suffix == "vs_oracle"
                }
        result.summary[label].update(summarise_columns(paired))
