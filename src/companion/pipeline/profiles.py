"""Profiles and the pipeline seed, resolved once into a :class:`Config`.

Two profiles exist. ``full`` is the paper's scale (300 expert episodes, 30 transfer
trials, ...) and is what ``make book`` runs; ``ci`` is small enough that every notebook
executes in minutes inside the test suite. The profile is read from the environment
variable ``COMPANION_PROFILE`` (default ``full``) and the pipeline seed from
``COMPANION_SEED`` (default 0), so the book, the tests and a reader at a kernel all run
the same code with the same switches.

An entry point (a chapter's first cell, the command line, a test) resolves them once,
``config = resolve()``, and hands the :class:`Config` to every stage it calls; a stage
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


@dataclasses.dataclass(frozen=True)
class Config:
    """A profile and a pipeline seed, resolved: what every stage reads its budgets from.

    Picklable and hashable, so it travels to worker processes with the work."""

    profile: str
    """``"ci"`` or ``"full"``"""
    seed: int = 0
    """the pipeline seed s (:func:`pipeline_seed`): stage seeds move by ``SEED_STRIDE * s``"""

    def __post_init__(self):
        check_profile(self.profile)
        pipeline_seed(self.seed)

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


def resolve(config: Config | str | None = None, seed: int | None = None) -> Config:
    """The :class:`Config` in force: ``config`` itself if it is one; else the profile
    ``config`` (or ``$COMPANION_PROFILE``) with the pipeline seed ``seed`` (or
    ``$COMPANION_SEED``). Entry points call this once; stages receive its result."""
    if isinstance(config, Config):
        if seed is not None and seed != config.seed:
            raise ValueError(f"seed={seed} contradicts {config}")
        return config
    return Config(current(config), pipeline_seed(seed))


JOBS_VAR = "COMPANION_JOBS"


def jobs(n: int | None = None) -> int:
    """Worker processes for independent work (expert runs, trials, oracle candidates):
    ``n`` if given, else ``$COMPANION_JOBS``, else the cores this process may run on
    (each caller caps it by the work it has). Each process uses one torch thread, so
    results do not depend on it."""
    if n is None:
        raw = os.environ.get(JOBS_VAR, "").strip()
        try:
            n = int(raw) if raw else len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") \
                else (os.cpu_count() or 1)
        except ValueError:
            raise ValueError(f"{JOBS_VAR}={raw!r} is not an integer") from None
    if n < 1:
        raise ValueError(f"jobs={n} must be >= 1")
    return int(n)
