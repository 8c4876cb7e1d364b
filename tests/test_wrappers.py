"""Zoo wrapper keys in `rover-soil train`: env_wrapper, vec_env_wrapper and frame_stack (issue 11).

Each training test asserts on the VecEnv the model steps (captured by a callback at the start
of training), not only on the run folder.
"""

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import rover_soil_env  # noqa: F401

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.vec_env import (  # noqa: E402
    DummyVecEnv,
    VecEnvWrapper,
    VecFrameStack,
    VecMonitor,
    VecNormalize,
)

from agents.training.config import load_train_config  # noqa: E402
from agents.training.policies import (
    load_policy,  # noqa: E402
    make_controller,  # noqa: E402
)
from agents.training.schema import ConfigError
from agents.training.train import train  # noqa: E402
from agents.training.vec_envs import build_vec_env
from rover_soil_env.sb3 import RoverSoilVecEnv  # noqa: E402

N_OBS = 7


class ConstantFeature(gym.ObservationWrapper):
    """A project-local test wrapper: appends the constant ``value`` to the observation."""

    def __init__(self, env: gym.Env, value: float = 1.0) -> None:
        super().__init__(env)
        self.value = float(value)
        space = env.observation_space
        self.observation_space = gym.spaces.Box(
            np.append(space.low, -np.inf).astype(np.float32), np.append(space.high, np.inf).astype(np.float32)
        )

    def observation(self, observation):
        return np.append(observation, self.value).astype(np.float32)


def vec_chain(venv) -> list[type]:
    """The VecEnv wrapper classes from the outside in, ending with the base VecEnv's."""
    found = []
    while isinstance(venv, VecEnvWrapper):
        found.append(type(venv))
        venv = venv.venv
    return [*found, type(venv)]


def gym_chain(env) -> list[type]:
    """The gym wrapper classes of one env from the outside in (down to the Monitor)."""
    found = []
    while isinstance(env, gym.Wrapper) and not isinstance(env, Monitor):
        found.append(type(env))
        env = env.env
    return [*found, type(env)]


class Capture(BaseCallback):
    """Keeps the wrapper stack of the VecEnv the model trains on."""

    def _on_training_start(self) -> None:
        venv = self.training_env
        self.chain = vec_chain(venv)
        self.obs_shape = venv.observation_space.shape
        base = venv
        while isinstance(base, VecEnvWrapper):
            base = base.venv
        self.env0 = gym_chain(base.envs[0]) if isinstance(base, DummyVecEnv) else None
        self.env0_wrapper = base.envs[0] if isinstance(base, DummyVecEnv) else None
        norm = venv
        while isinstance(norm, VecEnvWrapper) and not isinstance(norm, VecNormalize):
            norm = norm.venv
        self.norm_shape = norm.obs_rms.mean.shape if isinstance(norm, VecNormalize) else None

    def _on_step(self) -> bool:
        return True


@pytest.fixture
def config(tiny_config):
    """``config(extra, **changes)``: ``tmp_path / "cfg.yml"``, the tiny PPO with rollouts of 2 x 32
    steps and a budget of 128, then the ``extra`` YAML lines under the env's key."""

    def write(extra: str, **changes) -> Path:
        return tiny_config("cfg.yml", extra, n_timesteps=128, n_steps=32, batch_size=32, **changes)

    return write


def _train(tmp_path, cfg, **kwargs):
    capture = Capture()
    run = train(
        "ppo",
        cfg,
        timesteps=kwargs.pop("timesteps", 128),
        out=tmp_path / kwargs.pop("name", "run"),
        eval_freq=64,
        eval_episodes=2,
        checkpoint_freq=10_000,
        progress_bar=False,
        extra_callbacks=[capture],
        **kwargs,
    )
    return run, capture, yaml.safe_load((run / "config.yml").read_text())


def test_env_wrapper_time_limit_falls_back_to_dummy_and_is_in_the_stack(tmp_path, config, capsys):
    """A TimeLimit shorter than the env's 250 steps wraps each env outside its Monitor (zoo order);
    without --vec-env the run falls back to DummyVecEnv, says so, and its evaluations end."""
    cfg = config("  env_wrapper:\n    - gymnasium.wrappers.TimeLimit:\n        max_episode_steps: 20\n")
    run, cap, doc = _train(tmp_path, cfg)
    assert "training on --vec-env dummy" in capsys.readouterr().err
    assert cap.chain == [VecNormalize, VecMonitor, DummyVecEnv]
    assert cap.env0[0] is gym.wrappers.TimeLimit and cap.env0[-1] is Monitor
    assert cap.env0_wrapper._max_episode_steps == 20  # independent: the config's max_episode_steps
    ev = np.load(run / "evaluations.npz")
    # independent: the config's max_episode_steps 20; the EvalCallback saw the wrapper's episodes
    assert ev["ep_lengths"].size and ev["ep_lengths"].max() <= 20
    assert doc["vec_env"] == "dummy"
    assert doc["wrappers"] == {
        "env_wrapper": [{"gymnasium.wrappers.TimeLimit": {"max_episode_steps": 20}}],
        "vec_env_wrapper": [],
        "frame_stack": None,
    }
    policy = load_policy(run)  # a time limit changes no observation: the policy can be evaluated
    assert policy.predict(np.zeros((3, N_OBS), dtype=np.float32)).shape == (3, 1)


def test_explicit_native_with_env_wrapper_is_refused(tmp_path, config):
    cfg = config("  env_wrapper: gymnasium.wrappers.TimeLimit\n")
    with pytest.raises(ConfigError, match="max_episode_steps"):
        load_train_config(cfg, "ppo")  # TimeLimit needs its argument
    cfg = config("  env_wrapper:\n    gymnasium.wrappers.TimeLimit: {max_episode_steps: 50}\n")
    with pytest.raises(ConfigError, match="key 'env_wrapper'.*gymnasium.wrappers.TimeLimit.*--vec-env dummy") as info:
        train("ppo", cfg, timesteps=64, out=tmp_path / "run", vec_env="native", progress_bar=False)
    assert str(cfg) in str(info.value)
    assert not (tmp_path / "run").exists()  # refused before anything is written


def test_project_local_observation_wrapper_trains_and_its_policy_is_refused_by_evaluation(
    tmp_path, config, monkeypatch
):
    monkeypatch.setenv("ROVER_SOIL_TRUST_WRAPPER_MODULES", "1")  # a module outside the trusted packages
    cfg = config(
        "  env_wrapper:\n    - test_wrappers.ConstantFeature:\n        value: 2.5\n",
        normalize=False,
    )
    loaded = load_train_config(cfg, "ppo")
    assert [w.cls for w in loaded.env_wrapper] == [ConstantFeature]
    venv = build_vec_env(loaded, 2, 0, "dummy")
    obs = venv.reset()
    assert obs.shape == (2, N_OBS + 1) and np.all(obs[:, -1] == 2.5)  # independent: the config's value: 2.5
    venv.close()
    run, cap, _ = _train(tmp_path, cfg, vec_env="dummy")
    assert cap.env0[0] is ConstantFeature and cap.env0_wrapper.value == 2.5  # independent: the config's value
    assert cap.obs_shape == (N_OBS + 1,)
    with pytest.raises(ValueError, match="env_wrapper: test_wrappers.ConstantFeature.*other observations"):
        load_policy(run)


def test_frame_stack_on_native_resumes_and_is_evaluated_as_trained(tmp_path, config):
    """frame_stack is VecFrameStack over VecNormalize (the zoo's order) on the native adapter; the
    evaluation's policy stacks the observations itself and acts as SB3's model does on the
    training stack (issue 22: a learner with memory)."""
    cfg = config("  frame_stack: 2\n")
    run, cap, doc = _train(tmp_path, cfg)
    assert cap.chain == [VecFrameStack, VecNormalize, VecMonitor, RoverSoilVecEnv]
    assert cap.obs_shape == (2 * N_OBS,) and cap.norm_shape == (N_OBS,)  # statistics of single frames
    assert doc["vec_env"] == "native" and doc["wrappers"]["frame_stack"] == 2
    assert np.load(run / "vecnormalize.npz")["obs_mean"].shape == (N_OBS,)
    _, cap2, doc2 = _train(tmp_path, None, resume=run, name="run", timesteps=doc["total_timesteps"] + 64)
    # independent: the resume asked for 64 steps more
    assert cap2.chain == cap.chain and doc2["total_timesteps"] > doc["total_timesteps"]
    from agents.training.loading import load_model
    from rover_soil_env.envs.config import EnvConfig

    policy = load_policy(run)
    assert policy.frame_stack == 2 and policy.model.observation_space.shape == (2 * N_OBS,)
    model = load_model("ppo", run, EnvConfig(), observation_space=policy.model.observation_space)
    # the training chain with the run's frozen statistics: what SB3's model saw
    venv = build_vec_env(load_train_config(cfg, "ppo"), 6, 123, "native", evaluation=True)
    stats = np.load(run / "vecnormalize.npz")
    norm = venv.venv
    norm.obs_rms.mean, norm.obs_rms.var = stats["obs_mean"], stats["obs_var"]
    stacked = venv.reset()
    controller = make_controller(f"ppo:{run}")
    controller.reset(EnvConfig())
    for step in range(12):
        raw = norm.get_original_obs()
        expected, _ = model.predict(stacked, deterministic=True)
        assert np.allclose(controller.act_batch(raw), expected, atol=1e-6), step
        stacked, _, dones, _ = venv.step(expected)
        assert not dones.any()  # the drop takes longer than 12 periods: no episode restarts the stacks
    venv.close()


# the config's own VecMonitor over DummyVecEnv's Monitors: SB3 warns, rightly, that it overwrites their statistics
@pytest.mark.filterwarnings("ignore:The environment is already wrapped with a `Monitor`:UserWarning")
@pytest.mark.parametrize("kind", ["native", "dummy"])
def test_vec_env_wrappers_with_kwargs_apply_to_every_kind(tmp_path, config, kind):
    cfg = config(
        "  vec_env_wrapper:\n    - stable_baselines3.common.vec_env.VecMonitor\n"
        "    - stable_baselines3.common.vec_env.VecFrameStack:\n        n_stack: 3\n",
    )
    run, cap, doc = _train(tmp_path, cfg, vec_env=kind)
    base = {"native": [VecMonitor, RoverSoilVecEnv], "dummy": [DummyVecEnv]}[kind]
    assert cap.chain == [VecNormalize, VecFrameStack, VecMonitor, *base]
    assert cap.obs_shape == (3 * N_OBS,) and cap.norm_shape == (3 * N_OBS,)  # stacked before normalising
    assert doc["wrappers"]["vec_env_wrapper"] == [
        {"stable_baselines3.common.vec_env.VecMonitor": {}},
        {"stable_baselines3.common.vec_env.VecFrameStack": {"n_stack": 3}},
    ]
    with pytest.raises(ValueError, match="vec_env_wrapper: stable_baselines3.common.vec_env.VecFrameStack"):
        load_policy(run)


@pytest.mark.parametrize(
    ("extra", "key", "match"),
    [
        ("  env_wrapper: os.path.join\n", "env_wrapper", "has function, not a class, as 'join'"),
        ("  env_wrapper: subprocess.Popen\n", "env_wrapper", "subprocess.Popen is not a subclass of gymnasium.Wrapper"),
        ("  env_wrapper: no_such_module_xyz.Wrapper\n", "env_wrapper", "cannot import module 'no_such_module_xyz'"),
        ("  env_wrapper: gymnasium.wrappers.NoSuchWrapper\n", "env_wrapper", "has no attribute 'NoSuchWrapper'"),
        ("  env_wrapper: 42\n", "env_wrapper", "must be 'module.Class'"),
        ("  env_wrapper: TimeLimit\n", "env_wrapper", "not a dotted class name"),
        ("  env_wrapper: 'os.system(1)'\n", "env_wrapper", "not a dotted class name"),
        ("  env_wrapper: {a.B: {}, c.D: {}}\n", "env_wrapper", "must be 'module.Class'"),
        ("  env_wrapper:\n    - gymnasium.wrappers.TimeLimit: 5\n", "env_wrapper", "must be a mapping of keywords"),
        ("  env_wrapper:\n    - gymnasium.wrappers.TimeLimit:\n", "env_wrapper", "must be a mapping of keywords"),
        (
            "  env_wrapper:\n    - gymnasium.wrappers.TimeLimit: {max_steps: 5}\n",
            "env_wrapper",
            "does not take the arguments",
        ),
        (
            "  env_wrapper: stable_baselines3.common.vec_env.VecMonitor\n",
            "env_wrapper",
            "is not a subclass of gymnasium.Wrapper",
        ),
        (
            "  vec_env_wrapper: gymnasium.wrappers.TimeLimit\n",
            "vec_env_wrapper",
            "not a subclass of stable_baselines3.common.vec_env.VecEnvWrapper",
        ),
        ("  vec_env_wrapper: stable_baselines3.common.vec_env.VecNormalize\n", "vec_env_wrapper", "'normalize'"),
        ("  frame_stack: 0\n", "frame_stack", "an integer in \\[1, 1000\\]"),
        ("  frame_stack: true\n", "frame_stack", "an integer"),
        ("  frame_stack: '2'\n", "frame_stack", "an integer"),
        ("  normalize_kwargs: {norm_reward: false}\n", "normalize_kwargs", "normalize: "),
        ("  callback: stable_baselines3.common.callbacks.StopTrainingOnMaxEpisodes\n", "callback", "not supported"),
    ],
)
def test_bad_wrapper_values_name_the_file_and_key(config, monkeypatch, extra, key, match):
    monkeypatch.setenv("ROVER_SOIL_TRUST_WRAPPER_MODULES", "1")  # the checks after the import
    path = config(extra)
    with pytest.raises(ConfigError, match=match) as info:
        load_train_config(path, "ppo")
    assert str(path) in str(info.value) and f"'{key}'" in str(info.value)


def test_modules_outside_the_trusted_packages_are_not_imported(tmp_path, config, monkeypatch):
    """Without ROVER_SOIL_TRUST_WRAPPER_MODULES=1 a config cannot make train import (run) a module."""
    marker = tmp_path / "imported"
    (tmp_path / "side_effect_wrapper.py").write_text(
        "import pathlib\n"
        f"pathlib.Path({str(marker)!r}).touch()\n"
        "import gymnasium\n"
        "class Wrapper(gymnasium.Wrapper):\n"
        "    pass\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delenv("ROVER_SOIL_TRUST_WRAPPER_MODULES", raising=False)
    for name in ("side_effect_wrapper.Wrapper", "os.path.join", "subprocess.Popen"):
        path = config(f"  env_wrapper: {name}\n")
        with pytest.raises(ConfigError, match="not a known wrapper.*ROVER_SOIL_TRUST_WRAPPER_MODULES=1"):
            load_train_config(path, "ppo")
    assert not marker.exists()
    monkeypatch.setenv("ROVER_SOIL_TRUST_WRAPPER_MODULES", "1")
    path = config("  env_wrapper: side_effect_wrapper.Wrapper\n")
    assert [w.name for w in load_train_config(path, "ppo").env_wrapper] == ["side_effect_wrapper.Wrapper"]
    assert marker.exists()


def test_yaml_tags_cannot_name_objects(config):
    path = config("  env_wrapper: !!python/name:gymnasium.wrappers.TimeLimit\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_train_config(path, "ppo")


def test_sweep_refuses_a_base_config_whose_wrappers_evaluation_cannot_apply(root, tmp_path, config, monkeypatch):
    from agents.studies.config import load_sweep_config

    monkeypatch.setenv("ROVER_SOIL_TRUST_WRAPPER_MODULES", "1")
    config("  env_wrapper:\n    - test_wrappers.ConstantFeature:\n        value: 2.5\n", normalize=False)
    sweep = tmp_path / "sweep.yml"
    text = (root / "tests" / "data" / "sweep_tiny.yml").read_text().replace("config: ppo", "config: cfg.yml")
    sweep.write_text(text)
    with pytest.raises(ConfigError, match="algorithms.ppo.config.*ConstantFeature.*cannot apply"):
        load_sweep_config(sweep)


@pytest.mark.slow
def test_rl_zoo_trains_the_same_wrapper_config(tmp_path, config):
    """The wrapper keys as written for `rover-soil train` are valid for rl_zoo3.train, and the zoo's
    run folder of a frame-stacked policy loads with its stack as ours does."""
    pytest.importorskip("rl_zoo3")
    cfg = config(
        "  env_wrapper:\n    - gymnasium.wrappers.TimeLimit:\n        max_episode_steps: 100\n"
        "  vec_env_wrapper:\n    - stable_baselines3.common.vec_env.VecMonitor\n  frame_stack: 2\n",
    )
    load_train_config(cfg, "ppo")
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "RoverSoilDrop-v0"]
    cmd += ["--gym-packages", "rover_soil_env", "--conf-file", str(cfg), "-n", "256", "--eval-freq", "-1"]
    cmd += ["-f", str(tmp_path / "zoo"), "--seed", "0", "--vec-env", "dummy"]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Stacking 2 frames" in proc.stdout
    (model,) = (tmp_path / "zoo" / "ppo").glob("RoverSoilDrop-v0_*/RoverSoilDrop-v0.zip")
    with pytest.raises(ValueError, match="vecnormalize.pkl: a pickle"):
        load_policy(model.parent, "ppo")
    with pytest.warns(UserWarning, match="trust_pickle"):
        policy = load_policy(model.parent, "ppo", trust_pickle=True)
    assert policy.frame_stack == 2  # the zoo's run folder records the stack, and the evaluation rebuilds it
    assert policy.predict(np.zeros((3, N_OBS), dtype=np.float32)).shape == (3, 1)


def test_every_known_wrapper_resolves_to_a_subclass_of_its_base():
    """The table names classes that exist in the tested versions, each of the key's base."""
    import importlib

    from stable_baselines3.common.vec_env import VecEnvWrapper

    from agents.training.wrappers import KNOWN_WRAPPERS, known_wrapper_names

    base = {"env_wrapper": gym.Wrapper, "vec_env_wrapper": VecEnvWrapper}
    for key in KNOWN_WRAPPERS:
        assert len(known_wrapper_names(key)) >= 3  # regression value (measured here: 30 env and 3 VecEnv wrappers)
        for module, classes in KNOWN_WRAPPERS[key].items():
            for name in classes:
                cls = getattr(importlib.import_module(module), name)
                assert isinstance(cls, type) and issubclass(cls, base[key]), f"{module}.{name}"


_NO_IMPORT_PROBE = """
import importlib.util, json, os, pathlib, sys

marker = pathlib.Path(sys.argv[1])
names = json.loads(pathlib.Path(sys.argv[2]).read_text())
import gymnasium, stable_baselines3.common.vec_env  # the keys' base classes: imported in any case
from agents.training.config import ConfigError, resolve_wrappers


class Marker:
    # a meta-path finder: any module of the four packages imported from now on leaves a marker
    def find_spec(self, fullname, path=None, target=None):
        if fullname.split(".")[0] in ("rl_zoo3", "gymnasium", "stable_baselines3", "sb3_contrib"):
            with marker.open("a") as f:
                f.write(fullname + "\\n")
        return None


sys.meta_path.insert(0, Marker())
refused = 0
for key, name in names:
    try:
        resolve_wrappers(name, "hostile.yml", key)
    except ConfigError as exc:
        assert "not a known wrapper" in str(exc), str(exc)
        refused += 1
print(refused)
"""


def _modules_of(package: str) -> list[str]:
    """Every module of an installed package, found on disk (nothing imported)."""
    import importlib.util

    spec = importlib.util.find_spec(package)
    assert spec is not None and spec.submodule_search_locations
    root = Path(next(iter(spec.submodule_search_locations)))
    found = []
    for file in sorted(root.rglob("*.py")):
        parts = file.relative_to(root).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        found.append(".".join((package, *parts)))
    return found


def test_no_module_of_an_allowed_package_is_imported_unless_it_is_a_known_wrapper(root, tmp_path):
    """Marker test: naming any module of rl_zoo3, gymnasium, SB3 or sb3-contrib runs none of its code.

    Every module of the four packages, as ``<module>.AnyName`` under both keys, is refused
    without an import: a meta-path finder installed after the base classes are imported writes
    a marker for any module import. And the finding of the audit, ``rl_zoo3.benchmark`` with a
    hostile ``args.yml`` beside the config (its module-level script reads it with yaml's
    UnsafeLoader), runs nothing either.
    """
    import json
    import subprocess
    import sys

    from agents.training.wrappers import KNOWN_WRAPPERS

    modules = [m for p in ("rl_zoo3", "gymnasium", "stable_baselines3", "sb3_contrib") for m in _modules_of(p)]
    assert "rl_zoo3.benchmark" in modules and len(modules) > 100  # regression value (measured here: 250 modules)
    names = [(key, f"{m}.AnyName") for m in modules for key in KNOWN_WRAPPERS]
    names += [(key, f"{m}.NotAWrapper") for key in KNOWN_WRAPPERS for m in KNOWN_WRAPPERS[key]]
    (tmp_path / "names.json").write_text(json.dumps(names))
    # the audit's exploit: rl_zoo3.benchmark reads rl-trained-agents/*/*/*/args.yml with UnsafeLoader
    pwned = tmp_path / "pwned"
    args = tmp_path / "rl-trained-agents" / "ppo" / "X" / "Y" / "args.yml"
    args.parent.mkdir(parents=True)
    args.write_text(f"!!python/object/apply:os.system ['touch {pwned}']\n")
    (tmp_path / "probe.py").write_text(_NO_IMPORT_PROBE)
    marker = tmp_path / "imported"
    done = subprocess.run(
        [sys.executable, str(tmp_path / "probe.py"), str(marker), str(tmp_path / "names.json")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(root)},
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert int(done.stdout.strip()) == len(names)  # independent: every name given is refused
    assert not pwned.exists()
    assert not marker.exists(), f"imported: {marker.read_text()[:500]}"
