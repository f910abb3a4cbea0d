"""The spread between draws (companion.studies.draws.within_se, heterogeneity and the
keys pool_claims adds), the words the pages give it (companion.book.tables.draws), the
README block's counts, and the forests (companion.book.plotting.draws), on small
fabricated inputs whose values are worked out by hand."""

from __future__ import annotations

import math

import matplotlib
import numpy as np
import pytest
from scipy import stats as sps

from companion import stats
from companion.book.claims import words
from companion.book.tables import draws as draw_tables
from companion.studies import draws
from companion.verify import readme

matplotlib.use("Agg")

from companion.book.plotting.draws import plot_forest, plot_forests  # noqa: E402

import draws_fixtures  # noqa: E402

Z = sps.norm.ppf(0.975)


def test_within_se_inverts_a_t_interval_and_has_none_without_a_finite_width():
    x = np.array([0.1, 0.3, 0.2, 0.5, 0.0, 0.4])
    m, lo, hi = stats.mean_ci(x)
    se = x.std(ddof=1) / math.sqrt(len(x))
    assert draws.within_se({"lo": lo, "hi": hi, "trials": 6}) == pytest.approx(se, rel=1e-12)
    # t_{0.975, 5} = 2.5706: an interval of width 2 x 2.5706 has standard error 1
    assert draws.within_se({"lo": -2.570582, "hi": 2.570582, "trials": 6}) == pytest.approx(1.0, rel=1e-6)
    for bad in ({"lo": None, "hi": 1.0, "trials": 6}, {"lo": -math.inf, "hi": 1.0, "trials": 6},
                {"lo": 0.5, "hi": 0.5, "trials": 6}, {"lo": 0.0, "hi": 1.0, "trials": 1}, {"lo": 0.0, "hi": 1.0}):
        assert draws.within_se(bad) is None, bad


def test_heterogeneity_of_draws_that_agree_within_their_errors():
    # estimates 0, 1, 2 with standard error 1: Q = 2 = df, so I² = 0, tau² = 0 and the
    # random-effects estimate is the fixed-effect mean 1 with standard error 1 / sqrt(3)
    h = draws.heterogeneity([0.0, 1.0, 2.0], [1.0, 1.0, 1.0])
    assert h["between_sd"] == pytest.approx(1.0) and h["se_draws"] == 3
    assert h["q"] == pytest.approx(2.0) and h["i2"] == 0.0 and h["tau2"] == 0.0
    assert h["re_estimate"] == pytest.approx(1.0)
    assert (h["re_lo"], h["re_hi"]) == pytest.approx((1 - Z / math.sqrt(3), 1 + Z / math.sqrt(3)))
    assert set(h) == set(draws.HETEROGENEITY)


def test_heterogeneity_of_draws_that_disagree_beyond_their_errors():
    # 0 and 4 with standard error 1: Q = 8, df = 1, I² = 7/8; DL's C = 2 - 2/2 = 1, so
    # tau² = 7, each weight 1/8, the estimate 2 with standard error sqrt(1 / (2/8)) = 2
    h = draws.heterogeneity([0.0, 4.0], [1.0, 1.0])
    assert h["q"] == pytest.approx(8.0) and h["i2"] == pytest.approx(7 / 8) and h["tau2"] == pytest.approx(7.0)
    assert h["re_estimate"] == pytest.approx(2.0)
    assert (h["re_lo"], h["re_hi"]) == pytest.approx((2 - 2 * Z, 2 + 2 * Z))


def test_heterogeneity_truncates_a_negative_tau2_and_needs_two_standard_errors():
    # Q = 0.005 < df = 1: DL's moment estimate is negative, truncated at 0 (RE = FE)
    h = draws.heterogeneity([0.0, 0.1], [1.0, 1.0])
    assert h["tau2"] == 0.0 and h["i2"] == 0.0 and h["re_estimate"] == pytest.approx(0.05)
    assert (h["re_lo"], h["re_hi"]) == pytest.approx((0.05 - Z / math.sqrt(2), 0.05 + Z / math.sqrt(2)))
    # one draw without a standard error (an unbounded or zero-width interval) is left out
    one = draws.heterogeneity([0.0, 4.0, 9.0], [1.0, None, 0.0])
    assert one["se_draws"] == 1 and one["i2"] is None and one["re_estimate"] is None
    assert one["between_sd"] == pytest.approx(float(np.std([0.0, 4.0, 9.0], ddof=1)))
    assert draws.heterogeneity([3.0], [1.0])["between_sd"] is None


def test_pool_claims_gives_the_three_counts_and_the_spread():
    s = draws_fixtures.summaries()
    c = draws.pooled(s)["claims"]["half_gap"]
    assert c["verdicts"] == ["refuted", "not established", "holds"]
    assert (c["holds_in"], c["unsettled_in"], c["refuted_in"], c["draws"]) == (1, 1, 1, 3)
    ses = [draws.within_se(d["headline"]["claims"]["half_gap"]) for d in s]
    assert c["within_se"] == ses and c["se_draws"] == 3
    assert c["between_sd"] == pytest.approx(float(np.std(draws_fixtures.MEANS["half_gap"], ddof=1)))
    assert c["i2"] == draws.heterogeneity(c["per_draw"], ses)["i2"] > 0.9   # the draws disagree
    # the verdict over draws stays the one-sample t over the draws' estimates
    t = stats.one_sample_claim("half_gap", "s", c["per_draw"], ">0", threshold=0.5)
    assert (c["estimate"], c["lo"], c["hi"]) == pytest.approx((t.estimate, t.lo, t.hi))


def test_the_words_of_the_counts_the_spread_and_the_random_effects():
    c = {"holds_in": 1, "unsettled_in": 1, "refuted_in": 3, "draws": 5, "between_sd": 0.08123, "i2": 0.934,
         "se_draws": 5, "re_estimate": -0.0461, "re_lo": -0.1243, "re_hi": 0.0332}
    assert draw_tables.counts_text(c) == "holds in 1, not established in 1, refuted in 3 of 5 draws"
    assert draw_tables.spread_text(c) == "sd 0.0812 between draws, I² 93%"
    assert draw_tables.spread_text(dict(c, se_draws=4)) == (
        "sd 0.0812 between draws, I² 93% over the 4 of 5 draws with a within-draw standard error")
    assert draw_tables.spread_text(dict(c, i2=None, se_draws=1)) == (
        "sd 0.0812 between draws, no I² with 1 of 5 draws having a within-draw standard error")
    assert draw_tables.random_effects_text(c) == "-0.0461 [-0.124, 0.0332]"
    assert draw_tables.random_effects_text(dict(c, re_estimate=None)) == "—"


def test_the_claims_table_sets_the_counts_and_the_spread_beside_the_verdict():
    p = draws.pooled(draws_fixtures.summaries())
    frame = draw_tables.draws_claims_frame(p)
    row = frame.xs(words("half_gap"), level="claim").iloc[0]
    c = p["claims"]["half_gap"]
    assert row["draws: holds / not established / refuted"] == "1 / 1 / 1 of 3"
    assert row["I²"] == f"{c['i2']:.0%}"
    assert row["random effects (DL) [95%]"] == draw_tables.random_effects_text(c)
    assert row["spread between draws (sd)"] == draw_tables.figures(c["between_sd"], 2)
    assert draw_tables.FUTURE in frame.columns and "holds in draws" not in frame.columns


def test_the_readme_block_gives_the_three_counts_the_spread_and_a_future_study():
    doc = {"draws": draws_fixtures.summaries()}
    block = readme.draws_block(doc)
    c = draws.pooled(doc["draws"])["claims"]["half_gap"]
    line = next(x for x in block.splitlines() if "closes half the gap" in x)
    assert draw_tables.counts_text(c) in line and draw_tables.spread_text(c) in line
    assert f"random effects {draw_tables.random_effects_text(c)}" in line
    assert "the size of a future study, not a verdict" in line   # not established: a size is given
    done = next(x for x in block.splitlines() if "beats direct imitation" in x)
    assert "holds in 3, not established in 0, refuted in 0 of 3 draws" in done and "future study" not in done


def test_a_forest_has_a_row_per_draw_and_the_pooled_row_last():
    p = draws.pooled(draws_fixtures.summaries())
    fig = plot_forest(p, "half_gap")
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert labels == ["seed 0", "seed 1", "seed 2", "random effects (DL)", "pooled: not established"]
    c = p["claims"]["half_gap"]
    at = {tuple(np.round(line.get_ydata(), 6)): line.get_xdata() for line in ax.lines if len(line.get_xdata()) == 2}
    assert np.allclose(at[(0.0, 0.0)], [c["lo"], c["hi"]])                  # the pooled row, last (y = 0)
    assert np.allclose(at[(1.0, 1.0)], [c["re_lo"], c["re_hi"]])            # random effects above it
    assert np.allclose(at[(4.0, 4.0)], c["within_draw"][0])                 # the first draw on top
    assert "1 hold, 1 not established, 1 refuted" in ax.get_title(loc="left")
    matplotlib.pyplot.close(fig)


def test_a_grid_of_forests_has_one_per_claim():
    p = draws.pooled(draws_fixtures.summaries())
    fig = plot_forests(p)
    shown = [ax for ax in fig.axes if ax.get_visible()]
    assert len(shown) == len(p["claims"]) == 3 and len(fig.axes) == 4   # 2 columns, the fourth hidden
    assert len(fig.legends) == 1
    matplotlib.pyplot.close(fig)


def test_the_claims_table_is_shown_in_two_parts_that_keep_every_column():
    p = draws.pooled(draws_fixtures.summaries())
    verdicts, spread = draw_tables.draws_claims_tables(p)
    whole = draw_tables.draws_claims_frame(p)
    assert list(verdicts.data.columns) == list(draw_tables.VERDICT_COLUMNS)
    assert list(verdicts.data.columns) + list(spread.data.columns) == list(whole.columns)
    assert draw_tables.FUTURE in spread.data.columns and "I²" in spread.data.columns
    assert verdicts.data.equals(whole[list(draw_tables.VERDICT_COLUMNS)])
