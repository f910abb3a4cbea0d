"""Figures shared by the chapters: one style, a mean-and-band curve, the causal graphs.

Every chapter imports from here instead of pasting plotting code (the notebooks hold
the argument; the drawing lives in the package). The slider figures that work without a kernel
(plotly) are in ``companion.book.plotting.interactive``.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import FancyArrowPatch

COLORS = {
    "causal_ucb": "tab:orange",   # Algorithm 1 (the paper's orange curve)
    "ucb": "tab:blue",            # Algorithm 1 without causal bounds (blue)
    "direct_imitation": "tab:red",  # direct imitation (red)
    "observational": "tab:gray",
    "oracle": "black",
}
"""Method colours, following the paper's Figure 2b where it names them."""


def use_style() -> None:
    """A quiet, readable default for every figure in the book, and (in a kernel) tables
    whose index name sits in the header's corner (:func:`companion.book.formatting.corner`)."""
    plt.rcParams.update({
        "figure.figsize": (6.4, 3.6), "figure.dpi": 110, "axes.grid": True,
        "grid.alpha": 0.3, "axes.spines.top": False, "axes.spines.right": False,
        "legend.frameon": False, "font.size": 10,
    })
    from companion.book.formatting import show_frames_with_corner_names

    show_frames_with_corner_names()


def mean_band(ax: Axes, x: np.ndarray, runs: np.ndarray, *, label: str | None = None,
              color: str | None = None, level: float = 0.95) -> np.ndarray:
    """Plot the mean over runs (rows of ``runs``) with a normal ``level`` confidence band.

    :param x: shape ``(T,)``; :param runs: shape ``(n_runs, T)``.
    :returns: the mean curve.
    """
    runs = np.atleast_2d(np.asarray(runs, dtype=float))
    if runs.shape[1] != len(x):
        raise ValueError(f"runs has {runs.shape[1]} columns but x has {len(x)} points")
    from scipy.stats import norm

    mean = runs.mean(axis=0)
    n = runs.shape[0]
    half = norm.ppf(0.5 + level / 2) * runs.std(axis=0, ddof=1) / np.sqrt(n) if n > 1 else 0 * mean
    (line,) = ax.plot(x, mean, label=label, color=color, lw=1.6)
    ax.fill_between(x, mean - half, mean + half, color=line.get_color(), alpha=0.2, lw=0)
    return mean


def _node(ax: Axes, xy: tuple[float, float], text: str, hidden: bool) -> None:
    ax.add_patch(plt.Circle(xy, 0.16, facecolor="0.75" if hidden else "white",
                            edgecolor="black", lw=1.2, zorder=2))
    ax.text(*xy, text, ha="center", va="center", fontsize=11, zorder=3)


def _arrow(ax: Axes, a: tuple[float, float], b: tuple[float, float]) -> None:
    ax.add_patch(FancyArrowPatch(a, b, arrowstyle="-|>", mutation_scale=14, lw=1.2,
                                 shrinkA=14, shrinkB=14, color="black", zorder=1))


def draw_causal_graph(ax: Axes, nodes: dict[str, tuple[float, float]],
                      edges: Sequence[tuple[str, str]], hidden: Sequence[str] = (),
                      title: str = "") -> None:
    """Draw a small causal graph: grey circles are unobserved, white are observed."""
    for name, xy in nodes.items():
        _node(ax, xy, name, name in hidden)
    for a, b in edges:
        _arrow(ax, nodes[a], nodes[b])
    ax.set_xlim(-0.3, 2.3)
    ax.set_ylim(-0.35, 1.35)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(title, fontsize=10)


def paper_causal_graphs() -> plt.Figure:
    """The three causal graphs of the paper's Figure 1 (its image files are blank).

    (a) the expert: U drives both the action a (via pi_e) and the return V;
    (b) the auxiliary expert graph: U replaced by (R_mu, R_V), R_mu picks the basis
        policy mu, R_V and mu give V;
    (c) the learner: its policy sees no U, but U still acts on the return V.
    """
    fig, axes = plt.subplots(1, 3, figsize=(7.0, 2.5))   # the column's width: 10 pt stays 10 pt
    draw_causal_graph(axes[0], {"U": (1, 1.1), "s": (0, 0.55), "a": (1, 0.0), "V": (2, 0.55)},
                      [("U", "a"), ("U", "V"), ("s", "a"), ("a", "V")], hidden=["U"],
                      title="(a) expert $\\pi_e(a\\mid s, U)$")
    draw_causal_graph(axes[1], {"$R_\\mu$": (0.4, 1.1), "$R_V$": (1.6, 1.1),
                                "$\\mu$": (0.4, 0.0), "V": (1.6, 0.0)},
                      [("$R_\\mu$", "$\\mu$"), ("$R_V$", "V"), ("$\\mu$", "V")],
                      hidden=["$R_\\mu$", "$R_V$"], title="(b) $U = (R_\\mu, R_V)$")
    draw_causal_graph(axes[2], {"U": (1, 1.1), "s": (0, 0.55), "a": (1, 0.0), "V": (2, 0.55)},
                      [("U", "V"), ("s", "a"), ("a", "V")], hidden=["U"],
                      title="(c) learner $\\pi(a\\mid s)$")
    fig.tight_layout()
    return fig


# ---- the bandit chapters ------------------------------------------------------------
def plot_observed_vs_interventional(ax: Axes, model) -> None:
    """Bars of ``E[r|a]`` (what the expert's records show) and ``E[r|do(a)]`` per arm."""
    arms = np.arange(model.n_arms)
    for shift, values, label, color in (
            (-0.18, model.observational_means(), "observed $E[r\\mid a]$", COLORS["observational"]),
            (0.18, model.interventional_means(), "interventional $E[r\\mid do(a)]$", COLORS["oracle"])):
        bars = ax.bar(arms + shift, values, width=0.34, label=label, color=color)
        ax.bar_label(bars, fmt="%.3g", fontsize=10)
    ax.set_xticks(arms, [f"a={a}" for a in arms])
    ax.set_ylim(0, 1.3 * np.nanmax(ax.get_ylim()))
    ax.set_ylabel("mean reward")
    ax.legend(loc="upper right")


def plot_bounds(ax: Axes, bounds: dict[str, tuple[np.ndarray, np.ndarray]], truth: np.ndarray,
                observed: np.ndarray | None = None, names: Sequence[str] | None = None) -> None:
    """Each named ``(lower, upper)`` as an interval per arm, beside the true ``E[V|do(mu_k)]``.

    A true value outside an interval is drawn as a red cross on that interval. ``names``
    labels the arms (default ``mu_0, mu_1, ...``).
    """
    truth = np.asarray(truth, dtype=float)
    K, n = truth.size, len(bounds)
    offsets = np.linspace(-0.2, 0.2, n) if n > 1 else np.zeros(1)
    for j, (name, (lo, hi)) in enumerate(bounds.items()):
        x = np.arange(K) + offsets[j]
        ax.vlines(x, lo, hi, lw=6, alpha=0.55, color=f"C{j}", label=name)
        bad = (truth < lo) | (truth > hi)
        ax.scatter(x[bad], truth[bad], marker="x", s=60, color="red", zorder=4,
                   label="true value outside" if bad.any() else None)
    ax.hlines(truth, np.arange(K) - 0.32, np.arange(K) + 0.32, color=COLORS["oracle"], lw=2,
              label="true effect")
    if observed is not None:
        ax.scatter(np.arange(K), observed, marker="o", facecolor="white",
                   edgecolor=COLORS["observational"], zorder=3, label="observed mean")
    ax.set_xticks(np.arange(K), list(names) if names is not None else [f"$\\mu_{k}$" for k in range(K)])
    ax.set_xlim(-0.6, K - 0.4)
    ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5))


def example1_bounds_figure(p0: float = 0.5, accuracy: float = 0.9, v_min: float = 1.0,
                           v_max: float = 11.0) -> plt.Figure:
    """Theorem 1's bounds (3) and (4) (the paper's numbers) for Example 1 with ``P(U=0)=p0`` and the expert's
    accuracy, against the true effects (the static and the interactive figure of the chapter)."""
    from companion.bandit.model import example1

    model = example1(p0, accuracy)
    bounds = {"bound (3)": model.causal_bounds(v_min, v_max, expert_optimal=False),
              "bound (4)": model.causal_bounds(v_min, v_max, expert_optimal=True)}
    fig, ax = plt.subplots(figsize=(6.6, 3.4))
    plot_bounds(ax, bounds, model.interventional_means(), model.observational_means(),
                names=[f"a={a}" for a in range(model.n_arms)])
    holds = "holds" if model.expert_optimal() else "fails"
    ax.set_title(f"P(U=0) = {p0:.2f}, expert accuracy {accuracy:.2f}: the assumption of (4) {holds}",
                 fontsize=10)
    ax.set_ylabel("reward")
    ax.set_ylim(v_min - 0.03 * (v_max - v_min), v_max + 0.03 * (v_max - v_min))
    fig.tight_layout()
    return fig


def plot_regret(ax: Axes, curves: dict[str, np.ndarray], colors: dict[str, str] | None = None) -> None:
    """Cumulative regret, mean and 95% band over seeds, one curve per method (rows = seeds)."""
    for name, runs in curves.items():
        x = np.arange(1, runs.shape[1] + 1)
        mean_band(ax, x, runs, label=f"{name} ({runs.shape[0]} seeds)",
                  color=(colors or {}).get(name))
    ax.set_xlabel("round $t$")
    ax.set_ylabel("cumulative regret")
    ax.legend(loc="upper left")


def plot_regret_spread(ax: Axes, curves: dict[str, np.ndarray], colors: dict[str, str] | None = None,
                       quantiles: tuple[float, float] = (0.05, 0.95)) -> None:
    """How the runs spread: per method, the median cumulative regret over seeds (solid) and
    the range between the ``quantiles`` of the runs (shaded, dashed edges)."""
    lo_q, hi_q = quantiles
    for name, runs in curves.items():
        runs = np.atleast_2d(np.asarray(runs, dtype=float))
        x = np.arange(1, runs.shape[1] + 1)
        lo, med, hi = np.quantile(runs, [lo_q, 0.5, hi_q], axis=0)
        (line,) = ax.plot(x, med, lw=1.6, color=(colors or {}).get(name), label=f"{name}, median")
        ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.12, lw=0)
        ax.plot(x, hi, color=line.get_color(), lw=1, ls="--",
                label=f"{name}, {lo_q:.0%} to {hi_q:.0%} of runs")
        ax.plot(x, lo, color=line.get_color(), lw=1, ls="--")
    ax.set_xlabel("round $t$")
    ax.set_ylabel("cumulative regret")
    ax.legend(loc="upper left")


def plot_cap_trace(ax: Axes, trace: dict[str, np.ndarray], upper: np.ndarray, arm: int,
                   label: str = "") -> None:
    """``H_k``, ``h_k`` and ``min{H_k, h_k}`` of one arm over rounds (from ``run_policy(trace=True)``).

    The capped index is drawn as a wide pale band under the other two lines, so that it
    stays visible where it coincides with the cap or with ``H_k``.
    """
    H = trace["index"][:, arm]
    t = np.arange(1, H.size + 1)
    ok = np.isfinite(H)
    ax.plot(t[ok], trace["capped_index"][ok, arm], color="C1", lw=5, alpha=0.3, zorder=1,
            solid_capstyle="butt", label=f"$\\min\\{{H_{arm}, h_{arm}\\}}$ (capped index)")
    ax.plot(t[ok], H[ok], color="C0", lw=1.4, zorder=4, label=f"$H_{arm}$ (UCB index)")
    ax.axhline(upper[arm], color="C3", ls=(0, (4, 3)), lw=1.2, zorder=3, label=f"$h_{arm}$ (causal cap)")
    ax.set_xscale("log")
    ax.set_xlabel("round $t$")
    ax.set_ylabel("index")
    ax.set_title(label, fontsize=10)
    ax.legend(loc="lower right")
