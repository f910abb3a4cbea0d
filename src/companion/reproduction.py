"""The paper's numbers beside ours: the results table of the reproduction chapter.

Every "ours" entry is computed here, when the table is asked for, from the package's own
code (the exact bandit model, the cached Table 2 and transfer results); only the
"paper" column is quoted, from Example 1, Table 2 and the text about Figure 2b of
Liu et al. (2021).
"""

from __future__ import annotations

import inspect
import re
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from . import (artifacts, bandit, basis, batch, bounds, claims, cli, display, drivers, errata, experts,  # noqa: F401
               finetune, headroom, intersect, oracle, paper, plotting, profiles, racemap, racing, reference, replay,
               results, rollout, search, study, studymap, table2, tables, transfer, ucb)

from .bandit import example1
from .paper import PAPER_CLAIMS, PAPER_EXAMPLE1, PAPER_TABLE2
from .results import run_experiment
from .table2 import table2 as build_table2
from .claims import p_relation
from .tables import PAPER_FIELDS, arm

def example1_rows() -> list[dict]:
    """Example 1: the exact values of our model of Table 1 beside the printed ones."""
    m = example1()
    do, obs, di = m.interventional_means(), m.observational_means(), m.direct_imitation()
    ours = {"E[r|do(a=0)]": do[0], "E[r|do(a=1)]": do[1], "E[r|a=0]": obs[0], "E[r|a=1]": obs[1],
            "pi_DI(a=1)": di[1]}
    return [{"result": "Example 1 (exact)", "quantity": q.replace("pi_DI", "π_DI").replace("|", " | "),
             "paper": PAPER_EXAMPLE1[q], "ours": float(v),
             "difference": float(v) - PAPER_EXAMPLE1[q], "uncertainty": ""} for q, v in ours.items()]


def table2_rows(t) -> list[dict]:
    """Table 2: our racing analogue (a :class:`companion.basis.Table2`) beside the printed one."""
    rows = []
    # tables.PAPER_FIELDS sets the paper's true value beside our experts' values
    for key, sym in (("empirical_mean", "E[V | {m}]"), ("expert_value", "E[V | do({m})], expert run"),
                     ("true_value", "E[V | do({m})], clone run"), ("lower", "l of {m}"),
                     ("upper", "h of {m}, eq. (4)")):
        for k in range(min(2, len(t.p))):
            ours = float(getattr(t, key)[k])
            paper = PAPER_TABLE2[PAPER_FIELDS[key]][k] if key in PAPER_FIELDS else np.nan
            se = f"SE {t.true_value_se[k]:.3f}" if key == "true_value" else ""
            rows.append({"result": f"Table 2 ({t.profile})", "quantity": sym.format(m=arm(k)), "paper": paper,
                         "ours": ours, "difference": ours - paper, "uncertainty": se})
    return rows


def claim_rows(result) -> list[dict]:
    """Figure 2b: each of the paper's claims, and our verdict on it (three states, Holm)."""
    claims = {c.name: c for c in result.claim_list()}
    rows = []
    for key, text in PAPER_CLAIMS.items():
        c = claims[key]
        rows.append({"result": f"Figure 2b ({result.profile}, {result.trials} trials)", "quantity": text,
                     "paper": "holds (by its text)", "ours": c.verdict, "difference": np.nan,
                     "uncertainty": f"{c.statistic} = {c.estimate:.3g} [{c.lo:.3g}, {c.hi:.3g}], "
                                    f"Holm p {p_relation(c.holm_p)}"})
    return rows


def results_table(table2=None, transfer_result=None):
    """Paper beside ours for Example 1, Table 2 and Figure 2b's claims (a DataFrame).

    ``table2`` and ``transfer_result`` default to the cached results of the profile in
    force (:func:`companion.table2.table2`, :func:`companion.results.run_experiment`)."""
    if table2 is None:
        table2 = build_table2()
    if transfer_result is None:
        transfer_result = run_experiment(sensitivity_study=False)
    rows = example1_rows() + table2_rows(table2) + claim_rows(transfer_result)
    return pd.DataFrame(rows).set_index(["result", "quantity"])


LAYOUT = {
    # module: (layer, paper, chapter)
    "bandit": ("idea", "Example 1, Table 1", "01_bandit_example"),
    "bounds": ("idea", "Theorem 1, eqs. (3)-(4)", "02_causal_bounds"),
    "ucb": ("idea", "Algorithm 1, lines 1-8", "03_causal_ucb"),
    "racing": ("idea", "Sec. 4, Fig. 2a", "04_racing"),
    "drivers": ("idea", "Sec. 4 (calibration)", "04_racing"),
    "experts": ("idea", "Sec. 2.2, Sec. 4", "05_experts"),
    "basis": ("idea", "Sec. 3.1", "06_basis_policies"),
    "table2": ("idea", "Table 2", "06_basis_policies"),
    "finetune": ("idea", "Algorithm 1, line 6", "07_transfer"),
    "transfer": ("idea", "Algorithm 1, Fig. 2b", "07_transfer"),
    "oracle": ("idea", "Problem 1 (pi*)", "07_transfer"),
    "search": ("idea", "Algorithm 1, line 6", "07_transfer"),
    "replay": ("idea", "Algorithm 1 (frozen arms)", "07_transfer"),
    "claims": ("idea", "Fig. 2b's claims", "07_transfer"),
    "results": ("idea", "Fig. 2b", "07_transfer"),
    "batch": ("idea", "Algorithm 1, lines 1-8, on many runs at once", "03_causal_ucb"),
    "study": ("idea", "beyond the paper: the cells of the bandit map", "08_when_bounds_help"),
    "intersect": ("idea", "Algorithm 1, line 1 with intersected bounds", "08_when_bounds_help"),
    "studymap": ("idea", "beyond the paper: the bandit map, cached", "08_when_bounds_help"),
    "racemap": ("idea", "beyond the paper: the racing map", "08_when_bounds_help"),
    "headroom": ("idea", "beyond the paper: references for pi*", "08_when_bounds_help"),
    "errata": ("idea", "Algorithm 1, Theorem 1 as printed", "09_errata"),
    "paper": ("idea", "the printed numbers", "10_reproduce"),
    "rollout": ("pipeline", "Sec. 2.2 (the return V)", "05_experts"),
    "artifacts": ("pipeline", "-", "10_reproduce"),
    "profiles": ("pipeline", "-", "10_reproduce"),
    "display": ("pipeline", "-", "10_reproduce"),
    "cli": ("presentation", "-", "10_reproduce"),
    "tables": ("presentation", "-", "every chapter"),
    "plotting": ("presentation", "-", "every chapter"),
    "reproduction": ("presentation", "-", "10_reproduce"),
    "reference": ("presentation", "-", "10_reproduce"),
}
"""Module -> (layer, what of the paper it holds, the chapter that shows it)."""


def where_things_are() -> pd.DataFrame:
    """One row per module of the package: its layer, its one job (its docstring's first
    line), the part of the paper it holds, its chapter and its length in lines."""
    rows = []
    for name, (layer, paper, chapter) in LAYOUT.items():
        module = sys.modules[f"companion.{name}"]
        path = Path(module.__file__)
        files = sorted(path.parent.glob("*.py")) if path.name == "__init__.py" else [path]
        lines = sum(len(f.read_text().splitlines()) for f in files)
        rows.append({"module": name, "layer": layer, "its one job": first_sentence(inspect.getdoc(module) or ""),
                     "paper": paper, "chapter": chapter, "lines": lines})
    return pd.DataFrame(rows).set_index("module")


def first_sentence(doc: str) -> str:
    """A docstring's first sentence as plain text: reST roles and literals unwrapped
    (``:mod:`x``` and ````x```` become x), line breaks joined."""
    text = " ".join(doc.split("\n\n")[0].split())
    text = re.sub(r":[a-z]+:`~?([^`]+)`", r"\1", text)
    text = re.sub(r"``([^`]+)``", r"\1", text)
    for match in re.finditer(r"[.](\s|$)", text):   # the first full stop that is not an abbreviation's
        if not re.search(r"\b(Sec|al|eq|eqs|Fig|e\.g|i\.e|cf|vs)\.$", text[:match.start() + 1]):
            return text[:match.start() + 1]
    return text
