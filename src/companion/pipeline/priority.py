"""A niced process stays niced: the scheduling rule that lets make book's and make test's
low-priority chapters and tests fill only the cores that the stages leave idle."""

from __future__ import annotations

import os


def autogroup_nice(text: str) -> int | None:
    """The nice value that ``/proc/<pid>/autogroup`` reads ("/autogroup-42 nice 0"), or
    None for the kernel's default group, whose file is empty (a process whose ancestors
    never started a session, as on the CI machine)."""
    return int(text.split()[-1]) if text.strip() else None


def niced_session() -> None:
    """Keep a niced process niced in a session of its own. Linux's autogroups (where
    enabled) schedule every session as an equal of every other, whatever the nice values
    in it, and Jupyter starts each kernel in a new session: make book's and make test's
    low-priority chapters and tests would take half the cores from the stages. A niced
    process that leads its own session (such a kernel) gives the session's autogroup its
    nice value (raising it needs no privilege). One that shares its session with others
    (pytest under make, a niced command in a terminal) leaves it alone: raising that
    autogroup would lower everything in the session, make's stages and the terminal's
    later commands included."""
    try:
        niceness = os.nice(0)
        if niceness > 0 and os.getsid(0) == os.getpid():
            with open("/proc/self/autogroup") as f:
                current = autogroup_nice(f.read())
            if current is not None and current < niceness:
                with open("/proc/self/autogroup", "w") as f:
                    f.write(str(niceness))
    except (OSError, ValueError, IndexError, AttributeError):   # no autogroups: nice works as is
        pass


