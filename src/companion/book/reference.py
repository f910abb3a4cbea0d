"""The reference results: the numbers ``make book`` (and ``make test``) hold themselves to.

``results/reference-<profile>.json`` in the repository holds the headline results of one
profile: the Table 2 analogue, the oracle and start values, each method's statistics
(:meth:`companion.racing.results.TransferResult.table`) and every claim with its interval and
verdict. :func:`check` computes the same numbers from the cache (building what is
missing) and compares them: a difference beyond :data:`TOLERANCES`, or a changed verdict,
fails with a table of every difference. A deliberate change of results rewrites the file
(``python -m companion check --profile full --update``) in the same commit, so the git
history of that file is the history of the companion's results.

Tolerances. With the same floating-point code paths the pipeline is bit-identical
(seeded, one torch thread per process), so any difference is a change of code. The
paths are pinned where that is possible (:mod:`companion.pipeline.numerics`) and recorded in the
file; a machine that runs other kernels trains other experts, and its results move by far more than their
statistical noise (measured: two machines with different CPUs, same code and
seed, moved 28 of 60 numbers). The tolerances are that noise: a few standard errors of
the simulated means, the half-width of each statistic's 95% interval for the transfer
results, and none for a verdict or a code path.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from companion.pipeline import numerics
from companion.pipeline.artifacts import REPO
from companion.book.claims import summary
from companion.stats import Claim, to_json
from companion.pipeline import profiles
from companion.racing.results import TransferResult, run_experiment
from companion.racing.table2 import Table2, table2

FOLDER = REPO / "results"
TOLERANCES = {"table2": 0.03, "bounds": 0.05, "oracle": 0.03, "start": 0.03}
"""absolute tolerances: Table 2's simulated and observed means, its bounds, the oracle's
value and the start values; transfer statistics and claims use their own intervals"""


def path(config: profiles.Config | str | None = None) -> Path:
    """``results/reference-<profile>.json``."""
    return FOLDER / f"reference-{profiles.resolve(config).profile}.json"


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
    claims = {c.pop("name"): c for c in to_json(result.claim_list())}   # every Claim field
    return {"profile": result.profile, "trials": result.trials, "episodes": result.episodes,
            "numerics": numerics.fingerprint(), "table2": arms,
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
    for key, r in ref.get("numerics", {}).items():   # the code paths (companion.pipeline.numerics): the likely
        add(f"numerics: {key}", str(r), str(fresh.get("numerics", {}).get(key)), None)   # cause of a move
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


def check(config: profiles.Config | str | None = None, update: bool = False, reference: Path | None = None) -> tuple[bool, pd.DataFrame]:
    """Compare this build's results with the reference file; ``update`` rewrites the file.
    :returns: (all within tolerance, the difference table)."""
    config = profiles.resolve(config)
    profile = config.profile
    fresh = collect(table2(config), run_experiment(config, sensitivity_study=False, progress=False))
    target = Path(reference) if reference else path(config)
    if update or not target.exists():
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(json.dumps(fresh, indent=1, sort_keys=True) + "\n")
        if profile == "full" and reference is None:
            sync_readme()   # the README quotes the full profile's claims
        diff = compare(fresh, fresh)
        return True, diff
    diff = compare(fresh, json.loads(target.read_text()))
    return bool(diff["ok"].all()), diff


README = REPO / "README.md"
BEGIN = "<!-- claims: begin. Written by `python -m companion readme` from results/reference-full.json; do not edit by hand -->"
END = "<!-- claims: end -->"


def _claim(name: str, d: dict) -> Claim:
    """A :class:`Claim` back from its JSON form (None marks an infinite bound or a NaN)."""
    fields = dict(d, name=name)
    for key, missing in (("lo", -np.inf), ("hi", np.inf), ("p_value", np.nan), ("holm_p", np.nan)):
        if fields.get(key) is None:
            fields[key] = missing
    return Claim(**fields)


def readme_block(ref: dict) -> str:
    """The README's list of claims, from a reference document (:func:`collect`)."""
    missing = [n for n, d in ref["claims"].items() if "statistic" not in d]
    if missing:
        raise ValueError(f"reference claims {missing} lack their fields: rewrite the file with "
                         "python -m companion check --profile full --update")
    claims = [_claim(n, d) for n, d in ref["claims"].items()]
    head = (f"At the `{ref['profile']}` profile, {ref['trials']} paired trials of {ref['episodes']} "
            "episodes each, common random numbers across the methods. The 95% intervals are "
            "unadjusted; each verdict is Holm-corrected over the claims of the figure:")
    return "\n".join([BEGIN, head, "", summary(sorted(claims, key=lambda c: c.name)), END])


def sync_readme(check: bool = False, readme: Path = README, reference: Path | None = None) -> bool:
    """Rewrite the block between :data:`BEGIN` and :data:`END` in the README from
    ``results/reference-full.json``; with ``check``, only report whether it is current.
    :returns: whether the README was (already) current."""
    text = readme.read_text()
    if text.count(BEGIN) != 1 or text.count(END) != 1:
        raise ValueError(f"{readme} must hold the claims block once, between {BEGIN!r} and {END!r}")
    ref = json.loads((reference or path("full")).read_text())
    start, stop = text.index(BEGIN), text.index(END) + len(END)
    new = text[:start] + readme_block(ref) + text[stop:]
    if new != text and not check:
        readme.write_text(new)
    return new == text
