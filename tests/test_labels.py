"""The oracle's feasibility labels (agents.evaluation.labels): round trip, matching, replay, the cache and the shipped labels."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import SMALL, _replay_in_plain_env

import agents.evaluation.evaluate as evaluate_module
from agents.control.scenarios import scenario_set, take
from agents.control.suspensions import SUSPENSIONS
from agents.evaluation.evaluate import run_evaluation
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
from agents.evaluation.results import ORACLE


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


def test_shipped_labels_measure_the_closest_approach_after_the_impact():
    """Issue 22: scenarios 40 and 85 of the default damped set were labelled at a bounce of the
    first contact (13.3 and 12.3 mm, the centre of mass still falling); after the impact the
    oracle's best miss is about 29 and 16 mm."""
    labels = shipped_labels("damped")
    assert labels is not None
    for i in (40, 85):
        r = labels.results[i]
        assert not r["success"] and r["cm_shortfall"] > 0.0
        # regression value (measured here: 32.6 and 16.8 mm)
        assert r["clearance_shortfall"] + r["cm_shortfall"] > 0.015
    for r in labels.results:  # every result holds the numbers the scores read
        assert r["task_cost"] > 0.0 and r["energy"] >= 0.0 and r["time"] > 0.0


def test_labels_with_a_bad_result_are_refused(tmp_path):
    import json

    from rover_soil_env.files import FileFormatError

    labels = shipped_labels("undamped")
    assert labels is not None
    save_labels(labels, tmp_path, "x")
    doc = json.loads((tmp_path / "x.json").read_text())
    for key, value, message in (
        ("task_cost", -1.0, r"'task_cost' must be >= 0"),
        ("task_cost", None, r"'task_cost' must be a finite number"),
        ("energy", "1", r"'energy' must be a finite number"),
        ("success", 1, r"'success' must be true or false"),
    ):
        bad = json.loads(json.dumps(doc))
        bad["results"][3][key] = value
        (tmp_path / "y.json").write_text(json.dumps(bad))
        (tmp_path / "y.npz").write_bytes((tmp_path / "x.npz").read_bytes())
        with pytest.raises(FileFormatError, match=rf"result 3: {message}"):
            load_labels(tmp_path, "y")
    del doc["results"][0]["task_cost"]
    (tmp_path / "y.json").write_text(json.dumps(doc))
    with pytest.raises(FileFormatError, match=r"result 0: 'task_cost' must be a finite number, got None"):
        load_labels(tmp_path, "y")


def test_the_hard_tier_ships_labels_that_replay_and_its_thresholds():
    """RoverSoilDropHard-v0's evaluation set (200 scenarios, seed 2024): the oracle's shipped plans
    replay on any CPU, and the tier leaves the oracle >= 85 % and zero force <= 30 % (issue 22)."""
    from rover_soil_env.envs.spec import HARD_ENV_ID

    labels = shipped_labels("hard")
    assert labels is not None, (
        "ship the hard tier's labels: rover-soil oracle --suspension hard --out agents/data/oracle"
    )
    recipe = scenario_recipe(200, 2024, tier=HARD_ENV_ID)
    assert labels.mismatch(recipe, scenario_set(200, 2024, tier=HARD_ENV_ID), {}) is None
    ev = run_evaluation(["passive", "passive-undamped", ORACLE], progress=False, suspension="hard")
    assert ev.oracle is not None and ev.oracle.origin == "shipped plans"
    assert ev.oracle_replay is not None and len(ev.oracle_replay.differing) <= 2, ev.oracle_replay.summary()
    s = ev.summary
    # regression values (measured here: oracle 88.0 %, zero force 28.0 %, passive undamped 76.5 %)
    assert s[ORACLE]["success_rate"] >= 0.85 and s["passive"]["success_rate"] <= 0.30
    assert s["passive-undamped"]["success_rate"] <= 0.80  # above the 60 %: see docs/environment.md
    assert s[ORACLE]["swc"] == pytest.approx(1.0, abs=0.02)
