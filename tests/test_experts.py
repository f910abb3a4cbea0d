"""Experts and the expert dataset (companion.racing.experts), on a tiny stand-in environment.

The stand-in keeps the racing interface (Discrete(5) actions, a Box observation,
``reset(options={"context": u})``, ``info["context"]``, ``info["finished"]``) but is
solved by PPO in a few thousand steps, so these tests run in seconds.
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest
import torch

from companion.pipeline import artifacts
from companion.racing import experts
from companion.racing.rollout import simulate
from companion.racing import env as racing
from standins import GAMMA, STAND_IN, TINY, TINY_BASIS, TINY_PPO, StandIn, _folders

def test_expert_is_the_best_reliable_run(cache):
    bundle = experts.expert_bundle(budget=TINY, env_id=STAND_IN)
    assert [len(bundle.runs[u]) for u in (0, 1)] == list(TINY.runs)
    for u in (0, 1):
        ok = [r for r in bundle.runs[u] if r["finish_rate"] >= TINY.min_finish_rate]
        assert bundle.report[u] == max(ok, key=lambda r: r["mean_return"])
        assert bundle.report[u]["seed"] == TINY.seed + TINY.first_run[u] + bundle.chosen[u]
        np.testing.assert_array_equal(bundle.curves[u], bundle.run_curves[u][bundle.chosen[u]])


def test_a_budget_that_leaves_out_low_seeds_trains_the_same_runs(cache):
    # what justifies ExpertBudget.first_run: run j's outcome depends on its seed alone
    later = dataclasses.replace(TINY, runs=(1, 1), first_run=(0, 1))
    every, some = (experts.expert_bundle(budget=b, env_id=STAND_IN) for b in (TINY, later))
    assert [r["seed"] for r in every.runs[1]] == [TINY.seed, TINY.seed + 1]
    assert [r["seed"] for r in some.runs[1]] == [TINY.seed + 1]
    assert some.runs[1][0] == every.runs[1][1] and some.runs[0] == every.runs[0]
    np.testing.assert_array_equal(some.run_curves[1][0], every.run_curves[1][1])


@pytest.mark.parametrize("first_run", [(0,), (0, -1), (0, 1.5)])
def test_a_bad_first_run_names_the_value(first_run):
    with pytest.raises(ValueError, match=r"first_run="):
        dataclasses.replace(TINY, first_run=first_run)


def test_dataset_has_no_context_field(cache):
    data = experts.load_dataset(budget=TINY, env_id=STAND_IN)
    names = {f.name for f in dataclasses.fields(data)}
    assert names == {"observations", "actions", "rewards", "returns", "gamma"}
    assert not any("context" in n or n == "u" for n in names)
    assert len(data) == TINY.n_episodes
    z = np.load(cache / _folders(cache, "dataset")[0] / "dataset.npz")
    assert not any("context" in k for k in z.files)            # nor does the file the learner reads
    hidden = experts.load_hidden_contexts(budget=TINY, env_id=STAND_IN)
    assert hidden.shape == (TINY.n_episodes,) and set(np.unique(hidden)) == {0, 1}
    # V_i is the discounted sum of the recorded rewards
    for r, v in zip(data.rewards, data.returns):
        assert v == pytest.approx(np.sum(r * GAMMA ** np.arange(len(r))))


def test_same_seed_same_expert_weights(monkeypatch):
    monkeypatch.setattr(experts, "N_ENVS", 2)
    kw = dict(context=1, timesteps=512, seed=5, env_id=STAND_IN, ppo_kwargs=TINY_PPO)
    (a, curve_a), (b, curve_b) = experts.train_expert(**kw), experts.train_expert(**kw)
    sa, sb = a.policy.state_dict(), b.policy.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    np.testing.assert_array_equal(curve_a, curve_b)
    c, _ = experts.train_expert(**(kw | {"seed": 6}))
    assert not all(torch.equal(sa[k], c.policy.state_dict()[k]) for k in sa)


def test_changed_parameter_rebuilds_only_what_depends_on_it(cache):
    more = experts.load_dataset(budget=dataclasses.replace(TINY, n_episodes=50), env_id=STAND_IN)
    assert len(more) == 50
    assert len(_folders(cache, "dataset")) == 2
    assert len(_folders(cache, "experts")) == 1      # the experts do not depend on n_episodes
    key = artifacts.artifact_key
    assert key(experts._params(TINY, STAND_IN)) != key(experts._params(dataclasses.replace(TINY, seed=4), STAND_IN))
    assert key(experts._params(TINY, STAND_IN)) != key(
        experts._params(dataclasses.replace(TINY, timesteps=(2048, 4096)), STAND_IN))


def test_damaged_file_is_rebuilt_not_used(cache):
    data = experts.load_dataset(budget=TINY, env_id=STAND_IN)
    (folder,) = _folders(cache, "dataset")
    with open(cache / folder / "dataset.npz", "r+b") as f:
        f.seek(100)
        f.write(b"\x00garbage\x00")
    again = experts.load_dataset(budget=TINY, env_id=STAND_IN)
    np.testing.assert_array_equal(again.returns, data.returns)
    assert (cache / folder / "dataset.npz").read_bytes().find(b"\x00garbage\x00") < 0


def test_racing_has_a_version_in_its_id_and_key():
    fp = artifacts.env_fingerprint(racing.ENV_ID)
    assert fp["version"] == racing.ENV_VERSION and racing.ENV_ID.endswith(f"-v{racing.ENV_VERSION}")
    assert "companion.racing.env" in fp["code"]


def test_environment_change_changes_the_key(monkeypatch):
    before = artifacts.env_fingerprint(STAND_IN)
    monkeypatch.setattr(sys.modules[StandIn.__module__], "ENV_VERSION", "v1", raising=False)
    assert artifacts.env_fingerprint(STAND_IN) != before


def test_unreliable_expert_raises(tmp_path, monkeypatch):
    monkeypatch.setenv("COMPANION_CACHE", str(tmp_path))
    monkeypatch.setattr(experts, "PPO_KWARGS", TINY_PPO)
    monkeypatch.setattr(experts, "N_ENVS", 1)
    weak = dataclasses.replace(TINY, timesteps=(128, 128), eval_episodes=5, min_finish_rate=1.0)
    with pytest.raises(experts.ExpertUnreliable, match="U=0"):
        experts.load_experts(budget=weak, env_id=STAND_IN)


def _uniform(obs):
    return np.full((len(obs), 5), 0.2)


def test_simulate_does_not_depend_on_batching():
    a = simulate(_uniform, STAND_IN, 30, seed=2, n_envs=1, keep=True)
    b = simulate(_uniform, STAND_IN, 30, seed=2, n_envs=7, keep=True)
    np.testing.assert_array_equal(a.returns, b.returns)
    assert all(np.array_equal(x, y) for x, y in zip(a.actions, b.actions))
    c = simulate(_uniform, STAND_IN, 30, seed=3)
    assert not np.array_equal(a.returns, c.returns)


def test_simulate_forces_or_draws_the_context():
    forced = simulate(_uniform, STAND_IN, 50, seed=0, context=1)
    assert np.all(forced.contexts == 1)
    drawn = simulate(_uniform, STAND_IN, 2000, seed=0)
    # P(U = 0) = 0.7: 2000 draws put the share within 4 standard errors (0.041)
    assert abs(np.mean(drawn.contexts == 0) - racing.P_STRAIGHT) < 0.041


def test_code_digest_ignores_docstrings_and_comments_only():
    src = 'def f(x):\n    """Double x."""\n    return 2 * x  # twice\n'
    same = 'def f(x):\n    """Twice x, reworded."""\n    return 2 * x\n'
    other = 'def f(x):\n    """Double x."""\n    return 3 * x\n'
    assert artifacts.code_digest(src) == artifacts.code_digest(same)
    assert artifacts.code_digest(src) != artifacts.code_digest(other)


def test_bad_budgets_are_named():
    with pytest.raises(ValueError, match="min_finish_rate=1.5"):
        dataclasses.replace(TINY, min_finish_rate=1.5)
    with pytest.raises(ValueError, match="timesteps="):
        dataclasses.replace(TINY, timesteps=(0, 10))
    with pytest.raises(ValueError, match="n_episodes=1"):
        dataclasses.replace(TINY, n_episodes=1)
    with pytest.raises(ValueError, match="n_eval_episodes=0"):
        dataclasses.replace(TINY_BASIS, n_eval_episodes=0)


def test_a_cautious_expert_must_finish_the_other_track():
    rep = {"finish_rate": 1.0, "threshold": 0.95, "other_finish_rate": 0.68, "cautious": True}
    assert not experts._acceptable(rep)                         # learnt its own track by heart
    assert experts._acceptable({**rep, "other_finish_rate": 0.97})
    assert experts._acceptable({**rep, "cautious": False})      # the aggressive expert may crash elsewhere
    assert not experts._acceptable({**rep, "finish_rate": 0.9, "cautious": False})
    with pytest.raises(ValueError, match="cautious"):
        dataclasses.replace(experts.BUDGETS["ci"], cautious=(True,))
