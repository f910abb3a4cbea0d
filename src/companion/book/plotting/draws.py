"""The draws chapter's figure: each claim's effect per draw beside its pooled interval."""

from __future__ import annotations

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
