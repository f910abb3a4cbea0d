"""The landing page's glued words (:mod:`companion.book.tables.intro`), on small
fabricated inputs: with and without the draws of chapter 11."""

from types import SimpleNamespace

import numpy as np

from companion.book.tables import intro as intro_tables
from companion.stats import Claim
from companion.studies import readings


def _table2(expert_value=(-0.1444, 0.1381)):
    return SimpleNamespace(empirical_mean=np.array([0.4934, 0.0456]), expert_value=np.array(expert_value),
                           lower=np.array([-3.0, -4.0]), upper=np.array([0.3, 0.3]))


def test_the_headline_words_with_the_trap_and_the_draws():
    said = intro_tables.headline_words("ci", _table2(), 6, True, {"trap": {"experts": 2}, "draws": 3})
    assert said == {"trap_head": "The trap reproduces.", "trap_body": "but run on every episode it is the worse one",
                    "bounds_text": "contain both true values", "trap_draws": "in 2 of 3 draws",
                    "profile": "ci", "trials": 6, "obs0": "0.493", "obs1": "0.046", "do0": "-0.144", "do1": "0.138"}


def test_the_headline_words_without_the_trap_the_bounds_or_the_draws():
    said = intro_tables.headline_words("full", _table2(expert_value=(0.5, 0.1)), 30, False, None)
    assert said["trap_head"] == "The trap does not reproduce in this draw."
    assert said["trap_body"] == "and run on every episode it is not the worse one"
    assert said["bounds_text"] == "do not contain both true values (eq. (4)'s assumption fails here)"
    assert said["trap_draws"] == "in a count of draws that chapter 11 gives once `make draws` has run"


def _claim(name, verdict="holds"):
    return Claim(name, "d", ">0", 0.20345, 0.08941, 0.31567, 0.01, 6, "paired t", verdict=verdict)


def test_the_claim_words_give_verdict_effect_and_count_over_draws():
    spread = {"between_sd": 0.0512, "i2": 0.9, "se_draws": 3}
    pooled = {"claims": {"a": {"holds_in": 3, "unsettled_in": 0, "refuted_in": 0, "draws": 3, "verdict": "holds",
                               **spread},
                         "b": {"holds_in": 0, "unsettled_in": 1, "refuted_in": 2, "draws": 3,
                               "verdict": "not established", "draws_needed": 40.2, "estimate": 0.1, "side": ">0",
                               **spread, "i2": None, "se_draws": 1},
                         "c": {"holds_in": 1, "unsettled_in": 1, "refuted_in": 1, "draws": 3,
                               "verdict": "not established", "draws_needed": 5000, "estimate": -0.1, "side": ">0",
                               **spread, "se_draws": 2, "i2": 0.0}}}
    claims = [_claim("a"), _claim("b", "not established"), _claim("c", "not established")]
    said = intro_tables.claim_words(claims, pooled, {"x": "a", "y": "b", "z": "c"})
    assert said == {"x_verdict": "holds", "x_effect": "0.203 [0.0894, 0.316]",
                    "x_draws": "over the draws it holds in 3, not established in 0, refuted in 0 of 3 draws "
                               "(sd 0.0512 between draws, I² 90%); pooled over them, holds",
                    "y_verdict": "not established", "y_effect": "0.203 [0.0894, 0.316]",
                    "y_draws": "over the draws it holds in 0, not established in 1, refuted in 2 of 3 draws "
                               "(sd 0.0512 between draws, no I² with 1 of 3 draws having a within-draw "
                               "standard error); pooled over them, not established; the size of a future study, "
                               "not a verdict: about 40 draws would have 80% power to establish it",
                    "z_verdict": "not established", "z_effect": "0.203 [0.0894, 0.316]",
                    "z_draws": "over the draws it holds in 1, not established in 1, refuted in 1 of 3 draws "
                               "(sd 0.0512 between draws, I² 0% over the 2 of 3 draws with a within-draw "
                               "standard error); pooled over them, not established; the size of a future "
                               "study, not a verdict: more than 1,000 draws would have 80% power to refute it"}
    none = intro_tables.claim_words(claims, None, {"x": "a"})
    assert none["x_draws"] == "its count over draws is in chapter 11 once `make draws` has run"


def test_the_headline_claims_are_four_of_chapter_07s():
    from companion.racing import results

    assert list(intro_tables.HEADLINE_CLAIMS) == ["di", "worse", "found", "spread"]
    assert set(intro_tables.HEADLINE_CLAIMS.values()) <= set(results.PAPER_IDS)


def test_the_reading_words_give_each_verdict_and_its_counts():
    other = [_claim(readings.ARM_FOUND, "refuted"), _claim(readings.GAIN, "holds")]
    said = intro_tables.reading_words(other, None)
    assert said["r_arm"] == "refuted" and said["r_gain"] == "holds"
    assert said["r_arm_holds"] == "—" and said["r_gain_pooled"] == "not computed"
    over = {name: {"holds_in": 2, "draws": 5, "verdicts": ["holds", "refuted", "refuted", "not established"],
                   "verdict": "holds", "between_sd": 0.5, "i2": 0.25, "se_draws": 5}
            for name in readings.KEYS}
    said = intro_tables.reading_words(other, over)
    assert (said["r_arm_holds"], said["r_arm_unsettled"], said["r_arm_refuted"], said["r_arm_pooled"]) == (
        "2 of 5", "1", "2", "holds")
    assert said["r_gain_spread"] == "sd 0.5 between draws, I² 25%"
    assert list(said)[:2] == ["r_arm", "r_gain"]


def test_the_example1_words():
    said = intro_tables.example1_words(np.array([10.0, 3.7]), np.array([6.0, 6.5]), np.array([0.5, 0.5]))
    assert said == {"ex_obs": "10 against 3.7", "ex_do": "6.5 against 6", "ex_di": "6.25",
                    "ex_di_side": "between the two"}
    said = intro_tables.example1_words(np.array([1.0, 2.0]), np.array([6.0, 6.5]), np.array([1.0, 0.0]))
    assert said["ex_di"] == "6" and said["ex_di_side"] == "not between them"


def test_the_theorem1_words_separate_thousands():
    check = {"models": 1000, "eq3_violations": 0, "assumption_holds": 206, "eq4_violations_assumption": 0,
             "eq4_violations_no_assumption": 1319, "line1_prunes": 0}
    assert intro_tables.theorem1_words(check) == {"thm_models": "1,000", "thm_eq3": "0", "thm_met": "206",
                                                  "thm_eq4_met": "0", "thm_eq4_not": "1,319"}


def test_the_racing_words_give_the_tie_share_and_the_core_minutes():
    inventory = [{"build_seconds": 600.0}, {"build_seconds": None}, {"build_seconds": 29_400.0}]
    said = intro_tables.racing_words(np.array([0.9, 0.98]), inventory)
    assert said == {"tie_share": "94%", "core_minutes": "500"}
