"""Speed of the impulse contact model against the full one, measured in the same run (issue 24).

    python -m benchmarks.contact [--rounds 5] [--scenarios 200] [--envs 4096] [--steps 50]

Two probes, the models alternating round by round so that a slow spell of the machine falls on
both; each prints the median of the per-round ratios impulse / full:

* ``simulate``: the comparison's scenarios of :mod:`rover_soil_env.validation.impulse` (damping
  0.3 and 0; 5 s from rest, zero force, 1 ms samples), wall time per scenario, one process;
* ``kernel``: the same scenarios integrated in one call each (``RoverSimulator.advance`` to 5 s,
  no samples), which is the integrator's own cost;
* the vector env (``gym.make_vec``, ``--envs`` rovers, random actions, one thread), env-steps/s.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Sequence

import gymnasium as gym
import numpy as np

import rover_soil_env  # noqa: F401  (registers the envs)
from benchmarks.run import vector_env_rate
from rover_soil_env.envs.spec import ENV_ID
from rover_soil_env.validation.impulse import DAMPING_RATIOS, draw, simulate_outcomes

MODELS = ("full", "impulse")


def simulate_seconds(model: str, cases: list[tuple[object, np.ndarray]]) -> float:
    """Wall time [s] per scenario of :func:`simulate_outcomes` over ``cases`` (rover, scenarios)."""
    start = time.perf_counter()
    count = 0
    for rover, scen in cases:
        simulate_outcomes(rover, scen, model)  # type: ignore[arg-type]
        count += scen.shape[0]
    return (time.perf_counter() - start) / count


def kernel_seconds(model: str, cases: list[tuple[object, np.ndarray]]) -> float:
    """Wall time [s] per scenario of integrating each drop to 5 s in one ``advance`` call."""
    from rover_soil_env.dynamics import BuriedWheelError, RoverSimulator
    from rover_soil_env.soil import SoilParameters

    sims = [
        RoverSimulator(rover, SoilParameters(n=n, k1=k1, k2=k2), contact_model=model)  # type: ignore[arg-type]
        for rover, scen in cases
        for n, k1, k2, _ in scen
    ]
    drops = [h for _, scen in cases for h in scen[:, 3]]
    states = [sim.initial_state(drop_height=h) for sim, h in zip(sims, drops)]
    start = time.perf_counter()
    for sim, st in zip(sims, states):
        try:
            sim.advance(st, 5.0)
        except BuriedWheelError:
            pass
    return (time.perf_counter() - start) / len(sims)


def vector_rate(model: str, envs: int, steps: int) -> float:
    """Env-steps/s of the vector env with ``contact_model=model`` on one thread."""
    return vector_env_rate(
        lambda: gym.make_vec(
            ENV_ID,
            num_envs=envs,
            vectorization_mode="vector_entry_point",
            num_threads=1,
            contact_model=model,
        ),
        steps,
    )


def contact_speed(rounds: int, scenarios: int, envs: int, steps: int) -> str:
    """Markdown table of both probes: per model the median over rounds, and the median ratio."""
    cases = [draw(scenarios, 2024, z) for z in DAMPING_RATIOS]
    for model in MODELS:  # warm-up: numba's cache, first-call costs
        simulate_seconds(model, [(r, s[:5]) for r, s in cases])
        vector_rate(model, envs, 2)
    sim: dict[str, list[float]] = {m: [] for m in MODELS}
    ker: dict[str, list[float]] = {m: [] for m in MODELS}
    vec: dict[str, list[float]] = {m: [] for m in MODELS}
    for _ in range(rounds):
        for model in MODELS:
            sim[model].append(simulate_seconds(model, cases))
            ker[model].append(kernel_seconds(model, cases))
            vec[model].append(vector_rate(model, envs, steps))
    sim_ratio = statistics.median(f / i for f, i in zip(sim["full"], sim["impulse"]))
    ker_ratio = statistics.median(f / i for f, i in zip(ker["full"], ker["impulse"]))
    vec_ratio = statistics.median(i / f for f, i in zip(vec["full"], vec["impulse"]))
    return "\n".join(
        [
            f"{rounds} rounds, the models alternating; medians over rounds.",
            "",
            "| probe | full | impulse | speed-up (impulse over full, median of the rounds) |",
            "|---|---|---|---|",
            f"| `simulate`, ms per scenario ({len(cases) * scenarios} scenarios) "
            f"| {1e3 * statistics.median(sim['full']):.2f} | {1e3 * statistics.median(sim['impulse']):.2f} "
            f"| {sim_ratio:.2f} |",
            f"| kernel, us per scenario (one `advance` to 5 s) | {1e6 * statistics.median(ker['full']):.1f} "
            f"| {1e6 * statistics.median(ker['impulse']):.1f} | {ker_ratio:.2f} |",
            f"| vector env, {envs} envs, 1 thread, env-steps/s | {statistics.median(vec['full']):,.0f} "
            f"| {statistics.median(vec['impulse']):,.0f} | {vec_ratio:.2f} |",
        ]
    )


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--scenarios", type=int, default=200, help="per damping ratio")
    p.add_argument("--envs", type=int, default=4096)
    p.add_argument("--steps", type=int, default=50, help="vector steps per round")
    args = p.parse_args(argv)
    for name in ("rounds", "scenarios", "envs", "steps"):
        if getattr(args, name) < 1:
            p.error(f"--{name} must be >= 1, got {getattr(args, name)}")
    print(contact_speed(args.rounds, args.scenarios, args.envs, args.steps))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
