"""RL Zoo compatibility: rl_zoo3 trains, plays and records the env, and rover_soil_env.zoo's video scripts
write under the current directory, never into the package."""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import rover_soil_env

pytest.importorskip("stable_baselines3")

from agents.evaluation.evaluate import evaluate
from agents.training.policies import POLICY_DIR, make_controller

ENV_ID = rover_soil_env.ENV_ID


@pytest.mark.slow
def test_rl_zoo_smoke(root, tmp_path):
    pytest.importorskip("rl_zoo3")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "rl_zoo3.train",
            "--algo",
            "ppo",
            "--env",
            "RoverSoilDrop-v0",
            "--gym-packages",
            "rover_soil_env",
            "--conf-file",
            str(root / "configs" / "ppo.yml"),
            "-n",
            "2048",
            "--eval-freq",
            "-1",
            "-f",
            str(tmp_path),
            "--seed",
            "0",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert list((tmp_path / "ppo").glob("RoverSoilDrop-v0_*/RoverSoilDrop-v0.zip"))


@pytest.mark.slow
def test_rl_zoo_enjoy_record_video_and_evaluate_on_zoo_folders(tmp_path):
    """The shipped zoo layout plays in rl_zoo3.enjoy; record_video runs through rover_soil_env.zoo."""
    pytest.importorskip("rl_zoo3")
    zoo = POLICY_DIR / "zoo"
    enjoy = [sys.executable, "-m", "rl_zoo3.enjoy", "--algo", "ppo", "--env", "RoverSoilDrop-v0"]
    enjoy += ["--gym-packages", "rover_soil_env", "-f", str(zoo), "-n", "100", "--no-render", "--deterministic"]
    proc = subprocess.run(enjoy, capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    video = [sys.executable, "-m", "rover_soil_env.zoo", "record_video", "--algo", "sac", "--env", "RoverSoilDrop-v0"]
    video += ["-f", str(zoo), "-n", "50", "-o", str(tmp_path / "video")]
    proc = subprocess.run(video, capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert list((tmp_path / "video").glob("*.mp4"))
    run = zoo / "ppo" / "RoverSoilDrop-v0_1"
    with pytest.raises(ValueError, match="--trust-pickle"):
        make_controller(f"ppo:{run}")
    with pytest.warns(UserWarning, match="trust_pickle"):
        summary = evaluate(
            [f"ppo:{run}"],
            scenarios=10,
            seed=2024,
            out=tmp_path / "ev",
            progress=False,
            trust_pickle=True,
            suspensions=["damped"],
        )["damped"]
    shipped = evaluate(["ppo"], scenarios=10, seed=2024, out=tmp_path / "ev2", progress=False, suspensions=["damped"])
    assert list(summary.values())[0]["success_rate"] == shipped["damped"]["ppo (shipped)"]["success_rate"]


def _output_folder(argv: list[str]) -> str | None:
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("-o", "--output-folder")
    return parser.parse_known_args(argv)[0].output_folder


@pytest.mark.parametrize("script", ["record_video", "record_training"])
def test_zoo_video_scripts_write_under_the_current_directory(tmp_path, monkeypatch, script):
    pytest.importorskip("rl_zoo3")
    from rover_soil_env import zoo

    runs: list[list[str]] = []
    monkeypatch.setattr(zoo.runpy, "run_module", lambda name, **kwargs: runs.append(list(sys.argv)))
    monkeypatch.setattr(sys, "argv", list(sys.argv))  # main() sets sys.argv for the zoo script
    monkeypatch.chdir(tmp_path)
    args = [script, "--algo", "sac", "--env", ENV_ID, "-f", str(POLICY_DIR / "zoo"), "-n", "50"]
    assert zoo.main(args) == 0
    out = _output_folder(runs[-1])
    assert out is not None and Path(out).resolve().is_relative_to(tmp_path.resolve())
    assert zoo.main([*args, "-o", str(tmp_path / "mine")]) == 0  # a given folder is kept
    assert _output_folder(runs[-1]) == str(tmp_path / "mine")
    for inside in (POLICY_DIR / "zoo" / "videos", Path(rover_soil_env.__file__).parent / "videos"):
        with pytest.raises(SystemExit, match="inside the installed package"):
            zoo.main([*args, "--output-folder", str(inside)])
    assert len(runs) == 2


@pytest.mark.slow
def test_zoo_record_video_leaves_the_package_untouched(root, tmp_path):
    pytest.importorskip("rl_zoo3")
    zoo = POLICY_DIR / "zoo"
    before = set(zoo.rglob("*"))
    video = [sys.executable, "-m", "rover_soil_env.zoo", "record_video", "--algo", "sac", "--env", ENV_ID]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])}  # this tree
    try:
        proc = subprocess.run(
            [*video, "-f", str(zoo), "-n", "50"], capture_output=True, text=True, cwd=tmp_path, timeout=600, env=env
        )
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert list((tmp_path / "videos").rglob("*.mp4"))
        assert set(zoo.rglob("*")) == before
    finally:  # a failing run must not leave its videos in the package
        for path in sorted(set(zoo.rglob("*")) - before, reverse=True):
            shutil.rmtree(path) if path.is_dir() else path.unlink()


# --------------------------------------------------------------------------------------
# 6. the zoo's output folder is git-ignored
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("path", [f"logs/ppo/{ENV_ID}_1/{ENV_ID}.zip", "runs/ppo-1/model.zip", "videos/a.mp4"])
def test_output_folders_are_git_ignored(root, path):
    git = shutil.which("git")
    if git is None or not (root / ".gitignore").is_file():
        pytest.skip("not a git checkout")
    proc = subprocess.run([git, "check-ignore", "-q", "--no-index", path], cwd=root, capture_output=True, text=True)
    assert proc.returncode == 0, f"{path} is not ignored by .gitignore ({proc.stderr.strip()})"
