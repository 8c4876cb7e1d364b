"""Fixtures shared by the tests: the repository root, a tiny training config and the env.

``ROOT`` is also importable (``from conftest import ROOT``) for the few places that need the
root outside a test: module-level data paths, ``parametrize`` lists and helpers' defaults.

Under pytest-xdist (``-n auto``) the ``slow`` tests (fresh venvs, training runs, sweeps) run
first and each worker takes the next test when it is free (see ``pytest_collection_modifyitems``
and ``pytest_configure``), so that no long test starts last.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from rover_soil_env.envs.spec import ENV_ID

#: The repository (this checkout): ``configs/``, ``agents/``, ``tests/data/``, the README.
ROOT = Path(__file__).resolve().parents[1]

#: The tiny PPO of the training tests: 2 envs, rollouts of 2 x 16 = 32 steps, one epoch, a net of
#: 8 units. Budgets that are multiples of 32 end exactly on a rollout.
TINY_PPO: dict[str, Any] = {
    "n_envs": 2,
    "n_timesteps": 256,
    "policy": "MlpPolicy",
    "normalize": True,
    "n_steps": 16,
    "batch_size": 16,
    "n_epochs": 1,
    "policy_kwargs": "dict(net_arch=[8])",
}


def pytest_configure(config: pytest.Config) -> None:
    """``--dist load`` hands out one test at a time (``--maxschedchunk 1``) unless told otherwise.

    xdist's default first gives each worker a block of consecutive tests (an eighth of the
    suite): with the slow tests first, one worker would get all of them. One at a time, the
    slow tests spread over the workers as they come free (longest-first list scheduling).
    """
    if getattr(config.option, "maxschedchunk", "absent") is None:
        config.option.maxschedchunk = 1


#: Modules whose tests are the longest of all (each builds fresh venvs with pip): they start first.
LONGEST_FIRST = ("test_newcomer.py",)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """``LONGEST_FIRST``, then the other ``slow`` tests, then the rest, each in collected order."""
    items.sort(key=lambda item: (item.path.name not in LONGEST_FIRST, item.get_closest_marker("slow") is None))


@pytest.fixture(scope="session")
def root() -> Path:
    """The repository root (this checkout)."""
    return ROOT


@pytest.fixture
def tiny_config(tmp_path: Path) -> Callable[..., Path]:
    """A writer of tiny training configs in ``tmp_path``: ``tiny_config(name="ppo.yml", extra="", **changes)``.

    Writes ``{ENV_ID: TINY_PPO | changes}`` (a change of ``None`` drops the key) to
    ``tmp_path / name`` and returns the path; ``extra`` is YAML text appended under the env's key
    (two-space indent), for values a test writes out by hand (wrapper lists, bad values).
    Each call overwrites the file of that name.
    """
    import yaml

    def write(name: str = "ppo.yml", extra: str = "", **changes: Any) -> Path:
        values = {k: v for k, v in {**TINY_PPO, **changes}.items() if v is not None}
        path = tmp_path / name
        path.write_text(yaml.safe_dump({ENV_ID: values}, sort_keys=False) + extra)
        return path

    return write


@pytest.fixture
def env() -> Iterator[Any]:
    """``gym.make("RoverSoilDrop-v0")`` with its defaults, closed after the test."""
    import gymnasium as gym

    made = gym.make(ENV_ID)
    yield made
    made.close()
