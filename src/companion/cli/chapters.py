"""Execute the book's chapters into its jupyter-cache, several at a time.

``make book`` runs this script beside ``python -m companion all``, which builds every
cached stage: a chapter that needs a stage still being built waits for it (the
artifacts' build lock) and then loads it, so chapters only load results, draw and check,
and are independent of one another. This script runs them ``--jobs`` at a time (each in
its own kernel, in its own folder, as myst-nb would) and stores each executed notebook
in the build's jupyter-cache. The book build that follows finds every chapter there
("Using cached notebook") and executes none.

It stays exact: a chapter is read with myst-nb's own reader, so its cache record has the
hash that the build looks up, and it runs with the build's timeout. A chapter already in
the cache with the same code is skipped. The last chapter of the table of contents (the
reproduction chapter, which tabulates the others' execution times and the stages'
costs) runs after all others, and ``--all-but-last`` leaves it out, for a second call
once every stage is built. A chapter that fails stops the script with its traceback and
exit code 1. It prints one line a chapter, with its seconds; the kernels run over IPC
(:func:`over_ipc`), so ipykernel has no transport warning to add to them.

    python -m companion.cli.chapters --cache _build/.jupyter_cache --jobs 2
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import tempfile
import time
import uuid
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import yaml
from jupyter_client.manager import AsyncKernelManager, KernelManager

from companion.pipeline import session

ROOT = Path(__file__).resolve().parents[3]
"""the repository root (this file is src/companion/book/chapters.py in it)"""


def over_ipc(kwargs: dict[str, Any]) -> dict[str, Any]:
    """A kernel manager's arguments with its kernel talking over local sockets (IPC), not TCP.

    ipykernel (7.3 and later) warns at every start over TCP without CurveZMQ keys
    ("Kernel is running over TCP without encryption"), and ``make book`` printed it once a
    chapter. The kernel and this process share the machine, so sockets in the file system
    need no keys. Their path must be absolute (jupyter_client's default, ``kernel-ipc``, is
    resolved against each side's own working folder, and the kernel runs in the chapter's)
    and unique to the kernel (two kernels with one path would take each other's sockets).
    An explicit ``transport`` or ``ip`` wins."""
    kwargs.setdefault("transport", "ipc")
    kwargs.setdefault("ip", os.path.join(tempfile.gettempdir(), f"companion-kernel-{uuid.uuid4().hex[:12]}"))
    return kwargs


class IpcKernelManager(KernelManager):
    """jupyter_client's kernel manager, its kernel over IPC (:func:`over_ipc`): nbval's."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**over_ipc(kwargs))


class AsyncIpcKernelManager(AsyncKernelManager):
    """jupyter_client's asynchronous kernel manager, its kernel over IPC (:func:`over_ipc`):
    nbclient's, so jupyter-cache's."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**over_ipc(kwargs))


def toc_order(toc: Path = ROOT / "_toc.yml") -> list[Path]:
    """The chapters' ``.md`` files in the table of contents' order (root first)."""
    data = yaml.safe_load(toc.read_text())
    out = [data["root"]]
    for part in data.get("parts", []):
        out += [c["file"] for c in part.get("chapters", [])]
    return [(ROOT / f).with_suffix(".md") for f in out]


def is_notebook(path: Path) -> bool:
    head = path.read_text(encoding="utf-8")[:600]
    return head.startswith("---") and "jupytext:" in head and "kernelspec:" in head


def read_chapter(path: Path):
    from myst_nb.core.read import read_myst_markdown_notebook

    return read_myst_markdown_notebook(path.read_text(encoding="utf-8"), add_source_map=True, path=path)


def run_one(path: str, cache_path: str, timeout: int) -> tuple[str, float, str | None]:
    """Execute one chapter and cache it: ``(name, seconds, traceback or None)``."""
    from jupyter_cache import get_cache
    from jupyter_cache.base import CacheBundleIn
    from jupyter_cache.executors.utils import single_nb_execution

    p = Path(path)
    nb = read_chapter(p)
    result = single_nb_execution(nb, cwd=str(p.parent), allow_errors=False, timeout=timeout, meta_override=True,
                                 kernel_manager_class=AsyncIpcKernelManager)
    if result.err is not None:
        return p.name, result.time, result.exc_string
    get_cache(cache_path).cache_notebook_bundle(
        CacheBundleIn(nb, str(p), data={"execution_seconds": result.time, "executed_by": "execute_chapters"}),
        check_validity=False, overwrite=True)
    return p.name, result.time, None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", default=str(ROOT / "_build" / ".jupyter_cache"), help="the build's jupyter-cache folder")
    ap.add_argument("--jobs", type=int, default=2, help="chapters executed at once")
    ap.add_argument("--timeout", type=int, default=7200, help="seconds per cell (the build's execute.timeout)")
    ap.add_argument("--all-but-last", action="store_true",
                    help="leave out the last chapter (the reproduction chapter) for a later call")
    args = ap.parse_args(argv)
    session.start()   # the kernels (and their workers) inherit the floating-point pins
    from jupyter_cache import get_cache

    cache = get_cache(args.cache)
    notebooks = [p for p in toc_order() if is_notebook(p)]
    todo = []
    for path in notebooks:
        try:
            cache.match_cache_notebook(read_chapter(path))
        except KeyError:
            todo.append(path)
    if not todo:
        print("execute_chapters: every chapter is in the cache")
        return 0
    final = notebooks[-1]   # the reproduction chapter reads the others' execution records
    first, last = [p for p in todo if p != final], [p for p in todo if p == final and not args.all_but_last]
    start = time.perf_counter()
    for batch in (first, last):
        if not batch:
            continue
        # spawned, not forked: a worker forked from this process could inherit the state of what it
        # imported (a forked nbclient hung waiting for a kernel that had gone idle)
        with ProcessPoolExecutor(max_workers=max(1, min(args.jobs, len(batch) or 1)),
                                 mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = [pool.submit(run_one, str(p), args.cache, args.timeout) for p in batch]
            for f in as_completed(futures):
                name, seconds, err = f.result()
                if err is not None:
                    print(f"execute_chapters: {name} failed after {seconds:.0f} s\n{err}", file=sys.stderr)
                    for other in futures:
                        other.cancel()
                    return 1
                print(f"execute_chapters: {name} executed in {seconds:.1f} s", flush=True)
    print(f"execute_chapters: {len(first) + len(last)} chapter(s) in {time.perf_counter() - start:.0f} s wall-clock")
    return 0


if __name__ == "__main__":
    sys.exit(main())
