"""Chapter 07's tables (:mod:`companion.book.tables.transfer`): the experiment's arms, the
oracle, the fine-tuning search, and the frozen-arm sensitivity in words."""

from types import SimpleNamespace

import pandas as pd

from companion.book.tables import transfer as transfer_tables


def test_the_arms_with_their_bounds_and_every_starting_value():
    setup = SimpleNamespace(lower=[-0.9, -2.7], upper=[0.4, 0.4])
    frame = transfer_tables.arms_frame(setup, {"basis_values": [0.1, 0.3], "di_value": 0.05}, 0.35)
    assert frame.index.name == "policy"
    assert list(frame.index) == ["μ₀ (basis policy)", "μ₁ (basis policy)", "direct imitation (π_DI)", "oracle (π*)"]
    assert frame.loc["μ₁ (basis policy)"].tolist() == ["-2.7", "0.4", "0.3"]
    assert frame.loc["direct imitation (π_DI)", "mixed value at the start"] == "0.05"
    assert frame.loc["oracle (π*)", "lower bound lₖ"] == "" and frame.loc["oracle (π*)", "mixed value at the start"] == "0.35"


def test_the_oracle_candidates_with_the_chosen_one_marked():
    candidates = pd.DataFrame({"selection_value": [0.3, 0.32], "value": [0.29, 0.31], "seconds": [120.4, 95.6],
                               "chosen": [False, True]}, index=["from scratch", "from μ₁"])
    frame = transfer_tables.oracle_frame(candidates)
    assert frame.index.name == "oracle candidate" and list(frame.index) == ["PPO from scratch", "PPO from μ₁"]
    assert frame["training (s)"].tolist() == ["120", "96"] and frame["chosen"].tolist() == ["", "yes"]
    assert frame.loc["PPO from μ₁", "value on the selection seeds"] == "0.32"


def test_the_schemes_side_by_side():
    scheme = SimpleNamespace(lr=3e-4, update_every=5, replay=0, epochs=10, minibatch=64, gae_lambda=0.95,
                             critic_warmup=0, anchor=None, target_kl=0.02)
    frame = transfer_tables.schemes_frame({"line 6": scheme})
    assert frame.index.name == "setting" and list(frame.columns) == ["line 6"]
    col = frame["line 6"]
    assert col["Adam step size"] == "0.0003" and col["episodes between updates"] == "5"
    assert col["weight of KL to the clone"] == "none" and col["episodes replayed per update"] == "0"
    assert col["GAE λ"] == "0.95" and col["target KL"] == "0.02"


def test_the_search_counted_in_a_sentence():
    assert transfer_tables.search_sentence({"schemes": 9, "up": 1, "down": 2}) == (
        "Of the 9 schemes, 1 raises the policy within E episodes beyond its interval (the lower end "
        "of the change above zero) and 2 lower it beyond their interval.")
    assert "0 raise the policy" in transfer_tables.search_sentence({"schemes": 3, "up": 0, "down": 1})


def test_the_search_as_changes_over_the_start():
    ranking = pd.DataFrame({"final": [0.3], "start": [0.2], "lo": [0.25], "hi": [0.35], "gap closed": [0.456],
                            "seconds per run": [12.6]}, index=["replay"])
    frame = transfer_tables.search_frame(ranking)
    assert frame.loc["replay"].tolist() == ["0.1 [0.05, 0.15]", "0.46", "13"]


def test_the_sensitivity_in_words():
    index = pd.MultiIndex.from_tuples([("mean", 1.0, "ucb"), ("mean", 1.0, "causal_ucb"),
                                       ("random", 1.0, "causal_ucb"), ("index", 1.0, "causal_ucb")],
                                      names=["tie", "scale", "method"])
    sens = pd.DataFrame({"lo": [0.3, 0.1, 0.5, 0.35], "hi": [0.4, 0.2, 0.6, 0.5]}, index=index)
    assert transfer_tables.sensitivity_relation(sens, "mean", 1.0) == "fewer than"
    assert transfer_tables.sensitivity_relation(sens, "random", 1.0) == "more than"
    assert transfer_tables.sensitivity_relation(sens, "index", 1.0) == "within the interval of"
