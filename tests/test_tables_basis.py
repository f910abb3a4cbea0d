"""Chapter 06's tables (:mod:`companion.book.tables.basis`): trajectory features, the
clones' report and Table 2 beside the paper's."""

from types import SimpleNamespace

import numpy as np

from companion.book.tables import basis as basis_tables
from companion.paper import PAPER_TABLE2


def _table2(**over):
    fields = dict(p=np.array([0.7, 0.3]), empirical_mean=np.array([0.5, 0.25]),
                  true_value=np.array([-0.1, 0.2]), true_value_se=np.array([0.01, 0.02]),
                  expert_value=np.array([-0.12, 0.22]), lower=np.array([-0.9, -2.7]),
                  upper=np.array([0.4, 0.4]), lower3=np.array([-1.0, -3.0]), upper3=np.array([0.45, 0.6]))
    return SimpleNamespace(**(fields | over))


def test_a_trajectory_feature_in_words():
    assert basis_tables.feature_label("q90[2]") == "90th percentile of last action 0: keep speed"
    assert basis_tables.feature_label("std[1]") == "spread of speed"
    assert basis_tables.feature_label("length") == "length"


def test_the_loadings_as_a_table():
    frame = basis_tables.loadings_frame([("mean[1]", 0.4567), ("q10[0]", -0.1234)])
    assert frame.index.name == "feature"
    assert list(frame.index) == ["mean of speed", "10th percentile of heading"]
    assert frame["weight"].tolist() == ["0.46", "-0.12"]


def test_a_policy_as_the_tables_name_it():
    assert basis_tables.policy_label("mu_1") == "μ₁ (clone)"
    assert basis_tables.policy_label("expert_1") == "expert, curved track"
    assert basis_tables.policy_label("pi_DI") == "direct imitation (π_DI)"
    assert basis_tables.policy_label("oracle") == "oracle"


def test_the_clones_report_says_how_many_episodes_are_behind_each_value():
    b = SimpleNamespace(track_returns={"mu_0": [(0.5, 1.0), (-0.25, 0.5)], "expert_0": [(0.6, 1.0), (0.1, 0.75)]},
                        accuracy={"mu_0": (0.91, 0.95)})
    frame = basis_tables.clone_report_frame(b, episodes=200)
    assert frame.index.name == "policy" and list(frame.index) == ["μ₀ (clone)", "expert, straight track"]
    clone = frame.loc["μ₀ (clone)"]
    assert (clone["held-out accuracy"], clone["train accuracy"]) == ("0.91", "0.95")
    assert clone["V, curved track (200 episodes)"] == "-0.25" and clone["finished, curved track"] == "50%"
    assert frame.loc["expert, straight track", "held-out accuracy"] == ""   # an expert is no clone
    assert "V, straight track" in basis_tables.clone_report_frame(b).columns


def test_table2_sets_the_papers_numbers_beside_ours():
    frame = basis_tables.table2_frame(_table2())
    assert frame.index.name == "Table 2"
    assert list(frame.columns) == ["μ₀, ours", "μ₀, paper", "μ₁, ours", "μ₁, paper"]
    assert frame.loc["E[V | μₖ], mean in the data", "μ₀, ours"] == "0.5"
    assert frame.loc["E[V | μₖ], mean in the data", "μ₀, paper"] == "0.479"
    # the paper's one true value sits beside the experts' run, not the clones'
    assert frame.loc["E[V | do(μₖ)], expert run", "μ₁, paper"] == "0.22" == f"{PAPER_TABLE2['true_value'][1]:g}"
    assert frame.loc["E[V | do(μₖ)], clone run", "μ₁, paper"] == ""
    assert frame.loc["hₖ, eq. (3)", "μ₁, ours"] == "0.6"
    assert list(basis_tables.table2_frame(_table2(), paper=False).columns) == ["μ₀, ours", "μ₁, ours"]


def test_table2_read_two_ways():
    frame = basis_tables.table2_readings(_table2(true_value=np.array([-0.1, 0.5])))
    assert frame.index.name == "true value of"
    experts, clones = "experts (the paper's reading)", "clones (deployed)"
    assert frame.loc[experts, "highest mean in the data"] == "μ₀"
    assert frame.loc[experts, "highest true value"] == "μ₁" == frame.loc[clones, "highest true value"]
    # the clones' 0.5 is above the cap 0.4
    assert frame.loc[experts, "bounds (3) and (4) contain the true values"] == "yes"
    assert frame.loc[clones, "bounds (3) and (4) contain the true values"] == "no"
