"""Rollouts: driving a policy through episodes and computing their returns V (Sec. 2.2).

One loop, :func:`run`, drives any number of episodes in lockstep on a set of
environments and computes every return with :func:`discounted`, the paper's
``V = sum_t gamma^t r_t``. Everything that drives the racing car goes through it:

============================  ===============================================================
:func:`simulate`              many episodes of an SB3 policy, each episode's actions sampled
                              from its own seeded generator (the expert dataset, Table 2,
                              the expert checks)
:class:`Evaluator`            the mixed value ``E_{P(U)}[V | pi]`` on fixed evaluation seeds
                              (the transfer checkpoints, the oracle, the start values)
:func:`rollout`               one episode of an ``obs -> action`` driver, with the car's path
                              (scripted drivers, figures)
``OnlineLearner.run_episode``  one episode of an arm of Algorithm 1 (:mod:`companion.racing.finetune`)
============================  ===============================================================

Policies are SB3 ``ActorCriticPolicy`` objects; :func:`action_probs` asks SB3 for
``pi(. | s)``, :func:`actor` takes a NumPy snapshot of the same network (ten times faster
per call, used where a rollout calls it at every step).
"""

from __future__ import annotations

import hashlib
import math
import operator
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from tqdm.auto import tqdm

from companion.racing import env as racing

Act = Callable[[np.ndarray, np.ndarray], Sequence[int]]
"""``act(observations (m, d), episode ids (m,)) -> one action per row``."""

# torch.distributions re-checks its arguments by default: at every SB3 forward pass, that
# the logits are finite and every action an integer in range. The checks only raise (a
# NaN would fail the sampling anyway), change no number, and took a sixth of the time of
# an SB3 PPO run on the racing task here (bitwise the same weights either way); this
# turns them off for the process that imports the package's rollouts.
torch.distributions.Distribution.set_default_validate_args(False)


def discounted(rewards: Sequence[float], gamma: float) -> float:
    """The return ``V = sum_t gamma^t r_t`` of one episode (the paper's accumulated reward)."""
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma={gamma} must be in [0, 1]")
    r = np.asarray(rewards, dtype=float)
    return float(np.sum(r * gamma ** np.arange(len(r))))


def clean_finish(steps: int, gamma: float) -> float:
    """The return of an episode that reaches the finish line at step ``steps`` without
    touching a wall: ``steps - 1`` step costs, then the finish reward."""
    if steps < 1:
        raise ValueError(f"steps={steps} must be >= 1")
    return discounted([racing.R_STEP] * (steps - 1) + [racing.R_FINISH], gamma)


def finish_steps(value: float, gamma: float, max_steps: int = racing.MAX_STEPS) -> int:
    """The finish time (steps) whose :func:`clean_finish` return is closest to ``value``."""
    return min(range(1, max_steps + 1), key=lambda steps: abs(clean_finish(steps, gamma) - value))


def action_probs(policy, obs: np.ndarray) -> np.ndarray:
    """``pi(. | s)`` of an SB3 policy (or PPO model) for a batch of observations, (n, A)."""
    policy = getattr(policy, "policy", policy)
    with torch.no_grad():
        dist = policy.get_distribution(torch.as_tensor(obs, dtype=torch.float32))
        return dist.distribution.probs.numpy()


def policy_probs(policy) -> Callable[[np.ndarray], np.ndarray]:
    """``obs (n, d) -> pi(. | s) (n, A)`` through SB3 (:func:`action_probs`)."""
    return lambda obs: action_probs(policy, obs)


_ACTIVATIONS = {torch.nn.Tanh: np.tanh, torch.nn.ReLU: lambda x: np.maximum(x, 0.0)}


def actor(policy: ActorCriticPolicy) -> Callable[[np.ndarray], np.ndarray]:
    """A NumPy snapshot of the policy's actor, ``obs (n, d) -> pi(. | s) (n, A)``.

    Falls back to SB3 (:func:`action_probs`) for anything but an MLP of Linear/Tanh/ReLU
    layers on flat observations. Take a new snapshot after the policy is updated.
    """
    layers: list = []
    fallback = lambda obs: action_probs(policy, obs).astype(float)  # noqa: E731
    if type(policy.features_extractor).__name__ != "FlattenExtractor":
        return fallback
    for module in [*policy.mlp_extractor.policy_net, policy.action_net]:
        if isinstance(module, torch.nn.Linear):
            layers.append((module.weight.detach().numpy().T.astype(float),
                           module.bias.detach().numpy().astype(float)))
        elif type(module) in _ACTIVATIONS:
            layers.append(_ACTIVATIONS[type(module)])
        else:
            return fallback

    def probs(obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=float).reshape(len(obs), -1)
        for layer in layers:
            x = layer(x) if callable(layer) else x @ layer[0] + layer[1]
        x = np.exp(x - x.max(axis=1, keepdims=True))
        return x / x.sum(axis=1, keepdims=True)

    return probs


def actor_digest(policy: ActorCriticPolicy) -> str:
    """SHA-256 of the weights that decide the policy's actions: the actor's layers that
    :func:`actor` reads (the critic does not act), or the whole state dict when
    :func:`actor` would fall back to SB3. Two policies with one digest act alike."""
    h = hashlib.sha256()
    if type(policy.features_extractor).__name__ == "FlattenExtractor":
        modules = [*policy.mlp_extractor.policy_net, policy.action_net]
        tensors = [(f"{i}.{n}", t) for i, m in enumerate(modules) for n, t in m.state_dict().items()]
    else:
        tensors = sorted(policy.state_dict().items())
    for name, t in tensors:
        h.update(name.encode() + t.detach().cpu().numpy().tobytes())
    return h.hexdigest()


def sample(probs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One action per row of ``probs`` by inverse CDF, one uniform draw of ``rng`` per row."""
    if probs.shape[0] == 1 and probs.dtype == np.float64:
        # one live episode (an arm's training step): the same draw, running sums and count
        # in Python floats, without the array calls that cost more than the arithmetic
        cdf, total = [], 0.0
        for p in probs[0].tolist():
            total += p
            cdf.append(total)
        u = rng.random() * total
        return np.array([min(sum(u > c for c in cdf), len(cdf) - 1)])
    cdf = np.cumsum(probs, axis=1)
    u = rng.random((len(probs), 1)) * cdf[:, -1:]
    return np.minimum((u > cdf).sum(axis=1), probs.shape[1] - 1)


@dataclass
class Rollouts:
    """Episodes driven by one policy; the per-step lists only when ``keep``."""

    returns: np.ndarray
    """V_i = sum_t gamma^t r_t of each episode"""
    lengths: np.ndarray
    finished: np.ndarray
    """crossed the finish line"""
    terminated: np.ndarray
    """ended by the environment (finish line or contact cap), not by the step limit"""
    contexts: np.ndarray
    """info["context"] of each episode: for evaluation only, never into the dataset"""
    observations: list[np.ndarray] | None = None
    """s_0 .. s_T of each episode, (T_i + 1, d) float32"""
    actions: list[np.ndarray] | None = None
    rewards: list[np.ndarray] | None = None
    positions: list[np.ndarray] | None = None
    """the car's centre (x, y) at s_0 .. s_T (from ``info``), for figures"""
    contacts: list[np.ndarray] | None = None
    """per step, in contact with a wall"""


def run(envs: Sequence[gym.Env], starts: Sequence[tuple[int, dict | None]], act: Act, gamma: float,
        keep: bool = False, progress: bool = False, desc: str = "episodes") -> Rollouts:
    """Drive the episodes ``starts[i] = (reset seed, reset options)`` in lockstep.

    Environment ``j`` runs one episode at a time, taking the next one from the queue when
    its episode ends; at every step ``act`` gets the observations of the live episodes
    (in environment order) and their ids. Returns are computed by :func:`discounted`.
    """
    n = len(starts)
    if n < 1:
        raise ValueError("run needs at least one episode to drive")
    if not envs:
        raise ValueError("run needs at least one environment")
    out = Rollouts(np.zeros(n), np.zeros(n, int), np.zeros(n, bool), np.zeros(n, bool), np.zeros(n, int))
    obs_, act_, rew_, pos_, con_ = ([[] for _ in range(n)] for _ in range(5))
    obs, slot, queue = [None] * len(envs), [-1] * len(envs), iter(range(n))
    bar = tqdm(total=n, desc=desc, disable=not progress, leave=False)

    def start(j: int) -> None:
        i = slot[j] = next(queue, -1)
        if i >= 0:
            seed, options = starts[i]
            obs[j], info = envs[j].reset(seed=int(seed), options=options)
            out.contexts[i] = info.get("context", -1)
            if keep:
                obs_[i].append(obs[j]), pos_[i].append((info.get("x", np.nan), info.get("y", np.nan)))

    for j in range(len(envs)):
        start(j)
    while any(i >= 0 for i in slot):
        live = [j for j in range(len(envs)) if slot[j] >= 0]
        actions = act(np.stack([obs[j] for j in live]), np.array([slot[j] for j in live]))
        for j, a in zip(live, actions):
            i, a = slot[j], int(a)
            obs[j], r, term, trunc, info = envs[j].step(a)
            rew_[i].append(r)
            out.lengths[i] += 1
            if keep:
                obs_[i].append(obs[j]), act_[i].append(a), con_[i].append(bool(info.get("contact", False)))
                pos_[i].append((info.get("x", np.nan), info.get("y", np.nan)))
            if term or trunc:
                out.finished[i], out.terminated[i] = bool(info.get("finished", False)), bool(term)
                bar.update()
                start(j)
    bar.close()
    out.returns = np.array([discounted(r, gamma) for r in rew_])
    if keep:
        out.observations = [np.asarray(o, dtype=np.float32) for o in obs_]
        out.actions = [np.asarray(a, dtype=np.int64) for a in act_]
        out.rewards = [np.asarray(r, dtype=np.float64) for r in rew_]
        out.positions = [np.asarray(p, dtype=float) for p in pos_]
        out.contacts = [np.asarray(c, dtype=bool) for c in con_]
    return out


def per_episode_sampler(probs: Callable[[np.ndarray], np.ndarray], seed: int, ids: np.ndarray,
                        sample_actions: bool = True) -> Act:
    """Episode ``i`` samples its actions from its own generator ``(seed, ids[i])``, so its
    outcome does not depend on which other episodes run beside it; greedy if not
    ``sample_actions``."""
    rngs = [np.random.default_rng(np.random.SeedSequence([seed, int(e)])) for e in ids]

    def act(obs: np.ndarray, live: np.ndarray) -> list[int]:
        out = []
        for i, p in zip(live, probs(obs)):
            a = int((np.cumsum(p) < rngs[i].random() * p.sum()).sum()) if sample_actions else int(np.argmax(p))
            out.append(min(a, len(p) - 1))
        return out

    return act


def episode_seed(seed: int, episode: int) -> int:
    """The reset seed of episode ``episode`` of a :func:`simulate` run seeded ``seed``."""
    return int(np.random.SeedSequence([seed, int(episode)]).generate_state(1)[0])


def simulate(policy, env_id: str = racing.ENV_ID, n_episodes: int | None = None, *, seed: int,
             context: int | None = None, p_straight: float = racing.P_STRAIGHT, sample: bool = True,
             keep: bool = False, episode_ids=None, n_envs: int = 16, progress: bool = False) -> Rollouts:
    """Drive an SB3 ``policy`` (or any ``obs -> probabilities`` function) for many episodes.

    Episode ``i`` resets with :func:`episode_seed` ``(seed, i)`` and samples from its own
    generator (:func:`per_episode_sampler`). ``env_id`` is any registered environment with
    the racing interface (a ``gamma`` attribute, ``options={"context": u}``). ``context=None`` lets the environment draw
    U ~ P(U) (an intervention do(policy)); an int forces it.
    """
    ids = np.arange(operator.index(n_episodes or 0)) if episode_ids is None else np.asarray(episode_ids, int)
    if len(ids) < 1:
        raise ValueError(f"simulate needs at least one episode, got n_episodes={n_episodes}, "
                         f"episode_ids={episode_ids}")
    probs = policy if callable(policy) and not isinstance(policy, torch.nn.Module) else policy_probs(policy)
    options = None if context is None else {"context": int(context)}
    envs = [gym.make(env_id, p_straight=p_straight) for _ in range(min(n_envs, len(ids)))]
    return run(envs, [(episode_seed(seed, e), options) for e in ids],
               per_episode_sampler(probs, seed, ids, sample), task_gamma(envs[0]), keep, progress)


def task_gamma(env: gym.Env) -> float:
    """The discount factor gamma of the return V of ``env``'s task (its ``gamma`` attribute)."""
    return float(env.unwrapped.gamma)


def return_range(env: gym.Env) -> tuple[float, float]:
    """``(V_l, V_u)`` that no return of ``env``'s task can leave (its ``return_range()``)."""
    return tuple(map(float, env.unwrapped.return_range()))


class Evaluator:
    """The mixed value ``E_{P(U)}[V | pi]`` of a policy on fixed evaluation seeds.

    ``n_per_context`` episodes in each context (seeds ``seed, seed + 1, ...``), weighted by
    P(U): a stratified estimate of the value in Problem 1 (eq. (1)). The action sampling is
    seeded too, so an unchanged policy gets the same number at every checkpoint.
    """

    def __init__(self, p_context: Sequence[float], n_per_context: int, gamma: float = racing.GAMMA,
                 seed: int = 10_000, make_env: Callable[[], gym.Env] | None = None):
        if n_per_context < 1:
            raise ValueError(f"n_per_context={n_per_context} must be >= 1")
        self.p = np.asarray(p_context, dtype=float)
        if self.p.ndim != 1 or np.any(self.p < 0) or not np.isclose(self.p.sum(), 1):
            raise ValueError(f"p_context={list(p_context)} must be a probability vector")
        self.gamma, self.seed, self.n = gamma, seed, n_per_context
        self.contexts = np.repeat(np.arange(len(self.p)), n_per_context)
        make_env = make_env or racing.make
        self.envs = [make_env() for _ in self.contexts]
        self._scored: dict[str, np.ndarray] = {}
        self.driven = 0
        """how many policies were driven through the episodes (the others were recalled)"""

    def returns(self, policy: ActorCriticPolicy) -> np.ndarray:
        """Every evaluation episode's return V, shape (n_contexts, n_per_context)."""
        key = actor_digest(policy)
        if key not in self._scored:
            rng, pi = np.random.default_rng(self.seed), actor(policy)
            starts = [(self.seed + j, {"context": int(u)}) for j, u in enumerate(self.contexts)]
            ro = run(self.envs, starts, lambda obs, ids: sample(pi(obs), rng), self.gamma)
            self._scored[key], self.driven = ro.returns.reshape(len(self.p), self.n), self.driven + 1
        return self._scored[key].copy()

    def __call__(self, policy: ActorCriticPolicy) -> float:
        """The P(U)-weighted mixed value."""
        return float(self.p @ self.returns(policy).mean(axis=1))


@dataclass
class Episode:
    """One driven episode of a scripted or learned driver, with the car's path."""

    context: int               # U, for evaluation only
    observations: np.ndarray   # (T + 1, 10) float32, s_0 .. s_T
    actions: np.ndarray        # (T,) int, a_0 .. a_{T-1}
    rewards: np.ndarray        # (T,) float
    positions: np.ndarray      # (T + 1, 2) car centre, for trajectory plots
    contacts: np.ndarray       # (T,) bool, step in contact with a wall
    finished: bool             # crossed the finish line
    truncated: bool            # stopped by the step limit
    ret: float                 # the return V = sum_t GAMMA^t r_t

    @property
    def steps(self) -> int:
        return len(self.actions)


def rollout(env: gym.Env, policy: Callable[[np.ndarray], int], seed: int | None,
            context: int | None = None, gamma: float = racing.GAMMA) -> Episode:
    """Drive ``policy`` (observation -> action) for one episode of ``env`` from ``seed``.

    ``context`` forces U; None draws it. ``env`` may be wrapped (e.g. ``gym.make``).
    """
    ro = run([env], [(seed, None if context is None else {"context": context})],
             lambda obs, ids: [policy(obs[0])], gamma, keep=True)
    return Episode(int(ro.contexts[0]), ro.observations[0], ro.actions[0], ro.rewards[0], ro.positions[0],
                   ro.contacts[0], bool(ro.finished[0]), not bool(ro.terminated[0]), float(ro.returns[0]))


def evaluate(policy: Callable[[np.ndarray], int], context: int | None, episodes: int,
             seed: int = 0, env: gym.Env | None = None) -> dict[str, float]:
    """Mean return V, its standard error, finish rate, steps and contact steps of a driver
    over ``episodes`` episodes with seeds ``seed, seed + 1, ...``."""
    if operator.index(episodes) < 1:
        raise ValueError(f"episodes={episodes} must be >= 1")
    env = env if env is not None else racing.make()
    eps = [rollout(env, policy, seed + i, context) for i in range(episodes)]
    v = np.array([e.ret for e in eps])
    return {"return": float(v.mean()), "se": float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1
            else 0.0, "finish_rate": float(np.mean([e.finished for e in eps])),
            "steps": float(np.mean([e.steps for e in eps])),
            "contacts": float(np.mean([e.contacts.sum() for e in eps]))}


def driver(policy, seed: int, sample_actions: bool = True) -> Callable[[np.ndarray], int]:
    """``obs -> action`` of an SB3 policy or PPO model, sampling from its own generator."""
    rng = np.random.default_rng(seed)

    def act(obs: np.ndarray) -> int:
        p = action_probs(policy, obs[None])[0]
        return int(rng.choice(len(p), p=p / p.sum())) if sample_actions else int(np.argmax(p))
    return act
