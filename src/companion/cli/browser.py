"""Headless Chromium for the book: what prints the PDF (:mod:`companion.cli.pdf`) and what
the browser tests read the built pages with."""

from __future__ import annotations

import os
import shutil


def chromium_binary() -> str:
    """Debian's ``chromium`` (or ``chromium-browser``) on the PATH."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    assert chromium, "install Debian's chromium and chromium-driver (make test does)"
    return chromium


def chromium_flags(home: str, width: int = 1280, height: int = 1600) -> list[str]:
    """Headless Chromium that makes no network lookups of its own and keeps its profile
    under ``home`` (a temporary folder), not in the user's."""
    return ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic",
            "--no-first-run", "--disable-background-networking", "--disable-component-update",
            "--disable-sync", f"--window-size={width},{height}", "--allow-file-access-from-files",
            f"--user-data-dir={os.path.join(home, 'profile')}"]


def chromium_env(home: str) -> dict[str, str]:
    """The environment that keeps Chromium's crash reports and caches under ``home``."""
    return dict(os.environ, HOME=home, XDG_CONFIG_HOME=os.path.join(home, ".config"),
                XDG_CACHE_HOME=os.path.join(home, ".cache"))


def new_driver(home: str, width: int = 1280, height: int = 1600, page_load_strategy: str | None = None):
    """A Selenium driver of :func:`chromium_flags`' Chromium.
    ``page_load_strategy="none"`` makes ``get`` return at once (the caller polls)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    chromedriver = shutil.which("chromedriver")
    assert chromedriver, "install Debian's chromium and chromium-driver (make test does)"
    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium_binary()
    for flag in chromium_flags(home, width, height):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    if page_load_strategy:
        opts.page_load_strategy = page_load_strategy
    return webdriver.Chrome(service=Service(chromedriver, env=chromium_env(home)), options=opts)
