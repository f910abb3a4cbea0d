"""The source each package module was imported from, kept so that a cache key is never
computed from a file that the running process does not run.

A cache key digests a stage's code as it lies on disk (:func:`companion.pipeline.artifacts.code_key`).
If a module is edited after a process (a Jupyter kernel, say) imported it, the disk holds
the new code while the process runs the old: a result it built would be stored under
the new code's key and served later as if the new code had made it. :func:`check`
refuses a key for such a module, by one of two records:

- exact, where the process called :func:`install` (the entry points do, through
  :func:`companion.pipeline.session.start`): a finder records the bytes of every
  ``companion`` module as it is imported, and a file that no longer holds them is stale;
- by time, everywhere else: :data:`STARTED_NS` is the time the package was imported
  (``companion/__init__.py`` imports this module first), and a file modified after it
  may be newer than the code that runs. This can refuse a module that was edited after
  the package's import but before its own (a restart clears it), and it misses an edit
  made within the file system's clock step (a few milliseconds) of the package's import.

Importing this module installs nothing.
"""

from __future__ import annotations

import importlib.machinery
import sys
import time
from pathlib import Path

LOADED: dict[str, bytes] = {}
"""module name -> the bytes of its source file when this process imported it"""
STARTED_NS = time.time_ns()
"""when this module, and so the package, was imported (nanoseconds since the epoch)"""


class StaleSource(RuntimeError):
    """A package module changed on disk after this process imported it."""


class _Recorder:
    """A meta-path finder that finds nothing itself: for a ``companion`` module it asks the
    path finder for its spec and records the source file's bytes before the module runs."""

    @staticmethod
    def find_spec(name, path=None, target=None):
        if name.split(".")[0] != "companion":
            return None
        spec = importlib.machinery.PathFinder.find_spec(name, path, target)
        if spec is not None and spec.origin and spec.origin.endswith(".py"):
            record(name, Path(spec.origin))
        return spec


def record(name: str, path: Path) -> None:
    """Remember ``path``'s bytes as the source of module ``name`` (unreadable: nothing)."""
    try:
        LOADED[name] = Path(path).read_bytes()
    except OSError:
        pass


def install() -> None:
    """Record every package module imported from now on. Those imported before are left
    to :func:`check`'s record by time: their bytes on disk now may not be the ones that ran."""
    if not installed():
        sys.meta_path.insert(0, _Recorder)


def installed() -> bool:
    """Whether :func:`install` was called in this process (the exact record is on)."""
    return any(f is _Recorder for f in sys.meta_path)


def check(name: str, path: Path) -> None:
    """Raise :class:`StaleSource` if module ``name`` runs in this process from a file other
    than the bytes at ``path`` now (it was edited after the import). A module this process
    has not imported, or one imported from another file, passes. A module that
    :func:`install` did not see is judged by its file's modification time (see the
    module docstring); one that passes is recorded, so that later checks compare bytes."""
    module = sys.modules.get(name)
    if module is None or Path(getattr(module, "__file__", "") or "") != Path(path):
        return
    try:
        now = Path(path).read_bytes()
        modified_ns = Path(path).stat().st_mtime_ns
    except OSError:
        return
    if name not in LOADED:
        if STARTED_NS < modified_ns <= time.time_ns():   # a future time is a skewed clock, not an edit
            raise StaleSource(f"{name} ({path}) was modified after this process imported the package "
                              f"(at {modified_ns} ns, import at {STARTED_NS} ns): a result keyed by the "
                              "new code could be made by the old one. Restart the process "
                              "(in Jupyter: Kernel > Restart) and run again.")
        LOADED[name] = now
        return
    if now != LOADED[name]:
        raise StaleSource(f"{name} ({path}) changed on disk after this process imported it: a result "
                          "keyed by the new code would be made by the old one. Restart the process "
                          "(in Jupyter: Kernel > Restart) and run again.")
