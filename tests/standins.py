"""Stand-ins for the tests: small environments and budgets with the racing interface.

:class:`StandIn` serves the expert pipeline (experts -> dataset -> basis -> Table 2),
:class:`StandInEnv` the transfer loop. Both keep Discrete(5) actions, a Box observation,
``reset(options={"context": u})``, ``info["context"]`` and a ``gamma`` attribute, and are
solved in a few thousand PPO steps, so the tests run in seconds.
"""

import sys

import cloudpickle
import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3 import PPO

from companion.racing import basis, experts, results, transfer
from companion.racing.finetune import Finetune

cloudpickle.register_pickle_by_value(sys.modules[__name__])  # stand-ins travel to workers


GAMMA = 0.99
R_FINISH, R_CONTACT, R_STEP, MAX_STEPS = 1.0, -0.08, -0.003, 30
STAND_IN = "companion_test/StandIn-v0"
TINY = experts.ExpertBudget(timesteps=(2048, 2048), max_runs=(1, 2), eval_episodes=20, min_finish_rate=0.9, margin=0.1,
                            n_episodes=40, seed=3)   # the stand-in task has no reference driver: the finish rate decides
TINY_PPO = dict(n_steps=128, batch_size=64, n_epochs=10, learning_rate=1e-2)


class StandIn(gym.Env):
    """Six cells to the finish. On track 0 action 1 moves on, on track 1 action 3. Any
    other action is a contact (-0.08, no progress); 6 contacts end the episode.
    Observation: progress, step parity, a noisy track cue, noise."""

    gamma = GAMMA

    def __init__(self, p_straight: float = 0.7, render_mode=None):
        self.p_straight = p_straight
        self.observation_space = gym.spaces.Box(-2.0, 2.0, (4,), np.float32)
        self.action_space = gym.spaces.Discrete(5)

    def return_range(self):
        return R_CONTACT * (1 - GAMMA ** MAX_STEPS) / (1 - GAMMA), R_FINISH

    def _obs(self):
        cue = 0.5 if self.context else -0.5
        noise = self.np_random.normal(0, 0.05, 2)
        return np.array([self.x / 6, self.t % 2, cue + noise[0], noise[1]], np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        options = options or {}
        self.context = int(options["context"]) if "context" in options else int(self.np_random.random() >= self.p_straight)
        self.x, self.t, self.contacts = 0, 0, 0
        return self._obs(), {"context": self.context}

    def step(self, action):
        good = action == (1 if self.context == 0 else 3)
        self.t += 1
        if good:
            self.x += 1
        else:
            self.contacts += 1
        finished = self.x >= 6
        reward = R_FINISH if finished else (R_STEP if good else R_CONTACT)
        term = finished or self.contacts >= 6
        return self._obs(), reward, term, self.t >= MAX_STEPS, {"context": self.context, "finished": finished}


if STAND_IN not in gym.registry:
    gym.register(STAND_IN, entry_point=StandIn)


TINY_BASIS = basis.BasisBudget(bc_epochs=10, track_episodes=5, n_eval_episodes=60, seed=1)


def _folders(root, stage):
    return sorted(p.name for p in root.iterdir() if p.name.startswith(stage + "-"))


class StandInEnv(gym.Env):
    """Five cells to the finish; in context u the action u + 1 advances, others bump a wall."""

    observation_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
    action_space = spaces.Discrete(5)

    gamma = 0.99

    def __init__(self, p_straight: float = 0.7):
        self.p_straight = p_straight

    def _obs(self):
        return np.array([self.pos / 5, self.t / 20, self.np_random.uniform(-0.1, 0.1), 0.0], np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.context = int(self.np_random.random() >= self.p_straight)
        if options and options.get("context") is not None:
            self.context = int(options["context"])
        self.pos = self.t = 0
        return self._obs(), {"context": self.context}

    def step(self, action):
        self.t += 1
        reward = -0.003
        if int(action) == self.context + 1:
            self.pos += 1
        else:
            reward = -0.08
        terminated = self.pos >= 5
        reward += 1.0 if terminated else 0.0
        return self._obs(), reward, terminated, self.t >= 20, {"context": self.context}


def stand_in_env() -> gym.Env:
    return StandInEnv()


KWARGS = {"net_arch": [16, 16]}


def stand_in_policy(favourite: int, seed: int) -> dict:
    """A random ActorCriticPolicy whose logits favour action ``favourite``."""
    model = PPO("MlpPolicy", stand_in_env(), policy_kwargs=KWARGS, seed=seed, device="cpu")
    with torch.no_grad():
        model.policy.action_net.bias.zero_()
        model.policy.action_net.bias[favourite] = 3.0
    return model.policy.state_dict()


def stand_in_setup(**overrides) -> transfer.Setup:
    base = dict(policies=(stand_in_policy(1, 0), stand_in_policy(2, 1)),
                direct_imitation=stand_in_policy(0, 2), policy_kwargs=KWARGS,
                lower=(-1.0, -1.5), upper=(0.6, 0.6), gamma=0.99, episodes=24, eval_every=8,
                eval_per_context=3, make_env=stand_in_env, scheme=Finetune(update_every=2, replay=4, minibatch=32))
    return transfer.Setup(**{**base, **overrides})


def synthetic_result(n=10, E=40, seed=0) -> results.TransferResult:
    """Made-up trials: causal_ucb always on arm 1 and rising; ucb explores arm 0; DI flat and low."""
    rng = np.random.default_rng(seed)
    runs = {}
    for m, level, wander in (("causal_ucb", 0.4, 0.02), ("ucb", 0.35, 0.1), ("direct_imitation", 0.0, 0.02)):
        arms = np.ones((n, E), dtype=int)
        if m == "ucb":
            arms[:, :8] = rng.integers(0, 2, size=(n, 8))
        if m == "direct_imitation":
            arms[:] = 0
        returns = level + wander * rng.standard_normal((n, E)) - 0.3 * (arms == 0)
        evals = level + np.linspace(0, 0.1, 4) + 0.01 * rng.standard_normal((n, 4))
        runs[m] = {"returns": returns, "arms": arms, "contexts": np.zeros((n, E), int), "evals": evals,
                   "evals_by_context": np.stack([evals + 0.1, evals - 0.2], axis=-1)}
    return results.TransferResult("ci", runs, np.array([10, 20, 30, 40]), 0.5, np.array([0.0, 0.4]), -0.1,
                                   np.array([[0.1, -0.2], [0.5, 0.2], [0.0, -0.3]]))
