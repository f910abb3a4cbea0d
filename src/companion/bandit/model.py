"""Finite contextual bandits as structural models (Liu et al., 2021, Sec. 2, Example 1).

A :class:`BanditModel` is the causal graph of the paper's Fig. 1a with no state: a hidden
context ``U ~ P(U)``, a context-aware expert ``pi_e(a|U)`` and a reward ``r^U(a)``. From it
we compute exactly what the expert's records show (the observational ``P(a, r)``,
``E[r|a]``, direct imitation ``pi_DI``) and what the learner needs (``E[r|do(a)]``), and
we sample records with ``U`` dropped. Each arm ``a`` is the basis policy "always play
``a``", so ``mu_k`` = arm ``k`` and the expert's choice is ``R_mu`` of Fig. 1b.

Reward noise, where asked for, is ``Uniform[-noise, noise]`` added to ``r^U(a)``: zero mean
(so every expectation above is unchanged) and bounded (so returns stay within
``[min r - noise, max r + noise]``, the range Theorem 1 needs).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from companion.bounds import bounds_from_probabilities
from companion.pipeline import profiles
from companion.ucb import pruned_arms


@dataclass(frozen=True)
class BanditBudget:
    """Budgets of the three bandit chapters."""
    records: int
    """expert records ``{a_i, r_i}`` sampled to estimate the observational quantities"""
    interventions: int
    """draws of ``r`` under ``do(a)`` per arm, to estimate ``E[r|do(a)]`` by simulation"""
    random_models: int
    """random finite models on which Theorem 1 is checked"""
    seeds: int
    """independent runs of each bandit algorithm"""
    horizon: int
    """rounds ``T`` per run"""


BUDGETS = {"ci": BanditBudget(records=2_000, interventions=2_000, random_models=1_000, seeds=20, horizon=10_000),
           "full": BanditBudget(records=100_000, interventions=100_000, random_models=10_000,
                                seeds=100, horizon=10_000)}


def budget(config: profiles.Config) -> BanditBudget:
    """The bandit budgets for ``config``."""
    return config.budget(BUDGETS)


def _prob(name: str, x: np.ndarray, axis: int = -1) -> None:
    bad = np.argwhere(~np.isfinite(x) | (x < 0) | (x > 1 + 1e-9))
    if len(bad):
        i = tuple(int(j) for j in bad[0])
        raise ValueError(f"{name}{list(i)}={x[i]} is not a probability")
    s = x.sum(axis=axis)
    off = np.argwhere(~np.isclose(s, 1.0, rtol=0, atol=1e-9))
    if len(off):
        i = tuple(int(j) for j in off[0])
        raise ValueError(f"{name} sums to {s[i]} (row {list(i)}), not 1")


@dataclass(frozen=True)
class BanditModel:
    """A finite contextual bandit with a context-aware expert (Fig. 1a, no state).

    :param p_context: ``P(U=u)``, shape ``(n_contexts,)``.
    :param rewards: ``r^u(a)`` as ``rewards[u, a]``, shape ``(n_contexts, n_arms)``.
    :param expert: ``pi_e(a|u)`` as ``expert[u, a]``, rows summing to 1.
    """
    p_context: np.ndarray
    rewards: np.ndarray
    expert: np.ndarray

    def __post_init__(self) -> None:
        p, r, e = (np.array(x, dtype=float) for x in (self.p_context, self.rewards, self.expert))
        if p.ndim != 1 or p.size == 0:
            raise ValueError(f"p_context must be a non-empty 1-D array, got shape {p.shape}")
        if r.ndim != 2 or r.shape[0] != p.size or r.shape[1] == 0:
            raise ValueError(f"rewards has shape {r.shape}, expected ({p.size}, n_arms >= 1)")
        if e.shape != r.shape:
            raise ValueError(f"expert has shape {e.shape}, expected {r.shape} like rewards")
        bad = np.argwhere(~np.isfinite(r))
        if len(bad):
            raise ValueError(f"rewards{list(map(int, bad[0]))}={r[tuple(bad[0])]} is not finite")
        _prob("p_context", p)
        _prob("expert", e, axis=1)
        for name, x in (("p_context", p), ("rewards", r), ("expert", e)):
            x.flags.writeable = False
            object.__setattr__(self, name, x)

    @property
    def n_contexts(self) -> int:
        return self.rewards.shape[0]

    @property
    def n_arms(self) -> int:
        return self.rewards.shape[1]

    # ---- exact quantities ----------------------------------------------------------
    def interventional_means(self) -> np.ndarray:
        """``E[r|do(a)] = sum_u P(u) r^u(a)``: the value of always playing arm ``a``."""
        return self.p_context @ self.rewards

    def joint(self) -> np.ndarray:
        """``P(U=u, a)`` under the expert, shape ``(n_contexts, n_arms)``."""
        return self.p_context[:, None] * self.expert

    def direct_imitation(self) -> np.ndarray:
        """``pi_DI(a) = sum_u P(u) pi_e(a|u)``, also the expert's action shares ``P(mu_k)``."""
        return self.joint().sum(axis=0)

    def observational_means(self) -> np.ndarray:
        """``E[r|a]`` in the expert's records (NaN for an arm the expert never plays)."""
        pa = self.direct_imitation()
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(pa > 0, (self.joint() * self.rewards).sum(axis=0) / pa, np.nan)

    def expected_return(self) -> float:
        """``E[V]`` of the expert's records, ``sum_a E[r|a] P(a)``."""
        return float((self.joint() * self.rewards).sum())

    def observational_table(self) -> tuple[np.ndarray, np.ndarray]:
        """``P(a, r)`` of the noiseless records: ``(values, table)``, ``table[a, j] = P(a, r=values[j])``."""
        values, where = np.unique(self.rewards, return_inverse=True)
        table, joint = np.zeros((self.n_arms, values.size)), self.joint()
        for (u, a), j in zip(np.ndindex(self.rewards.shape), where.ravel()):
            table[a, j] += joint[u, a]
        return values, table

    def counterfactual_means(self) -> np.ndarray:
        """``C[k, j] = E[r(j) | expert chose k]`` = ``E[V|mu_j, R_mu=k]`` (NaN if ``P(k)=0``)."""
        pa = self.direct_imitation()
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(pa[:, None] > 0, self.joint().T @ self.rewards / pa[:, None], np.nan)

    def assumption_gap(self) -> float:
        """``max_{k, j} E[V|mu_j, R_mu=k] - E[V|mu_k, R_mu=k]`` over arms the expert plays.

        Theorem 1's eq. (4) assumes this is ``<= 0``: on the records where the expert chose
        arm ``k``, no other arm would have paid more on average. It holds in particular when
        the expert only chooses an arm in contexts where that arm is best.
        """
        C = self.counterfactual_means()
        gap = C - np.diag(C)[:, None]
        gap[np.eye(self.n_arms, dtype=bool) | np.isnan(gap)] = -np.inf  # j != k, P(k) > 0
        return float(gap.max())

    def expert_optimal(self, tol: float = 1e-12) -> bool:
        """Whether eq. (4)'s assumption holds (:meth:`assumption_gap` ``<= tol``)."""
        return self.assumption_gap() <= tol

    def causal_bounds(self, v_min: float, v_max: float, expert_optimal: bool = True):
        """Theorem 1's ``(lower, upper)`` from the exact observational distribution."""
        return bounds_from_probabilities(self.direct_imitation(), self.observational_means(),
                                         v_min, v_max, expert_optimal)

    def observational_sd(self, noise: float = 0.0) -> np.ndarray:
        """Standard deviation of ``r`` given ``a`` in the records (for standard errors)."""
        w = self.joint() / self.direct_imitation()
        var = (w * (self.rewards - self.observational_means()) ** 2).sum(axis=0)
        return np.sqrt(var + noise ** 2 / 3)

    def interventional_sd(self, noise: float = 0.0) -> np.ndarray:
        """Standard deviation of ``r`` under ``do(a)``."""
        var = self.p_context @ (self.rewards - self.interventional_means()) ** 2
        return np.sqrt(var + noise ** 2 / 3)

    # ---- sampling ------------------------------------------------------------------
    def sample_expert(self, n: int, seed: int, noise: float = 0.0, keep_context: bool = False):
        """``n`` expert records ``(a_i, r_i)`` with ``U`` dropped (``(a, r, u)`` if ``keep_context``)."""
        rng = np.random.default_rng(seed)
        u = rng.choice(self.n_contexts, size=n, p=self.p_context)
        cdf = np.cumsum(self.expert, axis=1)[u]
        a = np.minimum((rng.random(n)[:, None] >= cdf).sum(axis=1), self.n_arms - 1)
        r = self.rewards[u, a] + rng.uniform(-noise, noise, n)
        return (a, r, u) if keep_context else (a, r)

    def sample_rounds(self, n: int, rng: np.random.Generator, noise: float = 0.0) -> np.ndarray:
        """Rewards of every arm on ``n`` fresh episodes (one ``U`` each): shape ``(n, n_arms)``."""
        u = rng.choice(self.n_contexts, size=n, p=self.p_context)
        return self.rewards[u] + rng.uniform(-noise, noise, (n, self.n_arms))

    def sample_do(self, n: int, seed: int, noise: float = 0.0) -> np.ndarray:
        """``n`` draws of ``r`` under ``do(a)`` for every arm ``a``: shape ``(n, n_arms)``."""
        return self.sample_rounds(n, np.random.default_rng(seed), noise)

    def frames(self):
        """Table 1 as two pandas DataFrames: ``r^U(a)`` and ``P(a, r)``."""
        import pandas as pd

        rew = pd.DataFrame(self.rewards.T, index=[f"a={a}" for a in range(self.n_arms)],
                           columns=[f"U={u}" for u in range(self.n_contexts)])
        values, table = self.observational_table()
        obs = pd.DataFrame(table, index=rew.index, columns=[f"r={v:g}" for v in values])
        return rew, obs


def example1(p0: float = 0.5, accuracy: float = 0.9) -> BanditModel:
    """The paper's Example 1 (Table 1): ``P(U=0) = p0``, ``r^0 = (1, 3)``, ``r^1 = (11, 10)``.

    The expert plays the context's better arm with probability ``accuracy``:
    ``pi_e(a=1|U=0) = pi_e(a=0|U=1) = accuracy`` (0.9 in the paper).
    """
    return BanditModel(p_context=[p0, 1 - p0], rewards=[[1.0, 3.0], [11.0, 10.0]],
                       expert=[[1 - accuracy, accuracy], [accuracy, 1 - accuracy]])


def random_model(seed: int, n_contexts: int | None = None, n_arms: int | None = None,
                 expert: str = "any") -> BanditModel:
    """A random finite model with rewards in ``[0, 1]`` (for property checks).

    :param expert: ``"any"``, rows of ``pi_e`` uniform on the simplex; ``"noisy_best"``,
        the context's best arm with probability ``1 - eps``, ``eps ~ U[0, 0.3]``, else random.
    Sizes not given are drawn from 2..5.
    """
    rng = np.random.default_rng(seed)
    nc = int(n_contexts or rng.integers(2, 6))
    na = int(n_arms or rng.integers(2, 6))
    rewards = rng.uniform(0, 1, (nc, na))
    pi = rng.dirichlet(np.ones(na), size=nc)
    if expert == "noisy_best":
        eps = rng.uniform(0, 0.3)
        pi = eps * pi + (1 - eps) * np.eye(na)[rewards.argmax(axis=1)]
    elif expert != "any":
        raise ValueError(f"expert={expert!r} is not 'any' or 'noisy_best'")
    return BanditModel(rng.dirichlet(np.ones(nc)), rewards, pi)


# ---- running bandit algorithms on a model -----------------------------------------------
class FixedArm:
    """A baseline that always plays arm ``k`` (e.g. the best observational mean)."""

    def __init__(self, k: int) -> None:
        self.k = int(k)

    def select(self) -> int:
        return self.k

    def update(self, k: int, value: float) -> None:
        pass


def run_policy(model: BanditModel, policy, horizon: int, seed: int, noise: float = 0.0,
               trace: bool = False):
    """Run ``policy`` (``select()``/``update(k, value)``) for ``horizon`` rounds on fresh episodes.

    :returns: the arms played, shape ``(horizon,)``; with ``trace=True`` also a dict of the
        policy's ``index()`` and ``capped_index()`` before each round, shape ``(horizon, K)``.
    """
    table = model.sample_rounds(horizon, np.random.default_rng(seed), noise).tolist()
    arms = np.empty(horizon, dtype=int)
    H, Hc = [], []
    for t in range(horizon):
        if trace:
            H.append(policy.index())
            Hc.append(policy.capped_index())
        k = policy.select()
        policy.update(k, table[t][k])
        arms[t] = k
    if trace:
        return arms, {"index": np.array(H), "capped_index": np.array(Hc)}
    return arms


def simulate_regret(model: BanditModel, make_policy: Callable[[int], object], horizon: int,
                    seeds: Iterable[int], noise: float = 0.0) -> np.ndarray:
    """Cumulative pseudo-regret ``sum_t (max_a E[r|do(a)] - E[r|do(a_t)])`` per seed.

    Each seed gives the episodes (``U_t`` and noise, shared by all policies run with that
    seed) and, via ``make_policy(seed)``, the policy's own seed. Shape ``(n_seeds, horizon)``.
    """
    value = model.interventional_means()
    gaps = value.max() - value
    runs = [np.cumsum(gaps[run_policy(model, make_policy(s), horizon, s, noise)]) for s in seeds]
    return np.array(runs)


def check_theorem1(n_models: int, seed: int = 0, expert: str = "noisy_best") -> dict[str, int]:
    """Theorem 1 on ``n_models`` random models (``V_l = 0, V_u = 1``), exact probabilities.

    Counts models, eq. (3) violations, models where eq. (4)'s assumption holds, eq. (4)
    violations among those and among the others, and models where line 1 of Algorithm 1
    would prune an arm given the eq. (3) or the eq. (4) bounds.
    """
    out = dict(models=0, eq3_violations=0, assumption_holds=0, eq4_violations_assumption=0,
               eq4_violations_no_assumption=0, line1_prunes=0)
    for s in np.random.SeedSequence(seed).generate_state(n_models):
        m = random_model(int(s), expert=expert)
        truth = m.interventional_means()
        lo3, hi3 = m.causal_bounds(0.0, 1.0, expert_optimal=False)
        _, hi4 = m.causal_bounds(0.0, 1.0, expert_optimal=True)
        tol = 1e-12
        out["models"] += 1
        out["line1_prunes"] += bool(pruned_arms(lo3, hi3).any() or pruned_arms(lo3, hi4).any())
        out["eq3_violations"] += bool(np.any((truth < lo3 - tol) | (truth > hi3 + tol)))
        bad4 = bool(np.any(truth > hi4 + tol))
        if m.expert_optimal():
            out["assumption_holds"] += 1
            out["eq4_violations_assumption"] += bad4
        else:
            out["eq4_violations_no_assumption"] += bad4
    return out
