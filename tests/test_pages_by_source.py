"""The pages that read a committed results file (chapter 11 and the landing page),
executed under each source of their draws with small fabricated files: the file of
this build's numerics kind, another kind's, one made by other code, one that cannot be
read, and none. Each run must execute without an error and say on the page what it
shows and why (the computed source is the chapters' own nbval run); and a file of this
build's kind with one claim's per-draw sign flipped must make chapter 11's asserts fail.

All runs share one kernel (each page's cells run from the top under each source, its
first cell building the Config from the environment set just before), so the imports
are paid once."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import jupytext
import nbclient
import pytest
from nbformat.v4 import new_code_cell

import companion.verify.check
from companion import verify
from companion.pipeline import numerics, profiles
from companion.studies import draws

ROOT = Path(__file__).resolve().parents[1]
PAGES = {"draws": ROOT / "notebooks" / "11_draws.md", "intro": ROOT / "book" / "intro.md"}
INTEL = {"cpu_vendor": "GenuineIntel", "cpu_isa": "avx512"}
CONFIG = profiles.Config("ci")
EXPECTED = {"file": ("read from", "equals this build's"),
            "other machine": ("read from", "other numerics"),
            "stale": ("not shown", "other code"),
            "damaged": ("not shown", "cannot be read"),
            "missing": ("not shown", "no draws file")}
"""source -> words the chapter's sentence on its draws must hold"""
RUNS = [("draws", s) for s in EXPECTED] + [("intro", "other machine"), ("intro", "missing"), ("draws", "broken")]
"""the last: this build's file with one claim's sign flipped in a draw the build does not
recompute (chapter 11's asserts must fail on it)"""


def _write(folder: Path, name: str, summaries: list[dict]) -> None:
    doc = {"profile": "ci", "draws": summaries, "pooled": draws.pooled(summaries),
           "provenance": verify.provenance.provenance()}
    (folder / name).write_text(json.dumps(doc))


def fabricate(source: str, folder: Path, summaries: list[dict]) -> None:
    """A results folder in which the ci draws come from ``source``."""
    folder.mkdir(parents=True)
    mine = f"draws-ci-{numerics.kind()}.json"
    if source == "file":
        _write(folder, mine, summaries)
    elif source == "other machine":
        other = [dict(copy.deepcopy(s), numerics={**s["numerics"], **INTEL}) for s in summaries]
        _write(folder, f"draws-ci-{numerics.kind(other[0]['numerics'])}.json", other)
    elif source == "stale":
        _write(folder, mine, [dict(s, code="0123456789abcdef") for s in summaries])
    elif source == "broken":   # a per-draw sign flipped, at a seed this build does not recompute
        broken = copy.deepcopy(summaries)
        claim = next(s for s in broken if s["seed"] != CONFIG.seed)["headline"]["claims"]["final_vs_di"]
        claim["estimate"] = -claim["estimate"]
        _write(folder, mine, broken)
    elif source == "damaged":
        (folder / mine).write_text('{"draws": [ this is not JSON')
    # missing: nothing


def _glued(cells, key: str) -> str:
    """The text a page glued under ``key`` (myst-nb keeps its name in the output's metadata)."""
    for cell in cells:
        for out in cell.get("outputs", []):
            if out.get("metadata", {}).get("scrapbook", {}).get("name") == key:
                data = {k.removeprefix("application/papermill.record/"): v for k, v in out["data"].items()}
                return data.get("text/markdown") or data.get("text/plain", "")
    raise KeyError(f"nothing glued under {key!r}")


@pytest.fixture(scope="module")
def executed(tmp_path_factory) -> dict:
    """(page, source) -> the executed cells, every run in one kernel."""
    summaries = draws.draws(CONFIG, CONFIG.budget(draws.BUDGETS).seeds)   # the ci stages, cached
    base = tmp_path_factory.mktemp("sources")
    nb = jupytext.read(PAGES["draws"])
    client = nbclient.NotebookClient(nb, timeout=900, kernel_name="python3",
                                     resources={"metadata": {"path": str(PAGES["draws"].parent)}})
    out = {}
    with client.setup_kernel():
        for i, (page, source) in enumerate(RUNS):
            folder = base / f"{i}"
            fabricate(source, folder, summaries)
            env = {profiles.RESULTS_VAR: str(folder), profiles.DRAWS_VAR: "files", profiles.ENV_VAR: "ci",
                   "COMPANION_PROGRESS": "0"}
            setup = new_code_cell(f"import os; os.environ.update({env!r}); os.chdir({str(PAGES[page].parent)!r})")
            client.execute_cell(setup, 0)
            cells = [c for c in jupytext.read(PAGES[page]).cells if c.cell_type == "code"]
            try:
                for j, cell in enumerate(cells):
                    client.execute_cell(cell, j + 1)
            except nbclient.exceptions.CellExecutionError as e:   # kept for the test to read
                cells = (cells[:j + 1], e)
            out[page, source] = cells
    return out


@pytest.mark.parametrize("source", list(EXPECTED))
def test_the_draws_chapter_says_what_it_shows_under_each_source(source, executed):
    cells = executed["draws", source]
    text = _glued(cells, "draw_source")
    assert all(words in text for words in EXPECTED[source]), (source, text)
    assert ("make draws" in text) == (source in ("stale", "damaged", "missing")), text
    shown = source in ("file", "other machine")
    assert (_glued(cells, "n_draws") not in ("—", "'—'")) == shown
    # another kind's draws are shown with this build's own draw beside them, not pooled
    assert ("this build's own draw is one more" in text) == (source == "other machine")


@pytest.mark.parametrize("source", ["other machine", "missing"])
def test_the_landing_page_builds_with_or_without_the_draws(source, executed):
    text = _glued(executed["intro", source], "trap_draws")
    assert ("chapter 11" in text) == (source == "missing"), text


def test_a_draws_file_with_a_sign_flipped_fails_the_chapters_asserts(executed):
    """The chapter pools the file's draws anew, so only a check of each draw against its
    own interval (companion.studies.draws.check_pooled) can see the flipped sign."""
    found = executed["draws", "broken"]
    assert isinstance(found, tuple), "chapter 11 ran to its end on a broken draws file"
    cells, error = found
    assert "draws.check_pooled(" in cells[-1].source
    assert "final_vs_di" in str(error) and "outside its own interval" in str(error)
