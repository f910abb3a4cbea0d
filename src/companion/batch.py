"""Algorithm 1's arm selection on many runs at once, with NumPy.

:func:`simulate` is lines 1-8 of Algorithm 1 (Liu et al., 2021) as
:class:`companion.ucb.CausalUCB` runs them, on ``S`` runs side by side: the same
floating-point operations in the same order, so it reproduces ``CausalUCB``'s arm
sequences exactly (``tests/test_study.py``). The bandit chapters and the map of
chapter 08 (:mod:`companion.study`) run thousands of seeds through it in seconds.
"""

from __future__ import annotations

import math

import numpy as np

from .ucb import TIE_RULES

def _log_table(horizon: int) -> np.ndarray:
    # f(i) = log i with math.log, the very function CausalUCB calls (np.log may differ by an ulp)
    return np.array([0.0] + [math.log(i) for i in range(1, horizon + 1)])


def simulate(values: np.ndarray, lower=None, upper=None, scale: float = 1.0, tie: str = "mean",
             tie_draws: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Algorithm 1's arm selection (lines 1-8, running means, ``f(i) = log i``) on many runs at once.

    :param values: the return arm ``k`` would pay in round ``t`` of run ``s``, shape ``(S, T, K)``.
    :param lower: ``l_k``, shape ``(K,)`` or ``(S, K)``; default ``-inf`` (plain UCB).
    :param upper: ``h_k``, same shapes; default ``+inf``.
    :param scale: ``H_k = V_hat_k + sqrt(2 scale log(i) / T_k)``, as in ``CausalUCB``.
    :param tie: ``"mean"``, ``"random"`` or ``"index"``, as in ``CausalUCB``.
    :param tie_draws: uniforms in ``[0, 1)``, shape ``(S, T)``, for ``tie="random"``: a tie
        among ``n`` arms in round ``t`` goes to the ``floor(u * n)``-th of them.
    :returns: ``arms`` (S, T), ``changed`` (S, T) whether the capped choice differs from the
        plain argmax of ``H_k`` in that state, ``tied`` (S, T) whether several arms shared the
        highest capped index, ``active`` (S, K) the arms left by line 1.
    """
    values = np.asarray(values, dtype=float)
    if values.ndim != 3 or 0 in values.shape:
        raise ValueError(f"values must have shape (runs, rounds, arms), got {values.shape}")
    S, T, K = values.shape
    if tie not in TIE_RULES:
        raise ValueError(f"tie={tie!r} is not one of {TIE_RULES}")
    if not (np.isfinite(scale) and scale > 0):
        raise ValueError(f"scale={scale} must be a finite number > 0")
    lo = np.broadcast_to(np.full(K, -np.inf) if lower is None else np.asarray(lower, float), (S, K))
    hi = np.broadcast_to(np.full(K, np.inf) if upper is None else np.asarray(upper, float), (S, K))
    if np.any(lo > hi):
        raise ValueError("lower > upper for some arm: the bounds disagree")
    if tie == "random":
        if tie_draws is None or np.shape(tie_draws) != (S, T):
            raise ValueError(f"tie='random' needs tie_draws of shape {(S, T)}")
        tie_draws = np.asarray(tie_draws, dtype=float)
    # line 1: remove every arm k with h_k < l_max
    active = ~(hi < lo.max(axis=1, keepdims=True))
    n_active = active.sum(axis=1)
    cap = np.where(active, hi, -np.inf)
    flog = _log_table(T)
    means, counts = np.zeros((S, K)), np.zeros((S, K), dtype=np.int64)
    arms = np.empty((S, T), dtype=np.int8 if K < 128 else np.int64)
    changed, tied = np.zeros((S, T), dtype=bool), np.zeros((S, T), dtype=bool)
    rows = np.arange(S)
    with np.errstate(divide="ignore", invalid="ignore"):
        for t in range(T):
            unpulled = active & (counts == 0)
            line2 = unpulled.any(axis=1)           # line 2: each remaining arm once, in order
            i = np.maximum(t - n_active + 1, 1)    # the paper's episode index
            f = flog[np.minimum(i, T)]
            # eq. (2): H_k(i) = V_hat_k(i-1) + sqrt(2 scale f(i) / T_k(i-1))
            H = np.where(counts > 0, means + np.sqrt(2.0 * scale * f[:, None] / counts), np.inf)
            H = np.where(active, H, -np.inf)
            capped = np.minimum(H, cap)              # line 4: min{H_k, h_k}
            best = capped.max(axis=1, keepdims=True)
            ties = capped == best                    # line 5: argmax, then the tie rule
            n_ties = ties.sum(axis=1)
            if tie == "index":
                k = ties.argmax(axis=1)
            elif tie == "mean":
                m = np.where(ties, means, -np.inf)
                k = (ties & (means == m.max(axis=1, keepdims=True))).argmax(axis=1)
            else:
                j = np.floor(tie_draws[:, t] * n_ties).astype(np.int64)
                k = (np.cumsum(ties, axis=1) > j[:, None]).argmax(axis=1)
            k = np.where(line2, unpulled.argmax(axis=1), k)
            changed[:, t] = ~line2 & (H.argmax(axis=1) != k)
            tied[:, t] = ~line2 & (n_ties > 1)
            v = values[rows, t, k]
            c, mk = counts[rows, k], means[rows, k]
            means[rows, k] = np.where(c == 0, v, mk + (v - mk) / (c + 1))  # line 7, running mean
            counts[rows, k] = c + 1                                       # line 8
            arms[:, t] = k
    return {"arms": arms, "changed": changed, "tied": tied, "active": active}
