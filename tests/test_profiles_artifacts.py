import json

import pytest

from companion.pipeline import artifacts, profiles


def test_profile_from_environment(monkeypatch):
    monkeypatch.setenv("COMPANION_PROFILE", "ci")
    assert profiles.current() == "ci"
    monkeypatch.delenv("COMPANION_PROFILE")
    assert profiles.current() == "full"
    assert profiles.Config("ci").budget({"ci": 1, "full": 2}) == 1
    monkeypatch.setenv("COMPANION_SEED", "4")
    assert profiles.Config.from_env() == profiles.Config("full", 4)   # read once, from the environment
    config = profiles.Config.from_env("ci")
    monkeypatch.setenv("COMPANION_SEED", "5")
    assert config.seed == 4                                        # built once: the environment is not read again
    assert profiles.Config.from_env("ci", seed=7).seed == 7          # an argument wins over the environment


def test_bad_profile_is_named(monkeypatch):
    monkeypatch.setenv("COMPANION_PROFILE", "huge")
    with pytest.raises(ValueError, match="'huge'"):
        profiles.current()
    with pytest.raises(ValueError, match="full"):
        profiles.Config("ci").budget({"ci": 1})
    with pytest.raises(ValueError, match="'huge'"):
        profiles.Config("huge")
    with pytest.raises(ValueError, match="1000"):
        profiles.Config("ci", 1000)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("COMPANION_CACHE", str(tmp_path))
    return tmp_path


def _build_counter():
    calls = []

    def build(folder):
        calls.append(folder)
        (folder / "x.json").write_text(json.dumps(len(calls)))

    return calls, build


def load(folder):
    return json.loads((folder / "x.json").read_text())


def test_cache_reuses_and_rebuilds_on_changed_params(cache):
    calls, build = _build_counter()
    assert artifacts.cached("s", {"a": 1}, build, load) == 1
    assert artifacts.cached("s", {"a": 1}, build, load) == 1
    assert len(calls) == 1
    assert artifacts.cached("s", {"a": 2}, build, load) == 2
    assert len(calls) == 2


def test_cache_rebuilds_damaged_file(cache):
    calls, build = _build_counter()
    artifacts.cached("s", {"a": 1}, build, load)
    folder = artifacts.artifact_path("s", {"a": 1})
    (folder / "x.json").write_text("999")
    assert not artifacts.is_valid(folder, {"a": 1})
    assert artifacts.cached("s", {"a": 1}, build, load) == 2
    (folder / artifacts.MANIFEST).unlink()
    assert artifacts.cached("s", {"a": 1}, build, load) == 3


def test_failed_build_leaves_nothing(cache):
    def build(folder):
        (folder / "x.json").write_text("1")
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError):
        artifacts.cached("s", {"a": 1}, build, load)
    assert not artifacts.artifact_path("s", {"a": 1}).exists()
    assert [p.name for p in cache.iterdir()] == [".locks"]     # no partial result, only the lock


BUILD_ONCE = """
import json, sys, time
from pathlib import Path
from companion.pipeline import artifacts

def build(folder):
    with open(sys.argv[1], "a") as log:
        log.write("built\\n")
    time.sleep(1.5)              # long enough for the other process to arrive meanwhile
    (folder / "x.json").write_text("7")

print(artifacts.cached("s", {"a": 1}, build, lambda f: json.loads((f / "x.json").read_text())))
"""


def test_two_processes_that_need_one_artifact_build_it_once(cache, tmp_path):
    import subprocess
    import sys
    log = tmp_path / "builds.log"
    procs = [subprocess.Popen([sys.executable, "-c", BUILD_ONCE, str(log)], stdout=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = [p.communicate(timeout=120)[0].strip() for p in procs]
    assert [p.returncode for p in procs] == [0, 0] and outs == ["7", "7"]
    assert log.read_text().splitlines() == ["built"]            # the second waited, then loaded


def test_cli_lists_stages(capsys):
    from companion.cli.commands import build_parser

    with pytest.raises(SystemExit):
        build_parser().parse_args(["--help"])
    out = capsys.readouterr().out
    for stage in ("experts", "dataset", "basis", "table2", "transfer"):
        assert stage in out


def test_inventory_records_build_time(cache):
    calls, build = _build_counter()
    artifacts.cached("s", {"a": 1}, build, load)
    artifacts.cached("t", {"a": 1}, build, load)
    rows = artifacts.inventory("s")
    assert [r["stage"] for r in rows] == ["s"]
    assert rows[0]["build_seconds"] >= 0 and rows[0]["params"]["a"] == 1
    assert len(artifacts.inventory()) == 2


def test_cache_records_compute_time_measured_elsewhere(cache):
    calls, build = _build_counter()
    artifacts.cached("w", {"a": 2}, build, load, build_seconds=12.5)   # a worker's result, written here
    assert artifacts.inventory("w")[0]["build_seconds"] == 12.5


def test_jobs_default_and_bad_values(monkeypatch):
    monkeypatch.delenv(profiles.JOBS_VAR, raising=False)
    assert profiles.Config.from_env("ci").jobs == profiles.cores()   # an entry point: every core
    assert profiles.Config("ci").jobs == 1                            # built by hand: serial
    assert profiles.Config.from_env("ci", jobs=3).jobs == 3
    monkeypatch.setenv(profiles.JOBS_VAR, "4")
    assert profiles.Config.from_env("ci").jobs == 4
    monkeypatch.setenv(profiles.JOBS_VAR, "many")
    with pytest.raises(ValueError, match="COMPANION_JOBS='many'"):
        profiles.Config.from_env("ci")
    with pytest.raises(ValueError, match="jobs=0"):
        profiles.Config("ci", jobs=0)
    with pytest.raises(ValueError, match="progress='yes'"):
        profiles.Config("ci", progress="yes")
    with pytest.raises(ValueError, match="draws='sometimes'"):
        profiles.Config("ci", draws="sometimes")


def test_how_to_run_is_not_part_of_what_is_run():
    """Two configs that differ only in how they run (processes, bars, scheduler) are equal:
    they give the same results; the profile and the pipeline seed make the difference."""
    a, b = profiles.Config("ci"), profiles.Config("ci", jobs=2, progress=True, scheduler="tcp://x:1")
    assert a == b and hash(a) == hash(b)
    assert a != profiles.Config("ci", seed=1) and a != profiles.Config("full")
    assert a.replace(seed=2) == profiles.Config("ci", 2) and a.replace(jobs=2).jobs == 2


def test_build_time_excludes_upstream_builds(cache):
    import time

    def upstream(folder):
        time.sleep(0.3)
        (folder / "x.json").write_text("1")

    def downstream(folder):
        artifacts.cached("up", {"a": 3}, upstream, load)   # built here, on demand
        (folder / "x.json").write_text("2")

    artifacts.cached("down", {"a": 3}, downstream, load)
    up, down = artifacts.inventory("up")[0], artifacts.inventory("down")[0]
    assert up["build_seconds"] >= 0.3 and down["build_seconds"] < 0.2


def test_progress_switch(monkeypatch):
    from companion.pipeline.display import show_progress

    monkeypatch.delenv("COMPANION_PROGRESS", raising=False)
    assert show_progress() is True            # a terminal or a live kernel: bars
    monkeypatch.setenv("COMPANION_PROGRESS", "0")
    assert show_progress() is False           # make book, make test
    assert show_progress(True) is True        # an explicit flag wins


def test_no_function_takes_a_config_or_a_string_and_no_stage_reads_the_switches():
    """One Config, built at the entry point: no signature in the package takes ``Config |
    str | None``, and the environment variables of the switches are read only where the
    Config is built (``profiles``) and by the entry points."""
    import re

    src = artifacts.REPO / "src" / "companion"
    mixed, reads = [], []
    # where the environment may be read: the Config's builder and the progress switch it
    # reads, the process set-up (the numerics pins), the cache's root (COMPANION_CACHE,
    # which is not a Config field); and the entry points, the layer cli/
    allowed = {"pipeline/profiles.py", "pipeline/display.py", "pipeline/numerics.py", "pipeline/artifacts.py"}
    for path in sorted(src.rglob("*.py")):
        text = path.read_text()
        if re.search(r"Config \| str", text):
            mixed.append(path.name)
        rel = str(path.relative_to(src))
        if ("os.environ" in text or "getenv" in text) and rel not in allowed and not rel.startswith("cli/"):
            reads.append(rel)
    assert mixed == [] and reads == []


def test_every_chapter_builds_its_config_in_one_visible_line():
    for chapter in sorted((artifacts.REPO / "notebooks").glob("*.md")) + [artifacts.REPO / "book" / "intro.md"]:
        text = chapter.read_text()
        if "companion" not in text:
            continue
        built = [line for line in text.splitlines() if "Config.from_env(" in line and "`" not in line]
        assert len(built) == 1 and built[0].startswith("CONFIG = "), (chapter.name, built)
        assert "profiles.resolve" not in text and "show_progress" not in text, chapter.name


def test_pipeline_seed_moves_every_seeded_budget(monkeypatch):
    from companion.racing import basis, experts, oracle, transfer

    monkeypatch.delenv(profiles.SEED_VAR, raising=False)
    book = profiles.Config.from_env("ci")
    base = (book.budget(experts.BUDGETS).seed, book.budget(basis.BUDGETS).seed)
    assert base == (experts.BUDGETS["ci"].seed, basis.BUDGETS["ci"].seed)   # s = 0: the book's seeds
    monkeypatch.setenv(profiles.SEED_VAR, "3")
    s3 = profiles.Config.from_env("ci")
    moved = (s3.budget(experts.BUDGETS).seed, s3.budget(basis.BUDGETS).seed)
    assert moved == tuple(b + 3 * profiles.SEED_STRIDE for b in base)
    assert s3.budget(oracle.BUDGETS) == oracle.BUDGETS["ci"]    # no seed field: unchanged
    assert oracle.oracle_params(s3)["seed"] == oracle.SEED + 3 * profiles.SEED_STRIDE
    monkeypatch.delenv(profiles.SEED_VAR)
    assert oracle.oracle_params(s3)["seed"] == oracle.SEED + 3 * profiles.SEED_STRIDE   # the config decides, not the environment
    # the trials' schedule follows the setup's seed: another pipeline seed, other episodes
    assert transfer.schedule(0, 20, (0.7, 0.3), transfer.SEED) != transfer.schedule(0, 20, (0.7, 0.3), s3.offset(transfer.SEED))


@pytest.mark.parametrize("raw", ["x", "-1", "1000", "2.5"])
def test_bad_pipeline_seed_is_named(monkeypatch, raw):
    monkeypatch.setenv(profiles.SEED_VAR, raw)
    with pytest.raises(ValueError, match="COMPANION_SEED|pipeline seed"):
        profiles.pipeline_seed()


def test_prebuild_builds_side_by_side(cache):
    calls = [(_stage, (k,)) for k in ("a", "b")]
    artifacts.prebuild(calls, jobs=2)
    assert {r["params"]["k"] for r in artifacts.inventory("prebuilt")} == {"a", "b"}


def _stage(k: str) -> str:
    return artifacts.cached("prebuilt", {"k": k}, lambda f: (f / "x.txt").write_text(k),
                            lambda f: (f / "x.txt").read_text(), verbose=False)


def test_prebuild_starts_no_process_for_what_is_cached(cache, monkeypatch):
    artifacts.prebuild([(_stage, (k,)) for k in ("a", "b")], jobs=2)
    started = []
    monkeypatch.setattr(artifacts, "Parallel", lambda **kw: started.append(kw) or (lambda jobs: list(jobs)))
    artifacts.prebuild([(_stage, (k,)) for k in ("a", "b")], jobs=2)     # both cached: loads only
    assert not started
    artifacts.prebuild([(_stage, (k,)) for k in ("a", "c", "d")], jobs=2)  # two to build
    assert len(started) == 1
    # work done outside a build stops the probe before it is done
    ran = []

    def outside(k):
        artifacts.must_build("prebuilt")
        ran.append(k)
    assert not artifacts._in_cache(outside, ("e",)) and not ran
