"""The paper's numbers beside ours: the results table of the reproduction chapter.

Every "ours" entry is computed here, when the table is asked for, from the package's own
code (the exact bandit model, the cached Table 2 and transfer results); only the
"paper" column is quoted, from Example 1, Table 2 and the text about Figure 2b of
Liu et al. (2021).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
from pathlib import Path

import numpy as np
import pandas as pd

import companion
from companion.bandit.model import example1
from companion.pipeline import profiles
from companion.pipeline.layers import LAYERS, layer_of
from companion.paper import PAPER_CLAIMS, PAPER_EXAMPLE1, PAPER_TABLE2
from companion.racing.results import run_experiment
from companion.racing.table2 import table2 as build_table2
from companion.book.claims import list_words, p_relation, source, words
from companion.book.formatting import arm
from companion.book.tables.basis import PAPER_FIELDS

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
    """Table 2: our racing analogue (a :class:`companion.racing.basis.Table2`) beside the printed one."""
    rows = []
    # tables.basis.PAPER_FIELDS sets the paper's true value beside our experts' values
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
    """Figure 2b in two lists, each its own Holm family: each of the paper's claims with
    our verdict on it, then the book's own tests (three states)."""
    lists = result.claim_lists()
    rows = []
    for label, claims in lists.items():
        for c in claims:
            rows.append({"result": f"Figure 2b, {list_words(label)} ({result.profile}, {result.trials} trials, "
                                   f"Holm over these {len(claims)})",
                         "quantity": PAPER_CLAIMS.get(c.name, words(c.name)),
                         "paper": f"holds, by its words {source(c.name)}" if c.name in PAPER_CLAIMS
                         else "not claimed",
                         "ours": c.verdict, "difference": np.nan,
                         "uncertainty": f"{c.statistic} = {c.estimate:.3g} [{c.lo:.3g}, {c.hi:.3g}], "
                                        f"Holm p {p_relation(c.holm_p)}"})
    return rows


def results_table(config: profiles.Config, table2=None, transfer_result=None):
    """Paper beside ours for Example 1, Table 2 and Figure 2b's claims (a DataFrame).

    ``table2`` and ``transfer_result`` default to the cached results of ``config``
    (:func:`companion.racing.table2.table2`, :func:`companion.racing.results.run_experiment`)."""
    if table2 is None:
        table2 = build_table2(config)
    if transfer_result is None:
        transfer_result = run_experiment(config, sensitivity_study=False)
    rows = example1_rows() + table2_rows(table2) + claim_rows(transfer_result)
    return pd.DataFrame(rows).set_index(["result", "quantity"])


PAPER_MAP: tuple[tuple[str, str, str], ...] = (
    ("Sec. 2, Example 1 and Table 1", "01_bandit_example", "companion.bandit.model"),
    ("Theorem 1, eqs. (3)-(4)", "02_causal_bounds", "companion.bounds"),
    ("Algorithm 1, lines 1-8 and eq. (2)", "03_causal_ucb", "companion.ucb"),
    ("Sec. 4 and Fig. 2a: the two tracks", "04_racing", "companion.racing.env"),
    ("Sec. 4: the experts and the dataset tau_D", "05_experts", "companion.racing.experts"),
    ("Sec. 3.1 and 4: basis policies (PCA, K-means, cloning)", "06_basis_policies", "companion.racing.basis"),
    ("Sec. 4, Table 2", "06_basis_policies", "companion.racing.table2"),
    ("Algorithm 1 with PPO, Fig. 2b", "07_transfer", "companion.racing.transfer"),
    ("Problem 1 (pi*): the learner's ceiling", "08_when_bounds_help", "companion.racing.ceiling"),
    ("beyond the paper: where the bounds help", "08_when_bounds_help", "companion.studies.studymap"),
    ("the printed forms that cannot be run as printed", "09_errata", "companion.studies.errata"),
)
"""A newcomer's map: a part of Liu et al. (2021), the chapter that shows it, the module
that holds it."""


def modules() -> list[str]:
    """Every module of the package, by dotted name, in the order of its folders."""
    found = ["companion"]
    for info in pkgutil.walk_packages(companion.__path__, "companion."):
        if not info.name.endswith("__main__"):
            found.append(info.name)
    return sorted(found, key=lambda m: (LAYERS[layer_of(m)], m))


def paper_map() -> pd.DataFrame:
    """:data:`PAPER_MAP` as a table, each module with its one job (its docstring's first sentence)."""
    rows = [{"paper": part, "chapter": chapter, "module": module,
             "its one job": first_sentence(inspect.getdoc(importlib.import_module(module)) or "")}
            for part, chapter, module in PAPER_MAP]
    return pd.DataFrame(rows).set_index("paper")


def where_things_are() -> pd.DataFrame:
    """One row per module of the package: its layer (the folder it sits in, see
    :data:`companion.pipeline.layers.LAYERS`), its one job (its docstring's first sentence) and its
    length in lines, read from the package itself."""
    rows = []
    for name in modules():
        module = importlib.import_module(name)
        layer = layer_of(name)
        rows.append({"module": name.removeprefix("companion.") or "companion", "layer": layer or "root (the method)",
                     "its one job": first_sentence(inspect.getdoc(module) or ""),
                     "lines": len(Path(module.__file__).read_text().splitlines())})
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
