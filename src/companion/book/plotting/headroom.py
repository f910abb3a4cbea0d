"""Figures of the racing half of "When do the causal bounds help?": the racing map over
P(U = 0) (rows from :func:`companion.studies.racemap.racing_map`) and the headroom references
(:func:`companion.racing.ceiling.references`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from companion.book.plotting import COLORS

PALETTE = ("tab:blue", "tab:green", "tab:purple", "black", "tab:brown")
"""colours of the arms and references (the method colours stay those of ``COLORS``)"""

FIELDS = ("p_context", "measure", "estimate", "lo", "hi", "empirical_mean", "true_value", "h")


def _check_cells(cells: Sequence[dict]) -> None:
    if not cells:
        raise ValueError("cells is empty: nothing to draw")
    missing = [f for f in FIELDS if f not in cells[0]]
    if missing:
        raise ValueError(f"cells lack the field(s) {missing}; expected rows of racemap.racing_map")


def plot_racing_table(ax: Axes, cells: Sequence[dict]) -> None:
    """E[V | mu_k] (data, dashed) and E[V | do(mu_k)] (simulated, solid) of the arm that
    looks best in the data and of the arm that is best, with the common cap h of eq. (4),
    against P(U = 0)."""
    _check_cells(cells)
    rows = sorted({c["p_context"]: c for c in cells}.values(), key=lambda c: c["p_context"])
    p = np.array([c["p_context"] for c in rows])
    greedy = [c["greedy_arm"] for c in rows]
    best = [c["best_arm"] for c in rows]
    ax.plot(p, [c["h"] for c in rows], color="0.3", lw=1, ls=":", label=r"$h = E[V]$, eq. (4)")
    ax.plot(p, [c["empirical_mean"][g] for c, g in zip(rows, greedy)], "o--", color=PALETTE[0],
            label=r"$E[V \mid \mu]$, the arm that looks best")
    ax.plot(p, [c["true_value"][g] for c, g in zip(rows, greedy)], "o-", color=PALETTE[0],
            label=r"$E[V \mid do(\mu)]$, the same arm")
    ax.plot(p, [c["true_value"][b] for c, b in zip(rows, best)], "s-", color=PALETTE[1],
            label=r"$E[V \mid do(\mu)]$, the best arm")
    trap = [c["p_context"] for c in rows if c["trap"]]
    for x in trap:
        ax.axvspan(x - 0.02, x + 0.02, color="0.9", zorder=0)
    ax.set(xlabel="P(U = 0)", ylabel="value", title="Table 2 across P(U = 0) (grey: trap)")
    ax.legend(loc="lower right")


def plot_racing_gain(ax: Axes, cells: Sequence[dict], measure: str = "worse_share") -> None:
    """Alg. 1 - UCB on frozen arms with its 95% interval, against P(U = 0); below 0 is a gain."""
    _check_cells(cells)
    rows = sorted((c for c in cells if c["measure"] == measure), key=lambda c: c["p_context"])
    if not rows:
        raise ValueError(f"no cell has measure={measure!r}; measures: {sorted({c['measure'] for c in cells})}")
    p = np.array([c["p_context"] for c in rows])
    est = np.array([c["estimate"] for c in rows])
    err = np.array([[e - c["lo"] for e, c in zip(est, rows)], [c["hi"] - e for e, c in zip(est, rows)]])
    ax.axhline(0, color="0.5", lw=0.8)
    ax.errorbar(p, est, yerr=err, fmt="o", color=COLORS["causal_ucb"], capsize=3)
    ax.set(xlabel="P(U = 0)", ylabel=rows[0].get("meaning", measure), title="Alg. 1 - UCB, frozen arms")


def racing_map_figure(cells: Sequence[dict]) -> plt.Figure:
    """The racing map: Table 2 across P(U = 0), and the frozen-arm gain in worse-arm share and regret."""
    fig, axes = plt.subplots(3, 1, figsize=(7.0, 10.5), constrained_layout=True)   # the column's width
    plot_racing_table(axes[0], cells)
    plot_racing_gain(axes[1], cells, "worse_share")
    plot_racing_gain(axes[2], cells, "regret")
    axes[1].set_ylabel("share on a worse arm, Alg. 1 - UCB")
    axes[2].set_ylabel("regret, Alg. 1 - UCB")
    return fig


def plot_references(ax: Axes, refs: Mapping[str, dict], best_basis: float | None = None,
                    line: str | None = None, outside: Sequence[str] = ()) -> None:
    """Every reference's mixed value with its 95% interval (h has none), the best basis
    policy as a dashed line, the reference line (``line``) in bold, and the rows outside
    the learner's class (``outside``) in grey."""
    if not refs:
        raise ValueError("refs is empty: nothing to draw")
    for name, r in refs.items():
        if "value" not in r:
            raise ValueError(f"reference {name!r} has no 'value'")
    names = list(refs)
    y = np.arange(len(names))[::-1]
    for yi, n in zip(y, names):
        r = refs[n]
        bold = n == line
        color = PALETTE[3] if bold else "0.6" if n in outside else PALETTE[0]
        ax.plot([r["value"]], [yi], "D" if bold else "s" if n in outside else "o", color=color, ms=7 if bold else 5)
        if np.isfinite(r.get("lo", np.nan)):
            ax.plot([r["lo"], r["hi"]], [yi, yi], color=color, lw=2.5 if bold else 1.5)
    if best_basis is not None:
        ax.axvline(best_basis, color="0.4", ls="--", lw=1, label="best basis policy")
        ax.legend(loc="lower right")
    ax.set_yticks(y, [f"{n} (outside the class)" if n in outside else n for n in names])
    for tick, n in zip(ax.get_yticklabels(), names):
        tick.set_color("0.45" if n in outside else "black")
    ax.set(xlabel=r"mixed value $E[V \mid do(\pi)]$", title="References (95% intervals)")


def plot_ppo_curves(ax: Axes, curves: Mapping[str, Sequence], levels: Mapping[str, float] | None = None) -> None:
    """PPO learning curves, value against environment steps, with horizontal ``levels``."""
    if not curves:
        raise ValueError("curves is empty: nothing to draw")
    for i, (name, curve) in enumerate(curves.items()):
        c = np.asarray(curve, float)
        if c.ndim != 2 or c.shape[1] != 2:
            raise ValueError(f"curve {name!r} must be rows (steps, value), got shape {c.shape}")
        ax.plot(c[:, 0], c[:, 1], "o-", ms=3, color=PALETTE[i % len(PALETTE)], label=name)
    for j, (name, v) in enumerate((levels or {}).items()):
        ax.axhline(v, color="0.3", lw=1, ls=(":", "--", "-.")[j % 3], label=name)
    ax.set(xlabel="PPO environment steps", ylabel="mixed value", title="What PPO steps buy")
    # curves and levels fill the panel's width: the legend goes under the axis
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=2, fontsize=10)


def ppo_curves_figure(curves: Mapping[str, Sequence], line: float, halfway: float, best_basis: float) -> plt.Figure:
    """Chapter 08's "What PPO steps buy": :func:`plot_ppo_curves` with three levels, the
    reference ``line``, the level ``halfway`` to it and the ``best_basis`` policy's value,
    the y-axis cut to the range where the levels are (from 0.2 below the lower of
    ``best_basis`` and 0 to 0.05 above the line): a curve that starts far below enters
    from the bottom."""
    fig, ax = plt.subplots(figsize=(7.5, 3.6))
    plot_ppo_curves(ax, curves, {"reference line": line, "halfway to the reference line": halfway,
                                 "best basis policy": best_basis})
    ax.set_ylim(min(best_basis, 0.0) - 0.2, line + 0.05)
    return fig


def plot_long_curves(ax: Axes, long: Mapping) -> None:
    """Line 6's long learning curves (:func:`companion.studies.search.long_curves`): each
    run thin, the mean over runs bold, with the start value, the halfway level and the
    reference line."""
    curves = long.get("curves") or {}
    if not curves:
        raise ValueError("long holds no curves: nothing to draw")
    at = np.asarray(long["eval_at"], float)
    for i, (name, c) in enumerate(curves.items()):
        c = np.asarray(c, float)
        if c.ndim != 2 or c.shape[1] != len(at):
            raise ValueError(f"curves[{name!r}] must be (runs, {len(at)} checkpoints), got {c.shape}")
        color = PALETTE[i % len(PALETTE)]
        for run in c:
            ax.plot(at, run, color=color, lw=0.8, alpha=0.45)
        ax.plot(at, c.mean(axis=0), "o-", ms=3, lw=2, color=color, label=f"{name} (mean of {len(c)} runs)")
    for j, (label, v) in enumerate((("reference line: " + long["line_name"], long["line"]),
                                    ("halfway to it", long["halfway"]),
                                    ("best basis policy at the start", long["start"]))):
        ax.axhline(v, color="0.3", lw=1, ls=("-", "--", ":")[j], label=label)
    ax.set(xlabel="episodes of line 6's fine-tuning (the best basis policy alone)", ylabel="mixed value",
           title="Line 6 run ten times as long")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=2, fontsize=10)
