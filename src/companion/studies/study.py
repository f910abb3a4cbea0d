"""When do the causal bounds help? Algorithm 1 against plain UCB over a grid of settings.

The paper (Liu et al., 2021) shows Algorithm 1 in one setting. This module maps the
bandit part of it around Example 1: the regret ratio of Algorithm 1 (UCB capped by
Theorem 1's bounds, with line 1's pruning) to plain UCB, with a paired bootstrap 95%
interval over seeds, as P(U), the expert's accuracy, the number of expert records N,
the exploration scale, the tie rule, the bound (eq. (3) or eq. (4) of the paper) and
the gap between the arms vary.

Algorithm 1's arm selection runs on many seeds at once (:func:`companion.bandit.batch.simulate_bandits`,
exact to ``CausalUCB``). Each grid is one top-level function returning JSON-ready rows;
:mod:`companion.studies.studymap` collects and caches them, :mod:`companion.studies.intersect` adds the
intersected bounds.

Seeds: seed ``s`` draws the episodes (context and reward noise) exactly as
:func:`companion.bandit.model.run_policy` does for seed ``s``, so Algorithm 1 and UCB meet the
same episodes (common random numbers); the expert records behind the bounds of seed
``s`` are drawn with seed ``DATA_SEED + s``, so their sampling error is part of the
interval; the random tie rule draws from ``TIE_SEED + s``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from joblib import Parallel, delayed

from companion.bandit.model import BanditModel, example1
from companion.bounds import causal_bounds
from companion.bandit.batch import simulate_bandits
from companion.pipeline import profiles
from companion.racing import env as racing
from companion.ucb import TIE_RULES, cap_binds_until

BOUNDS = ("eq3", "eq4")
"""eq. (3): Theorem 1's always-valid bound; eq. (4): the bound under the expert assumption"""
ORDERS = ("best=1", "best=0")
"""which index the better arm of Example 1 has: as printed (a=1 is better), or swapped"""
NOISE = 1.0
"""reward noise Uniform[-NOISE, NOISE], as in chapter 03: returns of Example 1 in [0, 12]"""
DATA_SEED = 1_000_000
TIE_SEED = 2_000_000
BOOT_SEED = 12


@dataclass(frozen=True)
class StudyBudget:
    """Budgets of the bandit study for one profile."""

    seeds: int
    """independent runs per cell (each: its episodes, its expert records, its tie draws)"""
    horizon: int
    """rounds T per run"""
    records: int
    """expert records N behind the bounds where N is not a factor"""
    n_records: tuple[int, ...]
    """the values of N on the map"""
    boot: int
    """bootstrap resamples of the seeds for each interval"""


BUDGETS = {"ci": StudyBudget(seeds=200, horizon=2_000, records=2_000,
                             n_records=(20, 100, 1_000, 10_000), boot=1_000),
           "full": StudyBudget(seeds=500, horizon=10_000, records=10_000,
                               n_records=(20, 100, 1_000, 10_000), boot=2_000)}


def budget(config: profiles.Config) -> StudyBudget:
    """The study's budgets for ``config``."""
    return config.budget(BUDGETS)


# ---- settings around Example 1 ---------------------------------------------------------
@dataclass(frozen=True)
class Cell:
    """One setting of the map; the defaults are Example 1's (with chapter 03's noise and scale)."""

    p_context: float = 0.5
    """P(U = 0)"""
    accuracy: float = 0.9
    """the expert plays the context's better arm with this probability"""
    n_records: int | None = None
    """expert records N behind the bounds (None: the profile's ``records``)"""
    scale: float = 144.0
    """exploration scale; 144 = (V_u - V_l)^2, UCB1 on returns rescaled to [0, 1]"""
    tie: str = "mean"
    """Algorithm 1's tie rule on line 5"""
    bound: str = "eq4"
    """eq3 (always valid) or eq4 (the expert assumption)"""
    gap: float | None = None
    """E[r|do(a=1)] - E[r|do(a=0)], set by shifting arm 1's rewards (None: as Example 1 gives)"""
    order: str = "best=1"
    """which index the better arm has (the printed order has a=1 better)"""

    def check(self) -> Cell:
        """Return the cell if every factor is valid, else raise ``ValueError`` naming it."""
        if not 0 < self.p_context < 1:
            raise ValueError(f"p_context={self.p_context!r} must lie in (0, 1)")
        if not 0 <= self.accuracy <= 1:
            raise ValueError(f"accuracy={self.accuracy!r} must lie in [0, 1]")
        if self.n_records is not None and (int(self.n_records) != self.n_records or self.n_records < 1):
            raise ValueError(f"n_records={self.n_records!r} must be an integer >= 1")
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f"scale={self.scale!r} must be a finite number > 0")
        if self.tie not in TIE_RULES:
            raise ValueError(f"tie={self.tie!r} is not one of {TIE_RULES}")
        if self.bound not in BOUNDS:
            raise ValueError(f"bound={self.bound!r} is not one of {BOUNDS}")
        if self.gap is not None and not (np.isfinite(self.gap) and self.gap != 0):
            raise ValueError(f"gap={self.gap!r} must be a finite non-zero number")
        if self.order not in ORDERS:
            raise ValueError(f"order={self.order!r} is not one of {ORDERS}")
        return self

    def model(self) -> BanditModel:
        """Example 1 at this P(U) and accuracy, arm 1 shifted to the gap, arms in this order."""
        base = example1(self.p_context, self.accuracy)
        r = base.rewards.copy()
        if self.gap is not None:
            natural = float(np.diff(base.interventional_means())[0])
            r[:, 1] += self.gap - natural
        e = base.expert
        if self.order == "best=0":
            r, e = r[:, ::-1], e[:, ::-1]
        return BanditModel(base.p_context, r, e)


def value_range(model: BanditModel, noise: float = NOISE) -> tuple[float, float]:
    """``[V_l, V_u]`` from the reward range widened by the noise (chapter 03's choice)."""
    return float(model.rewards.min() - noise), float(model.rewards.max() + noise)


def episodes(model: BanditModel, horizon: int, seeds, noise: float = NOISE) -> np.ndarray:
    """The returns every arm would pay, shape ``(S, T, K)``: seed ``s`` as ``run_policy`` draws it."""
    return np.stack([model.sample_rounds(horizon, np.random.default_rng(int(s)), noise) for s in seeds])


def tie_uniforms(horizon: int, seeds) -> np.ndarray:
    """The random tie rule's uniforms, shape ``(S, T)``, seed ``s`` from ``TIE_SEED + s``."""
    return np.stack([np.random.default_rng(TIE_SEED + int(s)).random(horizon) for s in seeds])


def data_bounds(model: BanditModel, n_records: int, seeds, bound: str,
                noise: float = NOISE) -> tuple[np.ndarray, np.ndarray]:
    """Theorem 1's bounds from ``n_records`` expert records per seed, shape ``(S, K)`` each."""
    v_l, v_u = value_range(model, noise)
    out = [causal_bounds(*model.sample_expert(n_records, seed=DATA_SEED + int(s), noise=noise),
                         v_l, v_u, n_arms=model.n_arms, expert_optimal=(bound == "eq4")) for s in seeds]
    return np.array([lo for lo, _ in out]), np.array([hi for _, hi in out])


def ratio_interval(a: np.ndarray, b: np.ndarray, boot: int, level: float = 0.95,
                   seed: int = BOOT_SEED) -> tuple[float, float, float]:
    """``mean(a) / mean(b)`` and its paired percentile-bootstrap interval over the seeds."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape or a.ndim != 1 or a.size < 2:
        raise ValueError(f"a and b must be equal 1-D arrays of >= 2 runs, got {a.shape} and {b.shape}")
    if b.mean() <= 0:
        raise ValueError(f"mean(b)={b.mean()} must be > 0 for a ratio")
    idx = np.random.default_rng(seed).integers(a.size, size=(boot, a.size))
    r = a[idx].mean(axis=1) / np.maximum(b[idx].mean(axis=1), 1e-300)
    q = (1 - level) / 2
    return float(a.mean() / b.mean()), float(np.quantile(r, q)), float(np.quantile(r, 1 - q))


def regret_of(model: BanditModel, arms: np.ndarray) -> np.ndarray:
    """Cumulative pseudo-regret at T per run, ``sum_t (max_a E[r|do(a)] - E[r|do(a_t)])``."""
    value = model.interventional_means()
    return (value.max() - value)[arms].sum(axis=1)


def regret_curve(model: BanditModel, arms: np.ndarray) -> np.ndarray:
    """Cumulative pseudo-regret after each round per run, shape ``arms.shape``."""
    value = model.interventional_means()
    return np.cumsum((value.max() - value)[arms], axis=1)


class Runs:
    """Episodes and plain-UCB runs shared by the cells that meet the same model (common random numbers)."""

    def __init__(self, seeds, horizon: int) -> None:
        self.seeds, self.horizon = list(seeds), int(horizon)
        self._values, self._ucb, self._bounds = {}, {}, {}

    def values(self, model: BanditModel) -> np.ndarray:
        key = (model.p_context.tobytes(), model.rewards.tobytes())
        if key not in self._values:
            self._values = {key: episodes(model, self.horizon, self.seeds)}  # keep one table
        return self._values[key]

    def bounds(self, model: BanditModel, n_records: int, bound: str) -> tuple[np.ndarray, np.ndarray]:
        key = (model.p_context.tobytes(), model.rewards.tobytes(), model.expert.tobytes(),
               int(n_records), bound)
        if key not in self._bounds:
            self._bounds[key] = data_bounds(model, n_records, self.seeds, bound)
        return self._bounds[key]

    def ucb(self, model: BanditModel, scale: float) -> np.ndarray:
        key = (model.p_context.tobytes(), model.rewards.tobytes(), float(scale))
        if key not in self._ucb:
            self._ucb[key] = regret_of(model, simulate_bandits(self.values(model), scale=scale)["arms"])
        return self._ucb[key]


def factors(cell: Cell, B: StudyBudget) -> dict:
    """A cell's factors as the columns of its row (``n_records`` filled in from ``B``)."""
    d = asdict(cell)
    d["n_records"] = cell.n_records or B.records
    return d


def run_cell(cell: Cell, B: StudyBudget, runs: Runs | None = None) -> dict:
    """One cell: Algorithm 1 (bounds from fresh records per seed) against plain UCB, same episodes.

    :returns: a JSON-ready row: the factors, the realised ``gap`` and ``best_arm``,
        ``estimate``/``lo``/``hi`` (regret ratio Alg. 1 / UCB with its 95% interval), ``n``
        (seeds), the mean caps, ``cap_binds_until`` (the cap of the best arm, from the
        mean caps), ``helps_until``/``hurts_until`` (:func:`windows`, cut at T, mean over runs), ``changed`` (share of rounds in which the cap changed the choice),
        ``tied`` (share decided by the tie rule), ``pruned`` (share of runs where line 1
        removed an arm) and the assumption of eq. (4).
    """
    cell.check()
    runs = runs or Runs(range(B.seeds), B.horizon)
    model = cell.model()
    n_rec = int(cell.n_records or B.records)
    values = runs.values(model)
    lower, upper = runs.bounds(model, n_rec, cell.bound)
    draws = tie_uniforms(runs.horizon, runs.seeds) if cell.tie == "random" else None
    out = simulate_bandits(values, lower, upper, scale=cell.scale, tie=cell.tie, tie_draws=draws)
    alg, ucb = regret_of(model, out["arms"]), runs.ucb(model, cell.scale)
    est, lo, hi = ratio_interval(alg, ucb, B.boot)
    truth = model.interventional_means()
    best, sub = int(truth.argmax()), int(truth.argmin())
    h = upper.mean(axis=0)
    helps, hurts = windows(lower, upper, truth, cell.scale, 100 * runs.horizon)
    return {**factors(cell, B), "gap": float(truth[1] - truth[0]), "best_arm": best,
            "estimate": est, "lo": lo, "hi": hi, "n": len(runs.seeds), "horizon": runs.horizon,
            "regret_alg1": float(alg.mean()), "regret_ucb": float(ucb.mean()),
            "h_best": float(h[best]), "h_sub": float(h[sub]), "value_best": float(truth[best]),
            "cap_binds_until": cap_binds_until(float(h[best]), float(truth[best]), cell.scale,
                                               horizon=100 * runs.horizon),
            # windows as rounds within the horizon, averaged over the runs (N small: h varies by run)
            "helps_until": float(np.minimum(helps, runs.horizon).mean()),
            "hurts_until": float(np.minimum(hurts, runs.horizon).mean()),
            "changed": float(out["changed"].mean()), "tied": float(out["tied"].mean()),
            "last_change": float(np.mean([np.flatnonzero(c)[-1] + 1 if c.any() else 0
                                          for c in out["changed"]])),
            "pruned": float((~out["active"]).any(axis=1).mean()),
            "assumption_holds": bool(model.expert_optimal())}


def binds_until(h, value: float, scale: float, horizon: int) -> np.ndarray:
    """:func:`companion.ucb.cap_binds_until` for many caps at once (same numbers, element-wise).

    The first episode ``i >= 2`` with ``value + sqrt(2 scale log(i) / i) < h``; ``horizon``
    if there is none up to it (in particular when ``value >= h``).
    """
    h = np.atleast_1d(np.asarray(h, dtype=float))
    i = np.arange(2, horizon + 1, dtype=float)
    index = value + np.sqrt(2 * scale * np.log(i) / i)
    run_min = np.minimum.accumulate(index)          # first crossing of index = of its running min
    pos = np.searchsorted(-run_min, -h, side="right")  # first position with run_min < h
    return np.where(pos < i.size, i[np.minimum(pos, i.size - 1)], horizon).astype(np.int64)


def windows(lower: np.ndarray, upper: np.ndarray, truth: np.ndarray, scale: float,
            horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """Derived, per run: how long the caps can help and how long they can hurt (two arms or more).

    With the best arm ``b`` pulled in almost every episode, its index is about
    ``v_b + sqrt(2 scale log(i) / i)``. The cap of a worse arm ``w`` can turn a choice away
    from it (help) only while ``h_w <= min{H_b, h_b}``: so only if ``h_w <= h_b`` and until
    the best arm's index falls below ``h_w`` (``binds_until(h_w)``; for good if
    ``h_w <= v_b``). With a common cap (eq. (4)) that is the tie phase. The cap of the best
    arm can turn a choice away from it (hurt) only if ``h_b < h_w`` and while ``H_b > h_b``.
    :returns: ``(helps_until, hurts_until)``, 0 where the window is empty.
    """
    b = int(np.argmax(truth))
    others = [k for k in range(truth.size) if k != b]
    h_b = upper[:, b]
    h_w = upper[:, others].min(axis=1)              # the lowest cap among the worse arms
    help_ = np.where(h_w <= h_b, binds_until(h_w, float(truth[b]), scale, horizon), 0)
    hurt = np.where(h_b < upper[:, others].max(axis=1),
                    binds_until(h_b, float(truth[b]), scale, horizon), 0)
    return help_, hurt


MATTERS = 0.1
"""a cap window "matters" when it lasts at least this share of the horizon T (our choice)"""


def regret_curves(cell: Cell, B: StudyBudget) -> dict[str, np.ndarray]:
    """Cumulative pseudo-regret per round of Algorithm 1 and plain UCB at one cell, shape ``(S, T)``.

    The same runs as :func:`run_cell` (same episodes, records and tie draws per seed).
    """
    cell.check()
    runs = Runs(range(B.seeds), B.horizon)
    model = cell.model()
    lower, upper = runs.bounds(model, int(cell.n_records or B.records), cell.bound)
    draws = tie_uniforms(B.horizon, runs.seeds) if cell.tie == "random" else None
    alg = simulate_bandits(runs.values(model), lower, upper, scale=cell.scale, tie=cell.tie, tie_draws=draws)
    ucb = simulate_bandits(runs.values(model), scale=cell.scale)
    return {"Algorithm 1": regret_curve(model, alg["arms"]), "plain UCB": regret_curve(model, ucb["arms"])}


def cap_matters(row: dict) -> bool:
    """Derived from the bounds alone: can the caps help over a tenth of the horizon or more?

    True when ``helps_until`` (the help window of :func:`windows`, cut at T and averaged over
    the runs) reaches ``MATTERS * T``.
    """
    return bool(row["helps_until"] >= MATTERS * row["horizon"])


# ---- the grids ----------------------------------------------------------------------------
P_CONTEXT = (0.1, 0.2, 0.5, 0.7, 0.9)
ACCURACY = (0.6, 0.75, 0.9, 0.99)
SCALES = (1.0, 9.0, 36.0, 144.0)
RACING_RANGE = tuple(racing.make().unwrapped.return_range())
"""(V_l, V_u) of the racing task, from its reward rules (``ContextRacingEnv.return_range``)"""
RACING_SCALE = 144.0 / (RACING_RANGE[1] - RACING_RANGE[0]) ** 2
"""the racing chapters' scale 1 in Example 1's units: Example 1's (V_u - V_l)^2 = 144 over
the racing return range's width squared"""
TIE_SCALES = (1.0, RACING_SCALE, 9.0, 36.0, 144.0)
"""the scales of the tie x scale panels (chapter 03's table reads its rows from them)"""
GAPS = (0.1, 0.25, 0.5, 1.0)
PANELS = {"p_context x accuracy": ("p_context", "accuracy"),
          "n_records x scale": ("n_records", "scale"),
          "tie x scale": ("tie", "scale"),
          "gap x bound": ("gap", "bound")}
"""The pairs of factors of the map; every other factor stays at Example 1's value."""


def _grid(B: StudyBudget, cells, panel: str, runs: Runs | None = None) -> list[dict]:
    runs = runs or Runs(range(B.seeds), B.horizon)
    rows = []
    for cell in cells:
        row = run_cell(cell, B, runs)
        row["panel"] = panel
        row["cap_matters"] = cap_matters(row)
        rows.append(row)
    return rows


def grid_p_context_accuracy(B: StudyBudget, runs: Runs | None = None) -> list[dict]:
    """P(U = 0) x the expert's accuracy (eq. (4), gap as Example 1 gives at that P(U))."""
    cells = [Cell(p_context=p, accuracy=a) for p in P_CONTEXT for a in ACCURACY]
    return _grid(B, cells, "p_context x accuracy", runs)


def grid_records_scale(B: StudyBudget, runs: Runs | None = None) -> list[dict]:
    """The number of expert records N x the exploration scale."""
    cells = [Cell(n_records=n, scale=s) for n in B.n_records for s in SCALES]
    return _grid(B, cells, "n_records x scale", runs)


def grid_tie_scale(B: StudyBudget, runs: Runs | None = None, orders=("best=1",),
                   scales=TIE_SCALES, jobs: int = 1) -> list[dict]:
    """The tie rule x the exploration scale (x the arm order, for chapter 03's table).
    With ``jobs`` > 1 and two orders, each order runs in its own process (same rows)."""
    if jobs > 1 and len(orders) > 1:
        parts = Parallel(n_jobs=min(jobs, len(orders)))(
            delayed(grid_tie_scale)(B, None, (o,), scales) for o in orders)
        return [r for part in parts for r in part]
    cells = [Cell(tie=t, scale=s, order=o) for o in orders for t in TIE_RULES for s in scales]
    return _grid(B, cells, "tie x scale", runs)


def grid_gap_bound(B: StudyBudget, runs: Runs | None = None) -> list[dict]:
    """The gap E[r|do(1)] - E[r|do(0)] x the bound (eq. (3) or eq. (4))."""
    cells = [Cell(gap=g, bound=b) for g in GAPS for b in BOUNDS]
    return _grid(B, cells, "gap x bound", runs)


def tie_rules(B: StudyBudget, scale: float = 144.0) -> dict[str, dict]:
    """Algorithm 1 on Example 1 with each tie rule, and plain UCB: mean regret at T and the ratio.

    The one experiment behind chapter 03's and the errata chapter's statements on ties.
    :returns: ``{tie: row}`` for each rule (rows as :func:`run_cell`), plus ``"plain UCB"``
        with its ``regret`` and the same seeds.
    """
    runs = Runs(range(B.seeds), B.horizon)
    out = {t: run_cell(Cell(tie=t, scale=scale), B, runs) for t in TIE_RULES}
    out["plain UCB"] = {"regret_ucb": out["mean"]["regret_ucb"], "n": B.seeds, "horizon": B.horizon}
    return out
