"""A newcomer's first hour, in fresh virtual environments: each extra installed alone, the README walked.

* base install (``pip install .``): the physics runs and ``rover-soil evaluate`` names the extra it needs;
* ``[rl]`` alone: ``rover-soil evaluate`` on 20 scenarios and a short ``rover-soil train``;
* ``[zoo]`` alone: every Python snippet of the README's Quickstart (the env, the physics,
  ``load_policy``, ``RecordVideo`` for one episode), zoo ``enjoy`` of the shipped policies for 100
  steps and ``record_video`` through ``rover_soil_env.zoo``.

The installs take the CPU torch of ``constraints.txt`` (this project's machines). Slow: a few
minutes, most of it pip.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

pytestmark = pytest.mark.slow


def _venv(tmp: Path, extra: str) -> Path:
    """A fresh venv with this project installed from its own files (non-editable) and ``extra``."""
    env_dir = tmp / f"venv-{extra or 'base'}"
    subprocess.run([sys.executable, "-m", "venv", str(env_dir)], check=True, timeout=300)
    py = env_dir / "bin" / "python"
    target = f"{ROOT}[{extra}]" if extra else str(ROOT)
    # --no-compile: no bytecode for every installed module up front (about half of pip's time for
    # [rl] here); what the tests import is compiled when imported, as without pip's step
    cmd = [str(py), "-m", "pip", "install", "--quiet", "--no-compile", "-c", str(ROOT / "constraints.txt"), target]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1500)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return env_dir


def _run(env_dir: Path, args: list[str], cwd: Path, timeout: float = 900) -> subprocess.CompletedProcess:
    env = dict(os.environ, PATH=f"{env_dir / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}", MPLBACKEND="Agg")
    env.pop("PYTHONPATH", None)
    return subprocess.run(args, capture_output=True, text=True, cwd=cwd, env=env, timeout=timeout)


def _readme_snippets() -> list[str]:
    """The Python code blocks of the README's Quickstart section, in order."""
    text = (ROOT / "README.md").read_text()
    section = text.split("## Quickstart", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def test_base_install_runs_the_physics_and_names_the_missing_extra(tmp_path):
    env_dir = _venv(tmp_path, "")
    py = str(env_dir / "bin" / "python")
    physics = _readme_snippets()[1]
    proc = _run(env_dir, [py, "-c", physics], tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    proc = _run(env_dir, [str(env_dir / "bin" / "rover-soil"), "evaluate"], tmp_path, timeout=60)
    assert proc.returncode != 0
    assert 'pip install "rover-soil-env[rl]"' in proc.stderr and "Traceback" not in proc.stderr


def test_rl_extra_alone_evaluates_and_trains(tmp_path):
    env_dir = _venv(tmp_path, "rl")
    cli = str(env_dir / "bin" / "rover-soil")
    proc = _run(env_dir, [cli, "evaluate", "--scenarios", "20", "--out", "ev", "--no-progress"], tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (tmp_path / "ev" / "results.md").is_file() and "sac (shipped)" in proc.stdout
    cmd = [cli, "train", "--algo", "ppo", "--config", "ppo", "--timesteps", "512", "--n-envs", "2", "--out", "run"]
    proc = _run(env_dir, cmd + ["--eval-freq", "256", "--eval-episodes", "2", "--no-progress"], tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (tmp_path / "run" / "model.zip").is_file()


def test_zoo_extra_alone_walks_the_readme(tmp_path):
    env_dir = _venv(tmp_path, "zoo")
    py = str(env_dir / "bin" / "python")
    for k, code in enumerate(_readme_snippets()):
        proc = _run(env_dir, [py, "-c", code], tmp_path)
        assert proc.returncode == 0, f"README snippet {k}:\n{code}\n{proc.stderr[-2000:]}"
    assert list((tmp_path / "videos").glob("*.mp4")), "RecordVideo wrote no video"
    zoo = _run(env_dir, [py, "-c", "import agents.paths as p; print(p.POLICIES / 'zoo')"], tmp_path).stdout.strip()
    enjoy = [
        py,
        "-m",
        "rl_zoo3.enjoy",
        "--algo",
        "ppo",
        "--env",
        "RoverSoilDrop-v0",
        "--gym-packages",
        "rover_soil_env",
    ]
    proc = _run(env_dir, enjoy + ["-f", zoo, "-n", "100", "--no-render", "--deterministic"], tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    video = [py, "-m", "rover_soil_env.zoo", "record_video", "--algo", "sac", "--env", "RoverSoilDrop-v0"]
    proc = _run(env_dir, video + ["-f", zoo, "-n", "50", "-o", "zoo-video"], tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert list((tmp_path / "zoo-video").glob("*.mp4"))
