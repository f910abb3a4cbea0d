"""Figures with a slider that works in the static book: plotly, precomputed over a grid.

A kernel-free page cannot recompute anything, so each figure here holds one group of
traces per slider position, computed when the chapter runs, and the slider only shows
one group and hides the others (plotly.js does it in the browser). The chapters keep
their matplotlib figure for print and their ipywidgets version for readers with a
kernel; these are the third way in.

The page needs plotly.js: the book's Sphinx extension (``book/_ext/companion_assets.py``)
copies ``plotly.min.js`` from the plotly package into ``_static`` and loads it on the
pages that hold such a figure. A bare plotly figure as a cell's last line would vanish
from the book (myst-nb cannot render its mimetype), hence :func:`show`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

FONT = dict(size=13)
"""Text size of every interactive figure (the static ones use 10 pt at a smaller scale)."""


def slider_figure(steps: Mapping[str, Sequence], *, label: str, active: int = 0, rows: int = 1,
                  cols: int = 1, subplot_titles: Sequence[str] | None = None, **layout):
    """One figure, one slider: each key of ``steps`` is a slider position and its traces.

    :param steps: ``{position label: [(trace, row, col), ...]}``, every position with the
        same number of traces in the same order (so the legend stays put).
    :param label: what the slider sets, shown before the current position.
    :param active: the position shown first.
    :returns: a ``plotly.graph_objects.Figure``.
    """
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    if not steps:
        raise ValueError("steps is empty: a slider needs at least one position")
    sizes = {name: len(traces) for name, traces in steps.items()}
    if len(set(sizes.values())) != 1:
        raise ValueError(f"every position needs the same number of traces, got {sizes}")
    if not 0 <= active < len(steps):
        raise ValueError(f"active={active} must be in [0, {len(steps)})")
    fig = make_subplots(rows=rows, cols=cols, subplot_titles=subplot_titles) if rows * cols > 1 \
        else go.Figure()
    n = next(iter(sizes.values()))
    for j, traces in enumerate(steps.values()):
        for trace, row, col in traces:
            trace.visible = j == active
            if rows * cols > 1:
                fig.add_trace(trace, row=row, col=col)
            else:
                fig.add_trace(trace)
    sliders = [dict(active=active, currentvalue=dict(prefix=f"{label} = ", font=FONT),
                    pad=dict(t=50), steps=[
        dict(label=name, method="restyle",
             args=[{"visible": [k // n == j for k in range(n * len(steps))]}])
        for j, name in enumerate(steps)])]
    fig.update_layout(sliders=sliders, font=FONT, template="plotly_white",
                      margin=dict(l=60, r=20, t=60, b=40))
    fig.update_layout(**layout)
    return fig


def show(fig, height: int | None = None):
    """The figure as HTML for the book (plotly.js is loaded by the page, not inlined)."""
    from IPython.display import HTML

    return HTML(fig.to_html(include_plotlyjs=False, full_html=False, default_height=height,
                            config={"displaylogo": False, "responsive": True}))


def _hex(color: str) -> str:
    """A matplotlib colour (``"tab:orange"``, ``"black"``) as plotly takes it."""
    from matplotlib.colors import to_hex

    return to_hex(color)


def _line(x, y, name: str, color: str, **kw):
    import plotly.graph_objects as go

    return go.Scatter(x=np.asarray(x), y=np.asarray(y), mode=kw.pop("mode", "lines"), name=name,
                      line=dict(color=_hex(color), width=kw.pop("width", 2), dash=kw.pop("dash", None)), **kw)


# ---- chapter 02: Theorem 1's bounds for Example 1 -------------------------------------------

def bounds_explorer(p0s: Sequence[float], accuracies: Sequence[float], v_min: float = 1.0,
                    v_max: float = 11.0, active: float = 0.5):
    """Theorem 1's bounds (3) and (4) for Example 1 against the expert's accuracy, per P(U=0).

    The kernel-free twin of chapter 02's explorer: the slider sets ``P(U=0)``, the x-axis
    is the accuracy, one panel per action; a red cross marks a true effect outside its
    interval from bound (4). Computed with ``example1(p0, accuracy).causal_bounds``.
    """
    from companion.bandit.model import example1
    from companion.book.plotting import COLORS

    acc = np.asarray(accuracies, dtype=float)
    if acc.ndim != 1 or acc.size < 2:
        raise ValueError(f"accuracies needs at least two values, got {acc.tolist()}")
    steps = {}
    for p0 in p0s:
        models = [example1(p0, a) for a in acc]
        eq2 = np.array([m.causal_bounds(v_min, v_max, expert_optimal=False) for m in models])
        eq3 = np.array([m.causal_bounds(v_min, v_max, expert_optimal=True) for m in models])
        truth = models[0].interventional_means()
        traces = []
        for k in range(truth.size):
            out = (truth[k] < eq3[:, 0, k]) | (truth[k] > eq3[:, 1, k])
            legend = dict(showlegend=k == 0, legendgroup=None)
            traces += [(t.update(**legend), 1, k + 1) for t in (
                _line(acc, eq2[:, 0, k], "lower bound l, (3) and (4)", "tab:blue"),
                _line(acc, eq2[:, 1, k], "upper bound h, (3)", "tab:blue", dash="dash"),
                _line(acc, eq3[:, 1, k], "upper bound h, (4)", "tab:orange"),
                _line(acc, np.full(acc.size, truth[k]), "true effect E[V | do(a)]", COLORS["oracle"]),
                _line(acc[out], np.full(out.sum(), truth[k]), "true effect outside (4)",
                      "red", mode="markers", marker=dict(symbol="x", size=9, color=_hex("red"))))]
        steps[f"{p0:.2f}"] = traces
    names = list(steps)
    fig = slider_figure(steps, label="P(U = 0)", active=names.index(f"{active:.2f}"), cols=2,
                        subplot_titles=["action a = 0", "action a = 1"], height=560,
                        legend=dict(orientation="h", x=0, y=-0.62, yanchor="top"))
    fig.update_xaxes(title_text="expert accuracy")
    fig.update_yaxes(range=[v_min - 0.3, v_max + 0.3])
    fig.update_yaxes(title_text="reward", row=1, col=1)
    return fig


# ---- chapter 03: regret against the exploration scale and the tie rule ----------------------

def regret_explorer(regret: Mapping[tuple[float, str], np.ndarray], label: str = "scale",
                    points: int = 200, active: float | None = None):
    """Mean cumulative regret over seeds per method, the slider setting the UCB scale.

    :param regret: ``{(scale, method): runs}``, ``runs`` of shape ``(n_seeds, horizon)`` as
        ``simulate_regret`` returns them; every scale with the same methods.
    :param label: what the scale is, for the slider.
    :param points: rounds kept per curve (log-spaced), to keep the page small.
    """
    from companion.book.plotting import COLORS

    scales = list(dict.fromkeys(s for s, _ in regret))
    methods = list(dict.fromkeys(m for _, m in regret))
    missing = [(s, m) for s in scales for m in methods if (s, m) not in regret]
    if missing:
        raise ValueError(f"regret has no runs for {missing}")
    colors = dict(zip(methods, [COLORS["causal_ucb"], "tab:green", "tab:purple", COLORS["ucb"], "tab:gray"]))
    steps = {}
    for s in scales:
        traces = []
        for m in methods:
            runs = np.atleast_2d(regret[s, m])
            t = np.unique(np.geomspace(1, runs.shape[1], points).astype(int))
            traces.append((_line(t, runs.mean(axis=0)[t - 1], f"{m} ({runs.shape[0]} seeds)",
                                 colors[m]), 1, 1))
        steps[f"{s:g}"] = traces
    first = scales.index(active) if active in scales else 0
    fig = slider_figure(steps, label=label, active=first, height=460,
                        xaxis=dict(title="round t", type="log"),
                        yaxis=dict(title="mean cumulative regret"),
                        legend=dict(x=0.01, y=0.99))
    return fig


# ---- chapter 07: the tie rule x scale study of the racing bandit ----------------------------

def sensitivity_explorer(sens, labels: Mapping[str, str] | None = None,
                         active: float | None = None):
    """Share of episodes on the worse arm per tie rule, the slider setting the scale c.

    :param sens: the DataFrame of ``transfer.sensitivity`` (tie, scale, method, share,
        lo, hi); the error bars are its 95% intervals.
    """
    import plotly.graph_objects as go

    from companion.book.plotting import COLORS

    need = {"tie", "scale", "method", "share", "lo", "hi"}
    if not need <= set(sens.columns):
        raise ValueError(f"sens lacks the columns {sorted(need - set(sens.columns))}")
    scales = sorted(set(sens["scale"]))
    methods = list(dict.fromkeys(sens["method"]))
    steps = {}
    for c in scales:
        traces = []
        for m in methods:
            d = sens[(sens["scale"] == c) & (sens["method"] == m)]
            traces.append((go.Bar(x=list(d["tie"]), y=d["share"], name=(labels or {}).get(m, m),
                                  marker_color=_hex(COLORS.get(m, "tab:gray")),
                                  error_y=dict(type="data", symmetric=False, array=d["hi"] - d["share"],
                                               arrayminus=d["share"] - d["lo"])), 1, 1))
        steps[f"{c:g}"] = traces
    first = scales.index(active) if active in scales else 0
    top = float(sens["hi"].max())
    return slider_figure(steps, label="c in f(i) = c log i", active=first, barmode="group", height=440,
                         xaxis=dict(title="tie rule"),
                         yaxis=dict(title="share of episodes on the worse arm", range=[0, 1.05 * top]))

