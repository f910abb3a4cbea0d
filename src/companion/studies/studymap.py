"""The bandit map of chapter 08: every grid of :mod:`companion.studies.study`, cached.

:func:`bandit_map` runs the four panels of :data:`companion.studies.study.PANELS`, chapter 03's
tie x scale x arm order table and the intersected bounds of :mod:`companion.studies.intersect`
(two processes with two jobs: the rows do not depend on the split), and caches them as
one artifact keyed by the budget and the code. The command line's ``study`` stage
(``python -m companion study [--bandit-only] --json F``) writes it, with the racing map
(:mod:`companion.studies.racemap`) unless ``--bandit-only``.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from joblib import Parallel, delayed

from companion.pipeline import artifacts
from companion.studies.intersect import grid_intersected
from companion.pipeline import profiles
from companion.studies.study import (ORDERS, TIE_RULES, TIE_SCALES, StudyBudget, budget, grid_gap_bound, grid_p_context_accuracy,
                    grid_records_scale, grid_tie_scale)

def bandit_map(config: profiles.Config) -> dict[str, list[dict]]:
    """Every bandit grid of the study under ``config``: ``{"bandit": rows, "intersected": rows}``.

    ``bandit`` holds the four panels of :data:`PANELS` and chapter 03's tie x scale x arm
    order table (panel ``"tie x scale x order"``). Cached: the key is the budget and the
    code of this module and of what it imports.
    """
    B = budget(config)
    params = {"budget": asdict(B), "code": artifacts.code_key(__name__)}

    def build(folder: Path) -> None:
        (folder / "map.json").write_text(json.dumps(_bandit_map(B, config.jobs)))

    return artifacts.cached("study-bandit", params, build, lambda f: json.loads((f / "map.json").read_text()),
                            verbose=False)


def _swapped(B: StudyBudget) -> list[dict]:
    rows = grid_tie_scale(B, orders=("best=0",))
    for r in rows:
        r["panel"] = "tie x scale x order"
    return rows


def _panels(B: StudyBudget, which: tuple[str, ...]) -> list[list[dict]]:
    grids = {"p_context x accuracy": grid_p_context_accuracy, "n_records x scale": grid_records_scale,
             "gap x bound": grid_gap_bound, "tie x scale": grid_tie_scale, "tie x scale x order": _swapped,
             "intersected": lambda b: grid_intersected(b)}
    return [grids[w](B) for w in which]


GROUPS = (("p_context x accuracy", "tie x scale"),
          ("n_records x scale", "gap x bound", "tie x scale x order", "intersected"))
"""the panels in two groups of about equal cost, one per process with two jobs"""


def _bandit_map(B: StudyBudget, jobs: int = 1) -> dict[str, list[dict]]:
    # every cell draws its episodes, records and tie uniforms from its seeds alone, so the
    # rows do not depend on how the panels are split between processes
    if jobs > 1:
        parts = Parallel(n_jobs=2)(delayed(_panels)(B, g) for g in GROUPS)
    else:
        parts = [_panels(B, g) for g in GROUPS]
    got = dict(zip([w for g in GROUPS for w in g], [rows for part in parts for rows in part]))
    rows = [r for w in ("p_context x accuracy", "n_records x scale", "gap x bound", "tie x scale",
                        "tie x scale x order") for r in got[w]]
    return {"bandit": rows, "intersected": got["intersected"]}


def tie_scale_rows(config: profiles.Config, B: StudyBudget, scales, orders=ORDERS) -> list[dict]:
    """The rows of ``grid_tie_scale(B, orders=orders, scales=scales)``, in its order.

    A cell's row depends on the cell and the budget alone, so when ``B`` is the map's
    budget under ``config`` and the map's tie panels hold every scale asked for, the rows
    are the map's (cached; built if missing); otherwise they are computed (in
    ``config.jobs`` processes).
    """
    if B != budget(config) or not set(map(float, scales)) <= set(TIE_SCALES):
        return grid_tie_scale(B, orders=orders, scales=scales, jobs=config.jobs)
    got = {(r["order"], r["tie"], r["scale"]): r for r in bandit_map(config)["bandit"]
           if r["panel"] in ("tie x scale", "tie x scale x order")}
    return [{**got[(o, t, float(s))], "panel": "tie x scale"} for o in orders for t in TIE_RULES for s in scales]


def tie_rules(config: profiles.Config, B: StudyBudget, scale: float = 144.0) -> dict[str, dict]:
    """:func:`companion.studies.study.tie_rules` (each tie rule, and plain UCB, on Example 1 at
    ``scale``), from the map's rows when it holds them (:func:`tie_scale_rows`)."""
    rows = {r["tie"]: r for r in tie_scale_rows(config, B, (scale,), orders=("best=1",))}
    return {**rows, "plain UCB": {"regret_ucb": rows["mean"]["regret_ucb"], "n": B.seeds, "horizon": B.horizon}}


def to_json(result: dict, racing: list | None = None) -> dict:
    """The study's JSON document: ``{"bandit": [...], "racing": [...]}`` (intersected cells in ``bandit``)."""
    return {"bandit": list(result.get("bandit", [])) + list(result.get("intersected", [])),
            "racing": list(racing or [])}
