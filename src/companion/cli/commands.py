"""Command line: ``python -m companion STAGE --profile {ci,full} [--json PATH] [...]``.

Each stage of the racing pipeline runs outside Jupyter, with progress bars, so a long run
can be started in a terminal; results land in the artifact cache, where a later notebook
or stage finds them. :func:`main` parses the arguments and returns an exit code: 0 on
success, 2 on a user error (one line on stderr: a bad profile, an unreachable
scheduler), 1 on any other failure (with its traceback).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import socket
import sys
import time
import traceback
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from companion.racing import basis, experts, oracle, results, table2
from companion.book import claims as claims_report
from companion.racing import ceiling
from companion.studies import draws, racemap, search, studymap
from companion.pipeline import profiles, session
from companion.verify import check, compare, files, provenance, readme
from companion.book.plotting.transfer import plot_arm_choice, plot_sensitivity, plot_transfer


class UserError(Exception):
    """An error in what the user asked for: reported in one line, exit code 2."""


def _write_json(args, doc) -> None:
    if args.json:
        Path(args.json).write_text(json.dumps(doc, indent=1))
        print(f"json: {args.json}")


def cmd_experts(args) -> int:
    bundle = experts.expert_bundle(args.config)
    for u, rep in bundle.report.items():
        print(f"expert U={u}: finish rate {rep['finish_rate']:.1%} over {rep['episodes']} episodes, "
              f"mean V = {rep['mean_return']:.3f}")
    _write_json(args, {str(u): r for u, r in bundle.report.items()})
    return 0


def cmd_dataset(args) -> int:
    data = experts.load_dataset(args.config)
    print(f"{len(data)} expert episodes, mean length {data.lengths.mean():.1f}, "
          f"mean V = {data.returns.mean():.3f} (min {data.returns.min():.3f}, max {data.returns.max():.3f})")
    _write_json(args, {"n_episodes": len(data), "returns": data.returns.tolist()})
    return 0


def cmd_basis(args) -> int:
    b = basis.load_basis(args.config)
    print(f"K = {b.k} basis policies; cluster sizes {np.bincount(b.labels).tolist()}")
    for name, (test, train) in b.accuracy.items():
        (r0, f0), (r1, f1) = b.track_returns[name]
        print(f"{name:6s} held-out accuracy {test:.3f} (train {train:.3f}); V on track 0: {r0:.3f} "
              f"(finish {f0:.0%}), on track 1: {r1:.3f} (finish {f1:.0%})")
    _write_json(args, {"k": b.k, "accuracy": b.accuracy, "track_returns": b.track_returns})
    return 0


def cmd_table2(args) -> int:
    t = table2.table2(args.config)
    print("arm   P(mu_k)  E[V|mu_k]  E[V|do(mu_k)]     E[V|do(expert)]   l_k     h_k (eq. 4)  h_k (eq. 3)")
    for k in range(len(t.p)):
        print(f"mu_{k}  {t.p[k]:7.3f}  {t.empirical_mean[k]:9.3f}  {t.true_value[k]:7.3f} +- {t.true_value_se[k]:.3f}"
              f"  {t.expert_value[k]:7.3f} +- {t.expert_value_se[k]:.3f}"
              f"  {t.lower[k]:7.3f}  {t.upper[k]:7.3f}  {t.upper3[k]:11.3f}")
    print(f"V_l = {t.v_min:.3f}, V_u = {t.v_max:.3f}, gamma = {t.gamma}; ARI vs hidden U = {t.ari:.3f}")
    _write_json(args, t.to_json())
    return 0


def cmd_oracle(args) -> int:
    _, value = oracle.load_oracle(args.config)
    budget = args.config.budget(oracle.BUDGETS)
    print(oracle.oracle_candidates(args.config).drop(columns="curve").round(3))
    print(f"oracle: the better context-unaware PPO candidate, {budget.steps} steps each, mixed value {value:.3f}")
    _write_json(args, {"profile": args.config.profile, "steps": budget.steps, "oracle_value": value})
    return 0


def cmd_transfer(args) -> int:
    result = results.run_experiment(args.config)
    with pd.option_context("display.width", 200, "display.max_columns", 30, "display.precision", 3):
        print(result.table())
        print(claims_report.lists_frame(result.claim_lists()))
    if args.json:
        base = Path(args.json)
        figures = {"fig2b": plot_transfer, "arms": plot_arm_choice, "sensitivity": lambda r: plot_sensitivity(r.sens)}
        for name, plot in figures.items():
            path = base.with_name(f"{base.stem}-{name}.png")
            plot(result).savefig(path, dpi=120)
            print(f"figure: {path}")
        Path(args.json).write_text(json.dumps(result.to_json()))
        print(f"json: {args.json}")
    return 0


def cmd_study(args) -> int:
    racing = [] if args.bandit_only else racemap.racing_map(args.config)
    doc = studymap.to_json(studymap.bandit_map(args.config), racing=racing)
    print(f"study: {len(doc['bandit'])} bandit cells, {len(doc['racing'])} racing cells")
    _write_json(args, doc)
    return 0


def cmd_draws(args) -> int:
    summaries = draws.draws(args.config, seeds=args.seeds)
    pooled = draws.pooled(summaries)
    for s in summaries:
        e = s["experts"]
        print(f"draw {s['seed']}: trap (experts / clones) {s['trap']['experts']} / {s['trap']['clones']}; "
              f"experts accepted {e['0']['accepted']} / {e['1']['accepted']} after "
              f"{e['0']['runs_needed']} / {e['1']['runs_needed']} run(s)")
    with pd.option_context("display.width", 200, "display.max_colwidth", 60):
        print(pd.DataFrame({n: {k: c[k] for k in ("estimate", "lo", "hi", "verdict", "holds_in", "unsettled_in",
                                                  "refuted_in", "draws_needed")}
                            for n, c in pooled["claims"].items()}).T)
    _write_json(args, {"profile": args.config.profile, "seeds": list(args.seeds), "draws": summaries,
                       "pooled": pooled, "provenance": provenance.provenance()})
    return 0


BACKGROUND_NICE = 10
"""how much lower than ``all`` itself a stage started in the background runs"""
BACKGROUND: tuple[Callable, ...] = (ceiling.tuned_drivers,)
"""Cached stages that need nothing the first steps build (the tuned drivers need only the
environment): ``all`` starts each at once in a child process at a lower priority, where it
fills the core that the experts' longer run leaves idle instead of standing on the critical
path later; the step that needs one waits for it on its build lock. The bandit map (Example 1
alone) is not one of them: at full it is built by chapter 03 at the lowest priority, and in
the background it outlasted the experts' idle core and slowed the dataset and basis steps
that followed (measured: dataset 18 s against 5, basis 58 s against 33)."""


def stage_line(name: str, seconds: float, where: str = "") -> str:
    """``all``'s one line for a stage: its name and the seconds it took (0.0: it was cached),
    and where it ran if not in the order of the others."""
    return f"all: {name:28s} {seconds:7.1f} s" + (f" ({where})" if where else "")


def _lowered(fn: Callable, config: profiles.Config) -> None:
    os.nice(BACKGROUND_NICE)
    # one process: a background stage fills one idle core (its results do not depend on
    # the number of processes), and starts no worker pool from inside a child process
    start = time.perf_counter()
    fn(config.replace(jobs=1))
    print(stage_line(fn.__qualname__, time.perf_counter() - start, "in the background"), flush=True)


def _start_background(config: profiles.Config) -> list:
    """:data:`BACKGROUND`'s stages, each in a child process (none with one job)."""
    if config.jobs < 2:
        return []
    ctx = multiprocessing.get_context("spawn")   # a fresh interpreter: no forked torch state
    procs = [ctx.Process(target=_lowered, args=(fn, config), name=fn.__qualname__, daemon=True)
             for fn in BACKGROUND]
    for proc in procs:
        proc.start()
    return procs


def cmd_all(args) -> int:
    """Every cached stage the chapters load, in the order they need them, with the seconds
    each took (0 when it was cached): what ``make book`` builds before the chapters run.
    The stages of :data:`BACKGROUND` start at once beside the others."""
    p = args.config
    background = _start_background(p)
    steps = [("experts", lambda: experts.expert_bundle(p)),
             ("dataset", lambda: experts.load_dataset(p)),
             ("basis", lambda: basis.load_basis(p)),
             ("table2", lambda: table2.table2(p)),
             ("oracle", lambda: oracle.load_oracle(p)),
             ("headroom", lambda: ceiling.references(p)),
             ("search", lambda: search.finetune_search(p)),
             ("line 6, long curves", lambda: search.long_curves(p)),
             # the trials are the stage; the sensitivity replay (about 13 s at full) is cached
             # nowhere and computed by the chapter that shows it (chapter 07): not here too
             ("transfer", lambda: results.run_experiment(p, sensitivity_study=False)),
             ("bandit map", lambda: studymap.bandit_map(p)),
             ("racing map", lambda: racemap.racing_map(p)),
             *[(f"online at P(U=0)={q:g}", lambda q=q: racemap.online_at(q, p)) for q in racemap.ONLINE_P],
             *[(f"draw at pipeline seed {s}", lambda s=s: draws.draw(p.replace(seed=s)))
               for s in p.budget(draws.BUDGETS).seeds if p.budget(draws.BUDGETS).live and s != p.seed]]
    total, seconds = time.perf_counter(), {}
    for name, run in steps:
        start = time.perf_counter()
        run()
        seconds[name] = round(time.perf_counter() - start, 1)
        print(stage_line(name, seconds[name]), flush=True)
    for proc in background:
        proc.join()
        if proc.exitcode != 0:
            raise RuntimeError(f"the background build of {proc.name} failed (exit code {proc.exitcode})")
    print(f"all: every stage of profile {p.profile} (pipeline seed {p.seed}) is in the cache "
          f"({time.perf_counter() - total:.0f} s)")
    _write_json(args, {"profile": p.profile, "seed": p.seed, "stages": seconds})
    return 0


def cmd_check(args) -> int:
    ok, diff = check.check(args.config, update=args.update)
    target = diff.attrs["reference"]
    if args.update:
        print(f"reference results written: {target}")
        return 0
    bad = diff[~diff["ok"]]
    print(f"check mode: {diff.attrs.get('mode', 'exact')}")
    with pd.option_context("display.width", 250, "display.max_rows", 500, "display.max_colwidth", 60):
        print(diff if args.verbose or not ok else f"{len(diff)} results within tolerance of {target}")
        if not ok:
            print(f"\n{len(bad)} result(s) moved beyond tolerance of {target}:\n{bad}")
            if args.config.seed == compare.BOOK_SEED:
                print(f"if the change is deliberate: python -m companion check --profile "
                      f"{args.config.profile} --update, and commit the file")
            else:
                print("if the change is deliberate: make draws (it writes the draws file), "
                      "and commit the file")
    stale = provenance.stale(args.config)
    for line in stale:   # one line a file; make book turns exit 3 into its closing line
        print(f"stale results file: {line}")
    _write_json(args, {"ok": ok, "mode": diff.attrs.get("mode", "exact"),
                       "moved": bad.reset_index().to_dict(orient="records"), "stale": stale})
    if not ok and any(line.startswith(Path(target).name + " ") for line in stale):
        print(f"the results moved, and {Path(target).name} was made by other code: a stale reference, "
              "not a failed check")
        return STALE
    return 1 if not ok else STALE if stale else 0


STALE = 3
"""``check``'s exit code when the results are within tolerance but a results file was made
by other code (or cannot be read): ``make book`` still succeeds and names the file"""


def cmd_readme(args) -> int:
    current = readme.sync_readme(check=args.check)
    _write_json(args, {"current": current})
    if args.check:
        print("README.md's claims are current" if current else
              "README.md's claims differ from the newest results/reference-full-<machine>.json: "
              "run python -m companion readme")
        return 0 if current else 1
    print("README.md's claims " + ("were already current" if current else
                                   f"rewritten from {files.latest(profiles.Config('full'))}"))
    return 0


STAGES: dict[str, tuple[Callable, str]] = {
    "experts": (cmd_experts, "train the two context-aware PPO experts"),
    "dataset": (cmd_dataset, "roll out the expert dataset tau_D (U dropped)"),
    "basis": (cmd_basis, "cluster tau_D and behaviour-clone the basis policies"),
    "table2": (cmd_table2, "the Table 2 analogue: E[V|mu_k], E[V|do(mu_k)], l_k, h_k"),
    "oracle": (cmd_oracle, "train the context-unaware PPO oracle pi*"),
    "transfer": (cmd_transfer, "Algorithm 1 against its baselines (Fig. 2b)"),
    "study": (cmd_study, "when do the causal bounds help? the bandit map and the racing map"),
    "draws": (cmd_draws, "the racing chain under several pipeline seeds, each draw and pooled"),
    "all": (cmd_all, "every cached stage the chapters load, in order (make book runs it first)"),
    "check": (cmd_check, "compare this build's results with results/reference-<profile>-<machine>.json"),
    "readme": (cmd_readme, "write README.md's list of claims from the newest results/reference-full-<machine>.json"),
}
"""Stage name -> (function, one-line description)."""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m companion", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="stage", required=True)
    for name, (_, help_) in STAGES.items():
        s = sub.add_parser(name, help=help_, description=help_)
        s.add_argument("--profile", choices=profiles.PROFILES, default=None,
                       help="budget profile (default: $COMPANION_PROFILE or full)")
        s.add_argument("--json", metavar="PATH", default=None, help="also write the result as JSON")
        s.add_argument("--jobs", type=int, default=None,
                       help="parallel processes, one torch thread each (default: $COMPANION_JOBS or the cores available)")
        s.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="run trials on this dask.distributed scheduler (transfer)")
        s.add_argument("--seed", type=int, default=None,
                       help="pipeline seed s, 0..999: every racing stage re-seeded (default: $COMPANION_SEED or 0)")
        if name == "draws":
            s.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4],
                           help="pipeline seeds of the draws (default: 0 1 2 3 4)")
        if name == "study":
            s.add_argument("--bandit-only", action="store_true", help="the bandit map alone (no racing stage runs)")
        if name == "check":
            s.add_argument("--update", action="store_true", help="rewrite the reference file with this build's results")
            s.add_argument("--verbose", action="store_true", help="print every compared number")
        if name == "readme":
            s.add_argument("--check", action="store_true", help="only say whether the README is current (exit 1 if not)")
    return p


def _check(args) -> None:
    """User errors found before any work starts."""
    try:
        # resolved once, passed to every stage (worker processes receive it with their work)
        args.config = profiles.Config.from_env(args.profile, args.seed, args.jobs, scheduler=args.scheduler)
        args.profile = args.config.profile
    except ValueError as err:
        raise UserError(str(err)) from None
    refused = check.update_refused(args.config.seed) if args.stage == "check" and args.update else None
    if refused:
        raise UserError(refused)
    if args.scheduler:
        _check_scheduler(args.scheduler)
    if args.json and not Path(args.json).resolve().parent.is_dir():
        raise UserError(f"--json {args.json}: folder {Path(args.json).resolve().parent} does not exist")


def _check_scheduler(address: str, timeout: float = 5.0) -> None:
    """A dask scheduler address must answer a TCP connection within ``timeout`` seconds."""
    rest = address.split("://", 1)[-1]
    host, _, port = rest.rpartition(":")
    if not host or not port.isdigit():
        raise UserError(f"--scheduler {address!r} is not of the form tcp://HOST:PORT")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as err:
        raise UserError(f"cannot reach the scheduler at {address}: {err}") from None


def main(argv: list[str] | None = None) -> int:
    """Run one stage; see the module docstring for the exit codes."""
    session.start()   # python -m companion did it before NumPy loaded; a direct call does it here
    args = build_parser().parse_args(argv)
    run, _ = STAGES[args.stage]
    try:
        _check(args)
        return int(run(args) or 0)
    except UserError as err:
        print(f"python -m companion {args.stage}: {err}", file=sys.stderr)
        return 2
    except Exception:   # an import or runtime failure: the real message, and a non-zero exit
        traceback.print_exc()
        print(f"python -m companion {args.stage}: failed (traceback above)", file=sys.stderr)
        return 1
