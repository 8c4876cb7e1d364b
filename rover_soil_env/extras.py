"""Optional dependencies: import one, or fail with the install command of the extra that has it."""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable
from types import ModuleType

__all__ = ["MissingExtraError", "pyplot", "quiet_broken_pipe", "require"]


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
