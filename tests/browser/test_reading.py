"""Browser test of the built book as a reader meets it: one test per class of reading defect
that a program can find (issue 25).

Run after a book build, like test_pages.py (``BOOK_HTML`` names the HTML folder). On every
page:

- no interval ("[0.0072, 0.0378]"; its estimate may stand on the line above) and no
  relation before a number ("< 0.0001") in a table cell is broken across two lines at 1280 px (the rendered text's
  line boxes are counted, in Chromium);
- every character of the page's text has a glyph in an installed font (fontconfig's
  coverage, the fonts Chromium draws with): an emoji such as ✅ in Debian's Chromium without
  an emoji font is an empty box;
- no table header, figure caption or image description uses a code-style label
  (``E[V|mu_k]``, ``pi_DI``, ``P(mu_0)``, ``V_l``, ``sum_j``, ``do(pi)``) where the book's
  reader labels (E[V | μₖ], π_DI, P(μ₀), Vₗ, Σⱼ) belong;
- no sentence shows a budget's or a constant's code name (```n_eval_episodes```,
  ```budget.sensitivity_trials```, ```results.FOUND_TOL```) where its value belongs;
- no table cell shows a float's noise (0.0000982: a number opening with four zeros,
  which :func:`companion.book.formatting.figures` writes 9.82 × 10⁻⁵).

Pages outside the change that brought this test, known to fail at its base, are marked in
``KNOWN`` (non-strict: fixing them makes them pass).
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import os
import re
import subprocess
import time
from html.parser import HTMLParser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HTML = Path(os.environ.get("BOOK_HTML", ROOT / ".test_build" / "_build" / "html")).resolve()
SKIP_DIRS = {"_static", "_sources", "_images", "_sphinx_design_static", "_panels_static"}

KNOWN: dict[tuple[str, str], str] = {
}
"""(test, page) -> why it fails at this test's base; outside the change that brought it"""


def book_pages() -> list[Path]:
    if not HTML.is_dir():
        return []
    return sorted(p for p in HTML.rglob("*.html") if not SKIP_DIRS & set(p.relative_to(HTML).parts)
                  and p.name not in ("search.html", "genindex.html"))


def pages(test: str) -> list:
    out = []
    for p in book_pages():
        rel = str(p.relative_to(HTML))
        why = KNOWN.get((test, rel))
        out.append(pytest.param(p, id=rel, marks=[pytest.mark.xfail(reason=why, strict=False)] if why else []))
    return out


def open_page(driver, page: Path) -> None:
    driver.get(page.as_uri())
    deadline = time.time() + 10
    while driver.execute_script("return document.readyState") != "complete" and time.time() < deadline:
        time.sleep(0.1)
    # MathJax typesets after load and changes line breaks; wait for it where the page has it
    driver.execute_script("return window.MathJax && MathJax.startup && MathJax.startup.promise"
                          " ? MathJax.startup.promise.then(() => true) : true")
    time.sleep(0.3)


@pytest.fixture(scope="module")
def shown(driver):
    """What a page shows, read once per page: one load (and MathJax's typesetting) serves
    every check below, each of which reads its own part of it."""
    seen: dict[Path, dict] = {}

    def read(page: Path) -> dict:
        if page not in seen:
            open_page(driver, page)
            run = driver.execute_script
            seen[page] = {"width": run("return window.innerWidth"), "broken": run(BROKEN_JS, UNBROKEN),
                          "labels": run(LABELS_JS), "prose code": run(PROSE_CODE_JS),
                          "cells": run("return Array.from(document.querySelectorAll('article table td'))"
                                       ".map(c => c.textContent)"),
                          "unnumbered": run(UNNUMBERED_JS)}
        return seen[page]
    return read


# ---- intervals and relations are never broken across lines -----------------------------------

NUMBER = r"[-−]?\d[\d.,]*(?:\s×\s10[⁻⁰¹²³⁴⁵⁶⁷⁸⁹]+)?"
UNBROKEN = rf"\[{NUMBER},\s{NUMBER}\]|[<>≤≥]\s{NUMBER}"
"""the same pieces that companion.book.formatting.unbroken keeps whole"""

BROKEN_JS = r"""
const re = new RegExp(arguments[0], 'gu');
const out = [];
document.querySelectorAll('article table td, article table th').forEach(cell => {
  const walker = document.createTreeWalker(cell, NodeFilter.SHOW_TEXT);
  for (let node = walker.nextNode(); node; node = walker.nextNode()) {
    for (const m of node.data.matchAll(re)) {
      const range = document.createRange();
      range.setStart(node, m.index);
      range.setEnd(node, m.index + m[0].length);
      const tops = new Set(Array.from(range.getClientRects()).filter(r => r.width > 0)
                                 .map(r => Math.round(r.top)));
      if (tops.size > 1) out.push(`${m[0]} (on ${tops.size} lines, in "${cell.textContent.trim().slice(0, 50)}")`);
    }
  }
});
return out;
"""


@pytest.mark.parametrize("page", pages("unbroken"))
def test_no_interval_or_relation_breaks_across_lines(shown, page: Path):
    assert shown(page)["width"] == 1280
    broken = shown(page)["broken"]
    assert not broken, f"{page.name}: table cells broken inside an interval or a relation: {broken[:8]}"


# ---- every character has a font ----------------------------------------------------------------

class _Text(HTMLParser):
    """The text a page shows: everything outside <script>, <style> and MathJax's TeX."""

    def __init__(self):
        super().__init__()
        self.parts: list[str] = []
        self.hidden = 0

    def handle_starttag(self, tag, attrs):
        if tag in ("script", "style"):
            self.hidden += 1

    def handle_endtag(self, tag):
        if tag in ("script", "style") and self.hidden:
            self.hidden -= 1

    def handle_data(self, data):
        if not self.hidden:
            self.parts.append(data)


def page_text(page: Path) -> str:
    parser = _Text()
    parser.feed(page.read_text(encoding="utf-8", errors="replace"))
    return "".join(parser.parts)


@functools.cache
def has_font(codepoint: int) -> bool:
    """Whether an installed font has a glyph for ``codepoint`` (fontconfig, as Chromium asks)."""
    done = subprocess.run(["fc-list", f":charset={codepoint:x}", "family"], capture_output=True, text=True)
    return bool(done.stdout.strip())


def test_fontconfig_answers():
    """The check below is only as good as fontconfig: a letter has a font, an emoji has none
    on the machines this book is tested on (Debian's Chromium without an emoji font)."""
    assert has_font(ord("μ")) and has_font(ord("✓")), "fontconfig finds no font for μ or ✓"


@pytest.mark.parametrize("page", pages("glyphs"))
def test_every_character_has_a_font(page: Path):
    chars = {c for c in page_text(page) if ord(c) > 0x7F and not c.isspace()}
    missing = sorted(f"{c} (U+{ord(c):04X})" for c in chars if not has_font(ord(c)))
    assert not missing, f"{page.name} shows characters that no installed font has (drawn as boxes): {missing}"


# ---- reader labels, not code names, in headers, captions and image descriptions --------------

CODE_LABEL = re.compile(r"E\[[Vr]\|[^\]]*\]|E\[[Vr] ?\| ?(?:mu|pi)_|\bpi_DI\b|\bP\(mu_|\bmu_\d|\bmu_k\b|\b[VlhT]_[lukb0-9]\b"
                        r"|\bsum_j\b|\bdo\(pi\)|\bv_b\b|\bgamma\b")
"""a label in code's spelling: E[V|mu_k], pi_DI, P(mu_0), V_l, h_k, l_0, sum_j, do(pi), v_b, gamma"""

LABELS_JS = r"""
const text = el => {   // what the words say: typeset mathematics (and its MathML copy) left out
  const copy = el.cloneNode(true);
  copy.querySelectorAll('mjx-container, script, .MathJax, math').forEach(m => m.remove());
  return copy.textContent;
};
const out = [];
document.querySelectorAll('article table th').forEach(th => out.push(['table header', text(th)]));
document.querySelectorAll('article figcaption').forEach(c => out.push(['caption', text(c)]));
document.querySelectorAll('article img[alt]').forEach(i => out.push(['image description', i.alt]));
document.querySelectorAll('article .plotly-graph-div :is(.xtitle, .ytitle, .legendtext, .slider-current-value)')
  .forEach(t => out.push(['plotly label', t.textContent]));
return out;
"""


@pytest.mark.parametrize("page", pages("code labels"))
def test_no_code_style_label(shown, page: Path):
    texts = shown(page)["labels"]
    bad = sorted({f"{kind}: {text.strip()[:70]}" for kind, text in texts if CODE_LABEL.search(text)})
    assert not bad, f"{page.name}: labels in code's spelling: {bad}"


# ---- a budget's value, not its name, in the prose -----------------------------------------------

def budget_fields() -> set[str]:
    """The field names of every stage's budget (``BUDGETS`` of the package's modules)."""
    names = set()
    for module in ("companion.bandit.model", "companion.racing.drivers", "companion.racing.experts",
                   "companion.racing.basis", "companion.racing.oracle", "companion.racing.transfer",
                   "companion.racing.ceiling", "companion.studies.study", "companion.studies.racemap"):
        budgets = getattr(importlib.import_module(module), "BUDGETS", {})
        for budget in budgets.values():
            names |= {f.name for f in dataclasses.fields(budget)}
    return names - {"seed"}


PROSE_CODE_JS = r"""
return Array.from(document.querySelectorAll('article p code, article li code'))
  .filter(c => !c.closest('div.cell, div.highlight, pre, table'))
  .map(c => c.textContent.trim());
"""
CONSTANT = re.compile(r"^(?:budget|B|SB|bb|results|config|CONFIG)\.\w+$|^\w+\.[A-Z][A-Z0-9_]+$")
"""``budget.x`` or ``module.CONSTANT``: a number by its name"""


@pytest.mark.parametrize("page", pages("budget names"))
def test_no_budget_named_where_its_value_belongs(shown, page: Path):
    fields = budget_fields()
    bad = sorted({c for c in shown(page)["prose code"] if c in fields or CONSTANT.match(c)})
    assert not bad, f"{page.name}: the prose names these where their values belong: {bad}"


# ---- float noise ---------------------------------------------------------------------------------

NOISE = re.compile(r"(?<![\d.])-?0\.0000\d+")


@pytest.mark.parametrize("page", pages("float noise"))
def test_no_float_noise_in_tables(shown, page: Path):
    bad = sorted({m.group(0) for c in shown(page)["cells"] for m in NOISE.finditer(c)})
    assert not bad, f"{page.name}: numbers with four leading zeros (formatting.figures writes them 9.8 × 10⁻⁵): {bad}"


# ---- every figure is numbered --------------------------------------------------------------------

UNNUMBERED_JS = r"""
// every drawn figure of a chapter (a matplotlib image or a plotly figure in a cell's output)
// sits in a numbered <figure> whose caption says "Fig. N"
const out = [];
document.querySelectorAll('article div.cell_output img, article div.cell_output div.plotly-graph-div')
  .forEach(el => {
    const fig = el.closest('figure');
    const cap = fig && fig.querySelector('figcaption');
    if (!cap || !/Fig\.\s*\d+/.test(cap.textContent)) {
      out.push((el.getAttribute('alt') || el.className || el.tagName).slice(0, 60));
    }
  });
return out;
"""


@pytest.mark.parametrize("page", pages("numbered figures"))
def test_every_figure_is_numbered_with_a_caption(shown, page: Path):
    bad = shown(page)["unnumbered"]
    assert not bad, f"{page.name}: figures without a numbered caption: {bad}"
