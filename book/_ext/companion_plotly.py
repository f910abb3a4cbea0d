"""Sphinx extension of the companion: plotly.js for the kernel-free slider figures.

``companion.book.plotting.interactive`` writes each figure without its JavaScript (4.6 MiB).
This copies ``plotly.min.js`` from the installed plotly package into the built
``_static`` (so the file is not kept in git, and its version is the lock's) and loads it
on the pages that hold a plotly figure, before require.js (which the widget pages load),
so that plotly.js defines ``window.Plotly`` instead of registering as an AMD module.
"""

from __future__ import annotations

from pathlib import Path

MARK = 'class="plotly-graph-div"'
"""How a figure written by plotly's ``to_html`` shows in a page's body."""


def plotly_js() -> Path:
    import plotly

    path = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
    if not path.is_file():
        raise FileNotFoundError(f"plotly {plotly.__version__} has no {path}: the slider figures need it")
    return path


def _add_static(app, config):
    config.html_static_path.append(str(plotly_js()))  # a file in html_static_path is copied to _static


def _load_on_plotly_pages(app, pagename, templatename, context, doctree):
    if MARK in context.get("body", ""):
        app.add_js_file("plotly.min.js", priority=300)


def setup(app):
    app.connect("config-inited", _add_static)
    app.connect("html-page-context", _load_on_plotly_pages)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
