"""Chapter 08's glued words (:mod:`companion.book.tables.study`'s ``*_words`` functions and
the worse-arm share's frame) and its "What PPO steps buy" figure
(:func:`companion.book.plotting.headroom.ppo_curves_figure`), on small fabricated inputs."""

from dataclasses import replace

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd
import pytest

from companion.book.plotting.headroom import ppo_curves_figure
from companion.book.tables import study as study_tables
from companion.racing import basis, transfer
from companion.studies import racemap


def test_the_racing_map_words_name_its_grid_and_budgets():
    race = replace(racemap.BUDGETS["ci"], table_per_context=1200, replay_trials=40)
    headline = replace(transfer.BUDGETS["ci"], sensitivity_trials=2500)
    table = replace(basis.BUDGETS["ci"], n_eval_episodes=2000)
    said = study_tables.racing_map_words((0.5, 0.75), (0.5, 0.9), race, headline, table)
    assert said == {"race_grid": "0.5, 0.75", "race_table_n": "1,200", "race_replay_n": "40",
                    "headline_table_n": "2,000", "headline_replay_n": "2,500",
                    "online_ps": "P(U = 0) = 0.5 and P(U = 0) = 0.9"}


def test_the_trap_words_give_the_crossing_the_cells_and_the_range_of_h():
    cross = {"p_star": 0.8349, "trap_ps": [0.5, 0.6, 0.7], "no_trap_ps": [0.9], "near_ok": False}
    said = study_tables.trap_words(cross, pd.Series([0.1234, 0.5678, 0.3]))
    assert said == {"p_star": "0.83", "trap_ps": "0.5, 0.6, 0.7", "no_trap_ps": "0.9",
                    "near_text": "a cell within 0.05 of p⋆ falls on the other side",
                    "h_lo": "0.123", "h_hi": "0.568"}
    said = study_tables.trap_words(cross | {"no_trap_ps": [], "near_ok": True}, [1.0, 2.0])
    assert said["no_trap_ps"] == "none"
    assert said["near_text"] == "every cell, the near ones included, falls on the side of p⋆ it predicts"


def _one(trap=(True, False)) -> pd.DataFrame:
    return pd.DataFrame({"estimate": [-0.05, 0.0123], "lo": [-0.1, -0.02], "hi": [-0.01, 0.045],
                         "trap": list(trap), "n": [40, 40], "episodes": [100, 100]},
                        index=pd.Index([0.7, 0.9], name="p_context"))


def test_the_frozen_arm_words_give_the_gains_the_losses_and_the_share_at_each_cell():
    effects = {"gain_ps": [0.7], "loss_ps": [], "gains_at_trap": True}
    said = study_tables.frozen_arm_words(_one(), effects, {"gain_ps": [], "loss_ps": [0.9]})
    assert said == {"gain_trap_text": "Every clear gain falls where the trap holds",
                    "regret_text": "In regret against the best frozen arm, Algorithm 1's is clearly "
                                   "lower at P(U = 0) = none and clearly higher at 0.9",
                    "race_trials": 40, "race_episodes": 100, "gain_ps": "0.7", "loss_ps": "none",
                    "share07": "-0.050 [-0.100, -0.010]",
                    "share_notrap": "+0.012 [-0.020, +0.045] at 0.9"}
    assert type(said["race_trials"]) is int
    said = study_tables.frozen_arm_words(_one(trap=(True, True)), effects | {"gains_at_trap": False},
                                         {"gain_ps": [0.7, 0.9], "loss_ps": []})
    assert said["share_notrap"] == "no such cell"
    assert said["gain_trap_text"] == "Clear gains appear with and without the trap"
    assert "lower at P(U = 0) = 0.7, 0.9 and clearly higher at none" in said["regret_text"]


def test_the_worse_share_frame_shows_the_share_with_its_interval():
    frame = study_tables.worse_share_frame(_one())
    assert frame.index.name == "P(U = 0)" and list(frame.index) == [0.7, 0.9]
    assert list(frame.columns) == ["worse-arm share, Alg. 1 - UCB", "95% low", "95% high"]
    assert frame.loc[0.9].tolist() == ["0.0123", "-0.02", "0.045"]


REFS = {"h, eq. (4)": {"value": 0.5},
        "expert, sees U": {"value": 0.9, "lo": 0.85, "hi": 0.95},
        "oracle (PPO, chapter 07)": {"value": 0.2, "lo": 0.15, "hi": 0.25},
        "driver, wall follower": {"value": 0.48, "lo": 0.47, "hi": 0.49, "U=0": 0.61, "U=1": 0.2},
        "driver, speed clock": {"value": 0.45, "lo": 0.44, "hi": 0.46, "U=0": 0.7, "U=1": 0.1},
        "driver with memory": {"value": 0.47, "lo": 0.45, "hi": 0.6, "U=0": 0.8, "U=1": 0.1},
        "PPO from the best memoryless driver": {"value": 0.1, "lo": 0.0, "hi": 0.2}}


def _references(refs=REFS):
    return study_tables.references_words(
        refs, "driver, wall follower", ("expert, sees U", "h, eq. (4)"), "driver with memory",
        oracle_07=0.21234, oracle_07_n=10, clock_params={"level": 0.725, "wait": 3.0},
        bc_family="speed clock", bc_start=-1.23456, bc_final=0.1)


def test_the_references_words_give_values_places_and_the_line():
    said = _references()
    assert said["h_text"] == "No context-unaware reference exceeds h = 0.500, as the argument above requires"
    assert (said["line_name"], said["line_value"], said["h_value"]) == \
        ("driver, wall follower", "0.480 [0.470, 0.490]", "0.500")
    assert (said["oracle_ref"], said["oracle_07"], said["oracle_07_n"]) == ("0.200", "0.212", 10)
    assert (said["wall_ref"], said["clock_ref"], said["mem_ref"]) == \
        ("0.48 [0.47, 0.49]", "0.45 [0.44, 0.46]", "0.47 [0.45, 0.6]")
    assert (said["clock_straight"], said["wall_straight"], said["clock_curved"], said["wall_curved"],
            said["mem_straight"]) == ("0.700", "0.610", "0.100", "0.200", "0.800")
    assert (said["clock_vs_oracle"], said["wall_vs_oracle"], said["clock_vs_wall"], said["mem_vs_clock"]) == \
        ("above", "above", "below", "within the interval of")
    assert said["clock_params"] == "level = 0.725, wait = 3"
    assert (said["bc_family"], said["bc_start"], said["bc_final"]) == ("speed clock", "-1.235", "0.100")


def test_the_references_words_name_each_context_unaware_policy_above_h():
    # the expert sees U: above h, and not named; a context-unaware one above h is
    one = _references(REFS | {"driver with memory": REFS["driver with memory"] | {"value": 0.55}})
    assert one["h_text"] == ("Here driver with memory exceeds h = 0.500: this draw's experts are not optimal "
                             "in their own tracks, so h is no bound (chapter 05 says whether they met the "
                             "acceptance rule)")
    two = _references(REFS | {"h, eq. (4)": {"value": 0.46}})
    assert two["h_text"].startswith("Here driver, wall follower, driver with memory exceed h = 0.460: ")


def test_the_gap_words_give_the_share_closed_and_the_fastest_way_to_halfway():
    reached = {"reached": True, "steps": 20480.0, "episodes": 204.8, "level": 0.375, "budget": 40960.0}
    said = study_tables.gap_words((0.1234, -0.05, 0.3), 0.25, 120, "oracle: from random", reached, 100.0)
    assert said == {"closed": "0.12 [-0.05, 0.30]", "best_basis": "0.250", "online_steps": "120",
                    "half_text": "20,480 PPO steps, about 205 episodes (oracle: from random)",
                    "half_level": "0.375"}
    said = study_tables.gap_words((0.1, 0.0, 0.2), 0.25, 120, "x", reached | {"reached": False}, 100.0)
    assert said["half_text"] == "more than 40,960 PPO steps, about 410 episodes: no curve here reaches it"


def test_the_ppo_curves_figure_draws_the_three_levels_and_cuts_its_y_axis():
    fig = ppo_curves_figure({"a": [(0, 0.1), (100, 0.2)]}, line=0.5, halfway=0.3, best_basis=0.1)
    ax = fig.axes[0]
    assert tuple(fig.get_size_inches()) == (7.5, 3.6)
    assert ax.get_ylim() == pytest.approx((-0.2, 0.55))
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["a", "reference line", "halfway to the reference line", "best basis policy"]
    assert [ln.get_ydata()[0] for ln in ax.get_lines()[1:]] == [0.5, 0.3, 0.1]
    plt.close(fig)
    fig = ppo_curves_figure({"a": [(0, 0.1), (100, 0.2)]}, line=0.5, halfway=0.3, best_basis=-1.0)
    assert fig.axes[0].get_ylim() == pytest.approx((-1.2, 0.55))
    plt.close(fig)
