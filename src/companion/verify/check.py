"""``python -m companion check``: this build's headline numbers, computed from the cache
(building what is missing), against this kind's reference file (:mod:`companion.verify.compare`);
``--update`` rewrites the file, and with it the README's block."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from companion.pipeline import profiles
from companion.racing.results import headline as collect
from companion.racing.results import run_experiment
from companion.racing.table2 import table2
from companion.verify.compare import BOOK_SEED, compare, judge, judge_seed
from companion.verify.files import current, draws_path, path
from companion.verify.provenance import provenance
from companion.verify.readme import sync_readme


def check(config: profiles.Config, update: bool = False, reference: Path | None = None) -> tuple[bool, pd.DataFrame]:
    """Compare this build's results with the reference file; ``update`` rewrites the file.
    :returns: (all within tolerance, the difference table)."""
    profile = config.profile
    refused = update_refused(config.seed) if update and reference is None else None
    if refused:
        raise ValueError(refused)
    quiet = config.replace(progress=False)
    fresh = collect(table2(quiet), run_experiment(quiet, sensitivity_study=False))
    target = Path(reference) if reference else current(config)
    if config.seed != BOOK_SEED and reference is None:   # another draw: never written as the reference
        ref = json.loads(target.read_text()) if target is not None and target.exists() else None
        diff = judge_seed(fresh, config.seed, ref, draws_path(config))
        diff.attrs.setdefault("reference", str(target))
        return bool(diff["ok"].all()), diff
    if update or target is None or not target.exists():
        target = Path(reference) if reference else path(config)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(json.dumps({**fresh, "provenance": provenance()}, indent=1, sort_keys=True) + "\n")
        if profile == "full" and reference is None:
            sync_readme()   # the README quotes the full profile's claims
        diff = compare(fresh, fresh)
        diff.attrs["reference"] = str(target)
        return True, diff
    diff = judge(fresh, json.loads(target.read_text()), draws_path(config))
    diff.attrs["reference"] = str(target)
    return bool(diff["ok"].all()), diff


def update_refused(seed: int) -> str | None:
    """Why ``check --update`` is refused at pipeline seed ``seed``, or None at the book's
    seed: the reference files hold the book's own draw."""
    if seed == BOOK_SEED:
        return None
    return (f"--update at pipeline seed {seed}: the reference files hold the book's own draw "
            f"(seed {BOOK_SEED}); make draws writes the other seeds' draws")
