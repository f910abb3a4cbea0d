"""Unit tests run their work in this process: environments that a test registers
(e.g. ``companion_test/...``) do not exist in worker processes. The parallel paths are
tested explicitly, with ``jobs=`` or a dask cluster."""

import pytest


@pytest.fixture(autouse=True)
def _serial_jobs(monkeypatch):
    monkeypatch.setenv("COMPANION_JOBS", "1")
