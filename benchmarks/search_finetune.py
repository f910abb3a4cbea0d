"""The fine-tuning search (issue 6, item 3): what each online-improvement scheme gives.

Usage::

    .venv/bin/python benchmarks/search_finetune.py [--profile full] [--seeds 3] [--jobs 2]

Each scheme of ``companion.studies.search.SCHEMES`` fine-tunes the best basis policy alone
(one arm, no bandit) for the profile's E episodes on ``--seeds`` trials whose seeds are
not the headline trials'; the output policy is evaluated every M episodes on the fixed
evaluation seeds. Printed: the start value, the final value with its 95% CI, the share
of the gap to the oracle closed, and the mean evaluation curve. Runs are cached, so a
rerun prints at once.
"""

from __future__ import annotations

import argparse
import os

import numpy as np


def report(table, curves: dict[str, np.ndarray], oracle_value: float) -> None:
    """Print the search: the oracle's value, the table of
    :func:`companion.studies.search.ranking`, each scheme's mean evaluation curve and the
    sd of its final values across seeds."""
    import pandas as pd

    with pd.option_context("display.width", 160, "display.precision", 3):
        print(f"oracle value {oracle_value:.3f}")
        print(table)
    for name, c in curves.items():
        print(f"{name:>14s}: " + " ".join(f"{v:6.3f}" for v in c.mean(axis=0)))
    print("(mean evaluation curve, one value every M episodes; sd across seeds at the end: "
          + ", ".join(f"{n} {np.std(c[:, -1], ddof=1):.3f}" for n, c in curves.items()) + ")")


def main(argv: list[str] | None = None) -> int:
    from companion.pipeline import session

    session.start()   # set up as python -m companion does (companion.pipeline.session)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--profile", default="full", choices=("ci", "full"))
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--jobs", type=int, default=2)
    args = p.parse_args(argv)
    os.environ["COMPANION_PROFILE"] = args.profile

    from companion.pipeline import profiles
    from companion.racing import oracle
    from companion.studies import search

    config = profiles.Config.from_env(args.profile, jobs=args.jobs)
    table, curves = search.finetune_search(config, seeds=args.seeds)
    _, oracle_value = oracle.load_oracle(config)
    report(table, curves, oracle_value)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
