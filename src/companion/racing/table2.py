"""The Table 2 analogue (Sec. 4): what the data say of each basis policy, and the truth.

For every basis policy mu_k (:mod:`companion.racing.basis`) the table sets side by side: the
share P(mu_k) of expert records in its cluster and their mean return E[V | mu_k] (from
the data); the causal bounds [l_k, h_k] of Theorem 1 (:mod:`companion.bounds`) from those
same records; and the true value E[V | do(mu_k)], simulated with U ~ P(U), in two
readings: of the *clone* mu_k, which is what the bandit deploys, and of the *expert*
pi_e*(., ., U = u_k) run without its context (u_k the arm's majority context), which is
how the paper evaluates Table 2 (the sentence before it). The bounds are derived for the
policies that generated the records, the experts' behaviours; a clone is covered only as
far as it copies its expert.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from joblib import Parallel, delayed

from companion.pipeline import artifacts, profiles
from companion.racing import experts
from companion.racing.basis import BUDGETS, Basis, BasisBudget, basis_params, load_basis
from companion.bounds import causal_bounds, empirical_summary
from companion.racing.env import ENV_ID
from companion.racing.rollout import simulate


def context_agreement(labels: np.ndarray, config: profiles.Config, **kw) -> tuple[float, np.ndarray, np.ndarray]:
    """DIAGNOSTIC ONLY (reads the hidden U): how well the clusters match the contexts.

    :returns: adjusted Rand index of ``labels`` vs U; per arm, the share of its records
        whose U is the arm's majority U; per arm, that majority U.
    """
    from sklearn.metrics import adjusted_rand_score

    hidden = experts.load_hidden_contexts(config, **kw)
    k = int(labels.max()) + 1
    majority = np.array([np.bincount(hidden[labels == j], minlength=2).argmax() for j in range(k)])
    purity = np.array([np.mean(hidden[labels == j] == majority[j]) for j in range(k)])
    return float(adjusted_rand_score(hidden, labels)), purity, majority


@dataclass(frozen=True)
class Table2:
    """The paper's Table 2 for our basis policies (arrays indexed by arm k)."""

    p: np.ndarray
    """P(mu_k): share of expert records in cluster k"""
    empirical_mean: np.ndarray
    """E[V | mu_k], from the expert data"""
    true_value: np.ndarray
    """E[V | do(mu_k)]: mean return of mu_k over fresh episodes with U ~ P(U)"""
    true_value_se: np.ndarray
    expert_value: np.ndarray
    """E[V | do(pi_e*(U = u_k))]: the expert of the arm's majority context run with U ~ P(U)
    (the paper's reading of Table 2)"""
    expert_value_se: np.ndarray
    lower: np.ndarray
    """l_k, Theorem 1 eq. (4) (= eq. (3)'s lower bound)"""
    upper: np.ndarray
    """h_k, eq. (4): E[V] for every arm"""
    lower3: np.ndarray
    upper3: np.ndarray
    """h_k by eq. (3), the bound that needs no assumption"""
    value_by_context: np.ndarray
    """(K, 2) diagnostic: mean return of mu_k in the episodes with U = 0 and U = 1"""
    ari: float
    context_agreement: np.ndarray
    """per arm, the share of its records with the arm's majority hidden U (diagnostic)"""
    majority_context: np.ndarray
    best_arm: int
    """argmax_k E[V | do(mu_k)]"""
    gamma: float
    v_min: float
    v_max: float
    profile: str
    n_expert_episodes: int
    n_eval_episodes: int

    def to_json(self) -> dict:
        arms = [{"p": self.p[k], "empirical_mean": self.empirical_mean[k], "true_value": self.true_value[k],
                 "true_value_se": self.true_value_se[k], "expert_value": self.expert_value[k],
                 "expert_value_se": self.expert_value_se[k], "lower": self.lower[k], "upper": self.upper[k],
                 "lower_eq3": self.lower3[k], "upper_eq3": self.upper3[k],
                 "context_agreement": self.context_agreement[k]} for k in range(len(self.p))]
        return {"profile": self.profile, "gamma": self.gamma, "v_min": self.v_min, "v_max": self.v_max,
                "n_expert_episodes": self.n_expert_episodes, "n_eval_episodes": self.n_eval_episodes,
                "ari": self.ari, "best_arm": self.best_arm,
                "arms": [{k: float(v) for k, v in a.items()} for a in arms]}


def _build_table(config: profiles.Config, b: Basis, bb: BasisBudget, env_id: str, kw: dict):
    profile, progress = config.profile, config.progress

    def build(folder: Path) -> None:
        k = b.k
        p, mean = empirical_summary(b.labels, b.returns, k)
        lower, upper = causal_bounds(b.labels, b.returns, b.v_min, b.v_max, k, expert_optimal=True)
        lower3, upper3 = causal_bounds(b.labels, b.returns, b.v_min, b.v_max, k, expert_optimal=False)
        ari, purity, majority = context_agreement(b.labels, config, **kw)
        models = experts.load_experts(config, budget=kw["budget"], env_id=env_id)
        # do(mu_k), U ~ P(U); then the paper's reading: the expert of the arm's majority
        # context, run without its context. Each run has its own seeds: side by side in
        # ``jobs`` processes they give what they give one after the other.
        calls = [(pol, bb.seed + 1000 + j) for j, pol in enumerate(b.policies)] + \
                [(models[int(u)].policy, bb.seed + 3000 + j) for j, u in enumerate(majority)]
        n_jobs = config.jobs
        if n_jobs > 1:
            done = Parallel(n_jobs=min(n_jobs, len(calls)))(
                delayed(_simulate)(pol, env_id, bb.n_eval_episodes, seed) for pol, seed in calls)
        else:
            done = [_simulate(pol, env_id, bb.n_eval_episodes, seed, progress) for pol, seed in calls]
        runs, expert_runs = done[:k], done[k:]
        by_u = [[r.returns[r.contexts == u].mean() if np.any(r.contexts == u) else np.nan for u in (0, 1)]
                for r in runs]
        true = np.array([r.returns.mean() for r in runs])
        se = np.array([r.returns.std(ddof=1) / np.sqrt(len(r.returns)) for r in runs])
        expert_value = np.array([r.returns.mean() for r in expert_runs])
        expert_se = np.array([r.returns.std(ddof=1) / np.sqrt(len(r.returns)) for r in expert_runs])
        np.savez(folder / "table2.npz", p=p, empirical_mean=mean, true_value=true, true_value_se=se,
                 expert_value=expert_value, expert_value_se=expert_se, lower=lower, upper=upper, lower3=lower3, upper3=upper3, value_by_context=np.array(by_u),
                 ari=ari, context_agreement=purity, majority_context=majority, best_arm=int(np.argmax(true)),
                 gamma=b.gamma, v_min=b.v_min, v_max=b.v_max, profile=profile,
                 n_expert_episodes=len(b.labels), n_eval_episodes=bb.n_eval_episodes)
    return build


def _simulate(policy, env_id: str, n: int, seed: int, progress: bool = False):
    torch.set_num_threads(1)   # one torch thread in every process, as in the serial run
    return simulate(policy, env_id, n, seed=seed, progress=progress)


def _load_table(folder: Path) -> Table2:
    with np.load(folder / "table2.npz") as z:
        vals = {f: z[f] for f in Table2.__dataclass_fields__}
    scalars = {"ari": float, "best_arm": int, "gamma": float, "v_min": float, "v_max": float, "profile": str,
               "n_expert_episodes": int, "n_eval_episodes": int}
    return Table2(**{f: (scalars[f](v) if f in scalars else v) for f, v in vals.items()})


def table2(config: profiles.Config, *, expert_budget=None, budget: BasisBudget | None = None,
           env_id: str = ENV_ID) -> Table2:
    """The Table 2 analogue (cached): P(mu_k), E[V|mu_k], E[V|do(mu_k)] +- SE, l_k, h_k."""
    name = config.profile
    eb = expert_budget or config.budget(experts.BUDGETS)
    bb = budget or config.budget(BUDGETS)
    b = load_basis(config, expert_budget=eb, budget=bb, env_id=env_id)
    params = {"basis": basis_params(eb, bb, env_id), "profile": name, "code": artifacts.code_key(__name__)}
    kw = {"budget": eb, "env_id": env_id}
    return artifacts.cached("table2", params, _build_table(config, b, bb, env_id, kw), _load_table,
                            verbose=False)
