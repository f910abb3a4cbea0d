"""The rollouts' shortcuts change no number: the one-row sampler against the array one,
and SB3 training with torch.distributions' argument checks off against on."""

from __future__ import annotations

import numpy as np
import torch

from companion.racing import env as racing, rollout


def _array_sample(probs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    cdf = np.cumsum(probs, axis=1)
    u = rng.random((len(probs), 1)) * cdf[:, -1:]
    return np.minimum((u > cdf).sum(axis=1), probs.shape[1] - 1)


def test_the_one_row_sampler_draws_what_the_array_sampler_draws():
    rng = np.random.default_rng(0)
    ours, theirs = np.random.default_rng(7), np.random.default_rng(7)   # one stream each, in step
    for i in range(20_000):
        p = rng.dirichlet(np.full(5, rng.uniform(0.05, 3.0)))[None]
        if i % 7 == 0:
            p[0, rng.integers(5)] = 0.0          # an impossible action
        a, b = rollout.sample(p, ours), _array_sample(p, theirs)
        assert a.tolist() == b.tolist() and a.dtype == b.dtype
    assert ours.random() == theirs.random()      # both consumed the same number of draws
    many = rng.dirichlet(np.ones(5), size=8)     # several rows, and float32, take the array path
    assert rollout.sample(many, np.random.default_rng(1)).tolist() == \
        _array_sample(many, np.random.default_rng(1)).tolist()
    assert rollout.sample(many[:1].astype(np.float32), np.random.default_rng(2)).tolist() == \
        _array_sample(many[:1].astype(np.float32), np.random.default_rng(2)).tolist()


def _ppo_weights(validate: bool) -> torch.Tensor:
    from stable_baselines3 import PPO
    previous = torch.distributions.Distribution._validate_args
    torch.distributions.Distribution.set_default_validate_args(validate)
    try:
        torch.set_num_threads(1)
        model = PPO("MlpPolicy", racing.make(), n_steps=256, batch_size=64, n_epochs=2, seed=0,
                    device="cpu", verbose=0)
        model.learn(512)
        return torch.cat([p.detach().flatten() for p in model.policy.parameters()])
    finally:
        torch.distributions.Distribution.set_default_validate_args(previous)


def test_the_package_turns_the_distribution_checks_off_and_that_changes_no_weight():
    assert torch.distributions.Distribution._validate_args is False   # set by companion.racing.rollout
    assert torch.equal(_ppo_weights(validate=True), _ppo_weights(validate=False))
