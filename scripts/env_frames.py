"""Make docs/figures/env_frames.png: four rendered frames of one RoverSoilDrop-v0 episode.

python scripts/env_frames.py [--out docs/figures/env_frames.png]

The tuned ``pump`` controller on dry sand from a 0.3 m drop (render_mode="rgb_array_list"):
falling, sinking, pumping while stuck, and the pull-out step.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np
from PIL import Image

import rover_soil_env  # noqa: F401  (registers the env)
from agents.control.controllers import tuned_controller_params
from agents.training.policies import make_controller
from rover_soil_env.envs.spec import ENV_ID

ROOT = Path(__file__).resolve().parents[1]


def episode_frames(soil: str = "dry_sand", drop_height: float = 0.3) -> list[np.ndarray]:
    """The four frames: first in the air after 0.2 s, first sinkage, first stuck while pushing, the last."""
    env = gym.make(ENV_ID, render_mode="rgb_array_list")
    ctl = make_controller("pump", tuned_controller_params())
    obs, info = env.reset(seed=0, options={"soil": soil, "drop_height": drop_height})
    ctl.reset(env.unwrapped.config)  # type: ignore[attr-defined]
    infos, actions = [info], [0.0]
    while True:
        action = ctl.act(obs)
        obs, _, terminated, truncated, info = env.step(action)
        infos.append(info)
        actions.append(float(action[0]))
        if terminated or truncated:
            break
    frames = env.render()
    env.close()

    def first(pred) -> int:
        return next(k for k, inf in enumerate(infos) if pred(k, inf))

    picks = [
        first(lambda k, inf: inf["stage"] == "air" and inf["t"] >= 0.2),
        first(lambda k, inf: inf["stage"] == "sinkage"),
        first(lambda k, inf: inf["stage"] == "stuck" and actions[k] > 0.5),
        len(infos) - 1,
    ]
    return [frames[k] for k in picks]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "figures" / "env_frames.png")
    args = p.parse_args(argv)
    frames = episode_frames()
    gap = np.full((frames[0].shape[0], 6, 3), 255, dtype=np.uint8)
    row = [frames[0]]
    for f in frames[1:]:
        row += [gap, f]
    Image.fromarray(np.hstack(row)).save(args.out, optimize=True)
    print(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
