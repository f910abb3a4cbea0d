"""Test of the built book's take-away files: each chapter links its executed notebook and source.

Run after a book build, like test_pages.py (``BOOK_HTML`` names the HTML folder). Every
chapter of ``_toc.yml`` under ``notebooks/`` must link, from its page, an ``.ipynb``
that exists, is a valid notebook and holds outputs (the executed one of the same
build, offered by ``book/_ext/companion_downloads.py``), and its ``.md`` source, which
must be the chapter's jupytext file.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from urllib.parse import unquote, urlsplit

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[2]
HTML = Path(os.environ.get("BOOK_HTML", ROOT / ".test_build" / "_build" / "html")).resolve()


def chapters() -> list[str]:
    """The toc's chapters that are notebooks (``notebooks/<name>``)."""
    found = re.findall(r"file:\s*(notebooks/\S+)", (ROOT / "_toc.yml").read_text())
    assert found, "_toc.yml names no chapter under notebooks/"
    return found


def _linked(page: Path, suffix: str) -> Path:
    hrefs = re.findall(r'href="([^"]+)"', page.read_text(encoding="utf-8"))
    hits = [h for h in hrefs if urlsplit(h).path.endswith(suffix) and "_sources/" in h]
    assert hits, f"{page.name} links no {suffix} download (hrefs to _sources: {[h for h in hrefs if '_sources' in h]})"
    target = (page.parent / unquote(urlsplit(hits[0]).path)).resolve()
    assert target.is_file(), f"{page.name} links {hits[0]}, which is not in the build"
    return target


@pytest.mark.parametrize("chapter", chapters())
def test_chapter_offers_notebook_and_source(chapter: str):
    page = HTML / f"{chapter}.html"
    assert page.is_file(), f"no page {page}: build the book first (make test does)"
    nb = nbformat.read(_linked(page, ".ipynb"), as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    with_outputs = [c for c in code if c.get("outputs")]
    assert code and with_outputs, f"{chapter}.ipynb has {len(code)} code cells, none with outputs"
    errors = [o for c in code for o in c.outputs if o.output_type == "error"]
    assert not errors, f"{chapter}.ipynb holds errors: {[o.ename for o in errors]}"
    source = _linked(page, ".md")
    assert source.read_text(encoding="utf-8") == (ROOT / f"{chapter}.md").read_text(encoding="utf-8"), \
        f"{source} is not the chapter's source {chapter}.md"
