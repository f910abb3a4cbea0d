"""What a reader sees of the chapters' code: no shown code line is so long that the book's
content column (at 1280 px) wraps it."""

from __future__ import annotations

from pathlib import Path

from companion.cli import chapters as ex

ROOT = Path(__file__).resolve().parents[1]


WIDTH = 88
"""characters of code per line; the column holds about 92 before it wraps"""
HIDDEN = {"remove-input", "remove-cell"}


def test_no_shown_code_line_wraps():
    long = []
    for path in (p for p in ex.toc_order() if ex.is_notebook(p)):
        for cell in ex.read_chapter(path).cells:
            if cell.cell_type != "code" or HIDDEN & set(cell.metadata.get("tags", [])):
                continue
            long += [f"{path.name}: {len(line)} chars: {line[:50]}..."
                     for line in cell.source.splitlines() if len(line) > WIDTH]
    assert not long, "\n".join(long)



LOGIC = 15
"""lines of logic a code cell may hold: a chapter's cells call the package, they do not
compute (issue 35)"""


def logic_lines(source: str) -> int:
    """A code cell's lines of logic: not blank, not a comment, not an import (nor a line
    that continues one, in brackets or after a backslash), not a MyST cell option (a line
    that starts with ``:``, or a line of a leading ``---`` ... ``---`` block; myst-nb's
    reader has already moved both into the cell's metadata)."""
    lines = source.splitlines()
    if lines and lines[0].strip() == "---":
        end = next((i for i, line in enumerate(lines[1:], 1) if line.strip() == "---"), len(lines))
        lines = lines[end + 1:]
    n, depth, backslash = 0, 0, False
    for line in lines:
        s = line.strip()
        if depth > 0 or backslash:             # the rest of an import
            depth += s.count("(") - s.count(")")
            backslash = s.endswith("\\")
        elif s.startswith(("import ", "from ")):
            depth, backslash = s.count("(") - s.count(")"), s.endswith("\\")
        elif s and not s.startswith(("#", ":")):
            n += 1
    return n


def test_logic_lines_are_counted_without_imports_comments_and_options():
    cell = """---
tags: [hide-input]
---
:tags: [hide-input]
from a import (b,
               c)
import d, \\
    e
# a comment

x = f(1,
      2)
"""
    assert logic_lines(cell) == 2


def test_no_code_cell_has_over_15_lines_of_logic():
    chapters = sorted((ROOT / "notebooks").glob("*.md")) + [ROOT / "book" / "intro.md"]
    long = []
    for path in (p for p in chapters if ex.is_notebook(p)):
        code = [c for c in ex.read_chapter(path).cells if c.cell_type == "code"]
        long += [f"{path.relative_to(ROOT)}: cell {i} has {n} lines of logic"
                 for i, c in enumerate(code) if (n := logic_lines(c.source)) > LOGIC]
    assert not long, "\n".join(long)
