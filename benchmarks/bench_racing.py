"""Speed of the racing environment (prints figures; not a timed test).

Measures, in one process with uniformly random actions:

1. steps per second of the bare ``ContextRacingEnv`` and of ``gym.make(...)`` (which adds
   gymnasium's order-enforcing, checker and time-limit wrappers), resets included;
2. the bare pymunk work one step is made of, replayed on the same poses: setting the
   car's pose, one shape query for contacts (the environment detects contacts with a
   query rather than ``Space.step``: the car is kinematic and nothing is integrated) and
   three ray (segment) queries; for reference also the cost of a ``Space.step``;
3. the ratio of (1) to (2): how much the Python around pymunk costs;
4. the three rays of a step through pymunk's ``Space.segment_query_first`` and through
   the direct Chipmunk call the environment makes (``ContextRacingEnv._read_sensors``),
   which reads the same numbers without the wrapper's per-call objects.

    .venv/bin/python benchmarks/bench_racing.py [--steps 200000]
"""

from __future__ import annotations

import argparse
import math
import time

CLOCK = time.process_time
"""CPU time of this process: on a shared machine, wall-clock rates fall with the load."""

import gymnasium as gym
import numpy as np

from companion.racing import env as racing


def env_rate(env, actions: np.ndarray, seed: int = 0) -> tuple[float, list]:
    """Steps per second of ``env`` driven by ``actions``; also the poses it visited."""
    base = env.unwrapped
    poses, u = [], 0
    env.reset(seed=seed, options={"context": u})
    t = CLOCK()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            u = 1 - u
            env.reset(options={"context": u})
    dt = CLOCK() - t
    # replay once more, recording the poses (outside the timed loop)
    env.reset(seed=seed, options={"context": 0})
    u = 0
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        x, y, th, _ = base.pose
        poses.append((base.context, x, y, math.pi / 2 + th))
        if term or trunc:
            u = 1 - u
            env.reset(options={"context": u})
    return len(actions) / dt, poses


def bare_rate(poses: list) -> tuple[float, float]:
    """Steps per second of the pymunk calls alone (pose, shape query, three rays); Space.step."""
    env = racing.ContextRacingEnv()
    car, shape, f = env._car, env._shape, env._filter
    spaces = env._spaces
    angles = (racing.RAY_ANGLE, 0.0, -racing.RAY_ANGLE)
    rng = racing.RAY_RANGE
    t = CLOCK()
    for u, x, y, phi in poses:
        space = spaces[u]
        car.position, car.angle = (x, y), phi
        space.shape_query(shape)
        for da in angles:
            space.segment_query_first((x, y), (x + rng * math.cos(phi + da),
                                               y + rng * math.sin(phi + da)), 0.0, f)
    dt = CLOCK() - t
    space = spaces[1]
    n = min(len(poses), 100_000)
    t = CLOCK()
    for _ in range(n):
        space.step(1.0)
    return len(poses) / dt, n / (CLOCK() - t)


def ray_costs(poses: list) -> tuple[float, float]:
    """Microseconds of a step's three rays: pymunk's public query, then the environment's."""
    env = racing.ContextRacingEnv()
    f, spaces, rng = env._filter, env._spaces, racing.RAY_RANGE
    angles = (racing.RAY_ANGLE, 0.0, -racing.RAY_ANGLE)
    t = CLOCK()
    for u, x, y, phi in poses:
        space = spaces[u]
        for da in angles:
            space.segment_query_first((x, y), (x + rng * math.cos(phi + da),
                                               y + rng * math.sin(phi + da)), 0.0, f)
    public = (CLOCK() - t) / len(poses)
    t = CLOCK()
    for u, x, y, phi in poses:
        env._space = spaces[u]
        env._read_sensors(x, y, phi)
    return 1e6 * public, 1e6 * (CLOCK() - t) / len(poses)


def main(argv=None) -> int:
    from companion.pipeline import session

    session.start()   # set up as python -m companion does (companion.pipeline.session)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=200_000)
    args = p.parse_args(argv)
    actions = np.random.default_rng(0).integers(5, size=args.steps)
    raw, poses = env_rate(racing.ContextRacingEnv(), actions)
    made, _ = env_rate(gym.make("companion/ContextRacing-v0"), actions)
    bare, space_step = bare_rate(poses)
    print(f"random actions, {args.steps} steps, contexts alternating, resets included;"
          " rates per second of this process's CPU time")
    print(f"  ContextRacingEnv (bare class) : {raw:9,.0f} steps/s  ({1e6 / raw:5.1f} us/step)")
    print(f"  gym.make (with wrappers)      : {made:9,.0f} steps/s  ({1e6 / made:5.1f} us/step)")
    print(f"  pymunk work alone             : {bare:9,.0f} steps/s  ({1e6 / bare:5.1f} us/step)"
          " = pose + shape query + 3 ray queries")
    print(f"  (a Space.step, for reference  : {1e6 / space_step:5.1f} us; not used by the step)")
    print(f"  ratio bare class / pymunk work: {bare / raw:.2f}x   (target <= 2x, >= 50,000 steps/s)")
    print(f"  ratio gym.make / pymunk work  : {bare / made:.2f}x")
    public, direct = ray_costs(poses)
    print(f"  three rays, Space.segment_query_first: {public:5.1f} us; as the environment casts them:"
          f" {direct:5.1f} us ({public / direct:.1f}x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
