"""Scores of an evaluation in the SPL style, and the statistics every table of the project uses.

The anchor is SPL (Anderson et al. 2018, "On Evaluation of Embodied Navigation Agents"): success
weighted by the shortest path over the path taken. Here the oracle (:mod:`agents.control.oracle`)
takes the place of the shortest path. Over the ``N`` scenarios the oracle solves (its labels,
:mod:`agents.evaluation.labels`), with ``S_i`` the controller's success on scenario ``i``:

    SWC = (1/N) sum_i S_i C*_i / max(C_i, C*_i)        success weighted by the oracle's task cost
    SWE = (1/N) sum_i S_i E*_i / max(E_i, E*_i)        the same with the actuator energy alone
    SWT = (1/N) sum_i S_i T*_i / max(T_i, T*_i)        the same with the time to pull-out alone

``C_i`` is the episode's task cost in the reward's own exchange rates (minus its time, energy,
body-acceleration and rut terms: no success bonus, no shaping;
:class:`agents.control.rollout.Outcome`), ``E_i`` the energy ``int |u d'| dt`` [J] and ``T_i`` the
time of the pull-out [s]; a star marks the oracle's. Energies are taken at least
:data:`ENERGY_FLOOR_J` (1 J), so that a zero-energy escape (the oracle's or the controller's)
divides nothing by zero: below 1 J every escape counts as equally cheap.

Every term lies in [0, 1] by construction: 0 for a failure wherever it happens, 1 for a success
at most as costly as the oracle's. The oracle scores 1 by definition (up to the replay of its
plans on this machine). Why three: SWE alone credits a slow zero-force escape in full, SWT alone
credits an expensive fast one; SWC weighs them as the reward does.

Intervals are 95 % percentile intervals of rliable's stratified bootstrap
(:func:`interval_estimates`): the per-scenario terms of a controller are the columns of one
``(scenarios, terms)`` matrix whose rows are resampled independently per column (the
columns are rliable's tasks), which gives each term's mean its own bootstrap interval over the
scenarios. Paired differences (to the reference and to the oracle) are columns of per-scenario
differences, so they are paired. The study report (:mod:`agents.studies.report`), whose runs are
seeds, uses the same function.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

#: Least energy a scenario's SWE counts [J]: below it every escape is equally cheap.
ENERGY_FLOOR_J = 1.0
#: The three scores: name -> (the per-episode quantity, its floor).
SCORES: dict[str, tuple[str, float]] = {
    "swc": ("task_cost", 0.0),
    "swe": ("energy", ENERGY_FLOOR_J),
    "swt": ("time", 0.0),
}
#: Bootstrap resamples and seed of every interval of the evaluation.
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0
CONFIDENCE = 0.95
#: Thresholds of the performance profiles (fraction of feasible scenarios with a term above tau).
TAUS = np.linspace(0.0, 1.0, 101)


def weighted_success(success: np.ndarray, cost: np.ndarray, oracle_cost: np.ndarray, floor: float = 0.0) -> np.ndarray:
    """Per-scenario terms ``S C*' / max(C', C*')`` with ``X' = max(X, floor)``, in [0, 1], shape (N,).

    A scenario where both costs are 0 (at the floor 0) counts as a success at the oracle's cost.

    Raises:
        ValueError: shapes differ, or a cost is negative or not finite on a success.
    """
    s = np.asarray(success, dtype=bool)
    c = np.asarray(cost, dtype=float)
    c_star = np.asarray(oracle_cost, dtype=float)
    if not (s.shape == c.shape == c_star.shape) or s.ndim != 1:
        raise ValueError(
            f"success, cost and oracle_cost must have one shape (N,), got {s.shape}, {c.shape}, {c_star.shape}"
        )
    if not (np.isfinite(floor) and floor >= 0.0):
        raise ValueError(f"floor must be finite and >= 0, got {floor!r}")
    for name, x in (("cost", c), ("oracle_cost", c_star)):
        bad = s & ~(np.isfinite(x) & (x >= 0.0))
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(f"{name} must be finite and >= 0 on a success, got {float(x[i])!r} at scenario {i}")
    c, c_star = np.maximum(np.where(s, c, 0.0), floor), np.maximum(np.where(s, c_star, 0.0), floor)
    worst = np.maximum(c, c_star)
    ratio = np.divide(c_star, worst, out=np.ones_like(worst), where=worst > 0.0)
    return np.where(s, np.minimum(ratio, 1.0), 0.0)


def score_terms(
    success: np.ndarray, values: Mapping[str, np.ndarray], oracle_values: Mapping[str, np.ndarray]
) -> dict[str, np.ndarray]:
    """The per-scenario terms of every :data:`SCORES` entry over the oracle-feasible scenarios.

    ``values`` and ``oracle_values`` map the :data:`SCORES` quantities (``task_cost``, ``energy``,
    ``time``) to arrays of the feasible scenarios, shape (N,).
    """
    return {
        name: weighted_success(success, values[key], oracle_values[key], floor) for name, (key, floor) in SCORES.items()
    }


def interval_estimates(
    scores: Mapping[str, np.ndarray | list[np.ndarray]],
    func: Callable[..., Any],
    reps: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Point estimates and 95 % stratified-bootstrap percentile intervals of ``func`` per key.

    ``scores[key]`` is a ``(runs, tasks)`` matrix (or a list of them, resampled independently,
    for a statistic of two samples); intervals are ``(2, k)`` arrays (lower, upper) for a
    statistic of ``k`` values. The resamples are seeded by ``seed``: rliable 1.2's
    ``StratifiedBootstrap`` draws its indices from numpy's global generator (not from the
    ``random_state`` it is given), so that is seeded here and restored afterwards.
    """
    from rliable import library as rly

    saved = np.random.get_state()  # noqa: NPY002 (rliable draws from the legacy global generator)
    np.random.seed(seed)  # noqa: NPY002
    try:
        with warnings.catch_warnings():
            # arch >= 7 deprecates random_state in favour of a Generator; rliable 1.2 passes a RandomState
            warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)
            points, intervals = rly.get_interval_estimates(
                dict(scores),
                func,
                method="percentile",
                reps=reps,
                confidence_interval_size=CONFIDENCE,
                random_state=np.random.RandomState(seed),
            )
    finally:
        np.random.set_state(saved)  # noqa: NPY002
    return (
        {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in points.items()},
        {k: np.asarray(v, dtype=float).reshape(2, -1) for k, v in intervals.items()},
    )


def column_means(scores: np.ndarray) -> np.ndarray:
    """The mean of every column of a ``(runs, tasks)`` matrix (the statistic of the score intervals)."""
    return np.mean(scores, axis=0)


def mean_and_iqm(scores: np.ndarray) -> np.ndarray:
    """``[mean, IQM]`` of a ``(runs, tasks)`` score matrix (rliable's aggregates)."""
    from rliable import metrics

    return np.array([metrics.aggregate_mean(scores), metrics.aggregate_iqm(scores)])


def summarise_columns(columns: Mapping[str, np.ndarray], reps: int = BOOTSTRAP_RESAMPLES) -> dict[str, float]:
    """``{name, name_lo, name_hi}`` per column: its mean over the rows with a 95 % interval.

    All columns have the rows of one scenario set, shape (N,); with fewer than two rows the
    intervals are the point value (or NaN without rows).
    """
    names = list(columns)
    if not names:
        return {}
    matrix = np.column_stack([np.asarray(columns[k], dtype=float) for k in names])
    if matrix.shape[0] == 0:
        return {f"{k}{suffix}": float("nan") for k in names for suffix in ("", "_lo", "_hi")}
    point = column_means(matrix)
    if matrix.shape[0] < 2:
        lo = hi = point
    else:
        _, ci = interval_estimates({"x": matrix}, column_means, reps)
        lo, hi = ci["x"]
    out: dict[str, float] = {}
    for j, k in enumerate(names):
        # a percentile of constant resamples is the value itself, up to the round-off of a mean
        out[k], out[f"{k}_lo"], out[f"{k}_hi"] = (
            float(point[j]),
            min(float(lo[j]), point[j]),
            max(float(hi[j]), point[j]),
        )
    return out


def performance_profiles(
    terms: Mapping[str, np.ndarray], reps: int = BOOTSTRAP_RESAMPLES
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Per controller, the fraction of feasible scenarios whose term exceeds each of :data:`TAUS`,
    with its 95 % bootstrap band ``(2, len(TAUS))``: rliable's run-score distribution
    (``rliable.library.score_distributions``, ``mean(scores > tau)``), vectorised over tau."""
    usable = {k: np.asarray(v, dtype=float).reshape(-1, 1) for k, v in terms.items() if len(v) >= 2}
    if not usable:
        return {}, {}
    return interval_estimates(usable, score_distribution, reps)


def score_distribution(scores: np.ndarray) -> np.ndarray:
    """Fraction of the entries of ``scores`` above each of :data:`TAUS`, shape (len(TAUS),)."""
    return np.mean(np.asarray(scores).reshape(-1, 1) > TAUS, axis=0)


def bootstrap_interval(
    x: np.ndarray,
    statistic: Callable[..., np.ndarray],
    confidence: float = CONFIDENCE,
    n_resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> tuple[float, float]:
    """Percentile bootstrap interval of ``statistic`` over the sample ``x`` (finite values only;
    :func:`scipy.stats.bootstrap`, vectorised: the figures' bands and the paired success)."""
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
