"""Shared test fixtures: the stand-in pipeline built once, and private caches.

Unit tests run their work in this process: environments that a test registers
(e.g. ``companion_test/...``) do not exist in worker processes. The parallel paths are
tested explicitly, with ``jobs=`` or a dask cluster. The stand-ins live in standins.py.
"""

import shutil

import pytest
from hypothesis import settings

# property tests draw the same examples on every run (the suite is a regression test)
settings.register_profile("companion", derandomize=True, deadline=None)
settings.load_profile("companion")

from companion.racing import experts, table2
from companion.pipeline import profiles
from standins import STAND_IN, TINY, TINY_BASIS, TINY_PPO


@pytest.fixture(autouse=True)
def _serial_jobs(monkeypatch):
    monkeypatch.setenv("COMPANION_JOBS", "1")


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    """One cache with the whole stand-in pipeline built (experts -> dataset -> basis -> table)."""
    root = tmp_path_factory.mktemp("built")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("COMPANION_CACHE", str(root))
        mp.setenv("COMPANION_JOBS", "1")   # the stand-in env and the patches live in this process
        mp.setattr(experts, "PPO_KWARGS", TINY_PPO)
        mp.setattr(experts, "N_ENVS", 1)
        table2.table2(profiles.Config("ci"), expert_budget=TINY, budget=TINY_BASIS, env_id=STAND_IN)
    return root


@pytest.fixture
def cache(built, tmp_path, monkeypatch):
    """A private copy of the built cache, in force for one test."""
    root = tmp_path / "cache"
    shutil.copytree(built, root)
    monkeypatch.setenv("COMPANION_CACHE", str(root))
    monkeypatch.setattr(experts, "PPO_KWARGS", TINY_PPO)
    monkeypatch.setattr(experts, "N_ENVS", 1)
    return root


@pytest.fixture
def empty_cache(tmp_path, monkeypatch):
    """An empty artifact cache, in force for one test."""
    monkeypatch.setenv("COMPANION_CACHE", str(tmp_path))
    return tmp_path
