"""The learner's ceiling: how well can a context-unaware policy (Problem 1's pi*) do?

The oracle of :mod:`companion.racing.oracle` (PPO, chapter 07) is one context-unaware policy,
not the best one. This module sets it beside:

- the upper reference h = E[V] of Theorem 1, eq. (4) of Liu et al. (2021): the mean
  return of the expert's records. If the expert is optimal in each context, no policy
  that does not see U can beat it in any context, so none can beat it on average: h
  bounds every context-unaware learner. That is an argument under the assumption, not a
  measurement: a policy above h would show that the expert was not optimal;
- scripted drivers that read the track from their sensors. Two families decide from the
  current observation alone, as Problem 1's learner must (:data:`MEMORYLESS`): the wall
  follower (:func:`~companion.racing.drivers.wall_follower`, rays and speed) and the speed
  clock (:func:`~companion.racing.memoryless.speed_clock`, which also reads its last
  action and makes its speed a clock). :class:`~companion.racing.drivers.MemoryDriver`
  may remember what it has seen: it is outside the learner's class. Each family is tuned
  over its grid on seeds that no method is scored on (:data:`TUNING_SEED`), then
  scored on the evaluation seeds of :class:`companion.racing.rollout.Evaluator`;
- PPO with a longer budget (the oracle's chosen policy trained further) and PPO started
  from the best memoryless driver (the family with the higher tuning value,
  behaviour-cloned into the SB3 policy, then PPO).

The reference line (:func:`reference_line`) is the best of these inside the learner's
class: context-unaware and memoryless.

Every value is the stratified mixed value at P(U = 0) = ``racing.P_STRAIGHT`` with a 95%
normal interval over the scoring episodes.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from stable_baselines3 import PPO

from companion.pipeline import artifacts, profiles
from companion.stats import stratified_mean
from companion.racing import basis, drivers, experts, memoryless, oracle, env as racing
from companion.racing.env import P_STRAIGHT
from companion.racing.rollout import Evaluator, run, simulate
from companion.racing.table2 import table2

P = (P_STRAIGHT, 1.0 - P_STRAIGHT)
TUNING_SEED = 60_000
"""first seed of the episodes that tune the drivers' parameters: no method is scored on them"""
SCORING_SEED = oracle.SCORING_SEED
"""first seed of the scoring episodes (``rollout.Evaluator``'s default)"""
GRIDS: dict[str, dict[str, tuple]] = {
    "wall follower": {"v_open": (1.0, 1.25), "balance": (0.04, 0.08, 0.12)},
    "speed clock": {"v_trigger": (0.85, 0.9, 0.95), "dwell": (2, 3, 4), "balance": (0.08, 0.12, 0.16),
                    "v_curve": (1.0, 1.1), "heading_tol": (0.2, 0.5)},
    "memory": {"v_start": (1.0, 1.25), "d_switch": (16.0, 18.0), "balance": (0.08, 0.12)},
}
"""driver family -> parameter -> values tried (every combination)"""
FACTORIES: dict[str, Callable[..., Callable[[np.ndarray], int]]] = {
    "wall follower": drivers.wall_follower, "speed clock": memoryless.speed_clock,
    "memory": drivers.memory_driver}
MEMORYLESS = ("wall follower", "speed clock")
"""the families inside Problem 1's class: each decision from the current observation alone"""


@dataclass(frozen=True)
class HeadroomBudget:
    """What the headroom references spend under one profile."""

    tune_per_context: int
    """tuning episodes per context for each point of a driver's grid"""
    score_per_context: int
    """scoring episodes per context for every reference"""
    ppo_steps: int
    """PPO steps of each PPO reference (the longer one: beyond the oracle's own); 50,000 in
    full, what the book's time budget leaves for these references"""
    bc_episodes: int
    """driver episodes (U ~ P(U)) behaviour-cloned into the policy that PPO starts from"""
    bc_epochs: int = 30
    """passes of behaviour cloning over them"""
    checkpoints: int = 5
    """evaluations during each PPO reference's training (its learning curve)"""

    def __post_init__(self):
        for f, v in asdict(self).items():
            if v < 1:
                raise ValueError(f"HeadroomBudget.{f}={v} must be >= 1")


BUDGETS = {"ci": HeadroomBudget(tune_per_context=10, score_per_context=40, ppo_steps=20_480, bc_episodes=40,
                                bc_epochs=20, checkpoints=2),
           "full": HeadroomBudget(tune_per_context=50, score_per_context=200, ppo_steps=50_000,
                                  bc_episodes=300, bc_epochs=30, checkpoints=10)}


def driver_returns(factory: Callable[[], Callable[[np.ndarray], int]], n_per_context: int, seed: int,
                   p=P) -> np.ndarray:
    """Returns (n_contexts, n) of a scripted driver on the episodes an ``Evaluator`` with
    the same ``seed`` uses (episode j: reset seed ``seed + j``, contexts in blocks); every
    episode gets a fresh driver from ``factory``."""
    if n_per_context < 1:
        raise ValueError(f"n_per_context={n_per_context} must be >= 1")
    contexts = np.repeat(np.arange(len(p)), n_per_context)
    starts = [(seed + j, {"context": int(u)}) for j, u in enumerate(contexts)]
    live: dict[int, Callable] = {}

    def act(obs: np.ndarray, ids: np.ndarray) -> list[int]:
        return [live.setdefault(int(i), factory())(o) for o, i in zip(obs, ids)]

    envs = [racing.make() for _ in range(min(16, len(starts)))]
    return run(envs, starts, act, racing.GAMMA).returns.reshape(len(p), n_per_context)


def grid(name: str) -> list[dict]:
    """Every parameter setting of driver family ``name`` that the tuning tries (the product of its grid)."""
    if name not in GRIDS:
        raise ValueError(f"driver={name!r} is not one of {tuple(GRIDS)}")
    keys = list(GRIDS[name])
    return [dict(zip(keys, values)) for values in itertools.product(*GRIDS[name].values())]


def make_driver(name: str, params: Mapping) -> Callable[[], Callable[[np.ndarray], int]]:
    """A factory of fresh drivers of family ``name`` (a key of :data:`GRIDS`) with ``params``."""
    if name not in FACTORIES:
        raise ValueError(f"driver={name!r} is not one of {tuple(FACTORIES)}")
    return lambda: FACTORIES[name](**params)




def tuned_drivers(config: profiles.Config) -> dict[str, dict]:
    """Per driver: its grid with the tuning value of each point, the chosen parameters,
    and the chosen driver's returns on the scoring seeds (cached)."""
    hb = config.budget(BUDGETS)
    params = {"grids": GRIDS, "tune": hb.tune_per_context, "score": hb.score_per_context,
              "seeds": [TUNING_SEED, SCORING_SEED], "p": P, "env": artifacts.env_fingerprint(racing.ENV_ID),
              "code": artifacts.code_key(__name__)}

    def build(folder: Path) -> None:
        out = {}
        for driver in GRIDS:
            rows = [{"params": g, "tuning_value": float(P @ driver_returns(make_driver(driver, g),
                                                                           hb.tune_per_context, TUNING_SEED)
                                                        .mean(axis=1))} for g in grid(driver)]
            chosen = max(rows, key=lambda row: row["tuning_value"])["params"]
            scored = driver_returns(make_driver(driver, chosen), hb.score_per_context, SCORING_SEED)
            out[driver] = {"grid": rows, "params": chosen, "returns": scored.tolist(),
                           "tuning_value": max(row["tuning_value"] for row in rows)}
        (folder / "drivers.json").write_text(json.dumps(out, indent=1))

    return artifacts.cached("headroom-drivers", params, build,
                            lambda f: json.loads((f / "drivers.json").read_text()), verbose=False)


# ---------------------------------------------------------------- PPO references
PPO_REFERENCES = ("PPO, longer budget", "PPO from the best memoryless driver")


def best_memoryless(tuned: Mapping[str, dict]) -> str:
    """The memoryless family whose tuned driver has the higher value on the tuning seeds
    (never the scoring seeds: the choice does not look at the numbers it is judged by)."""
    return max(MEMORYLESS, key=lambda name: tuned[name]["tuning_value"])


def _driver_dataset(factory, episodes: int, seed: int) -> experts.ExpertDataset:
    """``episodes`` driver episodes with U ~ P(U), as a dataset behaviour cloning reads."""
    rng = np.random.default_rng(seed)
    starts = [(int(s), None) for s in rng.integers(0, 2**31 - 1, size=episodes)]
    live: dict[int, Callable] = {}
    ro = run([racing.make() for _ in range(min(16, episodes))], starts,
             lambda obs, ids: [live.setdefault(int(i), factory())(o) for o, i in zip(obs, ids)],
             racing.GAMMA, keep=True)
    return experts.ExpertDataset(tuple(o[:-1] for o in ro.observations), tuple(ro.actions), tuple(ro.rewards),
                                 ro.returns, racing.GAMMA)


def ppo_reference(which: str, config: profiles.Config) -> dict:
    """One PPO reference (cached): ``"PPO, longer budget"`` continues the oracle's chosen
    policy for ``ppo_steps`` more steps; ``"PPO from the best memoryless driver"`` clones
    the tuned driver of :func:`best_memoryless` into the basis policies' architecture, then runs PPO for
    ``ppo_steps`` (the oracle's settings). Returns the learning curve (steps counted
    from the policy's start; the longer one from the oracle's own steps), the start value,
    and the final policy's returns on the scoring seeds."""
    if which not in PPO_REFERENCES:
        raise ValueError(f"which={which!r} is not one of {PPO_REFERENCES}")
    progress = config.progress
    hb = config.budget(BUDGETS)
    ob = config.budget(oracle.BUDGETS)
    params = {"which": which, "budget": asdict(hb), "oracle": oracle.oracle_params(config),
              "code": artifacts.code_key(__name__)}
    if which == PPO_REFERENCES[1]:
        tuned = tuned_drivers(config)
        params["family"] = best_memoryless(tuned)
        params["driver"] = tuned[params["family"]]["params"]

    def build(folder: Path) -> None:
        torch.set_num_threads(1)
        b = basis.load_basis(config)
        if which == PPO_REFERENCES[0]:
            policy, _ = oracle.load_oracle(config)
            init, offset = policy.state_dict(), ob.steps
        else:
            data = _driver_dataset(make_driver(params["family"], params["driver"]), hb.bc_episodes,
                                   TUNING_SEED + 1)
            policy, _, _ = basis.behaviour_clone(data, np.arange(len(data)), hb.bc_epochs, 0, held_out=0.0)
            init, offset = policy.state_dict(), 0
        budget = oracle.OracleBudget(steps=hb.ppo_steps, eval_per_context=ob.eval_per_context,
                                     checkpoints=hb.checkpoints)
        report = oracle.train_candidate(dict(b.policy_kwargs), b.gamma, init, budget, progress, str(folder), which)
        final = _load_policy(folder)
        report["curve"] = [(s + offset, v) for s, v in report["curve"]]
        report["returns"] = Evaluator(P, hb.score_per_context, b.gamma, seed=SCORING_SEED).returns(final).tolist()
        report["lengths"] = float(simulate(final, n_episodes=2 * ob.eval_per_context, seed=SCORING_SEED).lengths.mean())
        (folder / "report.json").write_text(json.dumps(report))

    return artifacts.cached("headroom-ppo", params, build, lambda f: json.loads((f / "report.json").read_text()),
                            verbose=False)


def _load_policy(folder: Path):
    return PPO.load(Path(folder) / "oracle-warm.zip", device="cpu").policy


# ---------------------------------------------------------------- the table and the line
def upper_reference(config: profiles.Config) -> dict:
    """h of eq. (4) (the mean return of the expert's records) and the expert's own mixed
    value on the scoring seeds (each context's expert on its own track)."""
    hb = config.budget(BUDGETS)
    t = table2(config)
    models = experts.load_experts(config)
    own = np.array([Evaluator((0.5, 0.5), hb.score_per_context, racing.GAMMA, seed=SCORING_SEED)
                    .returns(models[u].policy)[u] for u in (0, 1)])
    return {"h": float(t.upper[0]), "expert": stratified_mean(own, P)}


def references(config: profiles.Config, ppo: bool = True) -> dict[str, dict]:
    """Name -> mixed value with its 95% interval on the scoring seeds, for the oracle, the
    tuned drivers and (if ``ppo``) the PPO references; plus ``h`` (no interval: it is a
    number of the data). Cached: the oracle's key (which holds the basis stage and what it
    stands on), this stage's budget, the environment and the code."""
    hb = config.budget(BUDGETS)
    params = {"oracle": oracle.oracle_params(config), "budget": asdict(hb), "ppo": bool(ppo),
              "env": artifacts.env_fingerprint(racing.ENV_ID), "code": artifacts.code_key(__name__)}

    def build(folder: Path) -> None:
        (folder / "references.json").write_text(json.dumps(_references(config, hb, ppo), indent=1))

    return artifacts.cached("headroom-references", params, build,
                            lambda f: json.loads((f / "references.json").read_text()), verbose=False)


def _references(config: profiles.Config, hb: HeadroomBudget, ppo: bool) -> dict[str, dict]:
    policy, _ = oracle.load_oracle(config)
    score = Evaluator(P, hb.score_per_context, racing.GAMMA, seed=SCORING_SEED)
    out = {"oracle (PPO, chapter 07)": stratified_mean(score.returns(policy), P)}
    tuned = tuned_drivers(config)
    for family in MEMORYLESS:
        out[f"driver, {family}"] = stratified_mean(np.array(tuned[family]["returns"]), P)
    out[WITH_MEMORY] = stratified_mean(np.array(tuned["memory"]["returns"]), P)
    if ppo:
        artifacts.prebuild([(ppo_reference, (which, config)) for which in PPO_REFERENCES], config.jobs)
        for which in PPO_REFERENCES:
            out[which] = stratified_mean(np.array(ppo_reference(which, config)["returns"]), P)
    up = upper_reference(config)
    out["expert, sees U"] = up["expert"]
    out["h, eq. (4)"] = {"value": up["h"], "lo": math.nan, "hi": math.nan, "se": math.nan, "n": 0}
    return out


CONTEXT_AWARE = ("expert, sees U", "h, eq. (4)")
"""rows of :func:`references` that are not context-unaware policies"""
WITH_MEMORY = "driver with memory"
"""the row of :func:`references` that is context-unaware but remembers: outside Problem 1's class"""
OUTSIDE_CLASS = (*CONTEXT_AWARE, WITH_MEMORY)
"""rows of :func:`references` outside the learner's class (context-unaware and memoryless)"""


def reference_line(refs: Mapping[str, dict]) -> tuple[str, float]:
    """The strongest reference inside the learner's class (context-unaware and
    memoryless: every row but :data:`OUTSIDE_CLASS`): ``(name, value)``."""
    cands = {k: v["value"] for k, v in refs.items() if k not in OUTSIDE_CLASS}
    if not cands:
        raise ValueError("references hold no memoryless context-unaware policy")
    best = max(cands, key=cands.get)
    return best, float(cands[best])
