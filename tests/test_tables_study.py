"""Chapter 08's tables (:mod:`companion.book.tables.study`) that chapter 08's other tests
(tests/test_study_racing.py) do not read: the intersected bounds, the racing map and the
headroom references."""

import pandas as pd

from companion.book.tables import study as study_tables


def test_the_intersected_bounds_per_driver_share():
    inter = pd.DataFrame({"share": [0.5], "estimate": [0.8], "lo": [0.6], "hi": [1.0], "h_sub": [0.35],
                          "value_best": [0.4], "pruned": [0.25], "disagree": [0.1]})
    frame = study_tables.intersected_frame(inter)
    assert frame.index.name == "share each driver plays its arm" and list(frame.index) == ["0.50"]
    assert frame.loc["0.50"].tolist() == ["0.8 [0.6, 1]", "0.35", "0.4", "25%", "10%"]


def test_the_racing_map_one_row_per_context_share():
    cell = {"p_context": 0.7, "greedy_arm": 0, "best_arm": 1, "k": 2, "h": 0.4, "lower": [-0.9, -2.7],
            "empirical_mean": [0.5, 0.25], "true_value": [-0.1, 0.2], "trap": True}
    frame = study_tables.racing_map_frame([
        cell | {"measure": "worse_share", "estimate": -0.1, "lo": -0.2, "hi": 0.0},
        cell | {"measure": "regret", "estimate": -5.0, "lo": -8.0, "hi": -2.0}])
    assert frame.index.name == "P(U = 0)" and list(frame.index) == [0.7]
    row = frame.loc[0.7]
    assert row["K"] == 2 and row["cap h = E[V]"] == "0.4" and row["lower bounds lₖ"] == "-0.9 / -2.7"
    assert (row["data's best arm: E[V | μ]"], row["its E[V | do(μ)]"], row["best E[V | do(μ)]"]) == \
        ("0.5", "-0.1", "0.2")
    assert row["trap"] == "yes"
    assert row["worse-arm share, Alg. 1 - UCB"] == "-0.1 [-0.2, 0]"
    assert row["regret, Alg. 1 - UCB"] == "-5 [-8, -2]"


def test_the_references_with_the_line_marked():
    refs = {"oracle": {"value": 0.35, "lo": 0.3, "hi": 0.4, "U=0": 0.6, "U=1": 0.1, "n": 100},
            "driver, speed clock": {"value": 0.3}}
    frame = study_tables.references_frame(refs, "driver, speed clock", ("oracle",))
    assert frame.loc["oracle"].tolist() == ["0.35 [0.3, 0.4]", "no", "0.6", "0.1", 100, ""]
    assert frame.loc["driver, speed clock"].tolist() == ["0.3", "yes", "", "", "", "yes"]
