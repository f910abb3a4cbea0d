"""The racing environment of the paper's Sec. 4 (Fig. 2a), with a hidden track context.

The paper drives a car in Unity on one of two tracks, a straight one (context U = 0) and
a curved one (U = 1), drawn each episode with P(U = 0) = 0.7. Unity is closed to us, so
this module rebuilds the experiment in pymunk: the walls are static segments, the car a
kinematic box whose contacts with the walls pymunk detects, and its three ray sensors
are pymunk segment queries. ``import companion.racing`` registers
``companion/ContextRacing-v0`` with gymnasium.

Both tracks begin with the same corridor and the sensors reach less far than the first
curve, so the first observation is the same in both contexts: a learner who does not
see U cannot read it off the start, which is the paper's situation. The car brakes ten
times slower than it accelerates and its rays see a curve only a few units ahead, so a
driver cannot slow down in time for a curve it has not seen: one trained on the curved
track keeps to cornering speed wherever the road might bend, the straight track
included, while one trained on the straight track races and crashes at the first curve.
What the paper does not print (the geometry, the dynamics, how a contact is resolved,
the cap of ``MAX_CONTACTS`` contact steps) is this companion's calibration, listed with
its origin in ``CONSTANTS``.
"""

from __future__ import annotations

import math
import operator
import threading
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import pymunk
from gymnasium import spaces
from pymunk._chipmunk_cffi import ffi as _ffi
from pymunk._chipmunk_cffi import lib as _chipmunk

# Every constant, with its meaning and where it comes from, is listed in CONSTANTS below.
# The car: lengths in track units, times in steps, angles in radians
V_MIN, V_MAX = 0.5, 2.0
DV_UP, DV_DOWN = 0.25, 0.025
TURN_GAIN = 0.35
CAR_LENGTH, CAR_WIDTH = 2.0, 1.0
RAY_ANGLE, RAY_RANGE = math.pi / 4, 15.0
# The tracks
WIDTH = 10.0
STRAIGHT_LENGTH = 93.0
ARC_RADIUS = 12.0
CURVE_STRAIGHTS = (18.0, 4.0, 4.0, 9.0)
ARC_SEGMENTS, BEHIND, BEYOND = 12, 3.0, 20.0
START_JITTER = (0.5, 0.05)
# The task
P_STRAIGHT = 0.7
R_FINISH, R_CONTACT, R_STEP = 1.0, -0.08, -0.003
MAX_STEPS, MAX_CONTACTS = 500, 23
GAMMA = 0.99

_PAPER, _OURS = "paper, Sec. 4", "this companion"
CONSTANTS: dict[str, tuple[str, str]] = {
    "V_MIN": ("slowest speed and speed at the start, units/step: the car cannot stop", _OURS),
    "V_MAX": ("fastest speed, units/step", _OURS),
    "DV_UP": ("speed gained by one accelerate, units/step", _OURS),
    "DV_DOWN": ("speed shed by one decelerate, units/step: braking is slow", _OURS),
    "TURN_GAIN": ("a turn action turns TURN_GAIN / (1 + v)² rad: faster turns wider", _OURS),
    "CAR_LENGTH": ("car length, units", _OURS), "CAR_WIDTH": ("car width, units", _OURS),
    "RAY_ANGLE": ("side rays point this far left and right of the heading, rad", _OURS),
    "RAY_RANGE": ("reach of the three rays, units; a reading is distance ÷ RAY_RANGE", _OURS),
    "WIDTH": ("corridor width of both tracks, units", _OURS),
    "STRAIGHT_LENGTH": ("start to finish line, straight track (U = 0), units", _OURS),
    "ARC_RADIUS": ("centre-line radius of the three 90-degree curves (U = 1), units", _OURS),
    "CURVE_STRAIGHTS": ("straights of the curved track: before the right, left, right "
                        "curves and to the finish, units", _OURS),
    "ARC_SEGMENTS": ("wall segments per curve", _OURS),
    "BEHIND": ("the corridor is closed this far behind the start, units", _OURS),
    "BEYOND": ("the walls run on (open) this far past the finish line, units", _OURS),
    "START_JITTER": ("start offset across the corridor (units) and heading (rad), "
                     "uniform in ±(this value)", _OURS),
    "P_STRAIGHT": ("P(U = 0), the probability of the straight track", _PAPER),
    "R_FINISH": ("reward for crossing the finish line (terminates)", _PAPER),
    "R_CONTACT": ("reward for a step in contact with a wall", _PAPER),
    "R_STEP": ("reward for every other step", _PAPER),
    "MAX_STEPS": ("steps before truncation", _PAPER),
    "MAX_CONTACTS": ("contact steps that terminate an episode", _OURS),
    "GAMMA": ("discount γ of the return V = Σₜ γᵗ rₜ (the paper asks only γ ≤ 1)", _OURS),
}
"""Name -> (meaning, origin) of every constant; the chapter tabulates it with the values."""

ACTIONS = ("keep speed", "accelerate", "decelerate", "turn clockwise", "turn counter-clockwise")
"""The paper's action set, in its order (Sec. 4)."""
SENSORS = ("ahead-left", "ahead", "ahead-right")
OBSERVATION = ("heading", "speed", *(f"last action {a}: {ACTIONS[a]}" for a in range(5)), *SENSORS)
"""Names of the observation's entries, index by index."""

_WALL = 0b1

ENV_VERSION = 0
"""The environment's version: part of its id and of every cache key that uses it. Bump it
(and add a line to the class docstring's version history) when the dynamics change."""
ENV_ID = f"companion/ContextRacing-v{ENV_VERSION}"


def turn_rate(v: float) -> float:
    """Heading change of one turn action at speed ``v``, rad: the faster, the wider."""
    return TURN_GAIN / (1.0 + v) ** 2


@dataclass(frozen=True)
class Track:
    """A corridor: its centre line and two walls (polylines), and its finish line."""

    context: int
    centre: np.ndarray   # (n, 2) centre line from behind the start to beyond the finish
    left: np.ndarray     # (n, 2) left wall
    right: np.ndarray    # (n, 2) right wall
    finish: np.ndarray   # (2, 2) the finish line's ends
    forward: np.ndarray  # unit vector across the finish line, in the driving direction
    length: float        # centre-line length from the start to the finish line


def _build_track(context: int) -> Track:
    """Trace the centre line piece by piece and offset it by WIDTH / 2 on each side."""
    if context == 0:
        pieces = [("S", BEHIND + STRAIGHT_LENGTH)]
    else:
        s = CURVE_STRAIGHTS
        q = math.pi / 2
        pieces = [("S", BEHIND + s[0]), ("A", -q), ("S", s[1]), ("A", q), ("S", s[2]),
                  ("A", -q), ("S", s[3])]
    p, phi = np.array([0.0, -BEHIND]), math.pi / 2     # start behind (0, 0), heading north
    points, headings, length = [p], [phi], -BEHIND
    for kind, amount in pieces + [("F", 0.0), ("S", BEYOND)]:
        if kind == "F":
            finish_at, finish_phi, finish_len = p.copy(), phi, length
            continue
        if kind == "S":
            p = p + amount * np.array([math.cos(phi), math.sin(phi)])
            points.append(p), headings.append(phi)
            length += amount
            continue
        side = math.copysign(1.0, amount)               # +1 left (ccw), -1 right (cw)
        centre = p + side * ARC_RADIUS * np.array([-math.sin(phi), math.cos(phi)])
        for k in range(1, ARC_SEGMENTS + 1):
            a = phi + amount * k / ARC_SEGMENTS
            points.append(centre - side * ARC_RADIUS * np.array([-math.sin(a), math.cos(a)]))
            headings.append(a)
        p, phi = points[-1], phi + amount
        length += abs(amount) * ARC_RADIUS
    pts, h = np.array(points), np.array(headings)
    normal = np.stack([-np.sin(h), np.cos(h)], axis=1) * WIDTH / 2
    n_f = WIDTH / 2 * np.array([-math.sin(finish_phi), math.cos(finish_phi)])
    return Track(context, pts, pts + normal, pts - normal,
                 np.array([finish_at + n_f, finish_at - n_f]),
                 np.array([math.cos(finish_phi), math.sin(finish_phi)]), finish_len)


TRACKS: dict[int, Track] = {0: _build_track(0), 1: _build_track(1)}
"""The straight track (U = 0) and the curved track (U = 1)."""


def _space(track: Track) -> pymunk.Space:
    space = pymunk.Space()
    walls = [pymunk.Segment(space.static_body, tuple(a), tuple(b), 0.0)
             for wall in (track.left, track.right) for a, b in zip(wall[:-1], wall[1:])]
    walls.append(pymunk.Segment(space.static_body, tuple(track.left[0]), tuple(track.right[0]), 0.0))
    for w in walls:
        w.filter = pymunk.ShapeFilter(categories=_WALL)
    space.add(*walls)
    return space


_HITS = threading.local()


def _hit_record():
    """This thread's Chipmunk segment-query record (cffi releases the GIL during a query)."""
    try:
        return _HITS.record
    except AttributeError:
        _HITS.record = _ffi.new("cpSegmentQueryInfo *")
        return _HITS.record


class ContextRacingEnv(gym.Env):
    """A car on a straight (U = 0) or a curved (U = 1) track; U is hidden from the policy.

    **Description.** The racing experiment of Liu et al. (L4DC 2021), Sec. 4 and Fig. 2a,
    rebuilt in pymunk. At each reset U ~ Bernoulli with P(U = 0) = ``p_straight``, and
    the car starts at speed ``V_MIN`` in the corridor both tracks share.

    **Action space.** ``Discrete(5)`` in the paper's order: 0 keep speed, 1 accelerate
    (+DV_UP), 2 decelerate (-DV_DOWN, ten times slower), both within [V_MIN, V_MAX];
    3 turn clockwise, 4 turn counter-clockwise, by ``TURN_GAIN / (1 + v)^2`` rad. The car
    then moves ``v`` units along its heading.

    **Observation space.** ``Box`` of 10 float32, the paper's "orientation, velocity,
    last-step action, and the sensor measurements":

    ===  ==================================================  ======  =====
    idx  meaning                                             min     max
    ===  ==================================================  ======  =====
    0    heading from the start direction, rad, ccw > 0      -pi     pi
    1    speed, units/step                                   V_MIN   V_MAX
    2-6  last action, one-hot (all 0 after a reset)          0       1
    7    ahead-left ray: distance to a wall / RAY_RANGE      0       1
    8    ahead ray                                           0       1
    9    ahead-right ray                                     0       1
    ===  ==================================================  ======  =====

    The heading is measured in one frame for both tracks, which start alike, and the rays
    do not reach the first curve from the start: the first observation is the same for
    U = 0 and U = 1. A ray reads 1 when no wall is within ``RAY_RANGE``.

    **Rewards.** ``R_FINISH`` (+1) on crossing the finish line, ``R_CONTACT`` (-0.08) on
    a step in contact with a wall, ``R_STEP`` (-0.003) on every other step.

    **Contacts.** A step whose new pose would overlap a wall (a pymunk shape query) is a
    contact: the car stays where it was and keeps its speed (it cannot brake on a wall);
    it turns on the spot if that pose is free.

    **Episode end.** Terminated on crossing the finish line or at the ``MAX_CONTACTS``-th
    contact step (this companion's rule, not the paper's); truncated after ``max_steps``.

    **Arguments.** ``p_straight`` = P(U = 0) in [0, 1]; ``render_mode`` None (the book's
    figures draw the car from :attr:`pose` and :attr:`sensors`); ``max_steps`` (500). ``reset(options={"context": u})`` forces U = u;
    ``info["context"]`` reports U, for evaluation only.

    **Version history.** v0: the calibration in ``CONSTANTS``.

    **Return range.** :meth:`return_range` gives ``(V_l, V_u)`` from the reward rules and
    :attr:`gamma` the discount of the return, so that code which bounds or scores returns
    reads them from the task rather than from this module's globals.
    """

    metadata = {"render_modes": []}

    def __init__(self, p_straight: float = P_STRAIGHT, render_mode: str | None = None,
                 max_steps: int = MAX_STEPS):
        if isinstance(p_straight, (bool, np.bool_)) or not (
                isinstance(p_straight, (int, float, np.integer, np.floating)) and 0.0 <= p_straight <= 1.0):
            raise ValueError(f"p_straight={p_straight!r} must be a probability in [0, 1]")
        if render_mode is not None:
            raise ValueError(f"render_mode={render_mode!r} must be None: the figures of "
                             "companion.book.plotting.racing draw the car")
        if operator.index(max_steps) < 1:
            raise ValueError(f"max_steps={max_steps} must be >= 1")
        self.p_straight, self.render_mode, self.max_steps = float(p_straight), render_mode, max_steps
        self.action_space = spaces.Discrete(5)
        lo = np.array([-math.pi, V_MIN] + [0.0] * 8, dtype=np.float32)
        hi = np.array([math.pi, V_MAX] + [1.0] * 8, dtype=np.float32)
        self.observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self._spaces = {u: _space(TRACKS[u]) for u in TRACKS}
        self._car = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self._shape = pymunk.Poly.create_box(self._car, (CAR_LENGTH, CAR_WIDTH))
        self._filter = pymunk.ShapeFilter(mask=_WALL)
        self._shape.filter = pymunk.ShapeFilter(categories=0b10, mask=_WALL)
        self.context = 0
        self._pose = (0.0, 0.0, 0.0, V_MIN)  # x, y, heading, speed
        self._sensors = (1.0, 1.0, 1.0)

    def _read_sensors(self, x: float, y: float, phi: float) -> tuple[float, float, float]:
        # Each ray is Chipmunk's cpSpaceSegmentQueryFirst called exactly as pymunk's
        # Space.segment_query_first calls it, minus the wrapper's per-call objects (a hit
        # record, a Shape lookup, two Vec2d, a SegmentQueryInfo): the same numbers four
        # times faster, and the rays are a third of a step's time (tests/test_racing.py
        # compares every reading with segment_query_first's)
        space, f, hit = self._space._space, self._filter, _hit_record()
        out = []
        for da in (RAY_ANGLE, 0.0, -RAY_ANGLE):
            shape = _chipmunk.cpSpaceSegmentQueryFirst(
                space, (x, y), (x + RAY_RANGE * math.cos(phi + da), y + RAY_RANGE * math.sin(phi + da)),
                0.0, f, hit)
            out.append(1.0 if shape == _ffi.NULL else hit.alpha)
        return tuple(out)

    def _observe(self, last_action: int | None) -> np.ndarray:
        obs = np.zeros(10, dtype=np.float32)
        obs[0], obs[1] = self._pose[2], self._pose[3]
        if last_action is not None:
            obs[2 + last_action] = 1.0
        obs[7:] = self._sensors
        return obs

    def _info(self, contact: bool, finished: bool) -> dict:
        x, y, heading, speed = self._pose
        return {"context": self.context, "contact": contact, "finished": finished, "x": x,
                "y": y, "heading": heading, "speed": speed, "contacts": self._contacts,
                "steps": self._steps}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        u = int(self.np_random.random() >= self.p_straight)   # U = 0 with prob. p_straight
        offset, turn = self.np_random.uniform(-1.0, 1.0, size=2) * START_JITTER
        if options and options.get("context") is not None:
            u = options["context"]
            if isinstance(u, (bool, np.bool_)) or u not in (0, 1):
                raise ValueError(f"context={u!r} must be 0 (straight) or 1 (curved)")
            u = int(u)
        self.context, self._space = u, self._spaces[u]
        self._pose = (float(offset), 0.0, float(turn), V_MIN)
        self._steps = self._contacts = 0
        self._sensors = self._read_sensors(offset, 0.0, math.pi / 2 + turn)
        return self._observe(None), self._info(False, False)

    def set_pose(self, x: float, y: float, heading: float, speed: float = V_MIN) -> np.ndarray:
        """Place the car (for figures and tests) and return its observation."""
        self._pose = (float(x), float(y), float(heading), float(np.clip(speed, V_MIN, V_MAX)))
        self._sensors = self._read_sensors(x, y, math.pi / 2 + heading)
        return self._observe(None)

    def step(self, action):
        try:
            a = operator.index(action)
        except TypeError:
            a = -1
        if not 0 <= a < 5:
            raise ValueError(f"action={action!r} is not in the action space {self.action_space}")
        x0, y0, th, v = self._pose
        if a == 1:
            v = round(min(v + DV_UP, V_MAX), 9)
        elif a == 2:
            v = round(max(v - DV_DOWN, V_MIN), 9)
        elif a >= 3:
            turn = turn_rate(v)
            th += turn if a == 4 else -turn
        if th > math.pi or th < -math.pi:
            th = (th + math.pi) % (2 * math.pi) - math.pi
        phi = math.pi / 2 + th
        x, y = x0 + v * math.cos(phi), y0 + v * math.sin(phi)
        car, query = self._car, self._space.shape_query
        car.position, car.angle = (x, y), phi
        contact = bool(query(self._shape))
        if contact:                      # stay; turn in place only if that pose is free
            x, y = x0, y0
            car.position = (x, y)
            if query(self._shape):
                th, phi = self._pose[2], math.pi / 2 + self._pose[2]
        self._pose = (x, y, th, v)
        self._sensors = self._read_sensors(x, y, phi)
        self._steps += 1
        self._contacts += contact
        track = TRACKS[self.context]
        fx, fy = track.finish[0]
        finished = (x - fx) * track.forward[0] + (y - fy) * track.forward[1] >= 0.0
        reward = R_FINISH if finished else (R_CONTACT if contact else R_STEP)
        terminated = finished or self._contacts >= MAX_CONTACTS
        truncated = not terminated and self._steps >= self.max_steps
        return self._observe(a), reward, terminated, truncated, self._info(contact, finished)

    @property
    def pose(self) -> tuple[float, float, float, float]:
        """``(x, y, heading, speed)`` of the car (for figures)."""
        return self._pose

    @property
    def sensors(self) -> tuple[float, float, float]:
        """The three ray readings of the current observation (for figures)."""
        return self._sensors

    gamma = GAMMA
    """discount factor of the task's return V"""

    def return_range(self) -> tuple[float, float]:
        """``(V_l, V_u)`` from the reward rules alone, valid for any policy (Theorem 1 needs
        R_V in [V_l, V_u]): a contact at every one of ``max_steps`` steps gives
        ``V_l = R_CONTACT (1 - gamma^T) / (1 - gamma)``; every reward but the terminal
        ``R_FINISH`` is negative, so ``V <= V_u = R_FINISH``."""
        worst = min(R_CONTACT, R_STEP, 0.0)
        return (float(worst * (1 - self.gamma ** self.max_steps) / (1 - self.gamma)), float(max(R_FINISH, 0.0)))


gym.register(id=ENV_ID, entry_point=ContextRacingEnv, max_episode_steps=MAX_STEPS)


def make(p_straight: float = P_STRAIGHT, **kwargs) -> gym.Env:
    """``gym.make`` of the racing environment with P(U = 0) = ``p_straight``."""
    return gym.make(ENV_ID, p_straight=p_straight, **kwargs)
