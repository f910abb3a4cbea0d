"""Wall-clock of each racing-chain stage (experts, dataset, basis, table2) for one profile.

Runs the stages in order in a fresh, empty artifact cache (a temporary folder unless
``--cache`` is given), so every stage is built cold, then prints one line per stage.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_pipeline.py --profile ci
    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_pipeline.py --profile full --json /tmp/bench.json
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--profile", choices=("ci", "full"), default="ci")
    p.add_argument("--cache", default=None, help="artifact folder (default: a new temporary one)")
    p.add_argument("--jobs", type=int, default=1, help="processes for the two experts")
    p.add_argument("--json", default=None, help="also write the timings and the table here")
    args = p.parse_args(argv)
    os.environ["COMPANION_CACHE"] = args.cache or tempfile.mkdtemp(prefix="bench-pipeline-")

    from companion.racing import basis, experts, table2

    stages = {
        "experts": lambda: experts.expert_bundle(args.profile, jobs=args.jobs),
        "dataset": lambda: experts.load_dataset(args.profile),
        "basis": lambda: basis.load_basis(args.profile),
        "table2": lambda: table2.table2(args.profile),
    }
    seconds, out = {}, {}
    for name, run in stages.items():
        start = time.perf_counter()
        out[name] = run()
        seconds[name] = time.perf_counter() - start
        print(f"{name:8s} {seconds[name]:8.1f} s", flush=True)
    print(f"{'total':8s} {sum(seconds.values()):8.1f} s  (profile {args.profile}, cache "
          f"{os.environ['COMPANION_CACHE']})")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"profile": args.profile, "seconds": seconds, "table2": out["table2"].to_json(),
                       "experts": out["experts"].report}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
