"""The reference results: the numbers ``make book`` (and ``make test``) hold themselves to.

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
from companion.pipeline.artifacts import REPO
from companion.book.tables import draws as draw_tables
from companion.book.claims import fmt, lists_summary
from companion.racing.results import FAMILIES, family
from companion.stats import Claim
from companion.pipeline import profiles
from companion.racing.results import headline as collect
from companion.racing.results import run_experiment
from companion.racing.table2 import table2

FOLDER: Path | None = None
"""the folder of results files, if not :func:`companion.studies.draws.results_folder`
(a test sets it)"""


def folder(config: profiles.Config) -> Path:
    """Where the reference files are: :data:`FOLDER` if set, else the results folder that
    the draws files are read from (``results/``, or ``config.results``)."""
    from companion.studies import draws

    return FOLDER if FOLDER is not None else draws.results_folder(config)
TOLERANCES = {"table2": 0.03, "bounds": 0.05, "oracle": 0.03, "start": 0.03}
"""absolute tolerances: Table 2's simulated and observed means, its bounds, the oracle's
value and the start values; transfer statistics and claims use their own intervals"""


BOOK_SEED = 0
"""the pipeline seed whose draw the reference files hold: the book's own"""

SPREAD = 3.0
"""how many standard deviations of the draws a fresh number from another machine may lie
from their mean"""


def path(config: profiles.Config, fingerprint: dict | None = None) -> Path:
    """``results/reference-<profile>-<machine>.json``: the reference of the kind of CPU of
    ``fingerprint`` (this machine's by default), the file ``check --update`` writes."""
    from companion.studies import draws

    return folder(config) / f"reference-{config.profile}-{draws.machine(fingerprint)}.json"


def paths(config: profiles.Config) -> list[Path]:
    """Every reference file of the profile in the repository, one per kind of CPU."""
    return sorted(folder(config).glob(f"reference-{config.profile}-*.json"))


def _date(p: Path) -> str:
    return json.loads(p.read_text()).get("provenance", {}).get("date", "")


def _own_else_newest(mine: Path, found: list[Path]) -> Path | None:
    """``mine`` (this kind of CPU's file) if it exists, else the newest of ``found`` by
    its provenance date, else None."""
    if mine.exists():
        return mine
    return max(found, key=_date) if found else None


def current(config: profiles.Config) -> Path | None:
    """The reference a build is checked against: this kind of CPU's file if there is one
    (the exact mode), else the newest of another kind's (another draw), else None."""
    return _own_else_newest(path(config), paths(config))


def latest(config: profiles.Config) -> Path | None:
    """The newest reference file of the profile, whatever machine made it: the last
    deliberate change of results, which the README quotes."""
    found = paths(config)
    return max(found, key=_date) if found else None


def draws_path(config: profiles.Config, fingerprint: dict | None = None) -> Path | None:
    """The draws that judge a build from another machine: the draws file of the kind of
    CPU of ``fingerprint`` (this machine's by default) if there is one
    (:func:`companion.studies.draws.file`, written by ``make draws``), else the newest of
    another kind's, else None."""
    from companion.studies import draws

    return _own_else_newest(draws.file(config, fingerprint), draws.files(config))


def provenance() -> dict[str, str]:
    """What made a results file: the commit (and whether the tree had uncommitted
    changes), the date, the numerics fingerprint and the code digest of the racing chain
    (:func:`companion.studies.draws.code`), which :func:`stale` compares with the code."""
    import subprocess
    import time

    def git(*args):
        try:
            out = subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True, timeout=20)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return out.stdout.strip() if out.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    dirty = bool(git("status", "--porcelain", "--untracked-files=no")) if commit else None
    return {"commit": commit or "unknown", "uncommitted changes": dirty,
            "date": time.strftime("%Y-%m-%d %H:%M:%S"), "numerics": numerics.fingerprint(),
            "code": _code()}


def _code() -> str:
    from companion.studies import draws

    return draws.code()


def file_code(doc: dict) -> str | None:
    """The code digest a results file was made by: a draws file's draws' one digest, else
    its provenance's (a reference file); None where it has none."""
    from companion.studies import draws

    if isinstance(doc.get("draws"), list) and doc["draws"]:
        return draws.file_code(doc)
    return doc.get("provenance", {}).get("code")


def stale(config: profiles.Config) -> list[str]:
    """One line for each results file of the profile (reference and draws, every numerics
    kind) that cannot be used as it is: made by code other than this build's
    (:func:`companion.studies.draws.code`), or unreadable. Each line names the file and
    the command that writes it anew; empty when every file is current."""
    from companion.studies import draws

    here, lines = draws.code(), []
    for p in paths(config) + draws.files(config):
        try:
            doc = json.loads(p.read_text())
        except (OSError, ValueError) as e:
            lines.append(f"{p.name} cannot be read ({type(e).__name__}): " + _remedy(p, config))
            continue
        made = file_code(doc)
        if made != here:
            lines.append(f"{p.name} was made by other code (digest {made}; this code is {here}): "
                         + _remedy(p, config))
    return lines


def _remedy(p: Path, config: profiles.Config) -> str:
    kind = p.stem.split("-", 2)[-1]
    ours = kind == numerics.kind()
    if p.name.startswith("draws-"):
        command = "make draws" if config.profile == "full" else f"python -m companion draws --profile {config.profile}"
    else:
        command = f"python -m companion check --profile {config.profile} --update"
    return f"run {command}" + ("" if ours else f" on a machine of numerics kind {kind}, or delete the file")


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


README = REPO / "README.md"
BEGIN = ("<!-- claims: begin. Written by `python -m companion readme` from the newest "
         "results/reference-full-<machine>.json; do not edit by hand -->")
END = "<!-- claims: end -->"


def _claim(name: str, d: dict) -> Claim:
    """A :class:`Claim` back from its JSON form (None marks an infinite bound or a NaN)."""
    fields = {k: v for k, v in d.items() if k != "list"} | {"name": name}
    for key, missing in (("lo", -np.inf), ("hi", np.inf), ("p_value", np.nan), ("holm_p", np.nan)):
        if fields.get(key) is None:
            fields[key] = missing
    return Claim(**fields)


def _settle(c: dict) -> str:
    """For a claim pooled over draws and not established: how many draws would settle it
    at its observed effect (:func:`companion.studies.draws.settle`); nothing otherwise."""
    from companion.studies.draws import settle

    s = settle(c)
    if s is None:
        return ""
    return f"; at this effect {draw_tables.draws_count(s[1])} would {s[0]} it with 80% power"


def draws_block(doc: dict) -> str:
    """The README's summary of the draws (``results/draws-full-<machine>.json``): the trap's count and,
    per claim, the draws in which it holds and its verdict pooled over them (pooled anew
    from the file's draws, :func:`companion.studies.draws.pooled`, so the block follows
    the pooling code)."""
    from companion.studies import readings
    from companion.studies.draws import pooled, pooled_readings

    p = pooled(doc["draws"])
    lines = [f"Over {p['draws']} draws of the whole racing chain (pipeline seeds "
             f"{', '.join(map(str, p['seeds']))}; chapter 11), with both experts accepted in "
             f"{p['accepted']}: the paper's trap holds in {p['trap']['experts']} in the experts' reading and "
             f"in {p['trap']['clones']} in the clones'. Each claim pooled with the draw as the unit "
             "(one-sample t over the draws' estimates, Holm within each list):"]
    def pooled_text(c: dict) -> str:
        return (f"pooled **{c['verdict']}** ({fmt(c['estimate'])} {c['unit']}, 95% interval over draws "
                f"[{fmt(c['lo'])}, {fmt(c['hi'])}]{_settle(c)}).")

    for label in FAMILIES:
        names = sorted(n for n in p["claims"] if family(n) == label)
        lines += ["", f"{label[:1].upper() + label[1:]} (Holm over these {len(names)}):", ""]
        for name in names:
            c = p["claims"][name]
            lines.append(f"- *{name}*: holds in {c['holds_in']} of {c['draws']} draws; {pooled_text(c)}")
    other = pooled_readings(doc["draws"])
    if other:
        lines += ["", f"{readings.LIST[:1].upper() + readings.LIST[1:]}, a secondary analysis added "
                  f"after an independent recomputation (chapter 09, section 8; over the draws, chapter 11; Holm over these "
                  f"{len(other)}):", ""]
        book = next((d["readings"] for d in doc["draws"] if d["seed"] == BOOK_SEED), {})
        for name, c in other.items():
            mine = book.get(name)
            here = (f"in the book's draw **{mine['verdict']}** ({fmt(mine['estimate'])} {c['unit']}, 95% "
                    f"interval [{fmt(mine['lo'])}, {fmt(mine['hi'])}], {mine['trials']} trials); "
                    if mine else "")
            lines.append(f"- *{name}*: {here}over the draws it holds in {c['holds_in']} of {c['draws']} and is "
                         f"refuted in {c['verdicts'].count('refuted')}; {pooled_text(c)}")
    return "\n".join(lines)


def readme_block(ref: dict, draws_doc: dict | None = None) -> str:
    """The README's list of claims, from a reference document (:func:`collect`), and the
    draws' summary when there is a draws file (:func:`draws_block`)."""
    missing = [n for n, d in ref["claims"].items() if "statistic" not in d]
    if missing:
        raise ValueError(f"reference claims {missing} lack their fields: rewrite the file with "
                         "python -m companion check --profile full --update")
    claims = [_claim(n, d) for n, d in sorted(ref["claims"].items())]
    head = (f"At the `{ref['profile']}` profile, {ref['trials']} paired trials of {ref['episodes']} "
            "episodes each, common random numbers across the methods. The 95% intervals are "
            "unadjusted; each verdict is Holm-corrected within its list, the paper's claims "
            "apart from the book's own tests:")
    parts = [BEGIN, head, "", lists_summary({f: [c for c in claims if family(c.name) == f] for f in FAMILIES})]
    if draws_doc is not None:
        parts += ["", draws_block(draws_doc)]
    return "\n".join(parts + [END])


def sync_readme(check: bool = False, readme: Path = README, reference: Path | None = None) -> bool:
    """Rewrite the block between :data:`BEGIN` and :data:`END` in the README from
    the newest ``results/reference-full-<machine>.json`` (:func:`latest`) and its
    machine's draws file; with ``check``, only report whether it is current.
    :returns: whether the README was (already) current."""
    text = readme.read_text()
    if text.count(BEGIN) != 1 or text.count(END) != 1:
        raise ValueError(f"{readme} must hold the claims block once, between {BEGIN!r} and {END!r}")
    full = profiles.Config("full")
    source = reference or latest(full)
    if source is None:
        raise FileNotFoundError(f"no results/reference-full-<machine>.json in {folder(full)}: "
                                "run python -m companion check --profile full --update")
    ref = json.loads(source.read_text())
    draws_file = draws_path(full, ref.get("numerics"))   # the draws of the reference's machine
    draws_doc = json.loads(draws_file.read_text()) if reference is None and draws_file is not None else None
    start, stop = text.index(BEGIN), text.index(END) + len(END)
    new = text[:start] + readme_block(ref, draws_doc) + text[stop:]
    if new != text and not check:
        readme.write_text(new)
    return new == text
