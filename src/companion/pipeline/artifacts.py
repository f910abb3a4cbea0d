"""A content-addressed cache for expensive results (experts, datasets, policies, trials).

An artifact is a folder ``<root>/<stage>-<key>/`` where ``key`` is a SHA-256 hash of
everything that made it (the stage's parameters, seeds, profile budgets and the
companion's version). The folder holds the payload files written by the stage and a
``MANIFEST.json`` with the parameters and the SHA-256 of every payload file. A folder
whose manifest is missing, whose parameters differ, or whose files do not match their
hashes is stale or damaged: it is deleted and rebuilt, never silently used. Processes
that need the same missing artifact at once (two notebooks, the tests beside
``python -m companion all``) build it once: the others wait for its build's lock
(``<root>/.locks/``) and then load it.

The code that made an artifact is part of its key: :func:`code_key` digests the source
of the stage's module and of every package module it imports, found by reading the
imports (docstrings and comments left out), so changing a function a stage calls
rebuilds it and changing a figure rebuilds nothing. Presentation modules
(the layer :data:`companion.pipeline.layers.PRESENTATION`) may not be imported by a stage; :func:`code_key` refuses them.

The root is ``$COMPANION_CACHE`` if set, else ``artifacts/`` at the repository root
(git-ignored), else ``~/.cache/companion``.
"""

from __future__ import annotations

import ast
import contextlib
import hashlib
import importlib
import inspect
import json
import os
import platform
import shutil
import tempfile
import textwrap
import time
from collections.abc import Callable, Mapping
from functools import lru_cache
from pathlib import Path
from typing import Any, TypeVar

import gymnasium as gym
from joblib import Parallel, delayed

from companion import __version__
from companion.pipeline import numerics, sources
from companion.pipeline.layers import LAYERS, PRESENTATION, layer_of

T = TypeVar("T")
MANIFEST = "MANIFEST.json"


REPO = Path(__file__).resolve().parents[3]
"""The repository root, when the package runs from its checkout (``pip install -e .``)."""


def cache_root() -> Path:
    """The folder that holds every artifact (created on first use)."""
    env = os.environ.get("COMPANION_CACHE")
    if env:
        root = Path(env)
    else:
        root = REPO / "artifacts" if (REPO / "pyproject.toml").exists() else Path.home() / ".cache" / "companion"
    root.mkdir(parents=True, exist_ok=True)
    return root


def _canonical(params: Mapping[str, Any]) -> str:
    # the floating-point code paths are part of every key: the same code and seed give
    # other experts under other kernels (companion.pipeline.numerics), so a result built
    # under one numerics identity is never served to a process that runs under another
    return json.dumps({"version": __version__, "numerics": _numerics_identity(), **params},
                      sort_keys=True, default=repr)


@lru_cache(maxsize=1)
def _numerics_identity() -> dict[str, str]:
    return numerics.identity()


def digest(obj: Any) -> str:
    """Hex SHA-256 (first 16 digits) of the canonical JSON of ``obj`` alone: no version, no
    numerics (what :func:`artifact_key` adds). For digests that must be the same on every
    machine, such as the code a results file was made by."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=repr).encode()).hexdigest()[:16]


def artifact_key(params: Mapping[str, Any]) -> str:
    """Hex SHA-256 (first 16 digits) of the canonical JSON of ``params``."""
    return hashlib.sha256(_canonical(params).encode()).hexdigest()[:16]


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def artifact_path(stage: str, params: Mapping[str, Any]) -> Path:
    """Where the artifact of ``stage`` made from ``params`` lives (it may not exist yet)."""
    return cache_root() / f"{stage}-{artifact_key(params)}"


def is_valid(folder: Path, params: Mapping[str, Any]) -> bool:
    """True when ``folder`` has a manifest for exactly ``params`` and intact files."""
    try:
        manifest = json.loads((folder / MANIFEST).read_text())
    except (OSError, ValueError):
        return False
    if manifest.get("params") != json.loads(_canonical(params)):
        return False
    files = manifest.get("files", {})
    if not files:
        return False
    for name, digest in files.items():
        p = folder / name
        if not p.is_file() or _sha256(p) != digest:
            return False
    return True


_PROBING: list[bool] = []
"""non-empty while :func:`prebuild` asks whether a call would build anything"""


class _Missing(Exception):
    """raised by :func:`cached` while probing, for an artifact that would have to be built"""


_NESTED: list[float] = []
"""per build in progress in this process, the seconds its nested (upstream) builds took"""


def cached(stage: str, params: Mapping[str, Any], build: Callable[[Path], None],
           load: Callable[[Path], T], *, verbose: bool = True, build_seconds: float | None = None) -> T:
    """Load the artifact of ``stage`` for ``params``; build it first if absent or damaged.

    :param stage: a short name, e.g. ``"experts"``; part of the folder name.
    :param params: everything that determines the result (JSON-serialisable).
    :param build: writes the payload files into the (empty, temporary) folder it is given.
    :param load: reads the payload back from a valid folder.
    :param build_seconds: the compute time to record, when ``build`` only writes a result
        computed elsewhere (another process, a cluster worker); else ``build`` is timed.
    """
    folder = artifact_path(stage, params)
    if _PROBING and not (folder.exists() and is_valid(folder, params)):
        raise _Missing(stage)
    if not (folder.exists() and is_valid(folder, params)):
        with _lock(folder.name):
            _build(folder, stage, params, build, verbose, build_seconds)
    elif verbose:
        print(f"[artifacts] {folder.name}: loaded from cache")
    return load(folder)


def held(stage: str, params: Mapping[str, Any]):
    """A context that holds the build lock of ``stage`` for ``params`` (a context
    manager): for work that :func:`cached` does not wrap, such as trials computed in
    other processes and stored one by one, so that a second process that needs the
    same work waits for the first and then finds it in the cache."""
    return _lock(artifact_path(stage, params).name)


def _lock(name: str):
    """Hold the build lock ``name``: :func:`file_lock` on ``<root>/.locks/<name>.lock``."""
    return file_lock(cache_root() / ".locks" / f"{name}.lock")


@contextlib.contextmanager
def file_lock(path: Path):
    """Hold an exclusive ``flock`` on the file ``path`` (made, with its folder, if
    missing), released when the block ends or the process does, however it ends; without
    ``fcntl`` (not POSIX) none. Other processes that ask for it wait."""
    try:
        import fcntl
    except ImportError:   # pragma: no cover
        yield
        return
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _build(folder: Path, stage: str, params: Mapping[str, Any], build: Callable[[Path], None],
           verbose: bool, build_seconds: float | None) -> None:
    """Build ``folder`` under its lock, unless another process did while this one waited."""
    if folder.exists() and is_valid(folder, params):
        return
    if folder.exists():
        if verbose:
            print(f"[artifacts] {folder.name}: stale or damaged, rebuilding")
        shutil.rmtree(folder)
    tmp = Path(tempfile.mkdtemp(prefix=f".{stage}-", dir=cache_root()))
    try:
        start = time.perf_counter()
        _NESTED.append(0.0)   # seconds spent in the upstream stages this build triggers
        try:
            build(tmp)
        finally:
            upstream = _NESTED.pop()
        total = time.perf_counter() - start
        if _NESTED:
            _NESTED[-1] += total
        # this stage's own time: upstream builds are recorded in their own manifests
        seconds = total - upstream if build_seconds is None else float(build_seconds)
        files = {p.name: _sha256(p) for p in sorted(tmp.iterdir()) if p.is_file()}
        if not files:
            raise RuntimeError(f"stage {stage!r} wrote no files")
        manifest = {"stage": stage, "params": json.loads(_canonical(params)), "files": files,
                    "build_seconds": round(seconds, 2), "seconds_with_upstream": round(total, 2),
                    "built": time.strftime("%Y-%m-%d %H:%M:%S"),
                    "machine": _machine()}
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=1, sort_keys=True))
        tmp.rename(folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def prebuild(calls, jobs: int) -> None:
    """Build independent cached stages side by side: ``calls`` is a list of ``(function,
    args)``, each a cached stage (or a function of them) whose result is stored here. With
    ``jobs`` > 1 they run in that many joblib processes, and nothing is sent back (the
    caller then loads each result from the cache); with one job this does nothing, and the
    caller's own calls build the stages in order. Calls whose stages are all in the cache
    are found first, in this process, and start no process. Results do not depend on it."""
    calls = list(calls)
    if jobs > 1 and len(calls) > 1:
        calls = [c for c in calls if not _in_cache(*c)]   # no processes to start for loads
    if jobs > 1 and len(calls) > 1:
        # joblib reuses its worker processes, which keep the environment they started with:
        # send the switches that decide where and what is built with every call
        env = {k: v for k, v in os.environ.items() if k.startswith("COMPANION_")}
        Parallel(n_jobs=min(jobs, len(calls)))(delayed(_discard)(env, fn, *args) for fn, args in calls)


def must_build(stage: str) -> None:
    """Call before computing a result that :func:`cached` will store (work done outside
    its ``build``): while :func:`prebuild` probes, this stops the call there."""
    if _PROBING:
        raise _Missing(stage)


def _in_cache(fn, args) -> bool:
    """Whether ``fn(*args)`` only loads: run here with every :func:`cached` call made to
    raise instead of building, and stop at the first one that would build."""
    _PROBING.append(True)
    try:
        fn(*args)
        return True
    except _Missing:
        return False
    finally:
        _PROBING.pop()


def _discard(env: dict, fn, *args) -> None:
    for k in [k for k in os.environ if k.startswith("COMPANION_") and k not in env]:
        del os.environ[k]
    os.environ.update(env)
    fn(*args)


def _machine() -> str:
    return f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"


def inventory(stage: str | None = None) -> list[dict[str, Any]]:
    """Every valid artifact in the cache (optionally of one stage), oldest first.

    Each entry: ``stage``, ``folder``, ``build_seconds`` (wall-clock of the build, less
    the upstream stages it built on the way, which have their own entries),
    ``built`` (when), ``machine``, ``megabytes`` and ``params``. The reproduction chapter
    tabulates these, so the costs it reports are the ones measured when the results
    in the book were made.
    """
    rows = []
    for folder in sorted(cache_root().iterdir()):
        if folder.name.startswith(".") or not folder.is_dir():
            continue
        try:
            m = json.loads((folder / MANIFEST).read_text())
        except (OSError, ValueError):
            continue
        if stage is not None and m.get("stage") != stage:
            continue
        size = sum(p.stat().st_size for p in folder.iterdir() if p.is_file())
        rows.append({"stage": m.get("stage"), "folder": folder.name, "build_seconds": m.get("build_seconds"),
                     "built": m.get("built"), "machine": m.get("machine"),
                     "megabytes": round(size / 2**20, 2), "params": m.get("params", {})})
    return sorted(rows, key=lambda r: r["built"] or "")


# ---------------------------------------------------------------- keys that follow the code
PACKAGE = "companion"
_SRC = Path(__file__).resolve().parents[1]


def code_digest(source: str) -> str:
    """SHA-256 (16 hex) of Python source as the interpreter sees it: comments and
    docstrings dropped, so a reworded docstring keeps the cache but any code change rebuilds."""
    tree = ast.parse(textwrap.dedent(source))
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr) \
                and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str):
            node.body = body[1:] or [ast.Pass()]
    return hashlib.sha256(ast.dump(tree).encode()).hexdigest()[:16]


def _module_file(name: str, root: Path) -> Path | None:
    parts = name.split(".")[1:]
    if parts[0:1] != [] and parts[0] == "":
        return None
    if not parts:
        return root / "__init__.py"
    rel = Path(*parts)
    for candidate in (root / rel.with_suffix(".py"), root / rel / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def package_imports(name: str, root: Path = _SRC) -> set[str]:
    """The package modules that module ``name`` imports (any import statement, at any depth)."""
    path = _module_file(name, root)
    if path is None:
        raise ValueError(f"module {name!r} is not a module of the {PACKAGE} package under {root}")
    return set(_package_imports(name, root, path, path.stat().st_mtime_ns))


@lru_cache(maxsize=None)
def _package_imports(name: str, root: Path, path: Path, mtime_ns: int) -> frozenset[str]:
    # parsed once per file version (the mtime is part of the cache key): code_key is called
    # by every stage on every load, and parsing the whole import graph each time cost seconds
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == PACKAGE}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.split(".")[0] != PACKAGE:
                continue
            found.add(mod)
            found |= {f"{mod}.{a.name}" for a in node.names if _module_file(f"{mod}.{a.name}", root)}
    return frozenset(m for m in found if _module_file(m, root) is not None and m != PACKAGE)


def import_closure(name: str, root: Path = _SRC) -> list[str]:
    """``name`` and every package module it depends on, sorted: what it imports, what
    those import, and so on, with the packages that Python runs on the way (the
    ``__init__`` of each enclosing package, ``companion`` itself included)."""
    seen, todo = set(), [name]
    while todo:
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            parents = {".".join(m.split(".")[:i]) for i in range(1, m.count(".") + 1)}
            todo.extend((package_imports(m, root) | parents) - seen)
    return sorted(seen)


def _is_presentation(name: str) -> bool:
    """The book's presentation and every layer above it (verification, entry points), which
    import it; and the package's ``__main__``."""
    return LAYERS[layer_of(name)] >= LAYERS[layer_of(PRESENTATION)] or name == "companion.__main__"


@lru_cache(maxsize=None)
def _file_digest(path: str, mtime: float) -> str:
    return code_digest(Path(path).read_text())


def code_key(name: str, root: Path = _SRC) -> dict[str, str]:
    """Module -> digest of its code, for ``name`` and every package module it imports
    (this module, which only computes keys, excepted).

    Raises ``ValueError`` if the closure contains a presentation module: a cached stage
    whose result depended on a figure would be rebuilt by a recolouring.
    """
    closure = import_closure(name, root)
    shown = [m for m in closure if _is_presentation(m)]
    if shown:
        raise ValueError(f"stage module {name!r} depends on presentation module(s) {shown}: "
                         "a cached stage may not import figures or book tables")
    out = {}
    for m in closure:
        if m == __name__:   # the cache machinery computes keys, not results: its own edits rebuild nothing
            continue
        path = _module_file(m, root)
        if root == _SRC:
            sources.check(m, path)   # the code this process runs is the code the key names
        out[m] = _file_digest(str(path), path.stat().st_mtime)
    return out


def callable_key(fn: Callable) -> dict[str, Any]:
    """What identifies a callable in a cache key: its name (a function's qualified name,
    else the repr of an instance such as a picklable factory) and the code of the module
    that defines it (:func:`code_key` for a package module, else its source digest)."""
    module = getattr(fn, "__module__", None) or type(fn).__module__
    qualname = getattr(fn, "__qualname__", None)
    if module.split(".")[0] == PACKAGE:
        code: Any = code_key(module)
    else:
        code = code_digest(inspect.getsource(importlib.import_module(module)))
    return {"name": f"{module}.{qualname}" if qualname else repr(fn), "code": code}


def env_fingerprint(env_id: str) -> dict:
    """What identifies an environment in a cache key: its id, registration kwargs,
    ``ENV_VERSION`` and the code of its module (with what it imports from the package)."""
    spec = gym.spec(env_id)
    entry = spec.entry_point
    module = importlib.import_module(entry.split(":")[0] if isinstance(entry, str) else entry.__module__)
    if module.__name__.split(".")[0] == PACKAGE:
        code: Any = code_key(module.__name__)
    else:
        code = code_digest(inspect.getsource(module))
    return {"id": env_id, "kwargs": spec.kwargs, "max_episode_steps": spec.max_episode_steps,
            "version": getattr(module, "ENV_VERSION", None), "code": code}
