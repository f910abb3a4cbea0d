"""Algorithm 1 of Liu et al. (2021): a UCB over basis policies, capped by causal bounds.

:class:`CausalUCB` is the bandit part of Algorithm 1 and nothing else: it never pulls an
arm itself. The caller asks :meth:`CausalUCB.select` which arm (basis policy) to run,
runs it (a bandit draw, or a PPO episode), and reports the return with
:meth:`CausalUCB.update`. Without bounds it is plain UCB1 (Auer et al., 2002).

The episode index ``i`` is the paper's: the line-2 pulls are episode 0, the first
selection on line 5 is episode ``i = 1``, and after ``n`` updates with every active arm
pulled once, the next selection is episode ``i = n - K_active + 1``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

TIE_RULES = ("mean", "random", "index")
MEAN_RULES = ("running", "paper")


def log_explore(i: int) -> float:
    """``f(i) = log i``: the non-decreasing exploration function of UCB1 (our default)."""
    return math.log(i)


def inverse_explore(i: int) -> float:
    """``f(i) = 1/i``: non-increasing, as Algorithm 1 literally asks (kept for the errata)."""
    return 1.0 / i


def pruned_arms(lower, upper) -> np.ndarray:
    """Line 1 of Algorithm 1: a boolean mask of the arms with ``h_k < l_max = max_k l_k``."""
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    return upper < lower.max()


def cap_binds_until(h: float, value: float, scale: float = 1.0, horizon: int = 10**6) -> int:
    """First episode i at which the best arm's index falls below its cap ``h``.

    With the best arm pulled in (almost) every episode, ``T_k ~ i`` and its index is about
    ``value + sqrt(2 scale log(i) / i)``. While that exceeds ``h``, the cap decides (every
    capped index is ``h`` and the tie rule picks); afterwards the capped and the plain
    indices of the best arm agree, and Algorithm 1 explores like plain UCB. Returns
    ``horizon`` if the index stays above ``h`` that long, in particular whenever
    ``value >= h`` (the index ``value + bonus`` then never falls below the cap).
    """
    if not np.isfinite(h) or not np.isfinite(value):
        raise ValueError(f"h={h} and value={value} must be finite")
    if scale <= 0:
        raise ValueError(f"scale={scale} must be > 0")
    if value >= h:  # the index stays above value >= h: the cap binds for good
        return int(horizon)
    i = np.arange(2, horizon + 1, dtype=float)
    below = np.flatnonzero(value + np.sqrt(2 * scale * np.log(i) / i) < h)
    return int(i[below[0]]) if len(below) else int(horizon)


class CausalUCB:
    """Algorithm 1's arm selection (lines 1-8), reusable for any kind of arm.

    :param n_arms: ``K``, the number of arms (basis policies), ``>= 1``.
    :param lower: ``l_k`` per arm (default ``-inf``). :param upper: ``h_k`` (default ``+inf``).
    :param seed: seeds the random tie rule (nothing else is random).
    :param explore: ``f(i)``, called with the episode index ``i >= 1``; default ``log i``.
    :param scale: multiplies ``f``: ``H_k = V_hat_k + sqrt(2 scale f(i) / T_k)``; use
        ``(V_u - V_l)**2`` to act like UCB1 on returns rescaled to ``[0, 1]``.
    :param tie: among arms with equal capped index: ``"mean"`` the higher ``V_hat_k``, then
        the lower index; ``"random"`` uniformly (seeded); ``"index"`` the lowest index.
    :param mean_rule: ``"running"`` (default) ``V_hat_k`` is the mean of arm ``k``'s own
        returns; ``"paper"`` line 7 as printed, ``V_hat <- V/(i+1) + i/(i+1) V_hat``.
    """

    def __init__(self, n_arms: int, lower=None, upper=None, seed: int = 0,
                 explore: Callable[[int], float] = log_explore, scale: float = 1.0,
                 tie: str = "mean", mean_rule: str = "running") -> None:
        if isinstance(n_arms, bool) or int(n_arms) != n_arms or n_arms < 1:
            raise ValueError(f"n_arms={n_arms} must be an integer >= 1")
        self.n_arms = K = int(n_arms)
        lo = np.full(K, -np.inf) if lower is None else np.asarray(lower, dtype=float).copy()
        hi = np.full(K, np.inf) if upper is None else np.asarray(upper, dtype=float).copy()
        for name, b in (("lower", lo), ("upper", hi)):
            if b.shape != (K,):
                raise ValueError(f"{name} has shape {b.shape}, expected ({K},) for n_arms={K}")
            if np.isnan(b).any():
                raise ValueError(f"{name}[{int(np.flatnonzero(np.isnan(b))[0])}] is NaN")
        bad = np.flatnonzero(lo > hi)
        if len(bad):
            raise ValueError(f"lower[{bad[0]}]={lo[bad[0]]} > upper[{bad[0]}]={hi[bad[0]]}")
        if not callable(explore):
            raise ValueError(f"explore={explore!r} must be a function of the episode index i")
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"scale={scale} must be a finite number > 0")
        if tie not in TIE_RULES:
            raise ValueError(f"tie={tie!r} is not one of {TIE_RULES}")
        if mean_rule not in MEAN_RULES:
            raise ValueError(f"mean_rule={mean_rule!r} is not one of {MEAN_RULES}")
        self.lower, self.upper = lo, hi
        self.explore, self.scale, self.tie, self.mean_rule = explore, float(scale), tie, mean_rule
        self._rng = np.random.default_rng(seed)
        # line 1: remove every arm k with h_k < l_max
        self._active = tuple(int(k) for k in np.flatnonzero(~pruned_arms(lo, hi)))
        self._cap = [float(h) for h in hi]
        self._means = [math.nan] * K   # V_hat_k
        self._counts = [0] * K         # T_k
        self._n = 0                    # updates so far

    @property
    def active(self) -> tuple[int, ...]:
        """The arms left after line 1's pruning, in index order."""
        return self._active

    @property
    def means(self) -> np.ndarray:
        """``V_hat_k`` per arm (NaN until the arm is pulled)."""
        return np.array(self._means)

    @property
    def counts(self) -> np.ndarray:
        """``T_k``, the number of updates of each arm."""
        return np.array(self._counts)

    @property
    def episode(self) -> int:
        """The paper's ``i`` of the next selection (1 while line 2 is still running)."""
        return max(1, self._n - len(self._active) + 1)

    def _f(self) -> float:
        i = self.episode
        f = float(self.explore(i))
        if not (math.isfinite(f) and f >= 0):
            raise ValueError(f"explore({i})={f} must be finite and >= 0")
        return f

    def _index(self, f: float) -> list[float]:
        # eq. (2): H_k(i) = V_hat_k(i-1) + sqrt(2 f(i) / T_k(i-1)); +inf if unpulled, NaN if pruned
        H = [math.nan] * self.n_arms
        for k in self._active:
            T = self._counts[k]
            H[k] = self._means[k] + math.sqrt(2.0 * self.scale * f / T) if T else math.inf
        return H

    def index(self) -> np.ndarray:
        """``H_k(i)`` for the next episode (eq. (2)); ``+inf`` if unpulled, NaN if pruned."""
        return np.array(self._index(self._f()))

    def capped_index(self) -> np.ndarray:
        """``H_hat_k(i) = min{H_k(i), h_k}`` (line 4); NaN for pruned arms."""
        return np.minimum(self.index(), self.upper)

    def select(self) -> int:
        """The arm to run next: line 2 (each active arm once, in order), then line 5."""
        for k in self._active:  # line 2: execute every remaining arm once
            if self._counts[k] == 0:
                return k
        H = self._index(self._f())
        capped = {k: min(H[k], self._cap[k]) for k in self._active}  # line 4: min{H_k, h_k}
        best = max(capped.values())
        ties = [k for k in self._active if capped[k] == best]  # line 5: argmax, then tie rule
        if len(ties) == 1 or self.tie == "index":
            return ties[0]
        if self.tie == "random":
            return ties[int(self._rng.integers(len(ties)))]
        top = max(self._means[k] for k in ties)  # tie == "mean": higher V_hat, then lower index
        return next(k for k in ties if self._means[k] == top)

    def update(self, k: int, value: float) -> None:
        """Record the return ``value`` of one episode of arm ``k`` (lines 7-8)."""
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k < self.n_arms:
            raise ValueError(f"arm k={k!r} is not an integer in 0..{self.n_arms - 1}")
        if k not in self._active:
            raise ValueError(f"arm k={k} was pruned on line 1 (active arms: {self._active})")
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"value={value} for arm {k} is not finite")
        k, T = int(k), self._counts[k]
        if T == 0:                        # line 2: V_hat_k(0) is the first return
            self._means[k] = value
        elif self.mean_rule == "running":  # line 7, as a running mean over the arm's T_k returns
            self._means[k] += (value - self._means[k]) / (T + 1)
        else:                             # line 7 as printed, with the global episode i
            i = self.episode
            self._means[k] = value / (i + 1) + i / (i + 1) * self._means[k]
        self._counts[k] = T + 1           # line 8: T_k(i) = T_k(i-1) + 1
        self._n += 1
