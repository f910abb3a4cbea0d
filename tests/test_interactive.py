"""Unit tests of the kernel-free slider figures (companion.book.plotting.interactive)."""

import numpy as np
import pandas as pd
import pytest

from companion.bandit.model import example1
from companion.book.plotting.interactive import (bounds_explorer, regret_explorer, sensitivity_explorer,
                                            show, slider_figure)


def test_each_slider_step_shows_its_own_traces():
    import plotly.graph_objects as go

    steps = {f"{c}": [(go.Scatter(x=[0, 1], y=[c, c]), 1, 1), (go.Scatter(x=[0], y=[0]), 1, 1)]
             for c in (1, 2, 3)}
    fig = slider_figure(steps, label="c", active=1)
    assert [t.visible for t in fig.data] == [False, False, True, True, False, False]
    masks = [s.args[0]["visible"] for s in fig.layout.sliders[0].steps]
    assert masks[2] == [False] * 4 + [True] * 2 and fig.layout.sliders[0].active == 1


@pytest.mark.parametrize("steps, active, message", [
    ({}, 0, "steps is empty"),
    ({"a": [1], "b": [1, 2]}, 0, "same number of traces"),
    ({"a": []}, 3, "active=3"),
])
def test_bad_steps_are_named(steps, active, message):
    with pytest.raises(ValueError, match=message):
        slider_figure(steps, label="x", active=active)


def test_bounds_explorer_holds_the_package_bounds():
    fig = bounds_explorer(p0s=[0.3, 0.5], accuracies=[0.6, 0.9])
    visible = [t for t in fig.data if t.visible]
    assert len(visible) == len(fig.data) // 2      # one P(U=0) shown at a time
    lower_a1 = [t for t in visible if t.name.startswith("lower") and t.xaxis == "x2"][0]
    expected = [example1(0.5, a).causal_bounds(1.0, 11.0, expert_optimal=False)[0][1] for a in (0.6, 0.9)]
    np.testing.assert_allclose(lower_a1.y, expected)
    assert "plotly-graph-div" in show(fig).data and "<script src" not in show(fig).data
    with pytest.raises(ValueError, match="at least two"):
        bounds_explorer(p0s=[0.5], accuracies=[0.9])


def test_regret_and_sensitivity_explorers():
    runs = np.cumsum(np.ones((3, 50)), axis=1)
    fig = regret_explorer({(s, m): runs * s for s in (1, 2) for m in ("A", "B")}, points=10)
    assert len(fig.data) == 4 and len(fig.layout.sliders[0].steps) == 2
    with pytest.raises(ValueError, match=r"\(2, 'B'\)"):
        regret_explorer({(1, "A"): runs, (1, "B"): runs, (2, "A"): runs})
    sens = pd.DataFrame([{"tie": t, "scale": c, "method": m, "share": 0.2, "lo": 0.1, "hi": 0.3}
                         for t in ("mean", "index") for c in (0.1, 1.0) for m in ("causal_ucb", "ucb")])
    fig = sensitivity_explorer(sens, active=1.0)
    assert fig.layout.sliders[0].active == 1 and len(fig.data) == 4
    with pytest.raises(ValueError, match="'hi'"):
        sensitivity_explorer(sens.drop(columns="hi"))
