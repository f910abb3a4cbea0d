"""Sphinx extension of the companion: each chapter offers its executed notebook.

sphinx-book-theme's download menu lists the page's ``.md`` source, and an ``.ipynb``
only when a launch provider (Binder, Colab, ...) is configured: the book has none, as it
builds offline. myst-nb writes every notebook it executed, with its outputs, to
``<build>/jupyter_execute/<page>.ipynb``; this copies that file next to the page's source
in ``_sources/`` and names it in ``ipynb_source``, which the theme's menu then links as
``.ipynb`` (the theme's own launch code does the same when a provider is set).
"""

from __future__ import annotations

from pathlib import Path

import jupytext
import nbformat
from jupyter_cache import get_cache


def _offer_notebook(app, pagename, templatename, context, doctree):
    if app.builder.format != "html" or not context.get("sourcename", "").endswith(".md"):
        return
    executed = Path(app.outdir).parent / "jupyter_execute" / f"{pagename}.ipynb"
    if not executed.is_file():  # a page of prose, not a notebook
        return
    target = Path(app.outdir) / "_sources" / f"{pagename}.ipynb"
    target.parent.mkdir(parents=True, exist_ok=True)
    nb = nbformat.read(executed, as_version=4)
    if not any(c.get("outputs") for c in nb.cells if c.cell_type == "code"):
        nb = _from_cache(app, pagename) or nb   # taken from the execution cache: outputs live there
    nbformat.write(nb, target)
    context["ipynb_source"] = f"{pagename}.ipynb"


def _from_cache(app, pagename):
    """The page's notebook with the outputs of its jupyter-cache record, if it has one."""
    path = app.config.nb_execution_cache_path or str(Path(app.outdir).parent / ".jupyter_cache")
    source = Path(app.srcdir) / f"{pagename}.md"
    if not (Path(path).is_dir() and source.is_file()):
        return None
    try:
        _, nb = get_cache(path).merge_match_into_notebook(jupytext.read(source))
    except KeyError:   # no record matches this notebook's code
        return None
    return nb


def setup(app):
    # before sphinx-book-theme fills its header buttons (priority 501)
    app.connect("html-page-context", _offer_notebook, priority=450)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
