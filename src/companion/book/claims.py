"""The claims as the book prints them: a table, Markdown sentences, a p-value's wording.

Presentation of :mod:`companion.stats`' results only: the numbers go through
:func:`companion.book.formatting.figures`, the book's one formatter, so rewording a
verdict's sentence rebuilds no cached stage.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import pandas as pd

from companion.book.formatting import figures, wrapped
from companion.stats import Claim, adjusted

MISSING = "—"
"""what a table or sentence shows for a value that does not exist (no effect to detect)"""

WORDS = {
    "found_vs_ucb": "fewer episodes than plain UCB",
    "found_vs_di": "fewer episodes than direct imitation",
    "regret_vs_ucb": "less regret than plain UCB",
    "regret_vs_di": "less regret than direct imitation",
    "spread_vs_ucb": "less variance than plain UCB",
    "spread_vs_di": "less variance than direct imitation",
    "final_vs_di": "beats direct imitation",
    "worse_arm_vs_ucb": "fewer episodes on the worse arm than plain UCB",
    "gain_over_start": "improves on the best basis policy",
    "half_gap": "closes half the gap to the reference line",
    "arm_vs_ucb_per_episode": "finds the best basis policy faster than plain UCB, per episode",
    "gain_vs_di": "improves faster than direct imitation, from its own start",
}
"""claim identifier -> the claim in the book's words: the one place a claim's sentence
lives (the stages, the results files and the chapters' code know only the identifiers, so
rewording a claim rebuilds nothing and breaks no stored result)"""

LIST_WORDS = {"paper": "the paper's claims about Fig. 2b", "ours": "the book's own tests",
              "readings": "another reading of the paper's speed claims"}
"""list identifier (``companion.racing.results.FAMILIES``, ``companion.studies.readings.LIST``)
-> its name on the pages"""

SOURCES = {
    "found_vs_ucb": ("Sec. 4", "finds the best basis policy function much faster than MAB "
                               "without causal bounds"),
    "found_vs_di": ("Sec. 4", "can find the optimal policy within much fewer episodes "
                              "compared to the other two methods"),
    "spread_vs_ucb": ("Sec. 4", "enjoys the lowest training variance"),
    "spread_vs_di": ("Sec. 4", "enjoys the lowest training variance"),
    "final_vs_di": ("abstract", "improves the learner's policy faster compared to existing imitation "
                                "learning methods"),
    "worse_arm_vs_ucb": ("Sec. 4", "This reduces the number of times the "
                                   "suboptimal basis policy function is explored."),
}
"""claim identifier -> (where, the words of :cite:`liu2021learning` that the claim tests),
for every claim of the paper's list (``companion.racing.results.PAPER_IDS``)"""


def words(name: str) -> str:
    """Claim ``name``'s sentence on the pages (:data:`WORDS`); an identifier with a horizon,
    ``worse_arm_vs_ucb@300``, reads "..., 300 episodes". Raises ``KeyError`` naming an
    identifier that has no words."""
    base, _, horizon = name.partition("@")
    if base not in WORDS:
        raise KeyError(f"claim {name!r} has no words in companion.book.claims.WORDS")
    return f"{WORDS[base]}, {horizon} episodes" if horizon else WORDS[base]


def list_words(name: str) -> str:
    """A list's name on the pages (:data:`LIST_WORDS`); ``KeyError`` naming an unknown one."""
    if name not in LIST_WORDS:
        raise KeyError(f"claim list {name!r} has no words in companion.book.claims.LIST_WORDS")
    return LIST_WORDS[name]


def source(name: str) -> str:
    """The paper's words that claim ``name`` tests, quoted with their place; :data:`MISSING`
    for a test of the book's own."""
    if name not in SOURCES:
        return MISSING
    where, words = SOURCES[name]
    return f"“{words}” ({where})"


def fmt(x: float | None, digits: int = 3) -> str:
    """``x`` by :func:`figures`, :data:`MISSING` for None or NaN."""
    return MISSING if x is None or (isinstance(x, float) and math.isnan(x)) else figures(x, digits)


def p_text(p: float) -> str:
    """A p-value as printed: two significant figures, ``"< 0.0001"`` below 10^-4."""
    return "< 0.0001" if p < 1e-4 else fmt(p, 2)


def p_relation(p: float) -> str:
    """``"= 0.03"`` or ``"< 0.0001"``: a p-value after its relation sign."""
    text = p_text(p)
    return text if text.startswith("<") else f"= {text}"


def frame(claims: Sequence[Claim]) -> pd.DataFrame:
    """The claims as a DataFrame of strings (2-3 significant figures), index = each claim's words (:func:`words`)."""
    rows = {words(c.name): {"statistic": c.statistic,
                     "effect": f"{fmt(c.estimate)} {c.unit}".strip(),
                     "95% interval": f"[{fmt(c.lo)}, {fmt(c.hi)}]",
                     "verdict": c.verdict, "trials": str(c.trials), "Holm p": p_text(c.holm_p),
                     "trials for 80% power": fmt(c.trials_needed)}
            for c in adjusted(claims)}
    return pd.DataFrame.from_dict(rows, orient="index")


def worded(claims: Sequence[Claim], always: bool = True) -> pd.DataFrame:
    """:func:`frame` with the paper's words each claim tests as its first column (always,
    or only when the list quotes the paper)."""
    f = frame(claims)
    if always or any(c.name in SOURCES for c in claims):
        f.insert(0, "the paper's words", [source(c.name) for c in adjusted(claims)])
    return f


def lists_frame(lists: Mapping[str, Sequence[Claim]]) -> pd.DataFrame:
    """Two labelled lists in one table: rows (list, claim), the list's label saying that
    it is its own Holm family, and for the paper's claims the words they test."""
    parts = []
    for name, claims in lists.items():
        f = worded(claims)
        f.index = pd.MultiIndex.from_product([[label(name, claims)], f.index], names=["list", "claim"])
        parts.append(f)
    return pd.concat(parts)


def label(name: str, claims: Sequence[Claim]) -> str:
    """A list's heading: its name, capitalised, and the size of its Holm family."""
    name = list_words(name)
    return f"{name[:1].upper() + name[1:]} (Holm over these {len(claims)})"


def list_tables(lists: Mapping[str, Sequence[Claim]], compact: bool = False) -> list[tuple[str, object]]:
    """Each list as ``(heading, table)``, the table every cell's full text, wrapped
    (:func:`companion.book.formatting.wrapped`); a list that quotes the paper gets the
    column of its words. Each table keeps the words, the effect, its interval, the verdict,
    the Holm p and the trials for 80% power (the statistic and the trial count, the same
    for every claim, are said in the text: seven columns do not fit the book's column);
    ``compact`` drops the power too (the landing page)."""
    keep = ["the paper's words", "effect", "95% interval", "verdict", "Holm p"]
    keep += [] if compact else ["trials for 80% power"]
    out = []
    for name, claims in lists.items():
        f = worded(claims, always=False)
        f = f[[c for c in keep if c in f]]
        # the numbers never wrap (the words and the claim's name take the breaks)
        table = wrapped(f.rename_axis("claim")).set_properties(
            subset=[c for c in ("effect", "95% interval", "Holm p") if c in f], **{"white-space": "nowrap"})
        out.append((label(name, claims), table))
    return out


def show_lists(lists: Mapping[str, Sequence[Claim]], compact: bool = False) -> None:
    """Display :func:`list_tables` in a notebook: each list's bold heading, then its table."""
    from IPython.display import Markdown, display

    for heading, table in list_tables(lists, compact):
        display(Markdown(f"**{heading}**"))
        display(table)


def lists_summary(lists: Mapping[str, Sequence[Claim]]) -> str:
    """The two lists as Markdown: a bold label per list (its own Holm family), then its
    bullets (:func:`summary`)."""
    return "\n\n".join(f"**{label(name, claims)}**:\n\n{summary(claims)}" for name, claims in lists.items())


def summary(claims: Sequence[Claim]) -> str:
    """The claims as Markdown bullets, one sentence each; a claim of the paper's list
    quotes the words it tests (:data:`SOURCES`)."""
    lines = []
    for c in adjusted(claims):
        said = f" The paper: {source(c.name)}." if c.name in SOURCES else ""
        vs = f" vs {fmt(c.threshold)}" if c.threshold else ""
        power = (f"~{fmt(c.trials_needed)} trials would detect it at 80% power"
                 if c.trials_needed is not None else "no effect to detect")
        lines.append(f"- *{words(c.name)}*: **{c.verdict}** (`{c.statistic}` = {fmt(c.estimate)}"
                     f"{' ' + c.unit if c.unit else ''}{vs}, 95% interval [{fmt(c.lo)}, {fmt(c.hi)}], "
                     f"{c.trials} trials, Holm p {p_relation(c.holm_p)}; {power}).{said}")
    return "\n".join(lines)
