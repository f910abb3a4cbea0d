"""Browser test of the built book: every page opened in headless Chromium.

Run after a book build (``make test`` does it): ``pytest tests/browser`` with
``BOOK_HTML`` pointing at the HTML folder (default ``.test_build/_build/html``).
For every page it asserts: no JavaScript error in the console, every image loaded
(``naturalWidth > 0``), and every internal link (file and ``#anchor``) resolves;
a page that embeds widget state must show a slider. Screenshots are saved under
``test-artifacts/screenshots/``.
"""

from __future__ import annotations

import os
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
    # a page whose embedded widget state has a slider model must show it (progress bars
    # of long computations embed widget state too, but no slider)
    has_widgets = "application/vnd.jupyter.widget-state+json" in html and "SliderModel" in html
    if has_widgets:  # the widget manager renders asynchronously after require.js loads
        deadline = time.time() + 15
        while time.time() < deadline and not driver.execute_script(
                "return document.querySelectorAll('.widget-slider, .jupyter-widgets input[type=range]').length"):
            time.sleep(0.2)
    time.sleep(0.3)
    SHOTS.mkdir(parents=True, exist_ok=True)
    driver.save_screenshot(str(SHOTS / (str(page.relative_to(HTML)).replace("/", "__") + ".png")))

    errors = [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, f"JavaScript errors on {page.name}: {errors}"

    broken = driver.execute_script(
        "return Array.from(document.images).filter(i => !i.complete || i.naturalWidth === 0).map(i => i.src)")
    assert not broken, f"images that did not load on {page.name}: {broken}"

    if has_widgets:
        n = driver.execute_script(
            "return document.querySelectorAll('.widget-slider, .jupyter-widgets input[type=range]').length")
        assert n > 0, f"{page.name} embeds widget state but shows no slider"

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
