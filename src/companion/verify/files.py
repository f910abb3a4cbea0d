"""Where the committed results files are: ``results/reference-<profile>-<kind>.json`` (the
book's draw, the numbers ``make book`` and ``make test`` hold themselves to) and the draws
files, one per profile and numerics kind (:func:`companion.pipeline.numerics.kind`)."""

from __future__ import annotations

import json
from pathlib import Path

from companion.pipeline import profiles
from companion.studies import draws


FOLDER: Path | None = None
"""the folder of results files, if not :func:`companion.studies.draws.results_folder`
(a test sets it)"""


def folder(config: profiles.Config) -> Path:
    """Where the reference files are: :data:`FOLDER` if set, else the results folder that
    the draws files are read from (``results/``, or ``config.results``)."""
    return FOLDER if FOLDER is not None else draws.results_folder(config)
def path(config: profiles.Config, fingerprint: dict | None = None) -> Path:
    """``results/reference-<profile>-<machine>.json``: the reference of the kind of CPU of
    ``fingerprint`` (this machine's by default), the file ``check --update`` writes."""
    return folder(config) / f"reference-{config.profile}-{draws.machine(fingerprint)}.json"


def paths(config: profiles.Config) -> list[Path]:
    """Every reference file of the profile in the repository, one per kind of CPU."""
    return sorted(folder(config).glob(f"reference-{config.profile}-*.json"))


def _date(p: Path) -> str:
    return json.loads(p.read_text()).get("provenance", {}).get("date", "")


def _own_else_newest(mine: Path, found: list[Path]) -> Path | None:
    """``mine`` (this kind of CPU's file) if it exists, else the newest of ``found`` by
    its provenance date, else None."""
    if mine.exists():
        return mine
    return max(found, key=_date) if found else None


def current(config: profiles.Config) -> Path | None:
    """The reference a build is checked against: this kind of CPU's file if there is one
    (the exact mode), else the newest of another kind's (another draw), else None."""
    return _own_else_newest(path(config), paths(config))


def latest(config: profiles.Config) -> Path | None:
    """The newest reference file of the profile, whatever machine made it: the last
    deliberate change of results, which the README quotes."""
    found = paths(config)
    return max(found, key=_date) if found else None


def draws_path(config: profiles.Config, fingerprint: dict | None = None) -> Path | None:
    """The draws that judge a build from another machine: the draws file of the kind of
    CPU of ``fingerprint`` (this machine's by default) if there is one
    (:func:`companion.studies.draws.file`, written by ``make draws``), else the newest of
    another kind's, else None."""
    return _own_else_newest(draws.file(config, fingerprint), draws.files(config))
