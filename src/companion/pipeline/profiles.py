"""Profiles and the pipeline seed, resolved once into a :class:`Config`.

Two profiles exist. ``full`` is the paper's scale (300 expert episodes, 30 transfer
trials, ...) and is what ``make book`` runs; ``ci`` is small enough that every notebook
executes in minutes inside the test suite. The profile is read from the environment
variable ``COMPANION_PROFILE`` (default ``full``) and the pipeline seed from
``COMPANION_SEED`` (default 0), so the book, the tests and a reader at a kernel all run
the same code with the same switches.

An entry point (a chapter's first cell, the command line, a test) resolves them once,
``config = Config.from_env()``, and hands the :class:`Config` to every stage it calls; a stage
passes it on and reads its budgets from it, never from the environment. Each module
keeps its own budgets as a small frozen dataclass with one instance per profile::

    BUDGETS = {"ci": BanditBudget(seeds=20, horizon=2_000),
               "full": BanditBudget(seeds=200, horizon=10_000)}
    budget = config.budget(BUDGETS)   # the instance for config's profile and seed
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from typing import TypeVar

from companion.pipeline.display import show_progress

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


def cores() -> int:
    """The cores this process may run on (its CPU affinity where the system reports it)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


@dataclasses.dataclass(frozen=True)
class Config:
    """Everything a stage is told by the one who runs it, resolved once at the entry point
    (the command line, ``make``, a chapter's first cell: :meth:`from_env`) and passed
    down whole: the profile and the pipeline seed, which decide the results, and how to
    run (worker processes, progress bars, a dask scheduler), which does not.

    Picklable, so it travels to worker processes with the work. Equality and the hash
    see only ``profile`` and ``seed``: two configs that differ in how they run give the
    same results."""

    profile: str
    """``"ci"`` or ``"full"``"""
    seed: int = 0
    """the pipeline seed s (:func:`pipeline_seed`): stage seeds move by ``SEED_STRIDE * s``"""
    jobs: int = dataclasses.field(default=1, compare=False)
    """worker processes for independent work (expert runs, trials, oracle candidates);
    each process uses one torch thread, so results do not depend on it. One unless said
    (:meth:`from_env` takes ``$COMPANION_JOBS``, else every core)"""
    progress: bool = dataclasses.field(default=False, compare=False)
    """draw progress bars (a terminal, a live kernel; never a built page)"""
    scheduler: str | None = dataclasses.field(default=None, compare=False)
    """a dask.distributed scheduler's address to run the transfer trials and draws on"""
    results: str | None = dataclasses.field(default=None, compare=False)
    """the folder of committed results files (reference and draws), if not ``results/`` in
    the repository (a test points it at fabricated files)"""
    draws: str | None = dataclasses.field(default=None, compare=False)
    """``"files"``: the draws chapter reads its draws from the results files under any
    profile (a test of its file sources at ``ci``); ``"live"``: it computes them; None:
    the profile's budget decides"""

    def __post_init__(self):
        check_profile(self.profile)
        pipeline_seed(self.seed)
        if isinstance(self.jobs, bool) or not isinstance(self.jobs, int) or self.jobs < 1:
            raise ValueError(f"jobs={self.jobs!r} must be an integer >= 1")
        if not isinstance(self.progress, bool):
            raise ValueError(f"progress={self.progress!r} must be True or False")
        if self.draws not in (None, "live", "files"):
            raise ValueError(f"draws={self.draws!r} must be 'live', 'files' or None")

    @classmethod
    def from_env(cls, profile: str | None = None, seed: int | None = None, jobs: int | None = None,
                 progress: bool | None = None, scheduler: str | None = None) -> "Config":
        """The configuration in force at an entry point: each argument if given, else its
        environment variable (``$COMPANION_PROFILE``, default ``full``; ``$COMPANION_SEED``,
        default 0; ``$COMPANION_JOBS``, default the cores; ``$COMPANION_PROGRESS``: bars
        unless it is ``0``; ``$COMPANION_RESULTS`` and ``$COMPANION_DRAWS``, for tests of
        the pages that read results files), else its default. Only entry points call this."""
        draws = os.environ.get(DRAWS_VAR, "").strip() or None
        if draws not in (None, "live", "files"):
            raise ValueError(f"{DRAWS_VAR}={draws!r} is not 'live' or 'files'")
        return cls(current(profile), pipeline_seed(seed), jobs_from_env(jobs), show_progress(progress),
                   scheduler, os.environ.get(RESULTS_VAR, "").strip() or None, draws)

    def replace(self, **changes) -> "Config":
        """This configuration with ``changes`` (``config.replace(seed=2, progress=False)``)."""
        return dataclasses.replace(self, **changes)

    def budget(self, budgets: Mapping[str, T]) -> T:
        """The entry of ``budgets`` for this profile; a budget with a ``seed`` field comes
        back with that seed moved by this pipeline seed (:meth:`offset`)."""
        missing = [p for p in PROFILES if p not in budgets]
        if missing:
            raise ValueError(f"budgets lack an entry for profile(s) {missing}")
        chosen = budgets[self.profile]
        if dataclasses.is_dataclass(chosen) and any(f.name == "seed" for f in dataclasses.fields(chosen)):
            chosen = dataclasses.replace(chosen, seed=self.offset(chosen.seed))
        return chosen

    def offset(self, base: int) -> int:
        """``base`` moved by this pipeline seed: ``base + SEED_STRIDE * seed``."""
        return int(base) + SEED_STRIDE * self.seed


JOBS_VAR = "COMPANION_JOBS"
RESULTS_VAR = "COMPANION_RESULTS"
DRAWS_VAR = "COMPANION_DRAWS"


def jobs_from_env(n: int | None = None) -> int:
    """Worker processes: ``n`` if given, else ``$COMPANION_JOBS``, else :func:`cores`."""
    if n is None:
        raw = os.environ.get(JOBS_VAR, "").strip()
        try:
            n = int(raw) if raw else cores()
        except ValueError:
            raise ValueError(f"{JOBS_VAR}={raw!r} is not an integer") from None
    if n < 1:
        raise ValueError(f"jobs={n} must be >= 1")
    return int(n)
