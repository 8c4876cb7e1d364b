"""Training configs (agents.training.config): the shipped ones load, bad ones name the file and the key."""

from __future__ import annotations

import pytest
from conftest import _write

pytest.importorskip("stable_baselines3")

from agents.training.config import load_train_config
from agents.training.schema import ConfigError


@pytest.mark.parametrize(
    ("name", "algo"),
    [("ppo", "ppo"), ("sac", "sac"), ("ppo_fast", "ppo"), ("sac_fast", "sac"), ("sbx_sac_fast", "sbx-sac")],
)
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
        ("CartPole-v1:\n  n_timesteps: 10\n  policy: MlpPolicy\n", "top-level key, an env id of \\['RoverSoilDrop-v0'"),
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
