"""Scripted drivers of the racing car: ``observation -> action``, context-unaware like the learner.

They calibrate the environment (chapter 04: a fast straight-track driver and a careful
cornering driver reproduce the shape of Table 2) and serve as references: none of them
reads U, so each is a context-unaware policy a learner could in principle find.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from companion.racing.env import DV_UP, V_MAX, turn_rate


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


# ---------------------------------------------------------------- a driver that remembers
class MemoryDriver:
    """A driver with memory: it sprints once it knows the track is straight.

    Until it has driven ``d_switch`` track units it drives like :func:`wall_follower`
    with ``v_open = v_start``. The curved track's first curve shows in the ahead ray
    before that distance, so if no curve has shown by then, the track is the straight
    one: from then on the driver holds the start heading at ``V_MAX`` (as
    :func:`straight_driver`). Once it has seen a curve (the ahead ray hit a wall, or the
    heading turned past ``turned`` rad) it drives like :func:`wall_follower` at
    ``v_curve`` for the rest of the episode, except on the curved track's final straight,
    which it recognises by counting the curves behind it (the heading turned right, left,
    right: three changes of its quarter-turn band), where it sprints.

    Its memory (distance driven, curve seen, curves behind) is reset by the first
    observation of an episode, the only one whose last-action entries are all zero, so
    one instance can drive many episodes in a row. Each decision uses only what the
    driver has observed so far in the episode, never U.
    """

    def __init__(self, v_start: float = 1.25, v_curve: float = 1.0, d_switch: float = 17.0,
                 balance: float = 0.08, turned: float = 0.6):
        if not 0 < v_curve <= V_MAX or not 0 < v_start <= V_MAX:
            raise ValueError(f"v_start={v_start} and v_curve={v_curve} must be in (0, V_MAX={V_MAX}]")
        if d_switch <= 0:
            raise ValueError(f"d_switch={d_switch} must be > 0")
        if not 0 < turned < np.pi / 2:
            raise ValueError(f"turned={turned} must be in (0, pi/2)")
        self.d_switch, self.turned = d_switch, turned
        self._start = wall_follower(v_curve, balance, v_open=v_start)
        self._careful = wall_follower(v_curve, balance)
        self._final = wall_follower(v_curve, balance, v_open=V_MAX)
        self.distance, self.curve_seen, self.band, self.curves = 0.0, False, 0, 0

    def __call__(self, obs: np.ndarray) -> int:
        if not np.any(obs[2:7]):           # the first observation of an episode
            self.distance, self.curve_seen, self.band, self.curves = 0.0, False, 0, 0
        self.distance += float(obs[1])    # the car moves v units per step
        band = int(np.round(obs[0] / (np.pi / 2)))
        if band != self.band and abs(obs[0] - band * np.pi / 2) < np.pi / 2 - self.turned:
            self.band, self.curves = band, self.curves + 1   # a curve is behind us
        if obs[8] < 1.0 or abs(obs[0] - self.band * np.pi / 2) > self.turned:
            self.curve_seen = True
        if self.curves >= 3:
            return self._final(obs)
        if self.curve_seen:
            return self._careful(obs)
        if self.distance < self.d_switch:
            return self._start(obs)
        return straight_driver(obs)


def memory_driver(**params) -> MemoryDriver:
    """A fresh :class:`MemoryDriver` (its memory empty)."""
    return MemoryDriver(**params)
