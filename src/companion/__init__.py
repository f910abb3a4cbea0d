"""Executable companion to Liu, Zhang, Shen and Zavlanos, "Learning without Knowing:
Unobserved Context in Continuous Transfer Reinforcement Learning" (L4DC 2021).

One module per idea of the paper:

============  ==========================================================
``bandit``    finite contextual bandits as structural models (Example 1)
``bounds``    causal bounds on E[V | do(mu_k)] (Theorem 1, eqs. (3)-(4))
``ucb``       the causal-bound UCB of Algorithm 1 as a reusable object
``racing``    the racing environment with a hidden track context (Sec. 4)
``experts``   context-aware PPO experts and the expert dataset tau_D
``basis``     clustering and behaviour cloning of basis policies (Sec. 3.1)
``transfer``  Algorithm 1 with PPO improving the chosen arm (Fig. 2b)
============  ==========================================================

and the pipeline's own: ``profiles`` (budgets), ``artifacts`` (hash-keyed cache),
``plotting`` (shared figures), ``cli`` (``python -m companion``).
"""

__version__ = "0.1.0"

import os

from . import numerics as _numerics

_numerics.pin()   # before NumPy or PyTorch is loaded by this package (see companion.numerics)

import warnings as _warnings


def _autogroup_nice(text: str) -> int | None:
    """The nice value that ``/proc/<pid>/autogroup`` reads ("/autogroup-42 nice 0"), or
    None for the kernel's default group, whose file is empty (a process whose ancestors
    never started a session, as on the CI machine)."""
    return int(text.split()[-1]) if text.strip() else None


def _niced_session() -> None:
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
                current = _autogroup_nice(f.read())
            if current is not None and current < niceness:
                with open("/proc/self/autogroup", "w") as f:
                    f.write(str(niceness))
    except (OSError, ValueError, IndexError, AttributeError):   # no autogroups: nice works as is
        pass


_niced_session()

# joblib's process pool (loky) warns when it replaces a worker that its idle timeout
# stopped while jobs were queued; the jobs still run, and in a chapter the warning would
# land in the page as stderr output
_warnings.filterwarnings("ignore", message="A worker stopped while some jobs were given to the executor",
                         category=UserWarning)
