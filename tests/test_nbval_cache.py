"""The notebook plugin (``conftest.py``) stores what nbval executed for the book build.

Three small chapters run under nbval in a subprocess, with their own table of contents
and cache: one passes (it prints, returns a value and shows a slider), one raises, one
has a cell nbval skips. Only the first may be stored, and the book's reader must find
it there, with its outputs and widget state, until a code cell changes.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from jupyter_cache import get_cache
from myst_nb.core.read import read_myst_markdown_notebook

ROOT = Path(__file__).resolve().parents[1]
HEADER = """---
jupytext:
  text_representation: {extension: .md, format_name: myst}
kernelspec: {display_name: Python 3, language: python, name: python3}
---

# A chapter
"""
GOOD = HEADER + """
```{code-cell} ipython3
print("hello", 6 * 7)
```

```{code-cell} ipython3
:tags: [remove-input]
import ipywidgets
ipywidgets.IntSlider(3)
```

```{code-cell} ipython3
sum(range(5))
```
"""
BAD = HEADER + """
```{code-cell} ipython3
x = 1
```

```{code-cell} ipython3
assert x == 2, "a chapter assert that fails"
```
"""
SKIPPED = HEADER + """
```{code-cell} ipython3
# NBVAL_SKIP
y = 1
```
"""


def book_reads(path: Path):
    return read_myst_markdown_notebook(path.read_text(), add_source_map=True, path=path)


def test_only_passing_chapters_are_stored_and_matched_by_their_code(tmp_path):
    pages = {"good": GOOD, "bad": BAD, "skipped": SKIPPED}
    for name, text in pages.items():
        (tmp_path / f"{name}.md").write_text(text)
    (tmp_path / "_toc.yml").write_text("format: jb-book\nroot: good\nchapters:\n  - file: bad\n  - file: skipped\n")
    cache_dir = tmp_path / "cache"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
           "NBVAL_TOC": str(tmp_path / "_toc.yml"), "NBVAL_JUPYTER_CACHE": str(cache_dir)}
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "conftest", "--rootdir", str(tmp_path),
         "--nbval-lax", "--nbval-current-env", *(str(tmp_path / f"{n}.md") for n in pages)],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 1, run.stdout + run.stderr       # bad.md fails its assert
    assert "1 failed" in run.stdout and "1 skipped" in run.stdout, run.stdout

    cache = get_cache(str(cache_dir))
    records = cache.list_cache_records()
    assert [Path(r.uri).name for r in records] == ["good.md"], [r.uri for r in records]
    record = cache.match_cache_notebook(book_reads(tmp_path / "good.md"))
    nb = cache.get_cache_bundle(record.pk).nb
    outputs = [cell.outputs for cell in nb.cells]
    assert outputs[0][0]["text"] == "hello 42\n"
    assert outputs[1][0]["data"]["application/vnd.jupyter.widget-view+json"]
    assert outputs[2][0]["data"]["text/plain"] == "10"
    state = nb.metadata["widgets"]["application/vnd.jupyter.widget-state+json"]["state"]
    assert any(w["model_name"] == "IntSliderModel" and w["state"]["value"] == 3 for w in state.values())
    assert [cell.execution_count for cell in nb.cells] == [1, 2, 3]
    assert nb.metadata["language_info"]["name"] == "python"
    assert record.data["executed_by"] == "nbval" and record.data["execution_seconds"] > 0

    for name in ("bad", "skipped"):
        try:
            cache.match_cache_notebook(book_reads(tmp_path / f"{name}.md"))
        except KeyError:
            pass
        else:
            raise AssertionError(f"{name}.md should not be in the cache")

    # a chapter edited after nbval ran no longer matches: the book executes it again
    (tmp_path / "good.md").write_text(GOOD.replace("6 * 7", "6 * 8"))
    try:
        cache.match_cache_notebook(book_reads(tmp_path / "good.md"))
    except KeyError:
        pass
    else:
        raise AssertionError("an edited chapter matched its stale cache record")


WRITER = """
import sys
sys.path.insert(0, {root!r})
from conftest import cache_lock
from jupyter_cache import get_cache
with cache_lock({cache!r}):
    get_cache({cache!r}).list_cache_records()        # the first use creates the tables
"""


def test_a_second_writer_waits_for_the_cache_lock(tmp_path):
    """pytest-xdist's two processes can store a chapter at the same moment, and each
    creates the cache on first use (CI once failed: "table settings already exists").
    A writer that finds the lock held waits, and writes once it is free."""
    import importlib.util
    import time

    spec = importlib.util.spec_from_file_location("book_conftest", ROOT / "conftest.py")
    plugin = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(plugin)       # the repository's conftest (tests/ has its own)
    cache_lock = plugin.cache_lock

    cache = tmp_path / "cache"
    code = WRITER.format(root=str(ROOT), cache=str(cache))
    with cache_lock(str(cache)):
        writer = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE, text=True)
        time.sleep(5)                     # long enough to import jupyter_cache and write
        assert writer.poll() is None and not cache.exists()
    assert writer.wait(timeout=120) == 0, writer.stderr.read()
    assert cache.exists() and get_cache(str(cache)).list_cache_records() == []
