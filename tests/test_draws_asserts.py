"""Chapter 11's asserts can fail: companion.studies.draws.check_pooled (and check_claims,
by_draw), which the chapter calls, recompute every pooled number from the draws by
another route, and a deliberately broken draws input (a claim's per-draw sign flipped, a
count altered, a pooled number changed) makes them fail. The chapter's own assert cell is
executed here on the same inputs."""

from __future__ import annotations

import copy
from pathlib import Path
from types import SimpleNamespace

import jupytext
import numpy as np
import pytest

from companion.studies import draws, readings

import draws_fixtures

CHAPTER = Path(__file__).resolve().parents[1] / "notebooks" / "11_draws.md"


@pytest.fixture
def good():
    s = draws_fixtures.summaries()
    return s, draws.pooled(s)


def _chapter_asserts() -> str:
    """The source of chapter 11's cell that asserts the pooled numbers."""
    cells = [c.source for c in jupytext.read(CHAPTER).cells
             if c.cell_type == "code" and "draws.check_pooled(" in c.source]
    assert len(cells) == 1, "chapter 11 has one cell that calls draws.check_pooled"
    return cells[0]


def _run_chapter(pooled: dict, summaries: list[dict]) -> None:
    budget = SimpleNamespace(seeds=tuple(s["seed"] for s in summaries))
    exec(_chapter_asserts(), {"shown": True, "pooled": pooled, "summaries": summaries, "budget": budget,
                              "draws": draws, "np": np})


def test_consistent_draws_pass_the_checks_and_the_chapters_cell(good):
    summaries, pooled = good
    draws.check_pooled(pooled, summaries)
    _run_chapter(pooled, summaries)
    assert set(draws.by_draw(summaries)) == set(draws_fixtures.MEANS)
    assert draws.by_draw(summaries, "readings")[readings.GAIN][1] == summaries[1]["readings"][readings.GAIN]
    draws.check_claims(draws.pooled_readings(summaries), draws.by_draw(summaries, "readings"), [0, 1, 2])


def test_a_per_draw_sign_flipped_in_the_draws_file_fails(good):
    # the chapter pools the file's draws anew, so the pooled block agrees with the broken
    # draw; the draw itself does not: its estimate leaves its own interval
    summaries = copy.deepcopy(good[0])
    claim = summaries[1]["headline"]["claims"]["final_vs_di"]
    claim["estimate"] = -claim["estimate"]
    pooled = draws.pooled(summaries)
    with pytest.raises(AssertionError, match="final_vs_di, draw 1: its estimate .* outside its own interval"):
        draws.check_pooled(pooled, summaries)
    with pytest.raises(AssertionError):
        _run_chapter(pooled, summaries)


def test_a_draw_mirrored_with_its_verdict_kept_fails(good):
    summaries = copy.deepcopy(good[0])
    c = summaries[2]["headline"]["claims"]["final_vs_di"]
    c["estimate"], c["lo"], c["hi"] = -c["estimate"], -c["hi"], -c["lo"]   # still "holds"
    with pytest.raises(AssertionError, match="final_vs_di, draw 2: verdict 'holds'"):
        draws.check_pooled(draws.pooled(summaries), summaries)


def test_a_sign_flipped_in_the_pooled_block_fails(good):
    summaries, pooled = copy.deepcopy(good[0]), copy.deepcopy(good[1])
    pooled["claims"]["regret_vs_di"]["per_draw"][0] *= -1
    with pytest.raises(AssertionError, match="regret_vs_di: pooled per-draw numbers"):
        _run_chapter(pooled, summaries)


@pytest.mark.parametrize("key, value, message", [
    ("holds_in", 2, "pooled per-draw numbers"), ("refuted_in", 0, "pooled per-draw numbers"),
    ("estimate", 0.3, "pooled"), ("hi", 2.0, "pooled"), ("between_sd", 0.0, "pooled"),
    ("i2", 0.5, "heterogeneity"), ("re_estimate", 0.0, "heterogeneity"), ("se_draws", 2, "standard error"),
    ("verdict", "holds", "Holm p"), ("holm_p", 0.01, "Holm p")])
def test_an_altered_count_or_number_fails(good, key, value, message):
    summaries, pooled = copy.deepcopy(good[0]), copy.deepcopy(good[1])
    pooled["claims"]["half_gap"][key] = value
    with pytest.raises(AssertionError, match=message):
        draws.check_pooled(pooled, summaries)


def test_altered_seeds_trap_or_readings_fail(good):
    summaries, pooled = good
    with pytest.raises(AssertionError, match="seeds"):
        draws.check_pooled(dict(pooled, trap={"experts": 3, "clones": 3}), summaries)
    broken = copy.deepcopy(summaries)
    g = broken[0]["readings"][readings.GAIN]
    g["verdict"] = "refuted" if g["estimate"] > 0 else "holds"   # a verdict on the wrong side
    with pytest.raises(AssertionError, match=readings.GAIN):
        draws.check_pooled(draws.pooled(broken), broken)


def test_a_claim_without_spread_over_draws_stays_in_its_holm_list(good):
    # every draw the same estimate: the t test's p is 0 (as companion.stats gives it), and
    # the claim counts in its list's Holm family, so the others' Holm p are checked right
    summaries = copy.deepcopy(good[0])
    for s in summaries:
        s["headline"]["claims"]["regret_vs_di"] |= {"estimate": -10.0, "lo": -12.0, "hi": -8.0}
    pooled = draws.pooled(summaries)
    assert pooled["claims"]["regret_vs_di"]["p_value"] == 0.0
    draws.check_pooled(pooled, summaries)
