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


# ---------------------------------------------------------------- references that read the track
def _steer(obs: np.ndarray, balance: float) -> int | None:
    """Turn towards the side whose ray sees more room, if the side rays differ by more than
    ``balance`` (3 clockwise, 4 counter-clockwise); None to go straight."""
    left, right = obs[7], obs[9]
    if abs(left - right) > balance:
        return 4 if left > right else 3
    return None


def _speed(v: float, goal: float) -> int:
    """Brake above ``goal``, accelerate while one more step stays within it, else keep speed."""
    if v > goal + 1e-9:
        return 2
    return 1 if v + DV_UP <= goal + 1e-9 else 0


def _road_clear(obs: np.ndarray, balance: float) -> bool:
    """No curve in sight: the ahead ray sees no wall and the side rays are balanced."""
    return bool(obs[8] >= 1.0 and abs(obs[7] - obs[9]) <= balance)


def sensor_driver(v_open: float = 1.25, v_curve: float = 1.0, balance: float = 0.04,
                  final_heading: float = 1.2) -> Callable[[np.ndarray], int]:
    """A memoryless driver that reads the track from the current observation alone.

    While the road looks clear it holds ``v_open`` (a speed from which it can still brake
    to ``v_curve`` between seeing a curve and entering it), else ``v_curve``, steering like
    :func:`wall_follower`. A heading beyond ``final_heading`` rad from the start direction
    happens only on the curved track, and there only after its first curve; with the
    road clear ahead it is the final straight, where the driver sprints to ``V_MAX``.
    Nothing in the observation tells the straight track from the curved track's first
    corridor, so on the straight track it never goes faster than ``v_open``.
    """
    def drive(obs: np.ndarray) -> int:
        clear = _road_clear(obs, balance)
        goal = (V_MAX if abs(obs[0]) > final_heading else v_open) if clear else v_curve
        turn = _steer(obs, balance)
        if obs[1] > goal + 1e-9 or turn is None:
            return _speed(float(obs[1]), goal)
        return turn
    return drive


class MemoryDriver:
    """A driver with memory: it sprints once it knows the track is straight.

    Until it has driven ``d_switch`` track units it drives like :func:`sensor_driver`
    at ``v_start``. The curved track's first curve shows in the ahead ray before that
    distance, so if the road is still clear there, the track is the straight one: from
    then on the driver holds the start heading at ``V_MAX`` (as :func:`straight_driver`).
    Once it has seen a curve (the ahead ray hit a wall, or the heading turned past
    ``final_heading / 2``) it drives carefully for the rest of the episode, like
    :func:`sensor_driver` with ``v_open = v_curve``, and sprints on the final straight.

    Its memory (distance driven, curve seen) is reset by the first observation of an
    episode, the only one whose last-action entries are all zero, so one instance can
    drive many episodes in a row; the decision at each step uses only what the driver
    has observed so far in the episode, never U.
    """

    def __init__(self, v_start: float = 1.25, v_curve: float = 1.0, d_switch: float = 17.0,
                 balance: float = 0.04, final_heading: float = 1.2):
        if not 0 < v_curve <= V_MAX or not 0 < v_start <= V_MAX:
            raise ValueError(f"v_start={v_start} and v_curve={v_curve} must be in (0, V_MAX={V_MAX}]")
        if d_switch <= 0:
            raise ValueError(f"d_switch={d_switch} must be > 0")
        self.v_start, self.v_curve, self.d_switch = v_start, v_curve, d_switch
        self.balance, self.final_heading = balance, final_heading
        self._careful = sensor_driver(v_curve, v_curve, balance, final_heading)
        self._start = sensor_driver(v_start, v_curve, balance, final_heading)
        self.distance, self.curve_seen = 0.0, False

    def __call__(self, obs: np.ndarray) -> int:
        if not np.any(obs[2:7]):           # the first observation of an episode
            self.distance, self.curve_seen = 0.0, False
        self.distance += float(obs[1])    # the car moves v units per step
        if obs[8] < 1.0 or abs(obs[0]) > self.final_heading / 2:
            self.curve_seen = True
        if self.curve_seen:
            return self._careful(obs)
        if self.distance < self.d_switch:
            return self._start(obs)
        return straight_driver(obs)


def memory_driver(**params) -> MemoryDriver:
    """A fresh :class:`MemoryDriver` (its memory empty)."""
    return MemoryDriver(**params)
