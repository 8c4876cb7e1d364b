"""The project config (agents.training.project): validation of its keys and values."""

from __future__ import annotations

import pytest
from conftest import _write

pytest.importorskip("stable_baselines3")

from agents.training.project import load_project_config
from agents.training.schema import ConfigError


def test_project_config_validation(root, tmp_path):
    assert "evaluation" in load_project_config(root / "configs" / "project.yml")
    with pytest.raises(ConfigError, match="unknown top-level key"):
        load_project_config(_write(tmp_path, "evaluation: {}\nplots: {}\n"))
    with pytest.raises(ConfigError, match="key 'controllers' must hold a mapping"):
        load_project_config(_write(tmp_path, "controllers: [1]\n"))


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
