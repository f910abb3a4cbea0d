"""Claims are identifiers in the stages and the results files; their sentences live in one
words table (companion.book.claims.WORDS) that only the pages read."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from companion import paper
from companion.book import claims
from companion.racing import results
from companion.studies import ranges, readings


def test_every_claim_identifier_has_words_and_the_paper_list_is_one_set():
    assert set(paper.PAPER_CLAIMS) == set(results.PAPER_IDS) == set(claims.SOURCES)
    for name in (*results.PAPER_IDS, *readings.NAMES, "regret_vs_ucb", "regret_vs_di", "gain_over_start", "half_gap"):
        assert claims.words(name) and claims.words(name) != name
    assert set(claims.LIST_WORDS) == {*results.FAMILIES, readings.LIST}
    assert all(results.family(n) == results.PAPER for n in results.PAPER_IDS)
    assert results.family("half_gap") == results.OURS


def test_identifiers_are_short_and_carry_no_sentence():
    for name in claims.WORDS:
        assert name.isidentifier() and name.islower() and " " not in name, name


def test_words_of_an_identifier_with_a_horizon():
    assert claims.words("worse_arm_vs_ucb@300") == "fewer episodes on the worse arm than plain UCB, 300 episodes"
    assert claims.words("final_vs_di") == "beats direct imitation"
    assert claims.list_words(results.PAPER) == "the paper's claims about Fig. 2b"


def test_an_unknown_identifier_is_named():
    with pytest.raises(KeyError, match="no_such_claim"):
        claims.words("no_such_claim")
    with pytest.raises(KeyError, match="no_such_list"):
        claims.list_words("no_such_list")


def test_the_candidate_ranges_and_whether_their_bounds_hold():
    b = SimpleNamespace(returns=np.array([0.1, 0.5, -0.2, 0.3]), labels=np.array([0, 0, 1, 1]), k=2)
    t = SimpleNamespace(v_min=-1.0, v_max=1.0, true_value=np.array([0.2, 0.0]))
    r = ranges.candidate_ranges(b, t)
    assert r["reward rules (used in Table 2)"] == (-1.0, 1.0)
    assert r["data"] == (-0.2, 0.5)
    _, vl = ranges.invert_lower_bounds(paper.PAPER_TABLE2["empirical_mean"], paper.PAPER_TABLE2["lower"])
    assert r["paper-implied V_l"] == (pytest.approx(float(vl)), 1.0)
    frame = ranges.range_comparison(b, t, {"wide": (-1.0, 1.0)})
    # P(mu_0) = 1/2, mean 0.3: l_0 = 0.5*0.3 + 0.5*(-1) = -0.35, h_0 (eq. 3) = 0.5*0.3 + 0.5*1 = 0.65
    assert frame.loc["wide", "l_0"] == pytest.approx(-0.35) and frame.loc["wide", "h_0 eq. (3)"] == pytest.approx(0.65)
    assert bool(frame.loc["wide", "bounds hold"]) is True
