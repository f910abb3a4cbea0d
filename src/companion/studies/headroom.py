"""Headroom: how much of the gap to the learner's ceiling Algorithm 1's line 6 closes
(chapter 08's metrics on the references of :mod:`companion.racing.ceiling`)."""

from __future__ import annotations

import math

import numpy as np

from companion.racing.oracle import SCORING_SEED
from companion.racing.rollout import simulate


def gap_closed(final: np.ndarray, best_basis: float, line: float) -> np.ndarray:
    """Per trial, the share of the gap from the best basis policy to the reference line
    that the output policy closes: (final - best_basis) / (line - best_basis)."""
    if not line > best_basis:
        raise ValueError(f"the reference line {line} must lie above the best basis policy {best_basis}")
    return (np.asarray(final, float) - best_basis) / (line - best_basis)


def value_at(curve, steps: float) -> float:
    """The value of a learning curve [(steps, value), ...] at its first checkpoint at or
    after ``steps`` (its last value if it ends before)."""
    if not len(curve):
        raise ValueError("the learning curve is empty")
    return float(next((v for s, v in curve if s >= steps), curve[-1][1]))


def steps_to(curve, level: float) -> float:
    """The first training step of a learning curve [(steps, value), ...] at which the
    value reaches ``level``; ``inf`` if it never does."""
    for steps, value in curve:
        if value >= level:
            return float(steps)
    return math.inf


def halfway(curve, best_basis: float, line: float, mean_length: float) -> dict:
    """What closing half the gap from the best basis policy to the reference line takes
    along a PPO learning curve: the ``level`` halfway, the first ``steps`` at which the
    curve reaches it (``inf`` if it never does within the curve) and the same in
    episodes (steps / ``mean_length``, the mean episode length of the trained policy);
    ``at_start`` when the curve's first point is already there (a run that continues a
    trained policy), so its steps measure where it starts, not what reaching it took."""
    if not mean_length > 0:
        raise ValueError(f"mean_length={mean_length} must be > 0")
    level = best_basis + 0.5 * (line - best_basis)
    steps = steps_to(curve, level)
    return {"level": float(level), "steps": steps, "episodes": steps / mean_length,
            "budget": float(max(s for s, _ in curve)), "reached": math.isfinite(steps),
            "at_start": bool(curve[0][1] >= level)}


def episode_length(policy, n: int = 40) -> float:
    """Mean episode length (steps) of ``policy`` with U ~ P(U) on the scoring seeds."""
    return float(simulate(policy, n_episodes=n, seed=SCORING_SEED).lengths.mean())
