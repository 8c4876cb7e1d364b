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
  their parsers (:func:`agents.commandline.command_parser`) print argparse's errors the same way.
* The errors that bad input files raise below the subcommands' own checks (the project's
  ``ValueError`` subclasses, ``OSError``, YAML, JSON, zip and pickle errors, and a
  ``RecursionError`` or ``MemoryError`` while parsing) are caught here too and reported the same
  way, in one line cut to :data:`agents.commandline.MAX_MESSAGE` characters; ``--debug`` anywhere on the command
  line shows the traceback instead.
* 130: interrupted (Ctrl-C), with one line and no traceback.
* Anything else (a traceback, status 1) is a bug, not bad input, except that output piped into a
  command that closes early (``| head``) ends quietly.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Sequence

from agents import paths
from agents.commandline import COMMANDS, guarded, require_extra
from rover_soil_env import __version__
from rover_soil_env.extras import BAD_INPUT, quiet_broken_pipe


def _usage() -> str:
    lines = [f"rover-soil {__version__}", "usage: rover-soil {" + ",".join(COMMANDS) + "} [options]", ""]
    lines += [f"  {name:10s} {help_}   [extra: {extra}]" for name, (_, help_, extra, _) in COMMANDS.items()]
    lines += [
        "",
        "rover-soil COMMAND --help shows the options of COMMAND; rover-soil --version the version;",
        "--debug (anywhere) shows the traceback of an error instead of its one-line message.",
    ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    return quiet_broken_pipe(lambda: guarded(_dispatch, list(sys.argv[1:] if argv is None else argv)))


def _dispatch(argv: list[str]) -> int:
    if argv and argv[0] in ("-V", "--version"):
        print(f"rover-soil {__version__}")
        return 0
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in COMMANDS:
        print(_usage())
        if argv and argv[0] not in ("-h", "--help"):
            print(f"\nerror: unknown command {argv[0]!r}", file=sys.stderr)
        return 0 if argv and argv[0] in ("-h", "--help") else BAD_INPUT
    require_extra(argv[0])
    name = COMMANDS[argv[0]][0]
    if name.startswith("benchmarks."):
        find_repository_benchmarks()
    module = importlib.import_module(name)
    return int(module.main(argv[1:]) or 0)


def find_repository_benchmarks() -> None:
    """Make the repository's ``benchmarks/`` importable: it is not installed with the package (a
    top-level ``benchmarks`` could collide with another distribution's), so ``rover-soil benchmark``
    runs from a clone (an editable install) and says so elsewhere."""
    if importlib.util.find_spec("benchmarks") is not None:
        return
    root = paths.PACKAGE.parent
    if not (root / "benchmarks" / "run.py").is_file():
        raise FileNotFoundError(
            "rover-soil benchmark runs the repository's benchmarks/, which the package does not install: "
            "run it from a clone (git clone ..., pip install -e .)"
        )
    sys.path.insert(0, str(root))


if __name__ == "__main__":
    raise SystemExit(main())
