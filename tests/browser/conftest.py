"""Headless Chromium for the browser tests (Debian's ``chromium`` and ``chromium-driver``)."""

from __future__ import annotations

import shutil

import pytest


def new_driver(width: int = 1280, height: int = 1600):
    """A headless Chromium that keeps no state and makes no network lookups of its own."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    chromedriver = shutil.which("chromedriver")
    assert chromium and chromedriver, "install Debian's chromium and chromium-driver (make test does)"
    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", f"--window-size={width},{height}", "--allow-file-access-from-files"):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(chromedriver), options=opts)


@pytest.fixture(scope="module")
def driver():
    d = new_driver()
    yield d
    d.quit()
