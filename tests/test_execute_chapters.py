"""make book's chapter runner (companion.cli.chapters): the order it runs the
chapters in, and that what it stores is what the book build looks up."""

from __future__ import annotations

from pathlib import Path

import yaml

from companion.cli import chapters as ex

ROOT = Path(__file__).resolve().parents[1]



def test_toc_order_follows_the_table_of_contents():
    toc = yaml.safe_load((ROOT / "_toc.yml").read_text())
    files = [toc["root"]] + [c["file"] for part in toc["parts"] for c in part["chapters"]]
    assert [p.relative_to(ROOT).with_suffix("").as_posix() for p in ex.toc_order()] == files
    notebooks = [p for p in ex.toc_order() if ex.is_notebook(p)]
    assert notebooks[-1].stem == "10_reproduce"          # runs last: it tabulates the others
    assert not ex.is_notebook(ROOT / "book" / "glossary.md")


def test_a_stored_chapter_is_found_by_the_book_build(tmp_path):
    from jupyter_cache import get_cache
    from jupyter_cache.base import CacheBundleIn
    from myst_nb.core.read import read_myst_markdown_notebook

    path = ROOT / "notebooks" / "01_bandit_example.md"
    nb = ex.read_chapter(path)
    cache = get_cache(str(tmp_path / "cache"))
    cache.cache_notebook_bundle(CacheBundleIn(nb, str(path)), check_validity=False, overwrite=True)
    # the book reads the chapter with myst-nb's reader: it must hash to the stored record
    as_book = read_myst_markdown_notebook(path.read_text(encoding="utf-8"), add_source_map=True, path=path)
    assert cache.match_cache_notebook(as_book).uri == str(path)


def _pretend(path, cache_path, timeout):
    return Path(path).name, 0.0, None


def test_all_but_last_leaves_the_reproduction_chapter_for_a_later_call(tmp_path, monkeypatch, capsys):
    import re

    monkeypatch.setattr(ex, "run_one", _pretend)      # the pool's workers are forked: they see it
    notebooks = [p.name for p in ex.toc_order() if ex.is_notebook(p)]
    assert ex.main(["--cache", str(tmp_path / "cache"), "--jobs", "2", "--all-but-last"]) == 0
    ran = re.findall(r"execute_chapters: (\S+) executed", capsys.readouterr().out)
    assert sorted(ran) == sorted(notebooks[:-1])
    assert ex.main(["--cache", str(tmp_path / "cache"), "--jobs", "2"]) == 0
    assert sorted(re.findall(r"execute_chapters: (\S+) executed", capsys.readouterr().out)) == sorted(notebooks)
