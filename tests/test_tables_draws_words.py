"""Chapter 11's glued words (:mod:`companion.book.tables.draws`' ``*_words``), on small
fabricated draws: with the draws shown, and without (every value a dash)."""

from companion.book.tables import draws as draw_tables


def _pooled():
    table2 = {"mu_0 E[V|mu_k]": {"median": 0.50, "paper": 0.47, "sd": 0.010},    # close
              "mu_1 E[V|mu_k]": {"median": 0.10, "paper": 0.20, "sd": 0.020},    # not close
              "mu_0 E[V|do(expert)]": {"median": -0.10, "paper": -0.14, "sd": 0.0724},
              "mu_1 E[V|do(mu_k)]": {"median": 0.30, "paper": 0.22, "sd": 0.040},
              "mu_0 l_k": {"median": -3.0, "paper": -0.9, "sd": 0.9}}   # not an E[V row
    return {"draws": 3, "accepted": 2, "trap": {"experts": 3, "clones": 1},
            "trap_with_accepted_experts": {"experts": 2, "clones": 0}, "table2": table2}


def test_the_table2_words_of_the_draws():
    said = draw_tables.draws_table2_words(_pooled())
    assert said == {"n_draws": 3, "n_accepted": "2 of 3", "trap_experts": "3 of 3",
                    "trap_experts_accepted": "2 of 2", "trap_clones": "1 of 3",
                    "trap_clones_accepted": "0 of 2", "close_to_paper": "2 of 4",
                    "most_variable": "μ₀: E[V | do(μ)], experts, spread 0.072",
                    "observed_spread": "0.020", "run_spread": "0.072"}
    assert isinstance(said["n_draws"], int)


def test_the_table2_words_without_draws_are_dashes_under_the_same_names():
    said = draw_tables.draws_table2_words(None)
    assert said.keys() == draw_tables.draws_table2_words(_pooled()).keys()
    assert set(said.values()) == {"—"}


def _summary(seed, basis, oracle, line, name="driver, speed clock", candidates=None):
    s = {"seed": seed, "headline": {"basis_values": basis, "oracle_value": oracle},
         "reference_line": {"value": line, "name": name}}
    if candidates is not None:
        s["oracle"] = {"candidates": candidates[0], "chosen": candidates[1]}
    return s


def test_the_reference_words_when_oracles_fall_below_the_start():
    warm, scratch = draw_tables.WARM, "from scratch"
    summaries = [
        # below its start, the chosen warm run lost what the clone had, line above the oracle
        _summary(0, [0.1, 0.3], 0.25, 0.32, candidates=({scratch: 0.2, warm: 0.25}, warm)),
        # below too, but the chosen run is from scratch
        _summary(2, [0.3], 0.28, 0.27, name="driver, wall follower",
                 candidates=({scratch: 0.28, warm: 0.1}, scratch)),
        # above its start; a summary written before the candidates were recorded
        _summary(5, [0.2], 0.4, 0.3),
    ]
    said = draw_tables.draws_references_words(summaries)
    assert said == {"oracle_below": "2 of 3 draws (pipeline seeds 0, 2)",
                    "line_names": "“driver, speed clock”, “driver, wall follower”",
                    "line_above": "1 of 3", "warm_lost": "1", "scratch_below": "2 of 2",
                    "line_values": "values from 0.270 to 0.320"}


def test_the_reference_words_when_every_oracle_is_above_the_start():
    warm, scratch = draw_tables.WARM, "from scratch"
    summaries = [_summary(1, [0.2], 0.4, 0.3, candidates=({scratch: 0.4, warm: 0.35}, scratch)),
                 _summary(3, [0.2], 0.35, 0.3, candidates=({scratch: 0.1, warm: 0.35}, warm))]
    said = draw_tables.draws_references_words(summaries)
    assert said == {"oracle_below": "0 of 2 draws", "line_names": "“driver, speed clock”",
                    "line_above": "0 of 2", "warm_lost": "0", "scratch_below": "1 of 2",
                    "line_values": "the same value in every draw"}


def test_the_reference_words_without_draws_are_dashes_under_the_same_names():
    said = draw_tables.draws_references_words(None)
    assert list(said) == ["oracle_below", "line_names", "line_above", "warm_lost", "scratch_below",
                          "line_values"]
    assert set(said.values()) == {"—"}
