"""The oracle: the best context-unaware policy we can train, an estimate of pi* (Problem 1).

pi* maximises the mixed value E_{P(U)}[V | pi] over context-unaware policies (eq. (1)),
so any such policy's value is a lower bound on V(pi*). We train two PPO candidates with
the same budget (SB3's defaults, 8 mixed-context environments x 256 steps per rollout,
the basis policies' architecture): one from random weights and one from the basis policy
with the higher value at the start. The better candidate on the *selection* seeds is the
oracle; its value is then reported on the evaluation seeds that score every method, so
the choice is not fitted to the seeds it is judged on. (From scratch, PPO can settle on a
straight-track driver that crashes in the curves, worse than the best basis policy.)
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from joblib import Parallel, delayed
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from tqdm.auto import tqdm

from companion.pipeline import artifacts, profiles
from companion.racing import basis, experts, env as racing
from companion.racing.basis import load_basis
from companion.racing.env import P_STRAIGHT
from companion.racing.rollout import Evaluator

SEED = 2021
CANDIDATES = ("from scratch", "from the best basis policy")
SCORING_SEED = 10_000
"""first seed of the evaluation episodes that score every method (``rollout.Evaluator``'s default)"""
SELECTION_SEED = 40_000
"""first seed of the episodes that choose between the candidates: no method is scored on them"""


@dataclass(frozen=True)
class OracleBudget:
    """What the oracle spends under one profile."""

    steps: int
    """PPO steps of each candidate"""
    eval_per_context: int
    """evaluation episodes per context (the transfer experiment's number)"""
    checkpoints: int = 10
    """evaluations of each candidate during its training (its learning curve)"""

    def __post_init__(self):
        for name in ("steps", "eval_per_context", "checkpoints"):
            if getattr(self, name) < 1:
                raise ValueError(f"OracleBudget.{name}={getattr(self, name)} must be >= 1")


BUDGETS = {"ci": OracleBudget(steps=40_960, eval_per_context=10),
           "full": OracleBudget(steps=300_000, eval_per_context=25)}


class _Bar(BaseCallback):
    """One progress bar across chunked ``learn()`` calls."""

    def __init__(self, total: int, progress: bool, desc: str):
        super().__init__()
        self.bar = tqdm(total=total, desc=desc, disable=not progress)

    def _on_step(self) -> bool:
        self.bar.update(self.training_env.num_envs)
        return True


def choose(reports: list[dict]) -> int:
    """The candidate to keep: the one with the highest value on the selection seeds
    (``selection_value``), never the value on the scoring seeds that every method is
    judged on; the first of equals."""
    if not reports:
        raise ValueError("no candidate to choose from")
    return int(np.argmax([r["selection_value"] for r in reports]))


def train_candidate(policy_kwargs: dict, gamma: float, init: dict | None, budget: OracleBudget,
                     progress: bool, folder: str, name: str, seed: int = SEED) -> dict:
    """One candidate: PPO from random weights (``init`` None) or from a basis policy."""
    torch.set_num_threads(1)
    start = time.perf_counter()
    venv = make_vec_env(lambda: racing.make(P_STRAIGHT), n_envs=8, seed=seed)
    model = PPO("MlpPolicy", venv, policy_kwargs=dict(policy_kwargs), n_steps=256, batch_size=256,
                gamma=gamma, seed=seed, device="cpu", verbose=0)
    if init is not None:
        model.policy.load_state_dict(init)
    p = (P_STRAIGHT, 1 - P_STRAIGHT)
    score = Evaluator(p, budget.eval_per_context, gamma, seed=SCORING_SEED)
    curve, chunk = [(0, float(score(model.policy)))], max(budget.steps // budget.checkpoints, 1)
    bar = _Bar(budget.steps, progress, f"oracle PPO steps, {name}")
    while model.num_timesteps < budget.steps:  # learn in chunks, evaluating after each one
        model.learn(min(chunk, budget.steps - model.num_timesteps), progress_bar=False, callback=bar,
                    reset_num_timesteps=False)
        curve.append((int(model.num_timesteps), float(score(model.policy))))
    bar.bar.close()
    model.save(Path(folder) / f"oracle-{'warm' if init is not None else 'scratch'}.zip")
    selection = Evaluator(p, budget.eval_per_context, gamma, seed=SELECTION_SEED)(model.policy)
    return {"candidate": name, "value": curve[-1][1], "selection_value": float(selection),
            "seconds": time.perf_counter() - start, "curve": curve}


def oracle_params(config: profiles.Config) -> dict:
    """The oracle's cache key: the basis stage it starts from, its budget and its code."""
    eb, bb = config.budget(experts.BUDGETS), config.budget(basis.BUDGETS)
    return {"basis": basis.basis_params(eb, bb, racing.ENV_ID), "budget": asdict(config.budget(BUDGETS)),
            "p_straight": P_STRAIGHT, "seed": config.offset(SEED), "code": artifacts.code_key(__name__)}


def load_oracle(config: profiles.Config):
    """The oracle policy (cached) and its mixed value on the scoring seeds: ``(policy, value)``.
    With two or more ``config.jobs`` the two candidates train in parallel processes."""
    progress = config.progress
    budget, b = config.budget(BUDGETS), load_basis(config)

    def build(folder: Path) -> None:
        p = (P_STRAIGHT, 1 - P_STRAIGHT)
        start = Evaluator(p, budget.eval_per_context, b.gamma, seed=SCORING_SEED)
        best = int(np.argmax([start(pol) for pol in b.policies]))   # the better mu_k at the start
        inits = (None, b.policies[best].state_dict())
        args = [(dict(b.policy_kwargs), b.gamma, init, budget, progress, str(folder), cand, config.offset(SEED))
                for init, cand in zip(inits, CANDIDATES)]
        if config.jobs > 1:
            reports = Parallel(n_jobs=2)(delayed(train_candidate)(*a) for a in args)
        else:
            reports = [train_candidate(*a) for a in args]
        chosen = choose(reports)
        (folder / "value.json").write_text(json.dumps({"value": reports[chosen]["value"], "chosen": chosen,
                                                       "start_arm": best, "candidates": reports}))

    def load(folder: Path):
        info = json.loads((folder / "value.json").read_text())
        file = ("oracle-scratch.zip", "oracle-warm.zip")[info["chosen"]]
        return PPO.load(folder / file, device="cpu").policy, info["value"]

    return artifacts.cached("oracle", oracle_params(config), build, load, verbose=False)


def oracle_candidates(config: profiles.Config):
    """The candidates: value (scoring seeds), selection value, seconds, learning curve, chosen."""
    import pandas as pd

    load_oracle(config)
    info = json.loads((artifacts.artifact_path("oracle", oracle_params(config)) / "value.json").read_text())
    frame = pd.DataFrame(info["candidates"]).set_index("candidate")
    frame["chosen"] = [i == info["chosen"] for i in range(len(frame))]
    return frame
