"""Whether to draw progress bars: one switch, ``$COMPANION_PROGRESS``.

Bars are for a terminal (``python -m companion``) and a live kernel. ``make test`` and
the chapters that ``make book`` executes run with ``COMPANION_PROGRESS=0``, so that no
bar is frozen into a built page; ``make book``'s stages draw bars when its standard
error is a terminal, and none when it is a file or a CI log.
An entry point reads it once, into :attr:`companion.pipeline.profiles.Config.progress`
(:meth:`~companion.pipeline.profiles.Config.from_env`); the stages read the flag there.
"""

from __future__ import annotations

import os

PROGRESS_VAR = "COMPANION_PROGRESS"


def show_progress(flag: bool | None = None) -> bool:
    """``flag`` if given, else False when ``$COMPANION_PROGRESS`` is ``"0"``, else True."""
    if flag is not None:
        return bool(flag)
    return os.environ.get(PROGRESS_VAR, "").strip() != "0"
