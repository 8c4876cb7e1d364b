"""Evaluation and training plots (agents.plots; fast, headless)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

pytest.importorskip("matplotlib")

pytestmark = pytest.mark.usefixtures("close_figures")


plots = pytest.importorskip("agents.plots")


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
