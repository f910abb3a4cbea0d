"""Chapter 09's table of the paper's words read another way, in one draw, beside chapter
07's reading of the same words."""

from __future__ import annotations

import pandas as pd

from companion.book.claims import p_text, source, words
from companion.book.formatting import interval


def readings_frame(other, first, trials: int) -> pd.DataFrame:
    """:mod:`companion.studies.readings`' claims in one draw (``other``), each beside the
    paper's words it reads and the verdict of chapter 07's claim on the same words
    (found in ``first``, chapter 07's claims)."""
    from companion.studies import readings

    firsts = {c.name: c for c in first}
    rows = {}
    for c in other:
        f = firsts[readings.FIRST_READING[c.name]]
        rows[words(c.name)] = {"the paper's words": source(f.name),
                        "chapter 07's reading": f"{words(f.name)}: {f.verdict}",
                        "this reading: effect [95%]": f"{interval(c.estimate, c.lo, c.hi)} {c.unit}".strip(),
                        "Holm p": p_text(c.holm_p), "verdict": c.verdict}
    return pd.DataFrame(rows).T.rename_axis(f"this draw ({trials} trials)")
