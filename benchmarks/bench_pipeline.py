"""Each stage of one draw of the racing chain beside the floor of its work (prints figures).

Runs the stages of one draw in order, in one process (``jobs=1``, so every step is
counted here) and in a fresh, empty artifact cache (a temporary folder unless ``--cache``
is given), so every stage is built cold. Per stage it counts the environment steps
(calls of ``ContextRacingEnv.step``) and the gradient steps (calls of an optimizer's
``step``, SB3's PPO and behaviour cloning alike), and measures the wall-clock and the
CPU seconds of the process. Beside them it measures, in
the same run, the bare costs those counts are made of:

- an environment step without any policy (random actions, ``gym.make`` wrappers included);
- one gradient step of the basis policies' network (SB3 ``MlpPolicy``, 64 x 64 actor and
  critic) on a minibatch of 256: ``evaluate_actions``, backward, clip, Adam;
- one policy row in a batched forward pass (16 observations at once, SB3's distribution).

The floor of a stage is ``env steps x (env cost + row cost) + gradient steps x gradient
cost``: what its counted work costs with no overhead around it, every step acted on by
one row of a batched forward pass (a scripted driver's steps are counted as if a network
drove them, so the floor of a stage of scripted drivers is a little high). The last column is
the stage's CPU seconds over that floor.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_pipeline.py --profile ci
    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_pipeline.py --profile full --json /tmp/bench.json
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

COUNTS = {"env": 0, "grad": 0}
STAGES = ("experts", "dataset", "basis", "table2", "oracle", "headroom", "transfer")
"""the stages of one draw, in order"""


def _count_calls():
    """Wrap the three kinds of work so that every call adds to :data:`COUNTS`."""
    import torch

    from companion.racing.env import ContextRacingEnv

    step = ContextRacingEnv.step

    def counted_step(self, action):
        COUNTS["env"] += 1
        return step(self, action)

    ContextRacingEnv.step = counted_step
    for opt in (torch.optim.Adam, torch.optim.AdamW, torch.optim.SGD):
        original = opt.step

        def counted(self, *a, _original=original, **k):
            COUNTS["grad"] += 1
            return _original(self, *a, **k)

        opt.step = counted


def bare_costs(repeats: int = 2000) -> dict[str, float]:
    """CPU seconds of one environment step, one gradient step at minibatch 256, one
    policy row in a forward pass of 16 rows: measured now, on this machine."""
    import gymnasium as gym
    import numpy as np
    import torch
    from stable_baselines3 import PPO

    from companion.racing import env as racing
    from companion.racing.experts import POLICY_KWARGS

    torch.set_num_threads(1)
    env = gym.make(racing.ENV_ID)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    start, n = time.process_time(), 20 * repeats
    for _ in range(n):
        _, _, term, trunc, _ = env.step(int(rng.integers(5)))
        if term or trunc:
            env.reset(seed=int(rng.integers(1 << 30)))
    env_cost = (time.process_time() - start) / n
    policy = PPO("MlpPolicy", env, policy_kwargs=POLICY_KWARGS, device="cpu", seed=0).policy
    obs = torch.as_tensor(rng.normal(size=(256, env.observation_space.shape[0])), dtype=torch.float32)
    act = torch.as_tensor(rng.integers(5, size=256))
    start = time.process_time()
    for _ in range(repeats // 10):
        values, logp, _ = policy.evaluate_actions(obs, act)
        loss = -logp.mean() + values.pow(2).mean()
        policy.optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), 0.5)
        policy.optimizer.step()
    grad_cost = (time.process_time() - start) / (repeats // 10)
    start = time.process_time()
    with torch.no_grad():
        for _ in range(repeats):
            policy.get_distribution(obs[:16])
    row_cost = (time.process_time() - start) / (16 * repeats)
    return {"env step": env_cost, "gradient step (256)": grad_cost, "policy row (batch 16)": row_cost}


def main(argv: list[str] | None = None) -> int:
    from companion.pipeline import session

    session.start()   # set up as python -m companion does (companion.pipeline.session)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--profile", choices=("ci", "full"), default="ci")
    p.add_argument("--cache", default=None, help="artifact folder (default: a new temporary one)")
    p.add_argument("--json", default=None, help="also write the table here")
    p.add_argument("--stages", nargs="*", default=None, choices=STAGES,
                   help="only these stages, in the chain's order (default: all; none: the bare costs alone)")
    p.add_argument("--repeats", type=int, default=2000, help="repeats of each bare cost's measurement")
    args = p.parse_args(argv)
    os.environ["COMPANION_CACHE"] = args.cache or tempfile.mkdtemp(prefix="bench-pipeline-")
    os.environ["COMPANION_JOBS"] = "1"

    _count_calls()
    from companion.pipeline import profiles
    from companion.racing import basis, ceiling, experts, oracle, results, table2

    config = profiles.Config.from_env(args.profile, jobs=1, progress=False)
    stages = {
        "experts": lambda: experts.expert_bundle(config),
        "dataset": lambda: experts.load_dataset(config),
        "basis": lambda: basis.load_basis(config),
        "table2": lambda: table2.table2(config),
        "oracle": lambda: oracle.load_oracle(config),
        "headroom": lambda: ceiling.references(config),
        "transfer": lambda: results.run_experiment(config, sensitivity_study=False),
    }
    costs = bare_costs(args.repeats)
    rows = {}
    for name, run in stages.items():
        if args.stages is not None and name not in args.stages:
            continue
        before = dict(COUNTS)
        wall, cpu = time.perf_counter(), time.process_time()
        run()
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        n = {k: COUNTS[k] - before[k] for k in COUNTS}
        floor = n["env"] * (costs["env step"] + costs["policy row (batch 16)"]) \
            + n["grad"] * costs["gradient step (256)"]
        rows[name] = {"env steps": n["env"], "gradient steps": n["grad"],
                      "wall s": wall, "cpu s": cpu, "floor s": floor, "cpu / floor": cpu / floor if floor else None}
        r = rows[name]
        ratio = f"{r['cpu / floor']:6.1f}" if r["cpu / floor"] else "     -"
        print(f"{name:9s} env steps {n['env']:>10,}  gradient steps {n['grad']:>7,}  "
              f"wall {wall:7.1f} s  cpu {cpu:7.1f} s  floor {floor:6.1f} s  cpu/floor {ratio}", flush=True)
    print("bare costs (CPU seconds): " + ", ".join(f"{k} {v * 1e6:.1f} µs" for k, v in costs.items()))
    total = {k: sum(r[k] for r in rows.values()) for k in ("wall s", "cpu s", "floor s")}
    print(f"one draw, profile {args.profile}, one process: wall {total['wall s']:.0f} s, cpu {total['cpu s']:.0f} s, "
          f"floor {total['floor s']:.0f} s (cache {os.environ['COMPANION_CACHE']})")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"profile": args.profile, "bare_costs": costs, "stages": rows, "total": total}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
