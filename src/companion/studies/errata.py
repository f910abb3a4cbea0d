"""The experiments behind the errata chapter: Algorithm 1 and Theorem 1 read as printed.

Each function runs one reading of the paper against ours on a finite bandit
(:mod:`companion.bandit.model`): the exploration function and line 7 of Algorithm 1
(:func:`final_regret`, :func:`line7_estimates`), and the assumption of Theorem 1's
eq. (4) as printed against what its proof uses (:func:`assumption_as_printed`,
:func:`assumption_needed`).
"""

from __future__ import annotations

import numpy as np

from companion.bandit.model import BanditModel
from companion.bandit.batch import simulate_bandits
from companion.studies.study import episodes, regret_curve


def _runs(model: BanditModel, horizon: int, seeds, noise: float, bandit_kwargs: dict) -> dict:
    # Algorithm 1's arm selection as CausalUCB(n_arms, seed=s, **bandit_kwargs) makes it on
    # seed s's episodes, all seeds at once (batch.simulate_bandits reproduces CausalUCB exactly)
    if bandit_kwargs.get("tie") == "random":
        raise ValueError("tie='random' draws from CausalUCB's own generator: run CausalUCB itself")
    return simulate_bandits(episodes(model, horizon, seeds, noise), **bandit_kwargs)


def final_regret(model: BanditModel, horizon: int, seeds, noise: float = 0.0, **bandit_kwargs) -> np.ndarray:
    """Regret curves (seeds, horizon) of ``CausalUCB(n_arms, seed=s, **bandit_kwargs)`` on
    ``model``, seed ``s``'s episodes as :func:`companion.bandit.model.simulate_regret` draws them."""
    return regret_curve(model, _runs(model, horizon, seeds, noise, bandit_kwargs)["arms"])


def line7_estimates(model: BanditModel, horizon: int, seeds, noise: float = 0.0, **bandit_kwargs) -> np.ndarray:
    """``V_hat_k - E[r | do(a=k)]`` per seed and arm after ``horizon`` rounds of
    ``CausalUCB(..., **bandit_kwargs)`` (e.g. ``mean_rule="paper"``): how far line 7's
    estimate ends from the arm's true value. Shape (seeds, n_arms)."""
    return _runs(model, horizon, seeds, noise, bandit_kwargs)["means"] - model.interventional_means()


def _check_arm(model: BanditModel, k: int) -> int:
    if isinstance(k, bool) or int(k) != k or not 0 <= k < model.n_arms:
        raise ValueError(f"k={k!r} is not an arm index in 0..{model.n_arms - 1}")
    return int(k)


def assumption_as_printed(model: BanditModel, k: int, tol: float = 1e-12) -> bool:
    """The assumption of eq. (4) as the paper prints it, for the bound on arm ``k``: on the
    records where the expert chose ``k``, no other arm pays more,
    ``E[V|mu_j, R_mu=k] <= E[V|mu_k, R_mu=k]`` for all ``j != k``."""
    k = _check_arm(model, k)
    C = model.counterfactual_means()
    return bool(np.all(np.delete(C[k], k) <= C[k, k] + tol))


def assumption_needed(model: BanditModel, k: int, tol: float = 1e-12) -> bool:
    """What the proof of eq. (4)'s bound on arm ``k`` uses: on the records where the expert
    chose any other arm ``j``, arm ``k`` pays no more than ``j``,
    ``E[V|mu_k, R_mu=j] <= E[V|mu_j, R_mu=j]`` for every ``j != k`` the expert plays."""
    k = _check_arm(model, k)
    C = model.counterfactual_means()
    others = [j for j in range(model.n_arms) if j != k and np.isfinite(C[j, j])]
    return bool(all(C[j, k] <= C[j, j] + tol for j in others))
