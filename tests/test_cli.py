"""The command line: every stage runs under the ci profile, user errors are one line,
other failures exit non-zero with the real message."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from companion.cli import commands as cli
import companion.verify.check
from companion import verify
from companion.pipeline import profiles

EXPECTED_KEYS = {"experts": {"0", "1"}, "dataset": {"n_episodes", "returns"}, "basis": {"k", "accuracy"},
                 "table2": {"arms", "v_min", "v_max"}, "oracle": {"oracle_value", "steps"},
                 "transfer": {"methods", "claims", "trials"}, "study": {"bandit", "racing"}, "all": {"stages"},
                 "check": {"ok", "moved", "mode"}, "readme": {"current"}, "draws": {"draws", "pooled", "provenance"}}
CI = profiles.Config("ci")
EXTRA_ARGS = {"readme": ["--check"],   # a test must not rewrite the README
              "draws": ["--seeds", "0"]}   # the book's own draw: built for the other stages already


@pytest.mark.parametrize("stage", list(EXPECTED_KEYS))
def test_each_stage_runs_under_ci(stage, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("COMPANION_JOBS", "2")      # the real environment exists in worker processes
    if stage == "check":    # no reference yet: this build's numbers are written as one (in a tmp folder)
        monkeypatch.setattr(verify.files, "FOLDER", tmp_path / "results")
    if stage == "readme":   # a copy of the README whose claims are current
        _readme_copy(tmp_path, monkeypatch, current=True)
    out = tmp_path / f"{stage}.json"
    rc = cli.main([stage, "--profile", "ci", "--json", str(out), *EXTRA_ARGS.get(stage, [])])
    assert rc == 0
    doc = json.loads(out.read_text())
    assert EXPECTED_KEYS[stage] <= set(doc), set(doc)
    assert f"json: {out}" in capsys.readouterr().out
    if stage == "check":
        assert doc["ok"] is True and doc["moved"] == [] and doc["mode"] == "exact", doc["mode"]
        assert [p.name for p in (tmp_path / "results").iterdir()] == [verify.files.path(CI).name]
    if stage == "readme":
        assert doc["current"] is True


# ---- check and readme: each outcome from inputs the test sets up ---------------------------

def _readme_copy(tmp_path, monkeypatch, current: bool):
    """A copy of the README, its claims block made current from the committed reference
    (or left stale), that ``python -m companion readme`` reads and writes instead of the
    repository's."""
    readme = tmp_path / "README.md"
    readme.write_text(verify.readme.README.read_text())
    sync = verify.readme.sync_readme
    sync(readme=readme)
    if not current:
        text = readme.read_text()
        readme.write_text(text.replace(verify.readme.END, "- *a claim the results do not make*\n" + verify.readme.END))
    monkeypatch.setattr(verify.readme, "sync_readme", lambda check=False: sync(check=check, readme=readme))
    return readme


@pytest.mark.parametrize("check, current, rc", [(True, True, 0), (True, False, 1), (False, False, 0)])
def test_readme_says_whether_its_claims_are_current(check, current, rc, tmp_path, monkeypatch, capsys):
    readme = _readme_copy(tmp_path, monkeypatch, current=current)
    before = readme.read_text()
    out = tmp_path / "readme.json"
    assert cli.main(["readme", "--json", str(out), *(["--check"] if check else [])]) == rc
    assert json.loads(out.read_text()) == {"current": current}
    if check:   # --check never writes
        assert readme.read_text() == before
        said = capsys.readouterr().out
        assert ("are current" in said) == current and ("differ" in said) == (not current)
    else:
        assert "a claim the results do not make" not in readme.read_text()
        assert verify.readme.sync_readme(check=True) is True


COMMITTED = sorted((verify.readme.REPO / "results").glob("reference-ci-*.json"))


@pytest.fixture
def headline(tmp_path, monkeypatch):
    """``check`` without a pipeline run: the fresh headline is a committed ci reference,
    and the reference folder a tmp folder the test fills. Returns (fresh, folder)."""
    fresh = {k: v for k, v in json.loads(COMMITTED[0].read_text()).items() if k != "provenance"}
    folder = tmp_path / "results"
    folder.mkdir()
    monkeypatch.setattr(verify.files, "FOLDER", folder)
    monkeypatch.setattr(verify.check, "table2", lambda config: None)
    monkeypatch.setattr(verify.check, "run_experiment", lambda config, **kw: None)
    monkeypatch.setattr(verify.check, "collect", lambda t, r: json.loads(json.dumps(fresh)))
    monkeypatch.setattr(verify.check, "draws_path", lambda config, fingerprint=None: None)
    return fresh, folder


def _write(path, ref: dict) -> None:
    """A reference file as ``check --update`` writes it: made by this code (its provenance)."""
    path.write_text(json.dumps({**ref, "provenance": verify.provenance.provenance()}))


def _check(tmp_path, *args) -> tuple[int, dict]:
    out = tmp_path / "check.json"
    rc = cli.main(["check", "--profile", "ci", "--json", str(out), *args])
    return rc, json.loads(out.read_text())


@pytest.mark.parametrize("moved", [0.0, 0.5])
def test_check_on_this_kind_of_cpu_is_exact(moved, headline, tmp_path, capsys):
    fresh, folder = headline
    ref = json.loads(json.dumps(fresh))
    ref["oracle_value"] += moved
    _write(verify.files.path(CI), ref)
    rc, doc = _check(tmp_path)
    assert doc["mode"].startswith("exact: the same numerics"), doc["mode"]
    if moved:
        assert rc == 1 and doc["ok"] is False
        assert [m["quantity"] for m in doc["moved"]] == ["oracle value"]
        assert doc["moved"][0]["difference"] == pytest.approx(-moved)
        assert "--update" in capsys.readouterr().out
    else:
        assert rc == 0 and doc["ok"] is True and doc["moved"] == []


@pytest.mark.parametrize("moved, rc", [(0.01, 0), (0.5, 1)])   # the oracle's tolerance is 0.03
def test_check_against_another_kind_of_cpu_allows_the_noise(moved, rc, headline, tmp_path):
    fresh, folder = headline
    ref = json.loads(json.dumps(fresh))
    ref["numerics"] = {**ref["numerics"], "cpu_vendor": "OtherVendor", "torch": "0.0+other"}   # other kernels
    ref["oracle_value"] += moved
    _write(folder / "reference-ci-OtherVendor-sse2.json", ref)
    assert not verify.files.path(CI).exists()
    got, doc = _check(tmp_path)
    assert got == rc and doc["mode"].startswith("another machine"), doc["mode"]
    assert [m["quantity"] for m in doc["moved"]] == ([] if rc == 0 else ["oracle value"])


def test_check_update_writes_this_kind_of_cpu_file(headline, tmp_path, capsys):
    fresh, folder = headline
    rc = cli.main(["check", "--profile", "ci", "--update"])
    assert rc == 0 and f"reference results written: {verify.files.path(CI)}" in capsys.readouterr().out
    written = json.loads(verify.files.path(CI).read_text())
    assert {k: v for k, v in written.items() if k != "provenance"} == fresh


def test_every_stage_is_tested():
    assert set(cli.STAGES) == set(EXPECTED_KEYS)


def test_a_bad_profile_is_one_line(monkeypatch, capsys):
    monkeypatch.setenv("COMPANION_PROFILE", "bogus")
    assert cli.main(["table2"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "profile='bogus'" in err


def test_an_unreachable_scheduler_is_one_line(capsys):
    assert cli.main(["transfer", "--profile", "ci", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "cannot reach the scheduler" in err


def test_a_missing_json_folder_is_one_line(tmp_path, capsys):
    assert cli.main(["table2", "--profile", "ci", "--json", str(tmp_path / "no" / "t.json")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_a_real_failure_exits_non_zero_with_its_message(monkeypatch, capsys):
    def broken(args):
        raise ImportError("No module named 'the_real_cause'")

    monkeypatch.setitem(cli.STAGES, "table2", (broken, "broken"))
    assert cli.main(["table2", "--profile", "ci"]) == 1
    err = capsys.readouterr().err
    assert "the_real_cause" in err and "Traceback" in err


def test_background_stages_run_in_a_child_and_a_failure_is_seen(monkeypatch):
    import dataclasses

    assert cli._start_background(profiles.Config("ci", jobs=1)) == []        # one job: nothing beside
    monkeypatch.setattr(cli, "BACKGROUND", (dataclasses.astuple, profiles.check_profile))
    done = cli._start_background(profiles.Config("ci", jobs=2))
    for proc in done:
        proc.join()
    # astuple(config) returns its fields; check_profile(config) raises: a Config is not a name
    assert [p.exitcode for p in done] == [0, 1]


def test_every_python_snippet_of_the_makefile_runs():
    """The Makefile's one-line ``$(PY) -c '...'`` snippets (e.g. make draws' file name) run
    against the package as it is: a renamed function or a changed signature fails here,
    not in a user's make draws."""
    import re

    makefile = (Path(__file__).resolve().parents[1] / "Makefile").read_text()
    # the ones that print a value (the lab's settings writer edits a file: left out)
    snippets = [c for c in re.findall(r"\$\(PY\) -c '([^'\n]+)'", makefile) if "print(" in c]
    assert snippets, "no $(PY) -c snippet found in the Makefile: update this test"
    for code in snippets:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, f"{code}\n{out.stderr[-2000:]}"
