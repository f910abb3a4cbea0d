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
from companion.pipeline import profiles
from companion.racing import experts
from companion.racing.rollout import simulate
from companion.racing import env as racing
from standins import GAMMA, STAND_IN, TINY, TINY_BASIS, TINY_PPO, StandIn, _folders

def test_the_expert_is_the_first_accepted_run(cache):
    bundle = experts.expert_bundle(profiles.Config("ci"), budget=TINY, env_id=STAND_IN)
    for u in (0, 1):
        j = bundle.chosen[u]
        assert bundle.accepted(u) and bundle.runs_needed(u) == j + 1
        assert not any(experts.accepted(r) for r in bundle.runs[u][:j])    # no earlier run passed
        assert [r["seed"] for r in bundle.runs[u]] == [TINY.seed + i for i in range(len(bundle.runs[u]))]
        np.testing.assert_array_equal(bundle.curves[u], bundle.run_curves[u][j])
        assert bundle.references[u] is None                                # the stand-in task has no reference


def test_without_an_accepted_run_the_best_is_used_and_said(tmp_path, monkeypatch):
    monkeypatch.setenv("COMPANION_CACHE", str(tmp_path))
    monkeypatch.setattr(experts, "PPO_KWARGS", TINY_PPO)
    monkeypatch.setattr(experts, "N_ENVS", 1)
    # a reference no run can come within the margin of: every run is trained, none accepted
    monkeypatch.setattr(experts, "track_references", lambda budget, env_id: {u: {"driver": "x", "mean_return": 9.0}
                                                                             for u in (0, 1)})
    bundle = experts.expert_bundle(profiles.Config("ci"), budget=TINY, env_id=STAND_IN)
    for u in (0, 1):
        assert len(bundle.runs[u]) == TINY.max_runs[u] and not bundle.accepted(u)
        best = max(bundle.runs[u], key=lambda r: (r["finish_rate"] >= r["threshold"], r["mean_return"]))
        assert bundle.report[u] == best


def test_the_acceptance_rule():
    rep = {"finish_rate": 0.97, "threshold": 0.95, "mean_return": 0.20, "reference": 0.24, "margin": 0.05}
    assert experts.accepted(rep)
    assert not experts.accepted({**rep, "mean_return": 0.18})       # too far below the track's reference
    assert not experts.accepted({**rep, "finish_rate": 0.9})        # does not finish reliably
    assert experts.accepted({**rep, "reference": None, "mean_return": -1.0})   # no reference: finishing decides
    with pytest.raises(ValueError, match="margin="):
        dataclasses.replace(TINY, margin=-0.1)
    with pytest.raises(ValueError, match="max_runs="):
        dataclasses.replace(TINY, max_runs=(1, 0))


def test_dataset_has_no_context_field(cache):
    data = experts.load_dataset(profiles.Config("ci"), budget=TINY, env_id=STAND_IN)
    names = {f.name for f in dataclasses.fields(data)}
    assert names == {"observations", "actions", "rewards", "returns", "gamma"}
    assert not any("context" in n or n == "u" for n in names)
    assert len(data) == TINY.n_episodes
    z = np.load(cache / _folders(cache, "dataset")[0] / "dataset.npz")
    assert not any("context" in k for k in z.files)            # nor does the file the learner reads
    hidden = experts.load_hidden_contexts(profiles.Config("ci"), budget=TINY, env_id=STAND_IN)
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
    more = experts.load_dataset(profiles.Config("ci"), budget=dataclasses.replace(TINY, n_episodes=50), env_id=STAND_IN)
    assert len(more) == 50
    assert len(_folders(cache, "dataset")) == 2
    assert len(_folders(cache, "experts")) == 1      # the experts do not depend on n_episodes
    key = artifacts.artifact_key
    assert key(experts._params(TINY, STAND_IN)) != key(experts._params(dataclasses.replace(TINY, seed=4), STAND_IN))
    assert key(experts._params(TINY, STAND_IN)) != key(
        experts._params(dataclasses.replace(TINY, timesteps=(2048, 4096)), STAND_IN))


def test_damaged_file_is_rebuilt_not_used(cache):
    data = experts.load_dataset(profiles.Config("ci"), budget=TINY, env_id=STAND_IN)
    (folder,) = _folders(cache, "dataset")
    with open(cache / folder / "dataset.npz", "r+b") as f:
        f.seek(100)
        f.write(b"\x00garbage\x00")
    again = experts.load_dataset(profiles.Config("ci"), budget=TINY, env_id=STAND_IN)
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
        experts.load_experts(profiles.Config("ci"), budget=weak, env_id=STAND_IN)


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


def test_the_racing_tracks_references_are_the_scripted_drivers():
    b = dataclasses.replace(experts.BUDGETS["ci"], eval_episodes=12)
    refs = experts.track_references(b)
    assert refs[0]["driver"] == "straight_driver" and refs[1]["driver"].startswith("wall_follower(")
    # full speed ahead finishes the straight track fast; the curved track costs more steps
    assert refs[0]["mean_return"] > refs[1]["mean_return"] > 0
