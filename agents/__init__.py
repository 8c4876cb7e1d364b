"""The application over the library: controllers, training, evaluation, sweeps, the ``rover-soil`` command.

``from agents import load_policy`` loads a shipped policy (``"ppo"``, ``"sac"``, ``"ppo-undamped"``,
``"sac-undamped"``) or a run folder safely (:mod:`agents.training.policies`). The rooms, each
importing only those before it: :mod:`agents.control` (controllers, the oracle, the one episode
runner), :mod:`agents.training`, :mod:`agents.evaluation`, :mod:`agents.studies`, and
:mod:`agents.cli`.
"""

from __future__ import annotations

from typing import Any

__all__ = ["load_policy"]


def __getattr__(name: str) -> Any:
    if name == "load_policy":  # lazy: importing agents must not import torch
        from agents.training.policies import load_policy

        return load_policy
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
