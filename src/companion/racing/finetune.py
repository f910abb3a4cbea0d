"""Online improvement of a chosen basis policy (Algorithm 1, line 6) and its evaluation.

Algorithm 1 runs the chosen policy mu_k* for one episode and then "updates it using
policy optimization algorithms, e.g., PPO"; the text adds "with experience replay"
(Sec. 3.1 of :cite:`liu2021learning`). stable-baselines3's ``PPO.learn()`` cannot do
this: it always collects a full ``n_steps`` rollout before an update. So each arm here
is an SB3 ``PPO`` model whose policy we drive ourselves, one episode at a time, and
update with a clipped-PPO loss written out below on the SB3 policy, on an explicit
schedule (:class:`Finetune`):

* every ``update_every`` episodes of this arm, one update on the ``replay`` most recent
  episodes of this arm (experience replay);
* the replayed episodes were drawn by older versions of the policy, so the loss is the
  *decoupled* PPO objective of Hilton et al. (2021): the ratio is clipped around the
  policy at the start of the update (``pi_prox``) and each sample is re-weighted by the
  truncated importance weight ``min(pi_prox / pi_behaviour, is_cap)``; with
  ``replay == update_every == 1`` this is exactly SB3's own ``PPO.train()`` loss;
* advantages are GAE(lambda) under the current critic; the first ``critic_warmup``
  episodes of an arm only fit the critic (the behaviour-cloned critic was fitted to the
  *expert's* returns, not to this policy's);
* optionally a penalty ``anchor * KL(pi_BC || pi)`` toward the behaviour-cloned start.

Actions are sampled with the learner's own NumPy generator, so a trial is reproducible
from its seed whatever else runs in the process.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import gymnasium as gym
import numpy as np
import torch
import torch.nn.functional as F
from stable_baselines3 import PPO

from companion.racing.rollout import actor, run, sample


@dataclass(frozen=True)
class Finetune:
    """A fine-tuning scheme: how and when an arm's policy is updated online."""

    lr: float = 1e-4
    """Adam step size"""
    update_every: int = 4
    """episodes of this arm between two updates"""
    replay: int = 8
    """most recent episodes of this arm used in each update (experience replay)"""
    epochs: int = 4
    """passes over the replayed samples per update"""
    minibatch: int = 256
    """samples per gradient step"""
    clip: float = 0.2
    """PPO clip range epsilon"""
    is_cap: float = 2.0
    """truncation of the importance weight pi_prox / pi_behaviour of replayed samples"""
    gae_lambda: float = 0.95
    """GAE lambda (1 = Monte-Carlo advantages)"""
    vf_coef: float = 0.5
    """weight of the value loss"""
    ent_coef: float = 0.0
    """weight of the entropy bonus"""
    anchor: float = 0.0
    """weight of KL(pi_BC || pi), a pull back toward the behaviour-cloned policy"""
    target_kl: float | None = 0.02
    """stop an update early once the approximate KL to pi_prox exceeds 1.5 x this"""
    critic_warmup: int = 0
    """first episodes of an arm whose updates fit only the critic"""
    max_grad_norm: float = 0.5
    """gradient-norm clip"""

    def __post_init__(self):
        for name in ("lr", "update_every", "replay", "epochs", "minibatch", "clip", "is_cap"):
            if not getattr(self, name) > 0:
                raise ValueError(f"Finetune.{name}={getattr(self, name)!r} must be > 0")
        if self.replay < self.update_every:
            raise ValueError(f"Finetune.replay={self.replay} must be >= update_every={self.update_every}")
        if not 0 <= self.gae_lambda <= 1:
            raise ValueError(f"Finetune.gae_lambda={self.gae_lambda} must be in [0, 1]")

    def to_dict(self) -> dict:
        return asdict(self)


FROZEN = None
"""Pass ``scheme=FROZEN`` for an arm that is never updated (the sensitivity study)."""


@dataclass
class Trajectory:
    """One episode of one policy: what the update needs and its discounted return."""

    obs: np.ndarray        # (T, obs_dim) observations s_0 .. s_{T-1}
    actions: np.ndarray    # (T,) actions a_t
    log_probs: np.ndarray  # (T,) log pi_behaviour(a_t | s_t)
    rewards: np.ndarray    # (T,) rewards r_t
    last_obs: np.ndarray   # (obs_dim,) s_T, bootstraps a truncated episode
    terminated: bool       # True if the episode ended (finish line), False if cut by the limit
    context: int           # the hidden U of this episode (for analysis only)
    value: float           # discounted return V = sum_t gamma^t r_t


def make_model(env: gym.Env, policy_kwargs: dict, state_dict: dict, lr: float, seed: int) -> PPO:
    """An SB3 PPO model whose policy starts from a behaviour-cloned ``state_dict``."""
    model = PPO("MlpPolicy", env, policy_kwargs=dict(policy_kwargs), learning_rate=lr,
                seed=seed, device="cpu", verbose=0)
    model.policy.load_state_dict(state_dict)
    model.policy.set_training_mode(False)
    return model


class OnlineLearner:
    """One arm of Algorithm 1: an SB3 PPO model improved online by a :class:`Finetune`.

    :param model: the PPO model (its policy already holds the BC weights).
    :param scheme: the fine-tuning scheme, or ``None`` for a frozen arm.
    :param gamma: discount factor of the return V.
    :param seed: seeds the action sampling and the minibatch order.
    """

    def __init__(self, model: PPO, scheme: Finetune | None, gamma: float, seed: int):
        self.model, self.policy, self.scheme, self.gamma = model, model.policy, scheme, gamma
        self.rng = np.random.default_rng(seed)
        self.buffer: deque[Trajectory] = deque(maxlen=scheme.replay if scheme else 1)
        self.episodes = 0
        self.updates = 0
        self.reference = None
        if scheme is not None:
            for group in self.policy.optimizer.param_groups:
                group["lr"] = scheme.lr
            if scheme.anchor > 0:
                self.reference = make_model(model.env.envs[0], model.policy_kwargs,
                                            self.policy.state_dict(), scheme.lr, seed).policy

    def run_episode(self, env: gym.Env, seed: int, context: int) -> Trajectory:
        """Drive one episode of ``env`` (context forced) with the current policy."""
        pi, logps = actor(self.policy), []

        def act(obs: np.ndarray, ids: np.ndarray) -> np.ndarray:
            p = pi(obs)
            a = sample(p, self.rng)
            logps.append(np.log(max(p[0, a[0]], 1e-12)))
            return a

        ro = run([env], [(seed, {"context": int(context)})], act, self.gamma, keep=True)
        obs = ro.observations[0]
        return Trajectory(obs[:-1], ro.actions[0], np.asarray(logps), ro.rewards[0], obs[-1],
                          bool(ro.terminated[0]), int(ro.contexts[0]), float(ro.returns[0]))

    def observe(self, traj: Trajectory) -> None:
        """Store an episode; every ``update_every`` episodes, update (Algorithm 1, line 6)."""
        self.episodes += 1
        if self.scheme is None:
            return
        self.buffer.append(traj)
        if self.episodes % self.scheme.update_every == 0:
            self.update()

    def _advantages(self, trajs: Sequence[Trajectory]) -> tuple[np.ndarray, np.ndarray]:
        """GAE(lambda) advantages and lambda-returns of each episode under the current critic."""
        advs, rets = [], []
        for tr in trajs:
            with torch.no_grad():
                v = self.policy.predict_values(torch.as_tensor(np.vstack([tr.obs, tr.last_obs[None]])))
            v = v.numpy().ravel().astype(float)
            if tr.terminated:
                v[-1] = 0.0
            delta = tr.rewards + self.gamma * v[1:] - v[:-1]
            adv, last = np.zeros_like(delta), 0.0
            for t in reversed(range(len(delta))):
                last = delta[t] + self.gamma * self.scheme.gae_lambda * last
                adv[t] = last
            advs.append(adv)
            rets.append(adv + v[:-1])
        return np.concatenate(advs), np.concatenate(rets)

    def update(self) -> None:
        """One decoupled-PPO update on the replayed episodes (see the module docstring)."""
        s, trajs = self.scheme, list(self.buffer)
        adv, ret = self._advantages(trajs)
        obs = torch.as_tensor(np.concatenate([t.obs for t in trajs]))
        act = torch.as_tensor(np.concatenate([t.actions for t in trajs]))
        behaviour = torch.as_tensor(np.concatenate([t.log_probs for t in trajs]), dtype=torch.float32)
        adv = torch.as_tensor((adv - adv.mean()) / (adv.std() + 1e-8), dtype=torch.float32)
        ret = torch.as_tensor(ret, dtype=torch.float32)
        critic_only = self.episodes <= s.critic_warmup
        with torch.no_grad():
            prox = self.policy.evaluate_actions(obs, act)[1]
            weight = torch.clamp(torch.exp(prox - behaviour), max=s.is_cap)
            ref_logits = (self.reference.get_distribution(obs).distribution.logits
                          if self.reference is not None else None)
        self.policy.set_training_mode(True)
        stop = False
        for _ in range(s.epochs):
            perm = torch.as_tensor(self.rng.permutation(len(obs)))
            for start in range(0, len(obs), s.minibatch):
                mb = perm[start:start + s.minibatch]
                values, logp, entropy = self.policy.evaluate_actions(obs[mb], act[mb])
                loss = s.vf_coef * F.mse_loss(values.flatten(), ret[mb])
                log_ratio = logp - prox[mb]
                if not critic_only:
                    ratio = torch.exp(log_ratio)
                    surrogate = torch.min(ratio * adv[mb], torch.clamp(ratio, 1 - s.clip, 1 + s.clip) * adv[mb])
                    loss = loss - (weight[mb] * surrogate).mean() - s.ent_coef * entropy.mean()
                    if ref_logits is not None:
                        logits = self.policy.get_distribution(obs[mb]).distribution.logits
                        p_ref = torch.softmax(ref_logits[mb], dim=1)
                        kl = (p_ref * (torch.log_softmax(ref_logits[mb], 1) - torch.log_softmax(logits, 1))).sum(1)
                        loss = loss + s.anchor * kl.mean()
                    approx_kl = ((torch.exp(log_ratio) - 1) - log_ratio).mean().item()
                    if s.target_kl is not None and approx_kl > 1.5 * s.target_kl:
                        stop = True
                        break
                self.policy.optimizer.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(self.policy.parameters(), s.max_grad_norm)
                self.policy.optimizer.step()
            if stop:
                break
        self.policy.set_training_mode(False)
        self.updates += 1
