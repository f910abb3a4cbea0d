"""Tests of companion.bandit.model: Example 1's numbers, the model's algebra, sampling, validation."""

import numpy as np
import pytest

from companion.pipeline import profiles
from companion.bandit.model import (BUDGETS, BanditModel, FixedArm, budget, check_theorem1, example1,
                              random_model, run_policy, simulate_regret)
from companion.ucb import CausalUCB


def test_example1_matches_the_paper():
    m = example1()
    np.testing.assert_allclose(m.interventional_means(), [6.0, 6.5], rtol=0, atol=1e-12)
    np.testing.assert_allclose(m.observational_means(), [10.0, 3.7], rtol=0, atol=1e-12)
    np.testing.assert_allclose(m.direct_imitation(), [0.5, 0.5], rtol=0, atol=1e-12)
    values, table = m.observational_table()
    np.testing.assert_array_equal(values, [1, 3, 10, 11])
    np.testing.assert_allclose(table, [[0.05, 0, 0, 0.45], [0, 0.45, 0.05, 0]], atol=1e-12)
    assert m.expected_return() == pytest.approx(6.85, abs=1e-12)


def test_example1_assumption_and_counterfactuals():
    m = example1()
    # E[r(j) | expert chose k]: rows k, columns j
    np.testing.assert_allclose(m.counterfactual_means(), [[10.0, 9.3], [2.0, 3.7]], atol=1e-12)
    assert m.assumption_gap() == pytest.approx(-0.7, abs=1e-12)
    assert m.expert_optimal()
    sloppy = example1(accuracy=0.6)
    assert sloppy.assumption_gap() == pytest.approx(0.2, abs=1e-12)
    assert not sloppy.expert_optimal()


def test_model_algebra_on_random_models():
    for seed in range(50):
        m = random_model(seed)
        pa = m.direct_imitation()
        assert pa.sum() == pytest.approx(1.0)
        # law of total expectation: E[V] = sum_a P(a) E[r|a]; the table sums to 1
        assert np.nansum(pa * m.observational_means()) == pytest.approx(m.expected_return())
        assert m.observational_table()[1].sum() == pytest.approx(1.0)
        # E[r|do(j)] = sum_k P(k) E[r(j)|chose k]
        np.testing.assert_allclose(np.nansum(pa[:, None] * m.counterfactual_means(), axis=0),
                                   m.interventional_means(), atol=1e-12)


def test_frames_render_table1():
    rew, obs = example1().frames()
    assert rew.loc["a=1", "U=1"] == 10.0
    assert obs.loc["a=0", "r=11"] == pytest.approx(0.45)


def test_sampling_is_seeded_and_estimates_converge():
    m = example1()
    a1, r1 = m.sample_expert(50_000, seed=3)
    a2, r2 = m.sample_expert(50_000, seed=3)
    np.testing.assert_array_equal(a1, a2)
    np.testing.assert_array_equal(r1, r2)
    assert not np.array_equal(m.sample_expert(50_000, seed=4)[1], r1)
    se = m.observational_sd() / np.sqrt(50_000 * m.direct_imitation())
    est = np.array([r1[a1 == k].mean() for k in range(2)])
    assert np.all(np.abs(est - [10.0, 3.7]) < 4 * se)
    do = m.sample_do(50_000, seed=5)
    assert np.all(np.abs(do.mean(axis=0) - [6.0, 6.5]) < 4 * m.interventional_sd() / np.sqrt(50_000))


def test_noise_is_bounded_and_zero_mean():
    m = example1()
    a, r, u = m.sample_expert(20_000, seed=0, noise=1.0, keep_context=True)
    eps = r - m.rewards[u, a]
    assert eps.min() >= -1.0 and eps.max() <= 1.0
    assert abs(eps.mean()) < 4 * (1 / np.sqrt(3)) / np.sqrt(eps.size)
    assert m.observational_sd(noise=1.0)[0] == pytest.approx(np.sqrt(9 + 1 / 3))


def test_backdoor_adjustment_with_context_recovers_do():
    """With U kept, sum_u P(u) E[r|a,u] is E[r|do(a)]: what dropping U takes away."""
    m = example1()
    a, r, u = m.sample_expert(100_000, seed=1, keep_context=True)
    adj = [sum(np.mean(u == c) * r[(a == k) & (u == c)].mean() for c in range(2)) for k in range(2)]
    np.testing.assert_allclose(adj, [6.0, 6.5], atol=0.05)


@pytest.mark.parametrize("kwargs, match", [
    (dict(p_context=[0.5, 0.6], rewards=[[1, 2], [3, 4]], expert=[[1, 0], [0, 1]]), "p_context sums to 1.1"),
    (dict(p_context=[1.2, -0.2], rewards=[[1, 2], [3, 4]], expert=[[1, 0], [0, 1]]), r"p_context\[0\]=1.2"),
    (dict(p_context=[0.5, 0.5], rewards=[[1, 2]], expert=[[1, 0]]), r"rewards has shape \(1, 2\)"),
    (dict(p_context=[0.5, 0.5], rewards=[[1, 2], [3, 4]], expert=[[1, 0, 0], [0, 1, 0]]), "expert has shape"),
    (dict(p_context=[0.5, 0.5], rewards=[[1, np.nan], [3, 4]], expert=[[1, 0], [0, 1]]), r"rewards\[0, 1\]=nan"),
    (dict(p_context=[0.5, 0.5], rewards=[[1, 2], [3, 4]], expert=[[0.5, 0.4], [0, 1]]), r"expert sums to 0.9"),
    (dict(p_context=[], rewards=np.zeros((0, 2)), expert=np.zeros((0, 2))), "non-empty"),
])
def test_validation_names_the_bad_value(kwargs, match):
    with pytest.raises(ValueError, match=match):
        BanditModel(**kwargs)


def test_model_is_immutable():
    m = example1()
    with pytest.raises(ValueError):
        m.rewards[0, 0] = 5.0


def test_random_model_is_seeded_and_sized():
    m = random_model(7, n_contexts=3, n_arms=4)
    assert (m.n_contexts, m.n_arms) == (3, 4)
    np.testing.assert_array_equal(m.rewards, random_model(7, n_contexts=3, n_arms=4).rewards)
    with pytest.raises(ValueError, match="expert='bad'"):
        random_model(0, expert="bad")


def test_check_theorem1_counts():
    out = check_theorem1(200, seed=1)
    assert out["models"] == 200 and out["eq3_violations"] == 0
    assert out["eq4_violations_assumption"] == 0 and out["line1_prunes"] == 0
    assert 0 < out["assumption_holds"] < 200
    assert out["eq4_violations_no_assumption"] > 0  # eq. (3) does fail without its assumption


def test_simulate_regret_fixed_arm_and_determinism():
    m = example1()
    R = simulate_regret(m, lambda s: FixedArm(0), horizon=100, seeds=range(3))
    np.testing.assert_allclose(R, np.tile(0.5 * np.arange(1, 101), (3, 1)))
    make = lambda s: CausalUCB(2, seed=s, scale=100.0, tie="random")  # noqa: E731
    np.testing.assert_array_equal(simulate_regret(m, make, 300, range(4), noise=1.0),
                                  simulate_regret(m, make, 300, range(4), noise=1.0))
    arms, trace = run_policy(m, CausalUCB(2, upper=[6.85, 6.85]), 50, seed=0, trace=True)
    assert trace["index"].shape == (50, 2) and np.isinf(trace["index"][0]).all()
    assert np.all(trace["capped_index"][2:] <= 6.85)


def test_budgets_for_both_profiles():
    assert set(BUDGETS) == {"ci", "full"}
    assert budget(profiles.Config("full")).seeds >= 100 and budget(profiles.Config("full")).horizon >= 10_000
    assert budget(profiles.Config("ci")).random_models >= 1_000
