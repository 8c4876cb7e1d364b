"""Scenario sets: soils and drop heights drawn once and played by every controller.

One type from sampling to replay: :class:`rover_soil_env.envs.config.Scenarios`, a named tuple
of arrays ``n``, ``k1`` [Pa], ``k2`` [N/m^3], ``drop_height`` [m] of shape (S,). A single
scenario is the same tuple of floats (:func:`row`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rover_soil_env.envs.config import EnvConfig, Scenarios, resolve_soil, sample_scenarios

#: The second word of the evaluation stream's seed: no training env uses a two-word seed.
EVALUATION_STREAM = 0x5EED


def scenario_set(count: int, seed: int, env_kwargs: dict[str, Any] | None = None, soil: Any = None) -> Scenarios:
    """``count`` scenarios from the evaluation stream ``default_rng([seed, 0x5EED])``.

    ``soil`` (a preset name, a soil file, a SoilParameters...) fixes the soil of every scenario;
    the drop heights are still drawn.
    """
    if count < 1:
        raise ValueError(f"--scenarios must be >= 1, got {count}")
    cfg = EnvConfig(**(env_kwargs or {}))
    rng = np.random.default_rng([int(seed), EVALUATION_STREAM])
    fixed = resolve_soil(soil, cfg.rover.width) if soil is not None else None
    return Scenarios(*(np.asarray(x, dtype=float) for x in sample_scenarios(rng, count, cfg, soil=fixed)))


def row(scenarios: Scenarios, i: int) -> Scenarios:
    """Scenario ``i`` as a tuple of floats (the same named tuple, its fields scalars)."""
    return Scenarios(*(float(x[i]) for x in scenarios))  # type: ignore[arg-type]


def rows(scenarios: Scenarios) -> list[Scenarios]:
    """Every scenario as a tuple of floats, in order."""
    return [row(scenarios, i) for i in range(len(scenarios.n))]


def take(scenarios: Scenarios, idx: np.ndarray) -> Scenarios:
    """The scenarios ``idx`` (an index or boolean array)."""
    return Scenarios(*(np.asarray(x, dtype=float)[idx] for x in scenarios))


def repeat(scenarios: Scenarios, counts: np.ndarray) -> Scenarios:
    """Each scenario ``i`` repeated ``counts[i]`` times, in order."""
    return Scenarios(*(np.repeat(np.asarray(x, dtype=float), counts) for x in scenarios))
