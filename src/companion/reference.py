"""The reference results: the numbers ``make book`` (and ``make test``) hold themselves to.

``results/reference-<profile>.json`` in the repository holds the headline results of one
profile: the Table 2 analogue, the oracle and start values, each method's statistics
(:meth:`companion.results.TransferResult.table`) and every claim with its interval and
verdict. :func:`check` computes the same numbers from the cache (building what is
missing) and compares them: a difference beyond :data:`TOLERANCES`, or a changed verdict,
fails with a table of every difference. A deliberate change of results rewrites the file
(``python -m companion check --profile full --update``) in the same commit, so the git
history of that file is the history of the companion's results.

Tolerances. On one machine the pipeline is bit-identical (seeded, one torch thread per
process), so any difference there is a change of code. Across machines floating-point
differences (another CPU's BLAS kernels) make PPO's trajectories drift apart, and the
results then move by about their statistical noise; the tolerances are set at that
noise: a few standard errors of the simulated means, the half-width of each
statistic's 95% interval for the transfer results, and none for a verdict.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from .artifacts import REPO
from .profiles import current
from .results import TransferResult, run_experiment
from .table2 import Table2, table2

FOLDER = REPO / "results"
TOLERANCES = {"table2": 0.03, "bounds": 0.05, "oracle": 0.03, "start": 0.03}
"""absolute tolerances: Table 2's simulated and observed means, its bounds, the oracle's
value and the start values; transfer statistics and claims use their own intervals"""


def path(profile: str | None = None) -> Path:
    """``results/reference-<profile>.json``."""
    return FOLDER / f"reference-{current(profile)}.json"


def collect(t: Table2, result: TransferResult) -> dict:
    """The headline numbers of one build, as the reference file stores them."""
    arms = {f"mu_{k}": {"P(mu_k)": float(t.p[k]), "E[V|mu_k]": float(t.empirical_mean[k]),
                        "E[V|do(mu_k)]": float(t.true_value[k]), "E[V|do(expert)]": float(t.expert_value[k]),
                        "l_k": float(t.lower[k]), "h_k eq. (4)": float(t.upper[k]), "h_k eq. (3)": float(t.upper3[k])}
            for k in range(len(t.p))}
    table = result.table()
    stats = {}
    for m in table.index:
        for col in table.columns:
            if col.endswith((" lo", " hi")) or not np.isfinite(table.loc[m, col]):
                continue
            lo, hi = table.loc[m].get(f"{col} lo", np.nan), table.loc[m].get(f"{col} hi", np.nan)
            stats[f"{m}: {col}"] = {"value": float(table.loc[m, col]),
                                    "half_width": float((hi - lo) / 2) if np.isfinite(lo) else None}
    claims = {c.name: {"estimate": c.estimate, "lo": c.lo, "hi": c.hi, "verdict": c.verdict}
              for c in result.claim_list()}
    return {"profile": result.profile, "trials": result.trials, "episodes": result.episodes, "table2": arms,
            "oracle_value": result.oracle_value, "basis_values": result.basis_values.tolist(),
            "transfer": stats, "claims": claims}


def compare(fresh: dict, ref: dict) -> pd.DataFrame:
    """One row per number: reference, fresh, difference, tolerance and whether it is within."""
    rows = []

    def add(quantity, r, f, tol):
        if isinstance(r, str) or isinstance(f, str):
            rows.append({"quantity": quantity, "reference": r, "fresh": f, "difference": "",
                         "tolerance": "equal", "ok": r == f})
        else:
            d = np.nan if r is None or f is None else f - r
            rows.append({"quantity": quantity, "reference": r, "fresh": f, "difference": d,
                         "tolerance": tol, "ok": bool(np.isfinite(d) and abs(d) <= tol + 1e-12)})

    for key in ("profile", "trials", "episodes"):
        add(key, str(ref.get(key)), str(fresh.get(key)), None)
    for arm, values in ref["table2"].items():
        for q, r in values.items():
            tol = TOLERANCES["bounds"] if q.startswith(("l_k", "h_k")) else TOLERANCES["table2"]
            add(f"Table 2 {arm} {q}", r, fresh["table2"].get(arm, {}).get(q), tol)
    add("oracle value", ref["oracle_value"], fresh["oracle_value"], TOLERANCES["oracle"])
    for k, (r, f) in enumerate(zip(ref["basis_values"], fresh["basis_values"])):
        add(f"start value mu_{k}", r, f, TOLERANCES["start"])
    for q, r in ref["transfer"].items():
        f = fresh["transfer"].get(q, {})
        add(q, r["value"], f.get("value"), r["half_width"] if r["half_width"] is not None else 0.0)
    for name, r in ref["claims"].items():
        f = fresh["claims"].get(name, {})
        add(f"claim '{name}': verdict", r["verdict"], f.get("verdict", "missing"), None)
        add(f"claim '{name}': estimate", r["estimate"], f.get("estimate"), (r["hi"] - r["lo"]) / 2)
    return pd.DataFrame(rows).set_index("quantity")


def check(profile: str | None = None, update: bool = False, reference: Path | None = None) -> tuple[bool, pd.DataFrame]:
    """Compare this build's results with the reference file; ``update`` rewrites the file.
    :returns: (all within tolerance, the difference table)."""
    profile = current(profile)
    fresh = collect(table2(profile), run_experiment(profile, sensitivity_study=False, progress=False))
    target = Path(reference) if reference else path(profile)
    if update or not target.exists():
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(json.dumps(fresh, indent=1, sort_keys=True) + "\n")
        diff = compare(fresh, fresh)
        return True, diff
    diff = compare(fresh, json.loads(target.read_text()))
    return bool(diff["ok"].all()), diff
