"""Command line: ``python -m companion STAGE --profile {ci,full} [...]``.

Each stage is a function ``run(args) -> int`` in the module that owns the idea; this
file only parses the common options and dispatches, so a long run can be started in a
terminal (with progress bars) instead of a notebook. Results land in the artifact
cache, so a later notebook or stage loads them instead of recomputing.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .profiles import PROFILES

STAGES: dict[str, tuple[str, str]] = {
    "experts": ("companion.experts", "train the two context-aware PPO experts"),
    "dataset": ("companion.experts", "roll out the expert dataset tau_D (U dropped)"),
    "basis": ("companion.basis", "cluster tau_D and behaviour-clone the basis policies"),
    "table2": ("companion.basis", "the Table 2 analogue: E[V|mu_k], E[V|do(mu_k)], l_k, h_k"),
    "oracle": ("companion.transfer", "train the context-unaware PPO oracle pi*"),
    "transfer": ("companion.transfer", "Algorithm 1 against its baselines (Fig. 2b)"),
}
"""Stage name -> (module that runs it, one-line description)."""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m companion", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="stage", required=True)
    for name, (_, help_) in STAGES.items():
        s = sub.add_parser(name, help=help_, description=help_)
        s.add_argument("--profile", choices=PROFILES, default=None,
                       help="budget profile (default: $COMPANION_PROFILE or full)")
        s.add_argument("--json", metavar="PATH", default=None, help="also write the result as JSON")
        s.add_argument("--jobs", type=int, default=None,
                       help="parallel processes, one torch thread each (default: $COMPANION_JOBS or 2)")
        s.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="run trials on this dask.distributed scheduler")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    module_name, _ = STAGES[args.stage]
    try:
        module = importlib.import_module(module_name)
        run = getattr(module, f"run_{args.stage}")
    except (ImportError, AttributeError) as err:
        print(f"stage {args.stage!r} is not available yet ({err})", file=sys.stderr)
        return 2
    return int(run(args) or 0)
