"""The SPL-style scores of the evaluation (SWC, SWE, SWT), their intervals, the blind spot of the
old return-normalised score, and the statistics helpers (agents.evaluation.scores)."""

from __future__ import annotations

import copy
import csv
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

pytest.importorskip("rliable")

from agents.evaluation.evaluate import evaluate, run_evaluation
from agents.evaluation.report import PER_SCENARIO_COLUMNS, SUMMARY_COLUMNS
from agents.evaluation.results import ORACLE, REFERENCE, scored
from agents.evaluation.scores import (
    ENERGY_FLOOR_J,
    SCORES,
    bootstrap_interval,
    performance_profiles,
    summarise_columns,
    weighted_success,
)


def test_scores_of_an_evaluation_and_the_csv_agree(tmp_path):
    summary = evaluate(
        ["passive-undamped", "passive", "pump", ORACLE],
        scenarios=8,
        seed=9,
        out=tmp_path,
        progress=False,
        suspensions=["damped"],
    )
    s = summary["damped"]
    # independent: by definition the oracle's replayed plans score 1 on every feasible scenario; round-off only
    for name in SCORES:
        assert s[ORACLE][name] == pytest.approx(1.0, abs=1e-9)
        assert all(0.0 <= s[k][name] <= 1.0 for k in s)
    with (tmp_path / "per_scenario.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert set(rows[0]) == set(PER_SCENARIO_COLUMNS)
    for name, metrics in s.items():
        mine = [r for r in rows if r["controller"] == name]
        feasible = np.array([int(r["oracle_feasible"]) for r in mine], dtype=bool)
        success = np.array([int(r["success"]) for r in mine], dtype=bool)
        short = np.array([float(r["oracle_clearance_shortfall_mm"]) + float(r["oracle_cm_shortfall_mm"]) for r in mine])
        assert np.all(short[feasible] == 0) and np.all(short[~feasible] > 0)  # the closest approach of failures
        # independent: SWC recomputed by hand from the csv's costs, S C*/max(C, C*) over the feasible rows
        cost = np.array([float(r["task_cost"]) for r in mine])[feasible]
        star = np.array([float(r["oracle_task_cost"]) for r in mine])[feasible]
        by_hand = np.mean(np.where(success[feasible], star / np.maximum(cost, star), 0.0))
        assert metrics["swc"] == pytest.approx(by_hand, rel=1e-12)
        energy = np.array([float(r["energy_J"]) for r in mine])[feasible]
        e_star = np.array([float(r["oracle_energy_J"]) for r in mine])[feasible]
        swe = np.mean(np.where(success[feasible], np.maximum(e_star, 1) / np.maximum(np.maximum(energy, e_star), 1), 0))
        assert metrics["swe"] == pytest.approx(swe, rel=1e-12)
        assert np.mean([float(r["swc"]) for r in mine if r["swc"] != ""]) == pytest.approx(metrics["swc"], rel=1e-12)
        assert all(r["swc"] == "" for r, f in zip(mine, feasible) if not f)
        for name_ in SCORES:  # the point lies in its interval
            assert metrics[f"{name_}_lo"] <= metrics[name_] <= metrics[f"{name_}_hi"]
        # independent: the task return has no shaping term: return minus the sum of reward_progress
        assert metrics["task_return_mean"] == pytest.approx(np.mean([float(r["task_return"]) for r in mine]))
    # independent: the paired difference of SWC to the reference is the difference of the means
    assert s["pump"]["swc_vs_ref"] == pytest.approx(s["pump"]["swc"] - s[REFERENCE]["swc"], abs=1e-12)
    with (tmp_path / "results.csv").open() as fh:
        table = {r["controller"]: r for r in csv.DictReader(fh)}
    assert set(SUMMARY_COLUMNS) <= set(next(iter(table.values())))
    assert float(table["pump"]["swc"]) == pytest.approx(s["pump"]["swc"])
    assert (tmp_path / "performance_profiles_damped.png").is_file()


def test_weighted_success_by_construction():
    success = np.array([True, True, True, False, True])
    cost = np.array([2.0, 4.0, 1.0, 0.5, 3.0])
    star = np.array([2.0, 2.0, 2.0, 2.0, 0.0])
    # independent: by hand: equal cost 1, twice the cost 1/2, cheaper than the oracle 1, a failure 0,
    # against a zero-cost oracle 0
    assert np.array_equal(weighted_success(success, cost, star), [1.0, 0.5, 1.0, 0.0, 0.0])
    # the energy floor: a 0 J controller against a 0 J oracle is 1, 2 J against 0 J is 1/2 (the floor 1 J)
    e = weighted_success(np.array([True, True]), np.array([0.0, 2.0]), np.array([0.0, 0.0]), ENERGY_FLOOR_J)
    assert np.array_equal(e, [1.0, 0.5])
    assert np.array_equal(weighted_success(np.array([True]), np.array([0.0]), np.array([0.0])), [1.0])
    # a failure's cost does not matter, even if it is not finite
    assert weighted_success(np.array([False]), np.array([np.nan]), np.array([1.0]))[0] == 0.0
    with pytest.raises(ValueError, match=r"cost must be finite and >= 0 on a success, got -1.0 at scenario 0"):
        weighted_success(np.array([True]), np.array([-1.0]), np.array([1.0]))
    with pytest.raises(ValueError, match=r"oracle_cost must be finite"):
        weighted_success(np.array([True]), np.array([1.0]), np.array([np.inf]))
    with pytest.raises(ValueError, match=r"one shape"):
        weighted_success(np.array([True]), np.array([1.0, 2.0]), np.array([1.0]))
    with pytest.raises(ValueError, match=r"floor must be finite and >= 0"):
        weighted_success(np.array([True]), np.array([1.0]), np.array([1.0]), -1.0)


costs = st.floats(min_value=0.0, max_value=1e6, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.tuples(st.booleans(), costs, costs), min_size=1, max_size=30),
    st.sampled_from([0.0, ENERGY_FLOOR_J]),
)
def test_every_term_lies_in_0_1_and_is_1_only_at_or_below_the_oracles_cost(rows, floor):
    success, cost, star = (np.array(x) for x in zip(*rows))
    terms = weighted_success(success, cost, star, floor)
    assert np.all((terms >= 0.0) & (terms <= 1.0))
    assert np.all(terms[~success] == 0.0)
    cheap = success & (np.maximum(cost, floor) <= np.maximum(star, floor))
    assert np.all(terms[cheap] == 1.0) and np.all(terms[success & ~cheap] < 1.0)
    dearer = weighted_success(success, 2 * cost + 1.0, star, floor)  # a costlier escape never scores more
    assert np.all(dearer <= terms)


def test_a_controller_that_fails_what_zero_force_escapes_loses_swc_and_success_in_proportion():
    """The blind spot of the return-normalised score: failing every scenario that zero force escapes
    left its mean unchanged (those scenarios were unscored). SWC counts each of them in full."""
    ev = run_evaluation(["passive", "pump", ORACLE], progress=False, suspension="damped")
    assert ev.oracle is not None and ev.oracle.origin == "shipped plans"
    escapable = np.array([r.success for r in ev.per_scenario["passive"]])
    feasible = ev.oracle.success
    assert escapable.sum() >= 40  # regression value (measured here: zero force escapes 44 of 200)
    for source in ("pump", ORACLE):
        blind = copy.deepcopy(ev.per_scenario[source])
        for i in np.flatnonzero(escapable):
            blind[i].success = False
        ev.per_scenario[f"blind {source}"] = blind
        ev.summary[f"blind {source}"] = dict(ev.summary[source])
        ev.descriptions[f"blind {source}"] = f"{source} failing what zero force escapes"
    scored(ev)
    n = feasible.sum()
    for source in ("pump", ORACLE):
        full, blind = ev.summary[source], ev.summary[f"blind {source}"]
        terms = ev.terms[source]["swc"]
        lost = escapable[feasible] & np.array([r.success for r in ev.per_scenario[source]])[feasible]
        # independent: each lost scenario costs exactly its own term, over all N feasible scenarios
        assert full["swc"] - blind["swc"] == pytest.approx(terms[lost].sum() / n, abs=1e-12)
        assert full["success_feasible"] - blind["success_feasible"] == pytest.approx(lost.sum() / n, abs=1e-12)
        assert lost.sum() >= 40 and blind["swc"] < full["swc"]
    # the oracle's terms are 1: its SWC falls exactly as its success does
    o, b = ev.summary[ORACLE], ev.summary[f"blind {ORACLE}"]
    assert o["swc"] - b["swc"] == pytest.approx(o["success_feasible"] - b["success_feasible"], abs=1e-9)


def test_column_intervals_against_scipy_and_theory():
    rng = np.random.default_rng(0)
    x = rng.normal(1.0, 2.0, 400)
    y = rng.uniform(0.0, 1.0, 400)
    s = summarise_columns({"x": x, "y": y})
    assert s["x"] == pytest.approx(x.mean()) and s["y"] == pytest.approx(y.mean())
    half = 1.96 * 2.0 / math.sqrt(400)  # the normal-theory interval of the mean
    # independent: normal theory with the true sd 2 (the bootstrap's width within 15 %)
    assert s["x_hi"] - s["x_lo"] == pytest.approx(2 * half, rel=0.15)
    ref = stats.bootstrap((y,), np.mean, n_resamples=2000, method="percentile", rng=np.random.default_rng(1))
    # independent: scipy's bootstrap of the other column (a different resampler: within 10 % of the width)
    width = ref.confidence_interval.high - ref.confidence_interval.low
    assert s["y_lo"] == pytest.approx(ref.confidence_interval.low, abs=0.1 * width)
    assert s["y_hi"] == pytest.approx(ref.confidence_interval.high, abs=0.1 * width)
    assert summarise_columns({"x": x}) == summarise_columns({"x": x})  # seeded: reproducible
    one = summarise_columns({"x": np.array([0.3])})
    assert one == {"x": 0.3, "x_lo": 0.3, "x_hi": 0.3}
    assert all(math.isnan(v) for v in summarise_columns({"x": np.zeros(0)}).values())


def test_performance_profiles_start_at_the_success_rate_and_fall():
    terms = np.array([0.0, 0.0, 0.5, 0.9, 1.0])
    points, bands = performance_profiles({"a": terms})
    from agents.evaluation.scores import TAUS

    # independent: by hand, the fraction of terms above tau
    assert points["a"][0] == pytest.approx(3 / 5) and points["a"][np.searchsorted(TAUS, 0.6)] == pytest.approx(2 / 5)
    assert np.all(np.diff(points["a"]) <= 0) and np.all(bands["a"][0] <= points["a"] + 1e-12)


def test_scipy_bootstrap_interval_matches_scipy():
    rng = np.random.default_rng(0)
    x = rng.normal(1.0, 2.0, 400)
    lo, hi = bootstrap_interval(x, lambda v, axis=-1: np.mean(v, axis=axis))
    ref = stats.bootstrap((x,), np.mean, n_resamples=2000, method="percentile", rng=np.random.default_rng(0))
    # independent: scipy.stats.bootstrap, percentile method, the same generator and seed; round-off only
    assert (lo, hi) == pytest.approx((ref.confidence_interval.low, ref.confidence_interval.high), rel=1e-12)
