"""Intersected bounds: line 1 of Algorithm 1 at work (chapter 08).

The bounds of one expert dataset never let line 1 remove an arm (chapter 03). Several
datasets recorded in the *same* world (the same P(U)) each give valid bounds, so their
intersection is valid too, and it can prune. Here the expert's eq. (4) bounds on
Example 1 (Liu et al., 2021) are intersected with the eq. (3) bounds of two
context-blind, cautious drivers, each of which plays one arm in a share ``q`` of its
episodes; :func:`prune_threshold` is the share above which line 1 removes the worse arm.
"""

from __future__ import annotations

import numpy as np

from companion.bandit.model import BanditModel
from companion.bandit.batch import simulate_bandits
from companion.studies.study import (DATA_SEED, NOISE, Cell, StudyBudget, factors, Runs, data_bounds, ratio_interval,
                    regret_of, value_range, windows)

def cautious_driver(model: BanditModel, arm: int, share: float) -> BanditModel:
    """The same world with a context-blind driver who plays ``arm`` with probability ``share``."""
    if not 0 <= share <= 1:
        raise ValueError(f"share={share!r} must lie in [0, 1]")
    K = model.n_arms
    row = np.full(K, (1 - share) / (K - 1))
    row[arm] = share
    return BanditModel(model.p_context, model.rewards, np.tile(row, (model.n_contexts, 1)))


def prune_threshold(model: BanditModel, noise: float = NOISE) -> float:
    """Derived: the share q above which intersected bounds prune the worse arm (exact data).

    A context-blind driver who plays arm ``k`` with probability ``q`` gives eq. (3)
    ``h_k = q E[r|do(k)] + (1 - q) V_u`` and ``l_k = q E[r|do(k)] + (1 - q) V_l``; with one
    such driver per arm, line 1 removes the worse arm ``w`` when
    ``q v_w + (1 - q) V_u < q v_b + (1 - q) V_l``, i.e. ``q > (V_u - V_l) / (V_u - V_l + v_b - v_w)``.
    """
    v_l, v_u = value_range(model, noise)
    v = model.interventional_means()
    return float((v_u - v_l) / (v_u - v_l + v.max() - v.min()))


SHARES = (0.8, 0.9, 0.94, 0.95, 0.97, 0.99)


def grid_intersected(B: StudyBudget, shares=SHARES, scale: float = 144.0,
                     runs: Runs | None = None) -> list[dict]:
    """Intersected bounds: the expert's eq. (4) bounds with eq. (3) bounds of two cautious drivers.

    Each driver ignores the context and plays one arm with probability ``share``; each of
    the three datasets has ``B.records`` records per seed, from the world of Example 1, so
    every bound is valid for the learner. Line 1 prunes when the share exceeds
    :func:`prune_threshold`; below it, the driver of the worse arm still caps that arm.
    """
    runs = runs or Runs(range(B.seeds), B.horizon)
    base = Cell(scale=scale)
    model = base.model()
    truth = model.interventional_means()
    best, sub = int(truth.argmax()), int(truth.argmin())
    values, ucb = runs.values(model), runs.ucb(model, scale)
    rows = []
    for q in shares:
        sources = [runs.bounds(model, B.records, "eq4")]
        for j, arm in enumerate((best, sub)):
            driver = cautious_driver(model, arm, q)
            seeds = [DATA_SEED * (j + 2) + s for s in runs.seeds]
            sources.append(data_bounds(driver, B.records, seeds, "eq3"))
        lower = np.max([lo for lo, _ in sources], axis=0)
        upper = np.min([hi for _, hi in sources], axis=0)
        # sampled bounds are valid only up to sampling error: where the datasets disagree
        # (an empty intersection), we pin the arm at the midpoint and count the run
        disagree = lower > upper
        mid = (lower + upper) / 2
        lower, upper = np.where(disagree, mid, lower), np.where(disagree, mid, upper)
        out = simulate_bandits(values, lower, upper, scale=scale, tie="mean")
        alg = regret_of(model, out["arms"])
        est, lo, hi = ratio_interval(alg, ucb, B.boot)
        h = upper.mean(axis=0)
        rows.append({**factors(base, B), "panel": "intersected", "share": float(q),
                     "gap": float(truth[1] - truth[0]), "best_arm": best,
                     "estimate": est, "lo": lo, "hi": hi, "n": len(runs.seeds), "horizon": runs.horizon,
                     "regret_alg1": float(alg.mean()), "regret_ucb": float(ucb.mean()),
                     "h_best": float(h[best]), "h_sub": float(h[sub]), "value_best": float(truth[best]),
                     "l_best": float(lower.mean(axis=0)[best]),
                     "helps_until": float(np.minimum(windows(lower, upper, truth, scale, 100 * runs.horizon)[0],
                                                     runs.horizon).mean()),
                     "pruned": float((~out["active"]).any(axis=1).mean()),
                     "changed": float(out["changed"].mean()), "tied": float(out["tied"].mean()),
                     "prune_threshold": prune_threshold(model),
                     "disagree": float(disagree.any(axis=1).mean())})
    return rows
