"""Success of the zero-force (passive) rover on seeded default ``RoverSoilDrop-v0`` episodes.

    python -m rover_soil_env.validation.passive [--episodes 200] [--seed 0] [--damping 0 0.3 0.7]

Episode ``k`` is ``reset(seed=seed + k)`` of the single env (its own scenario sampling).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np

from ..extras import quiet_broken_pipe

DAMPING_RATIOS = (0.0, 0.3, 0.7)


def passive_outcomes(damping_ratio: float, episodes: int, seed: int) -> tuple[float, int, float]:
    """(success rate, buried episodes, median final rut [m]) of the zero-force rover."""
    import gymnasium as gym

    from ..envs.spec import ENV_ID

    env = gym.make(ENV_ID, damping_ratio=damping_ratio)
    wins, buried, rut = 0, 0, []
    zero = np.zeros(1, dtype=np.float32)
    for ep in range(episodes):
        env.reset(seed=seed + ep)
        while True:
            _, _, term, trunc, info = env.step(zero)
            if term or trunc:
                break
        wins += int(info["pulled_out"])
        buried += int(info["buried"])
        rut.append(info["rut_depth"])
    env.close()
    return wins / episodes, buried, float(np.median(rut))


def passive_table(episodes: int = 200, seed: int = 0, damping_ratios: Sequence[float] = DAMPING_RATIOS) -> str:
    """Markdown table of :func:`passive_outcomes` for each damping ratio."""
    lines = ["| damping ratio | success rate | buried | median final rut [mm] |", "|---|---|---|---|"]
    for zeta in damping_ratios:
        rate, buried, rut = passive_outcomes(zeta, episodes, seed)
        lines.append(f"| {zeta:g} | {100 * rate:.1f} % | {buried} | {1e3 * rut:.1f} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=200, help="episodes per damping ratio (default 200)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode (default 0)")
    parser.add_argument("--damping", type=float, nargs="+", default=list(DAMPING_RATIOS), help="damping ratios")
    args = parser.parse_args(argv)
    print(passive_table(args.episodes, args.seed, args.damping))
    return 0


if __name__ == "__main__":
    raise SystemExit(quiet_broken_pipe(main))
