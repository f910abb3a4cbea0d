"""What chapter 08 reads off the racing map and the ceiling: where the trap holds along
P(U = 0), where Algorithm 1's cap gains or loses, whether the online runs agree with the
frozen-arm replay, and how much of the gap to the learner's ceiling line 6 closes.

Each function takes results that the cached stages made (the racing map's rows, the
online runs, the transfer experiment, the PPO learning curves) and returns numbers; no
stage imports this module, so changing it rebuilds nothing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pandas as pd

from companion.stats import mean_ci
from companion.studies import headroom

NEAR = 0.05
"""cells closer than this to the predicted crossing p* are not held to the prediction"""


def worse_share_rows(cells: list[dict]) -> pd.DataFrame:
    """The racing map's worse-arm-share rows (one per P(U = 0)), indexed by P(U = 0)."""
    frame = pd.DataFrame(cells)
    one = frame[frame.measure == "worse_share"].set_index("p_context").sort_index()
    if one.empty:
        raise ValueError("the racing map holds no worse_share rows")
    return one


def trap_crossing(one: pd.DataFrame, value_by_context: np.ndarray, at: float = 0.7) -> dict:
    """Where the trap should switch along P(U = 0), from the clones' values per track at
    P(U = 0) = ``at``: the mixed value p V_k(0) + (1 - p) V_k(1) of each clone is linear
    in p, so the clone that looks best in the data (the greedy arm) and the truly best one
    trade places at the p* where their lines cross; below p* the trap holds.

    Returns ``p_star`` (NaN when the two arms are one), ``trap_ps`` and ``no_trap_ps``
    (the cells with and without the trap), ``far_ok`` (every cell farther than
    :data:`NEAR` from p* falls on the side p* predicts) and ``near_ok`` (every cell does).
    """
    row = one.loc[at]
    g, b = int(row.greedy_arm), int(row.best_arm)
    by_u = np.asarray(value_by_context, float)
    slope = by_u[:, 0] - by_u[:, 1]                     # d/dp of p V(0) + (1 - p) V(1)
    p_star = float((by_u[b, 1] - by_u[g, 1]) / (slope[g] - slope[b])) if g != b else math.nan
    predicted = one.index < p_star
    far = np.abs(one.index - p_star) > NEAR
    return {"p_star": p_star, "trap_ps": [float(p) for p in one.index[one.trap.astype(bool)]],
            "no_trap_ps": [float(p) for p in one.index[~one.trap.astype(bool)]],
            "far_ok": bool((one.trap[far] == predicted[far]).all()),
            "near_ok": bool((one.trap == predicted).all())}


def clear_effects(one: pd.DataFrame) -> dict:
    """The cells where Algorithm 1 puts fewer episodes on the worse arm than plain UCB
    beyond the 95% interval (``gain_ps``: its upper end below zero), those where it puts
    more (``loss_ps``), and whether every gain falls where the trap holds."""
    gain = [float(p) for p in one.index if one.loc[p, "hi"] < 0]
    loss = [float(p) for p in one.index if one.loc[p, "lo"] > 0]
    return {"gain_ps": gain, "loss_ps": loss, "gains_at_trap": all(bool(one.loc[p, "trap"]) for p in gain)}


def online_vs_frozen(online: Mapping[float, dict], one: pd.DataFrame) -> pd.DataFrame:
    """Per P(U = 0) with online runs (``online[p]["share_diff"]``: Algorithm 1 less plain
    UCB per trial, with PPO improving the arms), the online mean and 95% interval beside
    the frozen-arm replay's, whether the two have the same sign and whether the online
    interval contains the frozen estimate."""
    rows = {}
    for p, on in online.items():
        m, lo, hi = mean_ci(on["share_diff"])
        frozen = one.loc[p]
        rows[float(p)] = {"online": (m, lo, hi), "frozen": (float(frozen.estimate), float(frozen.lo), float(frozen.hi)),
                          "same sign": bool(np.sign(m) == np.sign(frozen.estimate)),
                          "contains": bool(lo <= frozen.estimate <= hi), "trials": int(on["trials"])}
    return pd.DataFrame(rows).T.rename_axis("P(U = 0)")


def gap_closed(final: np.ndarray, best_basis: float, line: float) -> tuple[float, float, float]:
    """Mean share of the gap from the best basis policy to the reference ``line`` that the
    output policies (``final``, one per trial) close, with its 95% t interval."""
    return mean_ci(headroom.gap_closed(final, best_basis, line))


def halfways(curves: Mapping[str, list], best_basis: float, line: float, mean_length: float) -> dict[str, dict]:
    """Per PPO learning curve, what reaching halfway from the best basis policy to ``line``
    takes along it (:func:`companion.studies.headroom.halfway`)."""
    return {n: headroom.halfway(c, best_basis, line, mean_length) for n, c in curves.items()}


def fastest(half: Mapping[str, dict]) -> tuple[str, dict]:
    """Of :func:`halfways`' records, the curve that gets there first from below (a curve
    that starts there took nothing to reach it) and its record; when none gets there, the
    record says so (``reached`` False) and its ``budget`` is the longest curve's."""
    if not half:
        raise ValueError("no learning curve to read")
    climbs = [n for n in half if not half[n].get("at_start")] or list(half)
    name = min(climbs, key=lambda n: half[n]["steps"])
    best = dict(half[name])
    if not best["reached"]:
        best["budget"] = max(h["budget"] for h in half.values())
    return name, best


def long_rows(long: Mapping) -> dict[str, dict]:
    """Per scheme of :func:`companion.studies.search.long_curves`: its final value with a
    95% t interval over the runs, the best checkpoint of the mean curve, the share of the
    gap from the start to the reference line that the mean curve closes at its end, and
    the first episode at which the mean curve reaches halfway (``inf`` if it never does
    within ``budget`` episodes)."""
    at, start, line = np.asarray(long["eval_at"]), float(long["start"]), float(long["line"])
    if not line > start:
        raise ValueError(f"the reference line {line} must lie above the start value {start}")
    rows = {}
    for name, c in long["curves"].items():
        c = np.asarray(c, float)
        mean = c.mean(axis=0)
        hit = np.flatnonzero(mean >= long["halfway"])
        rows[name] = {"final": mean_ci(c[:, -1]) if len(c) > 1 else (float(c[0, -1]),) * 3,
                      "peak": (float(mean.max()), float(at[int(mean.argmax())])),
                      "closed": float((mean[-1] - start) / (line - start)),
                      "halfway_at": float(at[hit[0]]) if len(hit) else math.inf,
                      "budget": float(at[-1]), "runs": int(len(c))}
    return rows
