"""Profiles: one switch for every budget in the companion.

Two profiles exist. ``full`` is the paper's scale (300 expert episodes, 10 trials, ...)
and is what ``make book`` runs; ``ci`` is small enough that every notebook executes in
minutes inside the test suite. The profile is read from the environment variable
``COMPANION_PROFILE`` (default ``full``), so the book, the tests and a reader at a
kernel all run the same code with the same switch.

Each module keeps its own budgets as a small frozen dataclass with one instance per
profile, and asks this module which one is in force::

    BUDGETS = {"ci": BanditBudget(seeds=20, horizon=2_000),
               "full": BanditBudget(seeds=200, horizon=10_000)}
    budget = select(BUDGETS)          # the instance for the current profile
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from typing import TypeVar

PROFILES: tuple[str, ...] = ("ci", "full")
"""The known profile names."""

ENV_VAR = "COMPANION_PROFILE"
DEFAULT = "full"

T = TypeVar("T")


def check_profile(name: str) -> str:
    """Return ``name`` if it is a known profile, else raise ``ValueError`` naming it."""
    if name not in PROFILES:
        raise ValueError(f"profile={name!r} is not one of {PROFILES}")
    return name


def current(name: str | None = None) -> str:
    """The profile in force: ``name`` if given, else ``$COMPANION_PROFILE``, else ``full``."""
    if name is None:
        name = os.environ.get(ENV_VAR, "").strip() or DEFAULT
    return check_profile(name)


def select(budgets: Mapping[str, T], name: str | None = None) -> T:
    """The entry of ``budgets`` for the profile in force (see :func:`current`).

    A budget with a ``seed`` field comes back with that seed moved by the pipeline seed
    (:func:`offset`), so ``COMPANION_SEED`` re-seeds every stage that draws from it."""
    name = current(name)
    missing = [p for p in PROFILES if p not in budgets]
    if missing:
        raise ValueError(f"budgets lack an entry for profile(s) {missing}")
    chosen = budgets[name]
    if dataclasses.is_dataclass(chosen) and any(f.name == "seed" for f in dataclasses.fields(chosen)):
        chosen = dataclasses.replace(chosen, seed=offset(chosen.seed))
    return chosen


SEED_VAR = "COMPANION_SEED"
SEED_STRIDE = 100_000
"""distance between the seeds of two pipeline seeds (larger than any seed a stage derives)"""


def pipeline_seed(seed: int | None = None) -> int:
    """The pipeline seed s: ``seed`` if given, else ``$COMPANION_SEED``, else 0 (the book's).

    Every stochastic stage of the racing chain (experts, dataset, basis policies, Table 2's
    rollouts, the oracle, the transfer trials) draws from its own seed plus
    ``SEED_STRIDE * s``; the evaluation seeds that score policies stay fixed. Rerunning the
    whole chain with another s shows which results belong to one draw of the pipeline."""
    if seed is None:
        raw = os.environ.get(SEED_VAR, "").strip()
        try:
            seed = int(raw) if raw else 0
        except ValueError:
            raise ValueError(f"{SEED_VAR}={raw!r} is not an integer") from None
    if isinstance(seed, bool) or int(seed) != seed or not 0 <= int(seed) < 1000:
        raise ValueError(f"pipeline seed={seed!r} must be an integer in 0..999")
    return int(seed)


def offset(base: int, seed: int | None = None) -> int:
    """``base`` moved by the pipeline seed: ``base + SEED_STRIDE * pipeline_seed(seed)``."""
    return int(base) + SEED_STRIDE * pipeline_seed(seed)


JOBS_VAR = "COMPANION_JOBS"


def jobs(n: int | None = None) -> int:
    """Worker processes for independent work (expert runs, trials, oracle candidates):
    ``n`` if given, else ``$COMPANION_JOBS``, else 2 (this machine's cores) or fewer if
    the machine has fewer. Each process uses one torch thread, so results do not
    depend on it."""
    if n is None:
        raw = os.environ.get(JOBS_VAR, "").strip()
        try:
            n = int(raw) if raw else min(2, os.cpu_count() or 1)
        except ValueError:
            raise ValueError(f"{JOBS_VAR}={raw!r} is not an integer") from None
    if n < 1:
        raise ValueError(f"jobs={n} must be >= 1")
    return int(n)
