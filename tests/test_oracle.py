"""The oracle, its feasibility labels and the normalised scores of the evaluation."""

from __future__ import annotations

import csv
import dataclasses
import math
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats

import agents.evaluation.evaluate as evaluate_module
from agents.control.oracle import OracleSettings, plan_scenarios, record_closed_loop, seed_controllers
from agents.control.rollout import rollout
from agents.control.scenarios import scenario_set, take
from agents.control.suspensions import SUSPENSIONS
from agents.evaluation.evaluate import evaluate, run_evaluation
from agents.evaluation.labels import (
    RETURN_ATOL,
    SCENARIO_RTOL,
    StaleLabels,
    check_replay,
    load_labels,
    oracle_labels,
    save_labels,
    scenario_recipe,
    shipped_labels,
)
from agents.evaluation.report import PER_SCENARIO_COLUMNS
from agents.evaluation.results import ORACLE
from agents.evaluation.scores import bootstrap_interval, iqm, normalized_scores, score_summary
from rover_soil_env.envs.config import EnvConfig, Scenarios
from rover_soil_env.envs.spec import ENV_ID

SMALL = OracleSettings(population=16, rounds=2, hard_rounds=4, refine_passes=1)

# Scenario 26 of the default damped evaluation set (seed 2024): pump, capacity-pump, the shipped
# PPO and SAC and zero force all fail it (measured before the oracle existed); the oracle's
# search solves it (measured: CEM with 128 candidates, then refinement).
HARD = 26


def _one(index: int) -> Scenarios:
    return take(scenario_set(200, 2024, SUSPENSIONS["damped"]), np.array([index]))


def _replay_in_plain_env(scen: Scenarios, actions: np.ndarray, **env_kwargs) -> tuple[float, bool, int]:
    """The plan stepped through ``gym.make(ENV_ID)``: (return, pulled out, steps)."""
    env = gym.make(ENV_ID, **env_kwargs)
    options = {"soil": {"n": scen.n[0], "k1": scen.k1[0], "k2": scen.k2[0]}, "drop_height": scen.drop_height[0]}
    env.reset(seed=0, options=options)
    total, steps = 0.0, 0
    for a in actions:
        _, r, term, trunc, info = env.step(np.array([a], dtype=np.float32))
        total += r
        steps += 1
        if term or trunc:
            return total, bool(info["pulled_out"]), steps
    raise AssertionError("the episode did not end within the plan")


def test_oracle_solves_a_known_feasible_scenario_that_passive_and_every_controller_fail():
    scen = _one(HARD)
    cfg = EnvConfig(**SUSPENSIONS["damped"])
    assert not rollout(cfg, scen, np.zeros((1, 1))).success[0]  # zero force fails
    # the classical controllers fail it (closed loop, recorded: their replay is their episode)
    labels = ["pump", "capacity-pump"]
    factories = [f for label, f in seed_controllers() if label in labels]
    recorded = record_closed_loop(cfg, scen, factories)[:, 0, :]
    assert not rollout(cfg, Scenarios(*(np.repeat(x, 2) for x in scen)), recorded).success.any()
    (plan,) = plan_scenarios(scen, SUSPENSIONS["damped"], OracleSettings(population=128, rounds=8), workers=1)
    assert plan.outcome["success"], plan.outcome
    # its plan replays to the same episode in the plain env
    ret, success, steps = _replay_in_plain_env(scen, plan.actions, **SUSPENSIONS["damped"])
    # independent: the control period of 0.02 s (README) and the same episode replayed; round-off only
    assert success and steps * 0.02 == pytest.approx(plan.outcome["time"], abs=1e-12)
    assert ret == pytest.approx(plan.outcome["ret"], rel=1e-12, abs=1e-12)


def test_plans_do_not_depend_on_workers_or_batching():
    scen = scenario_set(4, 11)
    one = plan_scenarios(scen, {}, SMALL, workers=1, chunk=4)
    two = plan_scenarios(scen, {}, SMALL, workers=2, chunk=1)
    for a, b in zip(one, two):
        assert np.array_equal(a.actions, b.actions) and a.outcome == b.outcome


def test_failed_scenarios_report_the_closest_approach():
    """On a soil no rover escapes, the shortfalls are positive, finite and in millimetres."""
    scen = scenario_set(2, 3, soil="mars_dlr_simulant")
    plans = plan_scenarios(scen, SUSPENSIONS["damped"], SMALL, workers=1)
    for p in plans:
        o = p.outcome
        if not o["success"]:
            short = o["clearance_shortfall"] + o["cm_shortfall"]
            # regression value (measured here: 31 and 49 mm, both failed); 0.5 m rules out a unit slip
            # (the same shortfalls in millimetres read as metres)
            assert 0 < short < 0.5 and math.isfinite(short)
        else:
            assert o["clearance_shortfall"] == 0 and o["cm_shortfall"] == 0  # independent: a success has no shortfall


def test_labels_round_trip_match_and_stale_detection(tmp_path):
    scen = scenario_set(3, 5)
    recipe = scenario_recipe(3, 5)
    labels = oracle_labels(recipe, scen, {"damping_ratio": 0.3}, SMALL, workers=1, meta={"command": "test"})
    save_labels(labels, tmp_path, "damped")
    back = load_labels(tmp_path, "damped")
    assert back is not None and back.results == labels.results and np.array_equal(back.actions, labels.actions)
    assert back.recipe == recipe
    assert back.matches(recipe, scen, {"damping_ratio": 0.3}) and back.matches(recipe, scen, {})  # 0.3 is the default
    assert not back.matches(recipe, scen, {"damping_ratio": 0.0})
    assert not back.matches(scenario_recipe(3, 6), (scenario_set(3, 6)), {})
    assert not back.matches(scenario_recipe(3, 6), scen, {})  # same values, other recipe

    def plain_env(plans: np.ndarray) -> list[SimpleNamespace]:
        """Each plan stepped through gym.make(ENV_ID): a path independent of the rollout engine."""
        episodes = []
        for i in range(3):
            ret, ok, steps = _replay_in_plain_env(take(scen, np.array([i])), plans[i], damping_ratio=0.3)
            episodes.append(SimpleNamespace(ret=ret, success=ok, steps=steps))
        return episodes

    check = check_replay(labels, plain_env(back.actions))  # the plain env replays to the labels
    assert check.differing == () and check.reproduced == check.labelled == int(labels.success.sum())
    back.actions[:, :] = 0.0  # other plans (zero force) no longer replay to the labels
    other = plain_env(back.actions)
    with pytest.raises(StaleLabels, match="stale"):
        check_replay(labels, other)


def test_labels_match_scenario_values_to_a_tolerance_not_bit_for_bit():
    """A CPU without AVX-512 draws k1, k2 1 ulp away from the shipped values: they still match."""
    labels = shipped_labels("damped")
    assert labels is not None
    recipe, kw = labels.recipe, labels.env_kwargs
    ulp = labels.scenarios._replace(
        k1=np.nextafter(labels.scenarios.k1, np.inf), k2=np.nextafter(labels.scenarios.k2, -np.inf)
    )
    assert labels.matches(recipe, ulp, kw)
    # independent: 10x the stated tolerance on one value is a different set
    far = labels.scenarios._replace(k1=labels.scenarios.k1 * np.where(np.arange(200) == 7, 1 + 10 * SCENARIO_RTOL, 1))
    assert "k1 of scenario 7" in str(labels.mismatch(recipe, far, kw))
    assert not labels.matches(dataclasses.replace(recipe, seed=2025), labels.scenarios, kw)


def test_a_replay_that_flips_an_edge_case_is_reported_not_raised():
    labels = shipped_labels("damped")
    assert labels is not None
    from types import SimpleNamespace

    replay = [SimpleNamespace(success=r["success"], steps=int(r["steps"]), ret=r["ret"]) for r in labels.results]
    first = next(i for i, r in enumerate(labels.results) if r["success"])
    replay[first] = SimpleNamespace(success=False, steps=250, ret=-3.0)  # one edge case flipped
    replay[first + 1].ret += 0.5 * RETURN_ATOL  # independent: half the stated tolerance (round-off) must match
    check = check_replay(labels, replay)
    assert check.differing == (first,) and check.reproduced == check.labelled - 1
    assert check.summary().startswith(f"{check.labelled} labelled, {check.labelled - 1} reproduced on this machine")
    # independent: 12 of 200 (6 %), more than a last-bit change flips (the checker's stated limit)
    for i in [j for j in range(200) if j != first][:11]:
        replay[i] = SimpleNamespace(success=not labels.results[i]["success"], steps=1, ret=0.0)
    with pytest.raises(StaleLabels, match="12 of 200"):
        check_replay(labels, replay)


def test_plans_made_anew_are_cached_by_recipe_and_replayed(tmp_path, monkeypatch):
    monkeypatch.setenv("ROVER_SOIL_CACHE_DIR", str(tmp_path / "cache"))
    calls = []
    real = evaluate_module.oracle_labels

    def counted(*args, **kwargs):
        calls.append(args[0])
        return real(*args, **{**kwargs, "workers": 1})

    monkeypatch.setattr(evaluate_module, "oracle_labels", counted)
    monkeypatch.setattr(evaluate_module, "OracleSettings", lambda: SMALL)  # a small search keeps the test short
    first = run_evaluation([ORACLE], scenarios=3, seed=9, progress=False, suspension="damped", showcase=0)
    assert len(calls) == 1 and first.oracle is not None and first.oracle.origin == "planned now"
    assert len(list((tmp_path / "cache" / "oracle").glob("damped-*.json"))) == 1
    second = run_evaluation([ORACLE], scenarios=3, seed=9, progress=False, suspension="damped")
    assert len(calls) == 1, "the second run replays the cached plans"
    assert second.oracle is not None and second.oracle.origin == "cached plans"
    assert second.oracle_replay is not None and second.oracle_replay.differing == ()
    assert "cached plans" in second.descriptions[ORACLE]
    other = run_evaluation([ORACLE], scenarios=3, seed=10, progress=False, suspension="damped")
    assert len(calls) == 2 and other.oracle is not None and other.oracle.origin == "planned now"  # another recipe
    # stale cached plans (zero force instead of the plan) are planned again, not used
    (path,) = [p for p in (tmp_path / "cache" / "oracle").glob("damped-*.json") if '"seed": 9' in p.read_text()]
    cached = load_labels(path.parent, path.stem, origin="cached plans")
    assert cached is not None
    cached.actions[:] = 0.0
    cached.results = [{**r, "success": True, "steps": 1, "ret": 99.0} for r in cached.results]
    save_labels(cached, path.parent, path.stem)
    third = run_evaluation([ORACLE], scenarios=3, seed=9, progress=False, suspension="damped")
    assert len(calls) == 3 and third.oracle is not None and third.oracle.origin == "planned now"
    # independent: the same search on the same scenarios plans the same actions; round-off only
    assert third.per_scenario[ORACLE][0].ret == pytest.approx(first.per_scenario[ORACLE][0].ret, abs=1e-9)


def test_normalised_score_is_zero_for_passive_and_one_for_the_oracle_and_csv_agrees(tmp_path):
    summary = evaluate(
        ["passive", "pump", ORACLE], scenarios=8, seed=9, out=tmp_path, progress=False, suspensions=["damped"]
    )
    s = summary["damped"]
    # independent: the normalised score is 0 for passive and 1 for the oracle by its definition; round-off only
    assert s["passive"]["score_mean"] == 0.0 and s["passive"]["score_iqm"] == 0.0
    assert s[ORACLE]["score_mean"] == pytest.approx(1.0, abs=1e-12) and s[ORACLE]["success_feasible"] == 1.0
    with (tmp_path / "per_scenario.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert set(rows[0]) == set(PER_SCENARIO_COLUMNS)
    assert len(rows) == 3 * 8
    # independent (below): the per-scenario rows recomputed here; the summary's numbers, as written (default approx)
    for name, metrics in s.items():
        mine = [r for r in rows if r["controller"] == name]
        success = np.array([int(r["success"]) for r in mine])
        assert success.mean() == pytest.approx(metrics["success_rate"])
        feasible = np.array([int(r["oracle_feasible"]) for r in mine], dtype=bool)
        assert success[feasible].mean() == pytest.approx(metrics["success_feasible"])
        short = np.array([float(r["oracle_clearance_shortfall_mm"]) + float(r["oracle_cm_shortfall_mm"]) for r in mine])
        assert np.all(short[feasible] == 0) and np.all(short[~feasible] > 0)  # the closest approach of failures
        scores = np.array([float(r["score"]) for r in mine if r["score"] != ""])
        assert scores.mean() == pytest.approx(metrics["score_mean"], abs=1e-12)
        common = np.array([int(r["in_common_set"]) for r in mine], dtype=bool) & success.astype(bool)
        energy = np.array([float(r["energy_J"]) for r in mine])[common]
        assert np.median(energy) == pytest.approx(metrics["energy_common_J"])
    with (tmp_path / "results.csv").open() as fh:
        table = {r["controller"]: r for r in csv.DictReader(fh)}
    assert float(table["pump"]["success_rate"]) == pytest.approx(s["pump"]["success_rate"])


def test_normalised_scores_by_construction_and_without_headroom():
    passive = np.array([-5.0, 9.0, -2.0])
    oracle = np.array([9.0, 9.0, 8.0])
    assert np.array_equal(normalized_scores(passive, passive, oracle)[[0, 2]], [0.0, 0.0])
    assert np.array_equal(normalized_scores(oracle, passive, oracle)[[0, 2]], [1.0, 1.0])
    assert np.isnan(normalized_scores(oracle, passive, oracle)[1])  # no headroom: no score
    # independent: (2 - (-5)) / (9 - (-5)) = 0.5 by hand
    assert normalized_scores(np.array([2.0]), np.array([-5.0]), np.array([9.0]))[0] == pytest.approx(0.5)


def test_iqm_and_bootstrap_intervals_against_scipy_and_theory():
    rng = np.random.default_rng(0)
    x = rng.normal(1.0, 2.0, 400)
    assert float(iqm(x)) == pytest.approx(stats.trim_mean(x, 0.25))  # independent: scipy.stats.trim_mean
    assert float(iqm(np.arange(8.0))) == pytest.approx(np.mean(np.arange(2.0, 6.0)))  # independent: by hand
    lo, hi = bootstrap_interval(x, lambda v, axis=-1: np.mean(v, axis=axis))
    ref = stats.bootstrap((x,), np.mean, n_resamples=2000, method="percentile", rng=np.random.default_rng(0))
    # independent: scipy.stats.bootstrap, percentile method, the same generator and seed; round-off only
    assert (lo, hi) == pytest.approx((ref.confidence_interval.low, ref.confidence_interval.high), rel=1e-12)
    half = 1.96 * 2.0 / math.sqrt(400)  # the normal-theory interval of the mean
    # independent: normal theory with the true sd 2; regression value (measured here: width 0.993 x 2 half)
    assert hi - lo == pytest.approx(2 * half, rel=0.15)
    s = score_summary(x)
    assert s["score_mean_lo"] < s["score_mean"] < s["score_mean_hi"]
    assert s["score_iqm_lo"] < s["score_iqm"] < s["score_iqm_hi"] and s["scored"] == 400


@pytest.mark.parametrize("suspension", list(SUSPENSIONS))
def test_shipped_labels_are_for_the_default_set_and_replay(suspension):
    """On any CPU: the default set matches the shipped labels and every plan replays to its label."""
    labels = shipped_labels(suspension)
    assert labels is not None, "ship the oracle labels: rover-soil oracle --help"
    env_kwargs = SUSPENSIONS[suspension]
    recipe = scenario_recipe(200, 2024, env_kwargs)
    assert labels.mismatch(recipe, (scenario_set(200, 2024, env_kwargs)), env_kwargs) is None
    ev = run_evaluation([ORACLE], progress=False, suspension=suspension)
    assert ev.oracle is not None and ev.oracle.origin == "shipped plans"
    assert ev.descriptions[ORACLE] == "oracle (knows the soil; shipped plans)"
    assert ev.oracle_replay is not None and ev.oracle_replay.differing == (), ev.oracle_replay.summary()
    if suspension == "damped":
        # independent: issue 12's requirement, at least 188 of 200 at damping 0.3 (measured here: 188; undamped 200)
        assert labels.success.sum() >= 188
