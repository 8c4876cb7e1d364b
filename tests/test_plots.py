"""Evaluation and training plots, rendered frames and the render modes (fast, headless)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import pytest

from rover_soil_env.envs.spec import ENV_ID

pytest.importorskip("matplotlib")
plots = pytest.importorskip("agents.plots")


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


def test_pretty_labels():
    assert plots.pretty_label("ppo (shipped)") == "PPO (shipped)"
    assert plots.pretty_label("sac (run-3)") == "SAC (run-3)"
    assert plots.pretty_label("sac") == "SAC"
    assert plots.pretty_label("capacity-pump") == "capacity-pump"


def test_training_curves_single_evaluation_is_a_visible_point(tmp_path):
    path = tmp_path / "evaluations.npz"
    np.savez(path, timesteps=np.array([10_000]), results=np.full((1, 5), 3.0), successes=np.ones((1, 5)))
    fig = plots.training_curves_figure({"PPO": path})
    ax_r, ax_s = fig.axes
    for ax, y in ((ax_r, 3.0), (ax_s, 100.0)):
        line = ax.get_lines()[0]
        # regression value (measured here: marker size 8); 6: the smallest that reads as a point
        assert line.get_marker() not in (None, "", "None", " ") and line.get_markersize() >= 6
        assert list(line.get_xdata()) == [10_000] and list(line.get_ydata()) == [y]
        lo, hi = ax.get_xlim()
        assert lo < 10_000 < hi and hi - lo > 1_000  # independent: the point (x = 10,000) inside a readable axis
    assert fig._suptitle is not None and "5 episodes" in fig._suptitle.get_text()
    out = plots.training_curves({"PPO": path}, tmp_path / "tc.png")
    assert out.stat().st_size > 5_000  # regression value (measured here: 64,774 bytes)


@dataclass
class _Scenario:
    n: float
    k1: float
    k2: float
    drop_height: float


def _scenarios(count=60, seed=0):
    rng = np.random.default_rng(seed)
    return [
        _Scenario(rng.uniform(0.5, 1.1), 10 ** rng.uniform(3, 5), 10 ** rng.uniform(5.4, 6.9), rng.uniform(0.05, 0.5))
        for _ in range(count)
    ]


def test_wilson_interval_matches_scipy_and_newcombe():
    from scipy.stats import binomtest

    # independent: Newcombe, Stat. Med. 17 (1998) 857-872, Table I, Wilson score method (no continuity correction)
    assert plots.wilson_interval(81, 263) == pytest.approx((0.2553, 0.3662), abs=5e-5)
    assert plots.wilson_interval(15, 148) == pytest.approx((0.0624, 0.1605), abs=5e-5)
    assert plots.wilson_interval(0, 20) == pytest.approx((0.0, 0.1611), abs=5e-5)
    ci = binomtest(7, 40).proportion_ci(method="wilson")
    assert plots.wilson_interval(7, 40) == pytest.approx((ci.low, ci.high), rel=1e-12)
    # the closed form of the docstring
    k, n, z = 7, 40, 1.959963984540054
    p = k / n
    centre, half = p + z * z / (2 * n), z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    assert plots.wilson_interval(k, n) == pytest.approx(
        ((centre - half) / (1 + z * z / n), (centre + half) / (1 + z * z / n))
    )


def test_success_vs_soil_four_panels_counts_and_wilson_bars(tmp_path):
    scen = _scenarios()
    rng = np.random.default_rng(1)
    a = list(rng.random(len(scen)) < 0.7)
    successes = {"passive": list(rng.random(len(scen)) < 0.2), "ppo (shipped)": a, "sac (shipped)": a}
    fig = plots.success_vs_soil_figure(successes, scen, bins=5, title="test")
    axes = [ax for ax in fig.axes if ax.get_title()]
    assert len(axes) == 4
    titles = " ".join(ax.get_title() for ax in axes)
    for word in ("sinkage exponent n", "k1", "k2", "drop height"):
        assert word in titles
    labels = fig.legends[0].get_texts()
    assert [t.get_text() for t in labels] == ["passive", "PPO (shipped)", "SAC (shipped)"]
    ax_h = axes[3]
    counts = [int(t.get_text().split("=")[1]) for t in ax_h.texts if t.get_text().startswith("N =")]
    assert len(counts) == 5 and sum(counts) == len(scen)
    # the drop-height bins and the PPO rates with their Wilson intervals, recomputed here
    h = np.array([s.drop_height for s in scen])
    edges = np.linspace(h.min(), h.max(), 6)
    idx = np.clip(np.digitize(h, edges) - 1, 0, 4)
    assert counts == [int(np.sum(idx == b)) for b in range(5)]
    ok = np.array(a)
    container = ax_h.containers[1]  # ErrorbarContainer of "ppo (shipped)"
    line = container.lines[0]
    rates = [100 * ok[idx == b].mean() for b in range(5)]
    assert np.allclose(line.get_ydata(), rates)  # independent: the rates recomputed here (default tolerance)
    segments = container.lines[2][0].get_segments()
    for b, seg in enumerate(segments):
        low, high = plots.wilson_interval(int(ok[idx == b].sum()), int(np.sum(idx == b)))
        assert sorted((seg[0][1], seg[1][1])) == pytest.approx([100 * low, 100 * high])  # independent: recomputed
    # identical PPO and SAC successes stay two visible series: dodged and differently marked
    ppo_x, sac_x = ax_h.containers[1].lines[0].get_xdata(), ax_h.containers[2].lines[0].get_xdata()
    assert np.all(sac_x > ppo_x)
    assert ax_h.containers[1].lines[0].get_marker() != ax_h.containers[2].lines[0].get_marker()
    # regression value (measured here: 188,912 bytes)
    assert plots.success_vs_soil(successes, scen, tmp_path / "s.png").stat().st_size > 10_000


def _trace(t_end, stages, pulled=True):
    t = np.arange(0.0, t_end + 1e-9, 0.02)
    k = len(t)
    return {
        "t": list(t),
        "z_s": list(np.linspace(-0.3, 0.05, k)),
        "z_us": list(np.linspace(-0.3, 0.04, k)),
        "soil_force": list(np.linspace(0, 500, k)),
        "stage": [stages(x) for x in t],
        "action": list(np.zeros(k)),
    }


def test_timeseries_zooms_on_the_event_and_marks_pullouts(tmp_path):
    def stuck_for_ever(x):
        return "air" if x < 0.4 else ("sinkage" if x < 0.5 else "stuck")

    def pulled(x):
        return "air" if x < 0.4 else ("sinkage" if x < 0.5 else ("stuck" if x < 0.6 else "air"))

    traces = {"passive": _trace(5.0, stuck_for_ever), "ppo (shipped)": _trace(0.7, pulled)}
    scen = _Scenario(0.9, 1e4, 1e6, 0.3)
    fig = plots.timeseries_figure(traces, scen, {"passive": None, "ppo (shipped)": 0.7})
    ax_stage, *others = fig.axes[:5]
    assert others[-1].get_xlim() == pytest.approx((0.0, 0.8))  # independent: the last event (0.7 s) + 0.1 s, not 5 s
    from matplotlib.text import Text

    texts = [t.get_text() for t in fig.findobj(Text)]  # the outcome of each controller
    assert any("pulled out 0.70 s" in t for t in texts) and any("no pull-out" in t for t in texts)
    assert any(line.get_marker() == "*" for line in ax_stage.get_lines())
    legend = [t.get_text() for t in ax_stage.get_legend().get_texts()]
    assert legend == ["air", "sinkage", "stuck"]
    assert "n = 0.90" in fig._suptitle.get_text()
    # regression value (measured here: 111,320 bytes)
    assert plots.timeseries(traces, scen, tmp_path / "t.png").stat().st_size > 10_000


# --- rendered frames and render modes ---------------------------------------------------------
pytest.importorskip("PIL")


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


def test_paper_figures_name_the_scenario_and_fit_the_data(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from rover_soil_env.validation import figures

    kept = []
    monkeypatch.setattr(plt, "close", lambda fig=None: kept.append(fig))
    paths = figures.make_all(tmp_path)
    # independent: the paper's five figures; regression value (measured here: 87,894 to 166,574 bytes)
    assert len(paths) == 5 and all(p.stat().st_size > 10_000 for p in paths)
    fig6, *responses = kept
    for ax in fig6.axes:
        # independent: the curves run from 0 to r/2 = 65 mm of the default wheel (r = 0.13 m)
        assert ax.get_xlim() == pytest.approx((0.0, 65.0))
        assert max(line.get_xdata().max() for line in ax.get_lines()) == pytest.approx(65.0)
    assert "Fig. 6" in fig6._suptitle.get_text()
    for fig, number in zip(responses, ("Fig. 8", "Fig. 9", "Fig. 10", "Fig. 11"), strict=True):
        text = fig._suptitle.get_text()
        # independent: dry sand's published n = 1.1, the Mars free-fall speed sqrt(2 * 3.71 * 0.3) = 1.49 m/s
        assert number in text and "dry_sand" in text and "n = 1.1" in text and "1.49 m/s" in text


def _bbox_overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def _seven_controllers():
    """The traces of an evaluation: 7 controllers, two passive (action 0), one stuck to the time limit."""

    def stuck(x):
        return "air" if x < 0.4 else ("sinkage" if x < 0.5 else "stuck")

    def pulled(x):
        return "air" if x < 0.4 else ("sinkage" if x < 0.5 else ("stuck" if x < 0.6 else "air"))

    names = ["passive-undamped", "passive", "pump", "capacity-pump", "ppo (shipped)", "sac (shipped)", "oracle"]
    traces, pullout = {}, {}
    for j, name in enumerate(names):
        tr = _trace(5.0, stuck) if name == "passive" else _trace(0.66 + 0.02 * j, pulled)
        if not name.startswith("passive"):
            t = np.asarray(tr["t"])
            tr["action"] = list(np.clip(np.sin(8 * t + j), -1, 1) * (t > 0.05 * j))
        traces[name] = tr
        pullout[name] = None if name == "passive" else float(tr["t"][-1])
    return traces, pullout


def test_timeseries_outcome_labels_cover_no_ribbon_and_no_legend(tmp_path):
    from matplotlib.text import Text
    from matplotlib.transforms import Bbox

    traces, pullout = _seven_controllers()
    fig = plots.timeseries_figure(traces, _Scenario(0.9, 1e4, 1e6, 0.3), pullout)
    fig.savefig(tmp_path / "t.png")  # lays the figure out as written
    renderer = fig.canvas.get_renderer()
    ax_stage = fig.axes[0]
    stage_box = ax_stage.get_window_extent(renderer)
    ribbons = [Bbox.intersection(p.get_window_extent(renderer), stage_box) for p in ax_stage.patches]
    ribbons = [r for r in ribbons if r is not None]  # the visible part of each ribbon
    assert len(ribbons) >= 7  # regression value (measured here: 27 visible ribbons)
    legends = [lg.get_window_extent(renderer) for lg in fig.legends] + [
        ax.get_legend().get_window_extent(renderer) for ax in fig.axes if ax.get_legend() is not None
    ]
    figure_box = fig.bbox

    labels = [
        t
        for t in fig.findobj(Text)
        if t.get_visible() and ("no pull-out" in t.get_text() or "pulled out" in t.get_text())
    ]
    assert len(labels) == 7, [t.get_text() for t in labels]  # one outcome per controller
    assert any("stuck until 5.0 s" in t.get_text() for t in labels)
    boxes = [t.get_window_extent(renderer) for t in labels]
    for text, box in zip(labels, boxes):
        name = text.get_text()
        assert not any(_bbox_overlap(box, r) for r in ribbons), f"{name!r} covers a stage ribbon"
        assert not any(_bbox_overlap(box, lg) for lg in legends), f"{name!r} overlaps a legend"
        assert figure_box.x0 <= box.x0 and box.x1 <= figure_box.x1, f"{name!r} is cut off"
    for i, a in enumerate(boxes):
        assert not any(_bbox_overlap(a, b) for b in boxes[i + 1 :]), "outcome labels overlap each other"
    # the legends stay clear of the panels and of each other
    for i, lg in enumerate(legends):
        assert not any(_bbox_overlap(lg, other) for other in legends[i + 1 :])
        for ax in fig.axes[:5]:
            assert not _bbox_overlap(lg, ax.get_window_extent(renderer)), "a legend covers a panel"


def test_timeseries_actions_are_small_multiples_of_at_most_three_lines():
    traces, pullout = _seven_controllers()
    fig = plots.timeseries_figure(traces, _Scenario(0.9, 1e4, 1e6, 0.3), pullout)
    action_axes = [ax for ax in fig.axes if any(ln.get_drawstyle() == "steps-post" for ln in ax.get_lines())]
    acting = [n for n in traces if np.any(np.asarray(traces[n]["action"]) != 0)]
    assert len(acting) == 5
    drawn = []
    for ax in action_axes:
        # independent: a readable panel holds at most 3 lines (measured here: 2)
        assert len(ax.get_lines()) <= 3, f"{len(ax.get_lines())} lines in one action panel"
        steps = [ln for ln in ax.get_lines() if ln.get_drawstyle() == "steps-post"]
        assert len(steps) == 1
        drawn.append(steps[0].get_color())
    assert len(action_axes) == len(acting) and len(set(drawn)) == len(acting)
    named = " ".join(ax.get_ylabel() + " " + ax.get_title(loc="left") for ax in action_axes)
    for name in traces:  # every controller is named: its panel, or "action 0 throughout" for the passive ones
        assert plots.pretty_label(name) in named


def test_identify_fit_legends_are_readable(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from rover_soil_env import identify as idf

    tests = idf.synthetic_plate_tests(
        "size-power", {"n": 1.3, "k": 1.0e8, "m": -1.2}, (0.06, 0.08, 0.10), repeats=3, points=80, seed=1
    )
    # names as in the CMU data set
    tests = [
        dataclasses.replace(t, name=f"plate_{t.diameter * 1000:.0f}mm_force-displacement_{j + 1}.csv")
        for j, t in enumerate(tests)
    ]
    result = idf.identify(tests, ["bekker", "size-power"], resamples=4, seed=0)
    monkeypatch.setattr(plt, "close", lambda *a, **k: None)  # keep the figure to inspect it
    idf.plot_fits(result, tmp_path / "fits.png")
    fig = plt.gcf()
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    assert len(legends) == 3  # one per plate diameter, not one per panel
    for legend in legends:
        sizes = [t.get_fontsize() for t in legend.get_texts()]
        assert min(sizes) >= 8, sizes  # regression value (measured here: 9 pt); 8 pt: the smallest readable
        labels = [t.get_text() for t in legend.get_texts()]
        assert all(len(label) <= 12 for label in labels), labels  # independent: "test 1", "95 % band", "fit"
