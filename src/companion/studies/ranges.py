"""Which (V_l, V_u) Theorem 1 takes: the candidate ranges side by side (chapters 06, 09).

The range of returns that eq. (3) needs is not printed in the paper; one candidate is the
V_l that its printed Table 2 implies (:func:`companion.bounds.invert_lower_bounds`), so
this module reads :mod:`companion.paper`. No cached stage imports it: what the paper
printed is set beside our results, never an input of them.
"""

from __future__ import annotations

import numpy as np

from companion.bounds import causal_bounds, invert_lower_bounds
from companion.paper import PAPER_TABLE2
from companion.racing.basis import Basis
from companion.racing.table2 import Table2


def candidate_ranges(b: Basis, t: Table2) -> dict[str, tuple[float, float]]:
    """The three candidate (V_l, V_u): from the reward rules (what Table 2 uses), from the
    smallest and largest return in tau_D, and the V_l that the paper's printed Table 2
    implies (with the reward rules' V_u)."""
    _, vl_paper = invert_lower_bounds(PAPER_TABLE2["empirical_mean"], PAPER_TABLE2["lower"])
    return {"reward rules (used in Table 2)": (t.v_min, t.v_max),
            "data": (float(b.returns.min()), float(b.returns.max())),
            "paper-implied V_l": (float(vl_paper), t.v_max)}


def range_comparison(b: Basis, t: Table2, ranges: dict[str, tuple[float, float]] | None = None):
    """Theorem 1's bounds under several choices of (V_l, V_u), and whether each choice's
    eq. (3) bounds contain the simulated true values (default: :func:`candidate_ranges`)."""
    import pandas as pd

    ranges = candidate_ranges(b, t) if ranges is None else ranges
    rows = {}
    for name, (lo, hi) in ranges.items():
        lower, upper3 = causal_bounds(b.labels, b.returns, lo, hi, b.k, expert_optimal=False)
        rows[name] = {"V_l": lo, "V_u": hi, **{f"l_{k}": lower[k] for k in range(b.k)},
                      **{f"h_{k} eq. (3)": upper3[k] for k in range(b.k)},
                      "bounds hold": bool(np.all((lower <= t.true_value) & (t.true_value <= upper3)))}
    return pd.DataFrame(rows).T.infer_objects().round(3)
