"""Cache keys follow the code: each test edits a temporary copy of the package and runs the
stand-in pipeline from it, then checks which stages were rebuilt (issue: a result in the
cache must never be one that the current code would not compute)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from companion import artifacts

SRC = Path(artifacts.__file__).resolve().parent
TESTS = Path(__file__).resolve().parent
STAGES = ("experts", "dataset", "basis", "table2", "transfer-trial")

SCRIPT = """
import json, os, sys
from companion import experts, table2, transfer
from standins import STAND_IN, TINY, TINY_BASIS, TINY_PPO, stand_in_setup
experts.PPO_KWARGS, experts.N_ENVS = TINY_PPO, 1
table2.table2("ci", expert_budget=TINY, budget=TINY_BASIS, env_id=STAND_IN)
transfer.run_trials(stand_in_setup(episodes=8, eval_every=4), 1, jobs=1, progress=False)
root = os.environ["COMPANION_CACHE"]
print(json.dumps(sorted(os.listdir(root))))
"""


def _copy(tmp_path: Path) -> Path:
    dest = tmp_path / "src" / "companion"
    shutil.copytree(SRC, dest, ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def _edit(package: Path, module: str, old: str, new: str) -> None:
    path = package / module
    text = path.read_text()
    assert old in text, f"{old!r} not found in {module}: update this test"
    path.write_text(text.replace(old, new, 1))


def _run(package: Path, cache: Path) -> dict[str, set[str]]:
    env = {**os.environ, "PYTHONPATH": f"{package.parent}{os.pathsep}{TESTS}", "COMPANION_CACHE": str(cache),
           "COMPANION_JOBS": "1", "OMP_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    folders = json.loads(out.stdout.strip().splitlines()[-1])
    return {s: {f for f in folders if f.startswith(s + "-") and f[len(s) + 1:].isalnum()} for s in STAGES}


@pytest.fixture(scope="module")
def baseline(tmp_path_factory, built):
    """The stand-in pipeline's folders as the unchanged package builds them."""
    root = tmp_path_factory.mktemp("keys")
    cache = root / "cache"
    shutil.copytree(built, cache)
    folders = _run(_copy(root / "pristine"), cache)
    assert all(folders[s] for s in STAGES)
    return cache, folders


def _rebuilt(tmp_path, baseline, module, old, new) -> set[str]:
    cache0, before = baseline
    cache = tmp_path / "cache"
    shutil.copytree(cache0, cache)
    package = _copy(tmp_path)
    _edit(package, module, old, new)
    after = _run(package, cache)
    return {s for s in STAGES if after[s] != before[s]}


def test_a_change_in_the_bounds_rebuilds_table2_and_trials_only(tmp_path, baseline):
    rebuilt = _rebuilt(tmp_path, baseline, "bounds.py", "upper = np.full_like(lower, observed.sum())",
                       "upper = np.full_like(lower, observed.sum() + 1.0)")
    assert rebuilt == {"table2", "transfer-trial"}


def test_a_change_in_a_figure_rebuilds_nothing(tmp_path, baseline):
    rebuilt = _rebuilt(tmp_path, baseline, "plotting/racing.py", 'color="black", lw=1.5)',
                       'color="dimgray", lw=1.5)')
    assert rebuilt == set()


def test_a_change_in_the_dynamics_retrains_the_experts(tmp_path, baseline):
    rebuilt = _rebuilt(tmp_path, baseline, "racing.py", "DV_UP, DV_DOWN = 0.25, 0.025",
                       "DV_UP, DV_DOWN = 0.3, 0.025")
    assert rebuilt == set(STAGES)


def test_a_reworded_docstring_rebuilds_nothing(tmp_path, baseline):
    rebuilt = _rebuilt(tmp_path, baseline, "bounds.py", "Causal bounds on the value of a basis policy",
                       "Bounds on the value of a basis policy")
    assert rebuilt == set()


def test_the_key_is_found_from_the_imports():
    closure = artifacts.import_closure("companion.table2")
    assert {"companion.bounds", "companion.basis", "companion.experts", "companion.racing"} <= set(closure)
    assert "companion.ucb" not in closure and not any(m.startswith("companion.plotting") for m in closure)
    assert "companion.bounds" not in artifacts.import_closure("companion.basis")


@pytest.mark.parametrize("stage", ["experts", "basis", "table2", "transfer", "oracle", "results", "replay",
                                   "search", "study"])
def test_no_cached_stage_imports_presentation(stage):
    artifacts.code_key(f"companion.{stage}")   # raises if a figure or a book table is in the closure


def test_presentation_in_a_stage_is_refused():
    with pytest.raises(ValueError, match="presentation"):
        artifacts.code_key("companion.cli")
