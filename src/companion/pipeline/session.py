"""What a process that runs the pipeline sets up for itself, called by each entry point.

Importing the package changes nothing in the process (no import hook, no nice value, no
environment variable, no warnings filter). The command line (``python -m companion``),
the chapter runner (``python -m companion.cli.chapters``), the test session
(``conftest.py``) and each chapter's first cell call :func:`start` instead, as early as
they can: before NumPy or PyTorch loads where the caller controls that.
"""

from __future__ import annotations

import warnings

from companion.pipeline import numerics, priority, sources

POOL_WARNING = "A worker stopped while some jobs were given to the executor"
"""joblib's process pool (loky) says this when it replaces a worker that its idle timeout
stopped while jobs were queued. The jobs still run; in a chapter the warning would land
in the page as stderr output."""


def quiet_pool_warning() -> None:
    """Ignore :data:`POOL_WARNING` (a ``UserWarning``) in this process; a second call adds nothing."""
    warnings.filterwarnings("ignore", message=POOL_WARNING, category=UserWarning)


def start() -> None:
    """Set up this process to run the pipeline; calling it again changes nothing more.

    1. :func:`companion.pipeline.sources.install`: record every package module's bytes
       as it is imported, so that a cache key is refused for a module edited after this
       process imported it (without it, :func:`~companion.pipeline.sources.check` falls
       back to the files' modification times, which is coarser).
    2. :func:`companion.pipeline.numerics.pin`: the floating-point code paths, in this
       process's environment and so in every process it starts.
    3. :func:`companion.pipeline.priority.niced_session`: a niced kernel that leads its own
       session keeps its low priority.
    4. :func:`quiet_pool_warning`.
    """
    sources.install()
    numerics.pin()
    priority.niced_session()
    quiet_pool_warning()
