"""Identify pressure-sinkage parameters from plate-sinkage tests (``rover-soil identify``).

Usage::

    rover-soil identify PLATE_CSV... [--diameter D ...] [--model bekker reece size-power]
                        [--offset fit|none] [--bootstrap N] [--seed S] [--width B]
                        [--predict-wheel RADIUS WIDTH] [--out DIR]

Each CSV holds one loading curve with the columns ``sinkage_m`` [m] and ``force_N`` [N]. The
plate diameter comes from ``--diameter`` (metres; one value for all files or one per file) or,
without it, from the file name (``plate_60mm_...`` is 0.060 m). Writes ``fit.json``,
``report.md``, ``fits.png``, soil files (``soil.yml``/``soil.json`` for the model with the
smallest cross-diameter error, ``soil_<model>.*`` for each) and, with ``--predict-wheel``,
``wheel_prediction.csv``/``.png``. The methods are documented in :mod:`rover_soil_env.identify`.
Bad input exits with ``error: ...`` (naming the file and row) and status 2; so does a missing
``plot`` extra (matplotlib), except with ``--no-plots``, which never imports it.

``rover-soil identify`` (:mod:`agents.cli`) runs :func:`main` under the error handling shared by
all its subcommands (``--debug``, one line for an ``OSError``, 130 after Ctrl-C);
``python -m rover_soil_env.identify`` runs it on its own.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path

from ..dynamics import RoverParameters
from ..extras import MissingExtraError, bad_input, command_parser, require
from .models import MODELS
from .pipeline import identify
from .plates import read_plate_tests
from .report import write_outputs
from .wheel import check_wheel_size

__all__ = ["PROG", "build_parser", "main"]

#: The command's name in its help, version and messages.
PROG = "rover-soil identify"


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``rover-soil identify`` (help with defaults, ``--version``)."""
    p = command_parser(PROG, __doc__.split("\n\n")[0])
    p.add_argument("csv", nargs="+", metavar="PLATE_CSV", help="plate test CSVs (sinkage_m, force_N)")
    p.add_argument(
        "--diameter",
        nargs="+",
        type=float,
        metavar="D",
        help="plate diameter(s) [m]: one for all files or one per file (default: from the file name)",
    )
    p.add_argument("--model", nargs="+", choices=MODELS, default=list(MODELS), help="models to fit (default: all)")
    p.add_argument(
        "--offset",
        choices=("fit", "none"),
        default="fit",
        help="first-contact sinkage offset per test: fit it (default) or none",
    )
    p.add_argument("--offset-bound", type=float, default=0.003, help="largest |offset| [m] (default 0.003)")
    p.add_argument(
        "--plate-length",
        choices=("radius", "diameter"),
        default="radius",
        help="which plate length is b in Bekker/Reece (default: radius, Bekker's convention)",
    )
    p.add_argument("--bootstrap", type=int, default=300, help="bootstrap resamples (default 300)")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    p.add_argument(
        "--width",
        type=float,
        default=RoverParameters().width,
        help=f"wheel width [m] of the soil files (default {RoverParameters().width:g}, the env's rover)",
    )
    p.add_argument(
        "--predict-wheel",
        nargs=2,
        type=float,
        metavar=("RADIUS", "WIDTH"),
        help="predict the clamped-wheel force-sinkage curve (Eq. 17) of this wheel [m]",
    )
    p.add_argument(
        "--predict-at",
        nargs="+",
        type=float,
        default=[0.01, 0.02, 0.03, 0.04],
        metavar="Z",
        help="sinkages [m] tabulated in the report (default 0.01 0.02 0.03 0.04)",
    )
    p.add_argument("--name", default="identified", help="soil name in the soil files")
    p.add_argument("--source", default="", help="data source text for the report and the soil files")
    p.add_argument("--out", default="results/identify", help="output folder (default results/identify)")
    p.add_argument("--no-plots", action="store_true", help="skip the figures (matplotlib is then not needed)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``rover-soil identify`` on ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    if not args.no_plots:
        try:  # before any work: the figures need the plot extra
            require("matplotlib", "plot", f"{PROG} (its figures; --no-plots skips them)")
        except MissingExtraError as exc:
            return bad_input(str(exc))
    try:
        if args.bootstrap < 1:
            raise ValueError(f"--bootstrap must be >= 1, got {args.bootstrap}")
        if not args.width > 0:
            raise ValueError(f"--width must be > 0 m, got {args.width}")
        if args.diameter is not None:
            for d in args.diameter:
                if not d > 0:
                    raise ValueError(f"--diameter must be > 0 m, got {d!r}")
        out = Path(args.out)
        if out.exists() and not out.is_dir():  # before the fit, not after it
            raise ValueError(f"--out {out}: exists and is not a folder")
        if args.predict_wheel:  # before the fit, not after it
            check_wheel_size(*args.predict_wheel)
        tests = read_plate_tests(args.csv, args.diameter)
        for t in tests:
            if t.diameter_source.startswith("file name"):
                print(f"{t.name}: plate diameter {t.diameter:g} m from the file name")
        print(
            f"fitting {', '.join(args.model)} to {len(tests)} tests, {args.bootstrap} bootstrap resamples and "
            "leave-one-diameter-out cross-validation (about 20 s on two cores)",
            file=sys.stderr,
            flush=True,
        )
        result = identify(
            tests,
            args.model,
            offset=args.offset,
            offset_bound=args.offset_bound,
            plate_length=args.plate_length,
            resamples=args.bootstrap,
            seed=args.seed,
            wheel=tuple(args.predict_wheel) if args.predict_wheel else None,
        )
        print(f"writing the fit, report and plots to {args.out}", file=sys.stderr, flush=True)
        written = write_outputs(
            result,
            args.out,
            width=args.width,
            name=args.name,
            source=args.source,
            command=f"{PROG} " + " ".join(shlex.quote(a) for a in argv),
            predict_at=args.predict_at,
            plots=not args.no_plots,
        )
    except ValueError as exc:
        return bad_input(str(exc))
    for warning in result.warnings:
        print(f"warning: {warning}")
    print((written["report.md"]).read_text())
    return 0
