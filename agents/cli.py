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
* The errors that bad input files raise below the subcommands' own checks (the project's
  ``ValueError`` subclasses, ``OSError``, YAML, JSON, zip and pickle errors, and a
  ``RecursionError`` or ``MemoryError`` while parsing) are caught here too and reported the same
  way, in one line cut to :data:`MAX_MESSAGE` characters; ``--debug`` anywhere on the command
  line shows the traceback instead.
* 130: interrupted (Ctrl-C), with one line and no traceback.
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
        "rover_soil_env.identify.cli",
        "fit soil parameters to plate-sinkage tests, with uncertainty",
        "plot",
        (),  # matplotlib only for the figures: rover_soil_env.identify.cli checks it unless --no-plots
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
    lines += [
        "",
        "rover-soil COMMAND --help shows the options of COMMAND; rover-soil --version the version;",
        "--debug (anywhere) shows the traceback of an error instead of its one-line message.",
    ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    return quiet_broken_pipe(lambda: _main(list(sys.argv[1:] if argv is None else argv)))


def run_module(module: str) -> int:
    """``python -m <module>`` of a command's module: the same as ``rover-soil <command>``, so its
    errors get the same one-line style and exit codes."""
    (command,) = [name for name, spec in COMMANDS.items() if spec[0] == module]
    return main([command, *sys.argv[1:]])


#: Longest error line printed [characters].
MAX_MESSAGE = 500
#: Exit status after Ctrl-C (128 + SIGINT, as shells report it).
INTERRUPTED = 130


def input_errors() -> tuple[type[BaseException], ...]:
    """The exception types that mean bad input when they reach the command line (see the module doc)."""
    import pickle
    import zipfile

    types: list[type[BaseException]] = [
        ValueError,
        OSError,
        EOFError,
        RecursionError,
        MemoryError,
        zipfile.BadZipFile,
        pickle.UnpicklingError,
    ]
    if "yaml" in sys.modules:
        types.append(sys.modules["yaml"].YAMLError)
    return tuple(types)


def error_line(exc: BaseException) -> str:
    """One line for ``exc``: its message (with its type unless a ``ValueError``), cut to :data:`MAX_MESSAGE`."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    if not isinstance(exc, ValueError) or type(exc).__module__.startswith(("yaml", "json")):
        text = f"{type(exc).__name__}: {text}"
    return text if len(text) <= MAX_MESSAGE else text[: MAX_MESSAGE - 3] + "..."


def _main(argv: list[str]) -> int:
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    try:
        return _dispatch(argv)
    except KeyboardInterrupt:
        if debug:
            raise
        print("interrupted", file=sys.stderr)
        return INTERRUPTED
    except Exception as exc:
        if debug or not isinstance(exc, input_errors()):
            raise
        print(f"error: {error_line(exc)} (--debug shows the traceback)", file=sys.stderr)
        return BAD_INPUT


def _dispatch(argv: list[str]) -> int:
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
