"""companion.studies.draws without running the chain: file names per kind of CPU, which
draws the chapter may show (for_book's sources), and pooling with the draw as the unit."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from companion import stats
import companion.verify.check
from companion import verify
from companion.book.tables import draws as draw_tables
from companion.pipeline import profiles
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
            "headline": {"table2": arms, "claims": {"regret_vs_di": claim}}}


def _doc(summaries: list[dict], fp: dict, date: str = "2026-01-01") -> str:
    return json.dumps({"profile": "full", "draws": summaries, "provenance": {"numerics": fp, "date": date}})


def test_machine_names_the_kind_of_cpu_and_each_kind_has_its_own_file():
    assert draws.machine(AMD) == "AuthenticAMD-avx2"
    assert draws.file(profiles.Config("full"), AMD).name == "draws-full-AuthenticAMD-avx2.json"
    assert draws.file(profiles.Config("full"), INTEL) != draws.file(profiles.Config("full"), AMD)
    assert draws.file(profiles.Config("ci"), AMD).name.startswith("draws-ci-")


@pytest.fixture
def repo(tmp_path, monkeypatch):
    """A results folder of its own, the full profile's draws read from files, this
    machine an AMD one, and this build's draw of seed 0 a fixed summary."""
    (tmp_path / "results").mkdir()
    monkeypatch.setattr(draws, "REPO", tmp_path)
    monkeypatch.setattr(draws.numerics, "fingerprint", lambda: AMD)
    fresh = _summary(0, 0.1, AMD)
    monkeypatch.setattr(draws, "draw", lambda config: copy.deepcopy(fresh))
    return tmp_path / "results", fresh


def test_for_book_without_any_file_shows_nothing(repo):
    assert draws.for_book(profiles.Config("full"))["source"] == "missing"


def test_for_book_shows_this_machines_file_only_while_its_draw_is_this_build(repo):
    folder, fresh = repo
    mine = folder / "draws-full-AuthenticAMD-avx2.json"
    mine.write_text(_doc([fresh, _summary(1, 0.2, AMD), _summary(2, 0.3, AMD)], AMD))
    found = draws.for_book(profiles.Config("full"))
    assert found["source"] == "file" and [s["seed"] for s in found["summaries"]] == [0, 1, 2]
    # the file's draw 0 from other code: its numbers differ from this build's
    mine.write_text(_doc([_summary(0, 0.11, AMD), _summary(1, 0.2, AMD)], AMD))
    found = draws.for_book(profiles.Config("full"))
    assert found["source"] == "stale" and found["summaries"] == []


def test_for_book_shows_another_machines_draws_of_this_code_beside_this_build(repo):
    folder, fresh = repo
    other = [_summary(s, 0.05 * (s + 1), INTEL) for s in range(3)]
    (folder / "draws-full-GenuineIntel-avx512.json").write_text(_doc(other, INTEL))
    found = draws.for_book(profiles.Config("full"))
    # another kind of CPU, the same code: shown as that machine's draws, this build beside
    assert found["source"] == "other machine"
    assert [s["numerics"] for s in found["summaries"]] == [INTEL] * 3
    assert found["fresh"] == fresh and found["pooled"]["draws"] == 3
    # made by other code: not shown
    (folder / "draws-full-GenuineIntel-avx512.json").write_text(
        _doc([dict(s, code="c1") for s in other], INTEL))
    assert draws.for_book(profiles.Config("full"))["source"] == "stale"


def test_pooled_takes_the_draw_as_the_unit():
    summaries = [_summary(s, e, AMD) for s, e in enumerate((0.10, 0.12, 0.11, 0.13, 0.09))]
    p = draws.pooled(summaries)
    c = p["claims"]["regret_vs_di"]
    assert c["per_draw"] == [0.10, 0.12, 0.11, 0.13, 0.09]
    assert c["estimate"] == pytest.approx(0.11) and c["lo"] < 0.11 < c["hi"]
    assert c["verdict"] == "holds" and c["holds_in"] == 5
    assert p["trap"] == {"experts": 5, "clones": 4}
    # draws that disagree in sign establish nothing, whatever each draw's own verdict
    mixed = draws.pooled([_summary(s, e, AMD) for s, e in enumerate((0.10, -0.12, 0.11))])
    assert mixed["claims"]["regret_vs_di"]["verdict"] == "not established"


def test_a_claim_not_established_over_draws_says_how_many_draws_would_settle_it():
    estimates = (0.10, -0.12, 0.11)
    doc = {"draws": [_summary(s, e, AMD) for s, e in enumerate(estimates)]}
    c = draws.pooled(doc["draws"])["claims"]["regret_vs_di"]
    n = c["draws_needed"]
    # a list of one claim here, so its Bonferroni level is 5%
    assert n == stats.trials_needed(np.array(estimates)) > len(estimates)
    assert draws.settle(c) == ("establish", n)   # the mean, 0.03, is on the claim's side
    row = draw_tables.draws_claims_frame(draws.pooled(doc["draws"])).iloc[0]
    # the size of a future study, said as such wherever it is shown, never as a verdict
    assert row[draw_tables.FUTURE] == f"{int(n):,} draws to establish it"
    assert "future study" in draw_tables.FUTURE and "not a verdict" in draw_tables.FUTURE
    assert (f"the size of a future study, not a verdict: at this effect about {int(n):,} draws would "
            "have 80% power to establish it") in verify.readme.draws_block(doc)
    # an effect on the other side of the claim's threshold would refute it
    assert draws.settle(dict(c, estimate=-0.03)) == ("refute", n)
    # a claim that holds over its draws is settled: nothing to say
    settled = {"draws": [_summary(s, e, AMD) for s, e in enumerate((0.10, 0.12, 0.11))]}
    assert draws.settle(draws.pooled(settled["draws"])["claims"]["regret_vs_di"]) is None
    assert "would establish" not in verify.readme.draws_block(settled)


def test_a_committed_draws_file_has_the_pooled_block_this_code_computes():
    """The file's pooled block is derived from its draws, so it must be what pooled() gives
    now: a changed pooling cannot leave a stale block behind (make draws rewrites it)."""
    found = draws.files(profiles.Config("full")) + draws.files(profiles.Config("ci"))
    assert found, "no committed draws file"
    for path in found:
        doc = json.loads(path.read_text())
        assert json.loads(json.dumps(draws.pooled(doc["draws"]))) == doc["pooled"], path.name
        assert all("readings" in d for d in doc["draws"]), path.name   # the other reading too


def test_every_committed_results_file_was_made_by_this_code():
    """Each committed draws and reference file carries the digest of the code it was made
    by; it must be this code's (make draws, check --update), so that no page or check
    reads the numbers of older code as if this code had made them."""
    here = draws.code()
    found = sorted(draws.results_folder(profiles.Config("full")).glob("*.json"))
    assert found
    stale = {p.name: verify.provenance.file_code(json.loads(p.read_text())) for p in found}
    assert {name: code for name, code in stale.items() if code != here} == {}, f"this code is {here}"


def test_the_code_digest_is_the_same_under_every_numerics():
    from companion.pipeline import artifacts

    before = draws.code()
    artifacts._numerics_identity.cache_clear()
    try:
        with pytest.MonkeyPatch.context() as m:
            m.setattr(draws.numerics, "fingerprint", lambda: INTEL)
            assert draws.code() == before
    finally:
        artifacts._numerics_identity.cache_clear()


def test_for_book_names_a_damaged_file_and_shows_nothing(repo):
    folder, fresh = repo
    mine = folder / "draws-full-AuthenticAMD-avx2.json"
    for text in ("{ not json", json.dumps({"draws": []}), json.dumps([1, 2])):
        mine.write_text(text)
        found = draws.for_book(profiles.Config("full"))
        assert found["source"] == "damaged" and found["summaries"] == [] and found["pooled"] is None
        assert mine.name in found["why"] and "make draws" in found["why"]


def test_for_book_says_why_a_file_is_stale_or_missing(repo):
    folder, fresh = repo
    found = draws.for_book(profiles.Config("full"))
    assert found["source"] == "missing" and "make draws" in found["why"]
    mine = folder / "draws-full-AuthenticAMD-avx2.json"
    mine.write_text(_doc([dict(fresh, code="old"), _summary(1, 0.2, AMD, code="old")], AMD))
    found = draws.for_book(profiles.Config("full"))
    assert found["source"] == "stale" and "other code" in found["why"] and "old" in found["why"]
    # the same code, a number moved beyond nine digits: not this build's draw, and the
    # first differing number is named
    moved = copy.deepcopy(fresh)
    moved["headline"]["claims"]["regret_vs_di"]["estimate"] += 1e-6
    mine.write_text(_doc([moved, _summary(1, 0.2, AMD)], AMD))
    found = draws.for_book(profiles.Config("full"))
    assert found["source"] == "stale" and "estimate" in found["why"]


def test_for_book_takes_a_last_digit_difference_for_the_same_draw(repo):
    """Under one numerics identity NumPy's own SIMD loops may still sum in another order:
    the same draw to nine digits is the same draw, and raw CPU flags do not matter."""
    folder, fresh = repo
    twin = copy.deepcopy(fresh)
    twin["headline"]["claims"]["regret_vs_di"]["estimate"] *= 1 + 1e-14
    twin["numerics"] = dict(AMD, cpu_isa="avx512")   # an AMD CPU with AVX-512: MKL's path is AVX2
    (folder / "draws-full-AuthenticAMD-avx2.json").write_text(_doc([twin, _summary(1, 0.2, AMD)], AMD))
    found = draws.for_book(profiles.Config("full"))
    assert found["source"] == "file" and found["fresh"] is None


def test_for_book_shows_a_file_without_this_seed_with_this_build_beside(repo, monkeypatch):
    folder, fresh = repo
    (folder / "draws-full-AuthenticAMD-avx2.json").write_text(
        _doc([_summary(1, 0.2, AMD), _summary(2, 0.3, AMD)], AMD))
    found = draws.for_book(profiles.Config("full"))
    assert found["source"] == "file" and found["fresh"] == fresh and "no draw" in found["why"]


def test_the_draws_source_can_be_forced(monkeypatch, tmp_path):
    assert draws.live(profiles.Config("ci", draws="files")) is False
    assert draws.live(profiles.Config("full", draws="live")) is True
    assert draws.live(profiles.Config("ci")) is True and draws.live(profiles.Config("full")) is False
    # an entry point reads both switches from the environment
    monkeypatch.setenv(profiles.DRAWS_VAR, "files")
    monkeypatch.setenv(profiles.RESULTS_VAR, str(tmp_path))
    config = profiles.Config.from_env("ci")
    assert draws.live(config) is False and draws.results_folder(config) == tmp_path
    monkeypatch.setenv(profiles.DRAWS_VAR, "sometimes")
    with pytest.raises(ValueError, match="COMPANION_DRAWS='sometimes'"):
        profiles.Config.from_env("ci")


def test_stale_names_each_results_file_of_other_code_in_one_line(tmp_path, monkeypatch):
    monkeypatch.setattr(verify.files, "FOLDER", tmp_path)
    full = profiles.Config("full", results=str(tmp_path))
    here = draws.code()
    (tmp_path / "reference-full-AuthenticAMD-avx2.json").write_text(json.dumps({"provenance": {"code": here}}))
    assert verify.provenance.stale(full) == []
    (tmp_path / "draws-full-AuthenticAMD-avx2.json").write_text(_doc([_summary(0, 0.1, AMD, code="old")], AMD))
    (tmp_path / "reference-full-GenuineIntel-avx512.json").write_text("{")
    lines = verify.provenance.stale(full)
    assert len(lines) == 2
    assert lines[0].startswith("reference-full-GenuineIntel-avx512.json cannot be read")
    assert "on a machine of numerics kind GenuineIntel-avx512" in lines[0]
    assert lines[1].startswith("draws-full-AuthenticAMD-avx2.json was made by other code (digest old")
    assert lines[1].endswith("run make draws") or "run make draws" in lines[1]


def test_check_names_each_stale_file_in_one_line_and_exits_3(monkeypatch, capsys):
    """A results file made by other code fails no build: check says which in one line and
    exits 3, which make book turns into its closing line (run make draws)."""
    import pandas as pd

    from companion.cli import commands as cli

    diff = pd.DataFrame({"quantity": ["oracle value"], "ok": [True]}).set_index("quantity")
    diff.attrs.update(reference="results/reference-ci-X.json", mode="exact")
    monkeypatch.setattr(verify.check, "check", lambda config, update=False: (True, diff))
    line = "draws-ci-X.json was made by other code (digest old; this code is new): run make draws"
    monkeypatch.setattr(verify.provenance, "stale", lambda config: [line])
    assert cli.main(["check", "--profile", "ci"]) == cli.STALE == 3
    out = capsys.readouterr().out.splitlines()
    assert [o for o in out if o.startswith("stale results file:")] == [f"stale results file: {line}"]
    monkeypatch.setattr(verify.provenance, "stale", lambda config: [])
    assert cli.main(["check", "--profile", "ci"]) == 0
    # moved results against a reference of this code still fail
    failed = diff.copy()
    failed["ok"] = False
    failed.attrs.update(diff.attrs)
    monkeypatch.setattr(verify.check, "check", lambda config, update=False: (False, failed))
    assert cli.main(["check", "--profile", "ci"]) == 1
