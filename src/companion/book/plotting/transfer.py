"""Figures of the transfer experiment (chapter 07): Fig. 2b's analogue and its diagnostics."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from companion.racing.results import TransferResult, smooth
from companion.racing.transfer import METHODS
from companion.book.plotting import COLORS, mean_band, use_style

LABELS = {"causal_ucb": "Algorithm 1 (causal bounds)", "ucb": "UCB without bounds",
          "direct_imitation": "direct imitation"}


def _basis_lines(ax, basis_values) -> None:
    """Each basis policy's start value as a dotted line, labelled just outside the right
    edge, where no curve runs."""
    basis_values = np.asarray(basis_values, dtype=float)
    for v in basis_values:
        ax.axhline(v, color="0.45", ls=":", lw=1)
    lo, hi = ax.get_ylim()
    gap, last = 0.06 * (hi - lo), -np.inf
    for k in np.argsort(basis_values):  # labels pushed apart so that none overlap
        y = max(basis_values[k], last + gap)
        ax.annotate(f"$\\mu_{k}$ at start", (1.01, y), xycoords=("axes fraction", "data"),
                    fontsize=10, color="0.35", ha="left", va="center", annotation_clip=False)
        last = y


def _reference_lines(ax, result: TransferResult) -> None:
    """The oracle's value and each basis policy's start value, labelled at the right edge."""
    ax.axhline(result.oracle_value, color=COLORS["oracle"], ls="--", lw=1, label="oracle $\\pi^*$")
    _basis_lines(ax, result.basis_values)


def plot_transfer(result: TransferResult, stacked: bool = True):
    """Fig. 2b's analogue: per-episode return (smoothed; left, or top if ``stacked``) and
    evaluated output policy (right, or bottom). ``stacked`` draws the panels one above the
    other at the width of the book's column, where every font is shown at 10 pt."""
    use_style()
    if stacked:
        fig, (left, right) = plt.subplots(2, 1, figsize=(6.8, 7.0), sharex=True)
    else:
        fig, (left, right) = plt.subplots(1, 2, figsize=(10.5, 3.8))
    x = np.arange(1, result.episodes + 1)
    for m in METHODS:
        r = result.runs[m]
        mean_band(left, x, smooth(r["returns"], result.window), label=LABELS[m], color=COLORS[m])
        mean_band(right, result.eval_at, r["evals"], label=LABELS[m], color=COLORS[m])
    for ax in (left, right):
        ax.axhline(result.oracle_value, alpha=0)  # both panels' ranges include every line
        for v in result.basis_values:
            ax.axhline(v, alpha=0)
        _reference_lines(ax, result)
    for ax in (right,) if stacked else (left, right):   # stacked: one shared episode axis
        ax.set_xlabel("episode")
    left.set_ylabel("return $V$")
    right.set_ylabel("mixed value")
    left.set_title(f"return of each episode ({result.window}-episode average)", fontsize=10)
    right.set_title("output policy on the fixed evaluation seeds", fontsize=10)
    # one legend for both panels (the methods and the oracle are the same lines in each),
    # under the lower panel, clear of the data
    right.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16 if stacked else -0.2), ncol=2,
                 fontsize=10)
    fig.tight_layout()
    return fig


def _finish(fig, ax, xlabel: str, ylabel: str = "mixed value"):
    """Axis labels, the legend, a tight layout: the last steps of a one-panel figure."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=10)
    fig.tight_layout()
    return fig


def plot_search(search, curves: dict[str, np.ndarray], eval_every: int, oracle_value: float):
    """Mean evaluation curve of each fine-tuning scheme of :func:`finetune_search`."""
    use_style()
    fig, ax = plt.subplots()
    for name, c in curves.items():
        ax.plot(eval_every * np.arange(1, c.shape[1] + 1), c.mean(axis=0), marker="o", ms=3, label=name)
    ax.axhline(search["start"].iloc[0], color="0.45", ls=":", label="best basis policy at start")
    ax.axhline(oracle_value, color="black", ls="--", lw=1, label="oracle $\\pi^*$")
    return _finish(fig, ax, "episodes of fine-tuning (one arm, no bandit)")


def plot_arm_choice(result: TransferResult):
    """Share of trials whose episode-i arm is the best basis policy (smoothed)."""
    use_style()
    fig, ax = plt.subplots(figsize=(6.4, 3.2))
    x = np.arange(1, result.episodes + 1)
    for m in ("causal_ucb", "ucb"):
        on_best = (result.runs[m]["arms"] == result.best_arm).astype(float)
        mean_band(ax, x, smooth(on_best, result.window), label=LABELS[m], color=COLORS[m])
    ax.set_ylim(0, 1.05)
    ax.set_xlabel("episode")
    ax.set_ylabel(f"share on $\\mu_{result.best_arm}$ (best)")
    ax.legend(loc="lower right")
    fig.tight_layout()
    return fig


def plot_sensitivity(sens):
    """Worse-arm share against the exploration scale (the ``scale`` of the index
    ``H_k = V_k + sqrt(2 scale log(i) / T_k)``), one panel per tie rule."""
    use_style()
    ties = list(dict.fromkeys(sens["tie"]))
    cols = min(2, len(ties))
    rows = -(-len(ties) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.8, 3.2 * rows), sharey=True, squeeze=False)
    for ax in axes.ravel()[len(ties):]:
        ax.set_visible(False)
    axes = axes.ravel()[:len(ties)]
    for ax, tie in zip(axes, ties):
        for m in ("causal_ucb", "ucb"):
            d = sens[(sens["tie"] == tie) & (sens["method"] == m)]
            ax.errorbar(d["scale"], d["share"], yerr=[d["share"] - d["lo"], d["hi"] - d["share"]],
                        marker="o", capsize=3, color=COLORS[m], label=LABELS[m])
        ax.set_xscale("log")
        ax.set_xlabel("exploration scale c")
        ax.set_title(f"ties: {tie}", fontsize=10)
        ax.legend(fontsize=10)
    np.atleast_1d(axes)[0].set_ylabel("share of episodes on the worse arm")
    fig.tight_layout()
    return fig


def plot_oracle(candidates, online_steps: float | None = None, basis_values=None):
    """Value of each oracle candidate against its PPO steps; ``online_steps`` marks the
    environment steps that one method spends in the whole transfer experiment."""
    use_style()
    fig, ax = plt.subplots(figsize=(6.4, 3.4))
    for name, row in candidates.iterrows():
        steps, value = np.array(row["curve"]).T
        ax.plot(steps, value, "o-", ms=3, label=f"PPO {name}" + (" (chosen)" if row["chosen"] else ""))
    if basis_values is not None:
        _basis_lines(ax, basis_values)
    if online_steps is not None:
        ax.axvline(online_steps, color="tab:red", ls="--", lw=1, label="steps of one transfer trial")
    return _finish(fig, ax, "PPO steps (8 environments x 256 steps per update)")


def plot_deferred(d: dict):
    """The cap postpones exploration: Algorithm 1's and UCB's share of episodes on a worse
    arm per window (top) and cumulatively (bottom), on frozen arms over a long horizon,
    with the headline horizon and the episode until which the cap binds marked."""
    use_style()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.8, 7.0), sharex=True)
    w, E = d["window"], d["episodes"]
    starts = np.arange(0, E, w) + w / 2
    for m in ("causal_ucb", "ucb"):
        mean_band(top, starts, d[m]["window_share"], label=LABELS[m], color=COLORS[m])
        mean_band(bottom, np.arange(1, E + 1), d[m]["cumulative"], label=LABELS[m], color=COLORS[m])
    for ax in (top, bottom):
        ax.axvline(d["headline"], color="0.3", ls=":", lw=1, label=f"headline horizon ({d['headline']})")
        if d["cap_binds_until"] < E:
            ax.axvline(d["cap_binds_until"], color=COLORS["causal_ucb"], ls="--", lw=1,
                       label=f"cap binds until about {d['cap_binds_until']}")
        ax.set_xlabel("episode")
        ax.set_xscale("log")
    # the windowed shares start at the first full window: the top panel's left is empty
    top.legend(fontsize=10, loc="lower left")
    bottom.legend(fontsize=10, loc="upper right")
    top.set_ylabel(f"share on a worse arm, per {w} episodes")
    bottom.set_ylabel("cumulative share on a worse arm")
    fig.tight_layout()
    return fig
