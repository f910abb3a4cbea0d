"""Every benchmark script starts (``--help`` imports it whole and parses its arguments),
and each runs at a tiny size with its printed figures read back: positive, finite, every
expected line present.

Four scripts run whole, their ``main`` in this process (the imports are paid once; what a
``main`` sets in the environment or patches is put back), at a size knob's smallest
(``--steps``, ``--straight-steps``, ``--chapters``, ``--stages``/``--repeats``). Two need the built
``ci`` racing chain (minutes of PPO): ``bench_transfer.py`` is tested through the function
it times (:func:`time_transfer`, on the stand-in setup), ``search_finetune.py`` through
its printout (:func:`report`, on :func:`companion.studies.search.ranking` of made-up
curves).
"""

from __future__ import annotations

import importlib.util
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from companion.pipeline import profiles

from standins import stand_in_setup

FOLDER = Path(__file__).resolve().parents[1] / "benchmarks"
BENCHMARKS = sorted(FOLDER.glob("*.py"))
NUMBER = r"[-+]?[\d,]*\.?\d+(?:e[-+]?\d+)?"


def run(script: str, *args: str, rc: int = 0, timeout: int = 120) -> str:
    done = subprocess.run([sys.executable, str(FOLDER / script), *args], capture_output=True, text=True,
                          timeout=timeout)
    assert done.returncode == rc, done.stderr[-3000:]
    return done.stdout


def numbers(line: str) -> list[float]:
    return [float(x.replace(",", "")) for x in re.findall(NUMBER, line)]


def line_of(out: str, start: str) -> str:
    found = [ln for ln in out.splitlines() if ln.strip().startswith(start)]
    assert len(found) == 1, (start, out)
    return found[0]


def positive(values) -> bool:
    return all(math.isfinite(v) and v > 0 for v in values)


def load(script: str):
    """A benchmark script as a module (importing it runs nothing: its work is in main)."""
    spec = importlib.util.spec_from_file_location(f"benchmark_{Path(script).stem}", FOLDER / script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_there_are_benchmarks():
    assert {p.name for p in BENCHMARKS} == {"bench_pipeline.py", "bench_racing.py", "bench_transfer.py",
                                            "calibrate_racing.py", "ci_seeds.py", "search_finetune.py"}


RUN_WHOLE = ("bench_pipeline.py", "bench_racing.py", "calibrate_racing.py", "ci_seeds.py")
"""the scripts whose main runs below at a tiny size; the others at least start"""


@pytest.mark.parametrize("script", sorted({p.name for p in BENCHMARKS} - set(RUN_WHOLE)))
def test_a_benchmark_answers_help(script):
    assert "usage:" in run(script, "--help")


def main(script: str, capsys, *args: str, rc: int = 0) -> str:
    """``script``'s ``main(args)`` in this process: its exit code, and what it printed."""
    assert load(script).main(list(args)) == rc
    return capsys.readouterr().out


def test_bench_racing_prints_positive_rates(capsys):
    out = main("bench_racing.py", capsys, "--steps", "300")
    assert "random actions, 300 steps" in out
    for label in ("ContextRacingEnv (bare class)", "gym.make (with wrappers)", "pymunk work alone"):
        rate, us = numbers(line_of(out, label).split(":", 1)[1])[:2]
        assert positive([rate, us]) and us == pytest.approx(1e6 / rate, rel=0.05, abs=0.1), (label, rate, us)
    assert positive(numbers(line_of(out, "(a Space.step").split(":", 1)[1]))
    for label in ("ratio bare class / pymunk work", "ratio gym.make / pymunk work"):
        assert positive(numbers(line_of(out, label).split(":", 1)[1])[:1])
    public, direct, ratio = numbers(line_of(out, "three rays").split(":", 1)[1])
    assert positive([public, direct, ratio])


def test_calibrate_racing_prints_table2_from_short_runs(capsys):
    out = main("calibrate_racing.py", capsys, "--straight-steps", "64", "--curve-steps", "64", "--episodes", "1")
    rows = [ln for ln in out.splitlines() if "| U=0:" in ln]
    assert [ln.split("|")[0].strip() for ln in rows] == [
        "scripted straight_driver", "scripted curve_driver", "PPO mu_0 seed 0 deterministic",
        "PPO mu_1 seed 0 deterministic", "PPO mu_0 seed 0 sampled", "PPO mu_1 seed 0 sampled"]
    for ln in rows:
        for cell in ln.split("|")[1:3]:
            v, fin, steps, contacts = (float(x) for x in re.findall(r"=\s*(" + NUMBER + ")", cell)[1:])   # after U=
            assert math.isfinite(v) and 0 <= fin <= 1 and steps > 0 and contacts >= 0, cell
    assert positive(numbers(line_of(out, "seed 0: straight expert").split(":", 1)[1])[1::2])   # 64 steps in t s
    tables = [ln for ln in out.splitlines() if "Table 2 (" in ln]
    assert len(tables) == 2
    for ln in tables:
        values = [float(x) for x in re.findall(r"\]=(" + NUMBER + ")", ln)]
        assert len(values) == 4 and all(math.isfinite(v) for v in values), ln


CHAPTER = """---
jupytext:
  text_representation:
    extension: .md
    format_name: myst
    format_version: 0.13
kernelspec:
  display_name: Python 3
  language: python
  name: python3
---

# A tiny chapter

```{{code-cell}} ipython3
import os
assert {condition}
```
"""


def test_ci_seeds_runs_each_chapter_per_seed(tmp_path, monkeypatch, capsys):
    for name in ("COMPANION_PROFILE", "COMPANION_PROGRESS", "OMP_NUM_THREADS", "COMPANION_SEED"):
        # main sets them: put back after the test (setenv first, so that monkeypatch records
        # a variable that was not set and deletes it again; a bare delenv of an absent one
        # records nothing, and main's COMPANION_SEED=7 leaked into the next test's kernel)
        monkeypatch.setenv(name, "")
        monkeypatch.delenv(name)
    good, bad = tmp_path / "good.md", tmp_path / "bad.md"
    good.write_text(CHAPTER.format(condition='os.environ["COMPANION_SEED"] == "7"'))   # the seed reaches the kernel
    bad.write_text(CHAPTER.format(condition="1 == 2"))
    out = tmp_path / "rows.json"
    printed = main("ci_seeds.py", capsys, "--seeds", "7", "--chapters", str(good), str(bad), "--json", str(out), rc=1)
    doc = json.loads(out.read_text())
    assert [(r["seed"], r["chapter"], r["passed"]) for r in doc["rows"]] == [(7, "good", True), (7, "bad", False)]
    assert all(math.isfinite(r["seconds"]) and r["seconds"] >= 0 for r in doc["rows"])
    assert doc["rows"][0]["error"] == "" and "AssertionError" in doc["rows"][1]["error"]
    assert doc["passed"] == {"7": False} and "passing every ci assert: 0 of 1 (7: no)" in printed
    assert len([ln for ln in printed.splitlines() if ln.startswith("seed 7  ")]) == 2


def test_bench_pipeline_measures_the_bare_costs(tmp_path, monkeypatch, capsys):
    import torch

    from companion.racing.env import ContextRacingEnv

    monkeypatch.setenv("COMPANION_JOBS", "1")        # main sets these two and counts calls by
    monkeypatch.setenv("COMPANION_CACHE", str(tmp_path))   # patching these steps: put back after
    for cls in (ContextRacingEnv, torch.optim.Adam, torch.optim.AdamW, torch.optim.SGD):
        monkeypatch.setattr(cls, "step", cls.step)
    out = tmp_path / "bench.json"
    printed = main("bench_pipeline.py", capsys, "--stages", "--repeats", "20", "--cache", str(tmp_path / "cache"),
                  "--json", str(out))
    doc = json.loads(out.read_text())
    assert set(doc["bare_costs"]) == {"env step", "gradient step (256)", "policy row (batch 16)"}
    assert positive(doc["bare_costs"].values()) and doc["stages"] == {} and doc["profile"] == "ci"
    shown = numbers(line_of(printed, "bare costs (CPU seconds):").split(":", 1)[1])
    assert [n for n in shown if n not in (256, 16)] == pytest.approx(
        [1e6 * v for v in doc["bare_costs"].values()], rel=0.06, abs=0.06)   # printed in µs, one decimal
    assert "one draw, profile ci, one process" in printed


def test_bench_transfer_times_each_part(empty_cache):
    bench = load("bench_transfer.py")
    setup = stand_in_setup(episodes=8, eval_every=4, eval_per_context=1)
    t = bench.time_transfer(setup, pool_per_context=2, trials=1, sensitivity_trials=1, config=profiles.Config("ci"))
    assert positive([t["reference"], t["trials"], t["sensitivity"]])
    assert len(t["runs"]) == 1 and set(setup.methods) <= set(t["runs"][0])
    assert positive([t["runs"][0][m]["seconds"] for m in setup.methods])
    import os

    assert os.environ["COMPANION_CACHE"] == str(empty_cache)   # the caller's cache is in force again


def test_search_finetune_prints_its_ranking(capsys):
    from companion.studies.search import ranking

    bench = load("search_finetune.py")
    curves = {"replay": np.array([[0.1, 0.2, 0.3], [0.1, 0.3, 0.5]]), "frozen": np.array([[0.1, 0.1, 0.1]] * 2)}
    table = ranking(curves, {"replay": [2.0, 3.0], "frozen": [1.0, 1.0]}, start=0.1, line=0.6)
    bench.report(table, curves, oracle_value=0.6)
    out = capsys.readouterr().out
    assert line_of(out, "oracle value") == "oracle value 0.600"
    assert numbers(line_of(out, "replay:").split(":", 1)[1]) == pytest.approx([0.1, 0.25, 0.4])
    assert numbers(line_of(out, "frozen:").split(":", 1)[1]) == pytest.approx([0.1, 0.1, 0.1])
    assert "sd across seeds at the end: replay 0.141, frozen 0.000)" in out
    assert table.loc["replay", "gap closed"] == pytest.approx(0.6) and table.loc["frozen", "gap closed"] == 0.0
