"""Run an RL Baselines3 Zoo script with ``RoverSoilDrop-v0`` registered.

    python -m rover_soil_env.zoo record_video --algo ppo --env RoverSoilDrop-v0 -f agents/policies/zoo -n 250

``rl_zoo3.train`` and ``rl_zoo3.enjoy`` take ``--gym-packages rover_soil_env``, which registers the
env; ``rl_zoo3.record_video`` and ``rl_zoo3.record_training`` have no such option, so this module
imports the package (which registers the env) and then runs the zoo script with the remaining
arguments. Needs the ``zoo`` extra.

The two video scripts write their videos, by default, into the run folder they read (``-f``),
which for the shipped runs (``agents/policies/zoo``) is inside the installed package. Here
their output goes under the current directory instead, unless ``-o/--output-folder`` is given
(:func:`video_output_folder`): ``videos/<algo>-<env>/`` for ``record_video`` and
``videos/<algo>-<env>-training/`` for ``record_training`` (which empties its folder first). An
output folder inside the installed packages (``rover_soil_env``, ``agents``) is refused.
"""

from __future__ import annotations

import argparse
import importlib.util
import runpy
import sys
from collections.abc import Sequence
from pathlib import Path

SCRIPTS = ("train", "enjoy", "record_video", "record_training")
#: The scripts that write videos (their ``-o/--output-folder`` defaults to ``<-f run>/videos``).
VIDEO_SCRIPTS = ("record_video", "record_training")


def package_dirs() -> list[Path]:
    """The folders of the installed packages of this project: ``rover_soil_env`` and ``agents``."""
    dirs = [Path(__file__).resolve().parent]
    spec = importlib.util.find_spec("agents")  # located, not imported
    for location in (spec.submodule_search_locations or []) if spec is not None else []:
        if (Path(location) / "policies").is_dir():
            dirs.append(Path(location).resolve())
    return dirs


def video_output_folder(script: str, args: Sequence[str]) -> tuple[list[str], str]:
    """The arguments of a video script with its output folder made explicit, and that folder.

    ``-o/--output-folder`` is kept as given; without it, ``videos/<algo>-<env>/`` (``record_video``)
    or ``videos/<algo>-<env>-training/`` (``record_training``) under the current directory is added
    (``--algo`` and ``--env`` default to the zoo's, ``ppo`` and ``CartPole-v1``).

    Raises:
        SystemExit: the folder is inside an installed package of this project (:func:`package_dirs`).
    """
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("-o", "--output-folder")
    parser.add_argument("--algo", default="ppo")
    parser.add_argument("--env", default="CartPole-v1")
    known, _ = parser.parse_known_args(list(args))
    args = list(args)
    folder = known.output_folder
    if folder is None:
        suffix = "-training" if script == "record_training" else ""
        folder = str(Path.cwd() / "videos" / f"{known.algo}-{known.env}{suffix}")
        args += ["-o", folder]
    resolved = Path(folder).resolve()
    for package in package_dirs():
        if resolved.is_relative_to(package):
            raise SystemExit(
                f"error: output folder {folder} is inside the installed package {package}; videos are written "
                "under the current directory (omit -o for ./videos/) or into a folder given with -o outside it"
            )
    return args, folder


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] not in SCRIPTS:
        print(f"usage: python -m rover_soil_env.zoo {{{','.join(SCRIPTS)}}} [rl_zoo3 arguments]", file=sys.stderr)
        return 2
    from .extras import require

    require("rl_zoo3", "zoo", "the RL-Zoo scripts")
    from . import register_envs

    script, rest = args[0], args[1:]
    if script in VIDEO_SCRIPTS:
        rest, folder = video_output_folder(script, rest)
        print(f"rover_soil_env.zoo {script}: videos go to {folder}", file=sys.stderr, flush=True)
    register_envs()
    sys.argv = [f"rl_zoo3.{script}", *rest]
    runpy.run_module(f"rl_zoo3.{script}", run_name="__main__", alter_sys=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
