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
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from . import artifacts
from .finetune import Evaluator, Finetune, OnlineLearner, make_model
from .profiles import current, select
from .profiles import jobs as profiles_jobs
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
    """PPO steps of each of the oracle's two candidates (from scratch, from the best mu_k)"""
    sensitivity_trials: int
    """trials per cell of the (tie rule x exploration scale) study with frozen arms"""
    pool_per_context: int
    """recorded episodes per frozen arm and context that the study resamples"""


BUDGETS = {
    "ci": TransferBudget(trials=4, episodes=60, eval_every=20, eval_per_context=10,
                         oracle_steps=100_000, sensitivity_trials=40, pool_per_context=40),
    "full": TransferBudget(trials=10, episodes=300, eval_every=25, eval_per_context=25,
                           oracle_steps=1_000_000, sensitivity_trials=200, pool_per_context=200),
}

SCHEMES = {
    "sb3-defaults": Finetune(lr=3e-4, update_every=1, replay=1, epochs=10, minibatch=64, target_kl=None),
    "tiny-lr": Finetune(lr=1e-5, update_every=1, replay=1, epochs=10, minibatch=64, target_kl=None),
    "replay-small-step": Finetune(lr=1e-4, update_every=4, replay=16, epochs=4, minibatch=256, critic_warmup=8),
    "ppo-replay": Finetune(lr=1e-3, update_every=8, replay=32, epochs=5, minibatch=256),
    "ppo-replay+anchor": Finetune(lr=1e-3, update_every=8, replay=32, epochs=5, minibatch=256, anchor=0.1),
    "sb3-rollouts": Finetune(lr=3e-4, update_every=32, replay=32, epochs=10, minibatch=256, target_kl=None),
}
"""The fine-tuning schemes of the search (:func:`finetune_search`): SB3's PPO defaults on
one episode at a time (the probe's failure) and the same with a tiny step; small steps
on a short replay with a warmed critic; larger steps on a replay of the last 32 episodes
of the arm every 8 of its episodes, without and with a pull toward pi_BC; and SB3's own
PPO settings on SB3-sized batches: one on-policy update on the arm's last 32 episodes
(about 2,000 steps, SB3's n_steps) every 32 of them, 10 epochs at lr 3e-4."""
SCHEME = SCHEMES["sb3-rollouts"]
"""The online-improvement scheme of line 6 in the headline runs: the one with the highest
mean final value in :func:`finetune_search` at the full profile (seeds 100-102, which no
headline trial uses); chapter 07 asserts that the search still ranks it first."""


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
    env_key: dict = field(default_factory=dict)
    """what identifies the environment's code (``experts.env_fingerprint``), if known"""

    def params(self) -> dict:
        """What determines a trial's result (the cache key): weights and code by digest."""
        from . import finetune, ucb
        from .experts import code_hash

        h = hashlib.sha256()
        for sd in (*self.policies, self.direct_imitation):
            for name in sorted(sd):
                h.update(name.encode() + sd[name].detach().cpu().numpy().tobytes())
        d = {k: v for k, v in asdict(self).items() if k not in ("policies", "direct_imitation")}
        d["make_env"] = getattr(self.make_env, "__qualname__", repr(self.make_env))
        code = code_hash(finetune, ucb, schedule, output_arm, algorithm1, method_arms, run_trial, PoolArm)
        return {**d, "weights": h.hexdigest(), "code": code, "seed": SEED}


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
    evaluator = Evaluator(setup.make_env, setup.p_context, setup.eval_per_context, setup.gamma)
    episodes = schedule(trial, setup.episodes, setup.p_context)
    out = {}
    for m, method in enumerate(setup.methods):
        by_context = []

        def evaluate(policy) -> float:  # mixed value; the value in each context is kept too
            by_context.append(evaluator.returns(policy).mean(axis=1))
            return float(evaluator.p @ by_context[-1])

        start = time.perf_counter()
        arms, bandit = method_arms(setup, method, env, seed=1000 * trial + m)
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


def run_trials(setup: Setup, trials: int | Sequence[int], jobs: int | None = None, scheduler: str | None = None,
               progress: bool = True) -> list[dict]:
    """Trials ``0..trials-1`` (or the listed ones) of ``setup``; each cached on arrival.
    ``jobs`` processes (default :func:`companion.profiles.jobs`), or a dask ``scheduler``."""
    jobs = profiles_jobs(jobs)
    from tqdm.auto import tqdm

    trials = list(range(trials)) if isinstance(trials, int) else [int(t) for t in trials]
    params = {t: {**setup.params(), "trial": t} for t in trials}
    todo = [t for t in trials if not artifacts.is_valid(artifacts.artifact_path(STAGE, params[t]), params[t])]
    with tqdm(total=len(trials), initial=len(trials) - len(todo), desc="transfer trials",
              disable=not progress) as bar:
        for t, result in _execute(setup, todo, jobs, scheduler):
            seconds = sum(float(r["seconds"]) for r in result.values())   # compute time in the worker
            artifacts.cached(STAGE, params[t], lambda f, r=result: _save(r, f), _load, verbose=False,
                             build_seconds=seconds)
            bar.update()
    return [artifacts.cached(STAGE, params[t], lambda f, t=t: _save(run_trial(setup, t), f),
                             _load, verbose=False) for t in trials]


# ---------------------------------------------------------------------------------------
# The real pieces: basis policies, bounds, oracle


def racing_setup(profile: str | None = None, **overrides) -> Setup:
    """The :class:`Setup` of the racing experiment from the basis policies and Table 2."""
    from .basis import load_basis, table2
    from .experts import env_fingerprint

    budget, b, t2 = select(BUDGETS, profile), load_basis(profile), table2(profile)
    return Setup(policies=tuple(p.state_dict() for p in b.policies),
                 direct_imitation=b.direct_imitation.state_dict(), policy_kwargs=dict(b.policy_kwargs),
                 lower=tuple(map(float, t2.lower)), upper=tuple(map(float, t2.upper)),
                 gamma=float(b.gamma), episodes=budget.episodes, eval_every=budget.eval_every,
                 eval_per_context=budget.eval_per_context, env_key=env_fingerprint(ENV_ID), **overrides)


def oracle_params(profile: str | None = None) -> dict:
    """What determines the oracle (its cache key): the environment, the budget, the code
    and the weights of the basis policy the warm candidate starts from."""
    from . import finetune
    from .experts import code_hash, env_fingerprint

    budget, setup = select(BUDGETS, profile), racing_setup(profile)
    return {"env": env_fingerprint(ENV_ID), "p_straight": P_STRAIGHT, "steps": budget.oracle_steps,
            "seed": SEED, "policy_kwargs": setup.policy_kwargs, "gamma": setup.gamma, "n_envs": 8, "n_steps": 256,
            "eval_per_context": budget.eval_per_context, "weights": setup.params()["weights"],
            "code": code_hash(finetune.Evaluator, load_oracle, _train_oracle_candidate)}


def finetune_search(profile: str | None = None, seeds: int = 3, jobs: int | None = None,
                    schemes: dict[str, Finetune] | None = None, progress: bool = True):
    """Each scheme fine-tunes the best basis policy alone (one arm, no bandit).

    Trials ``100..100+seeds-1``: not the headline trials' seeds. :returns: a DataFrame
    per scheme (start value, final value and its CI, gap to the oracle closed) and the
    evaluation curves, ``{name: (trials, checkpoints)}``.
    """
    import pandas as pd

    profile = current(profile)
    base = racing_setup(profile)
    ref = reference(base, select(BUDGETS, profile).pool_per_context)
    _, oracle_value = load_oracle(profile, progress)
    best = int(np.argmax(ref["basis_values"]))
    start = float(ref["basis_values"][best])
    rows, curves = [], {}
    for name, scheme in (schemes or SCHEMES).items():
        setup = replace(base, scheme=scheme, methods=("direct_imitation",),
                        direct_imitation=base.policies[best])
        runs = run_trials(setup, range(100, 100 + seeds), jobs=jobs, progress=progress)
        curves[name] = np.stack([r["direct_imitation"]["evals"] for r in runs])
        m, lo, hi = mean_ci(curves[name][:, -1])
        rows.append({"scheme": name, "start": start, "final": m, "lo": lo, "hi": hi,
                     "gap closed": (m - start) / (oracle_value - start),
                     "seconds per run": float(np.mean([r["direct_imitation"]["seconds"] for r in runs]))})
    return pd.DataFrame(rows).set_index("scheme"), curves


ORACLE_CANDIDATES = ("from scratch", "from the best basis policy")
ORACLE_CHECKPOINTS = 10
"""evaluations of each oracle candidate during its training (its learning curve)"""


def _train_oracle_candidate(setup: Setup, init: dict | None, steps: int, progress: bool, folder: str,
                            name: str, eval_per_context: int) -> dict:
    """One oracle candidate: SB3's PPO defaults on 8 mixed-context environments x 256
    steps, from random weights (``init`` None) or from a basis policy's state dict."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    torch.set_num_threads(1)
    start = time.perf_counter()
    venv = make_vec_env(setup.make_env, n_envs=8, seed=SEED)
    model = PPO("MlpPolicy", venv, policy_kwargs=dict(setup.policy_kwargs), n_steps=256, batch_size=256,
                gamma=setup.gamma, seed=SEED, device="cpu", verbose=0)
    if init is not None:
        model.policy.load_state_dict(init)
    evaluate = Evaluator(setup.make_env, setup.p_context, eval_per_context, setup.gamma)
    curve, chunk = [(0, float(evaluate(model.policy)))], max(steps // ORACLE_CHECKPOINTS, 1)
    callback = _TqdmCallback(steps, progress, f"oracle PPO steps, {name}")
    while model.num_timesteps < steps:  # learn in chunks, evaluating after each one
        model.learn(min(chunk, steps - model.num_timesteps), progress_bar=False, callback=callback,
                    reset_num_timesteps=False)
        curve.append((int(model.num_timesteps), float(evaluate(model.policy))))
    callback.bar.close()
    model.save(Path(folder) / f"oracle-{'warm' if init is not None else 'scratch'}.zip")
    return {"candidate": name, "value": curve[-1][1], "seconds": time.perf_counter() - start,
            "curve": curve}


def load_oracle(profile: str | None = None, progress: bool = True, jobs: int | None = None):
    """The context-unaware oracle pi* (cached) and its mixed value on the evaluation seeds.

    pi* is the best context-unaware policy, so any such policy's value is a lower bound on
    V(pi*). We train two PPO candidates with ``oracle_steps`` each (SB3's defaults, 8
    environments x 256 steps per rollout, the basis policies' architecture), one from
    random weights and one from the basis policy with the higher value at the start, and
    keep the better on the fixed evaluation seeds. (From scratch, PPO can settle on a
    straight-track driver that crashes in the curves, worse than the best basis policy.)
    With two or more ``jobs`` the two train in parallel processes. :returns: ``(policy, value)``.
    """
    from joblib import Parallel, delayed
    from stable_baselines3 import PPO

    profile = current(profile)
    budget, setup = select(BUDGETS, profile), racing_setup(profile)
    params = oracle_params(profile)

    def build(folder: Path) -> None:
        best = int(np.argmax(reference(setup, budget.pool_per_context)["basis_values"]))
        inits = (None, setup.policies[best])
        args = [(setup, init, budget.oracle_steps, progress, str(folder), name, budget.eval_per_context)
                for init, name in zip(inits, ORACLE_CANDIDATES)]
        if profiles_jobs(jobs) > 1:
            reports = Parallel(n_jobs=2)(delayed(_train_oracle_candidate)(*a) for a in args)
        else:
            reports = [_train_oracle_candidate(*a) for a in args]
        chosen = int(np.argmax([r["value"] for r in reports]))
        (folder / "value.json").write_text(json.dumps({"value": reports[chosen]["value"], "chosen": chosen,
                                                       "start_arm": best, "candidates": reports}))

    def load(folder: Path):
        info = json.loads((folder / "value.json").read_text())
        name = ("oracle-scratch.zip", "oracle-warm.zip")[info["chosen"]]
        return PPO.load(folder / name, device="cpu").policy, info["value"]

    return artifacts.cached("oracle", params, build, load, verbose=False)


def oracle_candidates(profile: str | None = None):
    """The oracle's candidates, their values and training seconds (a DataFrame)."""
    import pandas as pd

    load_oracle(profile)
    folder = artifacts.artifact_path("oracle", oracle_params(profile))
    info = json.loads((folder / "value.json").read_text())
    frame = pd.DataFrame(info["candidates"]).set_index("candidate")
    frame["chosen"] = [i == info["chosen"] for i in range(len(frame))]
    return frame


def plot_oracle(candidates, online_steps: float | None = None, basis_values=None):
    """Value of each oracle candidate against its PPO steps; ``online_steps`` marks the
    environment steps that one method spends in the whole transfer experiment."""
    import matplotlib.pyplot as plt

    from .plotting import use_style

    use_style()
    fig, ax = plt.subplots(figsize=(6.4, 3.4))
    for name, row in candidates.iterrows():
        steps, value = np.array(row["curve"]).T
        ax.plot(steps, value, "o-", ms=3, label=f"PPO {name}" + (" (chosen)" if row["chosen"] else ""))
    if basis_values is not None:
        _basis_lines(ax, basis_values)
    if online_steps is not None:
        ax.axvline(online_steps, color="tab:red", ls="--", lw=1, label="steps of one transfer trial")
    ax.set_xlabel("PPO steps (8 environments x 256 steps per update)")
    ax.set_ylabel("mixed value")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _TqdmCallback(total: int, progress: bool, desc: str = "oracle PPO steps"):
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm.auto import tqdm

    class Bar(BaseCallback):
        def _on_training_start(self):
            if not hasattr(self, "bar"):  # one bar across chunked learn() calls
                self.bar = tqdm(total=total, desc=desc, disable=not progress)

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            return True

    return Bar()


# ---------------------------------------------------------------------------------------
# Frozen arms: the sensitivity of the bandit part to the tie rule and the exploration scale

TIES = ("mean", "random", "index")
"""tie rules of CausalUCB: higher V_hat_k, uniformly at random, lowest index"""
SCALES = (0.1, 0.3, 1.0, 3.0)
"""c in f(i) = c log i"""


@dataclass
class _Pull:
    value: float
    context: int


@dataclass
class PoolArm:
    """A frozen arm: each pull replays a recorded return of this arm in the episode's context.

    The record is picked by the episode seed, so two methods that pull the same arm in
    the same episode see the same return (common random numbers).
    """

    pool: np.ndarray  # (n_contexts, n) recorded returns
    arm: int
    policy: None = None

    def run_episode(self, env, seed: int, context: int) -> _Pull:
        n = self.pool.shape[1]
        return _Pull(float(self.pool[context, (seed + 7919 * self.arm) % n]), int(context))

    def observe(self, trajectory) -> None:
        """Frozen: nothing is learned."""


def reference(setup: Setup, pool_per_context: int) -> dict[str, np.ndarray]:
    """Start values of the basis policies and pi_DI on the evaluation seeds, and return pools.

    ``basis_values[k]``: mixed value of mu_k before any online episode (the same
    :class:`Evaluator` as the checkpoints); ``by_context``: the value of each mu_k, then
    of pi_DI, in each context; ``pools[k]``: ``pool_per_context`` returns of
    the frozen mu_k in each context on other seeds, for :func:`sensitivity`.
    """
    params = {**setup.params(), "pool_per_context": pool_per_context}

    def build(folder: Path) -> None:
        torch.set_num_threads(1)
        env = setup.make_env()
        policies = [make_model(env, setup.policy_kwargs, sd, 1e-4, 0).policy
                    for sd in (*setup.policies, setup.direct_imitation)]
        ev = Evaluator(setup.make_env, setup.p_context, setup.eval_per_context, setup.gamma)
        pool = Evaluator(setup.make_env, setup.p_context, pool_per_context, setup.gamma, seed=20_000)
        by_context = np.array([ev.returns(p).mean(axis=1) for p in policies])
        values = by_context @ ev.p
        np.savez(folder / "reference.npz", basis_values=values[:-1], di_value=values[-1],
                 by_context=by_context, pools=np.stack([pool.returns(p) for p in policies[:-1]]))

    def load(folder: Path) -> dict:
        with np.load(folder / "reference.npz") as z:
            return {k: z[k] for k in z.files}

    return artifacts.cached("transfer-reference", params, build, load, verbose=False)


def sensitivity(setup: Setup, pools: np.ndarray, trials: int, best_arm: int,
                ties: Sequence[str] = TIES, scales: Sequence[float] = SCALES):
    """Share of episodes on a worse arm, Algorithm 1 vs plain UCB, per (tie rule, c).

    Frozen arms (no PPO): returns are resampled from ``pools``, so the study isolates
    the bandit. Same schedules as the trials; f(i) = c log i for both methods.
    :returns: a DataFrame with columns tie, scale, method, share, lo, hi.
    """
    import pandas as pd

    rows = []
    for tie in ties:
        for c in scales:
            for method, bounds in (("causal_ucb", (setup.lower, setup.upper)), ("ucb", (None, None))):
                shares = []
                for t in range(trials):
                    arms = [PoolArm(pools[k], k) for k in range(len(pools))]
                    bandit = CausalUCB(len(arms), *bounds, seed=t, scale=c, tie=tie)
                    out = algorithm1(arms, bandit, None, schedule(t, setup.episodes, setup.p_context))
                    shares.append(np.mean(out["arms"] != best_arm))
                m, lo, hi = mean_ci(shares)  # a share lies in [0, 1]: so does its interval
                rows.append({"tie": tie, "scale": c, "method": method, "share": m,
                             "lo": max(lo, 0.0), "hi": min(hi, 1.0)})
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------------------
# Results: the table, the claims, the figures


def mean_ci(x, level: float = 0.95) -> tuple[float, float, float]:
    """Mean and its Student-t ``level`` confidence interval over independent trials."""
    from scipy.stats import t as student

    x = np.asarray(x, dtype=float)
    m = float(x.mean())
    if len(x) < 2:
        return m, m, m
    half = float(student.ppf(0.5 + level / 2, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x)))
    return m, m - half, m + half


def smooth(returns: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average of each row (the first points average what exists so far)."""
    c = np.cumsum(np.asarray(returns, dtype=float), axis=-1)
    c[..., window:] = c[..., window:] - c[..., :-window]
    return c / np.minimum(np.arange(1, returns.shape[-1] + 1), window)


def reach(curve: np.ndarray, at: np.ndarray, level: float) -> float:
    """First checkpoint episode at which ``curve`` reaches ``level``; E + M if it never does."""
    hit = np.flatnonzero(curve >= level)
    return float(at[hit[0]]) if len(hit) else float(at[-1] + (at[1] - at[0] if len(at) > 1 else at[0]))


def settle(curve: np.ndarray, at: np.ndarray, tol: float = 0.05) -> float:
    """First checkpoint episode after which ``curve`` stays within ``tol`` of its final value."""
    far = np.flatnonzero(np.abs(curve - curve[-1]) > tol)
    return float(at[far[-1] + 1]) if len(far) else float(at[0])


FOUND_TOL = 0.05
"""an output policy within this of the best basis policy's start value has "found" it"""


@dataclass
class TransferResult:
    """All trials of the three methods, the oracle and the start values (Fig. 2b's data)."""

    profile: str
    runs: dict[str, dict[str, np.ndarray]]
    """method -> returns, arms, contexts of shape (trials, E); evals of shape (trials, checkpoints)"""
    eval_at: np.ndarray
    """episode count at each checkpoint"""
    oracle_value: float
    basis_values: np.ndarray
    """mixed value of each basis policy before any online episode"""
    di_value: float
    """mixed value of pi_DI before any online episode"""
    start_by_context: np.ndarray | None = None
    """value in each context at the start: one row per basis policy, then pi_DI"""
    window: int = 20
    """moving-average window of the per-episode return curves"""
    sens: object = field(default=None, repr=False)
    """the sensitivity DataFrame, if computed"""

    @property
    def best_arm(self) -> int:
        return int(np.argmax(self.basis_values))

    @property
    def episodes(self) -> int:
        return self.runs[METHODS[0]]["returns"].shape[1]

    @property
    def trials(self) -> int:
        return self.runs[METHODS[0]]["returns"].shape[0]

    @property
    def halfway(self) -> float:
        """The level halfway from the best basis policy's start value to the oracle's value."""
        best = self.basis_values.max()
        return float(best + 0.5 * (self.oracle_value - best))

    @property
    def gap(self) -> float:
        """The oracle's value less the best basis policy's start value: the room that
        online improvement has (not positive when the oracle is under-trained, as in ci)."""
        return float(self.oracle_value - self.basis_values.max())

    @property
    def found_level(self) -> float:
        """The level that counts as having found a good policy: the best basis policy's
        start value less ``FOUND_TOL`` (the speed in the paper's "fewer episodes")."""
        return float(self.basis_values.max() - FOUND_TOL)

    def per_trial(self, method: str) -> dict[str, np.ndarray]:
        """One number per trial for each statistic of the table."""
        r = self.runs[method]
        return {"final": r["evals"][:, -1],
                "found": np.array([reach(c, self.eval_at, self.found_level) for c in r["evals"]]),
                "reach": np.array([reach(c, self.eval_at, self.halfway) for c in r["evals"]]),
                "regret": (self.oracle_value - r["returns"]).sum(axis=1),
                "worse": (r["arms"] != self.best_arm).mean(axis=1) if method != "direct_imitation"
                else np.full(self.trials, np.nan),
                "settle": np.array([settle(c, self.eval_at) for c in r["evals"]]),
                "closure": (r["evals"][:, -1] - self.basis_values.max()) / self.gap
                if self.gap > 0 else np.full(self.trials, np.nan)}

    def spread(self, method: str, trials: np.ndarray | None = None) -> float:
        """Mean over episodes of the across-trial SD of the smoothed return curve."""
        r = self.runs[method]["returns"]
        r = r if trials is None else r[trials]
        return float(smooth(r, self.window).std(axis=0, ddof=1).mean())

    def spread_difference(self, a: str, b: str, n_boot: int = 2000, seed: int = 0):
        """spread(a) - spread(b), with a paired bootstrap (trials resampled) 95% interval."""
        rng = np.random.default_rng(seed)
        boots = [self.spread(a, idx) - self.spread(b, idx)
                 for idx in rng.integers(0, self.trials, size=(n_boot, self.trials))]
        return self.spread(a) - self.spread(b), *np.quantile(boots, [0.025, 0.975])

    def table(self):
        """Per method: final return, regret vs the oracle, worse-arm share, settling, spread."""
        import pandas as pd

        rows = []
        for m in METHODS:
            s = self.per_trial(m)
            row = {"method": m}
            for key, name in (("final", "final return"), ("regret", "cumulative regret"),
                              ("worse", "share on worse arm"), ("found", "episodes to best-basis level"),
                              ("reach", "episodes to halfway"),
                              ("settle", "episodes to settle")):
                mean, lo, hi = mean_ci(s[key]) if not np.isnan(s[key]).all() else (np.nan,) * 3
                row.update({name: mean, f"{name} lo": lo, f"{name} hi": hi})
            row["spread"] = self.spread(m)
            rows.append(row)
        return pd.DataFrame(rows).set_index("method")

    def claims(self):
        """The paper's claims (and ours) tested with paired 95% intervals over trials."""
        import pandas as pd

        s = {m: self.per_trial(m) for m in METHODS}
        rows = []

        def paired(claim, stat, diff, want):
            m, lo, hi = mean_ci(diff)
            rows.append({"claim": claim, "statistic": stat, "estimate": m, "lo": lo, "hi": hi,
                         "holds": bool(hi < 0 if want == "<0" else lo > 0)})

        for other in ("ucb", "direct_imitation"):
            paired(f"fewer episodes than {other}", "found(Alg. 1) - found(other)",
                   s["causal_ucb"]["found"] - s[other]["found"], "<0")
            paired(f"less regret than {other}", "regret(Alg. 1) - regret(other)",
                   s["causal_ucb"]["regret"] - s[other]["regret"], "<0")
            est, lo, hi = self.spread_difference("causal_ucb", other)
            rows.append({"claim": f"less variance than {other}", "statistic": "spread(Alg. 1) - spread(other)",
                         "estimate": est, "lo": lo, "hi": hi, "holds": bool(hi < 0)})
        paired("beats direct imitation", "final(Alg. 1) - final(DI)",
               s["causal_ucb"]["final"] - s["direct_imitation"]["final"], ">0")
        paired("fewer episodes on the worse arm than ucb", "share(Alg. 1) - share(UCB)",
               s["causal_ucb"]["worse"] - s["ucb"]["worse"], "<0")
        paired("improves on the best basis policy", "final(Alg. 1) - max_k start(mu_k)",
               s["causal_ucb"]["final"] - self.basis_values.max(), ">0")
        m, lo, hi = mean_ci(s["causal_ucb"]["closure"])
        rows.append({"claim": "closes half the gap to the oracle", "statistic": "closure fraction",
                     "estimate": m, "lo": lo, "hi": hi, "holds": bool(lo >= 0.5)})  # False if NaN
        return pd.DataFrame(rows).set_index("claim")

    def by_context(self):
        """Value in each context: the start policies, and each method's output at the end."""
        import pandas as pd

        names = [f"mu_{k} at start" for k in range(len(self.basis_values))] + ["pi_DI at start"]
        rows = dict(zip(names, self.start_by_context)) if self.start_by_context is not None else {}
        for m in METHODS:
            rows[f"{m} at end"] = self.runs[m]["evals_by_context"][:, -1].mean(axis=0)
        return pd.DataFrame(rows, index=[f"U={u}" for u in range(len(next(iter(rows.values()))))]).T

    def to_json(self) -> dict:
        """The --json document (see the issue): returns and arms per trial, per method."""
        methods = {m: {k: self.runs[m][k].tolist() for k in ("returns", "arms", "evals")} for m in METHODS}
        return {"profile": self.profile, "episodes": self.episodes, "trials": self.trials,
                "best_arm": self.best_arm, "oracle_value": self.oracle_value,
                "basis_values": self.basis_values.tolist(), "direct_imitation_value": self.di_value,
                "eval_at": self.eval_at.tolist(), "methods": methods}


def compact(table, digits: int = 3):
    """``result.table()`` with each statistic as one "mean [lo, hi]" column (for reading)."""
    import pandas as pd

    out = {}
    for col in table.columns:
        if col.endswith((" lo", " hi")):
            continue
        if f"{col} lo" in table.columns:
            out[col] = [f"{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]" if np.isfinite(m) else ""
                        for m, lo, hi in zip(table[col], table[f"{col} lo"], table[f"{col} hi"])]
        else:
            out[col] = [f"{v:.{digits}f}" for v in table[col]]
    return pd.DataFrame(out, index=table.index)


def claims_summary(claims) -> str:
    """The claims table of :meth:`TransferResult.claims` as Markdown sentences."""
    lines = []
    for claim, r in claims.iterrows():
        verdict = "**holds**" if r["holds"] else "**does not hold**"
        lines.append(f"- *{claim}*: {verdict} (`{r['statistic']}` = {r['estimate']:.3g}, "
                     f"95% interval [{r['lo']:.3g}, {r['hi']:.3g}]).")
    return "\n".join(lines)


def collect(profile: str, trials: list[dict], eval_every: int, ref: dict, oracle_value: float) -> TransferResult:
    """Stack the per-trial results of :func:`run_trials` into a :class:`TransferResult`."""
    runs = {m: {k: np.stack([t[m][k] for t in trials]) for k in trials[0][m]} for m in METHODS}
    n_eval = runs[METHODS[0]]["evals"].shape[1]
    return TransferResult(profile, runs, eval_every * np.arange(1, n_eval + 1), float(oracle_value),
                          np.asarray(ref["basis_values"], float), float(ref["di_value"]),
                          ref.get("by_context"))


def run_experiment(profile: str | None = None, jobs: int | None = None, scheduler: str | None = None,
                   progress: bool = True, sensitivity_study: bool = True) -> TransferResult:
    """The whole racing experiment at the profile's budgets (everything cached)."""
    profile = current(profile)
    budget = select(BUDGETS, profile)
    setup = racing_setup(profile)
    _, oracle_value = load_oracle(profile, progress)
    ref = reference(setup, budget.pool_per_context)
    result = collect(profile, run_trials(setup, budget.trials, jobs, scheduler, progress),
                     setup.eval_every, ref, oracle_value)
    if sensitivity_study:
        result.sens = sensitivity(setup, ref["pools"], budget.sensitivity_trials, result.best_arm)
    return result


LABELS = {"causal_ucb": "Algorithm 1 (causal bounds)", "ucb": "UCB without bounds",
          "direct_imitation": "direct imitation"}


def _basis_lines(ax, basis_values) -> None:
    """Each basis policy's start value as a dotted line, labelled at the right edge."""
    basis_values = np.asarray(basis_values, dtype=float)
    for v in basis_values:
        ax.axhline(v, color="0.45", ls=":", lw=1)
    lo, hi = ax.get_ylim()
    gap, last = 0.06 * (hi - lo), -np.inf
    for k in np.argsort(basis_values):  # labels pushed apart so that none overlap
        y = max(basis_values[k], last + gap)
        ax.annotate(f"$\\mu_{k}$ at start", (1.0, y), xycoords=("axes fraction", "data"),
                    fontsize=8, color="0.35", ha="right", va="bottom")
        last = y


def _reference_lines(ax, result: TransferResult) -> None:
    """The oracle's value and each basis policy's start value, labelled at the right edge."""
    from .plotting import COLORS

    ax.axhline(result.oracle_value, color=COLORS["oracle"], ls="--", lw=1, label="oracle $\\pi^*$")
    _basis_lines(ax, result.basis_values)


def plot_transfer(result: TransferResult):
    """Fig. 2b's analogue: per-episode return (smoothed) and evaluated output policy."""
    import matplotlib.pyplot as plt

    from .plotting import COLORS, mean_band, use_style

    use_style()
    fig, (left, right) = plt.subplots(1, 2, figsize=(10.5, 3.8))
    x = np.arange(1, result.episodes + 1)
    for m in METHODS:
        r = result.runs[m]
        mean_band(left, x, smooth(r["returns"], result.window), label=LABELS[m], color=COLORS[m])
        mean_band(right, result.eval_at, r["evals"], label=LABELS[m], color=COLORS[m])
    for ax in (left, right):
        ax.axhline(result.oracle_value, alpha=0)  # both panels' ranges include every line
        for v in result.basis_values:
            ax.axhline(v, alpha=0)
        _reference_lines(ax, result)
        ax.set_xlabel("episode")
    left.set_ylabel("return $V$")
    right.set_ylabel("mixed value")
    left.set_title(f"return of each episode ({result.window}-episode average)", fontsize=10)
    right.set_title("output policy on the fixed evaluation seeds", fontsize=10)
    right.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig


def plot_search(search, curves: dict[str, np.ndarray], eval_every: int, oracle_value: float):
    """Mean evaluation curve of each fine-tuning scheme of :func:`finetune_search`."""
    import matplotlib.pyplot as plt

    from .plotting import use_style

    use_style()
    fig, ax = plt.subplots()
    for name, c in curves.items():
        ax.plot(eval_every * np.arange(1, c.shape[1] + 1), c.mean(axis=0), marker="o", ms=3, label=name)
    ax.axhline(search["start"].iloc[0], color="0.45", ls=":", label="best basis policy at start")
    ax.axhline(oracle_value, color="black", ls="--", lw=1, label="oracle $\\pi^*$")
    ax.set_xlabel("episodes of fine-tuning (one arm, no bandit)")
    ax.set_ylabel("mixed value")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_arm_choice(result: TransferResult):
    """Share of trials whose episode-i arm is the best basis policy (smoothed)."""
    import matplotlib.pyplot as plt

    from .plotting import COLORS, mean_band, use_style

    use_style()
    fig, ax = plt.subplots(figsize=(6.4, 3.2))
    x = np.arange(1, result.episodes + 1)
    for m in ("causal_ucb", "ucb"):
        on_best = (result.runs[m]["arms"] == result.best_arm).astype(float)
        mean_band(ax, x, smooth(on_best, result.window), label=LABELS[m], color=COLORS[m])
    ax.set_ylim(0, 1.05)
    ax.set_xlabel("episode")
    ax.set_ylabel(f"share on $\\mu_{result.best_arm}$ (best)")
    ax.legend(loc="lower right")
    fig.tight_layout()
    return fig


def plot_sensitivity(sens):
    """Worse-arm share against the exploration scale c, one panel per tie rule."""
    import matplotlib.pyplot as plt

    from .plotting import COLORS, use_style

    use_style()
    ties = list(dict.fromkeys(sens["tie"]))
    fig, axes = plt.subplots(1, len(ties), figsize=(3.4 * len(ties), 3.2), sharey=True)
    for ax, tie in zip(np.atleast_1d(axes), ties):
        for m in ("causal_ucb", "ucb"):
            d = sens[(sens["tie"] == tie) & (sens["method"] == m)]
            ax.errorbar(d["scale"], d["share"], yerr=[d["share"] - d["lo"], d["hi"] - d["share"]],
                        marker="o", capsize=3, color=COLORS[m], label=LABELS[m])
        ax.set_xscale("log")
        ax.set_xlabel("$c$ in $f(i) = c \\log i$")
        ax.set_title(f"ties: {tie}", fontsize=10)
    np.atleast_1d(axes)[0].set_ylabel("share of episodes on the worse arm")
    np.atleast_1d(axes)[0].legend(fontsize=8)
    fig.tight_layout()
    return fig


def _figure_paths(args) -> dict[str, Path]:
    if args.json:
        base = Path(args.json)
        return {n: base.with_name(f"{base.stem}-{n}.png") for n in ("fig2b", "arms", "sensitivity")}
    folder = artifacts.cache_root() / f"transfer-figures-{current(args.profile)}"
    folder.mkdir(exist_ok=True)
    return {n: folder / f"{n}.png" for n in ("fig2b", "arms", "sensitivity")}


def run_oracle(args) -> int:
    """``python -m companion oracle``: train (or load) the oracle and print its value."""
    _, value = load_oracle(args.profile)
    budget = select(BUDGETS, args.profile)
    print(oracle_candidates(args.profile).drop(columns="curve").round(3))
    print(f"oracle: the better context-unaware PPO candidate, {budget.oracle_steps} steps each, "
          f"mixed value {value:.3f}")
    if args.json:
        Path(args.json).write_text(json.dumps({"profile": current(args.profile), "steps": budget.oracle_steps,
                                               "oracle_value": value}, indent=1))
    return 0


def run_transfer(args) -> int:
    """``python -m companion transfer``: the whole experiment, its table, claims and figures."""
    import pandas as pd

    result = run_experiment(args.profile, jobs=args.jobs, scheduler=args.scheduler)
    with pd.option_context("display.width", 200, "display.max_columns", 30, "display.precision", 3):
        print(result.table())
        print(result.claims())
    for name, path in _figure_paths(args).items():
        fig = {"fig2b": plot_transfer, "arms": plot_arm_choice}.get(name, lambda r: plot_sensitivity(r.sens))(result)
        fig.savefig(path, dpi=120)
        print(f"figure: {path}")
    if args.json:
        Path(args.json).write_text(json.dumps(result.to_json()))
        print(f"json: {args.json}")
    return 0
