"""Optional dependencies (import one, or fail with the install command of the extra that has it) and
the pieces every command line shares: its parser (help with defaults, ``--version``) and the end of
a command whose output is piped into ``head``.

Conventions of every command (``rover-soil ...``, ``rover-soil-figures``): bad input (arguments,
files, values) and a missing extra end with one line ``error: ...`` on stderr and status
:data:`BAD_INPUT` (2, as argparse's own errors).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Callable
from types import ModuleType
from typing import Any

__all__ = [
    "BAD_INPUT",
    "CommandParser",
    "HelpFormatter",
    "bad_input",
    "MissingExtraError",
    "command_parser",
    "pyplot",
    "quiet_broken_pipe",
    "require",
]

#: Exit status of bad input and of a missing extra (argparse exits with 2 too).
BAD_INPUT = 2


class MissingExtraError(ImportError):
    """An optional dependency is not installed; the message names the extra to install."""


def require(module: str, extra: str, purpose: str) -> ModuleType:
    """Import ``module``, or raise :class:`MissingExtraError` saying ``pip install "rover-soil-env[extra]"``."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingExtraError(
            f'{purpose} needs {module.split(".")[0]}: pip install "rover-soil-env[{extra}]" ({exc})'
        ) from None


def pyplot() -> ModuleType:
    """``matplotlib.pyplot`` on the non-interactive Agg backend (the ``plot`` extra)."""
    matplotlib = require("matplotlib", "plot", "plotting")
    matplotlib.use("Agg")
    return importlib.import_module("matplotlib.pyplot")


def quiet_broken_pipe(main: Callable[[], int]) -> int:
    """Run a command's ``main``; if stdout closes early (``| head``), end quietly as Unix tools do."""
    try:
        code = main()
        sys.stdout.flush()
        return code
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # no second error when Python flushes at exit
        return 1


class HelpFormatter(argparse.HelpFormatter):
    """Help that appends ``(default: X)`` to an option whose default means something.

    Left out: defaults that are None, False (flags) or empty, suppressed ones, and options whose
    help already says what the default is (contains "default").
    """

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        default: Any = action.default
        if (
            default is None
            or default is False
            or default == ""
            or default is argparse.SUPPRESS
            or (isinstance(default, (list, tuple)) and not default)
            or "default" in text.lower()
            or (not action.option_strings and action.nargs not in (argparse.OPTIONAL, argparse.ZERO_OR_MORE))
        ):
            return text
        shown = " ".join(str(v) for v in default) if isinstance(default, (list, tuple)) else str(default)
        return f"{text} (default: {shown.replace('%', '%%')})"


class CommandParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line ``error: ...`` on stderr and status :data:`BAD_INPUT`."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(BAD_INPUT, f"error: {message} (see {self.prog} --help)\n")


def bad_input(message: str) -> int:
    """Print ``error: message`` on stderr and return :data:`BAD_INPUT` (``return bad_input(...)`` in a ``main``)."""
    print(f"error: {message}", file=sys.stderr)
    return BAD_INPUT


def command_parser(prog: str, description: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of the command ``prog``: :class:`HelpFormatter`, ``-V/--version`` and
    one-line errors (:class:`CommandParser`)."""
    import rover_soil_env

    parser = CommandParser(prog=prog, description=description, formatter_class=HelpFormatter)
    parser.add_argument(
        "-V",
        "--version",
        action="version",
        version=f"{prog} {rover_soil_env.__version__}",
        help="print the version and exit",
    )
    return parser
