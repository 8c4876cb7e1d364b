"""``rover-soil`` command line: one entry point for every job of the project.

Each subcommand checks up front that its optional dependencies are installed and, if not, says
which extra to install, before any work. Every subcommand (and ``rover-soil-figures``) takes
``--help`` and ``--version``.

Exit status, the same for every subcommand:

* 0: done.
* 2 (:data:`rover_soil_env.extras.BAD_INPUT`): bad input -- bad or missing arguments, a bad config
  file, values out of range, a missing input file -- or a missing extra. The command prints one
  line ``error: ...`` on stderr (no traceback, no usage text; progress lines may precede it) and
  stops before writing results. Subcommands report it with :func:`rover_soil_env.extras.bad_input`;
  their parsers (:func:`command_parser`) print argparse's errors the same way.
* Anything else (a traceback, status 1) is a bug, not bad input, except that output piped into a
  command that closes early (``| head``) ends quietly.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
from collections.abc import Sequence

from rover_soil_env import extras
from rover_soil_env.extras import BAD_INPUT, quiet_broken_pipe

#: subcommand -> (module, help, extra, modules it needs before it starts)
COMMANDS: dict[str, tuple[str, str, str, tuple[str, ...]]] = {
    "train": ("agents.train", "train PPO or SAC from a config", "rl", ("stable_baselines3", "torch", "yaml", "tqdm")),
    "evaluate": (
        "agents.evaluate",
        "rank controllers against the passive, undamped reference",
        "rl",
        ("stable_baselines3", "torch", "yaml", "tqdm", "matplotlib"),
    ),
    "oracle": (
        "agents.feasibility",
        "plan the oracle (knows the soil) on an evaluation set: feasibility labels",
        "rl",
        ("yaml", "tqdm"),
    ),
    "tune": ("agents.tune", "tune the classical controllers on training scenarios", "rl", ("yaml",)),
    "benchmark": ("benchmarks.run", "speed and accuracy benchmarks", "rl", ("stable_baselines3", "torch", "yaml")),
    "sweep": (
        "agents.sweep",
        "multi-seed training and hyperparameter sweeps on Ray Tune",
        "sweep",
        ("stable_baselines3", "torch", "yaml", "ray", "rliable", "matplotlib"),
    ),
    "sweep-report": (
        "agents.sweep_report",
        "statistics of a sweep: IQM, bootstrap CIs, curves, profiles",
        "sweep",
        ("yaml", "rliable", "matplotlib"),
    ),
    "identify": (
        "agents.identify",
        "fit soil parameters to plate-sinkage tests, with uncertainty",
        "plot",
        (),  # matplotlib only for the figures: agents.identify checks it unless --no-plots
    ),
}


def command_parser(command: str, description: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of ``rover-soil COMMAND``: defaults shown in ``--help``, ``--version``."""
    return extras.command_parser(f"rover-soil {command}", description)


def missing_modules(modules: Sequence[str]) -> list[str]:
    """The modules of ``modules`` that cannot be imported here (checked without importing them)."""
    return [m for m in modules if importlib.util.find_spec(m) is None]


def require_extra(command: str) -> None:
    """Exit with the install command of the extra that ``command`` needs when a module is missing."""
    _, _, extra, modules = COMMANDS[command]
    missing = missing_modules(modules)
    if missing:
        print(
            f'error: `rover-soil {command}` needs: pip install "rover-soil-env[{extra}]" (missing: {", ".join(missing)})',
            file=sys.stderr,
        )
        raise SystemExit(BAD_INPUT)


def _usage() -> str:
    from rover_soil_env import __version__

    lines = [f"rover-soil {__version__}", "usage: rover-soil {" + ",".join(COMMANDS) + "} [options]", ""]
    lines += [f"  {name:10s} {help_}   [extra: {extra}]" for name, (_, help_, extra, _) in COMMANDS.items()]
    lines += ["", "rover-soil COMMAND --help shows the options of COMMAND; rover-soil --version the version."]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    return quiet_broken_pipe(lambda: _main(list(sys.argv[1:] if argv is None else argv)))


def _main(argv: list[str]) -> int:
    if argv and argv[0] in ("-V", "--version"):
        from rover_soil_env import __version__

        print(f"rover-soil {__version__}")
        return 0
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in COMMANDS:
        print(_usage())
        if argv and argv[0] not in ("-h", "--help"):
            print(f"\nerror: unknown command {argv[0]!r}", file=sys.stderr)
        return 0 if argv and argv[0] in ("-h", "--help") else BAD_INPUT
    require_extra(argv[0])
    module = importlib.import_module(COMMANDS[argv[0]][0])
    return int(module.main(argv[1:]) or 0)


if __name__ == "__main__":
    raise SystemExit(main())
