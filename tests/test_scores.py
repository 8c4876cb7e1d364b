"""The normalised scores of the evaluation, their IQM and bootstrap intervals (agents.evaluation.scores)."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from scipy import stats

from agents.evaluation.evaluate import evaluate
from agents.evaluation.report import PER_SCENARIO_COLUMNS
from agents.evaluation.results import ORACLE
from agents.evaluation.scores import bootstrap_interval, iqm, normalized_scores, score_summary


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
