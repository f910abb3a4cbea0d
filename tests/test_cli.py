"""The command line: every stage runs under the ci profile, user errors are one line,
other failures exit non-zero with the real message."""

from __future__ import annotations

import json

import pytest

from companion.book import cli, reference
from companion.pipeline import profiles

EXPECTED_KEYS = {"experts": {"0", "1"}, "dataset": {"n_episodes", "returns"}, "basis": {"k", "accuracy"},
                 "table2": {"arms", "v_min", "v_max"}, "oracle": {"oracle_value", "steps"},
                 "transfer": {"methods", "claims", "trials"}, "study": {"bandit", "racing"}, "all": {"stages"},
                 "check": {"ok", "moved", "mode"}, "readme": {"current"}, "draws": {"draws", "pooled", "provenance"}}
EXTRA_ARGS = {"readme": ["--check"],   # a test must not rewrite the README
              "draws": ["--seeds", "0"]}   # the book's own draw: built for the other stages already


@pytest.mark.parametrize("stage", list(EXPECTED_KEYS))
def test_each_stage_runs_under_ci(stage, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("COMPANION_JOBS", "2")      # the real environment exists in worker processes
    out = tmp_path / f"{stage}.json"
    rc = cli.main([stage, "--profile", "ci", "--json", str(out), *EXTRA_ARGS.get(stage, [])])
    doc = json.loads(out.read_text())
    if stage == "check" and not reference.path("ci").exists():
        # a kind of CPU with no reference of its own: one more draw, which the ci profile's
        # few trials may move beyond the noise of another kind's numbers (the table says so)
        assert rc in (0, 1) and doc["mode"].startswith("another machine"), (rc, doc["mode"])
    else:
        assert rc == 0
    assert EXPECTED_KEYS[stage] <= set(doc), set(doc)
    assert f"json: {out}" in capsys.readouterr().out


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
    config = profiles.resolve("ci")
    assert cli._start_background(config, jobs=1) == []        # one job: nothing beside
    monkeypatch.setattr(cli, "BACKGROUND", (profiles.resolve, profiles.check_profile))
    done = cli._start_background(config, jobs=2)
    for proc in done:
        proc.join()
    # resolve(config) returns it; check_profile(config) raises: a Config is not a name
    assert [p.exitcode for p in done] == [0, 1]
