"""Figures of the chapter "When do the causal bounds help?" (rows from :mod:`companion.studies.study`).

Each map panel shows the regret ratio Algorithm 1 / plain UCB over one pair of factors,
every other factor at Example 1's value; each cell is labelled with the ratio and its
95% interval, and a thick outline marks the cells where the bounds alone predict that a
cap can help over at least a tenth of the horizon (``companion.studies.study.cap_matters``).
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import LogNorm
from matplotlib.patches import Patch, Rectangle

from companion.book.plotting import COLORS

FONT = 10
"""the smallest font of these figures, in points"""
NORM = LogNorm(vmin=1 / 8, vmax=8)
"""colour scale of the ratio: log-symmetric around 1 (white), blue below (Alg. 1 better)"""


FACTORS = {"p_context": "P(U = 0)", "accuracy": "expert's accuracy", "n_records": "expert records N",
           "scale": "exploration scale", "tie": "tie rule", "gap": "gap $E[r \\mid do(1)] - E[r \\mid do(0)]$", "bound": "bound"}
"""human names of the map's factors"""
VALUES = {"eq3": "eq. (3)", "eq4": "eq. (4)", "mean": "higher mean", "random": "random", "index": "lower index"}


def _label(value) -> str:
    if isinstance(value, float):   # three significant figures: the racing scale reads 1.8
        return f"{value:.3g}" if value < 1000 else f"{value:g}"
    return VALUES.get(str(value), str(value))


def plot_map_panel(ax: Axes, rows: Sequence[dict], x: str, y: str, title: str = "") -> None:
    """One panel of the map: ``rows`` (one per cell) laid out by factors ``x`` and ``y``.

    :raises ValueError: if a factor is missing from the rows or two rows share a cell.
    """
    if not rows:
        raise ValueError("rows is empty: nothing to draw")
    for f in (x, y):
        if f not in rows[0]:
            raise ValueError(f"factor {f!r} is not a field of the rows ({sorted(rows[0])})")
    xs = sorted({r[x] for r in rows}, key=lambda v: (isinstance(v, str), v))
    ys = sorted({r[y] for r in rows}, key=lambda v: (isinstance(v, str), v))
    grid = np.full((len(ys), len(xs)), np.nan)
    seen = set()
    for r in rows:
        i, j = ys.index(r[y]), xs.index(r[x])
        if (i, j) in seen:
            raise ValueError(f"two rows share the cell {x}={r[x]!r}, {y}={r[y]!r}")
        seen.add((i, j))
        grid[i, j] = min(max(r["estimate"], NORM.vmin), NORM.vmax)
        dark = abs(np.log(grid[i, j])) > 0.6 * np.log(NORM.vmax)
        hatched = r.get("assumption_holds") is False
        # on a hatched cell the numbers sit on a plain patch of the cell's colour, clear of the lines
        box = dict(boxstyle="round,pad=0.15", lw=0, facecolor=plt.get_cmap("RdBu_r")(NORM(grid[i, j]))) \
            if hatched else None
        ax.text(j, i, f"{r['estimate']:.2f}\n[{r['lo']:.2f}, {r['hi']:.2f}]", ha="center",
                va="center", fontsize=FONT, color="white" if dark else "black", zorder=4, bbox=box)
        if r.get("cap_matters"):
            ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, lw=2.4,
                                   edgecolor="black", zorder=3))
        if r.get("assumption_holds") is False:
            ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="//",
                                   edgecolor="0.55", lw=0, zorder=2))
    im = ax.imshow(grid, cmap="RdBu_r", norm=NORM, origin="lower", aspect="auto")
    ax.set_xticks(range(len(xs)), [_label(v) for v in xs], fontsize=FONT)
    ax.set_yticks(range(len(ys)), [_label(v) for v in ys], fontsize=FONT)
    ax.set_xlabel(FACTORS.get(x, x), fontsize=FONT)
    ax.set_ylabel(FACTORS.get(y, y), fontsize=FONT)
    ax.grid(False)
    ax.set_title(title or f"{FACTORS.get(y, y)} x {FACTORS.get(x, x)}", fontsize=FONT + 1)
    bar = ax.figure.colorbar(im, ax=ax, fraction=0.05, pad=0.02)
    ticks = [1 / 8, 1 / 4, 1 / 2, 1, 2, 4, 8]
    bar.set_ticks(ticks, labels=["1/8", "1/4", "1/2", "1", "2", "4", "8"])
    bar.minorticks_off()
    bar.set_label("regret ratio Alg. 1 / UCB", fontsize=FONT)
    bar.ax.tick_params(labelsize=FONT)
    ax.legend(handles=[Patch(fill=False, edgecolor="black", lw=2.4,
                             label="cap acts for ≥ T/10 (derived)"),
                       Patch(fill=False, hatch="//", edgecolor="0.55", label="eq. (4) assumption fails")],
              loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=2, fontsize=FONT, frameon=False)


def map_figure(rows: Sequence[dict], panels: dict[str, tuple[str, str]]) -> plt.Figure:
    """The bandit map: one panel per named pair of factors (``panel`` field of the rows)."""
    if not panels:
        raise ValueError("panels is empty: nothing to draw")
    n = len(panels)
    # one column, as wide as the book's text column, so that 10 pt stays 10 pt on the page
    fig, axes = plt.subplots(n, 1, figsize=(7.0, 5.2 * n), squeeze=False)
    for ax, (name, (x, y)) in zip(axes.ravel(), panels.items()):
        cells = [r for r in rows if r.get("panel") == name]
        if not cells:
            raise ValueError(f"no rows for panel {name!r}")
        plot_map_panel(ax, cells, x, y, title=f"{FACTORS.get(y, y)} against {FACTORS.get(x, x)}")
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    fig.tight_layout()
    return fig


FLOOR = 1e-4
"""the lowest regret ratio the intersected-bounds figure draws on its log axis"""


def plot_intersected(ax: Axes, rows: Sequence[dict]) -> None:
    """Intersected bounds: the regret ratio (log scale, 95% interval) against the drivers' share,
    with the share of runs in which line 1 pruned the worse arm on a second axis."""
    if not rows:
        raise ValueError("rows is empty: nothing to draw")
    q = np.array([r["share"] for r in rows])
    raw = np.array([r["estimate"] for r in rows])
    est = np.maximum(raw, FLOOR)   # a log axis cannot show 0: ratios below the floor sit on it
    lo = np.array([max(r["lo"], FLOOR) for r in rows])
    hi = np.array([max(r["hi"], FLOOR) for r in rows])
    ax.errorbar(q, est, yerr=[est - lo, hi - est], marker="o", color=COLORS["causal_ucb"],
                capsize=3, label="regret ratio Alg. 1 / UCB (95% interval)")
    low = raw < FLOOR
    if low.any():
        ax.plot(q[low], est[low], "v", ms=9, color=COLORS["causal_ucb"], ls="none",
                label="ratio below 10⁻⁴, drawn at 10⁻⁴")
    ax.axhline(1.0, color=COLORS["ucb"], lw=1, ls=":", label="plain UCB")
    ax.axvline(rows[0]["prune_threshold"], color="0.4", ls="--", lw=1.2,
               label="derived pruning threshold")
    ax.set_yscale("log")
    ax.set_xlabel("share of episodes each cautious driver plays its arm", fontsize=FONT)
    ax.set_ylabel("regret ratio (log scale)", fontsize=FONT)
    ax.tick_params(labelsize=FONT)
    twin = ax.twinx()
    twin.plot(q, [r["pruned"] for r in rows], color="black", marker="s", lw=1, alpha=0.7,
              label="runs with arm pruned (right)")
    twin.set_ylim(-0.02, 1.02)
    twin.set_ylabel("share of runs pruned on line 1", fontsize=FONT)
    twin.tick_params(labelsize=FONT)
    twin.grid(False)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = twin.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="lower left", fontsize=FONT)
