"""Figures shared by the chapters: one style, a mean-and-band curve, the causal graphs.

Every chapter imports from here instead of pasting plotting code (the notebooks hold
the argument; the drawing lives in the package).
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
    """A quiet, readable default for every figure in the book."""
    plt.rcParams.update({
        "figure.figsize": (6.4, 3.6), "figure.dpi": 110, "axes.grid": True,
        "grid.alpha": 0.3, "axes.spines.top": False, "axes.spines.right": False,
        "legend.frameon": False, "font.size": 10,
    })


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
    fig, axes = plt.subplots(1, 3, figsize=(9.0, 2.8))
    draw_causal_graph(axes[0], {"U": (1, 1.1), "s": (0, 0.55), "a": (1, 0.0), "V": (2, 0.55)},
                      [("U", "a"), ("U", "V"), ("s", "a"), ("a", "V")], hidden=["U"],
                      title="(a) expert: $\\pi_e(a\\mid s, U)$")
    draw_causal_graph(axes[1], {"$R_\\mu$": (0.4, 1.1), "$R_V$": (1.6, 1.1),
                                "$\\mu$": (0.4, 0.0), "V": (1.6, 0.0)},
                      [("$R_\\mu$", "$\\mu$"), ("$R_V$", "V"), ("$\\mu$", "V")],
                      hidden=["$R_\\mu$", "$R_V$"], title="(b) auxiliary expert: $U=(R_\\mu, R_V)$")
    draw_causal_graph(axes[2], {"U": (1, 1.1), "s": (0, 0.55), "a": (1, 0.0), "V": (2, 0.55)},
                      [("U", "V"), ("s", "a"), ("a", "V")], hidden=["U"],
                      title="(c) learner: $\\pi(a\\mid s)$")
    fig.tight_layout()
    return fig
