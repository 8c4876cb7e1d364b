"""Fixtures shared by the tests: the repository root, a tiny training config and the env.

``ROOT`` is also importable (``from conftest import ROOT``) for the few places that need the
root outside a test: module-level data paths, ``parametrize`` lists and helpers' defaults. So
are the helpers that several test files use (one test file per module): ``_write``,
``damper_loss_running`` (the energy balances of tests/test_dynamics.py and tests/test_impulse.py), the oracle's
``SMALL`` search and ``_replay_in_plain_env``, ``TINY_SWEEP`` and the process helpers of the sweep
tests; ``close_figures`` is a fixture (``pytest.mark.usefixtures("close_figures")``).

Under pytest-xdist (``-n auto``) the ``slow`` tests (fresh venvs, training runs, sweeps) run
first and each worker takes the next test when it is free (see ``pytest_collection_modifyitems``
and ``pytest_configure``), so that no long test starts last.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from agents.control.oracle import OracleSettings
from rover_soil_env.envs.config import Scenarios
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


# --- helpers and fixtures shared by several test files ----------------------------------------

#: The tiny sweep file of the sweep tests (two trials of 2,048 steps).
TINY_SWEEP = ROOT / "tests" / "data" / "sweep_tiny.yml"

#: A small oracle search (16 candidates, 2 rounds) for the planner and label tests.
SMALL = OracleSettings(population=16, rounds=2, hard_rounds=4, refine_passes=1)


def _write(tmp_path, text, name="cfg.yml"):
    """``text`` written to ``tmp_path / name``; returns the path."""
    path = tmp_path / name
    path.write_text(text)
    return path


def _replay_in_plain_env(scen: Scenarios, actions: np.ndarray, **env_kwargs) -> tuple[float, bool, int]:
    """The plan stepped through ``gym.make(ENV_ID)``: (return, pulled out, steps)."""
    env = gym.make(ENV_ID, **env_kwargs)
    options = {"soil": {"n": scen.n[0], "k1": scen.k1[0], "k2": scen.k2[0]}, "drop_height": scen.drop_height[0]}
    env.reset(seed=0, options=options)
    total, steps = 0.0, 0
    for a in actions:
        _, r, term, trunc, info = env.step(np.array([a], dtype=np.float32))
        total += r
        steps += 1
        if term or trunc:
            return total, bool(info["pulled_out"]), steps
    raise AssertionError("the episode did not end within the plan")


def _tree(pid: int) -> list:
    """The live descendants of ``pid`` (psutil processes)."""
    import psutil

    return psutil.Process(pid).children(recursive=True)


def _still_running(procs: list, timeout: float) -> list[str]:
    """Those of ``procs`` still running after up to ``timeout`` s (zombies count as gone)."""
    import psutil

    def running(p: psutil.Process) -> bool:
        try:
            return p.is_running() and p.status() != psutil.STATUS_ZOMBIE  # is_running: same PID, same start
        except psutil.NoSuchProcess:
            return False

    deadline = time.monotonic() + timeout
    while (left := [p for p in procs if running(p)]) and time.monotonic() < deadline:
        time.sleep(0.2)
    out = []
    for p in left:
        try:
            out.append(f"{p.pid} {p.name()}")
        except psutil.Error:
            pass
    return out


def _kill_all(procs: list) -> None:
    import psutil

    for p in procs:
        try:
            if p.is_running():  # the same process (start time checked), not a reused PID
                p.kill()
        except psutil.Error:
            pass


@pytest.fixture
def close_figures():
    """Closes every matplotlib figure after the test."""
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


def damper_loss_running(traj: Any) -> np.ndarray:
    """Running ``int c_s (d')^2 dt`` [J], shape (N,): Simpson's rule on each smooth piece, the pieces
    cut at the stage changes and between two samples of one instant (an arrest's two sides)."""
    from scipy import integrate

    t = traj.t
    dv2 = traj.rover.c_s * (traj.v_s - traj.v_us) ** 2
    changes = {when for when, _, _ in traj.events}
    pieces, start = [], 0
    for k in range(1, t.size):
        if t[k] == t[k - 1]:
            pieces.append((start, k - 1))
            start = k
        elif t[k] in changes:
            pieces.append((start, k))
            start = k
    pieces.append((start, t.size - 1))
    out = np.zeros_like(t)
    acc = 0.0
    for a, b in pieces:
        if b > a:
            part = integrate.cumulative_simpson(dv2[a : b + 1], x=t[a : b + 1], initial=0.0)
            out[a : b + 1] = acc + part
            acc += part[-1]
        else:
            out[a] = acc
    return out
