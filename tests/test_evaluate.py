"""The evaluation (agents.evaluation.evaluate): deterministic outputs, figure workers, the shipped policies' headline,
an existing results folder, one soil and the out-of-distribution table."""

from __future__ import annotations

import csv
from unittest import mock

import pytest

import rover_soil_env  # noqa: F401

pytest.importorskip("stable_baselines3")

from agents.evaluation.evaluate import evaluate
from agents.training.policies import POLICY_DIR


def test_evaluation_is_deterministic_and_writes_outputs(tmp_path):
    names = ["passive-undamped", "passive", "pump", "capacity-pump", "sac"]
    a = evaluate(names, scenarios=5, seed=7, out=tmp_path / "a", progress=False, figure_workers=2)
    # b: all in this process (the default); a: the policy evaluated, the scores computed and the
    # figures drawn by two worker processes
    with mock.patch(
        "agents.evaluation.workers.figure_pool", side_effect=AssertionError("no pool with one figure worker")
    ):
        evaluate(names, scenarios=5, seed=7, out=tmp_path / "b", progress=False)
    for table in ("results.csv", "results.md", "per_scenario.csv"):  # a: scored in a worker, b: here
        assert (tmp_path / "a" / table).read_text() == (tmp_path / "b" / table).read_text(), table
    for png in sorted((tmp_path / "a").glob("*.png")):  # the same matplotlib on the same machine: the same bytes
        assert png.read_bytes() == (tmp_path / "b" / png.name).read_bytes(), png.name
    assert list(a) == ["damped", "undamped"]  # both suspension settings by default
    for f in ("results.md", "results.csv", "per_scenario.csv"):
        assert (tmp_path / "a" / f).is_file()
    for setting in ("damped", "undamped"):
        for f in ("success_vs_soil", "timeseries"):
            assert (tmp_path / "a" / f"{f}_{setting}.png").is_file()
    rows = list(csv.DictReader((tmp_path / "a" / "results.csv").open()))
    assert [(r["suspension"], r["controller"]) for r in rows][:2] == [
        ("damped", "passive-undamped"),
        ("damped", "passive"),
    ]
    # independent: passive-undamped is the same rover and controller in both settings
    ref = [r for r in rows if r["controller"] == "passive-undamped"]
    assert ref[0]["success_rate"] == ref[1]["success_rate"] and ref[0]["return_mean"] == ref[1]["return_mean"]


def test_evaluation_finishes_in_process_when_the_figure_workers_die(tmp_path):
    """A worker killed (say by the out-of-memory killer): a warning, then the same files."""
    import os
    import types

    from agents.evaluation import workers as ev

    real_pool = ev.figure_pool

    def dying_pool():
        pool = real_pool()
        pool.submit(os.getpid).result()
        for proc in list(pool._processes.values()):
            proc.kill()
        return pool

    names = ["passive", "pump"]
    with mock.patch.object(ev, "figure_pool", dying_pool), pytest.warns(UserWarning, match="figure workers stopped"):
        evaluate(names, scenarios=3, seed=7, out=tmp_path / "a", progress=False, figure_workers=2)
    evaluate(names, scenarios=3, seed=7, out=tmp_path / "b", progress=False)
    for f in sorted(p.name for p in (tmp_path / "b").iterdir()):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f
    # a script read from standard input cannot be imported by a worker: no pool is started then
    with mock.patch.dict("sys.modules", {"__main__": types.SimpleNamespace(__spec__=None, __file__="<stdin>")}):
        assert not ev.main_reimportable()
    with mock.patch.dict("sys.modules", {"__main__": types.SimpleNamespace(__spec__=None)}):  # -c, a notebook
        assert ev.main_reimportable()


def test_shipped_policies_beat_passive_on_held_out_scenarios(tmp_path):
    """The README's headline: the shipped policies succeed where the damped passive rover fails.

    Bounds: at least 85 % for each policy and at most 40 % for passive on the first 40 held-out
    scenarios (seed 2024); regression values (measured here: PPO 95.0 %, SAC 92.5 %,
    passive 32.5 %).
    """
    for algo in ("ppo", "sac"):
        assert (POLICY_DIR / algo / "model.zip").is_file(), f"the package must ship a trained {algo.upper()} policy"
    summary = evaluate(["passive", "ppo", "sac"], scenarios=40, seed=2024, out=tmp_path, progress=False)["damped"]
    rates = {name: s["success_rate"] for name, s in summary.items()}
    # regression values (the docstring above gives the measured rates)
    assert rates["passive"] <= 0.40
    assert rates["ppo (shipped)"] >= 0.85
    assert rates["sac (shipped)"] >= 0.85


def test_evaluate_refuses_an_existing_results_folder(tmp_path):
    from agents.evaluation.evaluate import evaluate

    out = tmp_path / "ev"
    evaluate(["passive"], scenarios=1, out=out, progress=False)
    with pytest.raises(ValueError, match="already holds results"):
        evaluate(["passive"], scenarios=1, out=out, progress=False)
    evaluate(["passive"], scenarios=1, out=out, progress=False, force=True)
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="not a folder"):
        evaluate(["passive"], scenarios=1, out=tmp_path / "file", progress=False)


def test_evaluation_on_one_soil_and_the_ood_table():
    from agents.evaluation.evaluate import run_evaluation
    from agents.evaluation.ood import CASES, ood_table

    result = run_evaluation(["passive"], scenarios=3, seed=1, progress=False, soil="cmu_sandbox_sand")
    assert set(result.scenarios.n) == {1.371} and len(set(result.scenarios.drop_height)) == 3
    table = ood_table(scenarios=2, controllers=["passive"])
    assert len(table.splitlines()) == 2 + len(CASES) and "preset cmu_sandbox_sand" in table


def test_the_energy_aware_policy_reaches_half_the_oracles_energy_score(tmp_path):
    """Issue 22's target: a shipped learner with SWE >= 0.5 on the default damped set that loses at
    most 1 point of success against the shipped PPO's 94.0 % (measured here: 93.0 %, SWE 0.564)."""
    from agents.evaluation.evaluate import run_evaluation

    ev = run_evaluation(["ppo", "ppo-energy", "oracle"], progress=False, suspension="damped")
    mine, ppo = ev.summary["ppo (shipped ppo-energy)"], ev.summary["ppo (shipped)"]
    assert mine["swe"] >= 0.5 and mine["success_rate"] >= ppo["success_rate"] - 0.01 - 1e-12
    assert mine["swe"] > ppo["swe"] + 0.2  # independent: the shipped PPO's 0.26 (docs/evaluation.md)
