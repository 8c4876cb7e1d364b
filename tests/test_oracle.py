"""The oracle's planner (agents.control.oracle)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import SMALL, _replay_in_plain_env

from agents.control.oracle import OracleSettings, plan_scenarios, record_closed_loop, seed_controllers
from agents.control.rollout import rollout
from agents.control.scenarios import repeat, scenario_set, take
from agents.control.suspensions import SUSPENSIONS
from rover_soil_env.envs.config import EnvConfig, Scenarios

# Scenario 26 of the default damped evaluation set (seed 2024): pump, capacity-pump, the shipped
# PPO and SAC and zero force all fail it (measured before the oracle existed); the oracle's
# search solves it (measured: CEM with 128 candidates, then refinement).
HARD = 26


def _one(index: int) -> Scenarios:
    return take(scenario_set(200, 2024, SUSPENSIONS["damped"]), np.array([index]))


def test_oracle_solves_a_known_feasible_scenario_that_passive_and_every_controller_fail():
    scen = _one(HARD)
    cfg = EnvConfig(**SUSPENSIONS["damped"])
    assert not rollout(cfg, scen, np.zeros((1, 1))).success[0]  # zero force fails
    # the classical controllers fail it (closed loop, recorded: their replay is their episode)
    labels = ["pump", "capacity-pump"]
    factories = [f for label, f in seed_controllers() if label in labels]
    recorded = record_closed_loop(cfg, scen, factories)[:, 0, :]
    assert not rollout(cfg, repeat(scen, np.array([2])), recorded).success.any()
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
