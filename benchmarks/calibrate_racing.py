"""Calibration of the racing environment with short PPO runs (prints figures; not a test).

Trains one PPO expert per track (stable-baselines3, one torch thread, ``DummyVecEnv``,
seeded), then drives each expert and each scripted driver on each track and prints
mean return V, finish rate and steps, and the four numbers of the paper's Table 2:
E[V | mu_0], E[V | mu_1] (each expert on its own track) and E[V | do(mu_k)] (each
expert over the mixed contexts, P(U = 0) = 0.7).

    .venv/bin/python benchmarks/calibrate_racing.py --straight-steps 50000 --curve-steps 300000
"""

from __future__ import annotations

import argparse
import time

import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv

from companion.racing import drivers, env as racing
from companion.racing.rollout import evaluate

PRESETS = {
    "fast": (8, dict(n_steps=256, batch_size=256, n_epochs=10, learning_rate=3e-4,
                     gamma=racing.GAMMA, gae_lambda=0.95, clip_range=0.2, ent_coef=0.0)),
    "sb3": (1, dict(n_steps=2048, batch_size=64, n_epochs=10, learning_rate=3e-4,
                    gamma=racing.GAMMA, gae_lambda=0.95, clip_range=0.2, ent_coef=0.0)),
}
"""(environments in the DummyVecEnv, PPO settings): "sb3" is SB3's defaults on one
environment; "fast" collects the same 2,048 steps per update from 8 environments in
larger minibatches (fewer, batched network calls: several times the steps per second)."""


def train(context: int, steps: int, seed: int, preset: str = "fast") -> PPO:
    """A PPO expert trained only on track ``context`` (P(U = 0) set to 1 or 0)."""
    torch.set_num_threads(1)
    n_envs, kwargs = PRESETS[preset]
    env = make_vec_env(racing.ENV_ID, n_envs=n_envs, seed=seed,
                       vec_env_cls=DummyVecEnv,
                       env_kwargs={"p_straight": 1.0 if context == 0 else 0.0,
                                   "render_mode": None})   # make_vec_env's default, rgb_array, is refused
    model = PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **kwargs)
    return model.learn(total_timesteps=steps)


def as_policy(model: PPO, deterministic: bool):
    return lambda obs: int(model.predict(obs, deterministic=deterministic)[0])


def row(name: str, policy, episodes: int, seed: int) -> dict:
    s = {u: evaluate(policy, u, episodes, seed=seed) for u in (0, 1)}
    mixed = racing.P_STRAIGHT * s[0]["return"] + (1 - racing.P_STRAIGHT) * s[1]["return"]
    print(f"{name:28s}" + "".join(
        f" | U={u}: V={s[u]['return']:+.3f} fin={s[u]['finish_rate']:.2f} "
        f"steps={s[u]['steps']:5.1f} cont={s[u]['contacts']:4.1f}" for u in (0, 1))
        + f" | mixed {mixed:+.3f}")
    return {"own0": s[0]["return"], "own1": s[1]["return"], "mixed": mixed}


def main(argv=None) -> int:
    from companion.pipeline import session

    session.start()   # set up as python -m companion does (companion.pipeline.session)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--straight-steps", type=int, default=50_000)
    p.add_argument("--curve-steps", type=int, default=300_000)
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--preset", choices=sorted(PRESETS), default="fast")
    args = p.parse_args(argv)
    n_envs, kwargs = PRESETS[args.preset]
    print(f"PPO preset {args.preset}: n_envs={n_envs} {kwargs}")
    row("scripted straight_driver", drivers.straight_driver, args.episodes, 10_000)
    row("scripted curve_driver", drivers.curve_driver, args.episodes, 10_000)
    for seed in args.seeds:
        t = time.perf_counter()
        mu0 = train(0, args.straight_steps, seed, args.preset)
        t0 = time.perf_counter() - t
        t = time.perf_counter()
        mu1 = train(1, args.curve_steps, seed, args.preset)
        t1 = time.perf_counter() - t
        print(f"seed {seed}: straight expert {args.straight_steps} steps in {t0:.3g} s, "
              f"curved expert {args.curve_steps} steps in {t1:.3g} s")
        for det in (True, False):
            tag = "deterministic" if det else "sampled"
            a = row(f"PPO mu_0 seed {seed} {tag}", as_policy(mu0, det), args.episodes, 10_000)
            b = row(f"PPO mu_1 seed {seed} {tag}", as_policy(mu1, det), args.episodes, 10_000)
            print(f"  Table 2 ({tag}): E[V|mu_0]={a['own0']:.3f} E[V|mu_1]={b['own1']:.3f} "
                  f"E[V|do(mu_0)]={a['mixed']:.3f} E[V|do(mu_1)]={b['mixed']:.3f} "
                  "(paper: 0.479, 0.244, -0.10, 0.22)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
