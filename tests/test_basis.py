"""Basis policies and the Table 2 analogue (companion.racing.basis), on the stand-in environment
of test_experts.py and on synthetic trajectories."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import torch

from companion.racing import basis, experts, table2
from companion.pipeline import profiles
from companion.racing.experts import ExpertDataset
from standins import GAMMA, STAND_IN, TINY, TINY_BASIS, _folders


def _synthetic(n0: int, n1: int, seed: int = 0) -> ExpertDataset:
    """Two kinds of 4-D trajectories, ``n0`` of kind A and ``n1`` of kind B: B's are longer,
    drift down in x0 where A's drift up and sit lower in x1, x2 (as the curved track's
    heading and sensors differ from the straight one's); x3 is noise in both."""
    rng = np.random.default_rng(seed)
    obs, act, rew = [], [], []
    for kind in [0] * n0 + [1] * n1:
        t = int(rng.integers(8, 12)) + 6 * kind
        o = rng.normal(0, 0.1, (t, 4)).astype(np.float32)
        o[:, 0] += np.linspace(0, 1, t) * (1 if kind == 0 else -1)
        o[:, 1:3] -= 0.5 * kind
        obs.append(o)
        act.append(np.where(o[:, 0] > 0, 1, 3).astype(np.int64))
        rew.append(np.full(t, -0.003))
    rets = np.array([np.sum(r * GAMMA ** np.arange(len(r))) for r in rew])
    return ExpertDataset(tuple(obs), tuple(act), tuple(rew), rets, GAMMA)


def test_features_have_one_row_per_trajectory():
    data = _synthetic(7, 3)
    x, names = basis.trajectory_features(data)
    assert x.shape == (10, 5 * 4 + 1) and len(names) == x.shape[1]
    assert x[0, names.index("log length")] == pytest.approx(np.log(len(data.actions[0])))
    assert x[0, names.index("mean[0]")] == pytest.approx(data.observations[0][:, 0].mean())


def test_n_components_and_choose_k():
    assert basis.n_components([0.6, 0.25, 0.1, 0.05]) == 3          # 0.95 >= 0.9
    assert basis.n_components([0.6, 0.3, 0.1], kept=0.9) == 2      # exactly 0.9 counts
    assert basis.n_components([0.5, 0.5], kept=1.0) == 2
    with pytest.raises(ValueError, match="kept=0"):
        basis.n_components([1.0], kept=0)
    assert basis.choose_k({2: 0.6, 3: 0.4, 4: 0.6}) == 2               # a tie goes to the smaller K
    assert basis.choose_k({2: 0.3, 3: 0.5}) == 3
    assert basis.choose_k({2: 0.675, 3: 0.676, 4: 0.38}) == 2   # a hundredth apart: the smaller K
    assert basis.choose_k({2: 0.60, 3: 0.65}) == 3              # clearly better: the larger K
    with pytest.raises(ValueError, match="silhouette"):
        basis.choose_k({})
    assert basis.eigengap_k([0.6, 0.1, 0.08, 0.07]) == 2
    assert basis.eigengap_k([0.4, 0.35, 0.05, 0.04]) == 3


def test_clusters_ordered_by_size_and_found():
    data = _synthetic(35, 15, seed=1)
    c = basis.cluster_trajectories(data, seed=0)
    assert c.k == 2
    truth = np.array([0] * 35 + [1] * 15)
    np.testing.assert_array_equal(c.labels, truth)     # arm 0 = the larger cluster
    flipped = _synthetic(15, 35, seed=1)
    assert basis.cluster_trajectories(flipped, seed=0).labels[0] == 1


def test_returns_to_go():
    r = np.array([-0.003, -0.08, 1.0])
    g = basis.returns_to_go(r, 0.9)
    assert g[0] == pytest.approx(-0.003 - 0.9 * 0.08 + 0.81)
    assert g[-1] == pytest.approx(1.0)


def test_behaviour_clone_fits_and_is_seeded():
    data = _synthetic(30, 10, seed=2)
    ids = np.arange(len(data))
    kw = dict(epochs=40, seed=3, env_id=STAND_IN)
    pol, acc_test, acc_train = basis.behaviour_clone(data, ids, **kw)
    assert acc_test > 0.9 and acc_train > 0.9
    again, *_ = basis.behaviour_clone(data, ids, **kw)
    a, b = pol.state_dict(), again.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    # the critic is warmed on the returns-to-go
    o = torch.as_tensor(data.observations[0])
    g = basis.returns_to_go(data.rewards[0], GAMMA)
    assert np.abs(pol.predict_values(o).detach().numpy().ravel() - g).mean() < 0.05


def test_the_learner_never_reads_the_hidden_context(cache, monkeypatch):
    """The basis stage rebuilt with every way to U closed (the hidden-context file and its
    loader both raise) succeeds and gives the same clusters and the same policies."""
    kw = dict(expert_budget=TINY, budget=TINY_BASIS, env_id=STAND_IN)
    before = basis.load_basis(profiles.Config("ci"), **kw)
    for folder in _folders(cache, "basis"):
        shutil.rmtree(cache / folder)
    real_load = np.load

    def guarded(file, *args, **kwargs):
        if "hidden" in str(file):
            raise AssertionError(f"the learner read {file}")
        return real_load(file, *args, **kwargs)

    def refuse(*args, **kwargs):
        raise AssertionError("the learner asked for the hidden contexts")

    monkeypatch.setattr(np, "load", guarded)
    monkeypatch.setattr(experts, "load_hidden_contexts", refuse)
    after = basis.load_basis(profiles.Config("ci"), **kw)
    assert _folders(cache, "basis")                                   # it was rebuilt
    assert np.array_equal(before.labels, after.labels)
    for a, b in zip([*before.policies, before.direct_imitation], [*after.policies, after.direct_imitation]):
        assert all(torch.equal(x, y) for x, y in zip(a.state_dict().values(), b.state_dict().values()))
    # and the evaluation that may read U does: Table 2's agreement with the hidden context
    with pytest.raises(AssertionError, match="hidden"):
        table2.context_agreement(after.labels, "ci", budget=TINY, env_id=STAND_IN)


def test_table_json_schema(cache):
    t = table2.table2(profiles.Config("ci"), expert_budget=TINY, budget=TINY_BASIS, env_id=STAND_IN)
    js = t.to_json()
    assert {"profile", "gamma", "v_min", "v_max", "n_expert_episodes", "n_eval_episodes", "arms"} <= set(js)
    assert len(js["arms"]) == basis.load_basis(profiles.Config("ci"), expert_budget=TINY, budget=TINY_BASIS, env_id=STAND_IN).k
    for arm in js["arms"]:
        assert {"p", "empirical_mean", "true_value", "true_value_se", "lower", "upper",
                "context_agreement"} <= set(arm)
    json.dumps(js)
    assert js["n_expert_episodes"] == TINY.n_episodes and js["n_eval_episodes"] == TINY_BASIS.n_eval_episodes
    assert sum(a["p"] for a in js["arms"]) == pytest.approx(1.0)
    v_l, v_u = basis.return_range(STAND_IN)
    assert (js["v_min"], js["v_max"]) == (v_l, v_u) == (pytest.approx(-0.08 * (1 - GAMMA ** 30) / (1 - GAMMA)), 1.0)


def test_same_seed_same_table_on_a_rebuild(cache):
    first = table2.table2(profiles.Config("ci"), expert_budget=TINY, budget=TINY_BASIS, env_id=STAND_IN).to_json()
    for stage in ("dataset", "basis", "table2"):                  # rebuild all but the experts
        for f in _folders(cache, stage):
            shutil.rmtree(cache / f)
    second = table2.table2(profiles.Config("ci"), expert_budget=TINY, budget=TINY_BASIS, env_id=STAND_IN).to_json()
    assert first == second
    other = table2.table2(profiles.Config("ci"), expert_budget=TINY, budget=TINY_BASIS.__class__(
        **{**TINY_BASIS.__dict__, "seed": 2}), env_id=STAND_IN).to_json()
    assert other != first


def test_damaged_policy_file_is_rebuilt(cache):
    b = basis.load_basis(profiles.Config("ci"), expert_budget=TINY, budget=TINY_BASIS, env_id=STAND_IN)
    (folder,) = _folders(cache, "basis")
    (cache / folder / "mu_0.pt").write_bytes(b"not a policy")
    again = basis.load_basis(profiles.Config("ci"), expert_budget=TINY, budget=TINY_BASIS, env_id=STAND_IN)
    a, c = b.policies[0].state_dict(), again.policies[0].state_dict()
    assert all(torch.equal(a[k], c[k]) for k in a)
