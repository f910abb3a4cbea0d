"""The racing map: the transfer experiment as P(U = 0) varies, the experts fixed.

The paper (Liu et al., 2021, Sec. 4) draws the straight track with P(U = 0) = 0.7. Here
the trained experts stay as they are and everything downstream of them is redone at
each P(U = 0) in :data:`P_GRID`: the expert dataset tau_D (the same episodes where the
context is unchanged: the contexts come from one set of uniforms, thresholded at p), the
clustering and the basis policies mu_k, the Table 2 analogue (P(mu_k), E[V | mu_k],
Theorem 1's bounds, E[V | do(mu_k)]), and Algorithm 1 against plain UCB on frozen arms
(:mod:`companion.racing.replay`) with paired 95% intervals.

The dataset and the basis policies at each P(U = 0) are the stages of :mod:`companion.racing.experts`
and :mod:`companion.racing.basis` with their ``p_straight`` argument, so at the paper's value
(``racing.P_STRAIGHT``) they *are* the book's default stages, and the map's 0.7 column
is the headline setting.

The trap of Table 2: the arm whose records look best, argmax_k E[V | mu_k], is not the
arm that is best when run without its context, argmax_k E[V | do(mu_k)] (the expert's
straight-track records are fast because the expert knew the track was straight).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from companion.pipeline import artifacts, profiles
from companion.racing import basis, experts, env as racing, transfer
from companion.bounds import causal_bounds, empirical_summary
from companion.stats import mean_ci
from companion.racing.replay import replay
from companion.racing.experts import check_p
from companion.racing.rollout import Evaluator

P_GRID = (0.5, 0.6, 0.7, 0.8, 0.9)
"""the values of P(U = 0) on the map"""
ONLINE_P = (0.5, 0.9)
"""the values of P(U = 0) besides the paper's 0.7 where the full online pipeline runs"""
ENV_ID = racing.ENV_ID
TABLE_SEED = 30_000
"""first seed of the forced-context episodes that give E[V | do(mu_k)] on the map"""


@dataclass(frozen=True)
class RaceMapBudget:
    """What the racing map spends per P(U = 0) beyond the stages it shares with the book."""

    table_per_context: int
    """forced-context episodes per track that give each clone's E[V | do(mu_k)]"""
    replay_trials: int
    """paired frozen-arm trials of Algorithm 1 and UCB per P(U = 0): the transfer budget's
    ``sensitivity_trials``, so that the cell at the paper's P(U = 0) is the sensitivity
    study's headline cell, trial for trial"""
    online_trials: int
    """trials of the full online pipeline at each P(U = 0) of :data:`ONLINE_P`"""

    def __post_init__(self):
        for f in ("table_per_context", "replay_trials", "online_trials"):
            if getattr(self, f) < 2:
                raise ValueError(f"RaceMapBudget.{f}={getattr(self, f)} must be >= 2 (an interval needs two)")


BUDGETS = {"ci": RaceMapBudget(table_per_context=200, replay_trials=40, online_trials=4),
           "full": RaceMapBudget(table_per_context=200, replay_trials=200, online_trials=4)}


def is_default(p: float) -> bool:
    """Whether ``p`` is the paper's P(U = 0), whose stages are the book's default ones."""
    return abs(check_p(p) - racing.P_STRAIGHT) < 1e-12


@dataclass(frozen=True)
class RacingAt:
    """A picklable environment factory with P(U = 0) = ``p_straight`` (its repr keys a trial)."""

    p_straight: float

    def __call__(self):
        return racing.make(self.p_straight)


def _budgets(config: profiles.Config):
    return config.budget(experts.BUDGETS), config.budget(basis.BUDGETS), config.budget(transfer.BUDGETS)


def budget(config: profiles.Config) -> RaceMapBudget:
    """The racing map's own budgets for ``config``."""
    return config.budget(BUDGETS)


# ---------------------------------------------------------------- tau_D and the basis at p
def dataset_params(p: float, eb: experts.ExpertBudget) -> dict:
    """The key of tau_D at ``p`` (:func:`companion.racing.experts.dataset_params`)."""
    return experts.dataset_params(eb, ENV_ID, check_p(p))


def load_dataset_at(p: float, config: profiles.Config) -> tuple[experts.ExpertDataset, np.ndarray]:
    """tau_D re-drawn at P(U = 0) = ``p`` and, for diagnostics only, its hidden contexts."""
    eb, _, _ = _budgets(config)
    return (experts.load_dataset(config, budget=eb, p_straight=check_p(p)),
            experts.load_hidden_contexts(config, budget=eb, p_straight=p))


def basis_params(p: float, eb, bb) -> dict:
    """The key of the basis stage at ``p`` (:func:`companion.racing.basis.basis_params`)."""
    return basis.basis_params(eb, bb, ENV_ID, check_p(p))


def load_basis_at(p: float, config: profiles.Config) -> basis.Basis:
    """The basis policies cloned from tau_D at P(U = 0) = ``p`` (cached)."""
    eb, bb, _ = _budgets(config)
    return basis.load_basis(config, expert_budget=eb, budget=bb, p_straight=check_p(p))


# ---------------------------------------------------------------- Table 2 at p
def _by_context(policy, n: int, seed: int) -> np.ndarray:
    """Returns of ``policy`` in ``n`` forced episodes per context, shape (2, n)."""
    return Evaluator((0.5, 0.5), n, racing.GAMMA, seed=seed).returns(policy)


def expert_values(config: profiles.Config) -> np.ndarray:
    """(2, 2): mean return of the expert for context u (row) on track u' (column), U
    forced; the same at every P(U), so computed once (cached)."""
    eb, _, _ = _budgets(config)
    n = budget(config).table_per_context
    params = {"experts": experts.dataset_params(eb, ENV_ID)["experts"], "n": n, "seed": TABLE_SEED,
              "code": artifacts.code_key(__name__)}

    def build(folder: Path) -> None:
        models = experts.load_experts(config, budget=eb)
        np.save(folder / "values.npy", np.array([_by_context(models[u].policy, n, TABLE_SEED).mean(axis=1)
                                                 for u in (0, 1)]))
    return artifacts.cached("racemap-experts", params, build, lambda f: np.load(f / "values.npy"), verbose=False)


def table_at(p: float, config: profiles.Config) -> dict:
    """The Table 2 analogue at P(U = 0) = ``p`` as a JSON-ready dict (cached).

    Arrays per arm k: ``p_arm`` P(mu_k), ``empirical_mean`` E[V | mu_k], ``lower`` l_k,
    ``upper`` h_k of eq. (4) (= E[V] for every arm), ``upper_eq3`` h_k of eq. (3),
    ``value_by_context`` (K, 2) of the clone mu_k with U forced, ``true_value`` its mixed
    value at ``p`` with ``true_value_se`` (stratified), ``majority_context`` and
    ``purity`` (diagnostics that read the hidden U), ``expert_value`` the expert of the
    arm's majority context run without its context. Scalars: ``k``, ``greedy_arm``
    argmax E[V | mu_k], ``best_arm`` argmax E[V | do(mu_k)], ``expert_best_arm`` the same
    in the paper's reading, ``trap`` (the greedy arm is not the best clone) and
    ``expert_trap`` (the same for the experts), ``h`` the common cap.
    """
    p = check_p(p)
    eb, bb, _ = _budgets(config)
    n = budget(config).table_per_context
    params = {"basis": basis_params(p, eb, bb), "p_straight": p, "n": n, "seed": TABLE_SEED,
              "code": artifacts.code_key(__name__)}

    def build(folder: Path) -> None:
        b = load_basis_at(p, config)
        _, hidden = load_dataset_at(p, config)
        share, mean = empirical_summary(b.labels, b.returns, b.k)
        lower, upper = causal_bounds(b.labels, b.returns, b.v_min, b.v_max, b.k, expert_optimal=True)
        _, upper3 = causal_bounds(b.labels, b.returns, b.v_min, b.v_max, b.k, expert_optimal=False)
        w = np.array([p, 1.0 - p])
        runs = [_by_context(pol, n, TABLE_SEED + 1000 * (j + 1)) for j, pol in enumerate(b.policies)]
        by_u = np.array([r.mean(axis=1) for r in runs])
        se = np.array([np.sqrt(np.sum(w ** 2 * r.var(axis=1, ddof=1) / n)) for r in runs])
        majority = np.array([np.bincount(hidden[b.labels == j], minlength=2).argmax() for j in range(b.k)])
        purity = np.array([np.mean(hidden[b.labels == j] == majority[j]) for j in range(b.k)])
        ev = expert_values(config) @ w
        out = {"p_straight": p, "k": b.k, "p_arm": share, "empirical_mean": mean, "lower": lower, "upper": upper,
               "upper_eq3": upper3, "value_by_context": by_u, "true_value": by_u @ w, "true_value_se": se,
               "majority_context": majority, "purity": purity, "expert_value": ev[majority],
               "h": float(upper[0]), "n_eval_per_context": n, "n_records": len(b.labels)}
        out["greedy_arm"], out["best_arm"] = int(np.argmax(mean)), int(np.argmax(out["true_value"]))
        out["expert_best_arm"] = int(np.argmax(out["expert_value"]))
        out["trap"] = out["greedy_arm"] != out["best_arm"]
        out["expert_trap"] = out["greedy_arm"] != out["expert_best_arm"]
        (folder / "table.json").write_text(json.dumps(_jsonable(out), indent=1))

    return artifacts.cached("racemap-table", params, build, lambda f: json.loads((f / "table.json").read_text()),
                            verbose=False)


def _jsonable(d: dict) -> dict:
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v.item() if isinstance(v, np.generic) else v)
            for k, v in d.items()}


# ---------------------------------------------------------------- the bandit on frozen arms at p
def racing_setup_at(p: float, config: profiles.Config, **overrides) -> transfer.Setup:
    """The transfer experiment's :class:`~companion.racing.transfer.Setup` at P(U = 0) = ``p``:
    the basis policies and the eq. (4) bounds of that P(U), the episodes' contexts drawn
    with it. At the paper's value it is ``transfer.racing_setup`` itself (the headline run)."""
    _, _, tb = _budgets(config)
    if is_default(p):
        return transfer.racing_setup(config, **overrides)
    b, t = load_basis_at(p, config), table_at(p, config)
    return transfer.Setup(policies=tuple(pol.state_dict() for pol in b.policies),
                          direct_imitation=b.direct_imitation.state_dict(), policy_kwargs=dict(b.policy_kwargs),
                          lower=tuple(map(float, t["lower"])), upper=tuple(map(float, t["upper"])),
                          gamma=float(b.gamma), episodes=tb.episodes, eval_every=tb.eval_every,
                          eval_per_context=tb.eval_per_context, p_context=(check_p(p), 1.0 - p),
                          make_env=RacingAt(p), env_key=artifacts.env_fingerprint(ENV_ID),
                          **{"seed": config.offset(transfer.SEED), **overrides})


def replay_summary(setup: transfer.Setup, pools: np.ndarray, trials: int) -> dict:
    """Algorithm 1 against plain UCB on frozen arms (``pools`` as ``transfer.starts_and_pools``
    gives them): per-trial worse-arm shares and regrets against the best frozen arm,
    and their paired differences Alg. 1 - UCB."""
    values = pools.mean(axis=2) @ np.asarray(setup.p_context)   # frozen arm k's mixed value
    best = int(np.argmax(values))
    runs = replay(setup, pools, trials)
    share = {m: (r["arms"] != best).mean(axis=1) for m, r in runs.items()}
    regret = {m: (values[best] - r["returns"]).sum(axis=1) for m, r in runs.items()}
    return {"best_arm": best, "values": values, "trials": int(trials), "episodes": setup.episodes,
            "share": share, "regret": regret,
            "share_diff": share["causal_ucb"] - share["ucb"], "regret_diff": regret["causal_ucb"] - regret["ucb"]}


def replay_at(p: float, config: profiles.Config) -> dict:
    """:func:`replay_summary` on the frozen basis policies of P(U = 0) = ``p`` (cached)."""
    _, _, tb = _budgets(config)
    setup, trials = racing_setup_at(p, config), budget(config).replay_trials
    params = {"setup": setup.params(), "pool_per_context": tb.pool_per_context, "trials": trials,
              "code": artifacts.code_key(__name__)}

    def build(folder: Path) -> None:
        pools = transfer.starts_and_pools(setup, tb.pool_per_context)["pools"]
        r = replay_summary(setup, pools, trials)
        flat = {k: v for k, v in r.items() if not isinstance(v, dict)}
        flat |= {f"{k}/{m}": v for k in ("share", "regret") for m, v in r[k].items()}
        np.savez(folder / "replay.npz", **flat)

    def load(folder: Path) -> dict:
        with np.load(folder / "replay.npz") as z:
            out: dict = {}
            for k in z.files:
                v = z[k].item() if z[k].ndim == 0 else z[k]
                if "/" in k:
                    out.setdefault(k.split("/")[0], {})[k.split("/")[1]] = v
                else:
                    out[k] = v
        return out

    return artifacts.cached("racemap-replay", params, build, load, verbose=False)


def online(setup: transfer.Setup, pool_per_context: int, trials: int, config: profiles.Config) -> dict:
    """The full online pipeline (PPO fine-tuning on line 6) of ``setup``: the transfer
    trials of :func:`companion.racing.transfer.run_trials` (cached one per trial) and, per trial,
    the worse-arm share of Algorithm 1 less that of plain UCB (the best arm: the best
    basis policy at the start) and the final evaluation of each method."""
    ref = transfer.starts_and_pools(setup, pool_per_context)
    best = int(np.argmax(ref["basis_values"]))
    runs = transfer.run_trials(setup, trials, config)
    share = {m: np.array([(r[m]["arms"] != best).mean() for r in runs]) for m in ("causal_ucb", "ucb")}
    final = {m: np.array([float(r[m]["evals"][-1]) for r in runs]) for m in setup.methods}
    return {"best_arm": best, "basis_values": ref["basis_values"], "share": share, "final": final,
            "share_diff": share["causal_ucb"] - share["ucb"], "trials": len(runs)}


def online_at(p: float, config: profiles.Config, trials: int | None = None) -> dict:
    """:func:`online` at P(U = 0) = ``p`` with ``trials`` trials (default: the map's
    ``online_trials``); at the paper's value, with the headline's trials, it is the headline run."""
    _, _, tb = _budgets(config)
    n = budget(config).online_trials if trials is None else int(trials)
    return online(racing_setup_at(p, config), tb.pool_per_context, n, config)


# ---------------------------------------------------------------- the map
MEASURES = {"worse_share": ("share_diff", "share of episodes on a worse arm, Alg. 1 - UCB"),
            "regret": ("regret_diff", "regret against the best frozen arm, Alg. 1 - UCB")}
"""measure -> (key in :func:`replay_at`, meaning); a negative estimate is a gain of Alg. 1"""
TABLE_FIELDS = ("k", "h", "greedy_arm", "best_arm", "expert_best_arm", "trap", "expert_trap", "p_arm",
                "empirical_mean", "lower", "upper", "upper_eq3", "true_value", "true_value_se",
                "expert_value", "majority_context", "purity")


def racing_map(config: profiles.Config, p_grid=P_GRID) -> list[dict]:
    """The racing cells of the study's JSON: per P(U = 0) and measure, the paired
    difference Alg. 1 - UCB on frozen arms (``estimate`` with its 95% t interval ``lo``,
    ``hi`` over ``n`` trials) beside that P(U)'s Table 2 numbers."""
    expert_values(config)   # shared by every P(U): built once, before the processes start
    artifacts.prebuild([(replay_at, (p, config)) for p in p_grid], config.jobs)
    cells = []
    for p in p_grid:
        t, r = table_at(p, config), replay_at(p, config)
        for measure, (key, meaning) in MEASURES.items():
            m, lo, hi = mean_ci(r[key])
            cells.append({"p_context": float(p), "measure": measure, "meaning": meaning, "estimate": m,
                          "lo": lo, "hi": hi, "n": int(r["trials"]), "episodes": int(r["episodes"]),
                          "replay_best_arm": r["best_arm"], **{f: t[f] for f in TABLE_FIELDS}})
    return cells
