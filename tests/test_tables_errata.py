"""Chapter 09's tables of section 4 (the choices of V_l and V_u), 5 (the simulator's
deviations) and 9 (what the paper gives no number for), from
:mod:`companion.book.tables.readings`, on small fabricated inputs."""

import numpy as np
import pandas as pd

from companion.book.tables import readings as reading_tables


def test_a_choice_of_vl_whose_line_1_prunes_an_arm():
    b4 = (np.array([-0.5, -0.25]), np.array([0.4, 0.4]))
    b3 = (np.array([-1.0, -2.0]), np.array([0.6, 0.7]))
    row = reading_tables.vl_choice_row(-4.0, 1.0, b4, b3, np.array([True, False]))
    assert row == {"Vₗ": -4.0, "Vᵤ": 1.0, "l₀": -0.5, "l₁": -0.25, "h, bound (4)": 0.4,
                   "h₀, bound (3)": 0.6, "h₁, bound (3)": 0.7, "line 1 prunes": "yes"}
    assert isinstance(row["l₀"], np.floating)   # the numbers pass through as they are


def test_a_choice_of_vl_whose_line_1_prunes_nothing_makes_a_table_row():
    b4 = ([-3.0, -2.0], [0.3, 0.3])
    b3 = ([-9.0, -9.0], [0.5, 0.8])
    rows = {"reward range": reading_tables.vl_choice_row(-7.9, 1.0, b4, b3, np.array([False, False]))}
    frame = pd.DataFrame(rows).T
    assert frame.loc["reward range", "line 1 prunes"] == "no"
    assert list(frame.columns) == ["Vₗ", "Vᵤ", "l₀", "l₁", "h, bound (4)", "h₀, bound (3)",
                                   "h₁, bound (3)", "line 1 prunes"]
    assert frame.loc["reward range", ["l₀", "l₁"]].astype(float).tolist() == [-3.0, -2.0]


def test_the_simulators_deviations_as_a_markdown_list():
    text = reading_tables.deviations_markdown(7, 0.95, 0.25, 3.0)
    lines = text.split("\n")
    assert len(lines) == 6 and all(line.startswith("- **") for line in lines)
    assert [line.split("**")[1] for line in lines] == [
        "physics", "track geometry", "contact", "episode end on contact", "discount", "speed limits"]
    assert lines[3] == ("- **episode end on contact**: after MAX_CONTACTS = 7 contact steps (not in the "
                        "paper), so a car cannot collect -0.08 for hundreds of steps")
    assert lines[4] == ("- **discount**: the return V is discounted with γ = 0.95; "
                        "the paper writes γ ≤ 1 without a value")
    assert lines[5] == "- **speed limits**: speed in [0.25, 3.0] units/step: a car cannot stand still"


def test_what_the_paper_gives_no_number_for():
    frame = reading_tables.unstated_frame(episodes=120, trials=6, gamma=0.99, oracle_steps=250000,
                                          silhouette_tol=0.02, min_finish_rate=0.9, margin=0.05)
    assert list(frame.columns) == ["this companion"]
    said = frame["this companion"]
    assert len(said) == 13
    assert said["horizon of the transfer experiment (episodes)"] == 120
    assert isinstance(said["horizon of the transfer experiment (episodes)"], int)
    assert said["discount γ"] == 0.99 and isinstance(said["discount γ"], float)
    assert said["trials per curve"] == "6 (the paper's Fig. 2b caption: 10)"
    assert said["the oracle"] == "PPO, 250,000 steps, the better of two starts"
    assert said["number of clusters K"].endswith(
        "ours: the smallest K whose mean silhouette is within 0.02 of the best (chapter 06)")
    assert said["how good an expert must be"] == (
        "the paper: it 'approximately solves' its track; ours: it finishes 90% of its own "
        "track's episodes and comes within 0.05 of the best scripted driver of that track (chapter 05)")
