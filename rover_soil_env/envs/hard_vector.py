"""``RoverSoilDropHard-v0`` batched for training: N hard-tier rovers in one compiled step.

:class:`HardSameStepBatch` is what the Stable-Baselines3 adapter (:mod:`rover_soil_env.sb3`)
steps: ``reset(seed=)`` and ``step_same_step_lean(actions)`` with the SameStep autoreset of
:class:`~rover_soil_env.envs.vector.RoverSoilDropVectorEnv`. Each episode draws its scenario and
its rover variant and every observation its noise, as the single env does, from one generator
(``np_random``) in the single env's order: with ``num_envs=1`` and the same seed it reproduces
:class:`~rover_soil_env.envs.rover_soil_drop_hard.RoverSoilDropHardEnv` with its ``TimeLimit``
and a ``reset()`` after each episode, step by step (a test checks it).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.utils import seeding

from .batch import RoverBatch
from .config import sample_scenarios
from .hard import hard_config, sample_variants
from .rover_soil_drop import batch_actions, env_spaces
from .spec import DEFAULT_MAX_EPISODE_STEPS
from .tiers import hard_arguments


class HardSameStepBatch:
    """``num_envs`` hard-tier episodes stepped together, reset in the step that ends them.

    Arguments: ``num_envs``, ``max_episode_steps`` (truncation, default 250), ``num_threads``
    (of the compiled step) and the hard env's own (``ranges``, ``noise`` and the
    ``RoverSoilDrop-v0`` arguments it does not draw). Actions: shape (num_envs,) or
    (num_envs, 1), real and finite (``ValueError`` otherwise), clipped to [-1, 1].
    """

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS,
        num_threads: int | None = None,
        **kwargs: Any,
    ) -> None:
        if not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if not isinstance(max_episode_steps, int | np.integer) or max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be an integer >= 1, got {max_episode_steps!r}")
        self.ranges, self.noise, rest = hard_arguments(kwargs)
        self.config = hard_config(self.ranges, rest)
        self.num_envs, self.max_episode_steps = int(num_envs), int(max_episode_steps)
        self.single_observation_space, self.single_action_space = env_spaces(self.config)
        self._lo, self._hi = self.config.obs_bounds()
        self._batch = RoverBatch(self.config, self.num_envs, num_threads=num_threads)
        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._active = np.ones(self.num_envs, dtype=bool)
        self.render_mode = None  # SB3 reads it
        self.np_random = seeding.np_random(None)[0]
        self._has_reset = False

    def reset(self, *, seed: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Start every env's first episode (``seed`` reseeds the generator): the noisy observations
        and an empty info (the adapter reads none)."""
        if seed is not None:
            self.np_random = seeding.np_random(seed)[0]
        self._start(np.arange(self.num_envs))
        self._has_reset = True
        return self._sensed(self._batch.obs), {}

    def _start(self, idx: np.ndarray) -> None:
        scen = sample_scenarios(self.np_random, idx.size, self.config, None, None)
        variants = sample_variants(self.np_random, idx.size, self.ranges, self.config.rover)
        self._batch.reset(idx, scen.n, scen.k1, scen.k2, scen.drop_height, variants)
        self._steps[idx] = 0

    def _sensed(self, clean: np.ndarray) -> np.ndarray:
        return self.noise.apply(clean, self.np_random, self._lo, self._hi).astype(np.float32)

    def step_same_step_lean(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One control period of every env, as :meth:`RoverSoilDropVectorEnv.step_same_step_lean`:
        ``(obs, reward, terminated, truncated, pulled_out, final_obs)``, the envs that ended reset."""
        if not self._has_reset:
            raise RuntimeError("call reset() before step()")
        a = batch_actions(actions, self.num_envs)
        self._batch.step(np.clip(a, -1.0, 1.0), self._active)
        terminated = self._batch.terminated().copy()
        self._steps += 1
        truncated = self._steps >= self.max_episode_steps
        reward, pulled_out = self._batch.reward(), self._batch.success().copy()
        final_obs = self._sensed(self._batch.obs)
        obs = final_obs.copy()
        idx = np.nonzero(terminated | truncated)[0]
        if idx.size:
            self._start(idx)
            obs[idx] = self._sensed(self._batch.obs[idx])
        return obs, reward, terminated, truncated, pulled_out, final_obs

    def render(self) -> None:
        return None

    def close(self) -> None:
        return None


__all__ = ["HardSameStepBatch"]
