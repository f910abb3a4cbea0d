"""Tests of the book's figures (``companion.book.plotting`` and its modules).

Each public figure function draws small made-up inputs, and the test reads back what it
shows: the data of its lines and bars, its labels, titles and legend entries. The figures of ``plotting.racing`` (``draw_track``, ``film``),
``plotting.study`` and ``plotting.interactive`` have their tests in test_racing.py,
test_study.py and test_interactive.py; :func:`test_every_figure_function_has_a_test`
checks that every public function of the plotting modules is called by some test.
"""

import importlib
import inspect
import math
import pkgutil
import re
from pathlib import Path
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402

import companion.book.plotting as plotting  # noqa: E402
from companion.bandit.model import example1, run_policy  # noqa: E402
from companion.book.plotting import basis as pbasis  # noqa: E402
from companion.book.plotting import racing as pracing  # noqa: E402
from companion.book.plotting import transfer as ptransfer  # noqa: E402
from companion.ucb import CausalUCB  # noqa: E402
from standins import synthetic_result  # noqa: E402

TESTS = Path(__file__).resolve().parent


def legend(ax) -> list[str]:
    """The entries of ``ax``'s legend."""
    return [t.get_text() for t in ax.get_legend().get_texts()]


def segments(collection) -> np.ndarray:
    """The (x0, y0, x1, y1) of each segment of a LineCollection (vlines, hlines)."""
    return np.array([np.ravel(seg) for seg in collection.get_segments()])


def line_collections(ax) -> list:
    """The vlines and hlines of ``ax``, in the order drawn."""
    return [c for c in ax.collections if isinstance(c, matplotlib.collections.LineCollection)]


def artists(ax) -> int:
    """How many things ``ax`` shows: lines, collections, patches, images, texts."""
    return len(ax.lines) + len(ax.collections) + len(ax.patches) + len(ax.images) + len(ax.texts)


READABLE_PT = 8.0
"""the smallest text a figure may show: the book's figures are printed at about their size"""


@pytest.fixture(autouse=True)
def _close_figures():
    """After each test, every figure it drew is read for text too small to read (a tick
    label, a legend entry or an annotation that a figure function shrank), then closed."""
    plotting.use_style()
    yield
    small = []
    for num in plt.get_fignums():
        fig = plt.figure(num)
        for text in fig.findobj(matplotlib.text.Text):
            if text.get_visible() and text.get_text().strip() and text.get_fontsize() < READABLE_PT:
                small.append(f"{text.get_text()[:30]!r} at {text.get_fontsize():.1f} pt")
    plt.close("all")
    assert not small, "text too small to read: " + "; ".join(small[:10])


# ---- companion.book.plotting: style, bands, graphs, the bandit chapters -----------------------

def test_mean_band_returns_the_mean_and_checks_shapes():
    fig, ax = plt.subplots()
    runs = np.vstack([np.arange(5.0), np.arange(5.0) + 2])
    mean = plotting.mean_band(ax, np.arange(5), runs, label="runs")
    np.testing.assert_allclose(mean, np.arange(5.0) + 1)
    assert len(ax.lines) == 1 and len(ax.collections) == 1
    np.testing.assert_allclose(ax.lines[0].get_xdata(), np.arange(5))
    np.testing.assert_allclose(ax.lines[0].get_ydata(), mean)
    assert ax.lines[0].get_label() == "runs"
    # the band: mean +- z * sd / sqrt(n), here sd = sqrt(2), n = 2, so half = 1.96
    band = ax.collections[0].get_paths()[0].vertices
    assert band[:, 1].min() == pytest.approx(1 - 1.959964, abs=1e-5)
    assert band[:, 1].max() == pytest.approx(5 + 1.959964, abs=1e-5)
    with pytest.raises(ValueError, match="3 points"):
        plotting.mean_band(ax, np.arange(3), runs)


def test_draw_causal_graph_and_the_paper_graphs():
    fig, ax = plt.subplots()
    plotting.draw_causal_graph(ax, {"U": (0, 1), "a": (1, 0)}, [("U", "a")], hidden=["U"], title="g")
    assert len(ax.patches) == 3 and len(ax.texts) == 2   # two nodes, one arrow; two labels
    assert [t.get_text() for t in ax.texts] == ["U", "a"] and ax.get_title() == "g"
    circles = [p for p in ax.patches if isinstance(p, matplotlib.patches.Circle)]
    assert [tuple(c.center) for c in circles] == [(0, 1), (1, 0)]
    assert [c.get_facecolor()[:3] for c in circles] == [(0.75,) * 3, (1.0,) * 3]   # U hidden: grey
    fig = plotting.paper_causal_graphs()
    assert len(fig.axes) == 3 and all(artists(ax) > 0 for ax in fig.axes)
    assert [ax.get_title()[:3] for ax in fig.axes] == ["(a)", "(b)", "(c)"]
    assert [sorted(t.get_text() for t in ax.texts) for ax in fig.axes] == [
        ["U", "V", "a", "s"], ["$R_V$", "$R_\\mu$", "$\\mu$", "V"], ["U", "V", "a", "s"]]
    arrows = [len([p for p in ax.patches if isinstance(p, matplotlib.patches.FancyArrowPatch)]) for ax in fig.axes]
    assert arrows == [4, 3, 3]   # (c): the learner's policy has no arrow from U


def test_plot_observed_vs_interventional():
    fig, ax = plt.subplots()
    model = example1()
    plotting.plot_observed_vs_interventional(ax, model)
    assert len(ax.patches) == 4 and ax.get_legend() is not None
    heights = [b.get_height() for b in ax.patches]
    np.testing.assert_allclose(heights[:2], model.observational_means())
    np.testing.assert_allclose(heights[2:], model.interventional_means())
    assert [round(b.get_x() + b.get_width() / 2, 2) for b in ax.patches] == [-0.18, 0.82, 0.18, 1.18]
    assert legend(ax) == ["observed $E[r\\mid a]$", "interventional $E[r\\mid do(a)]$"]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["a=0", "a=1"] and ax.get_ylabel() == "mean reward"
    assert [t.get_text() for t in ax.texts] == [f"{v:.3g}" for v in heights]    # each bar's value on it
    assert ax.get_ylim()[1] > max(heights)


def test_plot_bounds_marks_a_true_value_outside():
    fig, ax = plt.subplots()
    truth = np.array([1.0, 5.0])
    plotting.plot_bounds(ax, {"wide": (np.zeros(2), np.full(2, 10.0)), "narrow": (np.zeros(2), np.full(2, 2.0))},
                         truth, observed=np.array([2.0, 3.0]))
    crosses = [c for c in ax.collections if c.get_label() == "true value outside"]
    assert len(crosses) == 1 and len(crosses[0].get_offsets()) == 1   # 5 > 2 for arm 1 only
    np.testing.assert_allclose(crosses[0].get_offsets(), [[1.2, 5.0]])   # on the narrow interval of arm 1
    wide, narrow, truth_lines = line_collections(ax)
    np.testing.assert_allclose(segments(wide), [[-0.2, 0, -0.2, 10], [0.8, 0, 0.8, 10]])
    np.testing.assert_allclose(segments(narrow), [[0.2, 0, 0.2, 2], [1.2, 0, 1.2, 2]])
    np.testing.assert_allclose(segments(truth_lines)[:, [1, 3]], [[1, 1], [5, 5]])
    observed = [c for c in ax.collections if c.get_label() == "observed mean"][0]
    np.testing.assert_allclose(observed.get_offsets(), [[0, 2.0], [1, 3.0]])
    assert legend(ax) == ["wide", "narrow", "true value outside", "true effect", "observed mean"]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["$\\mu_0$", "$\\mu_1$"]


def test_example1_bounds_figure_names_the_assumption():
    fig = plotting.example1_bounds_figure(accuracy=0.6)
    ax = fig.axes[0]
    assert ax.get_title() == "P(U=0) = 0.50, expert accuracy 0.60: the assumption of (4) fails"
    assert ax.get_ylim() == pytest.approx((0.7, 11.3)) and ax.get_ylabel() == "reward"
    model = example1(0.5, 0.6)
    for j, expert_optimal in enumerate((False, True)):   # bound (3), then bound (4)
        lo, hi = model.causal_bounds(1.0, 11.0, expert_optimal=expert_optimal)
        got = segments(line_collections(ax)[j])
        np.testing.assert_allclose(got[:, 1], lo)
        np.testing.assert_allclose(got[:, 3], hi)
    assert legend(ax)[:2] == ["bound (3)", "bound (4)"]
    assert "holds" in plotting.example1_bounds_figure().axes[0].get_title()


def test_plot_regret_and_its_spread():
    rng = np.random.default_rng(0)
    curves = {"A": np.cumsum(rng.random((6, 30)), axis=1), "B": np.cumsum(rng.random((6, 30)), axis=1)}
    fig, (top, bottom) = plt.subplots(2, 1)
    plotting.plot_regret(top, curves, {"A": "tab:orange"})
    plotting.plot_regret_spread(bottom, curves, {"A": "tab:orange"})
    assert len(top.lines) == 2 and top.get_legend() is not None
    for line, name in zip(top.lines, "AB"):
        np.testing.assert_allclose(line.get_xdata(), np.arange(1, 31))
        np.testing.assert_allclose(line.get_ydata(), curves[name].mean(axis=0))
    assert legend(top) == ["A (6 seeds)", "B (6 seeds)"] and top.lines[0].get_color() == "tab:orange"
    assert top.get_xlabel() == "round $t$" and top.get_ylabel() == "cumulative regret"
    assert len(bottom.lines) == 6 and len(bottom.collections) == 2 and bottom.get_legend() is not None
    median = bottom.lines[0].get_ydata()
    np.testing.assert_allclose(median, np.median(curves["A"], axis=0))
    np.testing.assert_allclose(bottom.lines[1].get_ydata(), np.quantile(curves["A"], 0.95, axis=0))
    np.testing.assert_allclose(bottom.lines[2].get_ydata(), np.quantile(curves["A"], 0.05, axis=0))
    assert legend(bottom) == ["A, median", "A, 5% to 95% of runs", "B, median", "B, 5% to 95% of runs"]


def test_plot_cap_trace_draws_the_capped_index_under_the_cap():
    model = example1()
    lower, upper = np.array([5.5, 2.35]), np.array([6.85, 6.85])
    _, trace = run_policy(model, CausalUCB(2, lower, upper, seed=0, scale=144.0), 200, seed=0, trace=True)
    fig, ax = plt.subplots()
    plotting.plot_cap_trace(ax, trace, upper, arm=0, label="arm 0")
    capped, index, cap = ax.lines[0], ax.lines[1], ax.lines[2]
    assert capped.get_linewidth() > 2 * cap.get_linewidth()          # visible around the cap line
    assert capped.get_zorder() < cap.get_zorder() < index.get_zorder()   # the band under both lines
    assert ax.get_legend() is not None and ax.get_xscale() == "log"
    ok = np.isfinite(trace["index"][:, 0])
    np.testing.assert_allclose(index.get_ydata(), trace["index"][ok, 0])
    np.testing.assert_allclose(capped.get_ydata(), trace["capped_index"][ok, 0])
    np.testing.assert_allclose(index.get_xdata(), np.arange(1, 201)[ok])
    assert np.all(capped.get_ydata() <= upper[0] + 1e-12) and list(cap.get_ydata()) == [upper[0]] * 2
    assert ax.get_title() == "arm 0" and legend(ax) == [
        "$\\min\\{H_0, h_0\\}$ (capped index)", "$H_0$ (UCB index)", "$h_0$ (causal cap)"]


# ---- companion.book.plotting.basis ------------------------------------------------------------

def _clustering():
    rng = np.random.default_rng(1)
    labels = np.repeat([0, 1], 10)
    return SimpleNamespace(labels=labels, k=2, explained=np.array([0.5, 0.3, 0.1, 0.05, 0.05]), n_components=2,
                           scores=rng.standard_normal((20, 2)) + labels[:, None], silhouette={2: 0.6, 3: 0.4, 4: 0.3})


def test_plot_explained_variance():
    fig, axes = plt.subplots(1, 2)
    c = _clustering()
    pbasis.plot_explained_variance(axes, c, n=4)
    assert all(artists(ax) > 0 and ax.get_legend() is not None for ax in axes)
    np.testing.assert_allclose([b.get_height() for b in axes[0].patches], c.explained[:4])   # the first n
    np.testing.assert_allclose(axes[0].lines[0].get_ydata(), [0.5, 0.8, 0.9, 0.95])       # cumulative
    assert list(axes[0].lines[2].get_xdata()) == [2.5, 2.5]                                # kept: 2
    assert legend(axes[0]) == ["cumulative", "kept: 2 components", "explained variance ratio"]
    np.testing.assert_allclose(axes[1].lines[0].get_xydata(), [[2, 0.6], [3, 0.4], [4, 0.3]])
    np.testing.assert_allclose(axes[1].lines[1].get_xydata(), [[2, 0.6]])
    assert legend(axes[1]) == ["chosen K = 2"] and axes[1].get_ylabel() == "mean silhouette"


def test_plot_clusters_with_and_without_the_hidden_context():
    c = _clustering()
    for hidden in (None, np.tile([0, 1], 10)):
        fig, ax = plt.subplots()
        pbasis.plot_clusters(ax, c, hidden)
        assert len(ax.collections) == (2 if hidden is None else 4)
        shown = np.concatenate([coll.get_offsets() for coll in ax.collections])
        assert sorted(map(tuple, shown)) == sorted(map(tuple, c.scores))   # every record once
        if hidden is None:
            assert legend(ax) == ["cluster 0 ($\\mu_0$)", "cluster 1 ($\\mu_1$)"]
            np.testing.assert_allclose(ax.collections[1].get_offsets(), c.scores[c.labels == 1])
        else:
            assert legend(ax)[1] == "cluster 0 ($\\mu_0$), U = 1"
            np.testing.assert_allclose(ax.collections[1].get_offsets(), c.scores[(c.labels == 0) & (hidden == 1)])
        assert (ax.get_xlabel(), ax.get_ylabel()) == ("PC 1", "PC 2")


def test_plot_table2():
    k = 2
    t = SimpleNamespace(p=np.array([0.7, 0.3]), lower=np.array([-1.0, -2.0]), upper=np.array([0.4, 0.4]),
                        lower3=np.array([-1.0, -2.0]), upper3=np.array([0.6, 0.9]),
                        empirical_mean=np.array([0.48, 0.24]), true_value=np.array([-0.1, 0.2]),
                        true_value_se=np.array([0.02, 0.01]), expert_value=np.array([-0.12, 0.22]),
                        expert_value_se=np.array([0.02, 0.01]))
    fig, ax = plt.subplots()
    pbasis.plot_table2(ax, t)
    assert len(ax.get_xticks()) == k and artists(ax) > 0 and ax.get_legend() is not None
    for j in range(k):   # per arm: the interval of eq. (3), of eq. (4), the observed mean, in order
        (eq3,) = [ln for ln in ax.lines if list(ln.get_xdata()) == [j - 0.3] * 2]
        (eq4,) = [ln for ln in ax.lines if list(ln.get_xdata()) == [j - 0.15] * 2]
        (data,) = [ln for ln in ax.lines if list(ln.get_xdata()) == [j]]
        assert list(eq3.get_ydata()) == [t.lower3[j], t.upper3[j]]
        assert list(eq4.get_ydata()) == [t.lower[j], t.upper[j]]
        assert list(data.get_ydata()) == [t.empirical_mean[j]]
    clone = [c for c in ax.containers if c.get_label().startswith("$E[V \\mid do(\\mu_k)]$, clone")][0]
    assert list(clone.lines[0].get_xydata()[0]) == [0.15, t.true_value[0]]
    assert legend(ax) == ["$[l_k, h_k]$, eq. (3)", "$[l_k, h_k]$, eq. (4)", "$E[V \\mid \\mu_k]$, data",
                          "$E[V \\mid do(\\mu_k)]$, clone $\\pm$ 2 SE", "$E[V \\mid do(\\mu_k)]$, expert $\\pm$ 2 SE"]
    assert ax.get_title() == "Theorem 1's intervals in full"
    lo, hi = ax.get_ylim()
    assert lo <= t.lower3.min() and hi >= t.upper3.max()
    fig, ax = plt.subplots()
    pbasis.plot_table2(ax, t, zoom=True, legend=False)
    lo, hi = ax.get_ylim()
    assert -1.0 < lo < -0.12 and 0.48 < hi < 0.6 and ax.get_legend() is None   # the lower bounds run off it
    assert (lo, hi) == pytest.approx((-0.12 - 0.06, 0.48 + 0.06))   # the means and caps, padded by 10%
    assert ax.get_title() == "zoomed on the means and caps"


# ---- companion.book.plotting.racing -----------------------------------------------------------

class _Uniform:
    """A stand-in SB3 policy: the uniform distribution over the five actions."""

    def get_distribution(self, obs):
        probs = torch.full((obs.shape[0], 5), 0.2)
        return SimpleNamespace(distribution=torch.distributions.Categorical(probs=probs))


def test_plot_learning_curves_marks_the_chosen_run():
    rng = np.random.default_rng(2)
    curve = lambda: np.column_stack([np.arange(40) * 10, rng.standard_normal(40), np.zeros(40)])  # noqa: E731
    bundle = SimpleNamespace(run_curves={0: [curve(), curve()], 1: [curve()]}, chosen={0: 1, 1: 0},
                             runs={0: [{"seed": 0}, {"seed": 1}], 1: [{"seed": 0}]})
    fig, ax = plt.subplots()
    pracing.plot_learning_curves(ax, bundle, window=5)
    widths = sorted(line.get_linewidth() for line in ax.lines)
    assert len(ax.lines) == 3 and widths[0] < widths[-1] and ax.get_legend() is not None
    chosen = ax.lines[1]   # track 0's run 1
    c = bundle.run_curves[0][1]
    np.testing.assert_allclose(chosen.get_xdata(), c[4:, 0])                        # from the first full window
    np.testing.assert_allclose(chosen.get_ydata(), [c[i - 4:i + 1, 1].mean() for i in range(4, 40)])
    assert chosen.get_linewidth() == 1.8 and ax.lines[0].get_linewidth() == 0.7
    assert legend(ax)[1].startswith("expert U=0") and legend(ax)[1].endswith("seed 1")
    assert legend(ax)[0] == "other runs, U=0" and ax.get_ylabel() == "episode return V (mean of 5)"


def test_draw_driven_has_a_legend_on_each_track():
    fig, axes = plt.subplots(1, 2)
    pracing.draw_driven(axes, {"uniform": _Uniform(), "also uniform": _Uniform()}, episodes=1)
    assert all(artists(ax) > 0 and ax.get_legend() is not None for ax in axes)
    assert [ax.get_title() for ax in axes] == [f"U={u}: {pracing.TRACK_NAMES[u]} track" for u in (0, 1)]
    assert all(legend(ax) == ["uniform", "also uniform"] for ax in axes)
    assert [h.get_color() for h in axes[0].get_legend().legend_handles] == ["C0", "C1"]


def test_draw_drivers_titles_each_panel_by_driver_and_track():
    from companion.racing import drivers, env as racing

    fig, axes = plt.subplots(2, 2)
    pracing.draw_drivers(axes, {"straight driver": drivers.straight_driver,
                                "careful driver": drivers.curve_driver}, [0], racing.make(), tick=10)
    titles = [ax.get_title() for row in axes for ax in row]
    assert titles[0].startswith("straight driver, U = 0") and titles[3].startswith("careful driver, U = 1")
    for title in titles:   # "finished n of 1, s steps"
        n, of, steps = (int(x) for x in re.findall(r"finished (\d+) of (\d+), (\d+) steps", title)[0])
        assert of == 1 and n in (0, 1) and steps > 0
    # the dots every 10 steps: the fast driver's fewer than the careful one's on the straight track
    dots = [len(ax.lines[-1].get_xdata()) for ax in axes[0]]
    assert dots[0] < dots[1], dots


def test_draw_track_draws_the_walls_the_path_and_the_rays():
    from companion.racing import env as racing

    fig, ax = plt.subplots()
    path = np.array([[0.0, 0.0], [0.1, 0.5], [0.2, 1.0]])
    pracing.draw_track(ax, 1, [path], pose=(0.2, 1.0, 0.0, 0.5), sensors=(1.0, 0.5, 0.25), color="tab:orange",
                       title="curved")
    t = pracing.TRACKS[1]
    centre, left, right, start, finish, drawn = ax.lines[:6]
    np.testing.assert_allclose(centre.get_xydata(), t.centre)
    np.testing.assert_allclose(left.get_xydata(), t.left)
    np.testing.assert_allclose(right.get_xydata(), t.right)
    np.testing.assert_allclose(finish.get_xydata(), t.finish)
    np.testing.assert_allclose(drawn.get_xydata(), path)
    assert drawn.get_color() == "tab:orange" and finish.get_color() == "tab:green"
    rays = ax.lines[6:]   # per ray: its full range (dotted), the reading (solid), a dot where it hits
    assert len(rays) == 2 + 3 + 3
    straight_ahead = rays[3]   # the middle ray, reading 0.5: heading 0 points up (+y)
    np.testing.assert_allclose(straight_ahead.get_xydata(), [[0.2, 1.0], [0.2, 1.0 + 0.5 * racing.RAY_RANGE]],
                               atol=1e-12)
    np.testing.assert_allclose(rays[4].get_xydata(), [[0.2, 1.0 + 0.5 * racing.RAY_RANGE]], atol=1e-12)
    car = ax.patches[0].get_xy()[:4]
    np.testing.assert_allclose(car.mean(axis=0), [0.2, 1.0], atol=1e-12)   # centred on the car
    assert ax.get_title() == "curved"


def test_film_shows_the_path_up_to_each_step():
    from companion.racing import drivers

    fig, axes = plt.subplots(1, 3)
    steps = pracing.film(axes, drivers.curve_driver, seed=0, context=0)
    assert steps[0] == 0 and list(steps) == sorted(steps) and [ax.get_title() for ax in axes] == [
        f"step {t}" for t in steps]
    paths = [ax.lines[5].get_xydata() for ax in axes]   # after the centre, two walls, the start and the finish
    assert [len(p) for p in paths] == [t + 1 for t in steps]   # one position per step, the start included
    np.testing.assert_allclose(paths[1], paths[2][:len(paths[1])])   # the same episode, further on


def test_use_style_and_show():
    plt.rcParams["axes.grid"] = False
    plotting.use_style()
    assert plt.rcParams["axes.grid"] is True and plt.rcParams["font.size"] == 10
    assert plt.rcParams["legend.frameon"] is False and tuple(plt.rcParams["figure.figsize"]) == (6.4, 3.6)
    from companion.book.plotting.interactive import show, slider_figure
    import plotly.graph_objects as go

    html = show(slider_figure({"a": [(go.Scatter(x=[0, 1], y=[7, 8], name="the line"), 1, 1)]}, label="x"),
                height=321).data
    assert '"name":"the line"' in html and "321px" in html and "<script src" not in html


# ---- companion.book.plotting.transfer ---------------------------------------------------------

def test_plot_transfer_and_plot_arm_choice():
    result = synthetic_result()
    for stacked in (False, True):
        fig = ptransfer.plot_transfer(result, stacked=stacked)
        # one legend for both panels (the same lines), and the start labels outside the data
        assert len(fig.axes) == 2 and [ax.get_legend() is not None for ax in fig.axes] == [False, True]
        labels = [t for t in fig.axes[1].texts if "at start" in t.get_text()]
        assert len(labels) == len(result.basis_values) and all(t.xy[0] > 1 for t in labels)
        assert (fig.get_figwidth() <= 7) == stacked   # stacked: the width of the book's column
        # the output-policy panel draws each method's mean evaluation curve, in its colour and name
        right = fig.axes[1]
        for m in ptransfer.METHODS:
            (line,) = [ln for ln in right.lines if ln.get_label() == ptransfer.LABELS[m]]
            assert np.allclose(line.get_xdata(), result.eval_at)
            assert np.allclose(line.get_ydata(), result.runs[m]["evals"].mean(axis=0))
            assert line.get_color() == ptransfer.COLORS[m]
        oracle = [ln for ln in right.lines if ln.get_label() == "oracle $\\pi^*$"][0]
        assert list(oracle.get_ydata()) == [result.oracle_value] * 2
        lo, hi = right.get_ylim()   # every method's curve and every reference line in range
        assert lo <= min(result.basis_values.min(), *(r["evals"].mean(axis=0).min() for r in result.runs.values()))
        assert hi >= max(result.oracle_value, *(r["evals"].mean(axis=0).max() for r in result.runs.values()))
    fig = ptransfer.plot_arm_choice(result)
    assert artists(fig.axes[0]) > 0 and fig.axes[0].get_ylim()[1] <= 1.1
    ax = fig.axes[0]
    from companion.racing.results import smooth

    for line, m in zip(ax.lines, ("causal_ucb", "ucb")):
        on_best = smooth((result.runs[m]["arms"] == result.best_arm).astype(float), result.window)
        np.testing.assert_allclose(line.get_ydata(), on_best.mean(axis=0))
    np.testing.assert_allclose(ax.lines[0].get_ydata(), 1.0)   # made up: causal_ucb always on arm 1
    assert ax.get_ylim() == (0, 1.05) and ax.get_ylabel() == "share on $\\mu_1$ (best)"
    assert legend(ax) == [ptransfer.LABELS["causal_ucb"], ptransfer.LABELS["ucb"]]


def test_plot_search():
    curves = {"a": np.array([[0.1, 0.2, 0.3], [0.2, 0.3, 0.4]]), "b": np.array([[0.0, 0.1, 0.1]])}
    fig = ptransfer.plot_search(pd.DataFrame({"start": [0.1, 0.1]}, index=["a", "b"]), curves, 10, 0.5)
    ax = fig.axes[0]
    assert len(ax.lines) == 4 and ax.get_legend() is not None
    np.testing.assert_allclose(ax.lines[0].get_xydata(), [[10, 0.15], [20, 0.25], [30, 0.35]])
    np.testing.assert_allclose(ax.lines[1].get_xydata(), [[10, 0.0], [20, 0.1], [30, 0.1]])
    assert list(ax.lines[2].get_ydata()) == [0.1] * 2 and list(ax.lines[3].get_ydata()) == [0.5] * 2
    assert legend(ax) == ["a", "b", "best basis policy at start", "oracle $\\pi^*$"]
    assert ax.get_ylabel() == "mixed value" and ax.get_xlabel().startswith("episodes of fine-tuning")


def test_plot_sensitivity_has_a_legend_on_each_panel():
    sens = pd.DataFrame([{"tie": t, "scale": c, "method": m, "share": s, "lo": s - 0.1, "hi": s + 0.05}
                         for t in ("mean", "index") for c in (0.1, 1.0)
                         for m, s in (("causal_ucb", 0.2 * c), ("ucb", 0.3 + (t == "index")))])
    fig = ptransfer.plot_sensitivity(sens)
    assert len(fig.axes) == 2
    for ax, tie in zip(fig.axes, ("mean", "index")):
        assert ax.get_legend() is not None and ax.get_xlabel() == "exploration scale c" and artists(ax) > 0
        assert ax.get_title() == f"ties: {tie}" and ax.get_xscale() == "log"
        assert legend(ax) == [ptransfer.LABELS["causal_ucb"], ptransfer.LABELS["ucb"]]
        causal, ucb = ax.containers
        np.testing.assert_allclose(np.asarray(causal.lines[0].get_xydata(), float), [[0.1, 0.02], [1.0, 0.2]])
        np.testing.assert_allclose(np.asarray(ucb.lines[0].get_ydata(), float), [0.3 + (tie == "index")] * 2)
        bars = segments(causal.lines[2][0])   # the error bars: from lo to hi
        np.testing.assert_allclose(bars[:, [1, 3]], [[0.02 - 0.1, 0.02 + 0.05], [0.1, 0.25]])
    assert fig.axes[0].get_ylabel() == "share of episodes on the worse arm"


def test_plot_oracle():
    candidates = pd.DataFrame({"curve": [[(0, 0.0), (100, 0.3)], [(0, 0.1), (100, 0.2)]], "chosen": [True, False]},
                              index=["from scratch", "from mu_1"])
    fig = ptransfer.plot_oracle(candidates, online_steps=50, basis_values=[0.0, 0.2])
    ax = fig.axes[0]
    assert len([line for line in ax.lines if line.get_marker() == "o"]) == 2 and ax.get_legend() is not None
    np.testing.assert_allclose(ax.lines[0].get_xydata(), [[0, 0.0], [100, 0.3]])
    np.testing.assert_allclose(ax.lines[1].get_xydata(), [[0, 0.1], [100, 0.2]])
    assert [list(ln.get_ydata()) for ln in ax.lines[2:4]] == [[0.0] * 2, [0.2] * 2]   # the start values
    assert list(ax.lines[4].get_xdata()) == [50, 50]
    assert legend(ax) == ["PPO from scratch (chosen)", "PPO from mu_1", "steps of one transfer trial"]
    assert [t.get_text() for t in ax.texts] == ["$\\mu_0$ at start", "$\\mu_1$ at start"]


def test_plot_deferred():
    rng = np.random.default_rng(3)
    E, w = 100, 10
    d = {"window": w, "episodes": E, "headline": 30, "cap_binds_until": 60,
         **{m: {"window_share": rng.random((4, E // w)), "cumulative": rng.random((4, E))} for m in ("causal_ucb", "ucb")}}
    fig = ptransfer.plot_deferred(d)
    assert len(fig.axes) == 2 and all(ax.get_legend() is not None and artists(ax) > 0 for ax in fig.axes)
    top, bottom = fig.axes
    np.testing.assert_allclose(top.lines[0].get_xdata(), np.arange(5, 100, 10))   # each window's middle
    np.testing.assert_allclose(top.lines[0].get_ydata(), d["causal_ucb"]["window_share"].mean(axis=0))
    np.testing.assert_allclose(bottom.lines[1].get_ydata(), d["ucb"]["cumulative"].mean(axis=0))
    assert [list(ln.get_xdata()) for ln in bottom.lines[2:]] == [[30, 30], [60, 60]]
    assert legend(bottom)[2:] == ["headline horizon (30)", "cap binds until about 60"]
    assert top.get_ylabel() == "share on a worse arm, per 10 episodes" and bottom.get_xscale() == "log"


# ---- companion.book.plotting.headroom and .study: the maps of "When do the bounds help?" --------

def _cells():
    """Two values of P(U = 0), each with both measures; the trap (the arm that looks best is
    not the best) at 0.7 only."""
    cells = []
    for p, greedy, trap in ((0.5, 1, False), (0.7, 0, True)):
        for measure, est in (("worse_share", -0.2 * p), ("regret", -p)):
            cells.append({"p_context": p, "measure": measure, "estimate": est, "lo": est - 0.1, "hi": est + 0.05,
                          "empirical_mean": [0.5 * p, 0.3], "true_value": [-0.1, 0.2 + p], "h": 0.6 + p,
                          "greedy_arm": greedy, "best_arm": 1, "trap": trap, "meaning": f"{measure} gain"})
    return cells


def test_plot_racing_table_and_gain():
    from companion.book.plotting import headroom

    fig, ax = plt.subplots()
    headroom.plot_racing_table(ax, _cells())
    h, looks, same, best = ax.lines
    np.testing.assert_allclose(h.get_xydata(), [[0.5, 1.1], [0.7, 1.3]])
    np.testing.assert_allclose(looks.get_ydata(), [0.3, 0.35])     # arm 1 at 0.5, arm 0 at 0.7
    np.testing.assert_allclose(same.get_ydata(), [0.7, -0.1])
    np.testing.assert_allclose(best.get_ydata(), [0.7, 0.9])
    assert len(ax.patches) == 1 and ax.patches[0].get_x() == pytest.approx(0.68)   # the trap's band
    assert ax.get_title() == "Table 2 across P(U = 0) (grey: trap)" and len(legend(ax)) == 4
    fig, ax = plt.subplots()
    headroom.plot_racing_gain(ax, _cells(), "regret")
    (bars,) = ax.containers
    np.testing.assert_allclose(bars.lines[0].get_xydata(), [[0.5, -0.5], [0.7, -0.7]])
    np.testing.assert_allclose(segments(bars.lines[2][0])[:, [1, 3]], [[-0.6, -0.45], [-0.8, -0.65]])
    assert ax.get_ylabel() == "regret gain" and list(ax.lines[0].get_ydata()) == [0, 0]
    fig = headroom.racing_map_figure(_cells())
    assert [ax.get_ylabel() for ax in fig.axes] == ["value", "share on a worse arm, Alg. 1 - UCB",
                                                    "regret, Alg. 1 - UCB"]
    np.testing.assert_allclose(fig.axes[1].containers[0].lines[0].get_ydata(), [-0.1, -0.14])


def test_plot_references_and_ppo_curves():
    from companion.book.plotting import headroom

    fig, ax = plt.subplots()
    refs = {"a": {"value": 0.2, "lo": 0.1, "hi": 0.3}, "h": {"value": 0.4, "lo": math.nan, "hi": math.nan},
            "expert": {"value": 0.5, "lo": 0.45, "hi": 0.55}}
    headroom.plot_references(ax, refs, best_basis=0.15, line="a", outside=["expert"])
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert labels == ["a", "h", "expert (outside the class)"] and list(ax.get_yticks()) == [2, 1, 0]   # top down
    points = [ln for ln in ax.lines if len(ln.get_xdata()) == 1]
    assert [(ln.get_xdata()[0], ln.get_ydata()[0], ln.get_marker()) for ln in points] == [
        (0.2, 2, "D"), (0.4, 1, "o"), (0.5, 0, "s")]                     # the line bold, outside grey
    intervals = [ln.get_xdata().tolist() for ln in ax.lines if len(ln.get_xdata()) == 2 and ln.get_linestyle() == "-"]
    assert intervals == [[0.1, 0.3], [0.45, 0.55]]                      # h has none
    assert legend(ax) == ["best basis policy"] and ax.get_title() == "References (95% intervals)"
    assert [t.get_color() for t in ax.get_yticklabels()] == ["black", "black", "0.45"]
    fig, ax = plt.subplots()
    headroom.plot_ppo_curves(ax, {"ppo": [(0, 0.1), (100, 0.2)], "more": [(0, 0.0), (50, 0.3)]}, {"halfway": 0.25})
    np.testing.assert_allclose(ax.lines[0].get_xydata(), [[0, 0.1], [100, 0.2]])
    np.testing.assert_allclose(ax.lines[1].get_xydata(), [[0, 0.0], [50, 0.3]])
    assert list(ax.lines[2].get_ydata()) == [0.25, 0.25] and legend(ax) == ["ppo", "more", "halfway"]
    assert ax.get_xlabel() == "PPO environment steps"


def _map_rows():
    return [{"panel": "p", "scale": s, "tie": t, "estimate": e, "lo": e / 2, "hi": e * 2,
             "cap_matters": s == 1.0 and t == "mean", "assumption_holds": t != "index"}
            for (s, t), e in zip([(1.0, "mean"), (1.0, "index"), (144.0, "mean"), (144.0, "index")],
                                 [0.25, 1.0, 2.0, 20.0])]


def test_plot_map_panel_and_map_figure():
    from companion.book.plotting import study as pstudy

    fig, ax = plt.subplots()
    pstudy.plot_map_panel(ax, _map_rows(), "scale", "tie")
    grid = ax.images[0].get_array()
    # rows: ties sorted (index, mean); columns: scales (1, 144); a ratio beyond 8 drawn at 8
    np.testing.assert_allclose(grid, [[1.0, 8.0], [0.25, 2.0]])
    texts = sorted(t.get_text() for t in ax.texts)
    assert texts == sorted(["0.25\n[0.12, 0.50]", "1.00\n[0.50, 2.00]", "2.00\n[1.00, 4.00]", "20.00\n[10.00, 40.00]"])
    assert [t.get_text() for t in ax.get_xticklabels()] == ["1", "144"]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["lower index", "higher mean"]
    outlined = [p for p in ax.patches if p.get_linewidth() == 2.4]
    assert [p.get_xy() for p in outlined] == [(-0.5, 0.5)]              # the cap matters at (1, mean)
    hatched = [p for p in ax.patches if p.get_hatch() == "//"]
    assert sorted(p.get_xy() for p in hatched) == [(-0.5, -0.5), (0.5, -0.5)]   # the index row
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("exploration scale", "tie rule")
    assert ax.get_title() == "tie rule x exploration scale"
    assert legend(ax) == ["cap acts for ≥ T/10 (derived)", "eq. (4) assumption fails"]
    fig = pstudy.map_figure(_map_rows(), {"p": ("scale", "tie")})
    assert fig.axes[0].get_title() == "tie rule against exploration scale"
    np.testing.assert_allclose(fig.axes[0].images[0].get_array(), [[1.0, 8.0], [0.25, 2.0]])
    assert fig.axes[1].get_ylabel() == "regret ratio Alg. 1 / UCB"       # its colour bar


def test_plot_intersected():
    from companion.book.plotting import study as pstudy

    rows = [{"share": q, "estimate": e, "lo": e / 2, "hi": e * 2, "pruned": pr, "prune_threshold": 0.3}
            for q, e, pr in ((0.1, 1.0, 0.0), (0.3, 0.5, 0.4), (0.5, 0.0, 1.0))]
    fig, ax = plt.subplots()
    pstudy.plot_intersected(ax, rows)
    (ratio,) = ax.containers
    np.testing.assert_allclose(ratio.lines[0].get_xydata(), [[0.1, 1.0], [0.3, 0.5], [0.5, 1e-4]])   # 0 on the floor
    floor = [ln for ln in ax.lines if ln.get_marker() == "v"][0]
    np.testing.assert_allclose(floor.get_xydata(), [[0.5, 1e-4]])
    assert [ln.get_xdata()[0] for ln in ax.lines if ln.get_linestyle() == "--"] == [0.3]
    twin = [a for a in fig.axes if a is not ax][0]
    np.testing.assert_allclose(twin.lines[0].get_ydata(), [0.0, 0.4, 1.0])
    assert twin.get_ylim() == pytest.approx((-0.02, 1.02)) and ax.get_yscale() == "log"
    assert sorted(legend(ax)) == sorted(["plain UCB", "derived pruning threshold", "runs with arm pruned (right)",
                                         "regret ratio Alg. 1 / UCB (95% interval)", "ratio below 10⁻⁴, drawn at 10⁻⁴"])


# ---- companion.book.formatting: numbers for reading ---------------------------------------------

def test_numbers_for_reading():
    from companion.book import formatting
    from companion.book.tables import pipeline as pipeline_tables

    assert [formatting.figures(v) for v in (1874.3, 6.5, -0.6999999999999993, 0.01123, 10.0, 0.0)] == \
        ["1,870", "6.5", "-0.7", "0.0112", "10", "0"]
    shown = formatting.sig(pd.DataFrame({"x": [np.float64(1 / 3), 2.0], "name": ["a", "b"]}))
    assert shown["x"].tolist() == ["0.333", "2"] and shown["name"].tolist() == ["a", "b"]
    html = formatting.wrapped(pd.DataFrame({"meaning": ["w" * 80], "v": [0.123456]})).to_html()
    assert "w" * 80 in html and "0.123" in html and "white-space: normal" in html
    assert "&lt;profile&gt;" in formatting.wrapped(pd.DataFrame({"a": ["reference-<profile>.json"]})).to_html()
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class B:
        steps: int
        runs: tuple
    frame = pipeline_tables.budgets_frame({"stage": {"ci": B(1000, (1, 2)), "full": B(100_000, (2, 4))}})
    assert frame.loc[("stage", "runs"), "full"] == "2, 4" and frame.loc[("stage", "steps"), "full"] == "100,000"


def test_a_lone_index_name_goes_into_the_header_corner():
    from IPython.core.interactiveshell import InteractiveShell

    from companion.book import formatting

    named = pd.DataFrame({"v": [1.0, 2.0]}, index=pd.Index(["a", "b"], name="quantity"))
    html = formatting.corner(named).to_html()
    assert html.count("<tr") == 3 and "<th>quantity</th>" in html   # one header row, not two
    assert formatting.corner(named).loc["a", "v"] == 1.0 and named.index.name == "quantity"
    two_names = named.rename_axis(columns="kind")
    multi = pd.DataFrame({"v": [1]}, index=pd.MultiIndex.from_tuples([("x", "y")], names=["p", "q"]))
    assert formatting.corner(two_names) is two_names and formatting.corner(multi) is multi
    assert "<thead>" in formatting.wrapped(named).to_html() and \
        formatting.wrapped(named).to_html().count("<tr") == 3
    shell = InteractiveShell.instance()
    try:
        formatting.show_frames_with_corner_names()
        shown = shell.display_formatter.format(named)[0]["text/html"]
        assert shown.count("<tr") == 3 and "quantity" in shown
    finally:
        shell.display_formatter.formatters["text/html"].pop(pd.DataFrame, None)
        InteractiveShell.clear_instance()


# ---- every public figure function is tested ----------------------------------------------

def _plotting_functions():
    modules = [plotting] + [importlib.import_module(m.name)
                            for m in pkgutil.iter_modules(plotting.__path__, "companion.book.plotting.")]
    for module in modules:
        for name, fn in inspect.getmembers(module, inspect.isfunction):
            if not name.startswith("_") and fn.__module__ == module.__name__:
                yield module.__name__, name


def test_every_figure_function_has_a_test():
    calls = "\n".join(p.read_text() for p in TESTS.glob("test_*.py"))
    functions = list(_plotting_functions())
    assert len(functions) > 20   # the plotting modules were found
    untested = [f"{m}.{n}" for m, n in functions if not re.search(rf"\b{n}\(", calls)]
    assert not untested, f"figure functions without a test: {untested}"


def test_range_frame_returns_the_table_for_reading():
    import pandas as pd

    from companion.book import formatting
    from companion.book.tables import basis as basis_tables

    frame = pd.DataFrame({"V_l": [-7.947436, 0.0], "bounds hold": [True, False]}, index=["data", "rewards"])
    out = basis_tables.range_frame(frame)
    assert out is not None and list(out["bounds hold"]) == ["yes", "no"] and out.loc["data", "Vₗ"] == "-7.95"
    assert formatting.symbol_label("h_1 eq. (3)") == "h₁, eq. (3)" and formatting.symbol_label("l_k") == "lₖ"


# ---- companion.book.plotting.draws ------------------------------------------------------------

def test_plot_claims_by_draw_scales_each_row_and_marks_every_draw():
    from companion.book.plotting import draws as pdraws

    pooled = {"draws": 3, "seeds": [0, 1, 2], "claims": {
        "final_vs_di": {"lo": -0.2, "hi": 0.6, "per_draw": [0.1, 0.2, 0.3], "within_draw": [(0.0, 0.2), (0.1, 0.3), (0.2, 0.4)]},
        "found_vs_ucb": {"lo": -40.0, "hi": -10.0, "per_draw": [-30.0, -20.0, -25.0],
              "within_draw": [(-35.0, -25.0), (-25.0, -15.0), (None, None)]}}}
    fig = pdraws.plot_claims_by_draw(pooled)
    ax = fig.axes[0]
    dots = [ln for ln in ax.lines if ln.get_marker() == "o"]
    assert len(dots) == 6                                            # one per claim and draw
    xs = np.array([ln.get_xdata()[0] for ln in dots])
    assert np.all(np.abs(xs) <= 1.0 + 1e-12)                         # each row scaled by its largest magnitude
    # row "found_vs_ucb" is scaled by 40: its draws sit at -0.75, -0.5, -0.625
    assert sorted(np.round(xs[xs < 0], 3)) == [-0.75, -0.625, -0.5]
    # each row is labelled with the claim's words, not its identifier
    assert [t.get_text() for t in ax.get_yticklabels()] == ["fewer episodes than plain UCB", "beats direct imitation"] and ax.get_legend() is not None
