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
