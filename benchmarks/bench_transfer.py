"""Wall-clock of the whole transfer experiment (issue 6, item 10).

Usage::

    .venv/bin/python benchmarks/bench_transfer.py [--profile full] [--jobs 2]

The upstream artifacts (experts, dataset, basis policies, Table 2) and the oracle are
loaded from the normal cache, built first if missing, and their time is printed
separately. The transfer part (start values and return pools, every trial of the
three methods, the frozen-arm sensitivity study) then runs from scratch in a temporary
cache, so its wall-clock is a cold run's. Target on this 2-core machine: at most
12 minutes for the transfer part of the ``full`` profile.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

import numpy as np


def time_transfer(setup, pool_per_context: int, trials: int, sensitivity_trials: int, config) -> dict:
    """Wall-clock seconds of the transfer part, each run from scratch in a temporary cache:
    the start values and return pools, ``trials`` trials of every method, the frozen-arm
    sensitivity study, in ``config.jobs`` processes. :returns: those seconds by part, and the
    trials' results (``runs``)."""
    from companion.racing import replay, transfer

    cache = os.environ.get("COMPANION_CACHE")
    try:
        with tempfile.TemporaryDirectory(prefix="bench-transfer-") as tmp:
            os.environ["COMPANION_CACHE"] = tmp
            t0 = time.perf_counter()
            ref = transfer.starts_and_pools(setup, pool_per_context)
            t_ref = time.perf_counter() - t0
            t0 = time.perf_counter()
            runs = transfer.run_trials(setup, trials, config)
            t_trials = time.perf_counter() - t0
            t0 = time.perf_counter()
            replay.sensitivity(setup, ref["pools"], sensitivity_trials, int(np.argmax(ref["basis_values"])))
            t_sens = time.perf_counter() - t0
    finally:   # the cache the upstream artifacts came from, as it was
        if cache is None:
            os.environ.pop("COMPANION_CACHE", None)
        else:
            os.environ["COMPANION_CACHE"] = cache
    return {"reference": t_ref, "trials": t_trials, "sensitivity": t_sens, "runs": runs}


def main(argv: list[str] | None = None) -> int:
    from companion.pipeline import session

    session.start()   # set up as python -m companion does (companion.pipeline.session)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--profile", default="full", choices=("ci", "full"))
    p.add_argument("--jobs", type=int, default=2)
    args = p.parse_args(argv)
    os.environ["COMPANION_PROFILE"] = args.profile

    from companion.pipeline import artifacts
    from companion.racing import oracle, transfer
    from companion.pipeline import profiles

    config = profiles.Config.from_env(args.profile, jobs=args.jobs)
    budget = config.budget(transfer.BUDGETS)
    t0 = time.perf_counter()
    setup = transfer.racing_setup(config)
    t_upstream = time.perf_counter() - t0
    t0 = time.perf_counter()
    _, oracle_value = oracle.load_oracle(config)
    t_oracle = time.perf_counter() - t0
    folder = artifacts.artifact_path("oracle", oracle.oracle_params(config))
    candidates = json.loads((folder / "value.json").read_text()).get("candidates", [])
    oracle_build = max((c["seconds"] for c in candidates), default=float("nan"))  # trained in parallel

    t = time_transfer(setup, budget.pool_per_context, budget.trials, budget.sensitivity_trials, config)
    t_ref, t_trials, t_sens, trials = t["reference"], t["trials"], t["sensitivity"], t["runs"]
    per_method = {m: np.mean([t[m]["seconds"] for t in trials]) for m in transfer.METHODS}
    total = t_ref + t_trials + t_sens
    print(f"profile {args.profile}: {budget.trials} trials x {len(transfer.METHODS)} methods x "
          f"{budget.episodes} episodes, --jobs {args.jobs}")
    print(f"  upstream (experts, basis, Table 2) load/build: {t_upstream:8.1f} s")
    print(f"  oracle (2 candidates x {config.budget(oracle.BUDGETS).steps} PPO steps) load/build: {t_oracle:8.1f} s "
          f"(its build took {oracle_build:.1f} s; value {oracle_value:.3f})")
    print(f"  start values and return pools:               {t_ref:8.1f} s")
    print(f"  trials:                                      {t_trials:8.1f} s")
    for m, s in per_method.items():
        print(f"    one trial of {m:<17s} (mean, one process):  {s:6.1f} s")
    print(f"  sensitivity study (frozen arms):             {t_sens:8.1f} s")
    print(f"  transfer part, cold:                         {total:8.1f} s = {total / 60:.1f} min "
          f"(target <= 12 min: {'met' if total <= 720 else 'NOT met'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
