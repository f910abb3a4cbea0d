"""Causal bounds on the value of a basis policy (Theorem 1 of Liu et al., 2021).

The expert's records ``{m_i, V_i}`` say which basis policy ``mu_k`` produced episode
``i`` and what it returned; the context ``U`` is not recorded. The value of running
``mu_k`` on every episode, ``E[V | do(mu_k)]``, is then not identified, but it is bounded:

* eq. (3), always (returns in ``[V_l, V_u]``)::

      E[V|mu_k] P(mu_k) + (1 - P(mu_k)) V_l  <=  E[V|do(mu_k)]
                                             <=  E[V|mu_k] P(mu_k) + (1 - P(mu_k)) V_u

* eq. (4), if on the records where the expert ran ``mu_k`` no other basis policy would
  have done better in expectation (``E[V|mu_j, R_mu=k] <= E[V|mu_k, R_mu=k]``)::

      same lower bound  <=  E[V|do(mu_k)]  <=  sum_j E[V|mu_j] P(mu_j)  (= E[V])

Both bounds share :func:`_theorem1`; :func:`causal_bounds` feeds it the empirical
``P(mu_k)`` and ``E[V|mu_k]`` of data, :func:`bounds_from_probabilities` exact ones.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

__all__ = ["causal_bounds", "bounds_from_probabilities", "empirical_summary",
           "intersect_bounds", "invert_lower_bounds"]


def _theorem1(p: np.ndarray, mean: np.ndarray, v_min: float, v_max: float,
              expert_optimal: bool) -> tuple[np.ndarray, np.ndarray]:
    """Theorem 1 from ``p[k] = P(mu_k)`` and ``mean[k] = E[V|mu_k]`` (NaN allowed where p=0)."""
    observed = np.where(p > 0, p * np.nan_to_num(mean), 0.0)  # E[V|mu_k] P(mu_k), eq. (5)
    lower = observed + (1.0 - p) * v_min                      # eqs. (3)-(4), left
    if expert_optimal:
        upper = np.full_like(lower, observed.sum())           # eq. (4), right: E[V]
    else:
        upper = observed + (1.0 - p) * v_max                  # eq. (3), right
    return lower, upper


def _check_range(v_min: float, v_max: float) -> tuple[float, float]:
    v_min, v_max = float(v_min), float(v_max)
    if not (np.isfinite(v_min) and np.isfinite(v_max)):
        raise ValueError(f"v_min={v_min} and v_max={v_max} must be finite")
    if v_min > v_max:
        raise ValueError(f"v_min={v_min} must be <= v_max={v_max}")
    return v_min, v_max


def _check_arms(arms, n_arms: int | None) -> tuple[np.ndarray, int]:
    raw = np.asarray(arms)
    if raw.ndim != 1 or raw.size == 0:
        raise ValueError(f"arms must be a non-empty 1-D array, got shape {raw.shape}")
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"arms must be integers, got dtype {raw.dtype}")
    bad = np.flatnonzero(~np.isfinite(raw) | (raw != np.round(raw))) if raw.dtype.kind == "f" else []
    if len(bad):
        raise ValueError(f"arms[{bad[0]}]={raw[bad[0]]} is not an integer arm index")
    idx = raw.astype(int)
    if n_arms is None:
        n_arms = int(idx.max()) + 1
    if int(n_arms) != n_arms or n_arms < 1:
        raise ValueError(f"n_arms={n_arms} must be an integer >= 1")
    out = np.flatnonzero((idx < 0) | (idx >= n_arms))
    if len(out):
        raise ValueError(f"arms[{out[0]}]={idx[out[0]]} is out of range 0..{int(n_arms) - 1}")
    return idx, int(n_arms)


def empirical_summary(arms, returns, n_arms: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Empirical ``P(mu_k)`` (share of records) and ``E[V|mu_k]`` (NaN for an arm with no records).

    Checks the records as :func:`causal_bounds` does, except for the return range.
    """
    idx, n_arms = _check_arms(arms, n_arms)
    v = np.asarray(returns, dtype=float)
    if v.ndim != 1 or v.size != idx.size:
        raise ValueError(f"returns has shape {v.shape} but arms has {idx.size} entries")
    nan = np.flatnonzero(~np.isfinite(v))
    if len(nan):
        raise ValueError(f"returns[{nan[0]}]={v[nan[0]]} is not finite")
    counts = np.bincount(idx, minlength=n_arms).astype(float)
    sums = np.bincount(idx, weights=v, minlength=n_arms)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(counts > 0, sums / counts, np.nan)
    return counts / idx.size, mean


def causal_bounds(arms, returns, v_min: float, v_max: float, n_arms: int | None = None,
                  expert_optimal: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Bounds ``[l_k, h_k]`` on ``E[V|do(mu_k)]`` from expert records (Theorem 1).

    :param arms: ``m_i``, the basis-policy index of record ``i`` (integers in ``0..K-1``).
    :param returns: ``V_i``, the return of record ``i``; each must lie in ``[v_min, v_max]``.
    :param v_min: ``V_l``, the smallest possible return. :param v_max: ``V_u``, the largest.
    :param n_arms: ``K``; default ``max(arms) + 1``. Arms without records are allowed.
    :param expert_optimal: ``False`` -> eq. (3); ``True`` -> eq. (4) (upper bound ``E[V]``
        for every arm, valid only under the theorem's expert-optimality assumption).
    :returns: ``(lower, upper)``, numpy arrays of length ``K``.

    An arm with no records (``P(mu_k) = 0``) gets ``[V_l, V_u]`` from eq. (3) and
    ``[V_l, E[V]]`` from eq. (4): under eq. (4)'s assumption, the expert's chosen policy
    was at least as good as ``mu_k`` on every record, so ``mu_k`` is worth at most ``E[V]``.
    """
    v_min, v_max = _check_range(v_min, v_max)
    p, mean = empirical_summary(arms, returns, n_arms)
    v = np.asarray(returns, dtype=float)
    out = np.flatnonzero((v < v_min) | (v > v_max))
    if len(out):
        raise ValueError(f"returns[{out[0]}]={v[out[0]]} lies outside [v_min, v_max]=[{v_min}, {v_max}]")
    return _theorem1(p, mean, v_min, v_max, expert_optimal)


def bounds_from_probabilities(p, empirical_mean, v_min: float, v_max: float,
                              expert_optimal: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Theorem 1 from exact ``P(mu_k)`` and ``E[V|mu_k]`` (the analytic chapters' form).

    :param p: ``P(mu_k)``, non-negative, summing to 1.
    :param empirical_mean: ``E[V|mu_k]``, within ``[v_min, v_max]`` (may be NaN where ``p = 0``).
    Other parameters and the result as in :func:`causal_bounds`.
    """
    v_min, v_max = _check_range(v_min, v_max)
    p = np.asarray(p, dtype=float)
    mean = np.asarray(empirical_mean, dtype=float)
    if p.ndim != 1 or p.size == 0 or mean.shape != p.shape:
        raise ValueError(f"p has shape {p.shape} and empirical_mean {mean.shape}: need equal 1-D")
    bad = np.flatnonzero(~np.isfinite(p) | (p < 0) | (p > 1 + 1e-9))
    if len(bad):
        raise ValueError(f"p[{bad[0]}]={p[bad[0]]} is not a probability")
    p = np.minimum(p, 1.0)  # rounding of sums of products can give 1 + 1e-16
    if not np.isclose(p.sum(), 1.0, rtol=0, atol=1e-9):
        raise ValueError(f"p sums to {p.sum()}, not 1")
    seen = p > 0
    bad = np.flatnonzero(seen & ~((mean >= v_min) & (mean <= v_max)))
    if len(bad):
        raise ValueError(f"empirical_mean[{bad[0]}]={mean[bad[0]]} lies outside "
                         f"[v_min, v_max]=[{v_min}, {v_max}]")
    return _theorem1(p, mean, v_min, v_max, expert_optimal)


def intersect_bounds(*pairs: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The intersection of several valid bounds on the same arms (each from its own data).

    Raises ``ValueError`` if the intersection is empty for an arm: then some bound was wrong.
    """
    if not pairs:
        raise ValueError("intersect_bounds needs at least one (lower, upper) pair")
    lower = np.max([np.asarray(lo, dtype=float) for lo, _ in pairs], axis=0)
    upper = np.min([np.asarray(hi, dtype=float) for _, hi in pairs], axis=0)
    bad = np.flatnonzero(lower > upper)
    if len(bad):
        k = bad[0]
        raise ValueError(f"arm {k}: lower={lower[k]} > upper={upper[k]}; the bounds disagree")
    return lower, upper


def invert_lower_bounds(empirical_mean, lower) -> tuple[np.ndarray, float]:
    """The ``P(mu_k)`` and ``V_l`` that printed lower bounds ``l_k`` imply (for Table 2).

    Solves ``l_k = E[V|mu_k] p_k + (1 - p_k) V_l`` for all ``k`` with ``sum_k p_k = 1``:
    ``p_k = (l_k - V_l) / (E[V|mu_k] - V_l)``, and ``V_l < min_k l_k`` is the unique root of
    ``sum_k p_k(V_l) = 1`` (the sum decreases in ``V_l`` when every ``l_k < E[V|mu_k]``).
    """
    m = np.asarray(empirical_mean, dtype=float)
    lo = np.asarray(lower, dtype=float)
    if m.ndim != 1 or m.size < 2 or lo.shape != m.shape:
        raise ValueError(f"need equal 1-D arrays of >= 2 arms, got {m.shape} and {lo.shape}")
    bad = np.flatnonzero(~(lo < m))
    if len(bad):
        raise ValueError(f"lower[{bad[0]}]={lo[bad[0]]} must be < empirical_mean[{bad[0]}]={m[bad[0]]}")

    def excess(v_l: float) -> float:
        return float(np.sum((lo - v_l) / (m - v_l)) - 1.0)

    top = float(lo.min())
    if excess(top) >= 0:
        raise ValueError(f"no V_l < min(lower)={top} makes the implied P(mu_k) sum to 1")
    far = top - 1.0
    while excess(far) <= 0:  # excess -> K - 1 > 0 as V_l -> -inf
        far = top - 2 * (top - far)
    v_l = brentq(excess, far, top, xtol=1e-14, rtol=1e-14)
    return (lo - v_l) / (m - v_l), float(v_l)
