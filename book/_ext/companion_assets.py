"""Sphinx extension of the companion: keep each page's scripts unique.

Jupyter Book 1 with Sphinx 7.4 registers sphinx-thebe's inline configuration script
twice, and its ``const THEBE_JS_URL`` then throws "Identifier has already been
declared" in the browser. This drops exact duplicates from each page's script list,
keeping the first occurrence (the copies differ only in a filename of None against "").
"""


def _dedupe_scripts(app, pagename, templatename, context, doctree):
    scripts = context.get("script_files")
    if not scripts:
        return
    seen, unique = set(), []
    for js in scripts:
        key = (getattr(js, "filename", None) or "", tuple(sorted(getattr(js, "attributes", {}).items())))
        if key not in seen:
            seen.add(key)
            unique.append(js)
    context["script_files"] = unique


def _problem_titles(app, doctree):
    """sphinx-proof has no "problem" type: a ``prf:definition`` with ``:class: problem``
    keeps the definitions' counter but is titled "Problem N", as the paper's Problem 1."""
    from sphinx_proof.nodes import definition_node

    for node in doctree.findall(definition_node):
        if "problem" in node.get("classes", []):
            node["realtype"] = "problem"


def setup(app):
    app.connect("html-page-context", _dedupe_scripts, priority=900)
    app.connect("doctree-read", _problem_titles)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
