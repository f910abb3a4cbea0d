"""Figures of the basis policies and of the Table 2 analogue (chapter 06)."""

from __future__ import annotations

import numpy as np

from companion.racing.basis import VARIANCE_KEPT, Clustering
from companion.racing.table2 import Table2


def plot_explained_variance(axes, c: Clustering, n: int = 10) -> None:
    """Left: explained variance per principal component, the components kept. Right: the
    mean silhouette of K-means against K, and the K chosen."""
    ev = c.explained[:n]
    ax = axes[0]
    ax.bar(np.arange(1, len(ev) + 1), ev, color="0.6", label="explained variance ratio")
    ax.plot(np.arange(1, len(ev) + 1), np.cumsum(ev), "o-", color="tab:blue", ms=3, label="cumulative")
    ax.axhline(VARIANCE_KEPT, color="tab:blue", ls=":", lw=1)
    ax.axvline(c.n_components + 0.5, color="tab:red", ls="--", lw=1, label=f"kept: {c.n_components} components")
    ax.set(xlabel="principal component", ylim=(0, 1.02))
    ax.legend(loc="center right", fontsize=10)
    ks = sorted(c.silhouette)
    axes[1].plot(ks, [c.silhouette[k] for k in ks], "o-", color="black")
    axes[1].plot(c.k, c.silhouette[c.k], "o", ms=10, mfc="none", color="tab:red", label=f"chosen K = {c.k}")
    axes[1].set(xlabel="number of clusters K", ylabel="mean silhouette", xticks=ks)
    axes[1].legend()


def plot_clusters(ax, c: Clustering, hidden: np.ndarray | None = None) -> None:
    """Records in the plane of the first two principal components, coloured by cluster
    (arm); ``hidden`` (diagnostic only) marks each record's true U by its marker."""
    for j in range(c.k):
        for u, marker in ((0, "o"), (1, "x")) if hidden is not None else ((None, "o"),):
            sel = (c.labels == j) if u is None else (c.labels == j) & (hidden == u)
            if not sel.any():
                continue
            lab = f"cluster {j} ($\\mu_{j}$)" + ("" if u is None else f", U = {u}")
            ax.scatter(*c.scores[sel].T, s=14, marker=marker, color=f"C{j}", alpha=0.7, label=lab,
                       facecolors="none" if marker == "o" else None)
    ax.set_xlabel("PC 1")
    ax.set_ylabel("PC 2")
    ax.legend(fontsize=10)


def plot_table2(ax, t: Table2, zoom: bool = False, legend: bool | str = True) -> None:
    """Per arm: the interval [l_k, h_k] of eq. (3) (thin) and of eq. (4) (thick), the observed
    mean E[V | mu_k] (open circle), the simulated E[V | do(mu_k)] +- 2 SE of the clone (red)
    and of the expert run without its context (black diamond), each at its own offset from
    the arm's tick so that no two markers overlap. ``zoom`` limits the axis to the means and
    the caps h_k, where the reversal of the trap shows (the lower bounds run off it); each
    panel is titled by what it shows. ``legend``: beside the axis (True), none (False), or
    ``"below"``, one for the whole figure under its panels."""
    for k in range(len(t.p)):
        first = k == 0
        ax.plot([k - 0.3] * 2, [t.lower3[k], t.upper3[k]], color="0.6", lw=2,
                label="$[l_k, h_k]$, eq. (3)" if first else None)
        ax.plot([k - 0.15] * 2, [t.lower[k], t.upper[k]], color="black", lw=5, alpha=0.5,
                label="$[l_k, h_k]$, eq. (4)" if first else None)
        ax.plot(k, t.empirical_mean[k], "o", mfc="white", color="tab:blue", ms=6,
                label="$E[V \\mid \\mu_k]$, data" if first else None)
        ax.errorbar(k + 0.15, t.true_value[k], yerr=2 * t.true_value_se[k], fmt="o", color="tab:red", ms=5,
                    capsize=3, label="$E[V \\mid do(\\mu_k)]$, clone $\\pm$ 2 SE" if first else None)
        ax.errorbar(k + 0.3, t.expert_value[k], yerr=2 * t.expert_value_se[k], fmt="D", color="black", ms=4,
                    capsize=3, label="$E[V \\mid do(\\mu_k)]$, expert $\\pm$ 2 SE" if first else None)
    ax.set_xticks(range(len(t.p)), [f"$\\mu_{k}$" for k in range(len(t.p))])
    ax.set_xlim(-0.6, len(t.p) - 0.4)
    ax.set_ylabel("return V")
    if zoom:
        shown = np.concatenate([t.empirical_mean, t.true_value, t.expert_value, t.upper])
        pad = 0.1 * (shown.max() - shown.min())
        ax.set_ylim(shown.min() - pad, shown.max() + pad)
        ax.set_title("zoomed on the means and caps", fontsize=10)
    else:
        ax.set_title("Theorem 1's intervals in full", fontsize=10)
    if legend == "below":   # one legend for a figure of panels, under them
        ax.figure.legend(*ax.get_legend_handles_labels(), loc="lower center", ncols=3, fontsize=9,
                         bbox_to_anchor=(0.5, 0.0))
    elif legend:
        ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=10)
