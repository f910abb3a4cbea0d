"""pytest set-up: run the jupytext (MyST markdown) notebooks with nbval.

nbval only collects ``.ipynb`` files. The chapters are text notebooks (``.md`` with a
jupytext header), so this plugin hands every chapter of the book (every file that
``_toc.yml`` names, the same set the book builds) to nbval's collector, reading it
through jupytext instead of nbformat. A draft notebook outside the toc is neither
built nor tested until it is added to the toc. The notebooks store no outputs: nbval
runs in ``--nbval-lax`` mode (set in pyproject.toml; a cell fails only if it raises),
and the numbers are checked by ``assert`` cells in the notebooks.
"""

from __future__ import annotations

from pathlib import Path
from unittest import mock

import jupytext
import nbval.plugin
import yaml

ROOT = Path(__file__).resolve().parent


def toc_files(toc: Path = ROOT / "_toc.yml") -> set[Path]:
    """The ``.md`` files that the book's table of contents names (root, chapters, parts)."""
    found: set[Path] = set()

    def walk(node):
        if isinstance(node, dict):
            for key in ("root", "file"):
                if isinstance(node.get(key), str):
                    found.add((ROOT / node[key]).with_suffix(".md").resolve())
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for item in node:
                walk(item)

    walk(yaml.safe_load(toc.read_text()))
    return found


CHAPTERS = toc_files()


def is_text_notebook(path: Path) -> bool:
    """A chapter of the book: named in ``_toc.yml``, with a jupytext kernel header."""
    if path.suffix != ".md" or path.resolve() not in CHAPTERS:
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
