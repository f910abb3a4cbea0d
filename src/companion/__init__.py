"""Executable companion to Liu, Zhang, Shen and Zavlanos, "Learning without Knowing:
Unobserved Context in Continuous Transfer Reinforcement Learning" (L4DC 2021).

The package is layered; each layer is a folder whose ``__init__`` says its job, and a
module imports only from its own layer and the layers before it (:data:`LAYERS`; a
test reads every import and checks it):

=================  =====================================================================
``pipeline``       configuration, the artifact cache, floating-point pins, progress bars
(the root)         the method itself: ``bounds`` (Theorem 1), ``ucb`` (Algorithm 1's
                   index), ``stats`` (intervals and tests), ``paper`` (printed numbers)
``bandit``         Example 1's structural models; Algorithm 1 on many bandit runs
``racing``         the racing experiment of Sec. 4: environment to Fig. 2b
``studies``        beyond the paper: maps, the learner's ceiling, searches, errata
``book``           figures, tables and the command line: in no cached stage's key
=================  =====================================================================
"""

__version__ = "0.1.0"

import warnings as _warnings

from companion.pipeline import sources as _sources

_sources.install()   # first: every module imported later is recorded as it loads

from companion.pipeline import numerics as _numerics
from companion.pipeline import priority as _priority

_numerics.pin()   # before NumPy or PyTorch is loaded by this package (see companion.pipeline.numerics)
_priority.niced_session()

LAYERS: dict[str, int] = {"pipeline": 0, "": 1, "bandit": 2, "racing": 2, "studies": 3, "book": 4}
"""Layer (a subpackage; ``""`` for the modules at the package's root) -> its rank. A
module may import from layers of lower rank and from its own layer, never from a
layer of higher rank or from a sibling of equal rank."""
PRESENTATION = "companion.book"
"""The layer that draws and prints for the book: no cached stage may depend on it."""


def layer_of(module: str) -> str:
    """The layer of a package module by its dotted name (``companion.racing.env`` ->
    ``racing``; ``companion.bounds`` -> ``""``, the root)."""
    parts = module.split(".")
    if parts[0] != "companion":
        raise ValueError(f"module {module!r} is not in the companion package")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else ""


# joblib's process pool (loky) warns when it replaces a worker that its idle timeout
# stopped while jobs were queued; the jobs still run, and in a chapter the warning would
# land in the page as stderr output
_warnings.filterwarnings("ignore", message="A worker stopped while some jobs were given to the executor",
                         category=UserWarning)
