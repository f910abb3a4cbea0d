"""Frozen-arm replay: the bandit part of Algorithm 1 on the racing arms, without PPO.

Each basis policy is frozen and its returns are recorded in both contexts
(``transfer.starts_and_pools``'s pools); a pull replays a recorded return of the episode's
context. Thousands of trials then cost seconds, so questions about the bandit alone
(the tie rule, the exploration scale, a long horizon) are answered on the real arms:
:func:`sensitivity` (tie rule x scale) and :func:`deferred` (what the cap does over a
horizon far past the experiment's).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from companion.stats import adjust, mean_ci, paired_claim, window_share
from companion.racing.transfer import Setup, algorithm1, schedule
from companion.ucb import TIE_RULES, CausalUCB, cap_binds_until

TIES = TIE_RULES
SCALES = (0.1, 0.3, 1.0, 3.0)
"""c in f(i) = c log i"""


@dataclass
class _Pull:
    value: float
    context: int


@dataclass
class PoolArm:
    """A frozen arm: each pull replays a recorded return of this arm in the episode's context.

    The record is picked by the episode seed, so two methods that pull the same arm in
    the same episode see the same return (common random numbers).
    """

    pool: np.ndarray  # (n_contexts, n) recorded returns
    arm: int
    policy: None = None

    def run_episode(self, env, seed: int, context: int) -> _Pull:
        n = self.pool.shape[1]
        return _Pull(float(self.pool[context, (seed + 7919 * self.arm) % n]), int(context))

    def observe(self, trajectory) -> None:
        """Frozen: nothing is learned."""


EXTENSION = 1_000_000
"""the episodes past the headline horizon of trial ``t`` follow the schedule of trial
``t + EXTENSION``, a trial number no study runs"""


def trial_schedule(setup: Setup, t: int, episodes: int) -> list[tuple[int, int]]:
    """The (seed, context) of ``episodes`` episodes of trial ``t``: the headline trial's
    schedule, cut or extended. Its first ``min(episodes, E)`` episodes are the headline's
    whatever the horizon, so a long run's first E episodes replay the same records as a
    run of E episodes (one quantity, one answer)."""
    head = schedule(t, setup.episodes, setup.p_context, setup.seed)[:episodes]
    if episodes <= setup.episodes:
        return head
    return head + schedule(t + EXTENSION, episodes - setup.episodes, setup.p_context, setup.seed)


def replay(setup: Setup, pools: np.ndarray, trials: int, episodes: int | None = None, *,
           scale: float | None = None, tie: str | None = None) -> dict[str, dict[str, np.ndarray]]:
    """Algorithm 1 and plain UCB on frozen arms: per method, ``arms`` and ``returns`` of
    shape (trials, episodes). Trial ``t`` uses the schedule of headline trial ``t``
    (:func:`trial_schedule`) and bandit seed ``t``; the two methods replay the same
    records when they pull the same arm in the same episode (common random numbers)."""
    episodes = setup.episodes if episodes is None else int(episodes)
    scale = setup.scale if scale is None else scale
    tie = setup.tie if tie is None else tie
    out = {}
    for method, bounds in (("causal_ucb", (setup.lower, setup.upper)), ("ucb", (None, None))):
        arms_, returns_ = [], []
        for t in range(trials):
            arms = [PoolArm(pools[k], k) for k in range(len(pools))]
            bandit = CausalUCB(len(arms), *bounds, seed=t, scale=scale, tie=tie)
            run = algorithm1(arms, bandit, None, trial_schedule(setup, t, episodes))
            arms_.append(run["arms"]), returns_.append(run["returns"])
        out[method] = {"arms": np.array(arms_), "returns": np.array(returns_)}
    return out


def sensitivity(setup: Setup, pools: np.ndarray, trials: int, best_arm: int,
                ties: Sequence[str] = TIES, scales: Sequence[float] = SCALES):
    """Share of episodes on a worse arm, Algorithm 1 vs plain UCB, per (tie rule, c).

    Frozen arms (no PPO): returns are resampled from ``pools``, so the study isolates
    the bandit. Same schedules as the trials; f(i) = c log i for both methods.
    :returns: a DataFrame with columns tie, scale, method, share, lo, hi.
    """
    rows = []
    for tie in ties:
        for c in scales:
            runs = replay(setup, pools, trials, scale=c, tie=tie)
            for method, run in runs.items():
                m, lo, hi = mean_ci((run["arms"] != best_arm).mean(axis=1))
                rows.append({"tie": tie, "scale": c, "method": method, "share": m,   # a share lies in [0, 1]
                             "lo": max(lo, 0.0), "hi": min(hi, 1.0)})
    return pd.DataFrame(rows)


def pool_value(setup: Setup, pools: np.ndarray, arm: int) -> float:
    """The mixed value of frozen ``arm`` that the replay draws from: its recorded returns
    averaged in each context, weighted by P(U)."""
    return float(pools[arm].mean(axis=1) @ np.asarray(setup.p_context))


def deferred(setup: Setup, pools: np.ndarray, trials: int, best_arm: int, episodes: int,
             window: int = 50) -> dict:
    """What the cap buys over a long horizon: per method the share of episodes on a worse
    arm per window of ``window`` episodes, its cumulative share, and the paired claims
    (worse-arm share, regret against the best frozen arm) at the headline horizon and at
    ``episodes``; plus the episode until which the cap binds (``ucb.cap_binds_until``)."""
    runs = replay(setup, pools, trials, episodes)
    best_value = pool_value(setup, pools, best_arm)
    out = {"window": window, "episodes": episodes, "headline": setup.episodes, "trials": trials,
           "cap_binds_until": cap_binds_until(float(np.max(setup.upper)), best_value, setup.scale, 10 * episodes)}
    for method, run in runs.items():
        worse = run["arms"] != best_arm
        out[method] = {"window_share": window_share(run["arms"], best_arm, window),
                       "cumulative": worse.cumsum(axis=1) / np.arange(1, episodes + 1)}
    claims = []
    for horizon in (setup.episodes, episodes):
        share = {m: (runs[m]["arms"][:, :horizon] != best_arm).mean(axis=1) for m in runs}
        regret = {m: (best_value - runs[m]["returns"][:, :horizon]).sum(axis=1) for m in runs}
        claims += [paired_claim(f"worse_arm_vs_ucb@{horizon}",
                                "share(Alg. 1) - share(UCB)", share["causal_ucb"] - share["ucb"], "<0",
                                unit="share of episodes"),
                   paired_claim(f"regret_vs_ucb@{horizon}", "regret(Alg. 1) - regret(UCB)",
                                regret["causal_ucb"] - regret["ucb"], "<0", unit="return × episodes")]
    out["claims"] = adjust(claims)
    return out
