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

A second switch, ``COMPANION_PROGRESS``, decides whether the long stages draw progress
bars (:func:`progress`): on by default, for a terminal and a live kernel; ``make book``
and ``make test`` set it to ``0``, so that no bar is frozen into a built page.
"""

from __future__ import annotations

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
    """The entry of ``budgets`` for the profile in force (see :func:`current`)."""
    name = current(name)
    missing = [p for p in PROFILES if p not in budgets]
    if missing:
        raise ValueError(f"budgets lack an entry for profile(s) {missing}")
    return budgets[name]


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


PROGRESS_VAR = "COMPANION_PROGRESS"


def progress(flag: bool | None = None) -> bool:
    """Whether to draw progress bars: ``flag`` if given, else False when
    ``$COMPANION_PROGRESS`` is ``"0"``, else True. Every ``progress=None`` default in the
    package resolves through here."""
    if flag is not None:
        return bool(flag)
    return os.environ.get(PROGRESS_VAR, "").strip() != "0"
