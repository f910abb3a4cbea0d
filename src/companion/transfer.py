"""The transfer experiment (Sec. 4, Fig. 2b): Algorithm 1 with PPO against its baselines.

:func:`algorithm1` is the paper's Algorithm 1, line by line, for any arms that can run an
episode and learn from it: the PPO-improved basis policies of :mod:`companion.finetune`,
or frozen arms that replay recorded returns (the cheap sensitivity study). The same
loop gives both baselines: plain UCB is ``CausalUCB`` without bounds over the same basis
policies, and direct imitation is a one-arm "bandit" over the policy cloned on all the
data. A trial runs the three methods on the same sequence of contexts and episode seeds;
trials are independent, cached one artifact each, and run serially, in joblib processes
or on a dask.distributed cluster. The oracle is a context-unaware PPO policy trained from
scratch on the mixed-context environment, an estimate of the optimum pi* of Problem 1.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from . import artifacts
from .finetune import Evaluator, Finetune, OnlineLearner, make_model
from .profiles import current, select
from .ucb import CausalUCB

ENV_ID = "companion/ContextRacing-v0"
P_STRAIGHT = 0.7
"""P(U = 0), as in the paper"""
METHODS = ("causal_ucb", "ucb", "direct_imitation")
"""Algorithm 1, Algorithm 1 without causal bounds, direct imitation (Fig. 2b's three curves)"""
SEED = 2021
STAGE = "transfer-trial"


@dataclass(frozen=True)
class TransferBudget:
    """Budgets of the transfer experiment for one profile."""

    trials: int
    """independent trials per method, each with its own seed"""
    episodes: int
    """E, episodes per trial (Algorithm 1's line-2 pulls included)"""
    eval_every: int
    """M, episodes between two evaluations of the policy the method would output"""
    eval_per_context: int
    """fixed evaluation episodes in each context"""
    oracle_steps: int
    """PPO steps of the context-unaware oracle"""
    sensitivity_trials: int
    """trials per cell of the (tie rule x exploration scale) study with frozen arms"""
    pool_per_context: int
    """recorded episodes per frozen arm and context that the study resamples"""


BUDGETS = {
    "ci": TransferBudget(trials=4, episodes=60, eval_every=20, eval_per_context=8,
                         oracle_steps=40_000, sensitivity_trials=40, pool_per_context=40),
    "full": TransferBudget(trials=10, episodes=300, eval_every=20, eval_per_context=30,
                           oracle_steps=1_000_000, sensitivity_trials=200, pool_per_context=200),
}

SCHEME = Finetune()
"""The online-improvement scheme of line 6 (chosen by benchmarks/search_finetune.py)."""


def racing_env() -> gym.Env:
    """A fresh racing environment with P(U = 0) = 0.7 (importable, so workers can build it)."""
    import companion.racing  # noqa: F401  (registers the environment)

    return gym.make(ENV_ID, p_straight=P_STRAIGHT)


@dataclass(frozen=True)
class Setup:
    """Everything one trial needs; picklable, so it travels to joblib or dask workers."""

    policies: tuple
    """state dicts of the basis policies mu_k"""
    direct_imitation: dict
    """state dict of pi_DI, cloned on all the data"""
    policy_kwargs: dict
    """architecture shared by every policy (``PPO("MlpPolicy", env, policy_kwargs=...)``)"""
    lower: tuple
    """l_k per arm (Theorem 1)"""
    upper: tuple
    """h_k per arm (Theorem 1)"""
    gamma: float
    """discount factor of the return V"""
    episodes: int
    eval_every: int
    eval_per_context: int
    p_context: tuple = (P_STRAIGHT, 1 - P_STRAIGHT)
    make_env: Callable[[], gym.Env] = racing_env
    scheme: Finetune | None = SCHEME
    tie: str = "mean"
    scale: float = 1.0
    methods: tuple = METHODS

    def params(self) -> dict:
        """What determines a trial's result (the cache key), weights included by hash."""
        h = hashlib.sha256()
        for sd in (*self.policies, self.direct_imitation):
            for name in sorted(sd):
                h.update(name.encode() + sd[name].detach().cpu().numpy().tobytes())
        d = {k: v for k, v in asdict(self).items() if k not in ("policies", "direct_imitation")}
        d["make_env"] = getattr(self.make_env, "__qualname__", repr(self.make_env))
        return {**d, "weights": h.hexdigest(), "seed": SEED}


def schedule(trial: int, episodes: int, p_context: Sequence[float]) -> list[tuple[int, int]]:
    """The (episode seed, context U ~ P(U)) of every episode of a trial, shared by all methods."""
    rng = np.random.default_rng([SEED, trial])
    contexts = rng.choice(len(p_context), size=episodes, p=np.asarray(p_context))
    seeds = rng.integers(0, 2**31 - 1, size=episodes)
    return [(int(s), int(u)) for s, u in zip(seeds, contexts)]


def output_arm(bandit: CausalUCB) -> int:
    """Line 10's mu_k*: the arm chosen most often (ties: higher V_hat_k, then lower k)."""
    counts, means = bandit.counts, np.nan_to_num(bandit.means, nan=-np.inf)
    return int(np.lexsort((-np.arange(len(counts)), means, counts))[-1])


def algorithm1(arms: Sequence, bandit: CausalUCB, env: gym.Env | None,
               episodes: Sequence[tuple[int, int]], evaluate: Callable | None = None,
               eval_every: int = 0) -> dict[str, np.ndarray]:
    """Algorithm 1 (Liu et al. 2021) over ``arms``; with ``bandit`` unbounded, plain UCB.

    :param arms: objects with ``run_episode(env, seed, context)``, ``observe(trajectory)``
        and ``policy`` (:class:`~companion.finetune.OnlineLearner`, or frozen arms).
    :param episodes: the (seed, context) of every episode; their number is E.
    :param evaluate: maps a policy to its mixed value, called every ``eval_every`` episodes
        on the policy the method would output now.
    :returns: per-episode ``returns``, ``arms``, ``contexts``; ``evals`` at checkpoints.
    """
    E = len(episodes)
    out = {"returns": np.zeros(E), "arms": np.zeros(E, dtype=int), "contexts": np.zeros(E, dtype=int)}
    evals = []
    # line 1: arms with h_k < l_max are removed when the bandit is built (bandit.active)
    for i, (seed, context) in enumerate(episodes):
        # line 2 (the first pulls: every active arm once), then for episode i = 1, 2, ...:
        #   line 4: H_hat_k(i) = min{H_k(i), h_k} with H_k(i) = V_hat_k(i-1) + sqrt(2 f(i) / T_k(i-1))
        #   line 5: k* = argmax_k H_hat_k(i), ties by the bandit's stated rule
        k = bandit.select()
        # line 6: execute mu_k* during the episode, then update it (the arm's fine-tuning scheme)
        trajectory = arms[k].run_episode(env, seed, context)
        arms[k].observe(trajectory)
        # lines 7-8: V(i) updates the running mean V_hat_k* and the count T_k*
        bandit.update(k, trajectory.value)
        out["returns"][i], out["arms"][i], out["contexts"][i] = trajectory.value, k, trajectory.context
        if evaluate is not None and eval_every and (i + 1) % eval_every == 0:
            # line 10 (asked early): the policy mu_k* the method would output now
            evals.append(evaluate(arms[output_arm(bandit)].policy))
    out["evals"] = np.asarray(evals, dtype=float)
    return out


def method_arms(setup: Setup, method: str, env: gym.Env, seed: int) -> tuple[list, CausalUCB]:
    """The arms and the bandit of one method, every arm a fresh PPO model from its BC policy."""
    if method not in METHODS:
        raise ValueError(f"method={method!r} is not one of {METHODS}")
    states = [setup.direct_imitation] if method == "direct_imitation" else list(setup.policies)
    seeds = np.random.SeedSequence([SEED, seed]).generate_state(len(states) + 1)
    lr = setup.scheme.lr if setup.scheme else 1e-4
    arms = [OnlineLearner(make_model(env, setup.policy_kwargs, sd, lr, int(s)), setup.scheme,
                          setup.gamma, int(s)) for sd, s in zip(states, seeds[1:])]
    bounds = (setup.lower, setup.upper) if method == "causal_ucb" else (None, None)
    bandit = CausalUCB(len(arms), *bounds, seed=int(seeds[0]), scale=setup.scale, tie=setup.tie)
    return arms, bandit


def run_trial(setup: Setup, trial: int) -> dict[str, dict[str, np.ndarray]]:
    """One trial: every method of ``setup`` on the same contexts and episode seeds."""
    torch.set_num_threads(1)
    env = setup.make_env()
    evaluate = Evaluator(setup.make_env, setup.p_context, setup.eval_per_context, setup.gamma)
    episodes = schedule(trial, setup.episodes, setup.p_context)
    out = {}
    for m, method in enumerate(setup.methods):
        arms, bandit = method_arms(setup, method, env, seed=1000 * trial + m)
        out[method] = algorithm1(arms, bandit, env, episodes, evaluate, setup.eval_every)
    return out


def _save(result: dict, folder: Path) -> None:
    np.savez(folder / "trial.npz", **{f"{m}/{k}": v for m, d in result.items() for k, v in d.items()})


def _load(folder: Path) -> dict:
    out: dict = {}
    with np.load(folder / "trial.npz") as z:
        for key in z.files:
            m, k = key.split("/")
            out.setdefault(m, {})[k] = z[key]
    return out


def _tagged(setup: Setup, trial: int) -> tuple[int, dict]:
    return trial, run_trial(setup, trial)


def _execute(setup: Setup, trials: Sequence[int], jobs: int,
             scheduler: str | None) -> Iterator[tuple[int, dict]]:
    """Yield (trial, result) as trials finish: dask if ``scheduler``, else joblib/serial."""
    if scheduler:
        from distributed import Client, as_completed

        with Client(scheduler) as client:
            futures = [client.submit(_tagged, setup, t, pure=False) for t in trials]
            for future in as_completed(futures):
                yield future.result()
    elif jobs > 1 and len(trials) > 1:
        from joblib import Parallel, delayed

        yield from Parallel(n_jobs=jobs, return_as="generator_unordered")(
            delayed(_tagged)(setup, t) for t in trials)
    else:
        for t in trials:
            yield _tagged(setup, t)


def run_trials(setup: Setup, trials: int, jobs: int = 1, scheduler: str | None = None,
               progress: bool = True) -> list[dict]:
    """Trials ``0..trials-1`` of ``setup``; each cached on arrival, so a rerun resumes."""
    if jobs < 1:
        raise ValueError(f"jobs={jobs} must be >= 1")
    from tqdm.auto import tqdm

    params = [{**setup.params(), "trial": t} for t in range(trials)]
    todo = [t for t in range(trials)
            if not artifacts.is_valid(artifacts.artifact_path(STAGE, params[t]), params[t])]
    with tqdm(total=trials, initial=trials - len(todo), desc="transfer trials",
              disable=not progress) as bar:
        for t, result in _execute(setup, todo, jobs, scheduler):
            artifacts.cached(STAGE, params[t], lambda f, r=result: _save(r, f), _load, verbose=False)
            bar.update()
    return [artifacts.cached(STAGE, params[t], lambda f, t=t: _save(run_trial(setup, t), f),
                             _load, verbose=False) for t in range(trials)]


# ---------------------------------------------------------------------------------------
# The real pieces: basis policies, bounds, oracle


def racing_setup(profile: str | None = None, **overrides) -> Setup:
    """The :class:`Setup` of the racing experiment from the basis policies and Table 2."""
    from .basis import load_basis, table2

    budget, b, t2 = select(BUDGETS, profile), load_basis(profile), table2(profile)
    return Setup(policies=tuple(p.state_dict() for p in b.policies),
                 direct_imitation=b.direct_imitation.state_dict(), policy_kwargs=dict(b.policy_kwargs),
                 lower=tuple(map(float, t2.lower)), upper=tuple(map(float, t2.upper)),
                 gamma=float(b.gamma), episodes=budget.episodes, eval_every=budget.eval_every,
                 eval_per_context=budget.eval_per_context, **overrides)


def load_oracle(profile: str | None = None, progress: bool = True):
    """The context-unaware PPO oracle (cached) and its mixed value on the evaluation seeds.

    Trained from scratch on the mixed-context environment with the basis policies'
    architecture and SB3's PPO defaults (8 environments x 256 steps per rollout).
    :returns: ``(policy, value)``.
    """
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    from .basis import load_basis

    budget, b = select(BUDGETS, profile), load_basis(profile)
    params = {"env": ENV_ID, "p_straight": P_STRAIGHT, "steps": budget.oracle_steps, "seed": SEED,
              "policy_kwargs": b.policy_kwargs, "gamma": b.gamma, "n_envs": 8, "n_steps": 256,
              "eval_per_context": budget.eval_per_context}

    def build(folder: Path) -> None:
        torch.set_num_threads(1)
        venv = make_vec_env(racing_env, n_envs=8, seed=SEED)
        model = PPO("MlpPolicy", venv, policy_kwargs=dict(b.policy_kwargs), n_steps=256, batch_size=256,
                    gamma=b.gamma, seed=SEED, device="cpu", verbose=0)
        model.learn(budget.oracle_steps, progress_bar=False, callback=_TqdmCallback(budget.oracle_steps, progress))
        model.save(folder / "oracle.zip")
        value = Evaluator(racing_env, (P_STRAIGHT, 1 - P_STRAIGHT), budget.eval_per_context, b.gamma)(model.policy)
        (folder / "value.json").write_text(json.dumps({"value": value}))

    def load(folder: Path):
        policy = PPO.load(folder / "oracle.zip", device="cpu").policy
        return policy, json.loads((folder / "value.json").read_text())["value"]

    return artifacts.cached("oracle", params, build, load)


def _TqdmCallback(total: int, progress: bool):
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm.auto import tqdm

    class Bar(BaseCallback):
        def _on_training_start(self):
            self.bar = tqdm(total=total, desc="oracle PPO steps", disable=not progress)

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self):
            self.bar.close()

    return Bar()
