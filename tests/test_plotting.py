"""Smoke tests of the book's figures (``companion.book.plotting`` and its modules).

Each public figure function draws on small synthetic inputs, without error, and leaves
artists on its axes. The figures of ``plotting.racing`` (``draw_track``, ``film``),
``plotting.study`` and ``plotting.interactive`` have their tests in test_racing.py,
test_study.py and test_interactive.py; :func:`test_every_figure_function_has_a_test`
checks that every public function of the plotting modules is called by some test.
"""

import importlib
import inspect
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
    with pytest.raises(ValueError, match="3 points"):
        plotting.mean_band(ax, np.arange(3), runs)


def test_draw_causal_graph_and_the_paper_graphs():
    fig, ax = plt.subplots()
    plotting.draw_causal_graph(ax, {"U": (0, 1), "a": (1, 0)}, [("U", "a")], hidden=["U"], title="g")
    assert len(ax.patches) == 3 and len(ax.texts) == 2   # two nodes, one arrow; two labels
    fig = plotting.paper_causal_graphs()
    assert len(fig.axes) == 3 and all(artists(ax) > 0 for ax in fig.axes)


def test_plot_observed_vs_interventional():
    fig, ax = plt.subplots()
    plotting.plot_observed_vs_interventional(ax, example1())
    assert len(ax.patches) == 4 and ax.get_legend() is not None


def test_plot_bounds_marks_a_true_value_outside():
    fig, ax = plt.subplots()
    truth = np.array([1.0, 5.0])
    plotting.plot_bounds(ax, {"wide": (np.zeros(2), np.full(2, 10.0)), "narrow": (np.zeros(2), np.full(2, 2.0))},
                         truth, observed=np.array([2.0, 3.0]))
    crosses = [c for c in ax.collections if c.get_label() == "true value outside"]
    assert len(crosses) == 1 and len(crosses[0].get_offsets()) == 1   # 5 > 2 for arm 1 only
    assert ax.get_legend() is not None


def test_example1_bounds_figure_names_the_assumption():
    fig = plotting.example1_bounds_figure(accuracy=0.6)
    assert "fails" in fig.axes[0].get_title() and artists(fig.axes[0]) > 0
    assert "holds" in plotting.example1_bounds_figure().axes[0].get_title()


def test_plot_regret_and_its_spread():
    rng = np.random.default_rng(0)
    curves = {"A": np.cumsum(rng.random((6, 30)), axis=1), "B": np.cumsum(rng.random((6, 30)), axis=1)}
    fig, (top, bottom) = plt.subplots(2, 1)
    plotting.plot_regret(top, curves, {"A": "tab:orange"})
    plotting.plot_regret_spread(bottom, curves, {"A": "tab:orange"})
    assert len(top.lines) == 2 and top.get_legend() is not None
    assert len(bottom.lines) == 6 and len(bottom.collections) == 2 and bottom.get_legend() is not None
    median = bottom.lines[0].get_ydata()
    np.testing.assert_allclose(median, np.median(curves["A"], axis=0))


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


# ---- companion.book.plotting.basis ------------------------------------------------------------

def _clustering():
    rng = np.random.default_rng(1)
    labels = np.repeat([0, 1], 10)
    return SimpleNamespace(labels=labels, k=2, explained=np.array([0.5, 0.3, 0.1, 0.05, 0.05]), n_components=2,
                           scores=rng.standard_normal((20, 2)) + labels[:, None], silhouette={2: 0.6, 3: 0.4, 4: 0.3})


def test_plot_explained_variance():
    fig, axes = plt.subplots(1, 2)
    pbasis.plot_explained_variance(axes, _clustering())
    assert all(artists(ax) > 0 and ax.get_legend() is not None for ax in axes)


def test_plot_clusters_with_and_without_the_hidden_context():
    c = _clustering()
    for hidden in (None, np.tile([0, 1], 10)):
        fig, ax = plt.subplots()
        pbasis.plot_clusters(ax, c, hidden)
        assert len(ax.collections) == (2 if hidden is None else 4)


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
    fig, ax = plt.subplots()
    pbasis.plot_table2(ax, t, zoom=True, legend=False)
    lo, hi = ax.get_ylim()
    assert -1.0 < lo < -0.12 and 0.48 < hi < 0.6 and ax.get_legend() is None   # the lower bounds run off it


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


def test_draw_driven_has_a_legend_on_each_track():
    fig, axes = plt.subplots(1, 2)
    pracing.draw_driven(axes, {"uniform": _Uniform()}, episodes=1)
    assert all(artists(ax) > 0 and ax.get_legend() is not None for ax in axes)


def test_draw_drivers_titles_each_panel_by_driver_and_track():
    from companion.racing import drivers, env as racing

    fig, axes = plt.subplots(2, 2)
    pracing.draw_drivers(axes, {"straight driver": drivers.straight_driver,
                                "careful driver": drivers.curve_driver}, [0], racing.make(), tick=10)
    titles = [ax.get_title() for row in axes for ax in row]
    assert titles[0].startswith("straight driver, U = 0") and titles[3].startswith("careful driver, U = 1")
    # the dots every 10 steps: the fast driver's fewer than the careful one's on the straight track
    dots = [len(ax.lines[-1].get_xdata()) for ax in axes[0]]
    assert dots[0] < dots[1], dots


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
    fig = ptransfer.plot_arm_choice(result)
    assert artists(fig.axes[0]) > 0 and fig.axes[0].get_ylim()[1] <= 1.1


def test_plot_search():
    curves = {"a": np.array([[0.1, 0.2, 0.3], [0.2, 0.3, 0.4]]), "b": np.array([[0.0, 0.1, 0.1]])}
    fig = ptransfer.plot_search(pd.DataFrame({"start": [0.1, 0.1]}, index=["a", "b"]), curves, 10, 0.5)
    assert len(fig.axes[0].lines) == 4 and fig.axes[0].get_legend() is not None


def test_plot_sensitivity_has_a_legend_on_each_panel():
    sens = pd.DataFrame([{"tie": t, "scale": c, "method": m, "share": 0.2, "lo": 0.1, "hi": 0.3}
                         for t in ("mean", "index") for c in (0.1, 1.0) for m in ("causal_ucb", "ucb")])
    fig = ptransfer.plot_sensitivity(sens)
    assert len(fig.axes) == 2
    for ax in fig.axes:
        assert ax.get_legend() is not None and ax.get_xlabel() == "exploration scale c" and artists(ax) > 0


def test_plot_oracle():
    candidates = pd.DataFrame({"curve": [[(0, 0.0), (100, 0.3)], [(0, 0.1), (100, 0.2)]], "chosen": [True, False]},
                              index=["from scratch", "from mu_1"])
    fig = ptransfer.plot_oracle(candidates, online_steps=50, basis_values=[0.0, 0.2])
    ax = fig.axes[0]
    assert len([line for line in ax.lines if line.get_marker() == "o"]) == 2 and ax.get_legend() is not None


def test_plot_deferred():
    rng = np.random.default_rng(3)
    E, w = 100, 10
    d = {"window": w, "episodes": E, "headline": 30, "cap_binds_until": 60,
         **{m: {"window_share": rng.random((4, E // w)), "cumulative": rng.random((4, E))} for m in ("causal_ucb", "ucb")}}
    fig = ptransfer.plot_deferred(d)
    assert len(fig.axes) == 2 and all(ax.get_legend() is not None and artists(ax) > 0 for ax in fig.axes)


# ---- companion.book.tables: numbers for reading ---------------------------------------------

def test_numbers_for_reading():
    from companion.book import tables

    assert [tables.figures(v) for v in (1874.3, 6.5, -0.6999999999999993, 0.01123, 10.0, 0.0)] == \
        ["1,870", "6.5", "-0.7", "0.0112", "10", "0"]
    shown = tables.sig(pd.DataFrame({"x": [np.float64(1 / 3), 2.0], "name": ["a", "b"]}))
    assert shown["x"].tolist() == ["0.333", "2"] and shown["name"].tolist() == ["a", "b"]
    html = tables.wrapped(pd.DataFrame({"meaning": ["w" * 80], "v": [0.123456]})).to_html()
    assert "w" * 80 in html and "0.123" in html and "white-space: normal" in html
    assert "&lt;profile&gt;" in tables.wrapped(pd.DataFrame({"a": ["reference-<profile>.json"]})).to_html()
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class B:
        steps: int
        runs: tuple
    frame = tables.budgets_frame({"stage": {"ci": B(1000, (1, 2)), "full": B(100_000, (2, 4))}})
    assert frame.loc[("stage", "runs"), "full"] == "2, 4" and frame.loc[("stage", "steps"), "full"] == "100,000"


def test_a_lone_index_name_goes_into_the_header_corner():
    from IPython.core.interactiveshell import InteractiveShell

    from companion.book import tables

    named = pd.DataFrame({"v": [1.0, 2.0]}, index=pd.Index(["a", "b"], name="quantity"))
    html = tables.corner(named).to_html()
    assert html.count("<tr") == 3 and "<th>quantity</th>" in html   # one header row, not two
    assert tables.corner(named).loc["a", "v"] == 1.0 and named.index.name == "quantity"
    two_names = named.rename_axis(columns="kind")
    multi = pd.DataFrame({"v": [1]}, index=pd.MultiIndex.from_tuples([("x", "y")], names=["p", "q"]))
    assert tables.corner(two_names) is two_names and tables.corner(multi) is multi
    assert "<thead>" in tables.wrapped(named).to_html() and \
        tables.wrapped(named).to_html().count("<tr") == 3
    shell = InteractiveShell.instance()
    try:
        tables.show_frames_with_corner_names()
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

    from companion.book import tables

    frame = pd.DataFrame({"V_l": [-7.947436, 0.0], "bounds hold": [True, False]}, index=["data", "rewards"])
    out = tables.range_frame(frame)
    assert out is not None and list(out["bounds hold"]) == ["yes", "no"] and out.loc["data", "Vₗ"] == "-7.95"
    assert tables.symbol_label("h_1 eq. (3)") == "h₁, eq. (3)" and tables.symbol_label("l_k") == "lₖ"


# ---- companion.book.plotting.draws ------------------------------------------------------------

def test_plot_claims_by_draw_scales_each_row_and_marks_every_draw():
    from companion.book.plotting import draws as pdraws

    pooled = {"draws": 3, "seeds": [0, 1, 2], "claims": {
        "a": {"lo": -0.2, "hi": 0.6, "per_draw": [0.1, 0.2, 0.3], "within_draw": [(0.0, 0.2), (0.1, 0.3), (0.2, 0.4)]},
        "b": {"lo": -40.0, "hi": -10.0, "per_draw": [-30.0, -20.0, -25.0],
              "within_draw": [(-35.0, -25.0), (-25.0, -15.0), (None, None)]}}}
    fig = pdraws.plot_claims_by_draw(pooled)
    ax = fig.axes[0]
    dots = [ln for ln in ax.lines if ln.get_marker() == "o"]
    assert len(dots) == 6                                            # one per claim and draw
    xs = np.array([ln.get_xdata()[0] for ln in dots])
    assert np.all(np.abs(xs) <= 1.0 + 1e-12)                         # each row scaled by its largest magnitude
    # row "b" is scaled by 40: its draws sit at -0.75, -0.5, -0.625
    assert sorted(np.round(xs[xs < 0], 3)) == [-0.75, -0.625, -0.5]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["b", "a"] and ax.get_legend() is not None
