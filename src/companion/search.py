"""The search for line 6's online improvement: fine-tuning schemes for the chosen arm.

Each scheme of :data:`SCHEMES` fine-tunes the best basis policy alone (one arm, no
bandit) for the experiment's horizon, on trials ``100, 101, ...`` that no headline trial
uses; the headline runs use the scheme with the highest mean final value
(``transfer.SCHEME``, and chapter 07 shows the ranking).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd

from . import artifacts
from .artifacts import prebuild
from .claims import mean_ci
from .display import show_progress
from .finetune import Finetune
from .headroom import reference_line, references
from .profiles import current, select
from .profiles import jobs as profiles_jobs
from .transfer import BUDGETS, SCHEME, STAGE, racing_setup, reference, run_trials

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
on SB3-sized batches (the headline scheme). (A sixth scheme, SB3's defaults with a step of
1e-5, was dropped for the book's time budget: one update per episode made it the costliest
run of the search, and the replay schemes already show what small steps do.)"""


SEEDS = {"ci": 1, "full": 3}
"""trials per scheme in the search, by profile"""


def _cached(setup, trial: int) -> bool:
    params = {**setup.params(), "trial": trial}
    return artifacts.is_valid(artifacts.artifact_path(STAGE, params), params)


def finetune_search(profile: str | None = None, seeds: int | None = None, jobs: int | None = None,
                    schemes: dict[str, Finetune] | None = None, progress: bool | None = None):
    """Each scheme fine-tunes the best basis policy alone (one arm, no bandit).

    Trials ``100..100+seeds-1`` (default :data:`SEEDS` of the profile): not the headline
    trials' seeds. :returns: a DataFrame per scheme (start value, final value and its CI,
    share of the gap to the reference line closed) and the evaluation curves,
    ``{name: (trials, checkpoints)}``.
    """
    profile, progress = current(profile), show_progress(progress)
    seeds = select(SEEDS, profile) if seeds is None else int(seeds)
    base = racing_setup(profile)
    ref = reference(base, select(BUDGETS, profile).pool_per_context)
    _, line = reference_line(references(profile, progress=progress))
    best = int(np.argmax(ref["basis_values"]))
    start = float(ref["basis_values"][best])
    setups = {name: replace(base, scheme=scheme, methods=("direct_imitation",), direct_imitation=base.policies[best])
              for name, scheme in (schemes or SCHEMES).items()}
    trials = range(100, 100 + seeds)
    # every (scheme, trial) in one pool, so that no process waits for a scheme's last trial
    prebuild([(run_trials, (s, [t], 1, None, False)) for s in setups.values() for t in trials
              if not _cached(s, t)], profiles_jobs(jobs))
    rows, curves = [], {}
    for name, setup in setups.items():
        runs = run_trials(setup, trials, jobs=jobs, progress=progress)
        curves[name] = np.stack([r["direct_imitation"]["evals"] for r in runs])
        m, lo, hi = mean_ci(curves[name][:, -1])
        rows.append({"scheme": name, "start": start, "final": m, "lo": lo, "hi": hi,
                     "gap closed": (m - start) / (line - start),
                     "seconds per run": float(np.mean([r["direct_imitation"]["seconds"] for r in runs]))})
    return pd.DataFrame(rows).set_index("scheme"), curves
