"""companion.studies.draws without running the chain: file names per kind of CPU, which
draws the chapter may show (for_book's sources), and pooling with the draw as the unit."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from companion import stats
from companion.book import reference, tables
from companion.studies import draws

INTEL = {"cpu_vendor": "GenuineIntel", "cpu_isa": "avx512", "torch": "x"}
AMD = {"cpu_vendor": "AuthenticAMD", "cpu_isa": "avx2", "torch": "x"}
CLAIM = {"statistic": "V(a) - V(b)", "side": ">0", "threshold": 0.0, "unit": "", "lo": 0.0, "hi": 0.2,
         "verdict": "holds"}


def _summary(seed: int, estimate: float, fp: dict, code: str = "c0") -> dict:
    arms = {f"mu_{k}": {"E[V|mu_k]": 0.5 - 0.3 * k, "E[V|do(mu_k)]": 0.1 * k, "E[V|do(expert)]": 0.1 * k,
                        "l_k": -2.0, "h_k eq. (4)": 0.39} for k in (0, 1)}
    claim = dict(CLAIM, estimate=estimate, lo=estimate - 0.01, hi=estimate + 0.01,
                 verdict="holds" if estimate > 0.01 else "not established")
    return {"seed": seed, "profile": "full", "numerics": fp, "code": code,
            "experts": {str(u): {"accepted": True, "runs_needed": 1, "own_track_return": 0.4,
                                 "reference": 0.45, "finish_rate": 1.0} for u in (0, 1)},
            "trap": {"experts": True, "clones": seed != 1},
            "headline": {"table2": arms, "claims": {"less regret than direct imitation": claim}}}


def _doc(summaries: list[dict], fp: dict, date: str = "2026-01-01") -> str:
    return json.dumps({"profile": "full", "draws": summaries, "provenance": {"numerics": fp, "date": date}})


def test_machine_names_the_kind_of_cpu_and_each_kind_has_its_own_file():
    assert draws.machine(AMD) == "AuthenticAMD-avx2"
    assert draws.file("full", AMD).name == "draws-full-AuthenticAMD-avx2.json"
    assert draws.file("full", INTEL) != draws.file("full", AMD)
    assert draws.file("ci", AMD).name.startswith("draws-ci-")


@pytest.fixture
def repo(tmp_path, monkeypatch):
    """A results folder of its own, the full profile's draws read from files, this
    machine an AMD one, and this build's draw of seed 0 a fixed summary."""
    (tmp_path / "results").mkdir()
    monkeypatch.setattr(draws, "REPO", tmp_path)
    monkeypatch.setattr(draws.numerics, "fingerprint", lambda: AMD)
    fresh = _summary(0, 0.1, AMD)
    monkeypatch.setattr(draws, "draw", lambda config, progress=None: copy.deepcopy(fresh))
    return tmp_path / "results", fresh


def test_for_book_without_any_file_shows_nothing(repo):
    assert draws.for_book("full")["source"] == "missing"


def test_for_book_shows_this_machines_file_only_while_its_draw_is_this_build(repo):
    folder, fresh = repo
    mine = folder / "draws-full-AuthenticAMD-avx2.json"
    mine.write_text(_doc([fresh, _summary(1, 0.2, AMD), _summary(2, 0.3, AMD)], AMD))
    found = draws.for_book("full")
    assert found["source"] == "file" and [s["seed"] for s in found["summaries"]] == [0, 1, 2]
    # the file's draw 0 from other code: its numbers differ from this build's
    mine.write_text(_doc([_summary(0, 0.11, AMD), _summary(1, 0.2, AMD)], AMD))
    found = draws.for_book("full")
    assert found["source"] == "stale" and found["summaries"] == []


def test_for_book_shows_another_machines_draws_of_this_code_beside_this_build(repo):
    folder, fresh = repo
    other = [_summary(s, 0.05 * (s + 1), INTEL) for s in range(3)]
    (folder / "draws-full-GenuineIntel-avx512.json").write_text(_doc(other, INTEL))
    found = draws.for_book("full")
    # another kind of CPU, the same code: shown as that machine's draws, this build beside
    assert found["source"] == "other machine"
    assert [s["numerics"] for s in found["summaries"]] == [INTEL] * 3
    assert found["fresh"] == fresh and found["pooled"]["draws"] == 3
    # made by other code: not shown
    (folder / "draws-full-GenuineIntel-avx512.json").write_text(
        _doc([dict(s, code="c1") for s in other], INTEL))
    assert draws.for_book("full")["source"] == "stale"


def test_pooled_takes_the_draw_as_the_unit():
    summaries = [_summary(s, e, AMD) for s, e in enumerate((0.10, 0.12, 0.11, 0.13, 0.09))]
    p = draws.pooled(summaries)
    c = p["claims"]["less regret than direct imitation"]
    assert c["per_draw"] == [0.10, 0.12, 0.11, 0.13, 0.09]
    assert c["estimate"] == pytest.approx(0.11) and c["lo"] < 0.11 < c["hi"]
    assert c["verdict"] == "holds" and c["holds_in"] == 5
    assert p["trap"] == {"experts": 5, "clones": 4}
    # draws that disagree in sign establish nothing, whatever each draw's own verdict
    mixed = draws.pooled([_summary(s, e, AMD) for s, e in enumerate((0.10, -0.12, 0.11))])
    assert mixed["claims"]["less regret than direct imitation"]["verdict"] == "not established"


def test_a_claim_not_established_over_draws_says_how_many_draws_would_settle_it():
    estimates = (0.10, -0.12, 0.11)
    doc = {"draws": [_summary(s, e, AMD) for s, e in enumerate(estimates)]}
    c = draws.pooled(doc["draws"])["claims"]["less regret than direct imitation"]
    n = c["draws_needed"]
    # a list of one claim here, so its Bonferroni level is 5%
    assert n == stats.trials_needed(np.array(estimates)) > len(estimates)
    assert draws.settle(c) == ("establish", n)   # the mean, 0.03, is on the claim's side
    row = tables.draws_claims_frame(draws.pooled(doc["draws"])).iloc[0]
    assert row["draws to settle it (80% power)"] == f"{int(n):,} draws to establish"
    assert f"at this effect about {int(n):,} draws would establish it" in reference.draws_block(doc)
    # an effect on the other side of the claim's threshold would refute it
    assert draws.settle(dict(c, estimate=-0.03)) == ("refute", n)
    # a claim that holds over its draws is settled: nothing to say
    settled = {"draws": [_summary(s, e, AMD) for s, e in enumerate((0.10, 0.12, 0.11))]}
    assert draws.settle(draws.pooled(settled["draws"])["claims"]["less regret than direct imitation"]) is None
    assert "would establish" not in reference.draws_block(settled)


def test_a_committed_draws_file_of_this_code_has_the_pooled_block_this_code_computes():
    """The file's pooled block is derived from its draws: where the draws were made by
    the code a build runs (the same digest), the block must be what pooled() gives now,
    so a changed pooling cannot leave a stale block behind (make draws rewrites it)."""
    checked = 0
    for path in draws.files("full") + draws.files("ci"):
        doc = json.loads(path.read_text())
        if not all(d.get("code") == draws.code() for d in doc["draws"]):
            continue
        assert json.loads(json.dumps(draws.pooled(doc["draws"]))) == doc["pooled"], path.name
        assert all("readings" in d for d in doc["draws"]), path.name   # the other reading too
        checked += 1
    if not checked:   # the stages' code changed since make draws last ran: chapter 11 says so
        pytest.skip("no committed draws file was made by this code")
