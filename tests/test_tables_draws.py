"""Chapter 11's tables and counts (:mod:`companion.book.tables.draws`) on small made-up
draws summaries (the claims' table is read in tests/test_draws.py)."""

from companion.book.tables import draws as draw_tables
from companion.studies import readings


def test_a_count_of_draws_in_words():
    assert draw_tables.draws_count(6.4) == "about 6 draws"
    assert draw_tables.draws_count(6, about=False) == "6 draws"
    assert draw_tables.draws_count(1000) == "about 1,000 draws"
    assert draw_tables.draws_count(1500) == "more than 1,000 draws"   # beyond MANY_DRAWS


def test_the_experts_of_every_draw():
    summaries = [{"seed": 1, "trap": {"experts": True, "clones": False}, "experts": {
        "0": {"reference": 0.5, "own_track_return": 0.55, "accepted": True, "runs_needed": 1},
        "1": {"reference": None, "own_track_return": -0.2, "accepted": False, "runs_needed": 4}}}]
    frame = draw_tables.draws_experts_frame(summaries)
    assert frame.index.name == "pipeline seed"
    assert frame.loc[1].to_dict() == {"straight expert: V on its track": "0.55 (reference 0.5)",
                                      "straight expert: accepted, runs": "yes, 1",
                                      "curved expert: V on its track": "-0.2",
                                      "curved expert: accepted, runs": "no, 4",
                                      "trap, experts' reading": "yes", "trap, clones' reading": "no"}


def test_table2_over_the_draws():
    assert draw_tables.draws_table2_label("mu_1 E[V|do(expert)]") == "μ₁: E[V | do(μ)], experts"
    assert draw_tables.draws_table2_label("mu_0 h_k eq. (4)") == "μ₀: h, eq. (4)"
    pooled = {"seeds": [1, 2], "table2": {"mu_0 l_k": {"per_draw": [-0.9, -0.85], "median": -0.875,
                                                       "sd": 0.0354, "paper": -0.89}}}
    frame = draw_tables.draws_table2_frame(pooled)
    assert frame.loc["μ₀: l"].to_dict() == {"seed 1": "-0.9", "seed 2": "-0.85", "median": "-0.875",
                                            "spread (sd)": "0.035", "paper": "-0.89"}


def test_the_references_of_every_draw():
    with_candidates = {"seed": 1, "headline": {"basis_values": [0.1, 0.3], "oracle_value": 0.35},
                       "reference_line": {"value": 0.32, "name": "driver, speed clock"},
                       "oracle": {"candidates": {"from scratch": 0.35, "from μ₁": 0.33}, "chosen": "from scratch"}}
    oracle_alone = {"seed": 2, "headline": {"basis_values": [0.4, 0.3], "oracle_value": 0.38},
                    "reference_line": {"value": 0.3, "name": "driver, wall"}}
    frame = draw_tables.draws_references_frame([with_candidates, oracle_alone])
    assert frame.index.name == "pipeline seed"
    one, two = frame.loc[1], frame.loc[2]
    assert one["best basis policy at the start"] == "0.3" and one["PPO from scratch"] == "0.35 (chosen)"
    assert one["PPO from μ₁"] == "0.33" and one["oracle above the start"] == "yes"
    assert one["reference line"] == "0.32 (driver, speed clock)"
    assert two["oracle π*"] == "0.38" and two["oracle above the start"] == "no"   # 0.38 < 0.4


def test_the_other_readings_counted_for_the_glue():
    over = {readings.ARM_FOUND: {"holds_in": 2, "draws": 5, "verdict": "not established",
                                 "verdicts": ["holds", "refuted", "refuted", "holds", "not established"],
                                 "between_sd": 0.1234, "i2": 0.842, "se_draws": 5},
            readings.GAIN: {"holds_in": 0, "draws": 5, "verdict": "refuted", "verdicts": ["refuted"] * 5,
                            "between_sd": 0.02, "i2": None, "se_draws": 1}}
    counts = draw_tables.readings_counts(over)
    assert counts == {"r_arm_holds": "2 of 5", "r_arm_unsettled": "1", "r_arm_refuted": "2",
                      "r_arm_pooled": "not established", "r_arm_spread": "sd 0.123 between draws, I² 84%",
                      "r_gain_holds": "0 of 5", "r_gain_unsettled": "0", "r_gain_refuted": "5",
                      "r_gain_pooled": "refuted",
                      "r_gain_spread": "sd 0.02 between draws, no I² with 1 of 5 draws having a "
                                       "within-draw standard error"}
    missing = draw_tables.readings_counts(None)
    assert missing["r_arm_holds"] == "—" and missing["r_gain_pooled"] == "not computed"
    assert missing["r_arm_unsettled"] == missing["r_gain_spread"] == "—"
