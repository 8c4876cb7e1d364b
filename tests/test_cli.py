"""The command line: ``--version`` and help texts of every command, a one-line error and status 2 on bad input."""

from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

from agents import cli, commandline
from rover_soil_env import __version__

COMMANDS = list(cli.COMMANDS)


def _available(command: str) -> None:
    missing = commandline.missing_modules(cli.COMMANDS[command][3])
    if missing:
        pytest.skip(f"rover-soil {command} needs {missing}")


class _Captured(Exception):
    pass


def _parser_of(main, monkeypatch) -> argparse.ArgumentParser:
    """The parser that ``main()`` parses its arguments with (captured at ``parse_args``)."""
    seen: list[argparse.ArgumentParser] = []

    def capture(self, args=None, namespace=None):
        seen.append(self)
        raise _Captured

    with monkeypatch.context() as m:
        m.setattr(argparse.ArgumentParser, "parse_args", capture)
        with pytest.raises(_Captured):
            main()
    return seen[0]


def _parsers(monkeypatch):
    """(program, parser) of every command of ``rover-soil`` and of ``rover-soil-figures``."""
    for command in COMMANDS:
        if commandline.missing_modules(cli.COMMANDS[command][3]):
            continue
        yield f"rover-soil {command}", _parser_of(lambda c=command: cli.main([c]), monkeypatch)
    from rover_soil_env.validation import figures

    yield "rover-soil-figures", _parser_of(lambda: figures.main([]), monkeypatch)


def _exit_status(fn) -> int:
    try:
        return int(fn() or 0)
    except SystemExit as exc:
        assert exc.code is None or isinstance(exc.code, int), f"exit with a message, status 1: {exc.code!r}"
        return int(exc.code or 0)


def test_every_option_of_every_command_has_a_help_text_and_no_default_none(monkeypatch):
    seen = []
    for prog, parser in _parsers(monkeypatch):
        seen.append(prog)
        assert parser.prog == prog
        for action in parser._actions:
            name = "/".join(action.option_strings) or action.dest
            assert action.help and action.help.strip(), f"{prog} {name}: no help text"
        text = parser.format_help()
        assert "(default: None)" not in text and "(default: False)" not in text, f"{prog}:\n{text}"
        assert "--version" in text, prog
    # independent: the console scripts of pyproject.toml and the commands listed by `rover-soil --help`
    assert len(seen) >= 9 and "rover-soil-figures" in seen


@pytest.mark.parametrize("command", COMMANDS)
def test_version_on_every_subcommand(command, capsys):
    _available(command)
    assert _exit_status(lambda: cli.main([command, "--version"])) == 0
    assert capsys.readouterr().out == f"rover-soil {command} {__version__}\n"


def test_version_of_the_figures_command(capsys):
    from rover_soil_env.validation import figures

    assert _exit_status(lambda: figures.main(["--version"])) == 0
    assert capsys.readouterr().out == f"rover-soil-figures {__version__}\n"


#: one bad input per command (a missing file, an unknown name or an out-of-range value), run in an empty folder
BAD_INPUT = {
    "train": ["--algo", "ppo", "--config", "no-such-config", "--no-progress"],
    "evaluate": ["--controllers", "no-such-controller", "--scenarios", "2", "--out", "ev", "--no-progress"],
    "oracle": ["--scenarios", "0"],
    "tune": ["--project-config", "no-such-project.yml"],
    "benchmark": ["--training-run", "ppo=no-such-run"],
    "sweep": ["--config", "no-such-sweep"],
    "sweep-report": ["no-such-study"],
    "identify": ["no-such-plate.csv"],
}


def test_every_command_has_a_bad_input_case():
    assert sorted(BAD_INPUT) == sorted(COMMANDS)


@pytest.mark.parametrize("command", COMMANDS)
def test_bad_input_exits_2_with_a_one_line_error(command, tmp_path, monkeypatch, capsys):
    _available(command)
    monkeypatch.chdir(tmp_path)
    status = _exit_status(lambda: cli.main([command, *BAD_INPUT[command]]))
    err = capsys.readouterr().err
    assert status == 2, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err
    # one error line, the last (progress lines such as "rover-soil train: starting ppo" may come before it)
    assert [line for line in lines if "error" in line.lower()] == lines[-1:] and lines[-1].startswith("error: "), err
    assert not list(tmp_path.iterdir()), "bad input must fail before writing anything"


def test_figures_bad_out_exits_2(tmp_path, capsys):
    from rover_soil_env.validation import figures

    not_a_folder = tmp_path / "file"
    not_a_folder.write_text("")
    assert _exit_status(lambda: figures.main(["--out", str(not_a_folder)])) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err and str(not_a_folder) in err


def test_missing_extra_exits_2_naming_it(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "rliable", None)  # importlib.util.find_spec now reports it missing
    assert _exit_status(lambda: cli.main(["sweep-report", "study"])) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and 'pip install "rover-soil-env[sweep]"' in err and "\n" not in err


#: Run first in a fresh interpreter: ``import matplotlib`` fails, and every attempt is recorded in ``BLOCKED``.
NO_MATPLOTLIB = """
import importlib.abc, sys
BLOCKED = []
class _Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] == "matplotlib":
            BLOCKED.append(name)
            raise ModuleNotFoundError(f"No module named {name!r}")
        return None
sys.meta_path.insert(0, _Block())
sys.modules.pop("matplotlib", None)
"""


def _without_matplotlib(code: str, cwd: Path) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter in which ``import matplotlib`` fails."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run(
        [sys.executable, "-c", NO_MATPLOTLIB + code], capture_output=True, text=True, cwd=cwd, env=env, timeout=300
    )


def test_figures_without_matplotlib_name_the_extra(tmp_path):
    proc = _without_matplotlib(
        "from rover_soil_env.validation.figures import main\nraise SystemExit(main(['--out', 'figs']))", tmp_path
    )
    assert proc.returncode == 2, proc.stderr
    err = proc.stderr.strip()
    assert "Traceback" not in err and "\n" not in err, err
    assert err.startswith("error: ") and 'pip install "rover-soil-env[plot]"' in err
    assert not (tmp_path / "figs").exists()


CMU_PLATES = sorted((ROOT / "tests/data/cmu-sandbox-plates").glob("plate_*mm_*.csv"))


def test_identify_no_plots_never_imports_matplotlib(tmp_path):
    files = [str(f) for f in CMU_PLATES[::2]]  # 5 tests, every diameter
    proc = _without_matplotlib(
        "from agents import cli\n"
        f"status = cli.main(['identify', *{files!r}, '--model', 'size-power', '--bootstrap', '4', "
        "'--no-plots', '--out', 'out'])\n"
        "print('matplotlib imports:', BLOCKED)\n"
        "raise SystemExit(status)\n",
        tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert "matplotlib imports: []" in proc.stdout
    assert (tmp_path / "out/soil.yml").is_file() and not (tmp_path / "out/fits.png").exists()


def test_identify_with_plots_without_matplotlib_names_the_extra(tmp_path):
    files = [str(f) for f in CMU_PLATES]
    proc = _without_matplotlib(
        f"from agents import cli\nraise SystemExit(cli.main(['identify', *{files!r}, '--out', 'out']))", tmp_path
    )
    assert proc.returncode == 2, proc.stderr
    err = proc.stderr.strip()
    assert "Traceback" not in err and "\n" not in err, err
    assert err.startswith("error: ") and 'pip install "rover-soil-env[plot]"' in err and "--no-plots" in err
    assert not (tmp_path / "out").exists(), "the check comes before any work"


@pytest.mark.parametrize("name", ["plate_60mm_missing.csv", "no-diameter-in-this-name.csv"])
def test_identify_missing_file_says_file_not_found(name, tmp_path, capsys):
    missing = tmp_path / "data" / name
    argv = ["identify", str(missing), *map(str, CMU_PLATES[:3]), "--out", str(tmp_path / "out")]
    assert _exit_status(lambda: cli.main(argv)) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"error: file not found: {missing}"


def test_docs_identify_example_runs_on_the_shipped_plate_files(tmp_path, capsys):
    """The CMU example of docs/identify.md, run from the root of a clone (a faster bootstrap, no plots)."""
    page = (ROOT / "docs" / "identify.md").read_text()
    commands = [
        line.strip()
        for line in page.splitlines()
        if line.strip().startswith("rover-soil identify ") and "PLATE_CSV" not in line
    ]
    assert len(commands) == 1, commands
    argv = shlex.split(commands[0])[1:]
    paths = [a for a in argv if a.endswith(".csv")]
    assert paths and all(not Path(p).is_absolute() and not p.startswith("..") for p in paths), paths
    files = [str(f) for p in paths for f in sorted(ROOT.glob(p))]  # the shell's expansion in the clone
    assert len(files) == 9 and {Path(f).name for f in files} == {f.name for f in CMU_PLATES}
    argv = [a for a in argv if not a.endswith(".csv")] + files
    argv += ["--bootstrap", "4", "--no-plots", "--out", str(tmp_path / "out")]  # the last value wins
    assert _exit_status(lambda: cli.main(argv)) == 0, capsys.readouterr().err
    assert "Smallest cross-diameter error: **size-power**" in capsys.readouterr().out


def test_rover_soil_cli_help(root):
    proc = subprocess.run([sys.executable, "-m", "agents.cli", "--help"], capture_output=True, text=True, cwd=root)
    assert proc.returncode == 0 and "evaluate" in proc.stdout
