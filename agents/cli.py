"""``rover-soil`` command line: ``train``, ``evaluate``, ``tune``, ``benchmark`` and ``identify``."""

from __future__ import annotations

import sys
from collections.abc import Sequence

COMMANDS = {
    "train": ("agents.train", "train PPO or SAC from a config"),
    "evaluate": ("agents.evaluate", "rank controllers against the passive, undamped reference"),
    "tune": ("agents.tune", "tune the classical controllers on training scenarios"),
    "benchmark": ("benchmarks.run", "speed and accuracy benchmarks"),
    "identify": ("agents.identify", "fit soil parameters to plate-sinkage tests, with uncertainty"),
}


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in COMMANDS:
        lines = ["usage: rover-soil {" + ",".join(COMMANDS) + "} [options]", ""]
        lines += [f"  {name:10s} {help_}" for name, (_, help_) in COMMANDS.items()]
        print("\n".join(lines))
        return 0 if argv and argv[0] in ("-h", "--help") else 2
    import importlib

    module = importlib.import_module(COMMANDS[argv[0]][0])
    return int(module.main(argv[1:]) or 0)


if __name__ == "__main__":
    raise SystemExit(main())
