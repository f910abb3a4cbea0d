"""The oracle's choice between its candidates and the fine-tuning search's ranking."""

from __future__ import annotations

import numpy as np
import pytest

from companion.racing import oracle, transfer
from companion.stats import mean_ci
from companion.studies import search


def _report(name, value, selection):
    return {"candidate": name, "value": value, "selection_value": selection, "seconds": 1.0, "curve": []}


def test_the_oracle_is_chosen_on_the_selection_seeds_not_on_the_scoring_seeds():
    # the scratch candidate scores higher on the seeds every method is judged on, the warm
    # one on the selection seeds: the warm one is kept, so the choice is not fitted to the
    # seeds that judge it
    reports = [_report("from scratch", value=0.30, selection=0.10), _report("from the best basis policy", 0.20, 0.25)]
    assert oracle.choose(reports) == 1
    assert oracle.choose(reports[::-1]) == 0
    assert oracle.choose([_report("a", 0.0, 0.2), _report("b", 0.0, 0.2)]) == 0    # the first of equals
    with pytest.raises(ValueError, match="no candidate"):
        oracle.choose([])


def test_the_selection_and_scoring_seeds_are_disjoint():
    # each evaluation drives eval_per_context episodes per context from its first seed on
    longest = 2 * max(b.eval_per_context for b in oracle.BUDGETS.values())
    assert oracle.SELECTION_SEED >= oracle.SCORING_SEED + longest or oracle.SCORING_SEED >= oracle.SELECTION_SEED + longest


def test_the_search_ranks_schemes_by_their_final_values():
    rng = np.random.default_rng(0)
    good = 0.3 + 0.01 * rng.standard_normal((3, 5))
    poor = 0.1 + 0.01 * rng.standard_normal((3, 5))
    table = search.ranking({"good": good, "poor": poor}, {"good": [1.0, 3.0, 2.0], "poor": [1.0, 1.0, 1.0]},
                           start=0.1, line=0.5)
    m, lo, hi = mean_ci(good[:, -1])
    assert table.loc["good", ["final", "lo", "hi"]].tolist() == pytest.approx([m, lo, hi])
    assert table.loc["good", "gap closed"] == pytest.approx((m - 0.1) / 0.4)
    assert table.loc["poor", "gap closed"] == pytest.approx((poor[:, -1].mean() - 0.1) / 0.4)
    assert table.loc["good", "seconds per run"] == 2.0 and (table["start"] == 0.1).all()
    with pytest.raises(ValueError, match="reference line"):
        search.ranking({"good": good}, {"good": [1.0]}, start=0.5, line=0.5)


def test_the_search_runs_on_trials_no_headline_trial_uses():
    most = max(b.trials for b in transfer.BUDGETS.values())
    assert search.FIRST_TRIAL >= most
    assert transfer.SCHEME in search.SCHEMES.values()   # the headline scheme is among those searched


def test_the_search_summary_names_the_best_and_counts_the_clear_changes():
    import pandas as pd

    table = pd.DataFrame({"start": 0.1, "final": [0.3, 0.12, 0.05], "lo": [0.25, 0.08, 0.02], "hi": [0.35, 0.16, 0.08]},
                         index=["a", "b", "c"])
    s = search.summary(table, "b")
    assert s["best"] == "a" and s["better"] == ["a"] and (s["up"], s["down"], s["schemes"]) == (1, 1, 3)
    assert s["change"] == pytest.approx((0.02, -0.02, 0.06))
    with pytest.raises(ValueError, match="chosen='z'"):
        search.summary(table, "z")
