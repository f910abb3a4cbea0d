"""pytest set-up: run the jupytext (MyST markdown) notebooks with nbval.

nbval only collects ``.ipynb`` files. The chapters are text notebooks (``.md`` with a
jupytext header), so this plugin hands every such file under ``notebooks/`` and
``book/`` to nbval's collector, reading it through jupytext instead of nbformat. The
notebooks store no outputs: nbval runs in ``--nbval-lax`` mode (a cell fails only if
it raises; ``--nbval-lax`` in pyproject.toml), and the numbers are checked by ``assert`` cells in the notebooks.
"""

from __future__ import annotations

from pathlib import Path
from unittest import mock

import jupytext
import nbval.plugin
import pytest

ROOT = Path(__file__).resolve().parent
NOTEBOOK_DIRS = (ROOT / "notebooks", ROOT / "book")


def is_text_notebook(path: Path) -> bool:
    """A ``.md`` file whose front matter declares a jupytext kernel."""
    if path.suffix != ".md" or not any(d in path.parents for d in NOTEBOOK_DIRS):
        return False
    head = path.read_text(encoding="utf-8")[:600]
    return head.startswith("---") and "jupytext:" in head and "kernelspec:" in head


class JupytextNotebook(nbval.plugin.IPyNbFile):
    """nbval's notebook collector, reading a jupytext text notebook."""

    def collect(self):
        def read(path, as_version=4):
            return jupytext.read(path)

        with mock.patch.object(nbval.plugin.nbformat, "read", read):
            yield from super().collect()


def pytest_collect_file(file_path: Path, parent):
    if is_text_notebook(file_path):
        return JupytextNotebook.from_parent(parent, path=file_path)
    return None
