"""Importing the package changes nothing in the process; the entry points set it up.

``import companion`` installs no import hook, renices nothing, sets no environment variable
and adds no warnings filter (as ``import torch`` or ``import sklearn`` do none of these).
:func:`companion.pipeline.session.start`, which the command line, the chapter runner, the
test session and every chapter's first cell call, does all four; a module edited under a
process that never called it still gets no cache key; and the chapters' kernels run over
IPC, where ipykernel has no transport warning to print.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from companion.cli import chapters
from companion.cli import commands as cli
from companion.pipeline import numerics, session, sources

AUTOGROUP = "/proc/self/autogroup"
NICE = 5
"""how much nicer than this process the probes start, so that a renice by the session would show"""
START = min(os.nice(0) + NICE, 19)
"""the nice value the probes start at (under make test's ``nice -n 19``, 19)"""

STATE = """
def state():
    import os, sys, warnings
    try:
        group = open("/proc/self/autogroup").read()
    except OSError:
        group = None
    return {"nice": os.nice(0), "autogroup": group, "meta_path": [repr(f) for f in sys.meta_path],
            "environ": dict(os.environ), "filters": [repr(f) for f in warnings.filters]}
"""

IMPORT_PROBE = STATE + """
import json
before = state()
import companion
import companion.pipeline, companion.pipeline.sources, companion.pipeline.session, companion.pipeline.layers
after = state()
print(json.dumps({"before": before, "after": after}))
"""

START_PROBE = STATE + """
import json
before = state()
from companion.pipeline import session, sources
session.start()
session.start()   # a second call adds nothing
after = state()
print(json.dumps({"before": before, "after": after, "installed": sources.installed()}))
"""


def _probe(script: str, **env: str) -> dict:
    """Run ``script`` in a niced session leader (as Jupyter starts a kernel) with no pins
    in its environment, and return what it printed last (JSON)."""
    clean = {k: v for k, v in os.environ.items() if k not in numerics.PINS} | env
    out = subprocess.run([sys.executable, "-c", script], env=clean, capture_output=True, text=True, timeout=120,
                         start_new_session=True, preexec_fn=lambda: os.nice(NICE))
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_importing_the_package_changes_nothing():
    d = _probe(IMPORT_PROBE)
    before, after = d["before"], d["after"]
    for what in ("nice", "autogroup", "meta_path", "environ", "filters"):
        assert after[what] == before[what], f"import companion changed {what}: {before[what]!r} -> {after[what]!r}"


def test_the_session_installs_pins_renices_and_quiets_the_pool():
    d = _probe(START_PROBE, ATEN_CPU_CAPABILITY="default")   # a user's own setting
    before, after = d["before"], d["after"]
    assert d["installed"]
    assert len(after["meta_path"]) == len(before["meta_path"]) + 1   # the recorder, once
    assert after["environ"] == {**before["environ"], **numerics.PINS, "ATEN_CPU_CAPABILITY": "default"}
    new = [f for f in after["filters"] if f not in before["filters"]]
    assert len(new) == 1 and "A worker stopped" in new[0] and "ignore" in new[0], new
    assert after["nice"] == before["nice"] == START
    if before["autogroup"]:   # autogroups on: the kernel-like session leader keeps its low priority
        assert after["autogroup"].split()[-1] == str(START), after["autogroup"]


EDIT_WITHOUT_A_SESSION = """
import sys
from pathlib import Path
import companion.bounds
from companion.pipeline import artifacts, sources
assert not sources.installed()
bounds = Path(companion.bounds.__file__)
assert bounds.parent == Path(sys.argv[1]), bounds   # never the working tree's own file
bounds.write_text(bounds.read_text() + "\\n# edited\\n")
try:
    artifacts.code_key("companion.bounds")
except sources.StaleSource:
    print("StaleSource")
else:
    print("a key of the code on disk, for the code that runs")
"""


def test_a_process_without_a_session_still_gets_no_key_for_edited_code(tmp_path):
    """No finder recorded the bytes: the file's modification time, later than the
    package's import, refuses the key."""
    package = tmp_path / "src" / "companion"   # a copy: the probe edits its bounds.py
    shutil.copytree(Path(sources.__file__).resolve().parents[1], package,
                    ignore=shutil.ignore_patterns("__pycache__"))
    env = {**os.environ, "PYTHONPATH": str(package.parent), "OMP_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", EDIT_WITHOUT_A_SESSION, str(package)], env=env,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip().splitlines()[-1] == "StaleSource"


def test_a_module_unchanged_since_the_import_passes_and_is_then_recorded(tmp_path, monkeypatch):
    path = tmp_path / "m.py"
    path.write_text("x = 1\n")
    os.utime(path, ns=(sources.STARTED_NS - 10**9, sources.STARTED_NS - 10**9))   # older than the import
    module = type(sys)("companion._probe_module")
    module.__file__ = str(path)
    monkeypatch.setitem(sys.modules, module.__name__, module)
    monkeypatch.setattr(sources, "LOADED", {})
    sources.check(module.__name__, path)   # passes, and records the bytes
    assert sources.LOADED[module.__name__] == b"x = 1\n"
    path.write_text("x = 2\n")
    os.utime(path, ns=(sources.STARTED_NS - 10**9, sources.STARTED_NS - 10**9))   # an old time: bytes decide
    with pytest.raises(sources.StaleSource, match="changed on disk"):
        sources.check(module.__name__, path)


MAIN_PROBE = """
import json, runpy, sys
sys.argv = ["companion", "all", "--help"]
try:
    runpy.run_module("companion", run_name="__main__")
except SystemExit:
    pass
import os
from companion.pipeline import numerics, sources
print(json.dumps({"installed": sources.installed(), "pins": {k: os.environ.get(k) for k in numerics.PINS}}))
"""


def test_the_command_line_starts_the_session():
    d = _probe(MAIN_PROBE)
    assert d["installed"] and d["pins"] == numerics.PINS


def test_all_prints_one_line_a_stage_with_its_seconds():
    line = cli.stage_line("experts", 12.345)
    assert line.split() == ["all:", "experts", "12.3", "s"]
    assert len(line) == len(cli.stage_line("line 6, long curves", 1234.5))   # the seconds in one column
    line = cli.stage_line("tuned_drivers", 0.0, "in the background")
    assert line.startswith("all: tuned_drivers") and line.endswith(" 0.0 s (in the background)")
    assert "\n" not in line


def test_kernel_managers_talk_over_ipc_at_a_path_of_their_own():
    a, b = chapters.IpcKernelManager(), chapters.AsyncIpcKernelManager()
    assert a.transport == b.transport == "ipc"
    assert os.path.isabs(a.ip) and os.path.isabs(b.ip) and a.ip != b.ip
    assert chapters.IpcKernelManager(ip="/tmp/x").ip == "/tmp/x"   # an explicit path wins


KERNEL_PROBE = """
import sys
import nbformat
from jupyter_cache.executors.utils import single_nb_execution
from companion.cli import chapters
nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("print(6 * 7)")])
nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
kw = {"kernel_manager_class": chapters.AsyncIpcKernelManager} if sys.argv[1] == "ipc" else {}
result = single_nb_execution(nb, cwd=sys.argv[2], allow_errors=False, timeout=60, **kw)
assert result.err is None, result.exc_string
print(nb.cells[0].outputs[0]["text"].strip())
"""


@pytest.mark.parametrize("transport", ["ipc", "tcp"])
def test_a_chapter_kernel_over_ipc_prints_no_transport_warning(transport, tmp_path):
    """The kernel writes its warning to the stderr it inherits; over IPC it has none."""
    out = subprocess.run([sys.executable, "-c", KERNEL_PROBE, transport, str(tmp_path)], capture_output=True,
                         text=True, timeout=180)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip().splitlines()[-1] == "42"
    warned = "without encryption" in out.stderr
    assert warned == (transport == "tcp"), out.stderr[-2000:]   # tcp: the probe sees the warning when it is there
