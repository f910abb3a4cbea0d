"""Figures of the racing environment and of the experts (chapters 04 and 05)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import gymnasium as gym
import numpy as np
from matplotlib.lines import Line2D

from companion.racing.experts import TRACK_NAMES, Experts
from companion.racing.env import CAR_LENGTH, CAR_WIDTH, ENV_ID, RAY_ANGLE, RAY_RANGE, TRACKS, ContextRacingEnv
from companion.racing.rollout import Episode, driver, rollout


def draw_track(ax, context: int, trajectories: Sequence | None = None, *,
               pose: tuple | None = None, sensors: Sequence[float] | None = None,
               color: str = "tab:blue", alpha: float = 0.6, title: str | None = None):
    """Draw one track: walls, finish line, driven trajectories, the car and its rays.

    :param trajectories: ``Episode`` objects or (n, 2) arrays of car positions.
    :param pose: ``(x, y, heading, speed)`` of a car to draw, with its rays if ``sensors``.
    """
    if context not in TRACKS:
        raise ValueError(f"context={context!r} must be 0 (straight) or 1 (curved)")
    t = TRACKS[context]
    ax.plot(t.centre[:, 0], t.centre[:, 1], color="0.8", lw=0.8, ls="--")
    for wall in (t.left, t.right):
        ax.plot(wall[:, 0], wall[:, 1], color="black", lw=1.5)
    ax.plot(*np.array([t.left[0], t.right[0]]).T, color="black", lw=1.5)
    ax.plot(*t.finish.T, color="tab:green", lw=3)
    for traj in trajectories or ():
        xy = traj.positions if isinstance(traj, Episode) else np.asarray(traj)
        ax.plot(xy[:, 0], xy[:, 1], color=color, lw=1, alpha=alpha)
    if pose is not None:
        x, y, heading = pose[:3]
        phi = math.pi / 2 + heading
        if sensors is not None:
            for da, s in zip((RAY_ANGLE, 0.0, -RAY_ANGLE), sensors):
                d = RAY_RANGE * np.array([math.cos(phi + da), math.sin(phi + da)])
                ax.plot([x, x + d[0]], [y, y + d[1]], color="tab:red", lw=0.6, ls=":")
                ax.plot([x, x + s * d[0]], [y, y + s * d[1]], color="tab:red", lw=1.2)
                if s < 1.0:
                    ax.plot(x + s * d[0], y + s * d[1], "o", color="tab:red", ms=3)
        c, s_ = math.cos(phi), math.sin(phi)
        corners = np.array([[a * CAR_LENGTH / 2, b * CAR_WIDTH / 2]
                            for a, b in ((1, 1), (-1, 1), (-1, -1), (1, -1))])
        box = corners @ np.array([[c, s_], [-s_, c]]) + (x, y)
        ax.fill(box[:, 0], box[:, 1], color="tab:blue", zorder=3)
    ax.set_aspect("equal")
    ax.axis("off")
    if title:
        ax.set_title(title, fontsize=10)
    return ax


def film(axes, policy: Callable[[np.ndarray], int], seed: int, context: int) -> np.ndarray:
    """One episode of ``policy`` drawn at ``len(axes)`` evenly spaced steps: the track, the
    path so far, the car and its rays on each axis. :returns: the steps shown."""
    env = ContextRacingEnv()
    length = rollout(env, policy, seed, context).steps
    steps = np.linspace(0, length, len(axes)).round().astype(int)
    obs, info = env.reset(seed=seed, options={"context": context})
    path, shown = [(info["x"], info["y"])], iter(zip(steps, axes))
    t_next, ax = next(shown)
    for t in range(length + 1):
        if t > 0:
            obs, _, _, _, info = env.step(policy(obs))
            path.append((info["x"], info["y"]))
        while ax is not None and t == t_next:
            draw_track(ax, context, [np.array(path)], pose=env.pose, sensors=env.sensors, title=f"step {t}")
            t_next, ax = next(shown, (None, None))
    return steps


def plot_learning_curves(ax, bundle: Experts, window: int = 25) -> None:
    """Training returns V against PPO timesteps, as a running mean over ``window`` episodes:
    every PPO run thin, the run chosen as the expert thick, one colour per track."""
    for u, runs in bundle.run_curves.items():
        others = [j for j in range(len(runs)) if j != bundle.chosen[u]]
        for j, c in enumerate(runs):
            w, chosen = max(1, min(window, len(c))), j == bundle.chosen[u]
            label = (f"expert U={u} ({TRACK_NAMES[u]}), seed {bundle.runs[u][j]['seed']}" if chosen
                     else f"other runs, U={u}" if j == others[0] else None)
            ax.plot(c[w - 1:, 0], np.convolve(c[:, 1], np.ones(w) / w, mode="valid"), color=f"C{u}",
                    lw=1.8 if chosen else 0.7, alpha=1.0 if chosen else 0.45, label=label)
    ax.set_xlabel("PPO timesteps on its own track")
    ax.set_ylabel(f"episode return V (mean of {window})")
    ax.legend(fontsize=10)


def draw_drivers(axes, drivers: dict, seeds: Sequence[int], env: gym.Env, tick: int = 10,
                 colors: dict | None = None) -> None:
    """One panel per (track, driver): ``axes[u][j]`` shows driver ``j`` of ``drivers`` (name
    -> observation -> action) on track ``u``, an episode per seed, with a dot every ``tick``
    steps along the first one, so that wide dots mean a fast car and dense dots a slow one
    (on the straight track the drivers take the same line, and the dots tell them apart).
    Each panel's title says how many of the episodes finished and their mean length."""
    colors = colors or {}
    for u, row in zip((0, 1), axes):
        for j, (ax, (name, d)) in enumerate(zip(row, drivers.items())):
            color = colors.get(name, f"C{j}")
            eps = [rollout(env, d, s, u) for s in seeds]
            draw_track(ax, u, eps, color=color, alpha=0.7)
            dots = eps[0].positions[::tick]
            ax.plot(dots[:, 0], dots[:, 1], "o", color=color, ms=3.5, zorder=4)
            done = sum(e.finished for e in eps)
            steps = np.mean([e.steps for e in eps])
            ax.set_title(f"{name}, U = {u}\nfinished {done} of {len(eps)}, {steps:.0f} steps",
                         fontsize=8)


def draw_driven(axes, policies: dict, episodes: int = 3, seed: int = 0, env_id: str = ENV_ID) -> None:
    """Drive each of ``policies`` (name -> policy) ``episodes`` times on each track (U forced,
    for the figure) and draw the car's path on ``axes[u]`` with racing.draw_track."""
    env, colors = gym.make(env_id), [f"C{j}" for j in range(len(policies))]
    for u, ax in zip((0, 1), axes):
        draw_track(ax, u, title=f"U={u}: {TRACK_NAMES[u]} track")
        for (name, pol), col in zip(policies.items(), colors):
            eps = [rollout(env, driver(pol, seed + i), seed + i, context=u) for i in range(episodes)]
            draw_track(ax, u, eps, color=col, alpha=0.8)
    for ax in axes:   # under each track, clear of the drawing
        ax.legend([Line2D([], [], color=c) for c in colors], list(policies), loc="upper center",
                  bbox_to_anchor=(0.5, 0.0))
