"""Cache keys follow the code: each test edits a temporary copy of the package and runs the
stand-in pipeline from it, then checks which stages were rebuilt (issue: a result in the
cache must never be one that the current code would not compute)."""

from __future__ import annotations

import importlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from companion.pipeline import artifacts
from companion.pipeline import profiles
from companion.pipeline.layers import LAYERS, PRESENTATION, layer_of

SRC = Path(artifacts.__file__).resolve().parents[1]
TESTS = Path(__file__).resolve().parent
STAGES = ("experts", "dataset", "basis", "table2", "transfer-trial")

SCRIPT = """
import json, os, sys
from companion.pipeline import profiles
from companion.racing import experts, table2, transfer
from standins import STAND_IN, TINY, TINY_BASIS, TINY_PPO, stand_in_setup
experts.PPO_KWARGS, experts.N_ENVS = TINY_PPO, 1
table2.table2(profiles.Config("ci"), expert_budget=TINY, budget=TINY_BASIS, env_id=STAND_IN)
transfer.run_trials(stand_in_setup(episodes=8, eval_every=4), 1, profiles.Config("ci"))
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
    rebuilt = _rebuilt(tmp_path, baseline, "book/plotting/racing.py", 'color="black", lw=1.5)',
                       'color="dimgray", lw=1.5)')
    assert rebuilt == set()


def test_a_change_in_the_dynamics_retrains_the_experts(tmp_path, baseline):
    rebuilt = _rebuilt(tmp_path, baseline, "racing/env.py", "DV_UP, DV_DOWN = 0.25, 0.025",
                       "DV_UP, DV_DOWN = 0.3, 0.025")
    assert rebuilt == set(STAGES)


def test_a_reworded_docstring_rebuilds_nothing(tmp_path, baseline):
    rebuilt = _rebuilt(tmp_path, baseline, "bounds.py", "Causal bounds on the value of a basis policy",
                       "Bounds on the value of a basis policy")
    assert rebuilt == set()


def test_a_claims_words_and_the_papers_numbers_rebuild_nothing(tmp_path, baseline):
    """Claims are keyed by identifiers; their sentences (book.claims.WORDS) and what the paper
    printed (companion.paper) are in no stage's key."""
    cache0, before = baseline
    cache = tmp_path / "cache"
    shutil.copytree(cache0, cache)
    package = _copy(tmp_path)
    _edit(package, "book/claims.py", '"final_vs_di": "beats direct imitation"', '"final_vs_di": "outdoes direct imitation"')
    _edit(package, "paper.py", '"lower": (-0.89, -2.69)', '"lower": (-0.88, -2.69)')
    _edit(package, "paper.py", "Alg. 1 needs fewer episodes than direct imitation", "Alg. 1 needs fewer episodes")
    after = _run(package, cache)
    assert {s for s in STAGES if after[s] != before[s]} == set()


def _keyed_modules() -> list[str]:
    """The modules that key a cached stage by their code (``artifacts.code_key(__name__)``)
    and those whose code a results file's digest covers (``draws.CODE_MODULES``)."""
    def path(m: str) -> Path:
        p = SRC.joinpath(*m.split(".")[1:])
        return p / "__init__.py" if p.is_dir() else p.with_suffix(".py")

    from companion.studies import draws

    own = [m for m in _modules() if "code_key(__name__)" in path(m).read_text()]
    return sorted({*own, *draws.CODE_MODULES})


def test_no_cached_stage_imports_the_papers_printed_numbers():
    keyed = _keyed_modules()
    assert {"companion.racing.table2", "companion.racing.transfer", "companion.racing.experts"} <= set(keyed)
    assert [m for m in keyed if "companion.paper" in artifacts.import_closure(m)] == []
    assert "companion.paper" not in artifacts.code_key("companion.racing.results")


def test_the_key_is_found_from_the_imports():
    closure = artifacts.import_closure("companion.racing.table2")
    assert {"companion.bounds", "companion.racing.basis", "companion.racing.experts", "companion.racing.env"} <= set(closure)
    assert "companion.ucb" not in closure and not any(m.startswith("companion.book.plotting") for m in closure)
    assert "companion.bounds" not in artifacts.import_closure("companion.racing.basis")


def _modules() -> list[str]:
    return sorted("companion." + ".".join(p.relative_to(SRC).with_suffix("").parts).removesuffix(".__init__")
                  for p in SRC.rglob("*.py") if p.name != "__main__.py")


@pytest.mark.parametrize("module", [m for m in _modules() if LAYERS[layer_of(m)] < LAYERS[layer_of(PRESENTATION)]])
def test_no_module_below_the_book_layer_imports_presentation(module):
    artifacts.code_key(module)   # raises if a figure or a book table is in the closure


def test_every_import_points_to_a_lower_layer_or_its_own():
    """The layer table in companion/pipeline/layers.py is the rule; this reads every import."""
    bad = []
    for m in _modules():
        here = layer_of(m)
        for dep in artifacts.package_imports(m):
            there = layer_of(dep)
            if LAYERS[there] > LAYERS[here] or (LAYERS[there] == LAYERS[here] and there != here):
                bad.append(f"{m} ({here or 'root'}) imports {dep} ({there or 'root'})")
    assert not bad, "\n".join(bad)


def test_every_layer_is_a_folder_that_says_its_job():
    for layer in LAYERS:
        if layer:
            doc = importlib.import_module(f"companion.{layer}").__doc__
            assert (SRC / layer / "__init__.py").is_file() and doc and doc.strip(), layer
    assert {p.name for p in SRC.iterdir() if p.is_dir() and (p / "__init__.py").exists()} == set(LAYERS) - {""}


def test_presentation_in_a_stage_is_refused():
    with pytest.raises(ValueError, match="presentation"):
        artifacts.code_key("companion.cli.commands")


# ---------------------------------------------------------------- no stale path
def _python(script: str, *args: str, package: Path | None = None, **env: str) -> str:
    path = f"{package.parent}{os.pathsep}{TESTS}" if package else str(TESTS)
    out = subprocess.run([sys.executable, "-c", script, *args], capture_output=True, text=True, timeout=300,
                         env={**os.environ, "PYTHONPATH": path, "OMP_NUM_THREADS": "1", **env})
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout.strip().splitlines()[-1]


EDIT_UNDER_A_RUNNING_PROCESS = """
import sys
from pathlib import Path
import companion.racing.table2
from companion.pipeline import artifacts
assert Path(companion.__file__).parent == Path(sys.argv[1]), companion.__file__
bounds = Path(sys.argv[1]) / "bounds.py"
bounds.write_text(bounds.read_text().replace("observed.sum())", "observed.sum() + 1.0)", 1))
try:
    artifacts.code_key("companion.racing.table2")
except Exception as err:
    print(type(err).__name__)
else:
    print("a key of the code on disk, for the code that runs")
"""


def test_code_edited_under_a_running_process_gets_no_key(tmp_path):
    """A kernel imported bounds.py, then bounds.py was edited: a result the kernel builds
    would be made by the old code, so no key (of the new code) is handed out for it."""
    package = _copy(tmp_path)
    assert _python(EDIT_UNDER_A_RUNNING_PROCESS, str(package), package=package) == "StaleSource"
    # a fresh process runs the edited code, and gets its key
    assert _python("from companion.pipeline import artifacts; "
                   "print(len(artifacts.code_key('companion.racing.table2')))", package=package).isdigit()


SETUP_KEY = """
import json
from companion.racing.transfer import Setup
from companion.studies.racemap import RacingAt
setup = Setup(policies=(), direct_imitation={}, policy_kwargs={}, lower=(0.0,), upper=(1.0,), gamma=1.0,
              episodes=1, eval_every=1, eval_per_context=1, make_env=RacingAt(0.5))
print(json.dumps(setup.params(), sort_keys=True, default=repr))
"""


def test_the_environment_factorys_code_is_in_the_trial_key(tmp_path):
    """The trials at P(U=0) = 0.5 and 0.9 run in the environment that racemap.RacingAt
    makes: a change to its code re-runs them."""
    before = _python(SETUP_KEY, package=_copy(tmp_path / "a"))
    package = _copy(tmp_path / "b")
    _edit(package, "studies/racemap.py", "return racing.make(self.p_straight)",
          "return racing.make(min(self.p_straight, 0.99))")
    assert _python(SETUP_KEY, package=package) != before


KEY = ("from companion.pipeline import session; session.start(); "   # pins first, as the entry points do
       "from companion.pipeline import artifacts; print(artifacts.artifact_key({'stage': 'experts'}))")


def test_a_users_kernel_choice_is_in_every_key(monkeypatch):
    """numerics.pin() (in session.start) lets a user's ATEN_CPU_CAPABILITY win; PyTorch then runs other
    kernels and PPO trains other experts, so the key must differ (it holds the
    fingerprint of the code paths that run)."""
    monkeypatch.delenv("ATEN_CPU_CAPABILITY", raising=False)
    pinned = _python(KEY)
    assert _python(KEY, ATEN_CPU_CAPABILITY="default") != pinned
    assert _python(KEY) == pinned


def _private_uses(tree, where: str) -> list[str]:
    """Where ``tree`` reaches for a companion module's private name (a leading underscore)."""
    import ast

    bad, aliases = [], {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("companion"):
            for a in node.names:
                if a.name.startswith("_") and not a.name.startswith("__"):
                    bad.append(f"{where} imports {node.module}.{a.name}")
                aliases[a.asname or a.name] = f"{node.module}.{a.name}"
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("companion"):
                    aliases[a.asname or a.name.split(".")[0]] = a.name
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__") \
                and isinstance(node.value, ast.Name) and node.value.id in aliases:
            bad.append(f"{where} uses {aliases[node.value.id]}.{node.attr}")
    return bad


def test_no_module_uses_another_modules_private_names():
    """A name with a leading underscore belongs to its module: no other module of the
    package, no chapter and no benchmark reaches for it."""
    import ast

    import jupytext

    bad = []
    for m in _modules():
        bad += _private_uses(ast.parse(artifacts._module_file(m, SRC).read_text()), m)
    root = SRC.parents[1]
    for path in sorted(root.glob("benchmarks/*.py")):
        bad += _private_uses(ast.parse(path.read_text()), path.name)
    for path in sorted([*root.glob("notebooks/*.md"), root / "book" / "intro.md"]):
        code = "\n".join(c.source for c in jupytext.read(path).cells if c.cell_type == "code")
        bad += _private_uses(ast.parse(code), path.name)
    assert not bad, "\n".join(bad)
