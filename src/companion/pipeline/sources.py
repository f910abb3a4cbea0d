"""The source each package module was imported from, kept so that a cache key is never
computed from a file that the running process does not run.

A cache key digests a stage's code as it lies on disk (:func:`companion.pipeline.artifacts.code_key`).
If a module is edited after a process (a Jupyter kernel, say) imported it, the disk holds
the new code while the process runs the old: a result it built would be stored under
the new code's key and served later as if the new code had made it. Importing the
package installs a finder that records the bytes of every ``companion`` module as it is
imported; :func:`check` refuses a key for a module whose file no longer matches them.
"""

from __future__ import annotations

import importlib.machinery
import sys
from pathlib import Path

LOADED: dict[str, bytes] = {}
"""module name -> the bytes of its source file when this process imported it"""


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
    """Record every package module imported from now on, and those imported so far."""
    if not any(f is _Recorder for f in sys.meta_path):
        sys.meta_path.insert(0, _Recorder)
    for name, module in list(sys.modules.items()):
        if name.split(".")[0] == "companion" and name not in LOADED and getattr(module, "__file__", None):
            record(name, Path(module.__file__))


def check(name: str, path: Path) -> None:
    """Raise :class:`StaleSource` if module ``name`` runs in this process from a file other
    than the bytes at ``path`` now (it was edited after the import). A module this process
    has not imported, or one imported from another file, passes."""
    module = sys.modules.get(name)
    if module is None or name not in LOADED or Path(getattr(module, "__file__", "") or "") != Path(path):
        return
    try:
        now = Path(path).read_bytes()
    except OSError:
        return
    if now != LOADED[name]:
        raise StaleSource(f"{name} ({path}) changed on disk after this process imported it: a result "
                          "keyed by the new code would be made by the old one. Restart the process "
                          "(in Jupyter: Kernel > Restart) and run again.")
