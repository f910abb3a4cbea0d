"""Experts and the expert dataset (companion.experts), on a tiny stand-in environment.

The stand-in keeps the racing interface (Discrete(5) actions, a Box observation,
``reset(options={"context": u})``, ``info["context"]``, ``info["finished"]``) but is
solved by PPO in a few thousand steps, so these tests run in seconds.
"""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import torch

from companion import experts

GAMMA = 0.99
R_FINISH, R_CONTACT, R_STEP, MAX_STEPS = 1.0, -0.08, -0.003, 30   # read by basis.return_range
STAND_IN = "companion_test/StandIn-v0"
TINY = experts.ExpertBudget(timesteps=(2048, 2048), eval_episodes=20, min_finish_rate=0.9, n_episodes=40, seed=3)
TINY_PPO = dict(n_steps=256, batch_size=64, n_epochs=4, learning_rate=3e-3)


class StandIn(gym.Env):
    """Six cells to the finish. On track 0 action 1 moves on; on track 1 actions 3 and 4
    alternate. A wrong action is a contact (-0.08, no progress); 6 contacts end the
    episode. Observation: progress, step parity, a track cue, noise."""

    def __init__(self, p_straight: float = 0.7, render_mode=None):
        self.p_straight = p_straight
        self.observation_space = gym.spaces.Box(-2.0, 2.0, (4,), np.float32)
        self.action_space = gym.spaces.Discrete(5)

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
        good = (action == 1) if self.context == 0 else (action == 3 + self.x % 2)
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


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("COMPANION_CACHE", str(tmp_path))
    monkeypatch.setattr(experts, "PPO_KWARGS", TINY_PPO)
    return tmp_path


def test_dataset_has_no_context_field(cache):
    data = experts.load_dataset(budget=TINY, env_id=STAND_IN)
    names = {f.name for f in dataclasses.fields(data)}
    assert names == {"observations", "actions", "rewards", "returns", "gamma"}
    assert not any("context" in n or n == "u" for n in names)
    assert len(data) == TINY.n_episodes
    hidden = experts.load_hidden_contexts(budget=TINY, env_id=STAND_IN)
    assert hidden.shape == (TINY.n_episodes,) and set(np.unique(hidden)) <= {0, 1}
    # V_i is the discounted sum of the recorded rewards
    for r, v in zip(data.rewards, data.returns):
        assert v == pytest.approx(np.sum(r * GAMMA ** np.arange(len(r))))
