"""pytest set-up: run the jupytext (MyST markdown) notebooks with nbval.

nbval only collects ``.ipynb`` files. The chapters are text notebooks (``.md`` with a
jupytext header), so this plugin hands every chapter of the book (every file that
``_toc.yml`` names, the same set the book builds) to nbval's collector, reading it
through jupytext instead of nbformat. A draft notebook outside the toc is neither
built nor tested until it is added to the toc. The notebooks store no outputs: nbval
runs in ``--nbval-lax`` mode (set in pyproject.toml; a cell fails only if it raises),
and the numbers are checked by ``assert`` cells in the notebooks.

One execution serves the test and the book. When ``$NBVAL_JUPYTER_CACHE`` names a
jupyter-cache folder (``make test`` points it at the one its ``-W`` book build reads,
``.test_build/_build/.jupyter_cache``), each chapter's outputs are rebuilt from the
kernel messages nbval reads, by nbclient's own message handling (the code myst-nb
executes with, widget state included), and the executed notebook is stored there.
The book build then finds it ("Using cached notebook") instead of running it again.
It stays honest because myst-nb matches a cache record by the hash of the chapter's
code cells (sources and cell metadata) and kernelspec: a chapter edited after nbval
ran does not match and is executed again. A chapter is stored only if every one of
its code cells ran under nbval and passed; a failed, skipped or deselected cell keeps
the chapter out of the cache.
"""

from __future__ import annotations

import copy
import os
import time
import warnings
from pathlib import Path
from unittest import mock

import jupytext
import nbval.kernel
import nbval.plugin
import pytest
import yaml

from companion.pipeline import session

session.start()   # the tests run the pipeline: set up as the command line does (before NumPy loads)

ROOT = Path(__file__).resolve().parent
CACHE_VAR = "NBVAL_JUPYTER_CACHE"
TOC_VAR = "NBVAL_TOC"  # another table of contents (the plugin's own test uses one)


def toc_files(toc: Path = ROOT / "_toc.yml") -> set[Path]:
    """The ``.md`` files that the book's table of contents names (root, chapters, parts)."""
    found: set[Path] = set()
    base = toc.resolve().parent

    def walk(node):
        if isinstance(node, dict):
            for key in ("root", "file"):
                if isinstance(node.get(key), str):
                    found.add((base / node[key]).with_suffix(".md").resolve())
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for item in node:
                walk(item)

    walk(yaml.safe_load(toc.read_text()))
    return found


CHAPTERS = toc_files(Path(os.environ[TOC_VAR]) if os.environ.get(TOC_VAR) else ROOT / "_toc.yml")


def is_text_notebook(path: Path) -> bool:
    """A chapter of the book: named in ``_toc.yml``, with a jupytext kernel header."""
    if path.suffix != ".md" or path.resolve() not in CHAPTERS:
        return False
    head = path.read_text(encoding="utf-8")[:600]
    return head.startswith("---") and "jupytext:" in head and "kernelspec:" in head


class _Outputs:
    """A chapter's outputs, built as nbclient builds them while nbval runs its cells.

    nbval keeps only what it compares (no ``clear_output``, no widget comms). Here every
    iopub message of a cell's execution goes through ``NotebookClient.process_message``,
    which handles streams, displays, ``clear_output``, display updates, the Output
    widget and the widget state exactly as when myst-nb executes a chapter.
    """

    def __init__(self, nb, kernel):
        from nbclient import NotebookClient

        self.nb = copy.deepcopy(nb)
        for cell in self.nb.cells:
            if cell.cell_type == "code":
                cell.outputs, cell.execution_count = [], None
        self.client = NotebookClient(self.nb, km=kernel.km, record_timing=False)
        self.client.kc = kernel.kc  # the Output widget mimic syncs its state through it
        self.code = [i for i, c in enumerate(self.nb.cells) if c.cell_type == "code"]
        self.next = 0                 # position in self.code of the next cell to match
        self.running: dict[str, int] = {}   # execute msg_id -> cell index
        self.executed = 0
        self.errors = 0
        self.started = time.perf_counter()
        self.language_info = self._language_info(kernel.kc)

    @staticmethod
    def _language_info(kc) -> dict | None:
        msg_id = kc.kernel_info()
        deadline = time.time() + 30
        while time.time() < deadline:
            reply = kc.get_shell_msg(timeout=30)
            if reply["parent_header"].get("msg_id") == msg_id:
                return reply["content"].get("language_info")
        return None

    def started_cell(self, source: str, msg_id: str) -> None:
        """nbval sent ``source`` for execution: find its cell (the next one with it)."""
        for pos in range(self.next, len(self.code)):
            index = self.code[pos]
            if self.nb.cells[index].source == source:
                self.next = pos + 1
                self.running[msg_id] = index
                self.executed += 1
                cell = self.nb.cells[index]
                cell.outputs = []
                # nbval executes with store_history=False, so the kernel's count does not
                # advance: number the cells in the order they ran, as a fresh kernel would
                cell.execution_count = self.executed
                self.client.clear_before_next_output = False
                self.client.clear_display_id_mapping(index)
                return

    def message(self, msg: dict) -> None:
        from nbclient.exceptions import CellExecutionComplete

        index = self.running.get(msg.get("parent_header", {}).get("msg_id"))
        if index is None:
            return
        if msg["msg_type"] == "error":
            self.errors += 1
        cell = self.nb.cells[index]
        count = cell.execution_count
        try:
            self.client.process_message(msg, cell, index)
        except CellExecutionComplete:
            pass
        cell.execution_count = count

    def complete(self) -> bool:
        return self.executed == len(self.code) and self.errors == 0

    def notebook(self):
        self.client.set_widgets_metadata()
        if self.language_info:
            self.nb.metadata["language_info"] = self.language_info
        return self.nb


class JupytextNotebook(nbval.plugin.IPyNbFile):
    """nbval's notebook collector, reading a jupytext text notebook (and, when
    ``$NBVAL_JUPYTER_CACHE`` is set, storing the executed chapter for the book)."""

    outputs: _Outputs | None = None

    def collect(self):
        self.failed_items: list[str] = []

        def read(path, as_version=4):
            return jupytext.read(path)

        with mock.patch.object(nbval.plugin.nbformat, "read", read):
            yield from super().collect()

    def setup(self):
        from companion.cli.chapters import IpcKernelManager

        # nbval starts the kernel here: over IPC, where ipykernel does not warn (chapters.over_ipc)
        with mock.patch.object(nbval.kernel, "KernelManager", IpcKernelManager):
            super().setup()
        if not os.environ.get(CACHE_VAR):
            return
        self.outputs = _Outputs(self.nb, self.kernel)
        execute = self.kernel.execute_cell_input

        def execute_and_note(cell_input, allow_stdin=None):
            msg_id = execute(cell_input, allow_stdin=allow_stdin)
            self.outputs.started_cell(cell_input, msg_id)
            return msg_id

        self.kernel.execute_cell_input = execute_and_note

    def get_kernel_message(self, timeout=None, stream="iopub"):
        msg = super().get_kernel_message(timeout=timeout, stream=stream)
        if self.outputs is not None and stream == "iopub":
            self.outputs.message(msg)
        return msg

    def teardown(self):
        try:
            if self.outputs is not None:
                store_executed(self)
        finally:
            super().teardown()


def cache_lock(cache_dir: str):
    """One writer of the execution cache at a time (a context manager: the artifacts'
    :func:`~companion.pipeline.artifacts.file_lock` on ``<cache_dir>.lock``). Under pytest-xdist two
    processes can finish a chapter at once, and jupyter-cache creates its SQLite tables on
    first use: both would, and the second would fail ("table settings already exists")."""
    from companion.pipeline.artifacts import file_lock

    path = Path(cache_dir)
    return file_lock(path.parent / f"{path.name}.lock")


def store_executed(collector: JupytextNotebook) -> None:
    """Put the chapter that nbval just ran into the book's execution cache, if every
    code cell ran and passed; say why not otherwise."""
    from jupyter_cache import get_cache
    from jupyter_cache.base import CacheBundleIn

    out, path = collector.outputs, Path(collector.path)
    if collector.failed_items or not out.complete():
        reason = (f"cells that did not pass: {', '.join(collector.failed_items)}" if collector.failed_items
                  else f"{out.executed} of {len(out.code)} code cells ran, {out.errors} raised")
        warnings.warn(f"{path.name} not stored for the book build ({reason})", stacklevel=1)
        return
    seconds = time.perf_counter() - out.started
    nb = out.notebook()
    # myst-nb reads the chapter with its own parser: it must hash to the same record
    from myst_nb.core.read import read_myst_markdown_notebook

    as_book_reads = read_myst_markdown_notebook(path.read_text(encoding="utf-8"), add_source_map=True, path=path)
    with cache_lock(os.environ[CACHE_VAR]):
        cache = get_cache(os.environ[CACHE_VAR])
        record = cache.cache_notebook_bundle(
            CacheBundleIn(nb, str(path.resolve()), data={"execution_seconds": seconds, "executed_by": "nbval"}),
            check_validity=False, overwrite=True)
        hashed = cache.create_hashed_notebook(as_book_reads)[1]
    if hashed != record.hashkey:
        warnings.warn(f"{path.name}: myst-nb reads other code cells than jupytext; "
                      "the book build will execute it again", stacklevel=1)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if isinstance(item.parent, JupytextNotebook) and not report.passed:
        item.parent.failed_items.append(f"{item.name} ({report.when}: {report.outcome})")


def pytest_collect_file(file_path: Path, parent):
    if is_text_notebook(file_path):
        return JupytextNotebook.from_parent(parent, path=file_path)
    return None
