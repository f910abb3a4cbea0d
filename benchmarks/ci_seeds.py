"""Does every ``ci`` assert hold for other draws of the racing pipeline?

Runs the book's chapters under the ``ci`` profile once per pipeline seed s
(``COMPANION_SEED``, :func:`companion.pipeline.profiles.pipeline_seed`): each s re-seeds every
racing stage (the experts' PPO runs, the dataset's contexts and rollouts, clustering and
cloning, the oracle, the transfer trials), so each s is a new pipeline end to end, built
in the shared artifact cache under its own keys. A chapter passes when every cell runs,
its asserts included. Prints one row per seed and chapter and, with ``--json``, writes
them. The bandit chapters (01-03) do not depend on the pipeline seed and are left out.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/ci_seeds.py --seeds 0 1 2 3 4 --json ci-seeds.json
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import time
from pathlib import Path

from companion.cli.chapters import is_notebook, read_chapter, toc_order

SKIP = ("01_bandit_example", "02_causal_bounds", "03_causal_ucb")


def run_chapter(path: Path, timeout: int) -> tuple[bool, float, str]:
    from jupyter_cache.executors.utils import single_nb_execution

    result = single_nb_execution(read_chapter(path), cwd=str(path.parent), allow_errors=False, timeout=timeout,
                                 meta_override=True)
    if result.err is None:
        return True, result.time, ""
    text = re.sub(r"\x1b\[[0-9;]*m", "", result.exc_string or "")   # no terminal colours
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    at = next((ln for ln in reversed(lines) if ln.startswith(("---->", "->"))), "")
    return False, result.time, " | ".join(x for x in (at, lines[-1] if lines else type(result.err).__name__) if x)


def main(argv: list[str] | None = None) -> int:
    from companion.pipeline import session

    session.start()   # set up as python -m companion does (companion.pipeline.session)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--json", default=None, help="write the rows here")
    ap.add_argument("--timeout", type=int, default=3600)
    ap.add_argument("--chapters", type=Path, nargs="+", default=None,
                    help="these chapter files instead of the book's (default: every chapter after 03)")
    args = ap.parse_args(argv)
    chapters = args.chapters or [p for p in toc_order() if is_notebook(p) and p.stem not in SKIP]
    os.environ.update(COMPANION_PROFILE="ci", COMPANION_PROGRESS="0", OMP_NUM_THREADS="1")
    rows = []
    for s in args.seeds:
        os.environ["COMPANION_SEED"] = str(s)   # the kernels inherit it
        start = time.perf_counter()
        for path in chapters:
            ok, seconds, err = run_chapter(path, args.timeout)
            rows.append({"seed": s, "chapter": path.stem, "passed": ok, "seconds": round(seconds, 1), "error": err})
            print(f"seed {s}  {path.stem:24s} {'pass' if ok else 'FAIL'}  {seconds:6.1f} s  {err}", flush=True)
        print(f"seed {s}: {time.perf_counter() - start:.0f} s", flush=True)
    passed = {s: all(r["passed"] for r in rows if r["seed"] == s) for s in args.seeds}
    print(f"pipeline seeds passing every ci assert: {sum(passed.values())} of {len(passed)} "
          "(" + ", ".join(f"{s}: {'yes' if ok else 'no'}" for s, ok in passed.items()) + ")")
    if args.json:
        Path(args.json).write_text(json.dumps({"rows": rows, "passed": {str(k): v for k, v in passed.items()}},
                                              indent=1))
    return 0 if all(passed.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
