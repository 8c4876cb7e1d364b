"""Rendered frames and the render modes of RoverSoilDrop-v0 (rover_soil_env.envs.rendering; fast, headless)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from rover_soil_env.envs.spec import ENV_ID

pytest.importorskip("PIL")


def test_render_rgb_array_changes_with_state():
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=3, options={"drop_height": 0.3})
    f0 = env.render()
    for _ in range(40):
        _, _, term, trunc, _ = env.step(np.zeros(1, dtype=np.float32))
        if term or trunc:  # stepping on would warn: the episode is over
            break
    f1 = env.render()
    assert f0.shape == f1.shape == (640, 480, 3) and f0.dtype == np.uint8
    assert len(np.unique(f0.reshape(-1, 3), axis=0)) > 4  # regression value (measured here: 182 colours)
    assert not np.array_equal(f0, f1)


def test_record_video(tmp_path):
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(
        gym.make(ENV_ID, render_mode="rgb_array"),
        str(tmp_path / "videos"),
        episode_trigger=lambda e: True,
        disable_logger=True,
    )
    env.reset(seed=0)
    for _ in range(30):
        env.step(np.zeros(1, dtype=np.float32))
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 1000  # regression value (measured here: 16,554 bytes)


def _env_after(actions, mode="rgb_array", **reset):
    env = gym.make(ENV_ID, render_mode=mode)
    env.reset(seed=0, options=reset or {"soil": "dry_sand", "drop_height": 0.3})
    info = {}
    for a in actions:
        _, _, term, _, info = env.step(np.array([a], dtype=np.float32))
        if term:
            break
    return env, info


def test_frame_shows_the_actuator_force():
    from rover_soil_env.envs.rendering import ACTUATOR

    def purple(frame):
        return np.all(frame == np.array(ACTUATOR, dtype=np.uint8), axis=-1)

    frames = {}
    for a in (-1.0, 0.0, 1.0):
        env, _ = _env_after([0.0] * 10 + [a])
        frames[a] = env.render()
    # same state up to the last step (in the air: the actuator moves only the masses relative to each other)
    area = {a: int(purple(f[120:]).sum()) for a, f in frames.items()}  # below the text panel
    assert area[0.0] < 200 < area[1.0] and area[-1.0] > 200  # regression value (measured here: 0 and about 1200 px)
    up, down = purple(frames[1.0][120:]), purple(frames[-1.0][120:])
    assert not np.array_equal(up, down)
    # the gauge in the text panel fills to the right for +1 and to the left for -1
    gauge_row = 16
    cols_up = np.nonzero(purple(frames[1.0])[gauge_row, 300:461])[0]
    cols_down = np.nonzero(purple(frames[-1.0])[gauge_row, 300:461])[0]
    # regression value (measured here: 81 and 79, the gauge's middle at 80)
    assert cols_up.min() >= 78 and cols_down.max() <= 82


def test_frame_shows_success():
    from agents.training.policies import make_controller
    from rover_soil_env.envs.rendering import SUCCESS_RGB

    ctl = make_controller("pump", {})
    env = gym.make(ENV_ID, render_mode="rgb_array")
    obs, _ = env.reset(seed=0, options={"soil": "dry_sand", "drop_height": 0.3})
    ctl.reset(env.unwrapped.config)
    before = None
    for _ in range(250):
        before = env.render()
        obs, _, term, trunc, info = env.step(ctl.act(obs))
        if term or trunc:
            break
    assert info["pulled_out"]  # regression value (measured here: the pump pulls out of dry sand at 0.3 m)
    after = env.render()
    green = np.array(SUCCESS_RGB, dtype=np.uint8)
    assert np.all(after[100, 5:20] == green) and not np.any(np.all(before == green, axis=-1))


def test_render_mode_rgb_array_list():
    env, _ = _env_after([0.0] * 5, mode="rgb_array_list")
    frames = env.render()
    assert isinstance(frames, list) and len(frames) == 6  # the reset frame and one per step
    assert all(f.shape == (640, 480, 3) and f.dtype == np.uint8 for f in frames)
    assert not np.array_equal(frames[0], frames[-1])
    assert env.render() == []  # emptied by render()
    env.step(np.zeros(1, dtype=np.float32))
    assert len(env.render()) == 1
    env.reset(seed=1)
    env.step(np.zeros(1, dtype=np.float32))
    assert len(env.render()) == 2  # reset clears the collection
    assert type(env.unwrapped).__name__ == "RoverSoilDropEnv"  # native, not Gymnasium's RenderCollection


def test_render_mode_human_headless(monkeypatch):
    pygame = pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    env = gym.make(ENV_ID, render_mode="human")
    assert type(env.unwrapped).__name__ == "RoverSoilDropEnv"  # native, not HumanRendering
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(1, dtype=np.float32))
    assert env.render() is None
    surface = pygame.display.get_surface()
    assert surface is not None and surface.get_size() == (480, 640)
    shown = np.transpose(pygame.surfarray.array3d(surface), (1, 0, 2))
    expected = gym.make(ENV_ID, render_mode="rgb_array")
    expected.reset(seed=0)
    for _ in range(3):
        expected.step(np.zeros(1, dtype=np.float32))
    assert np.array_equal(shown, expected.render())
    env.close()
    assert pygame.display.get_surface() is None


def test_human_mode_without_pygame_names_the_extra(monkeypatch):
    import sys

    from rover_soil_env.extras import MissingExtraError

    monkeypatch.setitem(sys.modules, "pygame", None)  # import pygame now raises ImportError
    with pytest.raises(MissingExtraError, match=r"rover-soil-env\[render\]"):
        gym.make(ENV_ID, render_mode="human")


def test_metadata_render_modes(env):
    assert env.unwrapped.metadata["render_modes"] == ["rgb_array", "human", "rgb_array_list"]
    assert env.unwrapped.metadata["render_fps"] == 50
