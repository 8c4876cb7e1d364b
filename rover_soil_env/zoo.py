"""Run an RL Baselines3 Zoo script with ``RoverSoilDrop-v0`` registered.

    python -m rover_soil_env.zoo record_video --algo ppo --env RoverSoilDrop-v0 -f agents/policies/zoo -n 250

``rl_zoo3.train`` and ``rl_zoo3.enjoy`` take ``--gym-packages rover_soil_env``, which registers the
env; ``rl_zoo3.record_video`` and ``rl_zoo3.record_training`` have no such option, so this module
imports the package (which registers the env) and then runs the zoo script with the remaining
arguments, unchanged. Needs the ``zoo`` extra.
"""

from __future__ import annotations

import runpy
import sys
from collections.abc import Sequence

SCRIPTS = ("train", "enjoy", "record_video", "record_training")


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] not in SCRIPTS:
        print(f"usage: python -m rover_soil_env.zoo {{{','.join(SCRIPTS)}}} [rl_zoo3 arguments]", file=sys.stderr)
        return 2
    from .extras import require

    require("rl_zoo3", "zoo", "the RL-Zoo scripts")
    from . import register_envs

    register_envs()
    sys.argv = [f"rl_zoo3.{args[0]}", *args[1:]]
    runpy.run_module(f"rl_zoo3.{args[0]}", run_name="__main__", alter_sys=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
