"""Training levels (the env argument ``levels``, as Procgen's num_levels) and the generalisation
split (agents.evaluation.generalisation)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rover_soil_env  # noqa: F401
from rover_soil_env.envs.config import EnvConfig, level_scenarios
from rover_soil_env.envs.spec import ENV_ID


def test_levels_replay_a_finite_set_of_scenarios():
    env = gym.make(ENV_ID, levels=3)
    cfg = EnvConfig(levels=3)
    seen: dict[int, set[tuple[float, ...]]] = {}
    for seed in range(20):
        _, info = env.reset(seed=seed)
        level = info["level"]
        assert 0 <= level < 3
        seen.setdefault(level, set()).add((info["soil_n"], info["soil_k1"], info["soil_k2"], info["drop_height"]))
        # independent: the level's scenario is the first draw of its own stream
        ref = level_scenarios(np.array([level]), cfg)
        assert (info["soil_n"], info["soil_k2"], info["drop_height"]) == (ref.n[0], ref.k2[0], ref.drop_height[0])
    assert set(seen) == {0, 1, 2} and all(len(v) == 1 for v in seen.values())
    _, info = env.reset(seed=0, options={"soil": "dry_sand"})  # a given soil is not a level
    assert info["level"] == -1
    venv = gym.make_vec(ENV_ID, num_envs=8, levels=3)
    _, vinfo = venv.reset(seed=1)
    ref = level_scenarios(vinfo["level"], cfg)
    assert np.array_equal(vinfo["soil_k1"], ref.k1) and np.array_equal(vinfo["drop_height"], ref.drop_height)
    for _ in range(300):  # autoresets draw levels too
        *_, vinfo = venv.step(np.zeros((8, 1), dtype=np.float32))
    assert set(np.unique(vinfo["level"])) <= {0, 1, 2}
    _, plain = gym.make(ENV_ID).reset(seed=0)
    assert "level" not in plain  # without levels the info is RoverSoilDrop-v0's


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, 10**7, "500"])
def test_bad_levels_are_refused_naming_the_argument(bad):
    with pytest.raises(ValueError, match=r"levels must be None or an integer in \[1, 1000000\]"):
        EnvConfig(levels=bad)


def test_the_split_on_the_shipped_sets_and_its_gaps():
    from agents.control.rollout import open_loop, play
    from agents.evaluation.generalisation import SETS, gap_table, split_evaluations
    from agents.evaluation.results import ORACLE

    split = split_evaluations(["passive"], levels=500)
    assert [ev.oracle.origin for ev in split["train"] + split["rovers"]] == ["shipped plans"] * 2
    table, rows = gap_table(split, reps=500)
    assert len(table.splitlines()) == 2 + 2 * 2  # header, rule, and success and SWC of passive and the oracle
    by = {(r["controller"], r["metric"]): r for r in rows}
    for key, _ in SETS:  # the oracle's own plans score 1 on every set's feasible scenarios
        assert by[(ORACLE, "SWC")][key] == pytest.approx(1.0, abs=0.02)
    zero = by[("passive", "success")]
    for key, _ in SETS[1:]:
        # independent: the gap is the difference of the two sets' means; the point lies in its interval
        assert zero[f"gap_{key}"] == pytest.approx(zero["train"] - zero[key], abs=1e-12)
        assert zero[f"gap_{key}_lo"] <= zero[f"gap_{key}"] <= zero[f"gap_{key}_hi"]
    # independent: zero force replayed on the first 200 training levels through the runner
    cfg = EnvConfig(damping_ratio=0.3)
    scen = level_scenarios(np.arange(200), EnvConfig(damping_ratio=0.3, levels=500))
    assert zero["train"] == pytest.approx(play(cfg, scen, open_loop(np.zeros((200, 1)))).outcome.success.mean())
