"""Chapter 04's tables (:mod:`companion.book.tables.racing`): the environment's constants,
its observation and the scripted drivers' results."""

import numpy as np
import pytest

from companion.book.tables import racing as racing_tables
from companion.racing import env as racing


def test_every_constant_with_its_value_as_the_book_prints_it():
    frame = racing_tables.constants_frame()
    assert list(frame.index) == list(racing.CONSTANTS)
    assert list(frame.columns) == ["value", "meaning", "from"]
    assert frame.loc["GAMMA", "value"] == "0.99" and frame.loc["MAX_STEPS", "value"] == "500"
    assert frame.loc["CURVE_STRAIGHTS", "value"] == "18, 4, 4, 9"   # a tuple, joined
    assert frame.loc["RAY_ANGLE", "value"] == "0.7854"              # pi / 4, four figures
    assert frame.loc["GAMMA", "meaning"] == racing.CONSTANTS["GAMMA"][0]


def test_the_observation_entries_with_their_bounds_and_values():
    frame = racing_tables.observation_frame()
    assert frame.index.name == "index" and list(frame.columns) == ["entry", "min", "max"]
    assert frame.loc[0, "entry"] == "heading" and frame.loc[0, "min"] == pytest.approx(-np.pi)
    assert frame.loc[1, "entry"] == "speed" and (frame.loc[1, "min"], frame.loc[1, "max"]) == (0.5, 2.0)
    obs = np.linspace(0, 0.9, len(racing.OBSERVATION))
    assert racing_tables.observation_frame(obs).loc[9, "value"] == pytest.approx(0.9)


def test_one_row_per_driver_and_track():
    stats = {("careful", 0): {"return": 0.5, "se": 0.01, "finish_rate": 1.0, "steps": 120.0, "contacts": 0.0},
             ("careful", 1): {"return": 0.2, "se": 0.02, "finish_rate": 0.75, "steps": 180.0, "contacts": 2.5}}
    frame = racing_tables.driver_frame(stats)
    assert frame.index.names == ["driver", "track"]
    assert list(frame.index) == [("careful", "U=0 (straight)"), ("careful", "U=1 (curved)")]
    assert frame.loc[("careful", "U=1 (curved)"), "finish rate"] == 0.75
    assert frame.loc[("careful", "U=1 (curved)"), "mean contact steps"] == 2.5
