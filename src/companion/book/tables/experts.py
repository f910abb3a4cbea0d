"""Chapter 05's tables: the experts' PPO runs and the settings they were trained with."""

from __future__ import annotations

import pandas as pd

from companion.book.formatting import value_text
from companion.racing.experts import TRACK_NAMES, accepted


def runs_frame(bundle):
    """Every PPO run of both experts on its own track, the chosen ones marked (a DataFrame)."""
    rows = [{"expert": f"U={u} ({TRACK_NAMES[u]})", "seed": r["seed"], "chosen": "yes" if j == bundle.chosen[u] else "",
             "accepted": "yes" if accepted(r) else "no",
             "finish rate": r["finish_rate"], "mean return V": r["mean_return"],
             "track's reference": "" if r["reference"] is None else r["reference"], "mean steps": r["mean_steps"],
             "mean return V, greedy actions": r["greedy_mean_return"],
             "mean steps, greedy actions": r["greedy_mean_steps"]}
            for u, reps in bundle.runs.items() for j, r in enumerate(reps)]
    return pd.DataFrame(rows).set_index(["expert", "seed"])


PPO_LABELS = {"n_steps": "steps per environment per rollout", "batch_size": "minibatch size",
              "n_epochs": "epochs per update", "learning_rate": "Adam step size", "gae_lambda": "GAE λ",
              "clip_range": "clip range ε", "ent_coef": "entropy weight"}
"""stable-baselines3 PPO argument -> row label"""


def ppo_settings_frame(ppo_kwargs: dict, policy_kwargs: dict, gamma: float, n_envs: int, budget) -> pd.DataFrame:
    """The experts' PPO settings for reading: SB3's arguments by what they mean (the name in
    brackets), the network as layer widths, and the per-track budgets as "straight / curved"."""
    rows = {f"{PPO_LABELS.get(k, k)} ({k})": value_text(v) for k, v in ppo_kwargs.items()}
    rows["discount γ"] = value_text(gamma)
    rows["environments per rollout"] = value_text(n_envs)
    for k, v in policy_kwargs.items():
        if k == "net_arch" and isinstance(v, dict):
            v = "; ".join(f"{'actor' if part == 'pi' else 'critic' if part == 'vf' else part}: "
                          f"{' x '.join(map(str, widths))}" for part, widths in v.items())
        rows[f"network ({k})"] = v if isinstance(v, str) else value_text(v)
    rows["PPO steps per run, straight / curved"] = " / ".join(value_text(x) for x in budget.timesteps)
    rows["most PPO runs per expert, straight / curved"] = " / ".join(value_text(x) for x in budget.max_runs)
    rows["PPO seed of run j"] = f"{budget.seed} + j"
    rows["acceptance: finish rate on its own track at least"] = f"{budget.min_finish_rate:.0%}"
    rows["acceptance: mean return at most this far below the track's reference"] = value_text(budget.margin)
    return pd.DataFrame({"value": rows}).rename_axis(None)
