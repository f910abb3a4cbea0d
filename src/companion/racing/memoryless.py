"""Memoryless drivers that use everything one observation holds: the learner's own class.

Problem 1 of :cite:`liu2021learning` asks for a policy pi(a | s) that does not see U and
has no memory beyond the state s. In the racing task s holds the heading, the speed, the
last action and three ray readings (``racing.env.OBSERVATION``), and the speed and last
action are themselves a trace of the past. :func:`speed_clock` uses them as a clock, so a
policy of the learner's class can tell the straight track from the curved one by the time
the curved track's first curve would have shown, which the sensors alone cannot.
:mod:`companion.racing.ceiling` tunes it beside the plain wall follower
(:func:`companion.racing.drivers.wall_follower`) as the strongest reference inside the class.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from companion.racing.env import DV_UP, V_MAX, turn_rate

KEEP, ACCELERATE, DECELERATE, CLOCKWISE, COUNTER_CLOCKWISE = range(5)
"""The actions by name, in the paper's order (``racing.env.ACTIONS``)."""


def speed_clock(v_trigger: float = 0.9, dwell: int = 4, balance: float = 0.12, v_curve: float = 1.0,
                heading_tol: float = 0.2, v_cruise: float = 1.0) -> Callable[[np.ndarray], int]:
    """A memoryless driver that reads elapsed time off its own speed and last action.

    It decides from the current observation alone, like the learner (Problem 1's
    pi(a | s)), but the observation holds the speed and the last action, and the driver
    makes them a clock. While the road ahead is clear and the car points along the start
    corridor, it climbs to ``v_cruise`` (cornering speed), then sheds speed one
    decelerate (0.025) at a time, spending ``dwell`` steps at each speed: it arrives by a
    decelerate, then waits with keep, clockwise, counter-clockwise (the two turns cancel),
    as many as ``dwell - 1``. The speed it has fallen to tells how long the road has been
    clear; once it is at most ``v_trigger`` the curved track's first curve would have shown
    already, so the track is the straight one, and it sprints to ``V_MAX`` holding its
    heading. When the road does not look clear (ahead ray short, side rays apart by more
    than ``balance``, heading beyond ``heading_tol``) it drives like :func:`wall_follower`
    at ``v_curve``. Speed above ``v_cruise`` on a clear road is itself the sign that it
    sprints already.
    """
    if dwell not in (1, 2, 3, 4):
        raise ValueError(f"dwell={dwell} must be 1, 2, 3 or 4 steps per speed")
    if not 0 < v_trigger < v_cruise <= V_MAX:
        raise ValueError(f"need 0 < v_trigger={v_trigger} < v_cruise={v_cruise} <= V_MAX={V_MAX}")
    wait = [KEEP, CLOCKWISE, COUNTER_CLOCKWISE][:dwell - 1]

    def drive(obs: np.ndarray) -> int:
        heading, v = float(obs[0]), float(obs[1])
        last = int(np.argmax(obs[2:7])) if np.any(obs[2:7]) else None
        left, ahead, right = obs[7], obs[8], obs[9]
        if not (ahead >= 1.0 and abs(left - right) <= balance and abs(heading) < heading_tol):
            if v > v_curve + 1e-9:
                return DECELERATE
            if abs(left - right) > balance:
                return COUNTER_CLOCKWISE if left > right else CLOCKWISE
            return ACCELERATE if v + DV_UP <= v_curve + 1e-9 else KEEP
        if v > v_cruise + 1e-9 or v <= v_trigger + 1e-9:         # the clock has run: sprint
            if abs(heading) > 0.5 * turn_rate(v):
                return CLOCKWISE if heading > 0 else COUNTER_CLOCKWISE
            return ACCELERATE if v < V_MAX - 1e-9 else KEEP          # the car caps its speed at V_MAX
        if last in (None, ACCELERATE) and v < v_cruise - 1e-9:   # climbing to v_cruise
            return ACCELERATE
        if last in (ACCELERATE, DECELERATE):                    # arrived at this speed
            return wait[0] if wait else DECELERATE
        if last in wait and wait.index(last) + 1 < len(wait):   # still waiting at it
            return wait[wait.index(last) + 1]
        return DECELERATE                                        # one tick of the clock
    return drive
