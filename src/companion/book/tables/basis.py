"""Chapter 06's tables: the trajectory features, the clones, and Table 2 (ours beside the
paper's, its two readings, and the range check of its bounds)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from companion.book.formatting import arm, figures, symbol_label
from companion.paper import PAPER_TABLE2
from companion.racing import env as racing
from companion.racing.experts import TRACK_NAMES


def feature_label(name: str) -> str:
    """A trajectory feature of ``basis.trajectory_features`` in words: "q90[2]" -> "90th
    percentile of last action 0: keep speed"."""
    stats = {"mean": "mean", "std": "spread", "q10": "10th percentile", "q50": "median", "q90": "90th percentile"}
    if "[" not in name:
        return name
    stat, index = name[:-1].split("[")
    return f"{stats.get(stat, stat)} of {racing.OBSERVATION[int(index)]}"


def loadings_frame(loadings) -> pd.DataFrame:
    """``basis.top_loadings`` as a table: each feature in words and its weight."""
    return pd.DataFrame({"weight": [figures(w, 2) for _, w in loadings]},
                        index=pd.Index([feature_label(n) for n, _ in loadings], name="feature"))


def policy_label(name: str) -> str:
    """A policy's code name as the book's tables name it: mu_0 -> μ₀ (clone), pi_DI ->
    direct imitation (π_DI), expert_1 -> expert, curved track."""
    if name.startswith("mu_"):
        return f"{arm(name[3:])} (clone)"
    if name.startswith("expert_"):
        return f"expert, {TRACK_NAMES[int(name[7:])]} track"
    return {"pi_DI": "direct imitation (π_DI)"}.get(name, name)


def clone_report_frame(b, episodes: int | None = None):
    """Held-out action accuracy and return per track (finish rate) of every clone and expert;
    with ``episodes`` (the forced-track episodes per track behind them) the track columns
    say how many, so that they are not read as another table's estimate of the same value."""
    runs = "" if episodes is None else f" ({episodes:,} episodes)"
    rows = {}
    for name, per_track in b.track_returns.items():
        test, train = b.accuracy.get(name, [float("nan")] * 2)
        rows[policy_label(name)] = {
            "held-out accuracy": figures(test, 2) if np.isfinite(test) else "",
            "train accuracy": figures(train, 2) if np.isfinite(train) else "",
            **{f"V, {TRACK_NAMES[u]} track{runs}": figures(v) for u, (v, _) in enumerate(per_track)},
            **{f"finished, {TRACK_NAMES[u]} track": f"{f:.0%}" for u, (_, f) in enumerate(per_track)}}
    return pd.DataFrame(rows).T.rename_axis("policy")


TABLE2_ROWS = {"p": "P(μₖ), share of the records", "empirical_mean": "E[V | μₖ], mean in the data",
               "true_value": "E[V | do(μₖ)], clone run", "true_value_se": "standard error of the clone run",
               "expert_value": "E[V | do(μₖ)], expert run", "lower": "lₖ, lower bound",
               "upper": "hₖ, eq. (4)", "upper3": "hₖ, eq. (3)"}
"""Table2 field -> row label; the paper prints the mean, one true value, lₖ and hₖ (eq. (4))."""


PAPER_FIELDS = {"empirical_mean": "empirical_mean", "expert_value": "true_value", "lower": "lower",
                "upper": "upper"}
"""Table2 field -> the paper's printed row beside it: its one "true value" is the expert's run
(its Sec. 4), so it sits beside ``expert_value``; the clones' values have no printed twin."""


def table2_frame(t, paper: bool = True):
    """The Table 2 analogue for reading: one row per quantity, one column per basis policy
    (ours, and the paper's printed value beside it, blank where it prints none); the
    paper's one "true value" row is set beside the experts' values, as its text defines it."""
    cols = {}
    for k in range(len(t.p)):
        cols[f"{arm(k)}, ours"] = {label: figures(float(getattr(t, f)[k])) for f, label in TABLE2_ROWS.items()}
        if paper and k < 2:
            cols[f"{arm(k)}, paper"] = {TABLE2_ROWS[f]: figures(PAPER_TABLE2[q][k]) for f, q in PAPER_FIELDS.items()}
    return pd.DataFrame(cols).reindex(list(TABLE2_ROWS.values())).fillna("").rename_axis("Table 2")


def table2_readings(t) -> pd.DataFrame:
    """Table 2's two readings side by side (the true value as the experts' run without
    their context, the paper's reading, and as the clones' run, the deployed policies): the
    arm with the highest mean in the data, the arm with the highest true value, and
    whether eqs. (3) and (4) both contain every true value."""
    readings = {"experts (the paper's reading)": t.expert_value, "clones (deployed)": t.true_value}
    contains = {n: bool(np.all((t.lower <= v) & (v <= t.upper)) and np.all((t.lower3 <= v) & (v <= t.upper3)))
                for n, v in readings.items()}
    return pd.DataFrame({
        "highest mean in the data": arm(int(np.argmax(t.empirical_mean))),
        "highest true value": {n: arm(int(np.argmax(v))) for n, v in readings.items()},
        "bounds (3) and (4) contain the true values": {n: "yes" if ok else "no" for n, ok in contains.items()},
    }).rename_axis("true value of")


def range_frame(frame: pd.DataFrame) -> pd.DataFrame:
    """``companion.studies.ranges.range_comparison`` for reading: three significant figures, a yes/no column."""
    out = frame.copy()
    for col in out.columns:
        if out[col].dtype == bool or col == "bounds hold":
            out[col] = np.where(out[col].astype(bool), "yes", "no")
        else:
            out[col] = [figures(float(v)) for v in out[col]]
    return out.rename(columns=symbol_label, index=lambda n: n.replace("paper-implied V_l", "Vₗ implied by the paper's Table 2"))
