"""Tests of the transfer machinery (companion.racing.transfer, companion.racing.finetune) on stand-ins.

The stand-ins are small and fast: a gymnasium environment with Discrete(5) actions and a
hidden context, and arms that are SB3 ActorCriticPolicy networks biased toward the
action that is right in one context. None of the real racing pieces is needed.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from companion.racing import replay, results, transfer
from companion.pipeline import profiles
from companion.book.formatting import interval
from companion.book.tables import transfer as transfer_tables
from companion.racing.finetune import Finetune, OnlineLearner, make_model
from companion.racing.rollout import Evaluator, sample
from companion.ucb import CausalUCB
from standins import synthetic_result, KWARGS, StandInEnv, stand_in_env, stand_in_policy, stand_in_setup  # noqa: F401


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
    ev = Evaluator((0.7, 0.3), 4, 0.99, make_env=stand_in_env)
    policy = make_model(env, KWARGS, sd, 1e-4, 0).policy
    assert ev.returns(policy).shape == (2, 4)
    assert ev(policy) == ev(policy)
    # the arm that favours action 1 finishes in context 0 and not in context 1
    per_context = ev.returns(policy).mean(axis=1)
    assert per_context[0] > 0.5 > per_context[1]
    with pytest.raises(ValueError, match="probability vector"):
        Evaluator((0.7, 0.7), 4, 0.99, make_env=stand_in_env)


def test_evaluator_recalls_a_policy_that_acts_alike_and_drives_a_changed_one():
    env = stand_in_env()
    policy = make_model(env, KWARGS, stand_in_policy(1, 0), 1e-4, 0).policy
    ev = Evaluator((0.7, 0.3), 4, 0.99, make_env=stand_in_env)
    first = ev.returns(policy)
    first[:] = 99.0                                   # the caller's copy, not the evaluator's
    fresh = Evaluator((0.7, 0.3), 4, 0.99, make_env=stand_in_env).returns(policy)
    assert np.array_equal(ev.returns(policy), fresh) and ev.driven == 1
    with torch.no_grad():                             # the critic does not act: recalled
        policy.value_net.bias.add_(1.0)
    assert np.array_equal(ev.returns(policy), fresh) and ev.driven == 1
    with torch.no_grad():                             # the actor changed: driven again
        policy.action_net.bias.copy_(torch.tensor([0.0, -5.0, 5.0, 0.0, 0.0]))
    changed = ev.returns(policy)
    assert ev.driven == 2 and not np.array_equal(changed, fresh)
    assert np.array_equal(changed, Evaluator((0.7, 0.3), 4, 0.99, make_env=stand_in_env).returns(policy))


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
    arms, bandit = transfer.method_arms(setup, "causal_ucb", env, trial=0)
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


def test_common_random_numbers_across_methods():
    """Arm k learns from the same random stream under every method: with caps that never
    bind, Algorithm 1 and plain UCB make the same choices and get the same returns."""
    setup = stand_in_setup(episodes=12, eval_every=6, lower=(-10.0, -10.0), upper=(10.0, 10.0),
                           methods=("causal_ucb", "ucb"))
    out = transfer.run_trial(setup, 3)
    for k in ("arms", "returns", "contexts", "evals"):
        assert np.array_equal(out["causal_ucb"][k], out["ucb"][k]), k
    bandit, arms, di = transfer.trial_seeds(3, 2)
    assert transfer.trial_seeds(3, 2) == (bandit, arms, di) and len(set(arms) | {bandit, di}) == 4
    assert transfer.trial_seeds(4, 2) != (bandit, arms, di)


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


def test_trials_are_cached_and_parallel_matches_serial(empty_cache):
    setup = stand_in_setup(episodes=10, eval_every=5)
    serial = transfer.run_trials(setup, 2, profiles.Config("ci"))
    assert len(list(empty_cache.glob(f"{transfer.STAGE}-*"))) == 2
    for folder in empty_cache.glob(f"{transfer.STAGE}-*"):   # a damaged trial is rebuilt
        (folder / "trial.npz").write_bytes(b"junk")
        break
    again = transfer.run_trials(setup, 2, profiles.Config("ci", jobs=2))
    for s, p in zip(serial, again):
        assert np.array_equal(s["causal_ucb"]["returns"], p["causal_ucb"]["returns"])


def test_dask_local_cluster_matches_serial(empty_cache):
    distributed = pytest.importorskip("distributed")
    setup = stand_in_setup(episodes=10, eval_every=5)
    expected = transfer.run_trial(setup, 0)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        got = transfer.run_trials(setup, 2, profiles.Config("ci", scheduler=cluster.scheduler_address))
    assert np.array_equal(got[0]["ucb"]["returns"], expected["ucb"]["returns"])
    assert len(list(empty_cache.glob(f"{transfer.STAGE}-*"))) == 2


def test_bad_inputs_are_named():
    setup = stand_in_setup()
    with pytest.raises(ValueError, match="method='nope'"):
        transfer.method_arms(setup, "nope", stand_in_env(), 0)
    with pytest.raises(ValueError, match="jobs=0"):
        transfer.run_trials(setup, 1, profiles.Config("ci", jobs=0))


def test_smooth_settling_episode_and_ci():
    r = np.array([[1.0, 3.0, 5.0, 7.0]])
    assert np.allclose(results.smooth(r, 2), [[1.0, 2.0, 4.0, 6.0]])
    at = np.array([10, 20, 30, 40, 50])
    assert results.settling_episode(np.array([0.0, 0.5, 0.9, 0.98, 1.0]), at) == 40
    assert results.settling_episode(np.ones(5), at) == 10
    assert results.reach(np.array([0.0, 0.5, 0.9, 0.98, 1.0]), at, 0.9) == 30
    assert results.reach(np.zeros(5), at, 0.9) == 60  # never: E + M
    m, lo, hi = results.mean_ci([1.0, 2.0, 3.0])
    assert m == 2.0 and np.isclose(hi - m, 4.302652729911275 / np.sqrt(3))  # t_{0.975, 2} * sd / sqrt(n)


def test_claims_come_in_two_lists_each_its_own_holm_family():
    """The paper's claims and the book's own tests are adjusted apart: each list's Holm p
    are those of that list alone, so adding a test of ours cannot weaken a paper's claim."""
    from companion import paper, stats

    res = synthetic_result()
    lists = res.claim_lists()
    assert tuple(lists) == results.FAMILIES
    assert {c.name for c in lists[results.PAPER]} == set(paper.PAPER_CLAIMS)
    for claims in lists.values():
        tested = [c for c in claims if np.isfinite(c.p_value)]
        assert np.allclose([c.holm_p for c in tested], stats.holm([c.p_value for c in tested]))
    together = stats.adjust([c for cs in lists.values() for c in cs])   # what one family would give
    assert any(a.holm_p < b.holm_p for a, b in zip(res.claim_list(), together) if np.isfinite(a.p_value))
    assert [c.name for c in res.claim_list()] == [c.name for cs in lists.values() for c in cs]


def test_result_table_claims_and_json():
    res = synthetic_result()
    table = res.table()
    assert np.isnan(table.loc["direct_imitation", "share on worse arm"])
    assert table.loc["causal_ucb", "share on worse arm"] == 0
    assert table.loc["ucb", "share on worse arm"] > 0.05
    verdicts = {c.name: c.verdict for c in res.claim_list()}
    for name in ("worse_arm_vs_ucb", "final_vs_di",
                 "spread_vs_ucb", "gain_over_start",
                 "found_vs_di"):   # DI never gets there
        assert verdicts[name] == "holds", name
    assert verdicts["half_gap"] == "holds"   # 0.4 + 0.1 reaches the line 0.5 (the oracle stands in)
    assert res.halfway == 0.45 and np.isclose(res.found_level, 0.35)
    assert set(res.halves_agree()) == set(verdicts)
    ctx = res.by_context()
    assert list(ctx.index) == ["mu_0 at start", "mu_1 at start", "pi_DI at start",
                               "causal_ucb at end", "ucb at end", "direct_imitation at end"]
    assert np.isclose(ctx.loc["ucb at end", "U=1"], res.runs["ucb"]["evals"][:, -1].mean() - 0.2)
    doc = json.loads(json.dumps(res.to_json()))
    assert doc["best_arm"] == 1 and len(doc["methods"]["ucb"]["arms"]) == 10
    assert len(doc["methods"]["direct_imitation"]["returns"][0]) == 40
    schema = {"name", "estimate", "lo", "hi", "verdict", "trials", "holm_p"}
    assert all(schema <= set(c) and c["verdict"] in ("holds", "refuted", "not established") for c in doc["claims"])
    assert {c["name"] for c in doc["claims"]} == set(verdicts)


def test_sensitivity_on_frozen_arms_prefers_causal_ties():
    # arm 1 is better in both contexts; the caps are equal and below every index
    pools = np.array([[[0.3, 0.1, 0.2], [-0.5, -0.6, -0.4]], [[0.4, 0.5, 0.3], [0.2, 0.1, 0.3]]])
    setup = stand_in_setup(episodes=60, lower=(-1.0, -1.0), upper=(0.1, 0.1))
    sens = replay.sensitivity(setup, pools, trials=6, best_arm=1, ties=("mean",), scales=(1.0,))
    share = dict(zip(sens["method"], sens["share"]))
    assert share["causal_ucb"] < share["ucb"]
    arm = replay.PoolArm(pools[0], 0)
    assert arm.run_episode(None, 4, 1).value == pools[0, 1, 4 % 3] and arm.observe(None) is None


def test_numpy_actor_matches_sb3():
    from companion.racing.rollout import action_probs, actor

    policy = make_model(stand_in_env(), KWARGS, stand_in_policy(3, 0), 1e-4, 0).policy
    obs = np.random.default_rng(0).uniform(-1, 1, (7, 4)).astype(np.float32)
    assert np.allclose(actor(policy)(obs), action_probs(policy, obs), atol=1e-6)


def test_cache_key_follows_scheme_weights_and_settings():
    a = stand_in_setup()
    assert a.params() == stand_in_setup().params()
    assert a.params() != stand_in_setup(scheme=Finetune(lr=2e-4, update_every=2, replay=4)).params()
    assert a.params() != stand_in_setup(tie="random").params()
    assert a.params() != stand_in_setup(policies=(stand_in_policy(1, 0), stand_in_policy(2, 9))).params()
    assert {"companion.racing.transfer", "companion.ucb", "companion.bounds", "companion.racing.finetune"} <= set(a.params()["code"])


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
    assert "half_gap" not in {c.name for c in res.claim_list()}   # untestable


def test_transfer_frame_keeps_every_statistic():
    table = synthetic_result().table()
    c = transfer_tables.transfer_frame(table)
    stats = [col for col in table.columns if not col.endswith((" lo", " hi"))]
    assert len(c.columns) == len(stats) and "spread across trials" in c.columns
    m, lo, hi = table.loc["ucb", ["final return", "final return lo", "final return hi"]]
    assert c.loc["UCB without bounds", "final value"] == interval(m, lo, hi)
    assert c.loc["direct imitation", "share of episodes on a worse arm"] == ""
