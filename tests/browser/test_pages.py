"""Browser test of the built book: every page opened in headless Chromium.

Run after a book build (``make test`` does it): ``pytest tests/browser`` with
``BOOK_HTML`` pointing at the HTML folder (default ``.test_build/_build/html``).
For every page it asserts: no JavaScript error in the console, every image loaded
(``naturalWidth > 0``), and every internal link (file and ``#anchor``) resolves;
no page shows an ipywidgets slider (without a kernel it would redraw nothing;
chapter 02 keeps its widget cell's code and hides its output); the page shows its provenance
(commit, digest of ``environment.lock``, profile, date, machine) and it matches this
checkout; at 1280 px no table and no code cell is wider than its column. Without a
browser, the paper's structure is checked in the HTML: Problem 1, Example 1 and
Theorem 1 numbered and labelled, the equations numbered (1)-(4) as in the paper, and
every glossary row linked to where its symbol is defined. Screenshots are saved under
``test-artifacts/screenshots/``.
"""

from __future__ import annotations

import hashlib
import os
import re
import subprocess
import time
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

ROOT = Path(__file__).resolve().parents[2]
HTML = Path(os.environ.get("BOOK_HTML", ROOT / ".test_build" / "_build" / "html")).resolve()
SHOTS = ROOT / "test-artifacts" / "screenshots"
SKIP_DIRS = {"_static", "_sources", "_images", "_sphinx_design_static", "_panels_static"}


def book_pages() -> list[Path]:
    if not HTML.is_dir():
        return []
    return sorted(p for p in HTML.rglob("*.html") if not SKIP_DIRS & set(p.relative_to(HTML).parts))


class _Scan(HTMLParser):
    def __init__(self):
        super().__init__()
        self.ids: set[str] = set()
        self.links: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("id", "name"):
            if a.get(key):
                self.ids.add(a[key])
        if tag == "a" and a.get("href"):
            self.links.append(a["href"])


_scans: dict[Path, _Scan] = {}


def scan(page: Path) -> _Scan:
    if page not in _scans:
        s = _Scan()
        s.feed(page.read_text(encoding="utf-8", errors="replace"))
        _scans[page] = s
    return _scans[page]


def test_book_was_built():
    assert HTML.is_dir(), f"no built book at {HTML}: build it first (make test does)"
    names = {p.name for p in book_pages()}
    assert "intro.html" in names, sorted(names)


@pytest.mark.parametrize("page", book_pages(), ids=lambda p: str(p.relative_to(HTML)))
def test_page(driver, page: Path):
    driver.get(page.as_uri())
    deadline = time.time() + 10
    while driver.execute_script("return document.readyState") != "complete" and time.time() < deadline:
        time.sleep(0.1)
    html = page.read_text(encoding="utf-8")
    # an ipywidgets view embedded in a static page would offer a control that redraws
    # nothing; the widget manager renders asynchronously after require.js loads, so give it
    # time to show one before asserting that none appears
    has_widgets = "application/vnd.jupyter.widget-view+json" in html
    if has_widgets:
        time.sleep(3)
    time.sleep(0.3)
    SHOTS.mkdir(parents=True, exist_ok=True)
    driver.save_screenshot(str(SHOTS / (str(page.relative_to(HTML)).replace("/", "__") + ".png")))

    errors = [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, f"JavaScript errors on {page.name}: {errors}"

    broken = driver.execute_script(
        "return Array.from(document.images).filter(i => !i.complete || i.naturalWidth === 0).map(i => i.src)")
    assert not broken, f"images that did not load on {page.name}: {broken}"

    n = driver.execute_script(
        "return document.querySelectorAll('.widget-slider, .jupyter-widgets input[type=range]').length")
    assert n == 0, f"{page.name} shows {n} ipywidgets slider(s), which cannot redraw without a kernel"

    check_provenance(driver, page)
    check_no_overflow(driver, page)

    bad = []
    for href in scan(page).links:
        parts = urlsplit(href)
        if parts.scheme or href.startswith("//") or href.startswith("mailto:"):
            continue
        target = page if not parts.path else (page.parent / unquote(parts.path)).resolve()
        if target.is_dir():
            target = target / "index.html"
        if not target.exists():
            bad.append(href)
        elif parts.fragment and target.suffix == ".html" and unquote(parts.fragment) not in scan(target).ids:
            bad.append(href)
    assert not bad, f"internal links that do not resolve on {page.name}: {bad}"


def checkout_commit() -> str | None:
    done = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True)
    return done.stdout.strip() if done.returncode == 0 else None


def check_provenance(driver, page: Path) -> None:
    """The footer line of book/_ext/companion_provenance.py, shown and true to this checkout."""
    info = driver.execute_script("""
        const el = document.querySelector('.companion-provenance');
        if (!el) return null;
        const r = el.getBoundingClientRect();
        return {text: el.textContent, shown: r.width > 0 && r.height > 0, ...el.dataset};""")
    assert info, f"{page.name} shows no provenance footer"
    assert info["shown"], f"{page.name}: the provenance footer is hidden"
    assert re.fullmatch(r"[0-9a-f]{40}", info["commit"]), f"{page.name}: commit {info['commit']!r}"
    short = info["commit"][:10]
    assert short in info["text"], f"{page.name}: the footer does not print commit {short}"
    head = checkout_commit()
    if head:
        assert info["commit"] == head, f"{page.name} was built from {info['commit']}, the checkout is at {head}"
    assert info["dirty"] in ("true", "false"), info["dirty"]
    lock = hashlib.sha256((ROOT / "environment.lock").read_bytes()).hexdigest()[:12]
    assert info["lock"] == lock and lock in info["text"], f"{page.name}: lock {info['lock']!r}, the file's is {lock}"
    assert info["profile"] in ("ci", "full") and info["profile"] in info["text"], info["profile"]
    assert re.fullmatch(r"\d{4}-\d\d-\d\d \d\d:\d\d UTC", info["built"]), info["built"]
    assert info["cpus"].isdigit() and info["platform"], (info["cpus"], info["platform"])


OVERFLOW_JS = """
const out = [];
const check = (el, what) => {
  const box = el.closest('.pst-scrollable-table-container, div.cell_output, div.cell_input, div.output, div.highlight')
              || el.parentElement;
  for (const [node, name] of [[el, 'itself'], [box, 'its container']]) {
    if (node.scrollWidth > node.clientWidth + 1)
      out.push(`${what} (${name}: ${node.scrollWidth} px in ${node.clientWidth} px): ${el.textContent.trim().slice(0, 60)}`);
  }
};
document.querySelectorAll('article table').forEach(t => check(t, 'table'));
document.querySelectorAll('article div.cell pre, article div.highlight pre').forEach(p => check(p, 'code'));
return out;
"""


def check_no_overflow(driver, page: Path) -> None:
    """At 1280 px (the driver's window) tables and code cells fit their column."""
    assert driver.execute_script("return window.innerWidth") == 1280
    wide = driver.execute_script(OVERFLOW_JS)
    assert not wide, f"{page.name}: content wider than its column at 1280 px: {wide}"


# The paper's structure, read from the HTML (no browser needed)

def _page(name: str) -> str:
    path = HTML / name
    if not path.exists():
        pytest.skip(f"{name} is not in this build")
    return path.read_text(encoding="utf-8")


@pytest.mark.parametrize("page, label, caption", [
    ("book/intro.html", "prob-transfer", "Problem 1"),
    ("notebooks/01_bandit_example.html", "ex-bandit", "Example 1"),
    ("notebooks/02_causal_bounds.html", "thm-bounds", "Theorem 1"),
])
def test_numbered_statements(page, label, caption):
    html = _page(page)
    m = re.search(rf'<div class="proof [^"]*" id="{label}".*?<span class="caption-number">([^<]*)</span>', html, re.S)
    assert m, f"no numbered statement {label!r} on {page}"
    assert m.group(1).strip() == caption, (label, m.group(1))


@pytest.mark.parametrize("page, label, number", [
    ("book/intro.html", "eq-learner-problem", 1),
    ("book/intro.html", "eq-ucb-index", 2),
    ("notebooks/02_causal_bounds.html", "eq-bound-always", 3),
    ("notebooks/02_causal_bounds.html", "eq-bound-expert", 4),
])
def test_equations_carry_the_papers_numbers(page, label, number):
    html = _page(page)
    m = re.search(rf'<span class="eqno">\((\d+)\)<a class="headerlink" href="#equation-{label}"', html)
    assert m, f"equation {label!r} is not numbered on {page}"
    assert int(m.group(1)) == number, f"{label} is ({m.group(1)}), the paper's number is ({number})"


def test_glossary_links_every_symbol():
    html = _page("book/glossary.html")
    rows = re.findall(r"<tr[^>]*>(.*?)</tr>", html, re.S)
    body = [r for r in rows if "<td" in r]
    assert len(body) >= 25, f"the glossary has {len(body)} rows"
    for row in body:
        cells = re.findall(r"<td[^>]*>(.*?)</td>", row, re.S)
        assert len(cells) == 4, row[:200]
        assert '<a class="reference internal"' in cells[2], f"glossary row without a link: {cells[0][:120]}"


def test_algorithm_box_numbers_its_lines_as_the_paper():
    """The typeset Algorithm 1 (chapter 03) shows lines 1 to 10 in order; the loop body
    (lines 4-8) is a list nested in line 3, so its wrapped lines stay indented."""
    from html.parser import HTMLParser

    html = _page("notebooks/03_causal_ucb.html")
    start = html.find('id="alg-transfer"')
    assert start > 0, "no Algorithm 1 box (id alg-transfer) on chapter 03"
    box = html[start:html.find("</section>", start) if "</section>" in html[start:] else None]

    class Lines(HTMLParser):
        def __init__(self):
            super().__init__()
            self.stack, self.numbers, self.depths = [], [], []

        def handle_starttag(self, tag, attrs):
            if tag == "ol":
                self.stack.append(int(dict(attrs).get("start") or 1))
            elif tag == "li" and self.stack:
                self.numbers.append(self.stack[-1])
                self.depths.append(len(self.stack))
                self.stack[-1] += 1

        def handle_endtag(self, tag):
            if tag == "ol" and self.stack:
                self.stack.pop()

    p = Lines()
    p.feed(box)
    assert p.numbers[:10] == list(range(1, 11)), p.numbers
    assert p.depths[3:8] == [2] * 5 and {p.depths[i] for i in (0, 1, 2, 8, 9)} == {1}, p.depths
