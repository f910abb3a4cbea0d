"""The draws chapter's figure: each claim's effect per draw beside its pooled interval."""

from __future__ import annotations

import textwrap

import matplotlib.pyplot as plt
import numpy as np

from companion.book.claims import words
from companion.book.plotting import use_style


def plot_claims_by_draw(pooled: dict, names: list[str] | None = None):
    """One row per claim: each draw's estimate with its within-draw 95% interval (dots and
    thin bars, one colour per draw) and the pooled 95% interval over draws (the thick grey
    bar), less the claim's threshold (0, or 0.5 for "closes half the gap"), each row scaled
    by its own largest magnitude so that claims in other units share an axis; the zero line
    is the threshold each claim is judged against."""
    use_style()
    names = names or list(pooled["claims"])
    fig, ax = plt.subplots(figsize=(6.8, 0.55 * len(names) + 1.4))
    colors = plt.cm.viridis(np.linspace(0.1, 0.85, pooled["draws"]))
    for row, name in enumerate(names):
        c = pooled["claims"][name]
        t = float(c.get("threshold", 0.0))
        y = len(names) - 1 - row
        spans = [abs(v - t) for lo_hi in c["within_draw"] for v in lo_hi if v is not None and np.isfinite(v)]
        scale = max(spans + [abs(c["lo"] - t), abs(c["hi"] - t), 1e-12])
        ax.plot([(c["lo"] - t) / scale, (c["hi"] - t) / scale], [y, y], color="0.6", lw=6, solid_capstyle="butt",
                label="pooled 95% interval over draws" if row == 0 else None)
        for d, (est, (lo, hi)) in enumerate(zip(c["per_draw"], c["within_draw"])):
            dy = (d - (pooled["draws"] - 1) / 2) * 0.12
            est = est - t
            lo = lo - t if lo is not None and np.isfinite(lo) else est
            hi = hi - t if hi is not None and np.isfinite(hi) else est
            ax.plot([lo / scale, hi / scale], [y + dy, y + dy], color=colors[d], lw=1)
            ax.plot(est / scale, y + dy, "o", ms=4, color=colors[d],
                    label=f"draw {pooled['seeds'][d]} and its 95% interval" if row == 0 else None)
    ax.axvline(0, color="black", lw=0.8)
    ax.set_yticks(range(len(names)), [words(n) for n in reversed(names)], fontsize=9)
    ax.set_xlabel("effect less its threshold, divided by the row's largest magnitude")
    ax.grid(axis="y", visible=False)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12 - 0.6 / len(names)), ncol=3, fontsize=9)
    fig.tight_layout()
    return fig


VERDICT_COLORS = {"holds": "tab:green", "refuted": "tab:red", "not established": "0.45"}
"""a draw's verdict on its own trials -> the colour of its row in a forest"""


def _finite(v) -> bool:
    return v is not None and bool(np.isfinite(v))


def plot_forest(pooled: dict, name: str, ax=None):
    """A forest of one claim pooled over draws (``pooled["claims"][name]``,
    :func:`companion.studies.draws.pooled`): one row per draw, its estimate with its
    within-draw 95% interval, coloured by that draw's own verdict (:data:`VERDICT_COLORS`;
    an unbounded interval is drawn as the dot alone), then the DerSimonian-Laird
    random-effects estimate (open diamond, where two draws have a standard error) and last
    the pooled row, the mean over draws with its 95% t interval (the verdict over draws),
    in the claim's own units, labelled with the verdict over draws; the dashed line is the
    claim's threshold. The title gives the claim's words, the three counts and I-squared
    (a dash where fewer than two draws have a within-draw standard error)."""
    use_style()
    c = pooled["claims"][name]
    if ax is None:
        _, ax = plt.subplots(figsize=(4.2, 0.32 * (c["draws"] + 2) + 1.0))
    n = c["draws"]
    for d, (est, (lo, hi), v) in enumerate(zip(c["per_draw"], c["within_draw"], c["verdicts"])):
        y = n + 1 - d
        if _finite(lo) and _finite(hi):
            ax.plot([lo, hi], [y, y], color=VERDICT_COLORS[v], lw=1.4)
        ax.plot(est, y, "o", ms=4.5, color=VERDICT_COLORS[v])
    if c.get("re_estimate") is not None:
        ax.plot([c["re_lo"], c["re_hi"]], [1, 1], color="0.3", lw=1.4)
        ax.plot(c["re_estimate"], 1, "D", ms=6, mfc="white", mec="0.2")
    if _finite(c["lo"]) and _finite(c["hi"]):
        ax.plot([c["lo"], c["hi"]], [0, 0], color="black", lw=3.5, solid_capstyle="butt")
    ax.plot(c["estimate"], 0, "D", ms=7, color="black")
    ax.axvline(c.get("threshold", 0.0), color="0.3", lw=0.8, ls="--")
    labels = [f"seed {s}" for s in pooled["seeds"]] + ["random effects (DL)", f"pooled: {c['verdict']}"]
    ax.set_yticks(range(n + 1, -1, -1), labels, fontsize=8)
    ax.set_ylim(-0.7, n + 1.7)
    ax.grid(axis="y", visible=False)
    ax.tick_params(axis="x", labelsize=8)
    i2 = "—" if c.get("i2") is None else f"{c['i2']:.0%}"
    ax.set_title(f"{textwrap.fill(words(name), 50)}\n{c['holds_in']} hold, "
                 f"{c['unsettled_in']} not established, {c['refuted_in']} refuted; I² {i2}", fontsize=8, loc="left")
    if c.get("unit"):
        ax.set_xlabel(c["unit"], fontsize=8)
    return ax.figure


def plot_forests(pooled: dict, names: list[str] | None = None, ncols: int = 2):
    """:func:`plot_forest` for each claim of ``pooled`` (all by default), a grid of small
    forests ``ncols`` wide, with one legend of the draws' verdicts below."""
    use_style()
    names = names or list(pooled["claims"])
    rows = -(-len(names) // ncols)
    height = (0.3 * (pooled["draws"] + 2) + 1.35) * rows + 0.7   # 0.7 in for the legend
    fig, axes = plt.subplots(rows, ncols, figsize=(4.3 * ncols, height), squeeze=False)
    for ax, name in zip(axes.flat, names):
        plot_forest(pooled, name, ax=ax)
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    handles = [plt.Line2D([], [], color=col, marker="o", lw=1.4, label=f"a draw where it {v}"
                          if v != "not established" else "a draw where it is not established")
               for v, col in VERDICT_COLORS.items()]
    handles += [plt.Line2D([], [], color="0.2", marker="D", mfc="white", lw=1.4, label="random effects (DL), 95%"),
                plt.Line2D([], [], color="black", marker="D", lw=3.5, label="pooled over draws, 95% t interval")]
    fig.tight_layout(rect=(0, 0.7 / height, 1, 1))
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8.5, frameon=False)
    return fig
