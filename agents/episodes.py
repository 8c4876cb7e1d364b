"""Per-episode metrics accumulated step by step over a batch of episodes.

One definition for the evaluator (:func:`agents.evaluate.run_batch`, through the vector env)
and the oracle's rollouts (:func:`agents.oracle.rollout`, through ``RoverBatch``): the
return, the peak body acceleration (the largest control-period mean) and the impact sinkage
(the rut depth when the first sinkage stage ends).
"""

from __future__ import annotations

import numpy as np


class EpisodeMetrics:
    """Return, peak body acceleration and impact sinkage of ``count`` episodes.

    Attributes:
        ret: Sum of rewards so far, shape (N,).
        peak_accel: Largest absolute control-period mean body acceleration so far [m/s^2].
        impact: Rut depth when the first sinkage stage ended [m]; NaN before that.
    """

    def __init__(self, count: int) -> None:
        self.ret = np.zeros(count)
        self.peak_accel = np.zeros(count)
        self.impact = np.full(count, np.nan)
        self._was_sinking = np.zeros(count, dtype=bool)

    def update(
        self, live: np.ndarray, reward: np.ndarray, body_accel: np.ndarray, sinking: np.ndarray, rut_depth: np.ndarray
    ) -> None:
        """Add one control period of the ``live`` episodes (all arguments of shape (N,))."""
        self.ret[live] += reward[live]
        self.peak_accel[live] = np.maximum(self.peak_accel[live], np.abs(body_accel[live]))
        first_end = live & self._was_sinking & ~sinking & np.isnan(self.impact)
        self.impact[first_end] = rut_depth[first_end]
        self._was_sinking |= sinking & live

    @property
    def impact_over(self) -> np.ndarray:
        """True once the first sinkage stage has ended, shape (N,)."""
        return ~np.isnan(self.impact)

    def impact_sinkage(self, rut_depth: np.ndarray) -> np.ndarray:
        """Impact sinkage [m], the current rut depth where the first sinkage has not ended."""
        return np.where(np.isnan(self.impact), rut_depth, self.impact)
