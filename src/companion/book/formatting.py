"""Numbers and frames for reading: the book's one number formatter and the helpers every
table and glued sentence shares.

:func:`figures` writes every number the book prints; :func:`interval`, :func:`listed` and
:func:`relation` put numbers into the words of a cell or a sentence; :func:`unbroken`
keeps a number or an interval on one line; :func:`sig` and :func:`wrapped` show a whole
frame. The chapter tables (:mod:`companion.book.tables`) and the claims
(:mod:`companion.book.claims`) import this module; it imports neither.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd


NBSP = "\u00a0"
"""the no-break space: between the parts of a number, an interval or a relation sign and
its number, so that a table cell or a line of prose never breaks inside them"""


SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
"""an exponent as superscripts (every one of them is in DejaVu Sans): "-5" -> "⁻⁵" """


SUB = str.maketrans("0123456789k", "₀₁₂₃₄₅₆₇₈₉ₖ")
"""digits (and k) as subscripts, for arm names in tables: "μ" + "0".translate(SUB) is μ₀"""


def figures(v: float, digits: int = 3) -> str:
    """``v`` to ``digits`` significant figures, trailing zeros dropped: in plain notation,
    1874.3 -> "1,870", 6.5 -> "6.5", -0.6999999999999993 -> "-0.7", 0.01123 -> "0.0112";
    below 10^-4 in scientific notation, 0.0000982 -> "9.82 × 10⁻⁵" (no-break spaces
    around the ×), where plain notation would open with four zeros."""
    v = float(v)
    if not np.isfinite(v):
        return "" if np.isnan(v) else str(v)
    if abs(v) < 1e-9:   # zero, or the rounding noise of an exact computation
        return "0"
    rounded = float(f"{v:.{digits}g}")
    if abs(rounded) < 1e-4:
        mantissa, exponent = f"{rounded:.{digits - 1}e}".split("e")
        mantissa = mantissa.rstrip("0").rstrip(".") if "." in mantissa else mantissa
        return f"{mantissa}{NBSP}×{NBSP}10{str(int(exponent)).translate(SUPERSCRIPT)}"
    decimals = max(0, digits - 1 - int(np.floor(np.log10(abs(rounded)))))
    text = f"{rounded:,.{decimals}f}"
    return text.rstrip("0").rstrip(".") if "." in text else text


def value_text(v) -> str:
    """A constant or budget as a table shows it: tuples (one entry per track) joined,
    floats to four significant figures, integers with thousands separated."""
    if isinstance(v, tuple):
        return ", ".join(value_text(x) for x in v)
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return figures(v, 4)
    return f"{v:,}" if isinstance(v, int) else str(v)


def interval(m: float, lo: float, hi: float, digits: int = 3) -> str:
    """"m [lo, hi]" by :func:`figures`; just ``m`` when there is no interval."""
    return f"{figures(m, digits)} [{figures(lo, digits)}, {figures(hi, digits)}]" if np.isfinite(lo) \
        else figures(m, digits)


def listed(values, empty: str = "none") -> str:
    """Numbers as a sentence lists them: "0.5, 0.6, 0.9" (``empty`` for none)."""
    return ", ".join(f"{v:g}" for v in values) or empty


def relation(a: tuple[float, float], b: tuple[float, float],
             words: tuple[str, str, str] = ("fewer than", "more than", "within the interval of")) -> str:
    """How interval ``a = (lo, hi)`` stands to interval ``b``: wholly below it (the first
    word), wholly above it (the second) or overlapping it (the third)."""
    return words[0] if a[1] < b[0] else words[1] if a[0] > b[1] else words[2]


_NUMBER = r"[-−]?\d[\d.,]*(?:\s×\s10[⁻⁰¹²³⁴⁵⁶⁷⁸⁹]+)?"
_UNBROKEN = re.compile(rf"\[{_NUMBER},\s{_NUMBER}\]|[<>≤≥]\s{_NUMBER}|{_NUMBER}")
"""what a line must not break inside: "[lo, hi]", "< 0.0001", "9.8 × 10⁻⁵" """


def unbroken(text):
    """``text`` with no-break spaces inside every interval's brackets ("[0.0072, 0.0378]"),
    between a relation sign and its number ("< 0.0001") and inside every number in
    scientific notation, so that a table cell wraps, if it must, only between them: an
    estimate and its interval may stand on two lines ("0.0225" over "[0.0072, 0.0378]"),
    an interval never does; anything but a string is returned as it is."""
    if not isinstance(text, str):
        return text
    return _UNBROKEN.sub(lambda m: re.sub(r"\s", NBSP, m.group(0)), text)


def arm(k) -> str:
    """The book's name of basis policy ``k`` in a table: μ₀, μ₁, ..."""
    return "μ" + str(k).translate(SUB)


def symbol_label(name: str) -> str:
    """A code name of the paper's symbols as the book prints them: V_l -> Vₗ, l_0 -> l₀,
    "h_1 eq. (3)" -> "h₁, eq. (3)"; other names unchanged."""
    name = {"V_l": "Vₗ", "V_u": "Vᵤ"}.get(name, name)
    m = re.match(r"^([lh])_(\d+|k)(.*)$", name)
    if m:
        rest = m.group(3).strip()
        name = m.group(1) + m.group(2).translate(SUB) + (f", {rest}" if rest else "")
    return name


def sig(df, digits: int = 3):
    """``df`` (a DataFrame, or a Series shown as one) with every float as text by
    :func:`figures`, for reading."""
    def text(v):
        return figures(v, digits) if isinstance(v, (float, np.floating)) else v
    return df.map(text) if isinstance(df, pd.DataFrame) else df.map(text).to_frame()


def corner(df):
    """``df`` with a lone row-index name moved into the header's corner cell.

    pandas prints a named index on a header row of its own, empty but for that name; the
    name of the columns it prints in the corner of the header row instead. Moving a
    single-level index's name there (when the columns have none) saves the empty row; any
    other frame is returned as it is."""
    if isinstance(df, pd.DataFrame) and df.index.nlevels == 1 and df.columns.nlevels == 1 \
            and df.index.name is not None and df.columns.name is None:
        return df.rename_axis(index=None, columns=df.index.name)
    return df


def show_frames_with_corner_names() -> None:
    """In a running IPython kernel, render every DataFrame through :func:`corner`, its
    cells through :func:`unbroken` (its HTML only: the frame itself, and its text repr,
    are unchanged). Called by
    :func:`companion.book.plotting.use_style`; outside IPython it does nothing."""
    try:
        from IPython import get_ipython
    except ImportError:
        return
    shell = get_ipython()
    if shell is not None:
        shell.display_formatter.formatters["text/html"].for_type(
            pd.DataFrame, lambda df: corner(df.map(unbroken))._repr_html_())


def wrapped(df, digits: int = 3):
    """``df`` for reading: every cell's full text, wrapped within its column (never cut
    with "..."), headers and row names broken only between words, floats by
    :func:`figures`, intervals never broken (:func:`unbroken`; a pandas Styler)."""
    def text(v):
        return unbroken(figures(v, digits) if isinstance(v, (float, np.floating)) else v)
    th = [("white-space", "normal"), ("overflow-wrap", "normal"), ("text-align", "left")]
    return (corner(df).style.format(text, na_rep="", escape="html").set_table_attributes('class="dataframe"')
              .format_index(escape="html", axis=0).format_index(escape="html", axis=1)
              .set_properties(**{"white-space": "normal", "text-align": "left"})
              .set_table_styles([{"selector": "th", "props": th}]))
