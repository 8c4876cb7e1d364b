"""Hostile files, bad input, hangs and interruptions: each finding of the hardening review has a test."""

from __future__ import annotations

import base64
import json
import math
import os
import pickle
import shutil
import signal
import subprocess
import sys
import time
import warnings
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from conftest import ROOT

import rover_soil_env  # noqa: F401
from rover_soil_env import RoverParameters, SimulationError, simulate, soil_preset
from rover_soil_env.envs import RoverSoilDropVectorEnv

pytest.importorskip("stable_baselines3")

from agents.files import UnsafeFileError  # noqa: E402
from agents.training.policies import (
    POLICY_DIR,
    load_policy,
    make_controller,  # noqa: E402
)

ENV_ID = rover_soil_env.ENV_ID


class _Payload:
    """Unpickling this creates a marker file: the proof that code from a file ran."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (Path.touch, (Path(self.marker),))


def _user_copy(tmp_path: Path, algo: str = "ppo") -> Path:
    """A copy of a shipped policy as a user's run folder (no checksums)."""
    run = tmp_path / algo
    shutil.copytree(POLICY_DIR / algo, run)
    (run / "checksums.json").unlink()
    return run


def _cli(*args: str, cwd: Path = ROOT, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "agents.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=timeout
    )


# --------------------------------------------------------------------------------------
# 1. code runs on load
# --------------------------------------------------------------------------------------


def test_pickle_payload_in_vecnormalize_does_not_run(tmp_path):
    run = _user_copy(tmp_path)
    (run / "vecnormalize.npz").unlink()
    marker = tmp_path / "pwned_pkl"
    (run / "vecnormalize.pkl").write_bytes(pickle.dumps(_Payload(marker)))
    proc = _cli(
        "evaluate", "--controllers", f"ppo:{run}", "--scenarios", "1", "--out", str(tmp_path / "ev"), "--no-progress"
    )
    assert proc.returncode != 0 and not marker.exists()
    assert "pickle" in proc.stderr and "--trust-pickle" in proc.stderr
    with pytest.raises(UnsafeFileError, match="unpickling runs code"):
        load_policy(run)
    assert not marker.exists()


def _rewrite_data(run: Path, change) -> None:
    src = run / "model.zip"
    with zipfile.ZipFile(src) as zin:
        items = {name: zin.read(name) for name in zin.namelist()}
    data = json.loads(items["data"])
    change(data)
    items["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(src, "w") as zout:
        for name, blob in items.items():
            zout.writestr(name, blob)


def test_cloudpickle_payload_in_model_zip_does_not_run(tmp_path):
    import cloudpickle

    run = _user_copy(tmp_path)
    marker = tmp_path / "pwned_zip"
    blob = base64.b64encode(cloudpickle.dumps(_Payload(marker))).decode()

    def poison(data):
        for key in ("policy_class", "observation_space", "lr_schedule", "clip_range"):
            data[key][":serialized:"] = blob  # entries the loader rebuilds: never unpickled

    _rewrite_data(run, poison)
    policy = load_policy(run)
    assert not marker.exists()
    assert policy.predict(np.zeros(7)).shape == (1,)

    def extra(data):
        data["evil"] = {":type:": "<class 'object'>", ":serialized:": blob}

    _rewrite_data(run, extra)
    with pytest.raises(UnsafeFileError, match="pickled entries \\['evil'\\]"):
        load_policy(run)
    proc = _cli(
        "evaluate", "--controllers", f"ppo:{run}", "--scenarios", "1", "--out", str(tmp_path / "ev"), "--no-progress"
    )
    assert proc.returncode != 0 and "evil" in proc.stderr
    assert not marker.exists()


def test_shipped_policies_verify_their_checksums(tmp_path):
    for algo in ("ppo", "sac"):
        assert json.loads((POLICY_DIR / algo / "checksums.json").read_text()).keys() == {
            "model.zip",
            "vecnormalize.npz",
            "config.yml",
        }
        load_policy(algo)
    run = tmp_path / "ppo"
    shutil.copytree(POLICY_DIR / "ppo", run)
    with (run / "model.zip").open("ab") as fh:
        fh.write(b"tampered")
    with pytest.raises(UnsafeFileError, match="SHA-256 .* differs"):
        load_policy(run)


# --------------------------------------------------------------------------------------
# 2-3. hangs and silent non-finite values: refused up front, within a second
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"rover": {"m_us": 1e-9}}, "m_us must be in"),  # below the mass range (issue 20)
        ({"rover": {"k_s": 1e20}}, "fastest rate"),
        ({"damping_ratio": 1e7}, "damping_ratio"),
        ({"damping_ratio": 1e152}, "damping_ratio"),
        ({"rover": {"c_s": 1e300}}, "fastest rate"),
        ({"gravity": 1e-300}, "gravity"),
        ({"progress_scale": 5e-324}, "progress_scale"),
        ({"control_period": 1e-9}, "control_period"),
        ({"reward_success": 1e300}, "reward_success"),
    ],
)
def test_parameters_that_hung_or_went_non_finite_are_refused(kwargs, name):
    start = time.perf_counter()
    with pytest.raises(ValueError, match=name):
        gym.make(ENV_ID, **kwargs)
    # independent: the hardening review's requirement, refused within a second (measured here: <= 0.2 ms)
    assert time.perf_counter() - start < 1.0


def test_simulate_bounds_its_output_and_control_samples():
    r = RoverParameters()
    soil = soil_preset("dry_sand", r.width)
    with pytest.raises(ValueError, match="output_dt .* exceeds 1,000,000"):
        simulate(r, soil, drop_height=0.3, duration=2.0, output_dt=1e-8)
    with pytest.raises(ValueError, match="control_period .* exceeds 1,000,000"):
        simulate(r, soil, drop_height=0.3, duration=2.0, force=lambda t, y: 0.0, control_period=1e-9)


def test_kernel_work_budget_raises_simulation_error_naming_stage_and_cause():
    """With the budget lowered to 3 steps (pure-Python kernel), a sinkage stage exhausts it."""
    code = (
        "import rover_soil_env.kernel.stages as st\n"
        "st.MAX_RK_STEPS_PER_CALL = 3\n"
        "from rover_soil_env import RoverParameters, SimulationError, simulate, soil_preset\n"
        "r = RoverParameters()\n"
        "try:\n"
        "    simulate(r, soil_preset('dry_sand', r.width), drop_height=0.0, duration=0.5)\n"
        "except SimulationError as exc:\n"
        "    print(exc)\n"
    )
    env = dict(os.environ, ROVER_SOIL_ENV_JIT="0")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, env=env, timeout=120)
    assert "work budget exceeded" in proc.stdout and "'sinkage'" in proc.stdout and "likely cause" in proc.stdout


def test_terramechanics_refuses_nan_and_out_of_range():
    from rover_soil_env import terramechanics as tm

    soil = soil_preset("dry_sand", 0.16)
    for call, name in (
        (lambda: tm.pressure_sinkage(math.nan, soil, 0.16), "sinkage"),
        (lambda: tm.janosi_shear(math.nan, 0.01, soil), "normal_stress"),
        (lambda: tm.slip_ratio(math.nan, 1.0), "travel_speed"),
        (lambda: tm.normal_stress(math.nan, 0.3, 0.1, soil, 0.13, 0.16), "theta"),
        (lambda: tm.series_coefficients(-1.0, 1e5, 0.13, 0.16), "n must be in"),
        (lambda: tm.driven_wheel_forces(0.02, 0.1, soil, 0.13, 0.16, n_nodes=0), "n_nodes"),
    ):
        with pytest.raises(ValueError, match=name):
            call()
    with pytest.raises(ValueError, match="k2 must be in"):
        soil.with_(k2=1e308)


# --------------------------------------------------------------------------------------
# 4. interruption-safe training
# --------------------------------------------------------------------------------------


def _small_ppo(tiny_config) -> Path:
    """PPO on 2 envs with rollouts of 2 x 64 steps, a budget of 100,000 (cut short by each test)."""
    return tiny_config(n_timesteps=100_000, n_steps=64, batch_size=64, policy_kwargs=None)


@pytest.mark.slow
def test_sigint_saves_a_resumable_state_and_resume_appends_history(tmp_path, tiny_config):
    cfg, run = _small_ppo(tiny_config), tmp_path / "run"
    cmd = [sys.executable, "-m", "agents.training.train", "--algo", "ppo", "--config", str(cfg), "--out", str(run)]
    cmd += ["--eval-freq", "256", "--eval-episodes", "2", "--checkpoint-freq", "512", "--no-progress"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while time.time() < deadline and not (run / "checkpoints").is_dir():
        time.sleep(0.5)
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=240)
    assert proc.returncode == 0, err[-2000:]
    assert json.loads((run / "status.json").read_text())["state"] == "interrupted"
    for name in ("model.zip", "config.yml", "vecnormalize.npz", "evaluations.npz", "checksums.json"):
        assert (run / name).is_file(), name
    before = np.load(run / "evaluations.npz")["timesteps"].tolist()
    steps = yaml.safe_load((run / "config.yml").read_text())["total_timesteps"]
    assert before and steps > 0  # independent: interrupted after the first checkpoint (the loop above waits for it)
    cmd = [
        sys.executable,
        "-m",
        "agents.training.train",
        "--algo",
        "ppo",
        "--resume",
        str(run),
        "--timesteps",
        str(steps + 512),
    ]
    cmd += ["--eval-freq", "256", "--eval-episodes", "2", "--no-progress"]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    after = np.load(run / "evaluations.npz")["timesteps"].tolist()
    # independent: the resume trains 512 steps more with an evaluation every 256: appended, not overwritten
    assert after[: len(before)] == before and len(after) > len(before)
    assert json.loads((run / "status.json").read_text())["state"] == "completed"
    history = yaml.safe_load((run / "config.yml").read_text())["history"]
    assert [h["state"] for h in history] == ["interrupted", "completed"]


@pytest.mark.slow
def test_resume_from_the_latest_checkpoint_and_failed_runs_marked(tmp_path, tiny_config, monkeypatch):
    from agents.training import runs
    from agents.training.schema import ConfigError
    from agents.training.train import train

    cfg, run = _small_ppo(tiny_config), tmp_path / "run"
    original = runs.RunCheckpoint._on_step
    calls = {"n": 0}

    def fail_after_a_checkpoint(self):
        keep = original(self)
        if runs.latest_checkpoint(self.run) is not None:
            calls["n"] += 1
            raise RuntimeError("simulated crash")
        return keep

    monkeypatch.setattr(runs.RunCheckpoint, "_on_step", fail_after_a_checkpoint)
    with pytest.raises(RuntimeError, match="simulated crash"):
        train(
            "ppo", cfg, timesteps=4096, out=run, eval_freq=256, eval_episodes=2, checkpoint_freq=256, progress_bar=False
        )
    status = json.loads((run / "status.json").read_text())
    assert status["state"] == "failed" and "simulated crash" in status["error"]
    assert not (run / "model.zip").exists()
    with pytest.raises(ValueError, match="failed"):
        load_policy(run)
    monkeypatch.setattr(runs.RunCheckpoint, "_on_step", original)
    with pytest.raises(ConfigError, match="already holds a run"):
        train("ppo", cfg, timesteps=256, out=run, progress_bar=False)
    train("ppo", None, timesteps=512, resume=run, eval_freq=256, eval_episodes=2, progress_bar=False)  # new total
    assert json.loads((run / "status.json").read_text())["state"] == "completed"
    assert (run / "model.zip").is_file()
    train("ppo", cfg, timesteps=128, out=run, eval_freq=10_000, progress_bar=False, force=True)
    assert not (run / "checkpoints").exists() or not list((run / "checkpoints").iterdir())


def test_evaluate_refuses_an_existing_results_folder(tmp_path):
    from agents.evaluation.evaluate import evaluate

    out = tmp_path / "ev"
    evaluate(["passive"], scenarios=1, out=out, progress=False)
    with pytest.raises(ValueError, match="already holds results"):
        evaluate(["passive"], scenarios=1, out=out, progress=False)
    evaluate(["passive"], scenarios=1, out=out, progress=False, force=True)
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="not a folder"):
        evaluate(["passive"], scenarios=1, out=tmp_path / "file", progress=False)


# --------------------------------------------------------------------------------------
# 5. wrong models and broken folders
# --------------------------------------------------------------------------------------


def test_wrong_models_and_broken_run_folders_give_clear_errors(tmp_path):
    run = _user_copy(tmp_path)

    def other_box(data):
        data["observation_space"]["low"] = "[-1. -1. -1. -1. -1. -1. -1.]"

    _rewrite_data(run, other_box)
    with pytest.raises(ValueError, match="observation space low"):
        load_policy(run)
    ppo = _user_copy(tmp_path / "b")
    with pytest.raises(ValueError, match="not a SAC policy|trained with 'ppo'"):
        make_controller(f"sac:{ppo}")
    (ppo / "config.yml").write_text("")
    with pytest.raises(ValueError, match="config.yml: empty"):
        load_policy(ppo)
    half = _user_copy(tmp_path / "c")
    blob = (half / "model.zip").read_bytes()
    (half / "model.zip").write_bytes(blob[: len(blob) // 2])
    with pytest.raises(ValueError, match="not a Stable-Baselines3 model archive"):
        load_policy(half)
    bad_norm = _user_copy(tmp_path / "d")
    (bad_norm / "vecnormalize.npz").write_bytes(b"not an npz")
    with pytest.raises(ValueError, match="vecnormalize.npz: not a readable statistics file"):
        load_policy(bad_norm)


# --------------------------------------------------------------------------------------
# 6. stepping after termination; 9. SameStep masks
# --------------------------------------------------------------------------------------


def _terminated_env():
    env = gym.make(ENV_ID, damping_ratio=0.0)
    env.reset(seed=0, options={"soil": "dry_sand", "drop_height": 0.45})
    for _ in range(250):  # independent: the episode's 250-step time limit (README)
        obs, reward, term, trunc, info = env.step(np.zeros(1, dtype=np.float32))
        if term:
            return env, obs, reward, info
    # regression value (measured here: pulled out at step 37, t = 0.74 s)
    raise AssertionError("the undamped passive rover should pull out from 0.45 m on dry sand")


def test_step_after_termination_pays_nothing_and_freezes():
    env, obs, reward, info = _terminated_env()
    assert info["pulled_out"] and info["reward_success"] == 10.0  # independent: the default reward_success (EnvConfig)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        results = [env.step(np.array([1.0], dtype=np.float32)) for _ in range(20)]  # within the TimeLimit
    ours = [w for w in caught if "after the episode terminated" in str(w.message)]
    assert len(ours) == 1  # independent: RoverSoilDropEnv.step warns once (its _warned_after_end flag)
    for obs2, reward2, term2, trunc2, info2 in results:
        assert reward2 == 0.0 and term2 and not trunc2  # independent: a terminated episode pays nothing more
        np.testing.assert_array_equal(obs2, obs)
        assert info2["t"] == info["t"] and info2["reward_success"] == 0.0


def test_same_step_final_info_masks_mark_only_the_ended_envs():
    venv = RoverSoilDropVectorEnv(num_envs=8, autoreset_mode="SameStep", damping_ratio=0.0)
    venv.reset(seed=3)
    rng = np.random.default_rng(0)
    seen = 0
    for _ in range(300):
        _, _, term, trunc, info = venv.step(rng.uniform(-1, 1, size=(8, 1)))
        done = term | trunc
        if done.any():
            seen += 1
            final = info["final_info"]
            np.testing.assert_array_equal(info["_final_info"], done)
            for key in ("t", "pulled_out", "rut_depth"):
                np.testing.assert_array_equal(final[f"_{key}"], done)
    assert seen > 0  # regression value (measured here: 58 of the 300 steps end an episode, 59 ends in all)


# --------------------------------------------------------------------------------------
# 7-8. strict configs, actions and values
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("line", "match"),
    [
        ("n_steps: 'abc'", "key 'n_steps' must be an integer"),
        ("batch_size: 0", "key 'batch_size' must be an integer in \\[1"),
        ("learning_rate: .nan", "key 'learning_rate' must be a number in \\(0, 1\\]"),
        ("gamma: 5.0", "key 'gamma' must be a number in \\(0, 1\\]"),
        ("env_kwargs: {foo: 1}", "key 'env_kwargs': unknown RoverSoilDrop-v0 argument"),
        ("env_kwargs: {damping_ratio: true}", "damping_ratio must be a real number"),
        ("policy_kwargs: 'dict(net_arch=[64, 0])'", "policy_kwargs.net_arch"),
        ("policy_kwargs: 'dict(netarch=[64])'", "policy_kwargs.netarch"),
        ("normalize: \"{'norm_obs': 3}\"", "normalize.norm_obs"),
    ],
)
def test_train_config_values_checked_with_file_and_key(tmp_path, line, match):
    from agents.training.config import load_train_config
    from agents.training.schema import ConfigError

    path = tmp_path / "cfg.yml"
    path.write_text(f"RoverSoilDrop-v0:\n  n_timesteps: 1000\n  policy: MlpPolicy\n  {line}\n")
    with pytest.raises(ConfigError, match=match) as info:
        load_train_config(path, "ppo")
    assert str(path) in str(info.value)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("controllers: {pump: {push: abc}}", "controllers.pump.*push must be a real number"),
        ("evaluation: {scenarioz: 5}", "evaluation.scenarioz"),
        ("evaluation: {scenarios: 0}", "evaluation.scenarios"),
        ("tuning: {grid: {pump: {push: [2.0]}}}", "tuning.grid.pump.push"),
    ],
)
def test_project_config_nested_keys_and_values(tmp_path, text, match):
    from agents.training.project import load_project_config
    from agents.training.schema import ConfigError

    path = tmp_path / "project.yml"
    path.write_text(text + "\n")
    with pytest.raises(ConfigError, match=match):
        load_project_config(path)


@pytest.mark.parametrize("action", [True, np.array([True]), "0.5", np.array(["0.5"]), 0.5 + 0.1j, np.zeros((1, 1))])
def test_actions_must_be_real_numbers_of_shape_1(env, action):
    env.reset(seed=0)
    with pytest.raises((TypeError, ValueError), match="action"):
        env.step(action)
    env.step(0.5)  # a plain scalar is fine
    env.step(np.array([0.5], dtype=np.float32))
    venv = gym.make_vec(ENV_ID, num_envs=2)
    venv.reset(seed=0)
    with pytest.raises((TypeError, ValueError), match="actions"):
        venv.step(np.array([[True], [False]]))


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: gym.make(ENV_ID, damping_ratio=True), "damping_ratio must be a real number"),
        (lambda: gym.make(ENV_ID).reset(options={"drop_height": "0.3"}), "drop_height"),
        (lambda: gym.make(ENV_ID).reset(options={"soil": {"n": 1, "k1": "1e3", "k2": 1e5}}), "k1 must be a real"),
        (lambda: RoverParameters(stroke_min="abc"), "stroke_min must be a real number"),
        (lambda: gym.make(ENV_ID, rover={"m_s": "42"}), "m_s must be a real number"),
    ],
)
def test_lenient_values_are_refused(make, name):
    with pytest.raises((TypeError, ValueError), match=name):
        make()


def test_impact_velocity_and_start_together_is_an_error():
    from rover_soil_env.dynamics import RoverSimulator

    r = RoverParameters()
    sim = RoverSimulator(r, soil_preset("dry_sand", r.width))
    with pytest.raises(ValueError, match="start"):
        sim.initial_state(impact_velocity=1.0, start="rest")


def test_simulation_error_is_not_hidden():
    assert issubclass(SimulationError, RuntimeError)


def test_load_policy_applies_its_normalisation_as_the_evaluator_does(env):
    from agents.training.policies import PolicyController, load_policy

    obs, _ = env.reset(seed=4)
    ctl = PolicyController(algo="sac", run_dir=POLICY_DIR / "sac")
    ctl.reset(env.unwrapped.config)
    policy = load_policy("sac")
    for _ in range(50):
        action = policy.predict(obs)
        np.testing.assert_array_equal(action, ctl.act(obs))
        obs, _, term, trunc, _ = env.step(action)
        if term or trunc:
            break
    batch = np.stack([obs, obs])
    assert policy.predict(batch).shape == (2, 1)  # independent: a batch of 2 observations, 1 action each
