"""Browser test of the built book's kernel-free figures: every plotly slider moves the figure.

Run after a book build, like test_pages.py (``BOOK_HTML`` names the HTML folder). For
each chapter page that holds a plotly figure (``companion.book.plotting.interactive``), and
for each figure on it, the test clicks the slider's rail at its left end and then at its
right end, as a reader would, and asserts each time that plotly.js redrew the figure:
other traces are shown and the plotted SVG differs. A page whose plotly.js failed to
load has no ``Plotly`` and no drawn figure, and fails.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HTML = Path(os.environ.get("BOOK_HTML", ROOT / ".test_build" / "_build" / "html")).resolve()
CHAPTERS = ("02_causal_bounds", "03_causal_ucb", "07_transfer")
"""The chapters that must hold at least one such figure."""


def plotly_pages() -> list[Path]:
    if not HTML.is_dir():
        return []
    return sorted(p for p in (HTML / "notebooks").glob("*.html")
                  if 'class="plotly-graph-div"' in p.read_text(encoding="utf-8"))


def test_chapters_hold_plotly_figures():
    assert HTML.is_dir(), f"no built book at {HTML}: build it first (make test does)"
    found = {p.stem for p in plotly_pages()}
    assert set(CHAPTERS) <= found, f"chapters without a kernel-free slider figure: {sorted(set(CHAPTERS) - found)}"


_STATE = """
const gd = document.querySelectorAll('.plotly-graph-div')[arguments[0]];
if (!window.Plotly || !gd || !gd._fullLayout) return null;
return {visible: gd.data.map(t => t.visible === true),
        svg: Array.from(gd.querySelectorAll('g.trace')).map(t => t.innerHTML).join('|'),
        steps: gd.layout.sliders[0].steps.length, active: gd._fullLayout.sliders[0].active};
"""


def _wait_state(driver, i: int, timeout: float = 20):
    deadline = time.time() + timeout
    while time.time() < deadline:
        state = driver.execute_script(_STATE, i)
        if state:
            return state
        time.sleep(0.2)
    raise AssertionError(f"figure {i}: plotly.js did not draw it within {timeout} s")


@pytest.mark.parametrize("page", plotly_pages(), ids=lambda p: p.stem)
def test_sliders_move_the_figure(driver, page: Path):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    driver.get(page.as_uri())
    deadline = time.time() + 20   # a long page may still be parsing when get() returns
    figures = driver.find_elements(By.CSS_SELECTOR, ".plotly-graph-div")
    while not figures and time.time() < deadline:
        time.sleep(0.2)
        figures = driver.find_elements(By.CSS_SELECTOR, ".plotly-graph-div")
    assert figures, f"{page.name} holds no plotly figure"
    for i, fig in enumerate(figures):
        before = _wait_state(driver, i)
        assert before["steps"] > 1, f"{page.name}, figure {i}: a slider with {before['steps']} position"
        driver.execute_script("arguments[0].scrollIntoView({block: 'center'});", fig)
        rail = fig.find_element(By.CSS_SELECTOR, ".slider-rail-touch-rect")
        width = rail.size["width"]
        ends = [("left", -width / 2 + 2), ("right", width / 2 - 2)]
        for end, dx in ends if before["active"] > 0 else ends[::-1]:
            ActionChains(driver).move_to_element_with_offset(rail, int(dx), 0).click().perform()
            deadline = time.time() + 10
            while time.time() < deadline:
                after = _wait_state(driver, i)
                if after["visible"] != before["visible"]:
                    break
                time.sleep(0.2)
            assert after["visible"] != before["visible"], \
                f"{page.name}, figure {i}: the slider's {end} end showed the same traces"
            assert after["svg"] != before["svg"], \
                f"{page.name}, figure {i}: the slider's {end} end left the plot as it was"
            assert sum(after["visible"]) == sum(before["visible"]), (page.name, i, end)
            before = after
    errors = [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, f"JavaScript errors on {page.name}: {errors}"
