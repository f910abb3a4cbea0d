"""Print the single-page book to one PDF with headless Chromium (``make pdf``).

``jupyter-book build --builder singlehtml`` writes the whole book as one HTML page,
from the same executed notebooks as the HTML book (jupyter-cache). This opens that page
in Debian's headless Chromium, waits until MathJax has typeset every formula and every
image has loaded, and prints it to PDF (A4, backgrounds on), offline. The plotly figures
print as shown (each at its first slider position); the matplotlib figures print as well.

Usage: ``python -m companion.book.pdf SINGLEHTML_PAGE OUT.pdf``; exit code 0 on success.
"""

from __future__ import annotations

import base64
import sys
import tempfile
import time
from pathlib import Path

from companion.book.browser import new_driver

READY = """
const math = !window.MathJax || !MathJax.startup || MathJax.startup.promise === undefined ? true
  : (window.__typeset_done === true);
if (window.MathJax && MathJax.startup && MathJax.startup.promise && window.__typeset_done === undefined) {
  window.__typeset_done = false;
  MathJax.startup.promise.then(() => { window.__typeset_done = true; });
}
const images = Array.from(document.images).every(i => i.complete);
return document.readyState === 'complete' && math && images;
"""


ATTEMPTS = 3
"""prints tried, each in a fresh browser, before make pdf gives up"""


WAIT = 300
"""seconds a print waits for MathJax and the images"""


def _ready(driver) -> bool:
    """:data:`READY`, or False while the renderer is too busy to answer (ChromeDriver gives
    up on a renderer after 10 s: on a loaded machine, laying out the 140-page page can
    take longer, which is no failure of the page)."""
    from selenium.common.exceptions import TimeoutException

    try:
        return bool(driver.execute_script(READY))
    except TimeoutException:
        return False


def _print(page: Path) -> bytes | None:
    """The page printed to PDF (A4, backgrounds on) by a fresh headless Chromium, once
    MathJax and the images are done; None if they are not done within :data:`WAIT` s.
    The page is opened without waiting for its load (``page_load_strategy="none"``) and
    then polled, so a renderer busy for longer than ChromeDriver's 10 s is waited for."""
    from selenium.webdriver.common.print_page_options import PrintOptions

    with tempfile.TemporaryDirectory(prefix="chromium-") as home:
        driver = new_driver(home, page_load_strategy="none")
        try:
            driver.set_page_load_timeout(600)
            driver.set_script_timeout(600)
            driver.command_executor.set_timeout(600)
            driver.get(page.as_uri())
            deadline = time.time() + WAIT
            while not _ready(driver):
                if time.time() > deadline:
                    return None
                time.sleep(1.0)
            opts = PrintOptions()
            opts.background = True
            opts.page_width, opts.page_height = 21.0, 29.7  # A4, in cm
            return base64.b64decode(driver.print_page(opts))
        finally:
            driver.quit()


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m companion.book.pdf SINGLEHTML_PAGE OUT.pdf", file=sys.stderr)
        return 2
    page, out = Path(args[0]).resolve(), Path(args[1])
    if not page.is_file():
        print(f"no page {page}: build it with jupyter-book build --builder singlehtml", file=sys.stderr)
        return 1
    from selenium.common.exceptions import TimeoutException

    for attempt in range(1, ATTEMPTS + 1):
        try:
            pdf = _print(page)
            break
        except TimeoutException as err:   # Chromium's renderer can stall on a 140-page page
            print(f"print attempt {attempt} of {ATTEMPTS} timed out ({err.msg.strip()}); "
                  + ("trying again in a fresh browser" if attempt < ATTEMPTS else "giving up"), file=sys.stderr)
    else:
        return 1
    if pdf is None:
        print(f"the page did not finish typesetting within {WAIT} s", file=sys.stderr)
        return 1
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(pdf)
    print(f"{out}: {len(pdf) / 1e6:.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
