"""The claims as the book prints them: a table, Markdown sentences, a p-value's wording.

Presentation of :mod:`companion.stats`' results only: the numbers go through
:func:`companion.book.tables.figures`, the book's one formatter, so rewording a verdict's
sentence rebuilds no cached stage.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import pandas as pd

from companion.book.tables import figures
from companion.stats import Claim, adjusted

MISSING = "—"
"""what a table or sentence shows for a value that does not exist (no effect to detect)"""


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
    """The claims as a DataFrame of strings (2-3 significant figures), index = claim name."""
    rows = {c.name: {"statistic": c.statistic,
                     "effect": f"{fmt(c.estimate)} {c.unit}".strip(),
                     "95% interval": f"[{fmt(c.lo)}, {fmt(c.hi)}]",
                     "verdict": c.verdict, "trials": str(c.trials), "Holm p": p_text(c.holm_p),
                     "trials for 80% power": fmt(c.trials_needed)}
            for c in adjusted(claims)}
    return pd.DataFrame.from_dict(rows, orient="index")


def summary(claims: Sequence[Claim]) -> str:
    """The claims as Markdown bullets, one sentence each."""
    lines = []
    for c in adjusted(claims):
        vs = f" vs {fmt(c.threshold)}" if c.threshold else ""
        power = (f"~{fmt(c.trials_needed)} trials would detect it at 80% power"
                 if c.trials_needed is not None else "no effect to detect")
        lines.append(f"- *{c.name}*: **{c.verdict}** (`{c.statistic}` = {fmt(c.estimate)}"
                     f"{' ' + c.unit if c.unit else ''}{vs}, 95% interval [{fmt(c.lo)}, {fmt(c.hi)}], "
                     f"{c.trials} trials, Holm p {p_relation(c.holm_p)}; {power}).")
    return "\n".join(lines)
