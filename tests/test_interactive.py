"""Unit tests of the kernel-free slider figures (companion.book.plotting.interactive): the
traces' x and y, which traces each slider step shows, the labels and the axes' ranges."""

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
    fig = slider_figure(steps, label="c", active=1, height=300)
    assert [t.visible for t in fig.data] == [False, False, True, True, False, False]
    masks = [s.args[0]["visible"] for s in fig.layout.sliders[0].steps]
    assert masks[2] == [False] * 4 + [True] * 2 and fig.layout.sliders[0].active == 1
    assert masks == [[k // 2 == j for k in range(6)] for j in range(3)]
    assert [s.label for s in fig.layout.sliders[0].steps] == ["1", "2", "3"]
    assert {s.method for s in fig.layout.sliders[0].steps} == {"restyle"}
    assert [list(t.y) for t in fig.data[::2]] == [[1, 1], [2, 2], [3, 3]]   # each position's own traces, in order
    assert fig.layout.sliders[0].currentvalue.prefix == "c = " and fig.layout.height == 300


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
    np.testing.assert_allclose(lower_a1.x, [0.6, 0.9])
    by_name = {(t.name, t.xaxis): t for t in visible}
    for k, axis in enumerate(("x", "x2")):
        models = [example1(0.5, a) for a in (0.6, 0.9)]
        np.testing.assert_allclose(by_name["upper bound h, (3)", axis].y,
                                   [m.causal_bounds(1.0, 11.0, expert_optimal=False)[1][k] for m in models])
        np.testing.assert_allclose(by_name["upper bound h, (4)", axis].y,
                                   [m.causal_bounds(1.0, 11.0, expert_optimal=True)[1][k] for m in models])
        np.testing.assert_allclose(by_name["true effect E[V | do(a)]", axis].y,
                                   [models[0].interventional_means()[k]] * 2)
        crosses = by_name["true effect outside (4)", axis]   # the x of each accuracy whose (4) misses the truth
        lo, hi = np.array([m.causal_bounds(1.0, 11.0, expert_optimal=True) for m in models])[:, :, k].T
        truth = models[0].interventional_means()[k]
        np.testing.assert_allclose(crosses.x, np.array([0.6, 0.9])[(truth < lo) | (truth > hi)])
    steps = fig.layout.sliders[0].steps
    assert [s.label for s in steps] == ["0.30", "0.50"] and fig.layout.sliders[0].active == 1
    assert [sum(s.args[0]["visible"]) for s in steps] == [10, 10]   # 5 traces x 2 panels per P(U=0)
    assert list(fig.layout.yaxis.range) == [0.7, 11.3] and fig.layout.xaxis.title.text == "expert accuracy"
    assert [a.text for a in fig.layout.annotations] == ["action a = 0", "action a = 1"]
    assert "plotly-graph-div" in show(fig).data and "<script src" not in show(fig).data
    with pytest.raises(ValueError, match="at least two"):
        bounds_explorer(p0s=[0.5], accuracies=[0.9])


def test_regret_and_sensitivity_explorers():
    runs = np.cumsum(np.ones((3, 50)), axis=1)
    fig = regret_explorer({(s, m): runs * s for s in (1, 2) for m in ("A", "B")}, points=10, active=2)
    assert len(fig.data) == 4 and len(fig.layout.sliders[0].steps) == 2
    t = np.unique(np.geomspace(1, 50, 10).astype(int))
    for trace, s in zip(fig.data[::2], (1, 2)):   # runs * s: mean regret s * t at round t
        np.testing.assert_allclose(trace.x, t)
        np.testing.assert_allclose(trace.y, s * t)
    assert [t.name for t in fig.data] == ["A (3 seeds)", "B (3 seeds)"] * 2
    assert [t.visible for t in fig.data] == [False, False, True, True] and fig.layout.sliders[0].active == 1
    assert [s.label for s in fig.layout.sliders[0].steps] == ["1", "2"]
    assert fig.layout.xaxis.type == "log" and fig.layout.yaxis.title.text == "mean cumulative regret"
    with pytest.raises(ValueError, match=r"\(2, 'B'\)"):
        regret_explorer({(1, "A"): runs, (1, "B"): runs, (2, "A"): runs})
    sens = pd.DataFrame([{"tie": t, "scale": c, "method": m, "share": s, "lo": s - 0.1, "hi": s + 0.05}
                         for t in ("mean", "index") for c in (0.1, 1.0)
                         for m, s in (("causal_ucb", 0.2 * c), ("ucb", 0.4 + 0.1 * (t == "index")))])
    fig = sensitivity_explorer(sens, labels={"causal_ucb": "Algorithm 1"}, active=1.0)
    assert fig.layout.sliders[0].active == 1 and len(fig.data) == 4
    assert [t.name for t in fig.data] == ["Algorithm 1", "ucb"] * 2
    assert [list(t.x) for t in fig.data] == [["mean", "index"]] * 4
    np.testing.assert_allclose(fig.data[0].y, [0.02, 0.02])    # scale 0.1, Algorithm 1
    np.testing.assert_allclose(fig.data[2].y, [0.2, 0.2])      # scale 1.0
    np.testing.assert_allclose(fig.data[3].y, [0.4, 0.5])      # ucb, by tie rule
    np.testing.assert_allclose(fig.data[3].error_y.array, [0.05, 0.05])
    np.testing.assert_allclose(fig.data[3].error_y.arrayminus, [0.1, 0.1])
    assert [s.label for s in fig.layout.sliders[0].steps] == ["0.1", "1"]
    assert fig.layout.yaxis.range == pytest.approx((0, 1.05 * 0.55)) and fig.layout.barmode == "group"
    with pytest.raises(ValueError, match="'hi'"):
        sensitivity_explorer(sens.drop(columns="hi"))
