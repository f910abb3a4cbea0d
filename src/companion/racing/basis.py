"""Basis policies mu_k from the expert dataset (Sec. 3.1, Sec. 4).

The learner receives tau_D without U. It (1) describes each trajectory by a feature
vector, (2) picks the number of clusters K with PCA, (3) clusters the trajectories with
K-means, which gives each record its basis-policy index m_i, and (4) clones one policy
mu_k per cluster, plus one on all the data (direct imitation, pi_DI). Theorem 1 then
bounds E[V | do(mu_k)] from {m_i, V_i} alone; :func:`companion.racing.table2.table2` sets those
bounds beside the simulated truth, as the paper's Table 2 does.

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

from companion.pipeline import artifacts, profiles
from companion.racing import experts
from companion.racing.experts import POLICY_KWARGS, ExpertDataset
from companion.racing.env import ENV_ID, P_STRAIGHT
from companion.racing.rollout import action_probs, return_range as task_return_range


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


# ci clones from 120 expert episodes, full from 300: ci takes more passes (100 against 30),
# so that both get a similar number of gradient steps (about 12,000 and 9,000 episode passes)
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


SILHOUETTE_TOL = 0.02
"""mean silhouettes this close to the largest count as a tie, which the smaller K wins"""


def choose_k(silhouette: dict[int, float], tol: float = SILHOUETTE_TOL) -> int:
    """The smallest K whose mean silhouette of K-means is within ``tol`` of the largest.

    Silhouettes a hundredth apart do not tell two clusterings apart (another pipeline
    seed can swap them), so the simpler one wins: fewer basis policies, fewer arms."""
    if not silhouette:
        raise ValueError("choose_k needs the silhouette of at least one K")
    best = max(silhouette.values())
    return min(k for k, s in silhouette.items() if s >= best - tol)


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
    space for every K in ``K_RANGE``; K = the smallest one whose mean silhouette is within
    ``SILHOUETTE_TOL`` of the largest (:func:`choose_k`). Arms are then numbered by cluster size, largest first.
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
        return float(np.mean(action_probs(policy, o.numpy()).argmax(1) == a.numpy())) if len(a) else float("nan")
    return policy, (accuracy(*steps(test)[:2]) if n_test else float("nan")), accuracy(obs, act)


# ---------------------------------------------------------------- the cached basis stage
def return_range(env_id: str = ENV_ID) -> tuple[float, float]:
    """(V_l, V_u) from the task's reward rules alone, valid for any policy (Theorem 1 needs
    R_V in [V_l, V_u]); for the racing task see ``ContextRacingEnv.return_range``."""
    return task_return_range(gym.make(env_id))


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


def basis_params(eb, bb: BasisBudget, env_id: str, p_straight: float = P_STRAIGHT) -> dict:
    """The key of the basis policies cloned from tau_D drawn with P(U = 0) = ``p_straight``."""
    return {"dataset": experts.dataset_params(eb, env_id, p_straight), "basis": asdict(bb), "policy": POLICY_KWARGS,
            "code": artifacts.code_key(__name__)}


def _build_basis(config: profiles.Config, eb, bb: BasisBudget, env_id: str, p_straight: float):
    def build(folder: Path) -> None:
        data = experts.load_dataset(config, budget=eb, env_id=env_id, p_straight=p_straight)
        c = cluster_trajectories(data, bb.seed)
        groups = [np.flatnonzero(c.labels == j) for j in range(c.k)] + [np.arange(len(data))]
        report = {"k": c.k, "n_components": c.n_components, "silhouette": c.silhouette, "accuracy": {},
                  "track_returns": {}}
        drivers = {}
        for j, (name, ids) in enumerate(zip(_names(c.k), groups)):
            policy, acc_test, acc_train = behaviour_clone(data, ids, bb.bc_epochs, bb.seed + j, env_id, bb.held_out)
            torch.save(policy.state_dict(), folder / f"{name}.pt")
            report["accuracy"][name], drivers[name] = [acc_test, acc_train], policy
        # diagnostic: every clone and every expert driven on each track (U forced); at another
        # P(U) the racing map measures the clones on each track itself (racemap.table_at)
        if p_straight == P_STRAIGHT:
            drivers |= {f"expert_{u}": m for u, m in experts.load_experts(config, budget=eb, env_id=env_id).items()}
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


def load_basis(config: profiles.Config, *, expert_budget=None, budget: BasisBudget | None = None,
               env_id: str = ENV_ID, p_straight: float = P_STRAIGHT) -> Basis:
    """The cached :class:`Basis`; builds the experts and the dataset first if needed.
    ``p_straight``: cloned from tau_D re-drawn with that P(U = 0) (chapter 08)."""
    eb = expert_budget or config.budget(experts.BUDGETS)
    bb = budget or config.budget(BUDGETS)
    p = experts.check_p(p_straight)
    return artifacts.cached("basis", basis_params(eb, bb, env_id, p), _build_basis(config, eb, bb, env_id, p),
                            _load_basis(env_id), verbose=False)
