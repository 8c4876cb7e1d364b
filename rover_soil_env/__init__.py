"""rover-soil-env: terramechanics, a quarter rover dropped on soft soil, and ``RoverSoilDrop-v0``.

The physics (:mod:`.soil`, :mod:`.terramechanics`, :mod:`.laws`, :mod:`.dynamics`) needs only
numpy, scipy and numba: importing it imports neither Gymnasium nor matplotlib nor torch.
``RoverSoilDrop-v0`` is registered with Gymnasium as soon as both this package and Gymnasium
are imported, in either order (idempotent).
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import sys
from collections.abc import Sequence
from importlib.metadata import PackageNotFoundError, version
from types import ModuleType

from .dynamics import GRAVITY, RoverParameters, SimulationError, Trajectory, modal_analysis, simulate, static_sinkage
from .envs.spec import ENV_ID
from .soil import SOIL_PRESETS, SoilParameters, from_bekker, preset_names, soil_preset

try:
    __version__ = version("rover-soil-env")
except PackageNotFoundError:  # pragma: no cover - running from a source tree that is not installed
    __version__ = "0+unknown"


def register_envs() -> None:
    """Register ``RoverSoilDrop-v0`` and ``RoverSoilDropHard-v0`` with Gymnasium (no-op when already registered)."""
    from gymnasium.envs.registration import register, registry

    from .envs.spec import DEFAULT_MAX_EPISODE_STEPS, HARD_ENV_ID

    if ENV_ID not in registry:
        register(
            id=ENV_ID,
            entry_point="rover_soil_env.envs:RoverSoilDropEnv",
            vector_entry_point="rover_soil_env.envs:RoverSoilDropVectorEnv",
            max_episode_steps=DEFAULT_MAX_EPISODE_STEPS,
        )
    if HARD_ENV_ID not in registry:
        register(
            id=HARD_ENV_ID,
            entry_point="rover_soil_env.envs:RoverSoilDropHardEnv",
            max_episode_steps=DEFAULT_MAX_EPISODE_STEPS,
        )


class _RegisterOnGymnasiumImport(importlib.abc.MetaPathFinder):
    """Registers the env right after Gymnasium is first imported (so the physics never imports it)."""

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec("gymnasium")
        loader = spec.loader if spec is not None else None
        if loader is None or not hasattr(loader, "exec_module"):
            return spec
        exec_module = loader.exec_module

        def exec_and_register(module: ModuleType) -> None:
            exec_module(module)
            register_envs()

        loader.exec_module = exec_and_register  # type: ignore[method-assign]
        return spec


if "gymnasium" in sys.modules:
    register_envs()
elif not any(isinstance(f, _RegisterOnGymnasiumImport) for f in sys.meta_path):
    sys.meta_path.insert(0, _RegisterOnGymnasiumImport())

__all__ = [
    "ENV_ID",
    "GRAVITY",
    "SOIL_PRESETS",
    "RoverParameters",
    "SimulationError",
    "SoilParameters",
    "Trajectory",
    "__version__",
    "from_bekker",
    "modal_analysis",
    "preset_names",
    "register_envs",
    "simulate",
    "soil_preset",
    "static_sinkage",
]
