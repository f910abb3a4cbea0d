"""make pdf's printer (companion.cli.pdf), on small pages: it waits for MathJax-free pages
and images, prints A4 pages, and gives up cleanly on a page that never becomes ready."""

from __future__ import annotations

import re

from companion.cli import pdf


def _pages(data: bytes) -> int:
    return len(re.findall(rb"/Type\s*/Page[^s]", data))


def test_prints_a_long_page_to_a4_pages(tmp_path):
    page = tmp_path / "long.html"
    page.write_text("<html><body>" + "".join(f"<p>paragraph {i}</p>" for i in range(400)) + "</body></html>")
    out = tmp_path / "long.pdf"
    assert pdf.main([str(page), str(out)]) == 0
    data = out.read_bytes()
    assert data.startswith(b"%PDF-")
    # 400 paragraphs do not fit on one A4 page
    assert _pages(data) > 2
    # the page size is A4 in points (595 x 842)
    assert re.search(rb"/MediaBox\s*\[\s*0 0 59[45]\.\d* 84[12]\.\d*", data)


def test_a_page_that_never_finishes_loading_is_not_printed(tmp_path, monkeypatch, capsys):
    page = tmp_path / "never.html"
    # an image that never loads is never complete
    page.write_text('<html><body><img src="data:,"><script>'
                    "Object.defineProperty(HTMLImageElement.prototype, 'complete', {get: () => false});"
                    "</script></body></html>")
    monkeypatch.setattr(pdf, "WAIT", 3)
    out = tmp_path / "never.pdf"
    assert pdf.main([str(page), str(out)]) == 1
    assert "did not finish" in capsys.readouterr().err
    assert not out.exists()


def test_a_missing_page_is_named(tmp_path, capsys):
    assert pdf.main([str(tmp_path / "nope.html"), str(tmp_path / "x.pdf")]) == 1
    assert "nope.html" in capsys.readouterr().err
