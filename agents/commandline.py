"""What every command of ``rover-soil`` shares: its table, its parser, its one-line errors.

The command modules (``agents.training.train``, ``agents.evaluation.evaluate``, ...) import this
module, never :mod:`agents.cli`, which dispatches to them by name (:data:`COMMANDS`): imports go
one way. The exit statuses are those of :mod:`agents.cli`.
"""

from __future__ import annotations

import argparse
import importlib.util
import pickle
import sys
import zipfile
from collections.abc import Callable, Sequence

from rover_soil_env import extras
from rover_soil_env.extras import BAD_INPUT, quiet_broken_pipe

#: subcommand -> (module, help, extra, modules it needs before it starts)
COMMANDS: dict[str, tuple[str, str, str, tuple[str, ...]]] = {
    "train": (
        "agents.training.train",
        "train PPO, SAC, TQC or CrossQ from a config",
        "rl",
        ("stable_baselines3", "torch", "yaml", "tqdm"),
    ),
    "evaluate": (
        "agents.evaluation.evaluate",
        "rank controllers against the passive, undamped reference",
        "rl",
        ("stable_baselines3", "torch", "yaml", "tqdm", "matplotlib", "rliable"),
    ),
    "oracle": (
        "agents.evaluation.labels",
        "plan the oracle (knows the soil) on an evaluation set: feasibility labels",
        "rl",
        ("yaml", "tqdm"),
    ),
    "tune": ("agents.training.tune", "tune the classical controllers on training scenarios", "rl", ("yaml",)),
    "benchmark": ("benchmarks.run", "speed and accuracy benchmarks", "rl", ("stable_baselines3", "torch", "yaml")),
    "sweep": (
        "agents.studies.sweep",
        "multi-seed training and hyperparameter sweeps on Ray Tune",
        "sweep",
        ("stable_baselines3", "torch", "yaml", "ray", "rliable", "matplotlib"),
    ),
    "sweep-report": (
        "agents.studies.report",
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


#: Longest error line printed [characters].
MAX_MESSAGE = 500


#: Exit status after Ctrl-C (128 + SIGINT, as shells report it).
INTERRUPTED = 130


def input_errors() -> tuple[type[BaseException], ...]:
    """The exception types that mean bad input when they reach the command line (see the module doc)."""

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


def guarded(run: Callable[[list[str]], int], argv: list[str]) -> int:
    """``run(argv)`` with the command line's error handling: ``--debug`` anywhere shows tracebacks;
    otherwise bad input is one line and exit 2 (:func:`input_errors`), Ctrl-C one line and 130."""
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    try:
        return run(argv)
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


def run_command(command: str, main: Callable[[Sequence[str]], int | None]) -> int:
    """``python -m <module>`` of a command's module: the same as ``rover-soil <command>`` (its extra
    checked first, its errors in the same one-line style and exit codes)."""

    def run(argv: list[str]) -> int:
        require_extra(command)
        return int(main(argv) or 0)

    return quiet_broken_pipe(lambda: guarded(run, list(sys.argv[1:])))
