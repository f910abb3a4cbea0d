"""Tests of the transfer machinery (companion.transfer, companion.finetune) on stand-ins.

The stand-ins are small and fast: a gymnasium environment with Discrete(5) actions and a
hidden context, and arms that are SB3 ActorCriticPolicy networks biased toward the
action that is right in one context. None of the real racing pieces is needed.
"""

from __future__ import annotations

import json
import sys

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces
from stable_baselines3 import PPO

from companion import transfer
from companion.finetune import Evaluator, Finetune, OnlineLearner, make_model, sample
from companion.ucb import CausalUCB

cloudpickle.register_pickle_by_value(sys.modules[__name__])  # stand-ins travel to workers


class StandInEnv(gym.Env):
    """Five cells to the finish; in context u the action u + 1 advances, others bump a wall."""

    observation_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
    action_space = spaces.Discrete(5)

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


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("COMPANION_CACHE", str(tmp_path))
    return tmp_path


def test_sample_follows_probabilities():
    rng = np.random.default_rng(0)
    p = np.tile([0.1, 0.0, 0.6, 0.3, 0.0], (20_000, 1))
    counts = np.bincount(sample(p, rng), minlength=5) / 20_000
    assert np.allclose(counts, p[0], atol=0.02)
    assert counts[1] == counts[4] == 0


def test_finetune_rejects_bad_settings():
    with pytest.raises(ValueError, match="lr=0"):
        Finetune(lr=0)
    with pytest.raises(ValueError, match="replay=2 must be >= update_every=4"):
        Finetune(replay=2, update_every=4)


def test_episode_and_evaluation_are_seeded():
    env = stand_in_env()
    sd = stand_in_policy(1, 0)
    runs = [OnlineLearner(make_model(env, KWARGS, sd, 1e-4, 0), None, 0.99, seed=5).run_episode(env, 3, 0)
            for _ in range(2)]
    assert np.array_equal(runs[0].actions, runs[1].actions) and runs[0].value == runs[1].value
    assert runs[0].context == 0 and len(runs[0].obs) == len(runs[0].rewards)
    ev = Evaluator(stand_in_env, (0.7, 0.3), 4, 0.99)
    policy = make_model(env, KWARGS, sd, 1e-4, 0).policy
    assert ev.returns(policy).shape == (2, 4)
    assert ev(policy) == ev(policy)
    # the arm that favours action 1 finishes in context 0 and not in context 1
    per_context = ev.returns(policy).mean(axis=1)
    assert per_context[0] > 0.5 > per_context[1]
    with pytest.raises(ValueError, match="probability vector"):
        Evaluator(stand_in_env, (0.7, 0.7), 4, 0.99)


def test_update_changes_policy_and_frozen_arm_does_not():
    env = stand_in_env()
    sd = stand_in_policy(0, 0)
    learner = OnlineLearner(make_model(env, KWARGS, sd, 1e-3, 0),
                            Finetune(lr=1e-3, update_every=2, replay=2, minibatch=16, target_kl=None), 0.99, 0)
    frozen = OnlineLearner(make_model(env, KWARGS, sd, 1e-3, 0), None, 0.99, 0)
    for seed in range(4):
        for arm in (learner, frozen):
            arm.observe(arm.run_episode(env, seed, 0))
    assert learner.updates == 2 and frozen.updates == 0
    after = learner.policy.state_dict()
    assert any(not torch.equal(after[k], sd[k]) for k in sd)
    assert all(torch.equal(frozen.policy.state_dict()[k], sd[k]) for k in sd)


def test_critic_warmup_leaves_actor_alone():
    env = stand_in_env()
    sd = stand_in_policy(0, 0)
    learner = OnlineLearner(make_model(env, KWARGS, sd, 1e-3, 0),
                            Finetune(lr=1e-3, update_every=1, replay=1, critic_warmup=3), 0.99, 0)
    for seed in range(3):
        learner.observe(learner.run_episode(env, seed, 0))
    after = learner.policy.state_dict()
    assert all(torch.equal(after[k], sd[k]) for k in sd if k.startswith("action_net"))
    assert not torch.equal(after["value_net.weight"], sd["value_net.weight"])


def test_algorithm1_loop_records_every_episode():
    setup = stand_in_setup()
    env = stand_in_env()
    arms, bandit = transfer.method_arms(setup, "causal_ucb", env, seed=0)
    episodes = transfer.schedule(0, setup.episodes, setup.p_context)
    out = transfer.algorithm1(arms, bandit, env, episodes, lambda p: 0.5, setup.eval_every)
    assert np.all(out["evals"] == 0.5)
    assert list(out["arms"][:2]) == [0, 1]  # line 2: every arm once
    assert out["returns"].shape == (24,) and out["evals"].shape == (3,)
    assert np.array_equal(out["contexts"], [u for _, u in episodes])
    assert sum(a.episodes for a in arms) == 24 and bandit.counts.sum() == 24


def test_output_arm_is_most_pulled_then_best_mean():
    b = CausalUCB(3)
    for k, v in [(0, 0.1), (1, 0.5), (2, 0.2), (1, 0.4), (2, 0.9)]:
        b.update(k, v)
    assert transfer.output_arm(b) == 2  # counts (1, 2, 2): tie broken by the higher mean


def test_trial_is_reproducible_and_methods_share_contexts():
    setup = stand_in_setup(episodes=12, eval_every=6)
    a, b = transfer.run_trial(setup, 1), transfer.run_trial(setup, 1)
    for m in transfer.METHODS:
        for k in set(a[m]) - {"seconds"}:  # everything but the wall-clock
            assert np.array_equal(a[m][k], b[m][k]), (m, k)
    assert np.array_equal(a["ucb"]["contexts"], a["direct_imitation"]["contexts"])
    assert not np.array_equal(a["ucb"]["contexts"], transfer.run_trial(setup, 2)["ucb"]["contexts"])
    assert set(a["direct_imitation"]["arms"]) == {0}
    by_context = a["causal_ucb"]["evals_by_context"]   # (checkpoints, contexts), weighted by P(U)
    assert by_context.shape == (2, 2) and np.allclose(by_context @ [0.7, 0.3], a["causal_ucb"]["evals"])


def test_trials_are_cached_and_parallel_matches_serial(cache):
    setup = stand_in_setup(episodes=10, eval_every=5)
    serial = transfer.run_trials(setup, 2, jobs=1, progress=False)
    assert len(list(cache.glob(f"{transfer.STAGE}-*"))) == 2
    for folder in cache.glob(f"{transfer.STAGE}-*"):   # a damaged trial is rebuilt
        (folder / "trial.npz").write_bytes(b"junk")
        break
    again = transfer.run_trials(setup, 2, jobs=2, progress=False)
    for s, p in zip(serial, again):
        assert np.array_equal(s["causal_ucb"]["returns"], p["causal_ucb"]["returns"])


def test_dask_local_cluster_matches_serial(cache):
    distributed = pytest.importorskip("distributed")
    setup = stand_in_setup(episodes=10, eval_every=5)
    expected = transfer.run_trial(setup, 0)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        got = transfer.run_trials(setup, 2, scheduler=cluster.scheduler_address, progress=False)
    assert np.array_equal(got[0]["ucb"]["returns"], expected["ucb"]["returns"])
    assert len(list(cache.glob(f"{transfer.STAGE}-*"))) == 2


def test_bad_inputs_are_named():
    setup = stand_in_setup()
    with pytest.raises(ValueError, match="method='nope'"):
        transfer.method_arms(setup, "nope", stand_in_env(), 0)
    with pytest.raises(ValueError, match="jobs=0"):
        transfer.run_trials(setup, 1, jobs=0)


def test_smooth_settle_and_ci():
    r = np.array([[1.0, 3.0, 5.0, 7.0]])
    assert np.allclose(transfer.smooth(r, 2), [[1.0, 2.0, 4.0, 6.0]])
    at = np.array([10, 20, 30, 40, 50])
    assert transfer.settle(np.array([0.0, 0.5, 0.9, 0.98, 1.0]), at) == 40
    assert transfer.settle(np.ones(5), at) == 10
    assert transfer.reach(np.array([0.0, 0.5, 0.9, 0.98, 1.0]), at, 0.9) == 30
    assert transfer.reach(np.zeros(5), at, 0.9) == 60  # never: E + M
    m, lo, hi = transfer.mean_ci([1.0, 2.0, 3.0])
    assert m == 2.0 and np.isclose(hi - m, 4.302652729911275 / np.sqrt(3))  # t_{0.975, 2} * sd / sqrt(n)


def synthetic_result(n=10, E=40, seed=0) -> transfer.TransferResult:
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
    return transfer.TransferResult("ci", runs, np.array([10, 20, 30, 40]), 0.5, np.array([0.0, 0.4]), -0.1,
                                   np.array([[0.1, -0.2], [0.5, 0.2], [0.0, -0.3]]))


def test_result_table_claims_and_json():
    res = synthetic_result()
    table = res.table()
    assert np.isnan(table.loc["direct_imitation", "share on worse arm"])
    assert table.loc["causal_ucb", "share on worse arm"] == 0
    assert table.loc["ucb", "share on worse arm"] > 0.05
    claims = res.claims()["holds"]
    assert claims["fewer episodes on the worse arm than ucb"] and claims["beats direct imitation"]
    assert claims["less variance than ucb"] and claims["improves on the best basis policy"]
    assert claims["closes half the gap to the oracle"]   # 0.4 + 0.1 reaches the oracle's 0.5
    assert res.halfway == 0.45 and np.isclose(res.found_level, 0.35)
    assert claims["fewer episodes than direct_imitation"]  # DI never gets there
    ctx = res.by_context()
    assert list(ctx.index) == ["mu_0 at start", "mu_1 at start", "pi_DI at start",
                               "causal_ucb at end", "ucb at end", "direct_imitation at end"]
    assert np.isclose(ctx.loc["ucb at end", "U=1"], res.runs["ucb"]["evals"][:, -1].mean() - 0.2)
    doc = json.loads(json.dumps(res.to_json()))
    assert doc["best_arm"] == 1 and len(doc["methods"]["ucb"]["arms"]) == 10
    assert len(doc["methods"]["direct_imitation"]["returns"][0]) == 40


def test_sensitivity_on_frozen_arms_prefers_causal_ties():
    # arm 1 is better in both contexts; the caps are equal and below every index
    pools = np.array([[[0.3, 0.1, 0.2], [-0.5, -0.6, -0.4]], [[0.4, 0.5, 0.3], [0.2, 0.1, 0.3]]])
    setup = stand_in_setup(episodes=60, lower=(-1.0, -1.0), upper=(0.1, 0.1))
    sens = transfer.sensitivity(setup, pools, trials=6, best_arm=1, ties=("mean",), scales=(1.0,))
    share = dict(zip(sens["method"], sens["share"]))
    assert share["causal_ucb"] < share["ucb"]
    arm = transfer.PoolArm(pools[0], 0)
    assert arm.run_episode(None, 4, 1).value == pools[0, 1, 4 % 3] and arm.observe(None) is None


def test_numpy_actor_matches_sb3():
    from companion.finetune import action_probs, actor

    policy = make_model(stand_in_env(), KWARGS, stand_in_policy(3, 0), 1e-4, 0).policy
    obs = np.random.default_rng(0).uniform(-1, 1, (7, 4)).astype(np.float32)
    assert np.allclose(actor(policy)(obs), action_probs(policy, obs), atol=1e-6)


def test_cache_key_follows_scheme_weights_and_settings():
    a = stand_in_setup()
    assert a.params() == stand_in_setup().params()
    assert a.params() != stand_in_setup(scheme=Finetune(lr=2e-4, update_every=2, replay=4)).params()
    assert a.params() != stand_in_setup(tie="random").params()
    assert a.params() != stand_in_setup(policies=(stand_in_policy(1, 0), stand_in_policy(2, 9))).params()
    assert len(a.params()["code"]) == 16


def test_tie_share_replays_the_bandit():
    setup = stand_in_setup(lower=(-1.0, -1.0), upper=(0.1, 0.1))
    run = {"arms": np.array([[0, 1, 1, 1, 1]]), "returns": np.array([[0.0, 0.5, 0.5, 0.5, 0.5]])}
    # three choices after line 2: at i = 1, f(1) = log 1 = 0 leaves arm 0's index at 0 < cap 0.1;
    # at i = 2, 3 both indices (0 + bonus, 0.5 + bonus) exceed the cap: ties
    assert np.allclose(transfer.tie_share(run, setup), [2 / 3])
    assert np.allclose(transfer.tie_share(run, setup, bounded=False), [0.0])


def test_closure_is_undefined_when_the_oracle_is_no_better():
    res = synthetic_result()
    res.oracle_value = 0.3          # below the best basis policy's 0.4: no room to close
    assert res.gap < 0 and np.isnan(res.per_trial("causal_ucb")["closure"]).all()
    assert not res.claims().loc["closes half the gap to the oracle", "holds"]


def test_compact_table_keeps_every_statistic():
    table = synthetic_result().table()
    c = transfer.compact(table)
    assert "final return lo" not in c.columns and "spread" in c.columns
    m, lo, hi = table.loc["ucb", ["final return", "final return lo", "final return hi"]]
    assert c.loc["ucb", "final return"] == f"{m:.3f} [{lo:.3f}, {hi:.3f}]"
    assert c.loc["direct_imitation", "share on worse arm"] == ""
