"""A sweep's statistics (agents.studies.report, ``rover-soil sweep-report``): bootstrap and aggregation."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import TINY_SWEEP as TINY

pytest.importorskip("stable_baselines3")
pytest.importorskip("rliable")

from agents.studies.config import load_sweep_config
from agents.studies.report import interval_estimates, mean_and_iqm, write_report


def test_bootstrap_interval_matches_scipy():
    """rliable's stratified percentile bootstrap of one task is scipy's percentile bootstrap.

    The two libraries draw different resamples, so the endpoints agree up to Monte-Carlo error:
    for B resamples the standard error of the 2.5 % quantile is sqrt(p (1 - p) / B) / f(q), with
    f the density of the bootstrap distribution there. For this sample (n = 20, s ~ 1, so the
    bootstrap distribution of the mean has sd ~ 0.22 and f(q) ~ 0.27) and B = 20,000 that is
    ~0.004 per library, ~0.006 for the difference: 0.03 is five standard errors, and under 4 %
    of the interval's width (~0.9), so a method or a confidence-level mistake (a basic or BCa
    interval, a 90 % level: endpoints off by >= 0.07 here) fails.
    """
    import scipy.stats

    x = np.random.default_rng(7).normal(0.5, 1.0, size=20)
    points, ours = interval_estimates({"x": x.reshape(-1, 1)}, mean_and_iqm, 20_000, seed=3)
    for j, func in enumerate((np.mean, lambda v, axis=-1: scipy.stats.trim_mean(v, 0.25, axis=axis))):
        ref = scipy.stats.bootstrap(
            (x,), func, n_resamples=20_000, method="percentile", confidence_level=0.95, random_state=11
        )
        assert points["x"][j] == pytest.approx(float(func(x)), abs=1e-12)  # independent: numpy / scipy; round-off
        # independent: five Monte-Carlo standard errors (the docstring); measured here: <= 0.0021 apart
        assert ours["x"][0, j] == pytest.approx(ref.confidence_interval.low, abs=0.03), j
        assert ours["x"][1, j] == pytest.approx(ref.confidence_interval.high, abs=0.03), j
    # seeded: the same seed gives the same interval, another seed another one
    a = interval_estimates({"x": x.reshape(-1, 1)}, mean_and_iqm, 2_000, seed=1)[1]["x"]
    b = interval_estimates({"x": x.reshape(-1, 1)}, mean_and_iqm, 2_000, seed=1)[1]["x"]
    c = interval_estimates({"x": x.reshape(-1, 1)}, mean_and_iqm, 2_000, seed=2)[1]["x"]
    assert np.array_equal(a, b) and not np.array_equal(a, c)


HELD_OUT = {"ppo": [0.9, 0.8, 0.95, 0.85, 0.7], "sac": [0.6, 0.9, 0.8, 0.75, 0.9]}


def _synthetic_study(tmp_path: Path) -> Path:
    """Two configurations (ppo, sac at damping 0.3) of five seeds, and one unfinished trial."""
    study = tmp_path / "study"
    cfg = load_sweep_config(TINY)
    doc = cfg.to_json()
    doc["baselines"] = []
    (study / "records").mkdir(parents=True)
    (study / "study.json").write_text(json.dumps(doc))
    steps = np.array([1000, 2000, 3000])
    for algo, scores in HELD_OUT.items():
        for seed, score in enumerate(scores):
            name = f"{algo}_s{seed}_x"
            run = study / "trials" / name
            run.mkdir(parents=True)
            successes = np.array([[score - 0.2] * 10, [score - 0.1] * 10, [score] * 10])
            np.savez(run / "evaluations.npz", timesteps=steps, results=np.zeros((3, 10)), successes=successes)
            record = {
                "trial": name,
                "algo": algo,
                "seed": seed,
                "env_kwargs": {"damping_ratio": 0.3},
                "swept": {"damping_ratio": 0.3},
                "attempts": [{"wall_time_s": 100.0 + seed, "cpu_time_s": 90.0}, {"wall_time_s": 10.0}],
                "final": {"heldout_success_rate": score},
            }
            (study / "records" / f"{name}.json").write_text(json.dumps(record))
    unfinished = {"trial": "ppo_s9_x", "algo": "ppo", "seed": 9, "swept": {"damping_ratio": 0.3}, "attempts": [{}]}
    (study / "records" / "ppo_s9_x.json").write_text(json.dumps(unfinished))
    return study


def test_report_aggregation_matches_a_hand_computation(tmp_path):
    study = _synthetic_study(tmp_path)
    out = write_report(study, reps=2_000, seed=0, baselines=False, curve_reps=300)
    rows = {r["configuration"]: r for r in csv.DictReader((out / "configurations.csv").open())}
    assert sorted(rows) == ["ppo damping_ratio=0.3", "sac damping_ratio=0.3"]
    # independent (below): the synthetic study's values by hand (default approx for float round-off)
    for algo, scores in HELD_OUT.items():
        row = rows[f"{algo} damping_ratio=0.3"]
        middle = sorted(scores)[1:4]  # IQM of 5: drop the lowest and the highest (25 % of 5, floored)
        assert int(row["seeds"]) == 5
        assert float(row["mean"]) == pytest.approx(sum(scores) / 5)
        assert float(row["iqm"]) == pytest.approx(sum(middle) / 3)
        assert float(row["min"]) == min(scores) and float(row["max"]) == max(scores)
        for stat in ("mean", "iqm"):  # independent: a percentile interval of resampled means lies within the sample
            assert min(scores) <= float(row[f"{stat}_ci_low"]) <= float(row[stat]) <= float(row[f"{stat}_ci_high"])
            assert float(row[f"{stat}_ci_high"]) <= max(scores)
        assert float(row["wall_time_s_mean"]) == pytest.approx(sum(110.0 + s for s in range(5)) / 5)
        assert float(row["cpu_time_s_mean"]) == pytest.approx(90.0)
    (poi,) = list(csv.DictReader((out / "improvement.csv").open()))
    x, y = HELD_OUT["ppo"], HELD_OUT["sac"]
    by_hand = sum((a > b) + 0.5 * (a == b) for a in x for b in y) / 25  # Mann-Whitney U / (n m)
    assert (poi["x"], poi["y"]) == ("ppo damping_ratio=0.3", "sac damping_ratio=0.3")
    assert float(poi["probability"]) == pytest.approx(by_hand)
    assert float(poi["ci_low"]) <= by_hand <= float(poi["ci_high"])  # independent: the estimate lies in its interval
    assert len(list(csv.DictReader((out / "trials.csv").open()))) == 10  # independent: 2 x 5 finished trials
    text = (out / "report.md").read_text()
    assert "unfinished): 1." in text and "84.0 [" in text  # ppo mean 84.0 %
    for png in ("learning_curves.png", "performance_profiles.png"):
        assert (out / png).stat().st_size > 10_000  # regression value (measured here: 49,453 and 58,442 bytes)
    first = (out / "configurations.csv").read_text()
    write_report(study, reps=2_000, seed=0, baselines=False, curve_reps=300)
    assert (out / "configurations.csv").read_text() == first  # seeded bootstrap: deterministic


def test_report_compares_learners_of_one_algorithm_and_aggregates_the_scores(tmp_path):
    """Two PPO configurations (frame_stack 1 and 4, the hard study's learners) are compared with
    each other, and the held-out SWC and SWE are averaged over seeds with intervals."""
    study = _synthetic_study(tmp_path)
    swc = {1: [0.5, 0.6, 0.7, 0.4, 0.55], 4: [0.65, 0.7, 0.6, 0.5, 0.75]}
    for path in sorted((study / "records").glob("*.json")):
        record = json.loads(path.read_text())
        if not record.get("final"):
            continue
        stack = 1 if record["algo"] == "ppo" else 4
        record["algo"], record["swept"] = "ppo", {"frame_stack": stack}
        record["final"]["heldout_swc"] = swc[stack][record["seed"]]
        record["final"]["heldout_swe"] = swc[stack][record["seed"]] / 2
        path.write_text(json.dumps(record))
    out = write_report(study, reps=2_000, seed=0, baselines=False, curve_reps=300)
    rows = {r["configuration"]: r for r in csv.DictReader((out / "configurations.csv").open())}
    assert sorted(rows) == ["ppo frame_stack=1", "ppo frame_stack=4"]
    for stack, values in swc.items():
        row = rows[f"ppo frame_stack={stack}"]
        # independent (below): the values above by hand
        assert float(row["swc_mean"]) == pytest.approx(sum(values) / 5)
        assert float(row["swe_mean"]) == pytest.approx(sum(values) / 10)
        assert min(values) <= float(row["swc_ci_low"]) <= float(row["swc_mean"]) <= float(row["swc_ci_high"])
    (poi,) = list(csv.DictReader((out / "improvement.csv").open()))
    assert (poi["x"], poi["y"]) == ("ppo frame_stack=1", "ppo frame_stack=4")
    assert "| ppo frame_stack=4 | 0.64 [" in (out / "report.md").read_text()  # SWC mean 0.64
