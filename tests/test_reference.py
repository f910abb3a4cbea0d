"""The reference check: a moved result or a changed verdict fails, with its row named."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from companion.book.claims import words

from companion.studies import errata
import companion.verify.check
from companion import verify
from companion.book.tables import transfer as transfer_tables
from companion.pipeline import profiles
from companion.racing import replay
from companion.bandit.model import example1
from standins import stand_in_setup, synthetic_result


def _doc():
    return {"profile": "ci", "trials": 4, "episodes": 40,
            "table2": {"mu_0": {"E[V|mu_k]": 0.5, "l_k": -2.0}, "mu_1": {"E[V|mu_k]": 0.25, "l_k": -5.0}},
            "oracle_value": 0.3, "basis_values": [-0.1, 0.2],
            "transfer": {"causal_ucb: final return": {"value": 0.2, "half_width": 0.02}},
            "claims": {"final_vs_di": {"estimate": 0.25, "lo": 0.2, "hi": 0.3, "verdict": "holds"}}}


def test_identical_results_pass():
    diff = verify.compare.compare(_doc(), _doc())
    assert diff["ok"].all() and len(diff) >= 10


def test_a_moved_value_fails_and_is_named():
    fresh = copy.deepcopy(_doc())
    fresh["table2"]["mu_0"]["E[V|mu_k]"] += 0.031          # beyond the 0.03 tolerance
    fresh["transfer"]["causal_ucb: final return"]["value"] += 0.01   # within its half-width
    diff = verify.compare.compare(fresh, _doc(), exact=False)
    assert list(diff.index[~diff["ok"]]) == ["Table 2 mu_0 E[V|mu_k]"]
    # with the same fingerprint any difference is a change of code
    exact = verify.compare.compare(fresh, _doc(), exact=True)
    assert set(exact.index[~exact["ok"]]) == {"Table 2 mu_0 E[V|mu_k]", "causal_ucb: final return"}


def _draw(shift: float, verdict: str = "holds") -> dict:
    """A reference document of another draw: every number moved by ``shift``."""
    d = copy.deepcopy(_doc())
    for values in d["table2"].values():
        for q in values:
            values[q] += shift
    d["oracle_value"] += shift
    d["basis_values"] = [v + shift for v in d["basis_values"]]
    d["transfer"]["causal_ucb: final return"]["value"] += shift
    d["claims"]["final_vs_di"].update(estimate=0.25 + shift, verdict=verdict)
    return d


def test_another_machine_is_one_more_draw(tmp_path):
    ref = {**_doc(), "numerics": {"cpu_isa": "avx2"}}
    draws = tmp_path / "draws.json"
    draws.write_text(json.dumps({"draws": [{"headline": _draw(s)} for s in (-0.1, -0.05, 0.0, 0.05, 0.1)]}))
    # a build on another CPU whose numbers fall among the draws' passes ...
    other = {**_draw(0.07), "numerics": {"cpu_isa": "avx512"}}
    diff = verify.compare.judge(other, ref, draws)
    assert diff["ok"].all() and diff.attrs["mode"].startswith("another machine: one more draw")
    # ... and fails when the same fingerprint says it should have been exact
    assert not verify.compare.judge({**other, "numerics": ref["numerics"]}, ref, draws)["ok"].all()
    # a change of code that moves the bounds far beyond the draws' spread fails in both modes
    broken = copy.deepcopy(other)
    broken["table2"]["mu_0"]["l_k"] -= 1.0
    bad = verify.compare.judge(broken, ref, draws)
    assert list(bad.index[~bad["ok"]]) == ["Table 2 mu_0 l_k"]
    assert not verify.compare.judge({**broken, "numerics": ref["numerics"]}, ref, draws)["ok"].all()
    # a verdict none of the draws gave fails; not established never does
    flipped = copy.deepcopy(other)
    flipped["claims"]["final_vs_di"]["verdict"] = "refuted"
    assert not verify.compare.judge(flipped, ref, draws).loc["claim 'final_vs_di': verdict", "ok"]
    flipped["claims"]["final_vs_di"]["verdict"] = "not established"
    assert verify.compare.judge(flipped, ref, draws).loc["claim 'final_vs_di': verdict", "ok"]
    # without a draws file, another machine is held to the statistical noise alone
    assert verify.compare.judge(other, ref, tmp_path / "none.json").attrs["mode"].startswith("another machine, and no")


def test_a_changed_verdict_fails():
    fresh = copy.deepcopy(_doc())
    fresh["claims"]["final_vs_di"]["verdict"] = "not established"
    diff = verify.compare.compare(fresh, _doc())
    assert not diff.loc["claim 'final_vs_di': verdict", "ok"]


def test_collect_reads_a_result():
    res = synthetic_result()

    class T:   # the Table2 fields collect reads
        p, empirical_mean, true_value, expert_value = (np.array([0.7, 0.3]), np.array([0.5, 0.25]),
                                                       np.array([-0.1, 0.2]), np.array([-0.12, 0.22]))
        lower, upper, upper3 = np.array([-2.0, -5.0]), np.array([0.4, 0.4]), np.array([0.6, 0.8])

    doc = verify.check.collect(T, res)
    assert set(doc["claims"]) == {c.name for c in res.claim_list()}
    assert verify.compare.compare(doc, doc)["ok"].all()


def test_errata_assumption_as_printed_is_not_enough():
    sloppy = example1(accuracy=0.6)
    assert errata.assumption_as_printed(sloppy, 1) and not errata.assumption_needed(sloppy, 1)
    _, h = sloppy.causal_bounds(0.0, 12.0, expert_optimal=True)
    assert sloppy.interventional_means()[1] > h[1]          # and the bound fails
    assert errata.assumption_needed(example1(), 0) and errata.assumption_needed(example1(), 1)


def test_line7_as_printed_biases_the_estimate():
    model = example1()
    ours = np.abs(errata.line7_estimates(model, 400, range(3), 1.0, scale=144.0, mean_rule="running")).max()
    printed = np.abs(errata.line7_estimates(model, 400, range(3), 1.0, scale=144.0, mean_rule="paper")).max()
    assert printed > ours


def test_deferred_replay_on_stand_in_pools():
    setup = stand_in_setup(episodes=20)
    pools = np.array([[[0.3, 0.1, 0.2], [-0.5, -0.6, -0.4]], [[0.4, 0.5, 0.3], [0.2, 0.1, 0.3]]])
    d = replay.deferred(setup, pools, trials=6, best_arm=1, episodes=100, window=10)
    assert d["causal_ucb"]["window_share"].shape == (6, 10) and d["ucb"]["cumulative"].shape == (6, 100)
    assert {c.name for c in d["claims"]} == {f"{w}_vs_ucb@{n}" for n in (20, 100) for w in ("worse_arm", "regret")}


def test_a_long_replay_starts_with_the_headline_runs():
    """One quantity, one answer: the first E episodes of a long frozen-arm run replay the
    same records as a run of E episodes, so the long run's E-episode claim is the
    sensitivity study's headline cell, and the racing map's cell at the paper's P(U = 0)
    runs as many trials as that study."""
    from companion.racing import transfer
    from companion.studies import racemap

    setup = stand_in_setup(episodes=20)
    pools = np.array([[[0.3, 0.1, 0.2], [-0.5, -0.6, -0.4]], [[0.4, 0.5, 0.3], [0.2, 0.1, 0.3]]])
    short, long = replay.replay(setup, pools, 6), replay.replay(setup, pools, 6, episodes=100)
    for m in short:
        assert np.array_equal(long[m]["arms"][:, :20], short[m]["arms"])
        assert np.array_equal(long[m]["returns"][:, :20], short[m]["returns"])
    assert replay.trial_schedule(setup, 3, 7) == replay.trial_schedule(setup, 3, 50)[:7]
    d = replay.deferred(setup, pools, trials=6, best_arm=1, episodes=100, window=10)
    cell = {m: (short[m]["arms"] != 1).mean(axis=1) for m in short}
    (claim,) = [c for c in d["claims"] if c.name == "worse_arm_vs_ucb@20"]
    assert np.isclose(claim.estimate, (cell["causal_ucb"] - cell["ucb"]).mean())
    for profile in ("ci", "full"):
        assert racemap.BUDGETS[profile].replay_trials == transfer.BUDGETS[profile].sensitivity_trials


def test_transfer_frame_marks_censored_counts():
    res = synthetic_result()
    frame = transfer_tables.transfer_frame(res.table(), res.episodes + 10)
    assert list(frame.index) == ["Algorithm 1", "UCB without bounds", "direct imitation"]
    assert frame.loc["direct imitation", "episodes to the best basis policy's level"].startswith("never")


def test_the_readme_quotes_the_committed_full_results():
    """README.md's list of claims is generated from the newest reference-full-<machine>.json; a reference
    rewritten without the README (or a README edited by hand) fails here."""
    assert verify.readme.sync_readme(check=True), "run: python -m companion readme"


def test_a_kind_of_cpu_is_checked_against_its_own_reference(tmp_path, monkeypatch):
    from companion.studies import draws

    intel = {"cpu_vendor": "GenuineIntel", "cpu_isa": "avx512"}
    amd = {"cpu_vendor": "AuthenticAMD", "cpu_isa": "avx2"}
    monkeypatch.setattr(verify.files, "FOLDER", tmp_path)
    assert verify.files.path(profiles.Config("ci"), amd).name == "reference-ci-AuthenticAMD-avx2.json"
    assert verify.files.current(profiles.Config("ci")) is None and verify.files.latest(profiles.Config("ci")) is None
    for fp, date in ((intel, "2026-12-01 10:00:00"), (amd, "2026-12-20 10:00:00")):
        verify.files.path(profiles.Config("ci"), fp).write_text(json.dumps({"provenance": {"date": date}}))
    verify.files.path(profiles.Config("full"), intel).write_text("{}")
    assert verify.files.paths(profiles.Config("ci")) == [verify.files.path(profiles.Config("ci"), amd), verify.files.path(profiles.Config("ci"), intel)]
    machine = draws.machine
    for here, expected in ((intel, intel), (amd, amd), ({"cpu_vendor": "Other", "cpu_isa": "x"}, amd)):
        monkeypatch.setattr(draws, "machine", lambda fp=None, here=here: machine(here if fp is None else fp))
        assert verify.files.current(profiles.Config("ci")) == verify.files.path(profiles.Config("ci"), expected)   # its own, else the newest
    assert verify.files.latest(profiles.Config("ci")) == verify.files.path(profiles.Config("ci"), amd)


def test_the_readme_block_is_rewritten_from_the_reference(tmp_path):
    ref = json.loads(verify.files.latest(profiles.Config("full")).read_text())
    name = next(iter(ref["claims"]))
    ref["claims"][name]["verdict"] = "refuted" if ref["claims"][name]["verdict"] != "refuted" else "holds"
    (tmp_path / "ref.json").write_text(json.dumps(ref))
    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n{verify.readme.BEGIN}\nSTALE-BLOCK\n{verify.readme.END}\nrest\n")
    assert not verify.readme.sync_readme(check=True, readme=readme, reference=tmp_path / "ref.json")
    assert verify.readme.sync_readme(readme=readme, reference=tmp_path / "ref.json") is False
    text = readme.read_text()
    assert text.startswith("intro\n") and text.endswith("rest\n") and "STALE-BLOCK" not in text
    assert f"*{words(name)}*: **{ref['claims'][name]['verdict']}**" in text   # the claim's words, not its id
    assert verify.readme.sync_readme(check=True, readme=readme, reference=tmp_path / "ref.json")
    readme.write_text("no block here\n")
    with pytest.raises(ValueError, match="must hold the claims block once"):
        verify.readme.sync_readme(check=True, readme=readme, reference=tmp_path / "ref.json")


def _failed(diff) -> list[str]:
    return list(diff.index[~diff["ok"]])


def test_another_pipeline_seed_is_exact_against_its_draw_else_one_more_draw(tmp_path):
    """COMPANION_SEED=s make book: the reference holds seed 0, so a build at seed s is
    compared exactly with the draws file's draw of seed s made by this kind of CPU, and
    judged against the draws' spread when there is no such draw."""
    fp = {"cpu_isa": "avx2"}
    ref = {**_doc(), "numerics": fp}
    draws = tmp_path / "draws.json"
    shifts = (-0.1, -0.05, 0.0, 0.05, 0.1)
    draws.write_text(json.dumps({"draws": [{"seed": i, "headline": {**_draw(s), "numerics": fp}}
                                           for i, s in enumerate(shifts)]}))
    seed1 = {**_draw(-0.05), "numerics": fp}
    diff = verify.compare.judge_seed(seed1, 1, ref, draws)
    assert diff["ok"].all() and diff.attrs["mode"].startswith("exact: this kind of CPU's draw at pipeline seed 1")
    assert diff.attrs["reference"] == str(draws)
    # the same numbers held to the book's seed-0 reference would fail: this is what the seed changes
    assert not verify.compare.judge(seed1, ref, draws)["ok"].all()
    # exact means exact: a number moved within the draws' spread fails against the draw of its seed
    moved = copy.deepcopy(seed1)
    moved["oracle_value"] += 0.01
    assert _failed(verify.compare.judge_seed(moved, 1, ref, draws)) == ["oracle value"]
    # a seed the file has no draw of is one more draw, against the spread
    seed7 = {**_draw(0.07), "numerics": fp}
    other = verify.compare.judge_seed(seed7, 7, ref, draws)
    assert other["ok"].all() and other.attrs["mode"].startswith("another pipeline seed (7): one more draw")
    broken = copy.deepcopy(seed7)
    broken["table2"]["mu_0"]["l_k"] -= 1.0   # a change to the bounds fails here too
    assert _failed(verify.compare.judge_seed(broken, 7, ref, draws)) == ["Table 2 mu_0 l_k"]
    # a draw of seed 1 made on another kind of CPU is not exact for this one
    other_cpu = {**seed1, "numerics": {"cpu_isa": "avx512"}}
    assert verify.compare.judge_seed(other_cpu, 1, ref, draws).attrs["mode"].startswith("another pipeline seed (1)")
    # with no reference file, another seed is still one more draw against the draws (never
    # written as the reference), and with nothing to judge it by it is refused
    alone = verify.compare.judge_seed(seed7, 7, None, draws)
    assert alone["ok"].all() and alone.attrs["mode"].startswith("another pipeline seed (7): one more draw")
    assert _failed(verify.compare.judge_seed(broken, 7, None, draws)) == ["Table 2 mu_0 l_k"]
    with pytest.raises(ValueError, match="no reference file and no draws file"):
        verify.compare.judge_seed(seed7, 7, None, tmp_path / "none.json")


def test_update_at_another_pipeline_seed_is_refused_before_any_work(capsys, monkeypatch):
    from companion.cli import commands as cli

    monkeypatch.setenv(profiles.SEED_VAR, "0")   # the cli writes --seed here; restored after
    assert cli.main(["check", "--profile", "ci", "--seed", "1", "--update"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "pipeline seed 1" in err
    with pytest.raises(ValueError, match="pipeline seed 1"):
        verify.check.check(profiles.Config("ci", 1), update=True)
