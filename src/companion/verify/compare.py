"""One build's headline numbers against a reference: exactly, or as one more draw.

``results/reference-<profile>-<machine>.json`` in the repository holds the headline
results of one profile as one kind of CPU computed them (``<machine>`` as
:func:`companion.studies.draws.machine` names it, e.g. ``AuthenticAMD-avx2``): the Table 2 analogue, the oracle and start values, each method's statistics
(:meth:`companion.racing.results.TransferResult.table`) and every claim with its interval and
verdict. :func:`check` computes the same numbers from the cache (building what is
missing) and compares them: a difference beyond :data:`TOLERANCES`, or a changed verdict,
fails with a table of every difference. A deliberate change of results rewrites the file
(``python -m companion check --profile full --update``, which writes this machine's file)
in the same commit, so the git history of those files is the history of the companion's
results. A build is checked against its own kind's file when there is one, else against
the newest of another kind's.

Two modes, chosen by the numerics identity (:func:`companion.pipeline.numerics.identity`:
the kernels PyTorch, MKL and OpenBLAS run and the library versions, not raw CPU flags):

- *exact*, when the fresh build's identity is the reference's (a machine of a kind
  that has its own reference file). The pipeline is then
  deterministic (seeded, one torch thread per process), so every number must be the
  same, to nine significant digits (:func:`companion.pipeline.numerics.same_number`: NumPy's
  own SIMD loops may still differ in the last digit or two), and any difference is a
  change of code. The draws chapter decides "the same draw" by the same rule.
- *another draw*, when it differs. A machine that runs other kernels trains other
  experts (measured: an AMD and an Intel machine, same code and seed, moved 28 of 60
  numbers), so its build is one more draw of the pipeline. Each number is judged
  against the spread of the draws in ``results/draws-<profile>-<machine>.json``
  (:mod:`companion.studies.draws`): within :data:`SPREAD` standard deviations of their
  mean, widened by the number's own statistical noise (:data:`TOLERANCES`); a verdict
  must be one the draws gave, or *not established*. Without a draws file the noise
  alone is the tolerance, and the table says so.

A build at another pipeline seed (``COMPANION_SEED=s``) is another draw too, whatever the
machine. It is checked exactly against the draw of seed s in this kind of CPU's draws
file when ``make draws`` made one (the same identity, so the same numbers), else
against the spread of the draws (:func:`judge_seed`). The reference files hold the book's
draw, :data:`BOOK_SEED`, and ``--update`` at another seed is refused.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from companion.pipeline import numerics


TOLERANCES = {"table2": 0.03, "bounds": 0.05, "oracle": 0.03, "start": 0.03}
"""absolute tolerances: Table 2's simulated and observed means, its bounds, the oracle's
value and the start values; transfer statistics and claims use their own intervals"""


BOOK_SEED = 0
"""the pipeline seed whose draw the reference files hold: the book's own"""


SPREAD = 3.0
"""how many standard deviations of the draws a fresh number from another machine may lie
from their mean"""


def _flat(doc: dict) -> dict[str, float | str]:
    """The comparable numbers of a reference document, by the quantity names of :func:`compare`."""
    out = {}
    for arm, values in doc["table2"].items():
        for q, v in values.items():
            out[f"Table 2 {arm} {q}"] = v
    out["oracle value"] = doc["oracle_value"]
    for k, v in enumerate(doc["basis_values"]):
        out[f"start value mu_{k}"] = v
    for q, r in doc["transfer"].items():
        out[q] = r["value"]
    for name, c in doc["claims"].items():
        out[f"claim '{name}': verdict"] = c["verdict"]
        out[f"claim '{name}': estimate"] = c["estimate"]
    return out


def spread_tolerances(ref: dict, draws: list[dict]) -> dict[str, tuple]:
    """Per quantity, what another draw may show: ``(mean, tolerance)`` of the draws'
    numbers (tolerance = :data:`SPREAD` standard deviations plus the reference's own
    noise), or for a verdict the set of verdicts the draws gave."""
    flats = [_flat(d) for d in draws]
    noise = {q: t for q, t in compare(ref, ref, exact=False)["tolerance"].items() if isinstance(t, float)}
    out = {}
    for q in flats[0]:
        values = [f.get(q) for f in flats]
        if any(isinstance(v, str) for v in values):
            out[q] = set(values) | {"not established"}
        elif all(v is not None for v in values):
            v = np.array(values, float)
            sd = float(v.std(ddof=1)) if len(v) > 1 else 0.0
            out[q] = (float(v.mean()), SPREAD * sd + noise.get(q, 0.0))
    return out


def compare(fresh: dict, ref: dict, exact: bool = True) -> pd.DataFrame:
    """One row per number: reference, fresh, difference, tolerance and whether it is within.
    ``exact``: every number must be the reference's (the same numerics identity), to
    :func:`companion.pipeline.numerics.same_number`'s nine digits, the rule the draws
    chapter uses too; else each has its statistical tolerance (:data:`TOLERANCES`, the
    intervals of the transfer results)."""
    rows = []

    def add(quantity, r, f, tol):
        if isinstance(r, str) or isinstance(f, str):
            rows.append({"quantity": quantity, "reference": r, "fresh": f, "difference": "",
                         "tolerance": "equal", "ok": r == f})
        elif exact:
            d = np.nan if r is None or f is None else f - r
            rows.append({"quantity": quantity, "reference": r, "fresh": f, "difference": d,
                         "tolerance": f"same number (rtol {numerics.RTOL:g})",
                         "ok": r is not None and f is not None and numerics.same_number(r, f)})
        else:
            d = np.nan if r is None or f is None else f - r
            rows.append({"quantity": quantity, "reference": r, "fresh": f, "difference": d,
                         "tolerance": tol, "ok": bool(np.isfinite(d) and abs(d) <= tol + 1e-12)})

    for key in ("profile", "trials", "episodes"):
        add(key, str(ref.get(key)), str(fresh.get(key)), None)
    if exact:   # the code paths (companion.pipeline.numerics) that make an exact comparison possible
        mine = numerics.identity(fresh.get("numerics", {}))
        for key, r in numerics.identity(ref.get("numerics", {})).items():
            add(f"numerics: {key}", str(r), str(mine[key]), None)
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


def judge_seed(fresh: dict, seed: int, ref: dict | None, draws_file: Path | None = None) -> pd.DataFrame:
    """A build at pipeline seed ``seed`` (not the book's): :func:`compare` exactly with the
    draws file's draw at that seed when that draw has the build's numerics identity,
    else :func:`judge` as one more draw against the spread of the draws (``ref``, the
    book's reference, gives the statistical noise; without one, the draws file's first
    draw does). ``attrs["reference"]`` names the file compared with when it is the draws
    file. With neither a reference nor a draws file there is nothing to judge another
    draw by: ValueError."""
    doc = json.loads(Path(draws_file).read_text()) if draws_file and Path(draws_file).exists() else {}
    heads = [d["headline"] for d in doc.get("draws", [])]
    mine = [d["headline"] for d in doc.get("draws", []) if d.get("seed") == seed]
    if mine and numerics.identity(mine[0].get("numerics", {})) == numerics.identity(fresh.get("numerics", {})):
        diff = compare(fresh, mine[0], exact=True)
        diff.attrs["mode"] = (f"exact: this kind of CPU's draw at pipeline seed {seed} in the draws "
                              f"file (the reference files hold seed {BOOK_SEED})")
        diff.attrs["reference"] = str(draws_file)
        return diff
    if ref is None and not heads:
        raise ValueError(f"pipeline seed {seed}: no reference file and no draws file to judge this draw by "
                         f"(make book at seed {BOOK_SEED} writes the reference, make draws the draws)")
    return judge(fresh, ref if ref is not None else heads[0], draws_file, why=f"another pipeline seed ({seed})")


def judge(fresh: dict, ref: dict, draws_file: Path | None = None, why: str | None = None) -> pd.DataFrame:
    """:func:`compare` in the mode the fingerprints call for (see the module's docstring);
    the table's ``attrs["mode"]`` names it. ``why``, when given, says why the build is one
    more draw whatever the fingerprints (another pipeline seed); by default it is one
    when the fingerprints differ (another machine)."""
    if why is None and numerics.identity(fresh.get("numerics", {})) == numerics.identity(ref.get("numerics", {})):
        diff = compare(fresh, ref, exact=True)
        diff.attrs["mode"] = "exact: the same numerics identity as the reference"
        return diff
    why = why or "another machine"
    if draws_file is None or not Path(draws_file).exists():
        diff = compare(fresh, ref, exact=False)
        diff.attrs["mode"] = (f"{why}, and no draws file: each number within its own "
                              "statistical noise of the reference")
        return diff
    draws = [d["headline"] for d in json.loads(Path(draws_file).read_text())["draws"]]
    allowed, rows = spread_tolerances(ref, draws), []
    for q, f in _flat(fresh).items():
        a = allowed.get(q)
        if isinstance(a, set):
            rows.append({"quantity": q, "draws": ", ".join(sorted(a - {"not established"})), "fresh": f,
                         "tolerance": "a verdict the draws gave", "ok": f in a})
        elif a is not None:
            rows.append({"quantity": q, "draws": a[0], "fresh": f, "tolerance": a[1],
                         "ok": bool(f is not None and abs(f - a[0]) <= a[1] + 1e-12)})
    diff = pd.DataFrame(rows).set_index("quantity")
    diff.attrs["mode"] = f"{why}: one more draw, judged against the spread of {len(draws)} draws"
    return diff
