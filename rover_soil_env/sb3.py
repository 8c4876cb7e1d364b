"""Stable-Baselines3 ``VecEnv`` over the native vector env (batched physics for SB3).

    from rover_soil_env.sb3 import make_native_vec_env
    venv = make_native_vec_env(n_envs=16, seed=0)          # VecMonitor-wrapped
    model = PPO("MlpPolicy", venv)

A drop-in alternative to ``make_vec_env``: one process steps all ``n_envs`` rovers in one
compiled loop (:class:`~rover_soil_env.envs.RoverSoilDropVectorEnv` in ``SameStep`` autoreset
mode), with SB3's conventions: episodes reset in the step that ends them,
``infos[i]["terminal_observation"]``, ``infos[i]["TimeLimit.truncated"]`` and
``infos[i]["is_success"]`` (a pull-out) are set on the step that ends an episode (the only step
where SB3 reads them); other steps carry empty infos, which keeps the adapter lean. Seeding: ``seed(s)`` makes the next ``reset``
draw every scenario from one generator seeded with ``s`` (not per-env seeds as ``make_vec_env``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices

from .envs.hard_vector import HardSameStepBatch
from .envs.spec import DEFAULT_MAX_EPISODE_STEPS, ENV_ID
from .envs.tiers import check_tier
from .envs.vector import RoverSoilDropVectorEnv


class RoverSoilVecEnv(VecEnv):
    """SB3 ``VecEnv`` of ``n_envs`` rovers stepped together (see the module docstring).

    ``env_id``: the tier, ``RoverSoilDrop-v0`` (default) or ``RoverSoilDropHard-v0``
    (:class:`~rover_soil_env.envs.hard_vector.HardSameStepBatch`: noisy observations, a rover
    and an actuator drawn per episode); ``env_kwargs`` are that env's arguments.
    """

    def __init__(
        self,
        n_envs: int = 1,
        max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS,
        num_threads: int | None = None,
        env_id: str = ENV_ID,
        **env_kwargs: Any,
    ) -> None:
        self.venv: RoverSoilDropVectorEnv | HardSameStepBatch
        if check_tier(env_id) == ENV_ID:
            self.venv = RoverSoilDropVectorEnv(
                num_envs=n_envs,
                max_episode_steps=max_episode_steps,
                autoreset_mode="SameStep",
                num_threads=num_threads,
                **env_kwargs,
            )
        else:
            self.venv = HardSameStepBatch(n_envs, max_episode_steps, num_threads, **env_kwargs)
        super().__init__(n_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._seed: int | None = None

    def reset(self) -> np.ndarray:
        obs, _ = self.venv.reset(seed=self._seed)
        self._seed = None
        return obs

    def seed(self, seed: int | None = None) -> list[int | None]:  # type: ignore[override]
        self._seed = seed
        return [seed] * self.num_envs

    def step_async(self, actions: np.ndarray) -> None:
        # kept as given: the vector env's step checks them (real numbers, shape, finite) as for
        # any caller, so bools, complex numbers and strings are refused, never cast
        self._actions = actions

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, reward, terminated, truncated, success, final_obs = self.venv.step_same_step_lean(self._actions)
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.nonzero(dones)[0]:
            infos[i]["terminal_observation"] = final_obs[i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            infos[i]["is_success"] = bool(success[i])
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def _count(self, indices: VecEnvIndices) -> int:
        return len(list(self._get_indices(indices)))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self.venv, attr_name)] * self._count(indices)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result] * self._count(indices)

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False] * self._count(indices)

    def get_images(self) -> list[np.ndarray]:
        return list(self.venv.render() or [])


def make_native_vec_env(
    n_envs: int = 1,
    seed: int | None = None,
    monitor: bool = True,
    num_threads: int | None = None,
    env_id: str = ENV_ID,
    **env_kwargs: Any,
) -> VecEnv:
    """A seeded :class:`RoverSoilVecEnv` of tier ``env_id``, wrapped in ``VecMonitor`` for episode statistics.

    ``num_threads``: threads of the compiled batch step (default: every available core).
    """
    venv: VecEnv = RoverSoilVecEnv(n_envs, num_threads=num_threads, env_id=env_id, **env_kwargs)
    venv.seed(seed)
    return VecMonitor(venv) if monitor else venv
