"""The search for line 6's online improvement: fine-tuning schemes for the chosen arm.

Each scheme of :data:`SCHEMES` fine-tunes the best basis policy alone (one arm, no
bandit) for the experiment's horizon, on trials ``100, 101, ...`` that no headline trial
uses. The headline runs use ``transfer.SCHEME`` (``sb3-rollouts`` here); chapter 07 shows
how the schemes rank. :func:`long_curves` runs line 6's scheme, and the search's best, ten
times as long (trials ``200, 201, ...``): how far does line 6 get towards the reference line,
and when does it close half the gap (chapter 08)?
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from companion.pipeline import artifacts
from companion.pipeline.artifacts import prebuild
from companion.stats import mean_ci
from companion.racing.finetune import Finetune
from companion.racing.ceiling import reference_line, references
from companion.pipeline import profiles
from companion.racing.transfer import BUDGETS, SCHEME, STAGE, racing_setup, starts_and_pools, run_trials

SCHEMES = {
    "sb3-defaults": Finetune(lr=3e-4, update_every=1, replay=1, epochs=10, minibatch=64, target_kl=None),
    "replay-small-step": Finetune(lr=1e-4, update_every=4, replay=16, epochs=4, minibatch=256, critic_warmup=8),
    "ppo-replay": Finetune(lr=1e-3, update_every=8, replay=32, epochs=5, minibatch=256),
    "ppo-replay+anchor": Finetune(lr=1e-3, update_every=8, replay=32, epochs=5, minibatch=256, anchor=0.1),
    "sb3-rollouts": SCHEME,
}
"""The fine-tuning schemes: SB3's PPO defaults on one episode at a time; small steps on a
short replay with a warmed critic; larger steps on a replay of the arm's last 32 episodes
every 8 of its episodes, without and with a pull toward pi_BC; and SB3's own PPO settings
on SB3-sized batches (the headline scheme)."""


SEEDS = {"ci": 1, "full": 3}
"""trials per scheme in the search, by profile"""
FIRST_TRIAL = 100
"""the search's trials are FIRST_TRIAL, FIRST_TRIAL + 1, ...: above every headline trial"""


@dataclass(frozen=True)
class LongBudget:
    """What the long learning curves of :func:`long_curves` spend under one profile."""

    episodes: int
    """episodes of fine-tuning per run (the experiment's horizon is 300 at full)"""
    eval_every: int
    """episodes between two evaluations (the experiment's evaluation episodes)"""
    trials: int
    """runs per scheme, each with its own seed"""

    def __post_init__(self):
        if min(self.episodes, self.eval_every, self.trials) < 1 or self.episodes % self.eval_every:
            raise ValueError(f"LongBudget{(self.episodes, self.eval_every, self.trials)}: need positive "
                             "numbers and episodes a multiple of eval_every")


LONG = {"ci": LongBudget(episodes=400, eval_every=50, trials=1),
        "full": LongBudget(episodes=3000, eval_every=150, trials=2)}
"""the long curves' budgets: ten times the full experiment's horizon, two runs per scheme"""
LONG_FIRST_TRIAL = 200
"""the long curves' trials are LONG_FIRST_TRIAL, LONG_FIRST_TRIAL + 1, ...: no other study's"""


def _one(config: profiles.Config) -> profiles.Config:
    """``config`` for one task among many in a pool: one process, no bar, no scheduler."""
    return config.replace(jobs=1, progress=False, scheduler=None)


def _cached(setup, trial: int) -> bool:
    params = {**setup.params(), "trial": trial}
    return artifacts.is_valid(artifacts.artifact_path(STAGE, params), params)


def finetune_search(config: profiles.Config, seeds: int | None = None, schemes: dict[str, Finetune] | None = None):
    """Each scheme fine-tunes the best basis policy alone (one arm, no bandit).

    Trials ``100..100+seeds-1`` (default :data:`SEEDS` of the profile): not the headline
    trials' seeds. :returns: a DataFrame per scheme (start value, final value and its CI,
    share of the gap to the reference line closed) and the evaluation curves,
    ``{name: (trials, checkpoints)}``.
    """
    seeds = config.budget(SEEDS) if seeds is None else int(seeds)
    base = racing_setup(config)
    ref = starts_and_pools(base, config.budget(BUDGETS).pool_per_context)
    _, line = reference_line(references(config))
    best = int(np.argmax(ref["basis_values"]))
    start = float(ref["basis_values"][best])
    setups = {name: replace(base, scheme=scheme, methods=("direct_imitation",), direct_imitation=base.policies[best])
              for name, scheme in (schemes or SCHEMES).items()}
    trials = range(FIRST_TRIAL, FIRST_TRIAL + seeds)
    # every (scheme, trial) in one pool, so that no process waits for a scheme's last trial
    prebuild([(run_trials, (s, [t], _one(config))) for s in setups.values() for t in trials
              if not _cached(s, t)], config.jobs)
    runs = {name: run_trials(setup, trials, config) for name, setup in setups.items()}
    curves = {name: np.stack([r["direct_imitation"]["evals"] for r in rs]) for name, rs in runs.items()}
    seconds = {name: [r["direct_imitation"]["seconds"] for r in rs] for name, rs in runs.items()}
    return ranking(curves, seconds, start, line), curves


def summary(table: pd.DataFrame, chosen: str) -> dict:
    """What the search's :func:`ranking` says of the headline scheme ``chosen``: the scheme
    with the highest mean change (``best``), ``chosen``'s change over its start with its
    95% interval (``change``), the schemes whose interval lies wholly above ``chosen``'s
    (``better``), and how many schemes raise (``up``) or lower (``down``) the policy
    beyond their intervals."""
    if chosen not in table.index:
        raise ValueError(f"chosen={chosen!r} is not one of {list(table.index)}")
    gain = table["final"] - table["start"]
    c = table.loc[chosen]
    return {"best": str(gain.idxmax()), "change": (float(gain[chosen]), float(c.lo - c.start), float(c.hi - c.start)),
            "better": [n for n in table.index if table.loc[n, "lo"] > c.hi],
            "up": int((table["lo"] > table["start"]).sum()), "down": int((table["hi"] < table["start"]).sum()),
            "schemes": len(table)}


def ranking(curves: dict[str, np.ndarray], seconds: dict[str, list[float]], start: float, line: float) -> pd.DataFrame:
    """Per scheme, from its evaluation curves (trials, checkpoints): the start value, the
    mean final value with its 95% t interval over trials, the share of the gap from the
    start to the reference ``line`` that the mean closes, and the seconds per run."""
    if not line > start:
        raise ValueError(f"the reference line {line} must lie above the start value {start}")
    rows = []
    for name, c in curves.items():
        m, lo, hi = mean_ci(np.asarray(c)[:, -1])
        rows.append({"scheme": name, "start": start, "final": m, "lo": lo, "hi": hi,
                     "gap closed": (m - start) / (line - start), "seconds per run": float(np.mean(seconds[name]))})
    return pd.DataFrame(rows).set_index("scheme")


def long_curves(config: profiles.Config) -> dict:
    """Line 6's scheme (``transfer.SCHEME``) and the search's best scheme (the highest mean
    change of :func:`finetune_search`, if another) each fine-tune the best basis policy
    alone for :data:`LONG` episodes. :returns: ``curves`` ``{scheme: (trials, checkpoints)}``,
    ``eval_at`` (episodes), the ``start`` value, the reference ``line`` and its name, and the
    ``halfway`` level between them."""
    lb = config.budget(LONG)
    base = racing_setup(config)
    ref = starts_and_pools(base, config.budget(BUDGETS).pool_per_context)
    line_name, line = reference_line(references(config))
    best = int(np.argmax(ref["basis_values"]))
    start = float(ref["basis_values"][best])
    table, _ = finetune_search(config)
    chosen = next(n for n, s in SCHEMES.items() if s == SCHEME)
    names = list(dict.fromkeys([chosen, summary(table, chosen)["best"]]))
    setups = {n: replace(base, scheme=SCHEMES[n], methods=("direct_imitation",), direct_imitation=base.policies[best],
                         episodes=lb.episodes, eval_every=lb.eval_every) for n in names}
    trials = list(range(LONG_FIRST_TRIAL, LONG_FIRST_TRIAL + lb.trials))
    prebuild([(run_trials, (s, [t], _one(config))) for s in setups.values() for t in trials
              if not _cached(s, t)], config.jobs)
    curves = {n: np.stack([r["direct_imitation"]["evals"] for r in run_trials(s, trials, config)])
              for n, s in setups.items()}
    return {"curves": curves, "eval_at": lb.eval_every * np.arange(1, lb.episodes // lb.eval_every + 1),
            "start": start, "line": line, "line_name": line_name, "halfway": start + 0.5 * (line - start),
            "chosen": chosen}
