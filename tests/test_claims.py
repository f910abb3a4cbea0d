"""Tests of companion.stats: Holm, the permutation tests, intervals, verdicts, power, reports."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from scipy import stats

from companion import stats as C
from companion.book.claims import frame, summary
from companion.book.claims import words as report_words
from companion.stats import (Claim, adjust, halves, halves_agree, holm, mean_ci,
                              one_sample_claim, paired_claim, sign_flip, spread_claim,
                              swap_test, to_json, trials_needed, verdict, window_share)


def standardized(n: int, seed: int = 0) -> np.ndarray:
    """n values with mean exactly 0 and sample SD exactly 1."""
    z = np.random.default_rng(seed).normal(size=n)
    return (z - z.mean()) / z.std(ddof=1)


def smoothed_null(rng, n: int, E: int, window: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """Two methods' curves that are exchangeable within each trial (a per-trial noise
    scale shared by both, a common mean curve), smoothed by a trailing moving average."""
    scale = rng.uniform(0.5, 2.0, size=(n, 1))
    base = np.sin(np.linspace(0, 3, E + window))

    def curves():
        c = np.cumsum(base + scale * rng.normal(size=(n, E + window)), axis=1)
        return (c[:, window:] - c[:, :-window]) / window

    return curves(), curves()


# ---------------------------------------------------------------------------------------
# Holm


def test_holm_matches_a_hand_worked_example():
    # sorted: 0.005 x 4 = 0.02; 0.01 x 3 = 0.03; 0.03 x 2 = 0.06; 0.04 x 1 = 0.04 -> 0.06
    np.testing.assert_allclose(holm([0.01, 0.04, 0.03, 0.005]), [0.03, 0.06, 0.06, 0.02])
    np.testing.assert_allclose(holm([0.5, 0.6]), [1.0, 1.0])  # capped at 1
    np.testing.assert_allclose(holm([0.02]), [0.02])  # a family of one is not adjusted
    assert holm([]).shape == (0,)


def test_holm_is_monotone_and_never_below_the_raw_p():
    rng = np.random.default_rng(3)
    for _ in range(50):
        p = rng.uniform(size=rng.integers(1, 12)) ** 3
        adj = holm(p)
        order = np.argsort(p)
        assert np.all(np.diff(adj[order]) >= 0)
        assert np.all(adj >= p) and np.all(adj <= 1)


# ---------------------------------------------------------------------------------------
# The permutation tests


def test_sign_flip_p_value_equals_exact_enumeration():
    d = np.random.default_rng(1).normal(0.4, 1.0, size=8)
    flips = np.array(list(itertools.product([1, -1], repeat=8)))
    exact = np.mean([abs(np.dot(s, d)) >= abs(d.sum()) - 1e-12 for s in flips])
    assert sign_flip(d)[0] == pytest.approx(exact, abs=1e-15)
    # Monte Carlo (2^16 > n_perm) is close to the exact enumeration
    d = np.random.default_rng(2).normal(0.3, 1.0, size=16)
    exact16 = sign_flip(d, n_perm=2**16)[0]
    assert abs(sign_flip(d, n_perm=20000, seed=5)[0] - exact16) < 0.01
    assert sign_flip(d, n_perm=20000, seed=5) == sign_flip(d, n_perm=20000, seed=5)  # seeded


def test_sign_flip_interval_inverts_the_test():
    rng = np.random.default_rng(4)
    for trial in range(20):
        d = rng.normal(rng.uniform(-1, 1), 1.0, size=int(rng.integers(8, 13)))
        p, lo, hi = sign_flip(d)
        assert lo <= d.mean() <= hi
        assert (p <= 0.05) == (not lo <= 0 <= hi)
        eps = 1e-7 * (hi - lo)
        assert sign_flip(d - (lo - eps))[0] <= 0.05 < sign_flip(d - (lo + eps))[0]
        assert sign_flip(d - (hi + eps))[0] <= 0.05 < sign_flip(d - (hi - eps))[0]
    # five trials cannot reach p <= 0.05 (2 / 32): the interval is unbounded
    assert sign_flip(np.arange(1.0, 6.0))[1:] == (-math.inf, math.inf)


def brute_swap_p(a: np.ndarray, b: np.ndarray) -> float:
    """swap_test written out: centre each method, then for every swap pattern rebuild the
    two methods' curves and recompute mean(variability) with explicit loops."""
    n = len(a)
    a, b = a - a.mean(axis=0), b - b.mean(axis=0)

    def var(x):
        return np.array([np.sqrt(np.mean((x[j] - np.delete(x, j, axis=0).mean(axis=0)) ** 2))
                         for j in range(n)])

    stat = []
    for s in itertools.product([True, False], repeat=n):
        keep = np.array(s)[:, None]
        stat.append(np.mean(var(np.where(keep, a, b)) - var(np.where(keep, b, a))))
    return float(np.mean(np.abs(stat) >= abs(stat[0]) - 1e-12))


def test_swap_test_equals_exact_enumeration():
    rng = np.random.default_rng(6)
    a, b = rng.normal(size=(6, 7)), 1.6 * rng.normal(size=(6, 7)) + 2.0
    assert swap_test(a, b) == pytest.approx(brute_swap_p(a, b), abs=1e-12)
    a, b = rng.normal(size=(13, 9)), rng.normal(size=(13, 9))  # 2^13 > 5000: Monte Carlo
    assert abs(swap_test(a, b, n_perm=5000, seed=1) - swap_test(a, b, n_perm=2**13)) < 0.03


def test_type_one_rates_are_near_alpha_on_null_data():
    rng = np.random.default_rng(7)
    spread = np.mean([spread_claim("s", "s", *smoothed_null(rng, 8, 30), "<0").p_value <= 0.05
                      for _ in range(400)])
    flips = np.mean([sign_flip(rng.standard_t(3, size=10))[0] <= 0.05 for _ in range(400)])
    # 400 runs: binomial SD about 0.011 at 0.05
    assert 0.015 <= spread <= 0.09, spread
    assert 0.015 <= flips <= 0.09, flips


def test_spread_claim_detects_less_variability():
    rng = np.random.default_rng(8)
    a, b = 0.5 * rng.normal(size=(12, 40)), rng.normal(size=(12, 40)) + 3.0  # b: other mean too
    c = adjust([spread_claim("less variance", "var(a) - var(b)", a, b, "<0")])[0]
    assert c.verdict == "holds" and c.estimate < 0 and c.hi < 0
    assert c.test == "paired permutation (exact)" and c.trials == 12, c.test
    assert c.trials_needed >= C.MIN_SIGN_FLIP


# ---------------------------------------------------------------------------------------
# t intervals, verdicts, Holm and the verdict


def test_t_interval_and_p_value_match_scipy():
    rng = np.random.default_rng(9)
    x, y = rng.normal(1.0, 1.0, size=15), rng.normal(1.4, 1.0, size=15)
    c = paired_claim("fewer", "x - y", x - y, "<0")
    ref = stats.ttest_rel(x, y)
    ci = ref.confidence_interval(0.95)
    assert (c.lo, c.hi, c.p_value) == pytest.approx((ci.low, ci.high, ref.pvalue), rel=1e-10)
    c90 = paired_claim("fewer", "x - y", x - y, "<0", level=0.9)
    assert (c90.lo, c90.hi) == pytest.approx(tuple(ref.confidence_interval(0.9)), rel=1e-10)
    z = rng.normal(0.6, 0.3, size=11)
    c = one_sample_claim("closes half", "closure", z, ">0", threshold=0.5)
    ref = stats.ttest_1samp(z, 0.5)
    assert (c.estimate, c.lo, c.hi, c.p_value) == pytest.approx(
        (z.mean(), *ref.confidence_interval(0.95), ref.pvalue), rel=1e-10)
    assert mean_ci([0.3]) == (0.3, 0.3, 0.3)
    assert mean_ci(z)[1:] == pytest.approx(tuple(stats.t.interval(0.95, 10, z.mean(), stats.sem(z))))


def test_three_verdicts_on_constructed_data():
    assert verdict(-2.0, -1.0, "<0") == "holds"
    assert verdict(-2.0, -1.0, ">0") == "refuted"
    assert verdict(-1.0, 1.0, "<0") == "not established"
    assert verdict(0.6, 0.7, ">0", threshold=0.5) == "holds"
    assert verdict(math.nan, math.nan, ">0") == "not established"
    below, null = standardized(20) - 2.0, standardized(20, seed=1) + 0.01
    got = adjust([paired_claim("holds", "d", below, "<0"), paired_claim("refuted", "d", below, ">0"),
                  paired_claim("open", "d", null, "<0")])
    assert [c.verdict for c in got] == ["holds", "refuted", "not established"]
    assert got[2].lo < 0 < got[2].hi


def test_holm_can_keep_a_plainly_significant_claim_not_established():
    n = 20
    # t = 2.3 with 19 df: two-sided p about 0.033, so the plain interval excludes 0 ...
    edge = paired_claim("edge", "d", standardized(n) + 2.3 / math.sqrt(n), ">0")
    others = [paired_claim(f"null {i}", "d", standardized(n, seed=i) + 0.1, ">0") for i in (1, 2)]
    assert edge.lo > 0 and edge.p_value < 0.05 and verdict(edge.lo, edge.hi, edge.side) == "holds"
    # ... but three claims make its Holm p about 3 x 0.033 = 0.1
    got = adjust([edge, *others])
    assert got[0].holm_p == pytest.approx(3 * edge.p_value) and got[0].verdict == "not established"
    assert adjust([edge])[0].verdict == "holds"  # alone, it holds


def test_untested_claims_stay_out_of_the_family():
    untested = Claim("closes half", "closure", ">0", math.nan, math.nan, math.nan, math.nan, 0, "none")
    tested = paired_claim("edge", "d", standardized(20) + 2.3 / math.sqrt(20), ">0")
    got = adjust([untested, tested])
    assert math.isnan(got[0].holm_p) and got[0].verdict == "not established"
    assert got[1].holm_p == pytest.approx(tested.p_value) and got[1].verdict == "holds"


# ---------------------------------------------------------------------------------------
# Power


def test_trials_needed_against_closed_form_and_simulation():
    d = 0.5
    n = trials_needed(standardized(25) + d)
    normal = ((stats.norm.ppf(0.975) + stats.norm.ppf(0.8)) / d) ** 2  # 31.4
    assert normal <= n <= normal + 3 and n == int(n)

    def power(k):  # the paired t-test's exact power at effect d with k trials (noncentral t)
        c = stats.t.ppf(0.975, k - 1)
        return stats.nct.sf(c, k - 1, d * math.sqrt(k)) + stats.nct.cdf(-c, k - 1, d * math.sqrt(k))

    assert power(int(n) - 1) < 0.8 <= power(int(n))  # the smallest such n
    rng = np.random.default_rng(10)
    k = int(n)
    x = rng.normal(d, 1.0, size=(4000, k))
    t = x.mean(axis=1) / (x.std(axis=1, ddof=1) / math.sqrt(k))
    power = np.mean(np.abs(t) > stats.t.ppf(0.975, k - 1))
    assert abs(power - 0.8) < 0.03, power
    assert trials_needed(standardized(25)) is None  # no effect
    assert trials_needed(np.full(5, 0.2)) == 2.0  # no spread
    assert trials_needed(-(standardized(25) + d)) == n  # the sign does not matter


# ---------------------------------------------------------------------------------------
# Halves


def test_halves_agree_and_disagree():
    rng = np.random.default_rng(11)
    diff = np.empty(24)
    diff[0::2] = -1.0 + 0.1 * rng.normal(size=12)  # even trials: a clear effect
    diff[1::2] = rng.normal(size=12)               # odd trials: none
    assert halves_agree(lambda t: paired_claim("c", "d", diff[t], "<0")) is False
    first, second = halves(lambda t: paired_claim("c", "d", diff[t], "<0"))
    assert (first.verdict, second.verdict) == ("holds", "not established") and first.trials == 12
    steady = -1.0 + 0.1 * rng.normal(size=24)
    assert halves_agree(lambda t: paired_claim("c", "d", steady[t], "<0")) is True
    family = lambda t: [paired_claim("a", "d", diff[t], "<0"), paired_claim("b", "d", steady[t], "<0")]
    assert halves_agree(family) == [False, True]


# ---------------------------------------------------------------------------------------
# Windows, reports


def test_window_share():
    arms = np.array([[0, 1, 1, 0, 1], [0, 0, 0, 0, 2]])
    np.testing.assert_allclose(window_share(arms, 0, 2), [[0.5, 0.5, 1.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(window_share(arms, 0, 5), [[0.6], [0.2]])


def family() -> list[Claim]:
    rng = np.random.default_rng(12)
    return adjust([paired_claim("worse_arm_vs_ucb", "share(Alg. 1) - share(UCB)",
                                -0.1 + 0.05 * rng.normal(size=10), "<0", unit="share"),
                   paired_claim("regret_vs_di", "d", rng.normal(size=5), "<0", test="sign-flip"),
                   Claim("half_gap", "closure", ">0", math.nan, math.nan, math.nan,
                         math.nan, 0, "undefined: no gap", threshold=0.5)])


def test_to_json_round_trips_with_nan_and_inf_as_none():
    out = to_json(family())
    assert json.loads(json.dumps(out, allow_nan=False)) == out
    assert set(out[0]) >= {"name", "estimate", "lo", "hi", "verdict", "trials", "holm_p",
                           "statistic",
                           "side", "p_value", "trials_needed", "unit", "test"}
    assert out[0]["verdict"] == "holds" and out[0]["trials"] == 10 and out[0]["unit"] == "share"
    assert out[1]["lo"] is None and out[1]["hi"] is None  # five trials: unbounded interval
    assert out[2]["estimate"] is None and out[2]["holm_p"] is None


def test_frame_and_summary():
    claims = family()
    df = frame(claims)
    assert list(df.index) == [report_words(c.name) for c in claims]   # the pages show the words
    assert {"effect", "95% interval", "verdict", "trials", "Holm p", "trials for 80% power"} <= set(df.columns)
    row = df.loc["fewer episodes on the worse arm than plain UCB"]
    assert row["verdict"] == "holds" and row["trials"] == "10" and row["effect"].endswith(" share")
    assert df.loc["less regret than direct imitation", "95% interval"] == "[-inf, inf]"
    text = summary(claims)
    assert text.count("\n- ") == 2 and "*fewer episodes on the worse arm than plain UCB*: **holds**" in text
    assert "80% power" in text
    with pytest.raises(ValueError, match="adjust"):
        frame([paired_claim("raw", "d", np.arange(5.0), ">0")])


# ---------------------------------------------------------------------------------------
# Bad inputs name the bad value


@pytest.mark.parametrize("call, match", [
    (lambda: paired_claim("c", "d", np.ones(5), "<"), "side='<'"),
    (lambda: one_sample_claim("c", "d", np.ones(5), "less", threshold=0.5), "side='less'"),
    (lambda: paired_claim("c", "d", [0.3], "<0"), "1 trial"),
    (lambda: paired_claim("c", "d", [0.1, 0.2, np.nan], "<0"), r"diff\[2\]=nan"),
    (lambda: paired_claim("c", "d", np.ones(5), "<0", test="wilcoxon"), "test='wilcoxon'"),
    (lambda: spread_claim("c", "d", np.ones((4, 5)), np.ones((4, 6)), "<0"), r"a.shape=\(4, 5\)"),
    (lambda: spread_claim("c", "d", np.ones(5), np.ones(5), "<0"), r"shape \(5,\)"),
    (lambda: spread_claim("c", "d", np.ones((1, 5)), np.ones((1, 5)), "<0"), "1 trial"),
    (lambda: swap_test(np.ones((4, 5)), np.ones((4, 5)), n_perm=0), "n_perm=0"),
    (lambda: mean_ci([1.0, 2.0], level=1.5), "level=1.5"),
    (lambda: trials_needed([1.0, 2.0], power=1.2), "power=1.2"),
    (lambda: holm([0.1, 1.5]), r"p_values\[1\]=1.5"),
    (lambda: window_share(np.zeros((2, 6)), 0, 0), "window=0"),
    (lambda: window_share(np.zeros(6), 0, 2), r"shape \(6,\)"),
    (lambda: Claim("c", "d", "<0", 0, 0, 0, 1, 2, "t", verdict="maybe"), "verdict='maybe'"),
    (lambda: adjust([paired_claim("c", "d", np.arange(4.0), "<0")] * 2), r"\['c'\]"),
])
def test_bad_inputs_raise_naming_the_value(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_the_power_and_holm_of_statsmodels_agree_with_the_exact_rules():
    """stats.trials_needed and stats.holm use statsmodels; here are the rules they replace,
    written out: the smallest n whose noncentral-t power reaches 0.8, and Holm's step-down."""
    import math

    from scipy import stats as st

    def exact_n(d, power=0.8, alpha=0.05):
        n = 2
        while True:
            c, nc = st.t.ppf(1 - alpha / 2, n - 1), d * math.sqrt(n)
            if st.nct.sf(c, n - 1, nc) + st.nct.cdf(-c, n - 1, nc) >= power:
                return n
            n += 1

    rng = np.random.default_rng(5)
    for target in (0.05, 0.1, 0.2, 0.4, 0.8, 1.5, 3.0):
        x = standardized(40, int(1000 * target)) + target
        d = x.mean() / x.std(ddof=1)
        assert trials_needed(x) == exact_n(d), target
    p = rng.random(7)
    order = np.argsort(p)
    steps = np.maximum.accumulate((7 - np.arange(7)) * p[order])
    manual = np.empty(7)
    manual[order] = np.minimum(1, steps)
    assert np.allclose(holm(p), manual, rtol=0, atol=1e-15)


def test_the_two_lists_print_apart_with_the_papers_words():
    """The paper's claims and the book's own tests as two labelled tables, each named with
    its Holm family's size; the paper's carry the words they test, the book's do not."""
    from companion.book import claims as report
    from companion.racing import results
    from standins import synthetic_result

    lists = synthetic_result().claim_lists()
    (h1, t1), (h2, t2) = report.list_tables(lists)
    assert h1 == f"The paper's claims about Fig. 2b (Holm over these {len(lists[results.PAPER])})"
    assert h2.startswith("The book's own tests (Holm over these")
    words = t1.data["the paper's words"]
    assert all(w.startswith("“") for w in words) and "the paper's words" not in t2.data
    assert list(t1.data.columns) == ["the paper's words", "effect", "95% interval", "verdict", "Holm p",
                                     "trials for 80% power"]
    (_, c1), _ = report.list_tables(lists, compact=True)
    assert list(c1.data.columns) == ["the paper's words", "effect", "95% interval", "verdict", "Holm p"]
    both = report.lists_frame(lists)
    assert both.index.names == ["list", "claim"] and len(both) == sum(map(len, lists.values()))
    text = report.lists_summary(lists)
    assert text.index("**The paper's") < text.index("**The book's") and "The paper: “" in text


# ---------------------------------------------------------------------------------------
# The claims' wording (companion.book.claims)


def test_the_papers_words_a_claim_tests():
    from companion.book import claims as report

    assert report.source("spread_vs_ucb") == "“enjoys the lowest training variance” (Sec. 4)"
    assert report.source("half_gap") == report.MISSING == "—"   # a test of the book's own


def test_a_number_and_a_p_value_as_printed():
    from companion.book import claims as report

    assert report.fmt(0.12345) == "0.123" and report.fmt(0.12345, 2) == "0.12"
    assert report.fmt(None) == "—" and report.fmt(math.nan) == "—"
    assert report.p_text(0.0312) == "0.031" and report.p_text(0.00005) == "< 0.0001"
    assert report.p_relation(0.0312) == "= 0.031" and report.p_relation(0.00005) == "< 0.0001"


def test_worded_puts_the_papers_words_first_and_label_names_the_family():
    from companion.book import claims as report

    claims = family()
    f = report.worded(claims)
    assert list(f.columns)[0] == "the paper's words"
    assert f.loc["fewer episodes on the worse arm than plain UCB", "the paper's words"] == \
        "“This reduces the number of times the suboptimal basis policy function is explored.” (Sec. 4)"
    assert f.loc["less regret than direct imitation", "the paper's words"] == "—"
    own = [c for c in claims if c.name not in report.SOURCES]
    assert "the paper's words" not in report.worded(own, always=False)
    assert "the paper's words" in report.worded(own)
    assert report.label("ours", own) == "The book's own tests (Holm over these 2)"


def test_show_lists_displays_each_heading_then_its_table(monkeypatch):
    import IPython.display

    from companion.book import claims as report

    shown = []
    monkeypatch.setattr(IPython.display, "display", shown.append)
    lists = {"ours": family()}
    report.show_lists(lists)
    assert len(shown) == 2 and shown[0].data == "**The book's own tests (Holm over these 3)**"
    assert list(shown[1].data.index) == [report.words(c.name) for c in family()]
