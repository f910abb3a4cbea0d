"""The transfer experiment (Sec. 4, Fig. 2b): Algorithm 1 with PPO against its baselines.

:func:`algorithm1` is the paper's Algorithm 1, line by line, for any arms that can run an
episode and learn from it: the PPO-improved basis policies of :mod:`companion.racing.finetune`,
or frozen arms that replay recorded returns (:mod:`companion.racing.replay`). The same loop
gives both baselines: plain UCB is ``CausalUCB`` without bounds over the same basis
policies, and direct imitation is a one-arm "bandit" over the policy cloned on all the
data. A trial runs the three methods on the same sequence of contexts and episode seeds;
trials are independent, cached one artifact each, and run serially, in joblib processes
or on a dask.distributed cluster. The statistics of the trials are :mod:`companion.racing.results`.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from joblib import Parallel, delayed
from tqdm.auto import tqdm

from companion.pipeline import artifacts
from companion.racing import env as racing
from companion.racing.basis import load_basis
from companion.racing.finetune import Finetune, OnlineLearner, make_model
from companion.pipeline import profiles
from companion.racing.env import P_STRAIGHT
from companion.racing.rollout import Evaluator
from companion.racing.table2 import table2
from companion.ucb import CausalUCB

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
    sensitivity_trials: int
    """trials per cell of the (tie rule x exploration scale) study with frozen arms"""
    pool_per_context: int
    """recorded episodes per frozen arm and context that the study resamples"""


BUDGETS = {
    "ci": TransferBudget(trials=6, episodes=60, eval_every=20, eval_per_context=10,
                         sensitivity_trials=40, pool_per_context=40),
    "full": TransferBudget(trials=30, episodes=300, eval_every=25, eval_per_context=25,
                           sensitivity_trials=200, pool_per_context=200),
}

SCHEME = Finetune(lr=3e-4, update_every=32, replay=32, epochs=10, minibatch=256, target_kl=None)
"""The online-improvement scheme of line 6 in the headline runs (``sb3-rollouts`` in
:data:`companion.studies.search.SCHEMES`): SB3's own PPO settings on SB3-sized batches, one
on-policy update on the arm's last 32 episodes every 32 of them, 10 epochs at lr 3e-4.
The search (chapter 07, on trials that no headline trial uses) sets it beside the other
schemes; over three trials it cannot separate the best of them."""


def racing_env() -> gym.Env:
    """A fresh racing environment with P(U = 0) = P_STRAIGHT (importable, so workers can build it)."""
    return racing.make(P_STRAIGHT)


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
    env_key: dict = field(default_factory=dict)
    """what identifies the environment (``artifacts.env_fingerprint``), if known"""
    seed: int = SEED
    """the trials' base seed (``SEED`` moved by the pipeline seed, :func:`racing_setup`)"""

    def params(self) -> dict:
        """What determines a trial's result (the cache key): the weights by digest, the
        settings, and the code of this module and of every package module it imports."""
        h = hashlib.sha256()
        for sd in (*self.policies, self.direct_imitation):
            for name in sorted(sd):
                h.update(name.encode() + sd[name].detach().cpu().numpy().tobytes())
        d = {k: v for k, v in asdict(self).items() if k not in ("policies", "direct_imitation")}
        d["make_env"] = artifacts.callable_key(self.make_env)   # its code, not only its name
        return {**d, "weights": h.hexdigest(), "code": artifacts.code_key(__name__)}


def schedule(trial: int, episodes: int, p_context: Sequence[float], seed: int = SEED) -> list[tuple[int, int]]:
    """The (episode seed, context U ~ P(U)) of every episode of a trial, shared by all methods."""
    rng = np.random.default_rng([seed, trial])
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
        and ``policy`` (:class:`~companion.racing.finetune.OnlineLearner`, or frozen arms).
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


def trial_seeds(trial: int, n_arms: int, seed: int = SEED) -> tuple[int, list[int], int]:
    """The seeds of one trial: the bandit's (random ties), arm k's learner's, pi_DI's.

    They depend on the trial only, never on the method: common random numbers, so arm k
    learns from the same random stream under Algorithm 1 and under plain UCB, and two
    methods that pull the same arms in the same episodes get the same returns.
    """
    s = np.random.SeedSequence([seed, trial]).generate_state(n_arms + 2)
    return int(s[0]), [int(x) for x in s[1:n_arms + 1]], int(s[n_arms + 1])


def method_arms(setup: Setup, method: str, env: gym.Env, trial: int) -> tuple[list, CausalUCB]:
    """The arms and the bandit of one method in one trial, every arm a fresh PPO model from
    its BC policy, seeded by :func:`trial_seeds` (the same for every method)."""
    if method not in METHODS:
        raise ValueError(f"method={method!r} is not one of {METHODS}")
    bandit_seed, arm_seeds, di_seed = trial_seeds(trial, len(setup.policies), setup.seed)
    if method == "direct_imitation":
        states, seeds = [setup.direct_imitation], [di_seed]
    else:
        states, seeds = list(setup.policies), arm_seeds
    lr = setup.scheme.lr if setup.scheme else 1e-4
    arms = [OnlineLearner(make_model(env, setup.policy_kwargs, sd, lr, s), setup.scheme, setup.gamma, s)
            for sd, s in zip(states, seeds)]
    bounds = (setup.lower, setup.upper) if method == "causal_ucb" else (None, None)
    bandit = CausalUCB(len(arms), *bounds, seed=bandit_seed, scale=setup.scale, tie=setup.tie)
    return arms, bandit


def tie_share(run: dict[str, np.ndarray], setup: Setup, bounded: bool = True) -> np.ndarray:
    """Per trial, the share of line-5 choices that were ties of the capped index.

    Replays the recorded (arm, return) pairs through a fresh ``CausalUCB``: its state
    depends on nothing else, so this is exactly what the bandit saw in each round.
    """
    shares = []
    for arms, returns in zip(run["arms"], run["returns"]):
        bounds = (setup.lower, setup.upper) if bounded else (None, None)
        b = CausalUCB(len(setup.policies), *bounds, scale=setup.scale, tie=setup.tie)
        tied = []
        for k, v in zip(arms, returns):
            if b.counts.min() > 0:  # after line 2
                capped = b.capped_index()[list(b.active)]
                tied.append(capped.max() == capped.min())
            b.update(int(k), float(v))
        shares.append(np.mean(tied))
    return np.array(shares)


def run_trial(setup: Setup, trial: int) -> dict[str, dict[str, np.ndarray]]:
    """One trial: every method of ``setup`` on the same contexts and episode seeds."""
    torch.set_num_threads(1)
    env = setup.make_env()
    evaluator = Evaluator(setup.p_context, setup.eval_per_context, setup.gamma, make_env=setup.make_env)
    episodes = schedule(trial, setup.episodes, setup.p_context, setup.seed)
    out = {}
    for method in setup.methods:
        by_context = []

        def evaluate(policy) -> float:  # mixed value; the value in each context is kept too
            by_context.append(evaluator.returns(policy).mean(axis=1))
            return float(evaluator.p @ by_context[-1])

        start = time.perf_counter()
        arms, bandit = method_arms(setup, method, env, trial)
        out[method] = algorithm1(arms, bandit, env, episodes, evaluate, setup.eval_every)
        out[method]["seconds"] = np.array(time.perf_counter() - start)
        out[method]["evals_by_context"] = np.array(by_context)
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
        from distributed import Client, as_completed   # optional: only for a dask cluster

        with Client(scheduler) as client:
            futures = [client.submit(_tagged, setup, t, pure=False) for t in trials]
            for future in as_completed(futures):
                yield future.result()
    elif jobs > 1 and len(trials) > 1:
        yield from Parallel(n_jobs=jobs, return_as="generator_unordered")(
            delayed(_tagged)(setup, t) for t in trials)
    else:
        for t in trials:
            yield _tagged(setup, t)


def run_trials(setup: Setup, trials: int | Sequence[int], config: profiles.Config) -> list[dict]:
    """Trials ``0..trials-1`` (or the listed ones) of ``setup``; each cached on arrival, in
    ``config.jobs`` processes or on ``config.scheduler`` (dask), with ``config.progress``'s bar."""
    jobs, scheduler, progress = config.jobs, config.scheduler, config.progress
    trials = list(range(trials)) if isinstance(trials, int) else [int(t) for t in trials]
    params = {t: {**setup.params(), "trial": t} for t in trials}

    def missing() -> list[int]:
        return [t for t in trials if not artifacts.is_valid(artifacts.artifact_path(STAGE, params[t]), params[t])]

    if missing():
        artifacts.must_build(STAGE)
        # one process at a time computes this setup's trials: another waits, then loads them
        with artifacts.held(STAGE + "s", setup.params()):
            todo = missing()
            with tqdm(total=len(trials), initial=len(trials) - len(todo), desc="transfer trials",
                      disable=not progress) as bar:
                for t, result in _execute(setup, todo, jobs, scheduler):
                    seconds = sum(float(r["seconds"]) for r in result.values())   # compute time in the worker
                    artifacts.cached(STAGE, params[t], lambda f, r=result: _save(r, f), _load, verbose=False,
                                     build_seconds=seconds)
                    bar.update()
    return [artifacts.cached(STAGE, params[t], lambda f, t=t: _save(run_trial(setup, t), f),
                             _load, verbose=False) for t in trials]


def racing_setup(config: profiles.Config, **overrides) -> Setup:
    """The :class:`Setup` of the racing experiment from the basis policies and Table 2."""
    budget, b, t2 = config.budget(BUDGETS), load_basis(config), table2(config)
    return Setup(policies=tuple(p.state_dict() for p in b.policies),
                 direct_imitation=b.direct_imitation.state_dict(), policy_kwargs=dict(b.policy_kwargs),
                 lower=tuple(map(float, t2.lower)), upper=tuple(map(float, t2.upper)),
                 gamma=float(b.gamma), episodes=budget.episodes, eval_every=budget.eval_every,
                 eval_per_context=budget.eval_per_context, env_key=artifacts.env_fingerprint(racing.ENV_ID),
                 **{"seed": config.offset(SEED), **overrides})


def starts_and_pools(setup: Setup, pool_per_context: int) -> dict[str, np.ndarray]:
    """Start values of the basis policies and pi_DI on the evaluation seeds, and return pools.

    ``basis_values[k]``: mixed value of mu_k before any online episode (the same
    :class:`Evaluator` as the checkpoints); ``by_context``: the value of each mu_k, then
    of pi_DI, in each context; ``pools[k]``: ``pool_per_context`` returns of
    the frozen mu_k in each context on other seeds, for :mod:`companion.racing.replay`.
    """
    params = {**setup.params(), "pool_per_context": pool_per_context}

    def build(folder: Path) -> None:
        torch.set_num_threads(1)
        env = setup.make_env()
        policies = [make_model(env, setup.policy_kwargs, sd, 1e-4, 0).policy
                    for sd in (*setup.policies, setup.direct_imitation)]
        ev = Evaluator(setup.p_context, setup.eval_per_context, setup.gamma, make_env=setup.make_env)
        pool = Evaluator(setup.p_context, pool_per_context, setup.gamma, seed=20_000, make_env=setup.make_env)
        by_context = np.array([ev.returns(p).mean(axis=1) for p in policies])
        values = by_context @ ev.p
        np.savez(folder / "reference.npz", basis_values=values[:-1], di_value=values[-1],
                 by_context=by_context, pools=np.stack([pool.returns(p) for p in policies[:-1]]))

    def load(folder: Path) -> dict:
        with np.load(folder / "reference.npz") as z:
            return {k: z[k] for k in z.files}

    return artifacts.cached("transfer-reference", params, build, load, verbose=False)
