"""Algorithm 1's arm selection on many runs at once, with NumPy.

:func:`simulate_bandits` is lines 1-8 of Algorithm 1 (Liu et al., 2021) as
:class:`companion.ucb.CausalUCB` runs them, on ``S`` runs side by side: the same
floating-point operations in the same order, so it reproduces ``CausalUCB``'s arm
sequences exactly (``tests/test_study.py``). The bandit chapters and the map of
chapter 08 (:mod:`companion.studies.study`) run thousands of seeds through it in seconds.
"""

from __future__ import annotations


import numpy as np

from companion.ucb import MEAN_RULES, TIE_RULES, log_explore


def _explore_table(explore, horizon: int) -> np.ndarray:
    # f(1..T) from the very function CausalUCB calls, one Python call per episode index
    # (np.log instead of math.log may differ by an ulp); entry 0 is never used
    f = np.array([0.0] + [float(explore(i)) for i in range(1, horizon + 1)])
    bad = np.flatnonzero(~(np.isfinite(f) & (f >= 0)))
    if len(bad):
        raise ValueError(f"explore({int(bad[0])})={f[bad[0]]} must be finite and >= 0")
    return f


def _first(flags: list[np.ndarray]) -> np.ndarray:
    """Per run, the first arm whose flag is set (0 if none), as ``argmax`` along the arms."""
    k = np.zeros(flags[0].shape, dtype=np.int64)
    for a in range(len(flags) - 1, 0, -1):
        k = np.where(flags[a], a, k)
    return np.where(flags[0], 0, k)


def _argmax(columns: list[np.ndarray]) -> np.ndarray:
    """Per run, the first arm with the largest value, as ``argmax`` along the arms."""
    k, top = np.zeros(columns[0].shape, dtype=np.int64), columns[0]
    for a in range(1, len(columns)):
        better = columns[a] > top
        k, top = np.where(better, a, k), np.where(better, columns[a], top)
    return k


def simulate_bandits(values: np.ndarray, lower=None, upper=None, scale: float = 1.0, tie: str = "mean",
             tie_draws: np.ndarray | None = None, explore=log_explore,
             mean_rule: str = "running") -> dict[str, np.ndarray]:
    """Algorithm 1's arm selection (lines 1-8) on many runs at once.

    :param values: the return arm ``k`` would pay in round ``t`` of run ``s``, shape ``(S, T, K)``.
    :param lower: ``l_k``, shape ``(K,)`` or ``(S, K)``; default ``-inf`` (plain UCB).
    :param upper: ``h_k``, same shapes; default ``+inf``.
    :param scale: ``H_k = V_hat_k + sqrt(2 scale log(i) / T_k)``, as in ``CausalUCB``.
    :param tie: ``"mean"``, ``"random"`` or ``"index"``, as in ``CausalUCB``.
    :param tie_draws: uniforms in ``[0, 1)``, shape ``(S, T)``, for ``tie="random"``: a tie
        among ``n`` arms in round ``t`` goes to the ``floor(u * n)``-th of them.
    :param explore: ``f(i)``, as in ``CausalUCB`` (default ``log i``).
    :param mean_rule: line 7, ``"running"`` or ``"paper"``, as in ``CausalUCB``.
    :returns: ``arms`` (S, T), ``changed`` (S, T) whether the capped choice differs from the
        plain argmax of ``H_k`` in that state, ``tied`` (S, T) whether several arms shared the
        highest capped index, ``active`` (S, K) the arms left by line 1, ``means`` (S, K)
        ``V_hat_k`` after the last round (NaN for an arm never pulled).
    """
    values = np.asarray(values, dtype=float)
    if values.ndim != 3 or 0 in values.shape:
        raise ValueError(f"values must have shape (runs, rounds, arms), got {values.shape}")
    S, T, K = values.shape
    if tie not in TIE_RULES:
        raise ValueError(f"tie={tie!r} is not one of {TIE_RULES}")
    if not (np.isfinite(scale) and scale > 0):
        raise ValueError(f"scale={scale} must be a finite number > 0")
    if mean_rule not in MEAN_RULES:
        raise ValueError(f"mean_rule={mean_rule!r} is not one of {MEAN_RULES}")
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
    flog = _explore_table(explore, T)
    # V_hat_k and T_k arm by arm, (K, S): every step below works on one arm's column of all
    # runs at once (a loop over the K arms instead of reductions along a short axis: the
    # same comparisons and the same arithmetic, several times faster)
    M, C = np.zeros((K, S)), np.zeros((K, S), dtype=np.int64)
    M_flat, C_flat = M.reshape(-1), C.reshape(-1)
    act, capT = active.T.copy(), cap.T.copy()
    masked = [not a.all() for a in act]         # arms that line 1 removed in some run
    line2_rounds = int(n_active.max())          # after these, line 2 is over in every run
    arms = np.empty((S, T), dtype=np.int8 if K < 128 else np.int64)
    changed, tied = np.zeros((S, T), dtype=bool), np.zeros((S, T), dtype=bool)
    rows = np.arange(S)
    step = 2.0 * scale
    with np.errstate(divide="ignore", invalid="ignore"):
        for t in range(T):
            i = np.maximum(t - n_active + 1, 1)    # the paper's episode index
            g = step * flog[np.minimum(i, T)]
            # eq. (2): H_k(i) = V_hat_k(i-1) + sqrt(2 scale f(i) / T_k(i-1)); +inf if unpulled
            H = [M[a] + np.sqrt(g / C[a]) for a in range(K)]
            if t < line2_rounds:
                H = [np.where(C[a] > 0, H[a], np.inf) for a in range(K)]
            H = [np.where(act[a], H[a], -np.inf) if masked[a] else H[a] for a in range(K)]
            capped = [np.minimum(H[a], capT[a]) for a in range(K)]   # line 4: min{H_k, h_k}
            best = capped[0]
            for a in range(1, K):
                best = np.maximum(best, capped[a])
            ties = [capped[a] == best for a in range(K)]           # line 5: argmax, then the tie rule
            n_ties = sum(x.astype(np.int64) for x in ties)
            if tie == "index":
                k = _first(ties)
            elif tie == "mean":
                top = np.where(ties[0], M[0], -np.inf)
                for a in range(1, K):
                    top = np.maximum(top, np.where(ties[a], M[a], -np.inf))
                k = _first([ties[a] & (M[a] == top) for a in range(K)])
            else:
                j = np.floor(tie_draws[:, t] * n_ties).astype(np.int64)
                cum, hits = np.zeros(S, dtype=np.int64), []
                for a in range(K):
                    cum = cum + ties[a]
                    hits.append(cum > j)
                k = _first(hits)
            if t < line2_rounds:                    # line 2: each remaining arm once, in order
                unpulled = [act[a] & (C[a] == 0) for a in range(K)]
                line2 = np.logical_or.reduce(unpulled)
                k = np.where(line2, _first(unpulled), k)
                changed[:, t] = ~line2 & (_argmax(H) != k)
                tied[:, t] = ~line2 & (n_ties > 1)
            else:
                changed[:, t] = _argmax(H) != k
                tied[:, t] = n_ties > 1
            v = values[rows, t, k]
            idx = k * S + rows
            c, mk = C_flat[idx], M_flat[idx]
            if mean_rule == "running":                                        # line 7, running mean
                M_flat[idx] = np.where(c == 0, v, mk + (v - mk) / (c + 1))
            else:                                 # line 7 as printed, with the episode index i
                M_flat[idx] = np.where(c == 0, v, v / (i + 1) + i / (i + 1) * mk)
            C_flat[idx] = c + 1                                               # line 8
            arms[:, t] = k
    means, counts = M.T, C.T
    return {"arms": arms, "changed": changed, "tied": tied, "active": active,
            "means": np.where(counts > 0, means, np.nan)}
