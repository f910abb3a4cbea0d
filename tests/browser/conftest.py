"""Headless Chromium for the browser tests (Debian's ``chromium`` and ``chromium-driver``)."""

from __future__ import annotations

import tempfile

import pytest

from companion.cli.browser import new_driver


@pytest.fixture(scope="module")
def driver():
    with tempfile.TemporaryDirectory(prefix="chromium-") as home:
        d = new_driver(home)
        yield d
        d.quit()
