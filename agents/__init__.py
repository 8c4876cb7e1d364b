"""Controllers, training, evaluation and the shipped policies of ``RoverSoilDrop-v0``.

``from agents import load_policy`` loads a shipped policy (``"ppo"``, ``"sac"``, ``"ppo-undamped"``,
``"sac-undamped"``) or a run folder safely (:mod:`agents.training.loading`); the rest lives in
:mod:`agents.control.controllers`, :mod:`agents.training.train`, :mod:`agents.evaluation.evaluate` and :mod:`agents.training.tune`.
"""

from __future__ import annotations

from typing import Any

__all__ = ["load_policy"]


def __getattr__(name: str) -> Any:
    if name == "load_policy":  # lazy: importing agents must not import torch
        from agents.training.policies import load_policy

        return load_policy
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
