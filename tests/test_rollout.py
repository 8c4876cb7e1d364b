"""The one episode runner, agents.control.rollout: against the public env, and its own contract."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rover_soil_env  # noqa: F401
from agents.control.controllers import Pump
from agents.control.rollout import TRACE_KEYS, batched, checked_actions, open_loop, per_rover, play, rollout
from agents.control.scenarios import row, scenario_set
from rover_soil_env.envs.config import EnvConfig
from rover_soil_env.envs.spec import ENV_ID

ENV = {"damping_ratio": 0.3}


def _plain_env(scenario, controller) -> tuple[float, bool, int, float]:
    """One episode of ``controller`` through gym.make(ENV_ID): (return, success, steps, energy)."""
    env = gym.make(ENV_ID, **ENV)
    soil = {"n": scenario.n, "k1": scenario.k1, "k2": scenario.k2}
    obs, _ = env.reset(seed=0, options={"soil": soil, "drop_height": scenario.drop_height})
    controller.reset(env.unwrapped.config)  # type: ignore[attr-defined]
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(controller.act(obs))
        total += float(reward)
        steps += 1
        if terminated or truncated:
            env.close()
            return total, bool(info["pulled_out"]), steps, float(info["actuator_work"])


def test_the_runner_plays_the_episodes_of_the_public_env():
    """A closed-loop controller through the runner and through gym.make give the same episodes."""
    scen = scenario_set(6, 7, ENV)
    cfg = EnvConfig(**ENV)
    copies = [Pump() for _ in range(6)]
    for c in copies:
        c.reset(cfg)
    outcome = play(cfg, scen, per_rover(copies)).outcome
    for i in range(6):
        ret, success, steps, energy = _plain_env(row(scen, i), Pump())
        assert bool(outcome.success[i]) == success and int(outcome.steps[i]) == steps
        # independent: the same compiled step on the same inputs; the sums differ in order only
        assert outcome.ret[i] == pytest.approx(ret, rel=1e-12, abs=1e-12)
        assert outcome.energy[i] == pytest.approx(energy, rel=1e-12, abs=1e-15)
    assert outcome.success.any() and not outcome.success.all()  # regression value (measured here: 5 of 6)


def test_threads_and_actor_kinds_do_not_change_the_episodes():
    scen = scenario_set(8, 3, ENV)
    cfg = EnvConfig(**ENV)
    plans = np.random.default_rng(0).uniform(-1, 1, (8, 250)).astype(np.float32)
    one = play(cfg, scen, open_loop(plans), num_threads=1).outcome
    two = play(cfg, scen, open_loop(plans), num_threads=2).outcome
    as_batch = play(cfg, scen, batched(lambda obs: plans[:, :1])).outcome  # the first action, held
    for k, v in one.arrays().items():
        assert np.array_equal(v, two.arrays()[k]), k
    held = np.repeat(plans[:, :1], 250, axis=1)
    assert np.array_equal(as_batch.ret, rollout(cfg, scen, held).ret)


def test_recorded_actions_trace_and_the_end_of_an_episode():
    scen = scenario_set(4, 11, ENV)
    cfg = EnvConfig(**ENV)
    plans = np.full((4, 250), 2.0, dtype=np.float32)  # out of range: clipped by the runner, recorded as given
    played = play(cfg, scen, open_loop(plans), trace=2, record=True)
    o, actions, trace = played.outcome, played.actions, played.trace
    assert actions is not None and trace is not None
    for i in range(4):
        n = int(o.steps[i])
        assert np.all(actions[i, :n] == 2.0) and np.all(actions[i, n:] == 0.0)
    assert set(trace) == {*TRACE_KEYS, "action"}
    assert all(len(v) == int(o.steps[2]) + 1 for v in trace.values())  # the reset, then one per period
    assert trace["action"][0] == 0.0 and set(trace["action"][1:]) == {1.0}
    assert np.array_equal(o.ret, rollout(cfg, scen, np.ones((4, 250))).ret)  # 2.0 acts as 1.0


def test_bad_actions_are_refused_naming_the_scenarios():
    live = np.array([True, True, False])
    assert checked_actions(np.array([[0.5], [1.0], [np.nan]]), 3, live).shape == (3,)  # an ended one is ignored
    with pytest.raises(ValueError, match=r"non-finite values at scenarios \[1\]"):
        checked_actions(np.array([0.0, np.inf, 0.0]), 3, live)
    with pytest.raises(ValueError, match=r"shape \(3, 1\)"):
        checked_actions(np.zeros((3, 2)), 3, live)


def test_closest_approach_is_zero_on_success_and_infinite_without_an_impact():
    scen = scenario_set(6, 7, ENV)
    cfg = EnvConfig(**ENV)
    o = rollout(cfg, scen, np.zeros((6, 1)))
    assert np.all(o.clearance_shortfall[o.success] == 0.0) and np.all(o.cm_shortfall[o.success] == 0.0)
    assert (~o.success).sum() == 5 and np.all(
        o.clearance_shortfall[~o.success] > 0.0
    )  # regression value (measured here: zero force fails 5 of 6, the wheel below)
    short = rollout(cfg, scen, np.zeros((6, 1)), max_steps=1)  # one period: still in the air or just landed
    assert np.all(np.isinf(short.clearance_shortfall))


def test_the_approach_counts_only_once_the_impact_is_over():
    """A wheel that leaves the soil while the body still falls (a bounce at first contact) has not
    ended the impact: its clearance then says nothing of an escape (issue 22: labels 40 and 85)."""
    from agents.control.rollout import EpisodeMetrics
    from rover_soil_env.envs.spec import N_REWARD_TERMS

    m = EpisodeMetrics(1)
    live, terms, acc = np.ones(1, bool), np.zeros((1, N_REWARD_TERMS)), np.zeros(1)

    def period(sinking: bool, v_cm: float, clear: float, cm: float) -> None:
        m.update(
            live,
            terms,
            acc,
            np.array([sinking]),
            np.array([v_cm]),
            np.array([0.04]),
            (np.array([clear]), np.array([cm])),
        )

    period(False, 1.0, 0.10, 0.05)  # falling in the air
    period(True, 0.8, 0.05, 0.03)  # first contact
    period(False, 0.5, 0.005, 0.0)  # bounced off the soil, the body still falling: not an approach
    assert np.isnan(m.clearance_shortfall[0]) and np.isnan(m.impact[0])
    period(True, 0.2, 0.04, 0.02)  # lands again
    period(False, -0.1, 0.03, 0.01)  # stuck, the centre of mass rising: the impact is over
    assert m.clearance_shortfall[0] == 0.03 and m.cm_shortfall[0] == 0.01 and m.impact[0] == 0.04
    period(False, 0.1, 0.02, 0.0)  # later and closer: counted, whatever the velocity now
    assert m.clearance_shortfall[0] == 0.02


def test_task_cost_and_return_are_the_reward_terms_without_bonus_and_shaping():
    scen = scenario_set(6, 7, ENV)
    cfg = EnvConfig(**ENV)
    played = play(cfg, scen, open_loop(np.full((6, 250), 0.5, dtype=np.float32)), trace=None)
    o = played.outcome
    env = gym.make(ENV_ID, **ENV)
    for i in range(6):  # independent: the public env's info terms, summed by hand
        sc = row(scen, i)
        env.reset(seed=0, options={"soil": {"n": sc.n, "k1": sc.k1, "k2": sc.k2}, "drop_height": sc.drop_height})
        cost = task = 0.0
        for _ in range(250):
            _, reward, terminated, truncated, info = env.step(np.array([0.5], dtype=np.float32))
            cost -= info["reward_time"] + info["reward_energy"] + info["reward_accel"] + info["reward_rut"]
            task += float(reward) - info["reward_progress"]
            if terminated or truncated:
                break
        assert o.task_cost[i] == pytest.approx(cost, rel=1e-12) and o.task_return[i] == pytest.approx(task, abs=1e-12)
        assert o.task_cost[i] > 0.0
