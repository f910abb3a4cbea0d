"""Basis policies mu_k from the expert dataset, and the Table 2 analogue (Sec. 3.1, Sec. 4).

The learner receives tau_D without U. It (1) describes each trajectory by a feature
vector, (2) picks the number of clusters K with PCA, (3) clusters the trajectories with
K-means, which gives each record its basis-policy index m_i, and (4) clones one policy
mu_k per cluster, plus one on all the data (direct imitation, pi_DI). Theorem 1 then
bounds E[V | do(mu_k)] from {m_i, V_i} alone; :func:`table2` sets those bounds beside the
simulated truth, as the paper's Table 2 does.

Feature vector of a trajectory (:func:`trajectory_features`): for each observation
entry its mean, standard deviation and 10/50/90 % quantiles over the episode, and the
log of the episode length. Arms are ordered by cluster size, largest first, so arm 0
is the cluster the expert used most: with P(U = 0) = 0.7 the straight-track-like one,
the paper's mu_0 -- an order read off the data, never off U.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.policies import ActorCriticPolicy

from . import artifacts, experts, profiles
from .bounds import causal_bounds, invert_lower_bounds
from .experts import ENV_ID, POLICY_KWARGS, ExpertDataset, policy_probs, simulate


@dataclass(frozen=True)
class BasisBudget:
    """What the basis-policy stage and the table spend under one profile."""

    bc_epochs: int
    """passes of behaviour cloning over a cluster's training steps"""
    track_episodes: int
    """episodes per track when each policy is driven on each track (a diagnostic)"""
    n_eval_episodes: int
    """episodes with U ~ P(U) that estimate E[V | do(mu_k)] (the paper's simulation)"""
    seed: int = 0
    """seed of K-means, of the train/held-out split, of cloning and of the evaluations"""
    held_out: float = 0.2
    """share of each cluster's episodes kept out of cloning to measure action accuracy"""

    def __post_init__(self):
        for name in ("bc_epochs", "track_episodes", "n_eval_episodes"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name}={getattr(self, name)} must be >= 1")
        if not 0.0 <= self.held_out < 1.0:
            raise ValueError(f"held_out={self.held_out} must be in [0, 1)")


BUDGETS = {"ci": BasisBudget(bc_epochs=100, track_episodes=200, n_eval_episodes=400),
           "full": BasisBudget(bc_epochs=30, track_episodes=200, n_eval_episodes=2000)}
"""ci clones from 120 expert episodes, full from 300: ci's 100 passes give its smaller
clusters about as many gradient steps as full's 30 (with 30, ci's curved-track clone
finished 86% of its track against its expert's 96%)."""
VARIANCE_KEPT = 0.9
"""PCA keeps the leading components that together explain this share of the variance"""
K_RANGE = tuple(range(2, 7))
"""the numbers of clusters K that the rule compares"""


# ---------------------------------------------------------------- clustering (Sec. 3.1)
def trajectory_features(data: ExpertDataset) -> tuple[np.ndarray, list[str]]:
    """One row per trajectory: per observation entry its mean, std, 10/50/90 % quantiles,
    then log(episode length)."""
    d = data.observations[0].shape[1]
    rows = []
    for o in data.observations:
        q = np.quantile(o, [0.1, 0.5, 0.9], axis=0)
        rows.append(np.concatenate([o.mean(0), o.std(0), *q, [np.log(len(o))]]))
    names = [f"{s}[{j}]" for s in ("mean", "std", "q10", "q50", "q90") for j in range(d)] + ["log length"]
    return np.array(rows), names


def n_components(explained: np.ndarray, kept: float = VARIANCE_KEPT) -> int:
    """The fewest leading principal components whose explained variances sum to ``kept``."""
    ev = np.asarray(explained, dtype=float)
    if ev.ndim != 1 or ev.size == 0 or np.any(ev < 0):
        raise ValueError(f"explained must be a non-empty 1-D array of variances, got {ev}")
    if not 0.0 < kept <= 1.0:
        raise ValueError(f"kept={kept} must be in (0, 1]")
    return int(min(np.searchsorted(np.cumsum(ev) / ev.sum(), kept - 1e-12) + 1, ev.size))


def choose_k(silhouette: dict[int, float]) -> int:
    """K with the largest mean silhouette of K-means (the smaller K on a tie)."""
    if not silhouette:
        raise ValueError("choose_k needs the silhouette of at least one K")
    return min(silhouette, key=lambda k: (-silhouette[k], k))


def top_loadings(data: ExpertDataset, component: int, n: int = 6, seed: int = 0) -> list[tuple[str, float]]:
    """The ``n`` features that weigh most in principal component ``component`` (0-based)."""
    from sklearn.decomposition import PCA
    from sklearn.preprocessing import StandardScaler

    x, names = trajectory_features(data)
    w = PCA(random_state=seed).fit(StandardScaler().fit_transform(x)).components_[component]
    return [(names[i], float(w[i])) for i in np.argsort(-np.abs(w))[:n]]


def eigengap_k(explained: np.ndarray, max_components: int = 10) -> int:
    """The eigengap heuristic, shown beside our rule: K = d + 1, d the number of leading
    components before the largest ratio of consecutive explained variances."""
    ev = np.asarray(explained, dtype=float)[:max_components]
    if ev.size < 2 or np.any(ev <= 0):
        raise ValueError(f"need >= 2 positive explained variances, got {ev}")
    return int(np.argmax(ev[:-1] / ev[1:])) + 2


@dataclass(frozen=True)
class Clustering:
    labels: np.ndarray
    """m_i: the arm of each record, arms ordered by cluster size (largest first)"""
    k: int
    explained: np.ndarray
    """explained-variance ratio of each principal component of the standardised features"""
    n_components: int
    """components kept (:data:`VARIANCE_KEPT` of the variance): the space K-means works in"""
    scores: np.ndarray
    """each record's first two principal-component scores (for the scatter plot)"""
    silhouette: dict[int, float]
    """mean silhouette of K-means for each K in :data:`K_RANGE`, in the kept components"""


def cluster_trajectories(data: ExpertDataset, seed: int = 0) -> Clustering:
    """The basis-policy index m_i of every record (Sec. 3.1, Sec. 4).

    Standardise the features; PCA, keeping the components that explain
    ``VARIANCE_KEPT`` of the variance; K-means (scikit-learn, n_init=10, seeded) in that
    space for every K in ``K_RANGE``; K = the one with the largest mean silhouette
    (:func:`choose_k`). Arms are then numbered by cluster size, largest first.
    """
    from sklearn.cluster import KMeans
    from sklearn.decomposition import PCA
    from sklearn.metrics import silhouette_score
    from sklearn.preprocessing import StandardScaler

    x = StandardScaler().fit_transform(trajectory_features(data)[0])
    pca = PCA(random_state=seed).fit(x)
    d = n_components(pca.explained_variance_ratio_)
    z = pca.transform(x)
    fits = {j: KMeans(j, n_init=10, random_state=seed).fit(z[:, :d]) for j in K_RANGE}
    silhouette = {j: float(silhouette_score(z[:, :d], f.labels_)) for j, f in fits.items()}
    k = choose_k(silhouette)
    raw = fits[k].labels_
    order = sorted(range(k), key=lambda c: (-np.sum(raw == c), c))   # largest cluster first
    labels = np.argsort(order)[raw]
    return Clustering(labels, k, pca.explained_variance_ratio_, d, z[:, :2], silhouette)


# ---------------------------------------------------------------- behaviour cloning
def returns_to_go(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """G_t = sum_{t' >= t} gamma^(t'-t) r_t' (the critic's target)."""
    g, out = 0.0, np.zeros(len(rewards))
    for t in range(len(rewards) - 1, -1, -1):
        g = rewards[t] + gamma * g
        out[t] = g
    return out


def new_policy(env_id: str = ENV_ID, seed: int = 0) -> ActorCriticPolicy:
    """An untrained SB3 actor-critic with the experts' architecture (``POLICY_KWARGS``)."""
    torch.manual_seed(seed)
    env = gym.make(env_id)
    return ActorCriticPolicy(env.observation_space, env.action_space, lambda _: 1e-3, **POLICY_KWARGS)


def behaviour_clone(data: ExpertDataset, episodes: np.ndarray, epochs: int, seed: int,
                    env_id: str = ENV_ID, held_out: float = 0.2, vf_coef: float = 0.5) -> tuple:
    """Clone the actions of ``episodes`` of tau_D into an SB3 ActorCriticPolicy.

    Loss: cross-entropy of the recorded actions plus ``vf_coef`` times the squared error
    of the critic against the discounted returns-to-go, so that PPO later starts from a
    warm critic. A share ``held_out`` of the episodes is kept out to measure accuracy.
    :returns: (policy, held-out action accuracy, training action accuracy).
    """
    if len(episodes) == 0:
        raise ValueError("behaviour_clone got no episodes to clone")
    torch.set_num_threads(1)
    rng = np.random.default_rng(seed)
    episodes = rng.permutation(np.asarray(episodes))
    n_test = int(round(held_out * len(episodes))) if len(episodes) > 1 else 0
    test, train = episodes[:n_test], episodes[n_test:]

    def steps(ids):
        obs = torch.as_tensor(np.concatenate([data.observations[i] for i in ids]))
        act = torch.as_tensor(np.concatenate([data.actions[i] for i in ids]))
        g = np.concatenate([returns_to_go(data.rewards[i], data.gamma) for i in ids])
        return obs, act, torch.as_tensor(g, dtype=torch.float32)

    policy, (obs, act, g) = new_policy(env_id, seed), steps(train)
    opt = torch.optim.Adam(policy.parameters(), lr=1e-3)
    gen = torch.Generator().manual_seed(seed)
    for _ in range(epochs):
        for b in torch.randperm(len(act), generator=gen).split(256):
            values, log_prob, _ = policy.evaluate_actions(obs[b], act[b])
            loss = -log_prob.mean() + vf_coef * torch.mean((values.flatten() - g[b]) ** 2)
            opt.zero_grad()
            loss.backward()
            opt.step()
    policy.set_training_mode(False)

    def accuracy(o, a) -> float:
        return float(np.mean(policy_probs(policy)(o.numpy()).argmax(1) == a.numpy())) if len(a) else float("nan")
    return policy, (accuracy(*steps(test)[:2]) if n_test else float("nan")), accuracy(obs, act)


# ---------------------------------------------------------------- the cached basis stage
def return_range(env_id: str = ENV_ID) -> tuple[float, float]:
    """(V_l, V_u) from the reward rules alone: every one of T steps a contact gives
    V_l = R_CONTACT (1 - gamma^T) / (1 - gamma); every reward but the terminal R_FINISH is
    negative, so V <= V_u = R_FINISH. Valid for any policy (Theorem 1 needs R_V in [V_l, V_u])."""
    env, gamma = experts._env_module(env_id), experts.env_gamma(env_id)
    worst = min(env.R_CONTACT, env.R_STEP, 0.0)
    return float(worst * (1 - gamma ** env.MAX_STEPS) / (1 - gamma)), float(max(env.R_FINISH, 0.0))


@dataclass(frozen=True)
class Basis:
    """The basis policies mu_k (arm k = ``policies[k]``), pi_DI and what made them."""

    policies: list[ActorCriticPolicy]
    direct_imitation: ActorCriticPolicy
    labels: np.ndarray
    """m_i of every expert record (cluster index = arm)"""
    returns: np.ndarray
    """V_i of every expert record"""
    gamma: float
    v_min: float
    """V_l (see :func:`return_range`)"""
    v_max: float
    """V_u"""
    clustering: Clustering
    accuracy: dict[str, list[float]]
    """policy name -> [held-out, training] action accuracy of its clone"""
    track_returns: dict[str, list[list[float]]]
    """policy name -> per track u: [mean V, finish rate] (diagnostic: forced U)"""
    policy_kwargs: dict = field(default_factory=lambda: dict(POLICY_KWARGS))

    @property
    def k(self) -> int:
        return self.clustering.k


def _names(k: int) -> list[str]:
    return [f"mu_{j}" for j in range(k)] + ["pi_DI"]


def _basis_params(eb, bb: BasisBudget, env_id: str) -> dict:
    return {"dataset": experts._dataset_params(eb, env_id), "basis": asdict(bb), "policy": POLICY_KWARGS,
            "code": experts.code_hash(trajectory_features, n_components, choose_k, cluster_trajectories, returns_to_go,
                                      new_policy, behaviour_clone, experts.track_returns, _build_basis)}


def _build_basis(eb, bb: BasisBudget, env_id: str, progress: bool):
    def build(folder: Path) -> None:
        data = experts.load_dataset(budget=eb, env_id=env_id, progress=progress)
        c = cluster_trajectories(data, bb.seed)
        groups = [np.flatnonzero(c.labels == j) for j in range(c.k)] + [np.arange(len(data))]
        report = {"k": c.k, "n_components": c.n_components, "silhouette": c.silhouette, "accuracy": {},
                  "track_returns": {}}
        drivers = {}
        for j, (name, ids) in enumerate(zip(_names(c.k), groups)):
            policy, acc_test, acc_train = behaviour_clone(data, ids, bb.bc_epochs, bb.seed + j, env_id, bb.held_out)
            torch.save(policy.state_dict(), folder / f"{name}.pt")
            report["accuracy"][name], drivers[name] = [acc_test, acc_train], policy
        # diagnostic: every clone and every expert driven on each track (U forced)
        drivers |= {f"expert_{u}": m for u, m in experts.load_experts(budget=eb, env_id=env_id).items()}
        report["track_returns"] = experts.track_returns(drivers, bb.track_episodes, bb.seed + 50, env_id)
        np.savez(folder / "clustering.npz", labels=c.labels, explained=c.explained, scores=c.scores,
                 returns=data.returns, gamma=data.gamma)
        (folder / "report.json").write_text(json.dumps(report, indent=1))
    return build


def _load_basis(env_id: str):
    def load(folder: Path) -> Basis:
        rep = json.loads((folder / "report.json").read_text())
        with np.load(folder / "clustering.npz") as z:
            c = Clustering(z["labels"], rep["k"], z["explained"], rep["n_components"], z["scores"],
                           {int(j): s for j, s in rep["silhouette"].items()})
            returns, gamma = z["returns"], float(z["gamma"])
        pols = []
        for name in _names(c.k):
            p = new_policy(env_id)
            p.load_state_dict(torch.load(folder / f"{name}.pt", weights_only=True))
            p.set_training_mode(False)
            pols.append(p)
        return Basis(pols[:-1], pols[-1], c.labels, returns, gamma, *return_range(env_id), c,
                     rep["accuracy"], rep["track_returns"])
    return load


def load_basis(profile: str | None = None, *, expert_budget=None, budget: BasisBudget | None = None,
               env_id: str = ENV_ID, progress: bool = False) -> Basis:
    """The cached :class:`Basis`; builds the experts and the dataset first if needed."""
    eb = expert_budget or profiles.select(experts.BUDGETS, profile)
    bb = budget or profiles.select(BUDGETS, profile)
    experts._ensure_registered(env_id)
    return artifacts.cached("basis", _basis_params(eb, bb, env_id), _build_basis(eb, bb, env_id, progress),
                            _load_basis(env_id), verbose=False)


# ---------------------------------------------------------------- Table 2
def context_agreement(labels: np.ndarray, profile: str | None = None, **kw) -> tuple[float, np.ndarray, np.ndarray]:
    """DIAGNOSTIC ONLY (reads the hidden U): how well the clusters match the contexts.

    :returns: adjusted Rand index of ``labels`` vs U; per arm, the share of its records
        whose U is the arm's majority U; per arm, that majority U.
    """
    from sklearn.metrics import adjusted_rand_score

    hidden = experts.load_hidden_contexts(profile, **kw)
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
    lower: np.ndarray
    """l_k, Theorem 1 eq. (3) (= eq. (2)'s lower bound)"""
    upper: np.ndarray
    """h_k, eq. (3): E[V] for every arm"""
    lower2: np.ndarray
    upper2: np.ndarray
    """h_k by eq. (2)"""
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
                 "true_value_se": self.true_value_se[k], "lower": self.lower[k], "upper": self.upper[k],
                 "lower_eq2": self.lower2[k], "upper_eq2": self.upper2[k],
                 "context_agreement": self.context_agreement[k]} for k in range(len(self.p))]
        return {"profile": self.profile, "gamma": self.gamma, "v_min": self.v_min, "v_max": self.v_max,
                "n_expert_episodes": self.n_expert_episodes, "n_eval_episodes": self.n_eval_episodes,
                "ari": self.ari, "best_arm": self.best_arm,
                "arms": [{k: float(v) for k, v in a.items()} for a in arms]}


def _build_table(b: Basis, bb: BasisBudget, profile: str, env_id: str, kw: dict, progress: bool):
    def build(folder: Path) -> None:
        from .bounds import empirical_summary

        k = b.k
        p, mean = empirical_summary(b.labels, b.returns, k)
        lower, upper = causal_bounds(b.labels, b.returns, b.v_min, b.v_max, k, expert_optimal=True)
        lower2, upper2 = causal_bounds(b.labels, b.returns, b.v_min, b.v_max, k, expert_optimal=False)
        runs = [simulate(policy_probs(pol), env_id, bb.n_eval_episodes, seed=bb.seed + 1000 + j,
                         progress=progress) for j, pol in enumerate(b.policies)]   # do(mu_k): U ~ P(U)
        by_u = [[r.returns[r.contexts == u].mean() if np.any(r.contexts == u) else np.nan for u in (0, 1)]
                for r in runs]
        ari, purity, majority = context_agreement(b.labels, **kw)
        true = np.array([r.returns.mean() for r in runs])
        se = np.array([r.returns.std(ddof=1) / np.sqrt(len(r.returns)) for r in runs])
        np.savez(folder / "table2.npz", p=p, empirical_mean=mean, true_value=true, true_value_se=se,
                 lower=lower, upper=upper, lower2=lower2, upper2=upper2, value_by_context=np.array(by_u),
                 ari=ari, context_agreement=purity, majority_context=majority, best_arm=int(np.argmax(true)),
                 gamma=b.gamma, v_min=b.v_min, v_max=b.v_max, profile=profile,
                 n_expert_episodes=len(b.labels), n_eval_episodes=bb.n_eval_episodes)
    return build


def _load_table(folder: Path) -> Table2:
    with np.load(folder / "table2.npz") as z:
        vals = {f: z[f] for f in Table2.__dataclass_fields__}
    scalars = {"ari": float, "best_arm": int, "gamma": float, "v_min": float, "v_max": float, "profile": str,
               "n_expert_episodes": int, "n_eval_episodes": int}
    return Table2(**{f: (scalars[f](v) if f in scalars else v) for f, v in vals.items()})


def table2(profile: str | None = None, *, expert_budget=None, budget: BasisBudget | None = None,
           env_id: str = ENV_ID, progress: bool = False) -> Table2:
    """The Table 2 analogue (cached): P(mu_k), E[V|mu_k], E[V|do(mu_k)] +- SE, l_k, h_k."""
    name = profiles.current(profile)
    eb = expert_budget or profiles.select(experts.BUDGETS, name)
    bb = budget or profiles.select(BUDGETS, name)
    b = load_basis(expert_budget=eb, budget=bb, env_id=env_id, progress=progress)
    params = {"basis": _basis_params(eb, bb, env_id), "profile": name, "code": experts.code_hash(_build_table)}
    kw = {"budget": eb, "env_id": env_id}
    return artifacts.cached("table2", params, _build_table(b, bb, name, env_id, kw, progress), _load_table,
                            verbose=False)


# ---------------------------------------------------------------- figures and the printed table
PAPER_TABLE2 = {"empirical_mean": (0.479, 0.244), "true_value": (-0.10, 0.22), "lower": (-0.89, -2.69),
                "upper": (0.407, 0.407)}
"""The paper's Table 2 as printed (quoted, not computed): rows mu_0, mu_1."""


def plot_explained_variance(axes, c: Clustering, n: int = 10) -> None:
    """Left: explained variance per principal component, the components kept. Right: the
    mean silhouette of K-means against K, and the K chosen."""
    ev = c.explained[:n]
    ax = axes[0]
    ax.bar(np.arange(1, len(ev) + 1), ev, color="0.6", label="explained variance ratio")
    ax.plot(np.arange(1, len(ev) + 1), np.cumsum(ev), "o-", color="tab:blue", ms=3, label="cumulative")
    ax.axhline(VARIANCE_KEPT, color="tab:blue", ls=":", lw=1)
    ax.axvline(c.n_components + 0.5, color="tab:red", ls="--", lw=1, label=f"kept: {c.n_components} components")
    ax.set(xlabel="principal component", ylim=(0, 1.02))
    ax.legend(loc="center right", fontsize=8)
    ks = sorted(c.silhouette)
    axes[1].plot(ks, [c.silhouette[k] for k in ks], "o-", color="black")
    axes[1].plot(c.k, c.silhouette[c.k], "o", ms=10, mfc="none", color="tab:red", label=f"chosen K = {c.k}")
    axes[1].set(xlabel="number of clusters K", ylabel="mean silhouette", xticks=ks)
    axes[1].legend()


def plot_clusters(ax, c: Clustering, hidden: np.ndarray | None = None) -> None:
    """Records in the plane of the first two principal components, coloured by cluster
    (arm); ``hidden`` (diagnostic only) marks each record's true U by its marker."""
    for j in range(c.k):
        for u, marker in ((0, "o"), (1, "x")) if hidden is not None else ((None, "o"),):
            sel = (c.labels == j) if u is None else (c.labels == j) & (hidden == u)
            if not sel.any():
                continue
            lab = f"cluster {j} (mu_{j})" + ("" if u is None else f", U={u}")
            ax.scatter(*c.scores[sel].T, s=14, marker=marker, color=f"C{j}", alpha=0.7, label=lab,
                       facecolors="none" if marker == "o" else None)
    ax.set_xlabel("PC 1")
    ax.set_ylabel("PC 2")
    ax.legend(fontsize=8)


def plot_table2(ax, t: Table2) -> None:
    """Per arm: the interval [l_k, h_k] of eq. (2) (thin) and of eq. (3) (thick), the observed
    mean E[V|mu_k] (open circle) and the simulated E[V|do(mu_k)] +- 2 SE (red)."""
    for k in range(len(t.p)):
        first = k == 0
        ax.plot([k - 0.15] * 2, [t.lower2[k], t.upper2[k]], color="0.6", lw=2,
                label="$[l_k, h_k]$, eq. (2)" if first else None)
        ax.plot([k] * 2, [t.lower[k], t.upper[k]], color="black", lw=5, alpha=0.5,
                label="$[l_k, h_k]$, eq. (3)" if first else None)
        ax.plot(k + 0.15, t.empirical_mean[k], "o", mfc="white", color="tab:blue",
                label="$E[V|\\mu_k]$ (data)" if first else None)
        ax.errorbar(k + 0.15, t.true_value[k], yerr=2 * t.true_value_se[k], fmt="o", color="tab:red",
                    capsize=3, label="$E[V|do(\\mu_k)]$ $\\pm$ 2 SE" if first else None)
    ax.set_xticks(range(len(t.p)), [f"$\\mu_{k}$" for k in range(len(t.p))])
    ax.set_xlim(-0.6, len(t.p) - 0.4)
    ax.set_ylabel("return V")
    ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5))


def table2_frame(t: Table2, paper: bool = True):
    """Our Table 2 as a pandas DataFrame, with the paper's printed rows beside (quoted)."""
    import pandas as pd

    rows = {}
    for k in range(len(t.p)):
        rows[f"mu_{k} (ours)"] = {"P(mu_k)": t.p[k], "E[V|mu_k]": t.empirical_mean[k],
                                  "E[V|do(mu_k)]": t.true_value[k], "SE": t.true_value_se[k],
                                  "l_k": t.lower[k], "h_k eq. (3)": t.upper[k], "h_k eq. (2)": t.upper2[k]}
        if paper and k < 2:
            q = PAPER_TABLE2
            rows[f"mu_{k} (paper, quoted)"] = {"E[V|mu_k]": q["empirical_mean"][k], "E[V|do(mu_k)]": q["true_value"][k],
                                               "l_k": q["lower"][k], "h_k eq. (3)": q["upper"][k]}
    return pd.DataFrame(rows).T.round(3).fillna("")


def clone_report_frame(b: Basis):
    """Held-out action accuracy and return per track (finish rate) of every clone and expert."""
    import pandas as pd

    rows = {}
    for name, per_track in b.track_returns.items():
        test, train = b.accuracy.get(name, [float("nan")] * 2)
        rows[name] = {"held-out accuracy": test, "train accuracy": train,
                      **{f"V, {experts.TRACK_NAMES[u]}": v for u, (v, _) in enumerate(per_track)},
                      **{f"finish, {experts.TRACK_NAMES[u]}": f for u, (_, f) in enumerate(per_track)}}
    return pd.DataFrame(rows).T.round(3).fillna("")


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
    eq. (2) bounds contain the simulated true values (default: :func:`candidate_ranges`)."""
    import pandas as pd

    ranges = candidate_ranges(b, t) if ranges is None else ranges
    rows = {}
    for name, (lo, hi) in ranges.items():
        lower, upper2 = causal_bounds(b.labels, b.returns, lo, hi, b.k, expert_optimal=False)
        rows[name] = {"V_l": lo, "V_u": hi, **{f"l_{k}": lower[k] for k in range(b.k)},
                      **{f"h_{k} eq. (2)": upper2[k] for k in range(b.k)},
                      "bounds hold": bool(np.all((lower <= t.true_value) & (t.true_value <= upper2)))}
    return pd.DataFrame(rows).T.infer_objects().round(3)


# ---------------------------------------------------------------- command line
def run_basis(args) -> int:
    """``python -m companion basis``: cluster tau_D and clone the basis policies."""
    b = load_basis(args.profile, progress=True)
    print(f"K = {b.k} basis policies; cluster sizes {np.bincount(b.labels).tolist()}")
    for name, (test, train) in b.accuracy.items():
        (r0, f0), (r1, f1) = b.track_returns[name]
        print(f"{name:6s} held-out accuracy {test:.3f} (train {train:.3f}); V on track 0: {r0:.3f} "
              f"(finish {f0:.0%}), on track 1: {r1:.3f} (finish {f1:.0%})")
    if args.json:
        Path(args.json).write_text(json.dumps({"k": b.k, "accuracy": b.accuracy, "track_returns": b.track_returns}))
    return 0


def run_table2(args) -> int:
    """``python -m companion table2``: the Table 2 analogue; ``--json PATH`` writes it."""
    t = table2(args.profile, progress=True)
    print("arm   P(mu_k)  E[V|mu_k]  E[V|do(mu_k)]    l_k     h_k (eq. 3)  h_k (eq. 2)")
    for k in range(len(t.p)):
        print(f"mu_{k}  {t.p[k]:7.3f}  {t.empirical_mean[k]:9.3f}  {t.true_value[k]:7.3f} +- {t.true_value_se[k]:.3f}"
              f"  {t.lower[k]:7.3f}  {t.upper[k]:7.3f}  {t.upper2[k]:11.3f}")
    print(f"V_l = {t.v_min:.3f}, V_u = {t.v_max:.3f}, gamma = {t.gamma}; ARI vs hidden U = {t.ari:.3f}")
    if args.json:
        Path(args.json).write_text(json.dumps(t.to_json(), indent=1))
    return 0
