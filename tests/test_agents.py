"""Agents: config loading, controllers, training runs, resume, evaluation, zoo compatibility."""

import csv
import json
import subprocess
import sys
from unittest import mock

import numpy as np
import pytest
import yaml

import rover_soil_env  # noqa: F401
from agents.control.controllers import CLASSICAL, Controller
from agents.control.scenarios import scenario_set
from agents.evaluation.evaluate import evaluate
from agents.training.config import load_train_config
from agents.training.policies import POLICY_DIR, make_controller
from agents.training.project import load_project_config
from agents.training.schema import ConfigError

pytest.importorskip("stable_baselines3")


def _write(tmp_path, text, name="cfg.yml"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(("name", "algo"), [("ppo", "ppo"), ("sac", "sac"), ("ppo_fast", "ppo"), ("sac_fast", "sac")])
def test_shipped_configs_load(root, name, algo):
    cfg = load_train_config(root / "configs" / f"{name}.yml", algo)
    assert cfg.n_timesteps > 0 and cfg.policy == "MlpPolicy"  # independent: a valid config
    assert not {"seed", "device", "verbose"} & set(cfg.raw)
    text = (root / "configs" / f"{name}.yml").read_text()
    assert "!!float" in text and "RoverSoilDrop-v0:" in text


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("foo: [1, 2", "not valid YAML"),
        ("CartPole-v1:\n  n_timesteps: 10\n  policy: MlpPolicy\n", "top-level key 'RoverSoilDrop-v0'"),
        ("RoverSoilDrop-v0:\n  n_timesteps: 10\n  policy: MlpPolicy\n  seed: 3\n", "key 'seed'"),
        ("RoverSoilDrop-v0:\n  n_timesteps: 10\n  policy: MlpPolicy\n  warp: 9\n", "key 'warp'"),
        ("RoverSoilDrop-v0:\n  policy: MlpPolicy\n", "missing required key 'n_timesteps'"),
        ("RoverSoilDrop-v0:\n  n_timesteps: -5\n  policy: MlpPolicy\n", "key 'n_timesteps'"),
        (
            "RoverSoilDrop-v0:\n  n_timesteps: 10\n  policy: MlpPolicy\n  policy_kwargs: 'dict(net_arch=os.system(1))'\n",
            "policy_kwargs",
        ),
        ("RoverSoilDrop-v0:\n  n_timesteps: 10\n  policy: MlpPolicy\n  learning_rate: fast\n", "learning_rate"),
        ("RoverSoilDrop-v0:\n  n_timesteps: 10\n  policy: CnnPolicy\n", "key 'policy'"),
    ],
)
def test_malformed_train_config_names_file_and_key(tmp_path, text, match):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError, match=match) as info:
        load_train_config(path, "ppo")
    assert str(path) in str(info.value)


def test_project_config_validation(root, tmp_path):
    assert "evaluation" in load_project_config(root / "configs" / "project.yml")
    with pytest.raises(ConfigError, match="unknown top-level key"):
        load_project_config(_write(tmp_path, "evaluation: {}\nplots: {}\n"))
    with pytest.raises(ConfigError, match="key 'controllers' must hold a mapping"):
        load_project_config(_write(tmp_path, "controllers: [1]\n"))


def test_controller_interface(env):
    for name in CLASSICAL:
        ctl = make_controller(name)
        assert isinstance(ctl, Controller)
        obs, _ = env.reset(seed=0)
        ctl.reset(env.unwrapped.config)
        for _ in range(60):
            a = ctl.act(obs)
            assert a.shape == (1,) and a.dtype == np.float32 and -1 <= a[0] <= 1  # independent: the action space
            obs, _, term, trunc, _ = env.step(a)
            if term or trunc:
                break
    assert make_controller("passive-undamped").env_overrides == {"damping_ratio": 0.0}
    with pytest.raises(ValueError, match="unknown controller"):
        make_controller("pid")
    with pytest.raises(ValueError, match="bad parameters"):
        make_controller("pump", {"pump": {"gain": 3}})
    with pytest.raises(ValueError, match="no trained model"):
        make_controller("ppo:/nonexistent")


def test_pump_beats_passive_on_training_scenarios():
    """The classical controllers do something: more pull-outs than the passive rover.

    Regression value (measured here: pump 80.0 %, passive 23.3 % on 30 training scenarios, seed 1000).
    """
    from agents.training.tune import score

    passive = score("passive", {}, 30, 1000, {})[0]
    pump = score("pump", {"push": 1.0, "pull": 1.0, "margin": 0.01}, 30, 1000, {})[0]
    assert pump > passive + 0.3


def test_scenario_set_fixed_and_distinct_from_training(env):
    a = scenario_set(5, 2024)
    b = scenario_set(5, 2024)
    c = scenario_set(5, 2025)
    assert all(np.array_equal(x, y) for x, y in zip(a, b)) and not any(np.array_equal(x, y) for x, y in zip(a, c))
    _, info = env.reset(seed=2024)
    assert info["soil_k2"] != a.k2[0]


def _small_config(tiny_config, algo):
    if algo == "ppo":
        return tiny_config(
            "ppo.yml",
            n_steps=64,
            batch_size=64,
            learning_rate="lin_3e-4",
            clip_range=0.2,
            policy_kwargs="dict(net_arch=[16, 16], activation_fn=nn.Tanh)",
        )
    return tiny_config(
        "sac.yml",
        n_envs=1,
        n_timesteps=300,
        normalize="{'norm_obs': True, 'norm_reward': False}",
        n_steps=None,
        n_epochs=None,
        learning_starts=100,
        batch_size=32,
        train_freq=8,
        gradient_steps=2,
        policy_kwargs="dict(net_arch=[16, 16])",
    )


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_train_writes_every_artefact(tmp_path, tiny_config, env, algo):
    from agents.training.train import train

    run = train(
        algo,
        _small_config(tiny_config, algo),
        seed=1,
        out=tmp_path / "run",
        eval_freq=128,
        eval_episodes=2,
        checkpoint_freq=128,
        progress_bar=False,
    )
    for name in ("model.zip", "vecnormalize.npz", "config.yml", "evaluations.npz", "training_curves.png"):
        assert (run / name).is_file(), name
    assert not list(run.rglob("*.pkl"))  # nothing a loader would have to unpickle
    assert json.loads((run / "status.json").read_text())["state"] == "completed"
    assert set(json.loads((run / "checksums.json").read_text())) == {"model.zip", "vecnormalize.npz", "config.yml"}
    assert any((run / "checkpoints").iterdir()) and any((run / "tb").iterdir()) and (run / "best").is_dir()
    resolved = yaml.safe_load((run / "config.yml").read_text())
    # independent: the requested n_timesteps
    assert resolved["algo"] == algo and resolved["seed"] == 1 and resolved["total_timesteps"] >= 256
    ctl = make_controller(f"{algo}:{run}")
    obs, _ = env.reset(seed=0)
    ctl.reset(env.unwrapped.config)
    assert ctl.act(obs).shape == (1,)


@pytest.mark.slow
def test_resume_continues_the_run(tmp_path, tiny_config):
    from agents.training.train import train

    cfg = _small_config(tiny_config, "ppo")
    run = train("ppo", cfg, timesteps=128, out=tmp_path / "run", eval_freq=10_000, progress_bar=False)
    first = yaml.safe_load((run / "config.yml").read_text())["total_timesteps"]
    train("ppo", None, timesteps=first + 128, resume=run, eval_freq=10_000, progress_bar=False)  # the new total
    resolved = yaml.safe_load((run / "config.yml").read_text())
    assert resolved["total_timesteps"] >= first + 128  # independent: the requested total
    assert [h["resumed"] for h in resolved["history"]] == [False, True]


@pytest.mark.parametrize("kind", ["native", "dummy", pytest.param("subproc", marks=pytest.mark.slow)])
def test_train_vec_env_choices(tmp_path, tiny_config, kind):
    """``--vec-env`` builds the chosen VecEnv kind, wrapped by VecNormalize as the config says."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    from agents.training.train import main
    from agents.training.vec_envs import make_envs
    from rover_soil_env.sb3 import RoverSoilVecEnv

    venv = make_envs(2, 0, {}, vec_env=kind)
    inner = venv.venv if isinstance(venv, VecMonitor) else venv
    assert isinstance(inner, {"native": RoverSoilVecEnv, "dummy": DummyVecEnv, "subproc": SubprocVecEnv}[kind])
    assert venv.reset().shape == (2, 7)
    venv.close()
    cfg = tiny_config(n_timesteps=32)
    args = ["--algo", "ppo", "--config", str(cfg), "--out", str(tmp_path / "run"), "--vec-env", kind]
    assert main([*args, "--eval-freq", "32", "--eval-episodes", "2", "--checkpoint-freq", "1000", "--no-progress"]) == 0
    assert (tmp_path / "run" / "model.zip").is_file() and (tmp_path / "run" / "vecnormalize.npz").is_file()
    with pytest.raises(ConfigError, match="vec-env"):
        make_envs(2, 0, {}, vec_env="ray")


def test_train_cli_reports_config_errors(root, tmp_path):
    bad = _write(tmp_path, "RoverSoilDrop-v0:\n  n_timesteps: 10\n  policy: MlpPolicy\n  verbose: 1\n")
    proc = subprocess.run(
        [sys.executable, "-m", "agents.training.train", "--algo", "ppo", "--config", str(bad), "--no-progress"],
        capture_output=True,
        text=True,
        cwd=root,
    )
    assert proc.returncode != 0 and "key 'verbose'" in proc.stderr and str(bad) in proc.stderr


def test_evaluation_is_deterministic_and_writes_outputs(tmp_path):
    names = ["passive-undamped", "passive", "pump", "capacity-pump", "sac"]
    a = evaluate(names, scenarios=5, seed=7, out=tmp_path / "a", progress=False, figure_workers=2)
    # b: all in this process (the default); a: the policy evaluated, the scores computed and the
    # figures drawn by two worker processes
    with mock.patch(
        "agents.evaluation.workers.figure_pool", side_effect=AssertionError("no pool with one figure worker")
    ):
        evaluate(names, scenarios=5, seed=7, out=tmp_path / "b", progress=False)
    for table in ("results.csv", "results.md", "per_scenario.csv"):  # a: scored in a worker, b: here
        assert (tmp_path / "a" / table).read_text() == (tmp_path / "b" / table).read_text(), table
    for png in sorted((tmp_path / "a").glob("*.png")):  # the same matplotlib on the same machine: the same bytes
        assert png.read_bytes() == (tmp_path / "b" / png.name).read_bytes(), png.name
    assert list(a) == ["damped", "undamped"]  # both suspension settings by default
    for f in ("results.md", "results.csv", "per_scenario.csv"):
        assert (tmp_path / "a" / f).is_file()
    for setting in ("damped", "undamped"):
        for f in ("success_vs_soil", "timeseries"):
            assert (tmp_path / "a" / f"{f}_{setting}.png").is_file()
    rows = list(csv.DictReader((tmp_path / "a" / "results.csv").open()))
    assert [(r["suspension"], r["controller"]) for r in rows][:2] == [
        ("damped", "passive-undamped"),
        ("damped", "passive"),
    ]
    # independent: passive-undamped is the same rover and controller in both settings
    ref = [r for r in rows if r["controller"] == "passive-undamped"]
    assert ref[0]["success_rate"] == ref[1]["success_rate"] and ref[0]["return_mean"] == ref[1]["return_mean"]


def test_evaluation_finishes_in_process_when_the_figure_workers_die(tmp_path):
    """A worker killed (say by the out-of-memory killer): a warning, then the same files."""
    import os
    import types

    from agents.evaluation import workers as ev

    real_pool = ev.figure_pool

    def dying_pool():
        pool = real_pool()
        pool.submit(os.getpid).result()
        for proc in list(pool._processes.values()):
            proc.kill()
        return pool

    names = ["passive", "pump"]
    with mock.patch.object(ev, "figure_pool", dying_pool), pytest.warns(UserWarning, match="figure workers stopped"):
        evaluate(names, scenarios=3, seed=7, out=tmp_path / "a", progress=False, figure_workers=2)
    evaluate(names, scenarios=3, seed=7, out=tmp_path / "b", progress=False)
    for f in sorted(p.name for p in (tmp_path / "b").iterdir()):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f
    # a script read from standard input cannot be imported by a worker: no pool is started then
    with mock.patch.dict("sys.modules", {"__main__": types.SimpleNamespace(__spec__=None, __file__="<stdin>")}):
        assert not ev.main_reimportable()
    with mock.patch.dict("sys.modules", {"__main__": types.SimpleNamespace(__spec__=None)}):  # -c, a notebook
        assert ev.main_reimportable()


def test_shipped_policies_beat_passive_on_held_out_scenarios(tmp_path):
    """The README's headline: the shipped policies succeed where the damped passive rover fails.

    Bounds: at least 85 % for each policy and at most 40 % for passive on the first 40 held-out
    scenarios (seed 2024); regression values (measured here: PPO 95.0 %, SAC 92.5 %,
    passive 32.5 %).
    """
    for algo in ("ppo", "sac"):
        assert (POLICY_DIR / algo / "model.zip").is_file(), f"the package must ship a trained {algo.upper()} policy"
    summary = evaluate(["passive", "ppo", "sac"], scenarios=40, seed=2024, out=tmp_path, progress=False)["damped"]
    rates = {name: s["success_rate"] for name, s in summary.items()}
    # regression values (the docstring above gives the measured rates)
    assert rates["passive"] <= 0.40
    assert rates["ppo (shipped)"] >= 0.85
    assert rates["sac (shipped)"] >= 0.85


def test_policy_trained_for_another_observation_spec_is_refused(tmp_path):
    import shutil

    from agents.training.policies import PolicyController
    from rover_soil_env.envs import EnvConfig

    run = tmp_path / "run"
    shutil.copytree(POLICY_DIR / "ppo", run)
    (run / "checksums.json").unlink()  # an edited copy is a user's run, not the shipped policy
    cfg = yaml.safe_load((run / "config.yml").read_text())
    ctl = PolicyController(algo="ppo", run_dir=run)
    ctl.reset(EnvConfig())  # the shipped spec matches
    with pytest.raises(ValueError, match="observation spec differs.*also observes \\['soil_n'"):
        ctl.reset(EnvConfig(observation_mode="privileged"))
    cfg["observation_spec"]["names"][0] = "stroke_mm"
    (run / "config.yml").write_text(yaml.safe_dump(cfg))
    with pytest.raises(ValueError, match="also observes \\['stroke'\\].*policy expects \\['stroke_mm'\\]"):
        PolicyController(algo="ppo", run_dir=run).reset(EnvConfig())
    cfg["observation_spec"]["names"][0] = "stroke"
    cfg["observation_spec"]["version"] = 0
    (run / "config.yml").write_text(yaml.safe_dump(cfg))
    with pytest.raises(ValueError, match="spec version 0"):
        PolicyController(algo="ppo", run_dir=run).reset(EnvConfig())
    del cfg["observation_spec"]
    (run / "config.yml").write_text(yaml.safe_dump(cfg))
    with pytest.raises(ValueError, match="no observation spec stored"):
        PolicyController(algo="ppo", run_dir=run).reset(EnvConfig())


def test_rover_soil_cli_help(root):
    proc = subprocess.run([sys.executable, "-m", "agents.cli", "--help"], capture_output=True, text=True, cwd=root)
    assert proc.returncode == 0 and "evaluate" in proc.stdout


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


def test_evaluation_on_one_soil_and_the_ood_table():
    from agents.evaluation.evaluate import run_evaluation
    from agents.evaluation.ood import CASES, ood_table

    result = run_evaluation(["passive"], scenarios=3, seed=1, progress=False, soil="cmu_sandbox_sand")
    assert set(result.scenarios.n) == {1.371} and len(set(result.scenarios.drop_height)) == 3
    table = ood_table(scenarios=2, controllers=["passive"])
    assert len(table.splitlines()) == 2 + len(CASES) and "preset cmu_sandbox_sand" in table
