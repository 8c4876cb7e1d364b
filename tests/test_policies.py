"""Loading policies (agents.training.policies, loading): nothing pickled runs, checksums, wrong models and broken
folders, the normalisation, the observation spec, zoo folders and every shipped policy by name."""

from __future__ import annotations

import base64
import json
import pickle
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from conftest import ROOT

import rover_soil_env

pytest.importorskip("stable_baselines3")


from agents.files import UnsafeFileError
from agents.training.loading import model_path
from agents.training.policies import POLICY_DIR, load_policy, make_controller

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


def test_zoo_run_folder_with_a_best_model_loads_the_final_model(tmp_path, env):
    run = tmp_path / "logs" / "ppo" / f"{ENV_ID}_1"
    shutil.copytree(POLICY_DIR / "zoo" / "ppo" / f"{ENV_ID}_1", run)
    shutil.copy2(run / f"{ENV_ID}.zip", run / "best_model.zip")  # as rl_zoo3.train leaves it with evaluations on
    assert model_path(run) == run / f"{ENV_ID}.zip"
    with pytest.warns(UserWarning, match="trust_pickle"):
        ctl = make_controller(f"ppo:{run}", trust_pickle=True)
    obs, _ = env.reset(seed=0)
    ctl.reset(env.unwrapped.config)
    assert ctl.act(obs).shape == (1,)
    other = tmp_path / "two"
    other.mkdir()
    for name in ("a.zip", "b.zip"):
        shutil.copy2(run / f"{ENV_ID}.zip", other / name)
    with pytest.raises(ValueError, match=rf"model.zip.*{ENV_ID}.zip.*a.zip.*b.zip"):
        model_path(other)


SHIPPED = sorted(p.name for p in POLICY_DIR.iterdir() if (p / "model.zip").is_file())


def test_the_readmes_shipped_policies_are_all_in_the_package():
    assert {"ppo", "sac", "ppo-undamped", "sac-undamped"} <= set(SHIPPED)  # independent: docs/training.md


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_policy_loads_by_name(name):
    policy = load_policy(name)
    assert policy.shipped and policy.run_dir == POLICY_DIR / name
    assert policy.algo == yaml.safe_load((POLICY_DIR / name / "config.yml").read_text())["algo"]
    assert policy.normalization is not None  # every shipped config normalises
    if name.endswith("-hard"):  # independent: docs/sweeps.md (the hard-tier study's learners)
        from rover_soil_env.envs.hard import HardRanges

        assert policy.config.k2_range == HardRanges().k2_range
        env = gym.make("RoverSoilDropHard-v0")
    else:
        damping = 0.0 if name.endswith("-undamped") else 0.3  # independent: docs/training.md (damping 0 / 0.3)
        assert policy.config.damping_ratio == damping
        env = gym.make(ENV_ID, damping_ratio=damping)
    obs, _ = env.reset(seed=0)
    policy.reset()
    policy.check_env(env.unwrapped.config)
    assert policy.predict(obs).shape == (1,)
    assert load_policy(POLICY_DIR / name).shipped  # by path too: its checksums are then required


@pytest.mark.parametrize("name", SHIPPED)
def test_the_policy_built_to_act_gives_the_full_models_actions(name):
    """load_policy builds only SB3's policy network (no optimizer); its actions are those of the
    whole algorithm that load_model (training's loader) returns, on normalised observations."""
    from agents.training.loading import load_model

    policy = load_policy(name)
    full = load_model(
        policy.algo, policy.run_dir, policy.config, device="cpu", observation_space=policy.model.observation_space
    )
    assert type(policy.model) is type(full.policy)
    width = full.observation_space.shape[0] // policy.frame_stack
    obs = np.random.default_rng(7).normal(0.0, 2.0, size=(2000, width)).astype(np.float32)
    seen = policy.normalization.normalize_obs(obs)
    if policy.frame_stack > 1:  # the first observation of new episodes: zeros before it, as VecFrameStack
        seen = np.concatenate([np.zeros((2000, width * (policy.frame_stack - 1)), np.float32), seen], axis=1)
    policy.reset()
    starts = np.ones(2000, dtype=bool)  # a recurrent policy: new episodes, a zero LSTM state
    extra = {"episode_start": starts} if policy.recurrent else {}
    expected, _ = full.predict(seen, deterministic=True, **extra)
    # independent: the same network on the same inputs; round-off (measured here: identical, 0.0)
    np.testing.assert_allclose(policy.predict(obs), expected, rtol=0, atol=1e-6)
    optimizer = policy.model.actor.optimizer if policy.algo == "sac" else policy.model.optimizer
    with pytest.raises(RuntimeError, match="cannot train"):
        optimizer.step()


def test_loading_a_policy_to_act_does_not_import_the_compiler():
    """Any torch optimizer imports torch._dynamo (2-4 s here, a fifth of the main job's time)."""
    code = "import sys; from agents import load_policy; load_policy('ppo'); print('torch._dynamo' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "False"


# --- SBX (JAX) actors: actor.npz -------------------------------------------------------------


def _sbx_model(net_arch=(16, 16)):
    sbx = pytest.importorskip("sbx")
    from stable_baselines3.common.env_util import make_vec_env

    return sbx.SAC("MlpPolicy", make_vec_env(ENV_ID, n_envs=1), policy_kwargs={"net_arch": list(net_arch)}, seed=3)


def test_sbx_actor_from_plain_arrays_acts_as_sbx_does(tmp_path):
    """actor.npz, read without pickle, gives SBX's own deterministic actions to float32 rounding."""
    from agents.training.actors import load_actor, save_actor

    model = _sbx_model((16, 8))
    save_actor(tmp_path / "actor.npz", model)
    actor = load_actor(tmp_path / "actor.npz", [16, 8], model.observation_space, model.action_space)
    obs = np.random.default_rng(0).normal(0.0, 2.0, (256, 7)).astype(np.float32)
    want, _ = model.predict(obs, deterministic=True)
    got, _ = actor.predict(obs)
    assert got.shape == want.shape == (256, 1) and got.dtype == np.float32
    assert np.max(np.abs(got - want)) < 1e-5
    assert np.std(want) > 1e-3  # the comparison sees a policy that acts, not a constant
    single, _ = actor.predict(obs[0])
    assert single.shape == (1,) and single[0] == pytest.approx(float(got[0, 0]), abs=1e-6)
    with pytest.raises(ValueError, match="deterministically only"):
        actor.predict(obs, deterministic=False)


def test_sbx_actor_file_is_checked_before_use(tmp_path):
    """Missing, pickled, misshapen or non-finite entries are refused naming the file and the entry."""
    from agents.training.actors import load_actor, save_actor

    model = _sbx_model()
    spaces = (model.observation_space, model.action_space)
    path = tmp_path / "actor.npz"
    with pytest.raises(ValueError, match="missing"):
        load_actor(path, [16, 16], *spaces)
    save_actor(path, model)
    with pytest.raises(ValueError, match="expected"):
        load_actor(path, [16, 32], *spaces)  # another net_arch than the file's
    good = dict(np.load(path))
    for name, bad in (
        ("kernel_1", good["kernel_1"].astype(np.float64)),
        ("bias_0", np.full(16, np.nan, dtype=np.float32)),
        ("kernel_0", np.array([object()], dtype=object)),
    ):
        np.savez(path, **{**good, name: bad})
        with pytest.raises(ValueError, match=f"{path}"):
            load_actor(path, [16, 16], *spaces)
