"""Tests of companion.bounds: Theorem 1 on Example 1, property tests, input validation."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from companion.bandit.model import BanditModel, example1
from companion.bounds import (bounds_from_probabilities, causal_bounds, empirical_summary,
                              intersect_bounds, invert_lower_bounds)
from companion.ucb import pruned_arms


def test_example1_bounds():
    m = example1()
    lo2, hi2 = m.causal_bounds(1.0, 11.0, expert_optimal=False)
    np.testing.assert_allclose(lo2, [5.5, 2.35], atol=1e-12)
    np.testing.assert_allclose(hi2, [10.5, 7.35], atol=1e-12)
    lo3, hi3 = m.causal_bounds(1.0, 11.0, expert_optimal=True)
    np.testing.assert_allclose(lo3, lo2, atol=0)
    np.testing.assert_allclose(hi3, [6.85, 6.85], atol=1e-12)


def test_data_and_exact_forms_agree():
    arms = np.array([0, 0, 1, 1, 1, 0, 2])
    returns = np.array([1.0, 3.0, 2.0, 2.0, 5.0, 2.0, 4.0])
    p, mean = empirical_summary(arms, returns)
    np.testing.assert_allclose(p, [3 / 7, 3 / 7, 1 / 7])
    np.testing.assert_allclose(mean, [2.0, 3.0, 4.0])
    for opt in (False, True):
        a = causal_bounds(arms, returns, 0.0, 5.0, expert_optimal=opt)
        b = bounds_from_probabilities(p, mean, 0.0, 5.0, expert_optimal=opt)
        np.testing.assert_allclose(a, b, atol=1e-12)
    # eq. (2) by hand for arm 0: 2 * 3/7 + 4/7 * 0 and 2 * 3/7 + 4/7 * 5
    lo, hi = causal_bounds(arms, returns, 0.0, 5.0, expert_optimal=False)
    assert (lo[0], hi[0]) == pytest.approx((6 / 7, 26 / 7))
    assert causal_bounds(arms, returns, 0.0, 5.0)[1] == pytest.approx([19 / 7] * 3)


def test_arm_without_records():
    lo, hi = causal_bounds([0, 0, 1], [1.0, 2.0, 3.0], 0.0, 4.0, n_arms=3, expert_optimal=False)
    assert (lo[2], hi[2]) == (0.0, 4.0)
    lo, hi = causal_bounds([0, 0, 1], [1.0, 2.0, 3.0], 0.0, 4.0, n_arms=3, expert_optimal=True)
    assert (lo[2], hi[2]) == (0.0, pytest.approx(2.0))  # [V_l, E[V]]


@pytest.mark.parametrize("args, kwargs, match", [
    (([], [], 0, 1), {}, "non-empty"),
    (([0, 1], [0.5], 0, 1), {}, r"returns has shape \(1,\) but arms has 2"),
    (([0, 1], [0.5, np.nan], 0, 1), {}, r"returns\[1\]=nan is not finite"),
    (([0, 1], [0.5, 0.5], 2.0, 1.0), {}, r"v_min=2.0 must be <= v_max=1.0"),
    (([0, 1], [0.5, 0.5], np.nan, 1.0), {}, "must be finite"),
    (([0, 1, 1], [0.5, 1.5, 0.2], 0, 1), {}, r"returns\[1\]=1.5 lies outside \[v_min, v_max\]=\[0.0, 1.0\]"),
    (([0, 3], [0.5, 0.5], 0, 1), {"n_arms": 2}, r"arms\[1\]=3 is out of range 0..1"),
    (([0, -1], [0.5, 0.5], 0, 1), {}, r"arms\[1\]=-1 is out of range"),
    (([0, 0.5], [0.5, 0.5], 0, 1), {}, r"arms\[1\]=0.5 is not an integer"),
    ((["a", "b"], [0.5, 0.5], 0, 1), {}, "must be integers"),
    (([0, 1], [0.5, 0.5], 0, 1), {"n_arms": 0}, "n_arms=0 must be an integer >= 1"),
])
def test_causal_bounds_validation(args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        causal_bounds(*args, **kwargs)


def test_integral_float_arms_are_accepted():
    np.testing.assert_allclose(causal_bounds([0.0, 1.0], [0.2, 0.4], 0, 1),
                               causal_bounds([0, 1], [0.2, 0.4], 0, 1))


@pytest.mark.parametrize("p, mean, match", [
    ([0.5, 0.6], [1, 1], "p sums to 1.1"),
    ([1.5, -0.5], [1, 1], r"p\[0\]=1.5 is not a probability"),
    ([0.5, 0.5], [1, 9], r"empirical_mean\[1\]=9.0 lies outside"),
    ([0.5, 0.5], [1], "equal 1-D"),
])
def test_bounds_from_probabilities_validation(p, mean, match):
    with pytest.raises(ValueError, match=match):
        bounds_from_probabilities(p, mean, 0.0, 2.0)


def test_nan_mean_allowed_where_p_is_zero():
    lo, hi = bounds_from_probabilities([1.0, 0.0], [0.5, np.nan], 0.0, 1.0, expert_optimal=False)
    np.testing.assert_allclose([lo[1], hi[1]], [0.0, 1.0])


def test_intersect_bounds():
    lo, hi = intersect_bounds(([0, 1], [5, 6]), ([1, 0], [4, 7]))
    np.testing.assert_array_equal(lo, [1, 1])
    np.testing.assert_array_equal(hi, [4, 6])
    with pytest.raises(ValueError, match="arm 0: lower=3.0 > upper=2.0"):
        intersect_bounds(([3, 0], [4, 1]), ([0, 0], [2, 1]))
    with pytest.raises(ValueError, match="at least one"):
        intersect_bounds()


def test_invert_table2():
    p, v_l = invert_lower_bounds([0.479, 0.244], [-0.89, -2.69])
    assert p.sum() == pytest.approx(1.0)
    assert p[0] == pytest.approx(0.6935, abs=1e-4) and v_l == pytest.approx(-3.987, abs=1e-3)
    # consistency: the bounds rebuilt from the solution are the printed ones, and h = 0.407
    lo, hi = bounds_from_probabilities(p, [0.479, 0.244], v_l, 1.0)
    np.testing.assert_allclose(lo, [-0.89, -2.69], atol=1e-10)
    assert hi[0] == pytest.approx(0.407, abs=5e-4)
    with pytest.raises(ValueError, match=r"lower\[1\]=0.3 must be < empirical_mean\[1\]=0.244"):
        invert_lower_bounds([0.479, 0.244], [-0.89, 0.3])


# ---- property tests (hypothesis) -------------------------------------------------------
@st.composite
def models(draw, optimal_expert=False):
    nc = draw(st.integers(1, 4))
    na = draw(st.integers(1, 4))
    unit = st.floats(0.0, 1.0, allow_nan=False)
    rewards = np.array(draw(st.lists(st.lists(unit, min_size=na, max_size=na), min_size=nc, max_size=nc)))
    weights = st.floats(0.01, 1.0)
    p = np.array(draw(st.lists(weights, min_size=nc, max_size=nc)))
    pi = np.array(draw(st.lists(st.lists(weights, min_size=na, max_size=na), min_size=nc, max_size=nc)))
    if optimal_expert:  # play only arms that are best in the context
        pi = np.where(rewards == rewards.max(axis=1, keepdims=True), pi, 0.0)
    return BanditModel(p / p.sum(), rewards, pi / pi.sum(axis=1, keepdims=True))


@settings(max_examples=300, deadline=None)
@given(models())
def test_eq2_always_contains_the_true_effect(m):
    truth = m.interventional_means()
    lo, hi = m.causal_bounds(0.0, 1.0, expert_optimal=False)
    assert np.all(lo <= truth + 1e-12) and np.all(truth <= hi + 1e-12)
    # one dataset's bounds never trigger line 1: h_k >= l_j exactly; where the two are equal
    # (e.g. one context, an arm the expert plays 20% of the time) rounding may separate them
    assert not pruned_arms(lo, hi + 1e-12).any()


@settings(max_examples=300, deadline=None)
@given(st.one_of(models(), models(optimal_expert=True)))
def test_eq3_holds_when_its_assumption_holds(m):
    assume(m.expert_optimal())
    truth = m.interventional_means()
    lo, hi = m.causal_bounds(0.0, 1.0, expert_optimal=True)
    assert np.all(lo <= truth + 1e-12) and np.all(truth <= hi + 1e-12)


@settings(max_examples=200, deadline=None)
@given(models(optimal_expert=True))
def test_context_optimal_expert_satisfies_the_assumption(m):
    assert m.expert_optimal(tol=1e-12)


@settings(max_examples=200, deadline=None)
@given(models(), st.integers(0, 2**32 - 1))
def test_bounds_from_samples_contain_the_empirical_world(m, seed):
    """On the empirical distribution of sampled records, causal_bounds is Theorem 1 itself."""
    a, r = m.sample_expert(200, seed)
    p, mean = empirical_summary(a, r, m.n_arms)
    for opt in (False, True):
        lo, hi = causal_bounds(a, r, 0.0, 1.0, n_arms=m.n_arms, expert_optimal=opt)
        np.testing.assert_allclose((lo, hi), bounds_from_probabilities(p, mean, 0.0, 1.0, opt))
        assert np.all(lo <= hi + 1e-12)
