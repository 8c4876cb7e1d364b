"""Scores of an evaluation: normalised returns, interquartile means and bootstrap intervals.

The normalised score of a controller on a scenario is

    (R - R_passive) / (R_oracle - R_passive)

with ``R`` the episode return, ``R_passive`` the return of zero actuator force on the same
rover and scenario, and ``R_oracle`` the oracle's (:mod:`agents.control.oracle`): 0 is doing
nothing, 1 is the oracle. A scenario where the oracle gains less than :data:`MIN_HEADROOM`
(0.5) over zero force has no score and is left out of the aggregates (their number is
reported): there zero force already escapes (or nothing does) and only the fine terms of the
reward are at stake, a few hundredths of return, so the ratio divides by almost nothing. On the
default damped set the oracle's gain is either below 0.1 or above 9 (scenarios that zero force
fails and the oracle solves), so any threshold in [0.1, 9] gives the same scores there; with a
purely numerical threshold (1e-6) the means are dominated by those ill-conditioned scenarios.
How controllers compare on the fine terms is reported directly (energy and time against the
oracle's, :func:`agents.evaluation.report.oracle_table`). Aggregates are the mean and the interquartile mean (IQM, the mean
of the middle 50 %, Agarwal et al. 2021) over scenarios, with 95 % percentile bootstrap
intervals from :func:`scipy.stats.bootstrap` (seeded, so tables are reproducible).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: Least oracle gain over zero force [return units] for a scenario to have a normalised score:
#: 5 % of the success bonus, half a second of pull-out time or 50 J by the reward's rates.
MIN_HEADROOM = 0.5
#: Bootstrap resamples and seed of every interval of the evaluation.
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0


def normalized_scores(ret: np.ndarray, ret_passive: np.ndarray, ret_oracle: np.ndarray) -> np.ndarray:
    """Per-scenario normalised score, NaN where the oracle has no headroom over zero force."""
    ret, ret_passive, ret_oracle = (np.asarray(x, dtype=float) for x in (ret, ret_passive, ret_oracle))
    headroom = ret_oracle - ret_passive
    out = np.full(ret.shape, np.nan)
    ok = headroom > MIN_HEADROOM
    out[ok] = (ret[ok] - ret_passive[ok]) / headroom[ok]
    return out


def iqm(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """Interquartile mean: the mean of the middle 50 % (25 % trimmed from each end)."""
    from scipy.stats import trim_mean

    return np.asarray(trim_mean(x, 0.25, axis=axis))


def bootstrap_interval(
    x: np.ndarray,
    statistic: Callable[..., np.ndarray],
    confidence: float = 0.95,
    n_resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> tuple[float, float]:
    """Percentile bootstrap interval of ``statistic`` over the sample ``x`` (finite values only)."""
    from scipy.stats import bootstrap

    sample = np.asarray(x, dtype=float)
    sample = sample[np.isfinite(sample)]
    if sample.size < 2 or np.all(sample == sample[0]):
        value = float(statistic(sample)) if sample.size else float("nan")
        return value, value
    kwargs = {"confidence_level": confidence, "n_resamples": n_resamples, "method": "percentile", "vectorized": True}
    try:  # scipy >= 1.15 takes rng=; 1.13-1.14 take random_state=
        res = bootstrap((sample,), statistic, rng=np.random.default_rng(seed), **kwargs)
    except TypeError:
        res = bootstrap((sample,), statistic, random_state=np.random.default_rng(seed), **kwargs)
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def sample_mean(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """The mean along ``axis`` (the vectorised statistic :func:`bootstrap_interval` takes)."""
    return np.mean(x, axis=axis)


def score_summary(scores: np.ndarray) -> dict[str, float]:
    """Mean and IQM of the finite scores with their 95 % bootstrap intervals, and the counts."""
    finite = scores[np.isfinite(scores)]
    if finite.size == 0:
        nan = float("nan")
        return dict.fromkeys(
            ("score_mean", "score_mean_lo", "score_mean_hi", "score_iqm", "score_iqm_lo", "score_iqm_hi"), nan
        ) | {"scored": 0.0}
    m_lo, m_hi = bootstrap_interval(finite, sample_mean)
    q_lo, q_hi = bootstrap_interval(finite, iqm)
    return {
        "score_mean": float(finite.mean()),
        "score_mean_lo": m_lo,
        "score_mean_hi": m_hi,
        "score_iqm": float(iqm(finite)),
        "score_iqm_lo": q_lo,
        "score_iqm_hi": q_hi,
        "scored": float(finite.size),
    }
