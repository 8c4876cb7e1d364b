"""The paper's figures (rover_soil_env.validation.figures)."""

from __future__ import annotations

import pytest

pytest.importorskip("matplotlib")

pytestmark = pytest.mark.usefixtures("close_figures")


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
