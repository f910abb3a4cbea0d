"""The other reading of the paper's speed claims (companion.studies.readings)."""

from __future__ import annotations

import numpy as np
import pytest

from companion.racing.transfer import output_arm
from companion.studies import draws, readings
from companion.ucb import CausalUCB
from standins import synthetic_result


def test_output_arms_replay_line_10_as_the_bandit_saw_it():
    rng = np.random.default_rng(3)
    arms, returns = rng.integers(0, 3, size=50), rng.normal(size=50)
    bandit, seen = CausalUCB(3), []
    for k, v in zip(arms, returns):
        bandit.update(int(k), float(v))
        seen.append(output_arm(bandit))
    assert readings.output_arms(arms, returns, 3).tolist() == seen


def test_the_episode_the_best_arm_is_found_for_good_and_its_censoring():
    res = synthetic_result(n=3, E=10)
    best = res.best_arm                                   # arm 1 (start values 0.0, 0.4)
    res.runs["ucb"]["arms"] = np.array([[1] * 10,                 # the best arm from the first episode
                                        [0, 0] + [1] * 8,         # arm 0 leads on counts at first
                                        [0] * 10])                # never: censored at E + 1
    res.runs["ucb"]["returns"] = np.zeros((3, 10))
    found = readings.episodes_to_best_arm(res, "ucb")
    # trial 1: after 3 episodes counts are 2 against 1 (arm 0 output); after 4, 2 against 2 with equal
    # means, and the tie goes to the lower index; after 5, arm 1 leads for good
    assert best == 1 and found.tolist() == [1, 5, 11]
    assert readings.censored(res, "ucb") == 1


def test_gain_is_measured_from_the_policy_each_method_started_as():
    res = synthetic_result(n=4, E=10)
    di = readings.gain(res, "direct_imitation")
    assert np.allclose(di, res.runs["direct_imitation"]["evals"][:, -1] - res.di_value)
    a = readings.gain(res, "causal_ucb")                  # always on arm 1
    assert np.allclose(a, res.runs["causal_ucb"]["evals"][:, -1] - res.basis_values[1])


def test_the_claims_are_one_holm_list_and_pool_over_draws():
    res = synthetic_result()
    cs = readings.claims(res)
    assert [c.name for c in cs] == list(readings.NAMES)
    assert all(c.verdict in ("holds", "refuted", "not established") for c in cs)
    # in the synthetic trials Alg. 1 is on the best arm throughout and UCB explores first
    assert cs[0].estimate < 0
    summaries = [{"readings": {c["name"]: {k: v for k, v in c.items() if k != "name"}
                               for c in readings.stats.to_json(readings.claims(synthetic_result(seed=s)))}}
                 for s in range(3)]
    pooled = draws.pooled_readings(summaries)
    assert set(pooled) == set(readings.NAMES) and all(p["draws"] == 3 for p in pooled.values())
    assert draws.pooled_readings([{"headline": {}}]) is None     # a draws file from before them


def test_one_trial_of_other_shapes_is_refused():
    with pytest.raises(ValueError, match="one shape"):
        readings.output_arms([0, 1], [0.0], 2)
