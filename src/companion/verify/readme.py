"""The README's generated block: the claims of the newest full reference file and their
counts over the draws of its machine (``python -m companion readme``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from companion.book.claims import fmt, list_words, lists_summary, words
from companion.book.tables import draws as draw_tables
from companion.pipeline import profiles
from companion.pipeline.artifacts import REPO
from companion.racing.results import FAMILIES, family
from companion.stats import Claim
from companion.verify.compare import BOOK_SEED
from companion.verify.files import draws_path, folder, latest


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
    return (f"; the size of a future study, not a verdict: at this effect {draw_tables.draws_count(s[1])} "
            f"would have 80% power to {s[0]} it")


def draws_block(doc: dict) -> str:
    """The README's summary of the draws (``results/draws-full-<machine>.json``): the trap's count and,
    per claim, the draws in which it holds, is not established and is refuted
    (:func:`companion.book.tables.draws.counts_text`), the spread between draws
    (:func:`companion.book.tables.draws.spread_text`), its verdict pooled over them with
    the random-effects estimate beside it, and for a claim not established the size of a
    future study (pooled anew from the file's draws, :func:`companion.studies.draws.pooled`,
    so the block follows the pooling code)."""
    from companion.studies import readings
    from companion.studies.draws import pooled, pooled_readings

    p = pooled(doc["draws"])
    lines = [f"Over {p['draws']} draws of the whole racing chain (pipeline seeds "
             f"{', '.join(map(str, p['seeds']))}; chapter 11), with both experts accepted in "
             f"{p['accepted']}: the paper's trap holds in {p['trap']['experts']} in the experts' reading and "
             f"in {p['trap']['clones']} in the clones'. Each claim pooled with the draw as the unit "
             "(one-sample t over the draws' estimates, Holm within each list), with the spread between "
             "draws (sd of their estimates; I², the share of it beyond the draws' own intervals) and a "
             "DerSimonian-Laird random-effects estimate beside it:"]
    def pooled_text(c: dict) -> str:
        re = draw_tables.random_effects_text(c)
        return (f"pooled **{c['verdict']}** ({fmt(c['estimate'])} {c['unit']}, 95% interval over draws "
                f"[{fmt(c['lo'])}, {fmt(c['hi'])}]; random effects {re}{_settle(c)}).")

    for label in FAMILIES:
        names = sorted(n for n in p["claims"] if family(n) == label)
        heading = list_words(label)
        lines += ["", f"{heading[:1].upper() + heading[1:]} (Holm over these {len(names)}):", ""]
        for name in names:
            c = p["claims"][name]
            lines.append(f"- *{words(name)}*: {draw_tables.counts_text(c)}; {draw_tables.spread_text(c)}; "
                         f"{pooled_text(c)}")
    other = pooled_readings(doc["draws"])
    if other:
        heading = list_words(readings.LIST)
        lines += ["", f"{heading[:1].upper() + heading[1:]}, a secondary analysis added "
                  f"after an independent recomputation (chapter 09, section 8; over the draws, chapter 11; Holm over these "
                  f"{len(other)}):", ""]
        book = next((d["readings"] for d in doc["draws"] if d["seed"] == BOOK_SEED), {})
        for name, c in other.items():
            mine = book.get(name)
            here = (f"in the book's draw **{mine['verdict']}** ({fmt(mine['estimate'])} {c['unit']}, 95% "
                    f"interval [{fmt(mine['lo'])}, {fmt(mine['hi'])}], {mine['trials']} trials); "
                    if mine else "")
            lines.append(f"- *{words(name)}*: {here}over the draws it {draw_tables.counts_text(c)}; "
                         f"{draw_tables.spread_text(c)}; {pooled_text(c)}")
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
