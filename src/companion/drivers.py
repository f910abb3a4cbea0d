"""Scripted drivers of the racing car: ``observation -> action``, context-unaware like the learner.

They calibrate the environment (chapter 04: a fast straight-track driver and a careful
cornering driver reproduce the shape of Table 2) and serve as references: none of them
reads U, so each is a context-unaware policy a learner could in principle find.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .racing import DV_UP, V_MAX, turn_rate


def straight_driver(obs: np.ndarray) -> int:
    """Full speed, holding the start heading: fast on the straight track, lost on curves."""
    half_turn = 0.5 * turn_rate(float(obs[1]))
    if abs(obs[0]) > half_turn:
        return 3 if obs[0] > 0 else 4
    return 1 if obs[1] < V_MAX else 0


def wall_follower(v_target: float = 1.0, balance: float = 0.08,
                  v_open: float | None = None) -> Callable[[np.ndarray], int]:
    """A wall follower: turn towards the side whose ray sees more room when the side rays
    differ by more than ``balance``; hold ``v_target``, or ``v_open`` while the road looks
    straight (ahead ray clear, side rays balanced)."""
    v_open = v_target if v_open is None else v_open

    def drive(obs: np.ndarray) -> int:
        left, ahead, right = obs[7], obs[8], obs[9]
        goal = v_open if ahead >= 1.0 and abs(left - right) <= balance else v_target
        if obs[1] > goal + 1e-9:
            return 2
        if abs(left - right) > balance:
            return 4 if left > right else 3
        return 1 if obs[1] + DV_UP <= goal + 1e-9 else 0
    return drive


curve_driver = wall_follower()
"""The careful driver: a wall follower at cornering speed, wherever it is."""
sprint_driver = wall_follower(v_open=V_MAX)
"""Speeds while the road looks straight and brakes when a curve shows: too late."""


def random_driver(seed: int) -> Callable[[np.ndarray], int]:
    """Uniformly random actions from its own seeded generator."""
    rng = np.random.default_rng(seed)
    return lambda obs: int(rng.integers(5))



@dataclass(frozen=True)
class RacingBudget:
    """Episodes per driver and track in the chapter's comparison."""

    episodes: int


BUDGETS = {"ci": RacingBudget(episodes=20), "full": RacingBudget(episodes=200)}
