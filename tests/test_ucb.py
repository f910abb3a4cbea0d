"""Tests of companion.ucb.CausalUCB (Algorithm 1)."""

import math

import numpy as np
import pytest

from companion.bandit.model import example1, run_policy
from companion.ucb import CausalUCB, inverse_explore, log_explore, pruned_arms


def reference_ucb1(values: np.ndarray, scale: float = 1.0) -> list[int]:
    """Plain UCB1 written out independently: pull each arm once, then argmax of
    mean + sqrt(2 scale log(i) / T_k), i = the paper's episode index, ties to the lowest index."""
    T, K = values.shape
    sums, counts, arms = np.zeros(K), np.zeros(K), []
    for t in range(T):
        if t < K:
            k = t
        else:
            i = t - K + 1
            k = int(np.argmax(sums / counts + np.sqrt(2 * scale * math.log(i) / counts)))
        sums[k] += values[t, k]
        counts[k] += 1
        arms.append(k)
    return arms


def drive(bandit: CausalUCB, values: np.ndarray) -> list[int]:
    arms = []
    for t in range(values.shape[0]):
        k = bandit.select()
        bandit.update(k, values[t, k])
        arms.append(k)
    return arms


def test_plain_ucb_matches_reference_and_no_bounds_case():
    values = np.random.default_rng(0).normal([0.2, 0.5, 0.4], 0.3, size=(600, 3))
    ref = reference_ucb1(values, scale=0.5)
    assert drive(CausalUCB(3, scale=0.5, tie="index"), values) == ref
    loose = CausalUCB(3, lower=[-10] * 3, upper=[10] * 3, scale=0.5, tie="index")
    assert drive(loose, values) == ref  # bounds that never bind change nothing


def test_line2_pulls_each_active_arm_once_in_order():
    b = CausalUCB(4, lower=[0, 0, 0, 0], upper=[1, 1, 1, 1])
    first = []
    for _ in range(4):
        k = b.select()
        first.append(k)
        b.update(k, 0.5)
    assert first == [0, 1, 2, 3]
    assert b.counts.tolist() == [1, 1, 1, 1] and b.episode == 1
    assert np.isnan(CausalUCB(2).means).all()


def test_line1_prunes_and_pruned_arm_is_never_pulled():
    b = CausalUCB(3, lower=[0.0, 0.6, 0.1], upper=[0.5, 0.9, 0.8])
    assert b.active == (1, 2)
    assert pruned_arms([0.0, 0.6, 0.1], [0.5, 0.9, 0.8]).tolist() == [True, False, False]
    values = np.tile([1.0, 0.0, 0.0], (200, 1))  # the pruned arm would pay best: still never pulled
    assert 0 not in drive(b, values)
    assert b.counts[0] == 0 and np.isnan(b.index()[0])
    with pytest.raises(ValueError, match="arm k=0 was pruned"):
        b.update(0, 1.0)


def test_cap_enters_the_index():
    b = CausalUCB(2, upper=[0.7, 0.9], scale=1.0)
    for k, v in ((0, 0.6), (1, 0.5)):
        b.update(k, v)
    b.update(0, 0.6)  # episode 1 done; the next selection is episode i = 2
    assert b.episode == 2
    H = b.index()
    np.testing.assert_allclose(H, [0.6 + math.sqrt(2 * math.log(2) / 2), 0.5 + math.sqrt(2 * math.log(2))])
    np.testing.assert_allclose(b.capped_index(), np.minimum(H, [0.7, 0.9]))
    assert b.select() == 1


def test_tie_rules():
    def tied(tie, seed=0):
        b = CausalUCB(3, upper=[1.0, 1.0, 1.0], tie=tie, seed=seed)
        for k, v in ((0, 0.2), (1, 0.8), (2, 0.8)):
            b.update(k, v)
        b.update(0, 0.2)
        assert len(set(b.capped_index())) == 1  # every arm capped at 1.0
        return b.select()

    assert tied("mean") == 1   # higher V_hat (arms 1, 2 tie at 0.8), then lower index
    assert tied("index") == 0
    picks = {tied("random", seed) for seed in range(30)}
    assert picks == {0, 1, 2}
    assert [tied("random", 5) for _ in range(3)] == [tied("random", 5)] * 3


def test_running_mean_and_paper_rule():
    b = CausalUCB(2)
    for k, v in ((0, 1.0), (1, 0.0), (0, 2.0), (0, 6.0)):
        b.update(k, v)
    assert b.means[0] == pytest.approx(3.0) and b.counts[0] == 3
    p = CausalUCB(2, mean_rule="paper")
    for k, v in ((0, 1.0), (1, 0.0), (0, 2.0), (0, 6.0)):
        p.update(k, v)
    # episode 1: 2/2 + 1/2 * 1 = 1.5; episode 2: 6/3 + 2/3 * 1.5 = 3.0
    assert p.means[0] == pytest.approx(3.0)
    q = CausalUCB(2, mean_rule="paper")
    for k, v in ((0, 4.0), (1, 0.0), (1, 0.0), (0, 0.0)):
        q.update(k, v)
    assert q.means[0] == pytest.approx(4.0 * 2 / 3)  # episode 2 weighs 1/3, not 1/2


def test_explore_functions_and_episode_index():
    assert log_explore(1) == 0.0 and inverse_explore(4) == 0.25
    seen = []
    b = CausalUCB(2, explore=lambda i: seen.append(i) or 0.0)
    for t in range(6):
        b.update(b.select(), 1.0)
    assert seen == [1, 2, 3, 4]
    bad = CausalUCB(1, explore=lambda i: -1.0)
    bad.update(0, 0.0)
    with pytest.raises(ValueError, match=r"explore\(1\)=-1.0 must be finite and >= 0"):
        bad.select()


def test_seeded_determinism():
    m = example1()
    runs = [run_policy(m, CausalUCB(2, upper=[6.85] * 2, seed=s, tie="random", scale=100.0),
                       500, seed=3, noise=1.0) for s in (7, 7, 8)]
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])


@pytest.mark.parametrize("kwargs, match", [
    (dict(n_arms=0), "n_arms=0 must be an integer >= 1"),
    (dict(n_arms=2.5), "n_arms=2.5"),
    (dict(n_arms=2, lower=[0, 0, 0]), r"lower has shape \(3,\), expected \(2,\)"),
    (dict(n_arms=2, upper=[1]), r"upper has shape \(1,\)"),
    (dict(n_arms=2, lower=[0, 2], upper=[1, 1]), r"lower\[1\]=2.0 > upper\[1\]=1.0"),
    (dict(n_arms=2, lower=[0, np.nan]), r"lower\[1\] is NaN"),
    (dict(n_arms=2, scale=0.0), "scale=0.0 must be"),
    (dict(n_arms=2, tie="first"), "tie='first'"),
    (dict(n_arms=2, mean_rule="avg"), "mean_rule='avg'"),
    (dict(n_arms=2, explore=3), "explore=3"),
])
def test_constructor_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CausalUCB(**kwargs)


@pytest.mark.parametrize("k, value, match", [
    (2, 1.0, r"arm k=2 is not an integer in 0..1"),
    (-1, 1.0, r"arm k=-1"),
    (0.5, 1.0, r"arm k=0.5"),
    (0, float("nan"), r"value=nan for arm 0 is not finite"),
    (1, float("inf"), r"value=inf"),
])
def test_update_validation(k, value, match):
    with pytest.raises(ValueError, match=match):
        CausalUCB(2).update(k, value)


def test_cap_binds_until():
    from companion.ucb import cap_binds_until

    i = cap_binds_until(0.407, 0.22)
    # the index value + sqrt(2 log i / i) crosses h between i - 1 and i
    assert 0.22 + np.sqrt(2 * np.log(i) / i) < 0.407 <= 0.22 + np.sqrt(2 * np.log(i - 1) / (i - 1))
    assert cap_binds_until(0.5, 0.6, horizon=5_000) == 5_000  # value above the cap: binds for good
    assert cap_binds_until(0.407, 0.22, scale=3) > i     # more exploration: the cap binds longer
    with pytest.raises(ValueError, match="scale=0"):
        cap_binds_until(0.4, 0.2, scale=0)
