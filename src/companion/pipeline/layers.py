"""The package's layers: which folder may import which, the rule a test reads every import against.

A module imports only from its own layer and from layers of lower rank; the pipeline is
rank 0, so it can hold this table without importing anything above it.
"""

from __future__ import annotations

LAYERS: dict[str, int] = {"pipeline": 0, "": 1, "bandit": 2, "racing": 2, "studies": 3, "book": 4,
                          "verify": 5, "cli": 6}
"""Layer (a subpackage; ``""`` for the modules at the package's root) -> its rank. A
module may import from layers of lower rank and from its own layer, never from a
layer of higher rank or from a sibling of equal rank."""
PRESENTATION = "companion.book"
"""The layer that draws and prints for the book: no cached stage may depend on it (nor on
the layers above it, ``verify`` and ``cli``, which import it)."""


def layer_of(module: str) -> str:
    """The layer of a package module by its dotted name (``companion.racing.env`` ->
    ``racing``; ``companion.bounds`` -> ``""``, the root)."""
    parts = module.split(".")
    if parts[0] != "companion":
        raise ValueError(f"module {module!r} is not in the companion package")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else ""
