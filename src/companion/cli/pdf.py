"""Print the single-page book to one PDF with headless Chromium (``make pdf``).

``jupyter-book build --builder singlehtml`` writes the whole book as one HTML page,
from the same executed notebooks as the HTML book (jupyter-cache). This opens that page
in Debian's headless Chromium, waits until MathJax has typeset every formula and every
image has loaded, and prints it to PDF (A4, backgrounds on), offline. The plotly figures
print as shown (each at its first slider position); the matplotlib figures print as well.

Chromium is driven through its DevTools protocol directly (a websocket, with
``websocket-client``), not through ChromeDriver: ChromeDriver gives up on a renderer that
does not answer within 10 s, and laying out and printing the 140-page page on a loaded
2-core machine can take longer (measured: one print in two failed that way under
``make book``'s load). Here every command waits up to :data:`WAIT` s.

Usage: ``python -m companion.cli.pdf SINGLEHTML_PAGE OUT.pdf``; exit code 0 on success.
"""

from __future__ import annotations

import base64
import itertools
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

from companion.cli.browser import chromium_binary, chromium_env, chromium_flags

READY = """(() => {
const math = !window.MathJax || !MathJax.startup || MathJax.startup.promise === undefined ? true
  : (window.__typeset_done === true);
if (window.MathJax && MathJax.startup && MathJax.startup.promise && window.__typeset_done === undefined) {
  window.__typeset_done = false;
  MathJax.startup.promise.then(() => { window.__typeset_done = true; });
}
const images = Array.from(document.images).every(i => i.complete);
return document.readyState === 'complete' && math && images;
})()"""

ATTEMPTS = 3
"""prints tried, each in a fresh browser, before make pdf gives up"""

WAIT = 600
"""seconds the page may take to load, typeset and print"""

A4 = {"paperWidth": 21.0 / 2.54, "paperHeight": 29.7 / 2.54}
"""A4 in inches, DevTools' unit"""

MARGIN = 1.0 / 2.54
"""each page margin: 1 cm, in inches"""


class DevTools:
    """One page target of a headless Chromium, spoken to over its DevTools websocket."""

    def __init__(self, home: str):
        import websocket

        profile = Path(home) / "profile"
        self.proc = subprocess.Popen([chromium_binary(), *chromium_flags(home), "--remote-debugging-port=0",
                                      "about:blank"], env=chromium_env(home),
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                     start_new_session=True)
        port_file, deadline = profile / "DevToolsActivePort", time.time() + 60
        while not (port_file.exists() and len(port_file.read_text().split()) >= 2):
            if self.proc.poll() is not None or time.time() > deadline:
                self.close()
                raise RuntimeError(f"Chromium did not start (exit code {self.proc.poll()})")
            time.sleep(0.1)
        port = port_file.read_text().split()[0]
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=60) as r:
            page = next(t for t in json.load(r) if t["type"] == "page")
        self.ws = websocket.create_connection(page["webSocketDebuggerUrl"], timeout=WAIT,
                                              suppress_origin=True)
        self.ids = itertools.count(1)

    def call(self, method: str, **params):
        """The result of one DevTools command (events that arrive meanwhile are skipped)."""
        n = next(self.ids)
        self.ws.send(json.dumps({"id": n, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == n:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg["result"]

    def close(self) -> None:
        if getattr(self, "ws", None) is not None:
            self.ws.close()
        try:   # Chromium and its renderers, which would go on writing into the profile
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.proc.wait()


def _print(page: Path) -> bytes | None:
    """The page printed to PDF (A4, backgrounds on) by a fresh headless Chromium, once
    MathJax and the images are done; None if they are not done within :data:`WAIT` s."""
    with tempfile.TemporaryDirectory(prefix="chromium-", ignore_cleanup_errors=True) as home:
        tools = DevTools(home)
        try:
            tools.call("Page.enable")
            tools.call("Page.navigate", url=page.as_uri())
            deadline = time.time() + WAIT
            while not tools.call("Runtime.evaluate", expression=READY, returnByValue=True)["result"].get("value"):
                if time.time() > deadline:
                    return None
                time.sleep(1.0)
            pdf = tools.call("Page.printToPDF", printBackground=True, **A4, marginTop=MARGIN,
                             marginBottom=MARGIN, marginLeft=MARGIN, marginRight=MARGIN)
            return base64.b64decode(pdf["data"])
        finally:
            tools.close()


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m companion.cli.pdf SINGLEHTML_PAGE OUT.pdf", file=sys.stderr)
        return 2
    page, out = Path(args[0]).resolve(), Path(args[1])
    if not page.is_file():
        print(f"no page {page}: build it with jupyter-book build --builder singlehtml", file=sys.stderr)
        return 1
    from websocket import WebSocketTimeoutException

    for attempt in range(1, ATTEMPTS + 1):
        try:
            pdf = _print(page)
            break
        except (WebSocketTimeoutException, RuntimeError) as err:
            print(f"print attempt {attempt} of {ATTEMPTS} failed ({err}); "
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
