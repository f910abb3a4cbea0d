"""Headroom: how much better than the basis policies can a context-unaware learner do?

The oracle of :mod:`companion.oracle` (PPO, chapter 07) is one context-unaware policy,
not the best one. This module sets it beside:

- the upper reference h = E[V] of Theorem 1, eq. (4) of Liu et al. (2021): the mean
  return of the expert's records. If the expert is optimal in each context, no policy
  that does not see U can beat it in any context, so none can beat it on average: h
  bounds every context-unaware learner. That is an argument under the assumption, not a
  measurement: a policy above h would show that the expert was not optimal;
- scripted drivers that read the track from their sensors (:mod:`companion.drivers`):
  :func:`~companion.drivers.wall_follower` decides from the current observation alone,
  :class:`~companion.drivers.MemoryDriver` may remember what it has seen. Each is tuned
  over a small grid on seeds that no method is scored on (:data:`TUNING_SEED`), then
  scored on the evaluation seeds of :class:`companion.rollout.Evaluator`;
- PPO with a longer budget (the oracle's chosen policy trained further) and PPO started
  from the tuned memoryless driver (behaviour-cloned into the SB3 policy, then PPO).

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

from . import artifacts, basis, drivers, experts, oracle, profiles, racing
from .racing import P_STRAIGHT
from .rollout import Evaluator, run, simulate
from .table2 import table2

P = (P_STRAIGHT, 1.0 - P_STRAIGHT)
TUNING_SEED = 60_000
"""first seed of the episodes that tune the drivers' parameters: no method is scored on them"""
SCORING_SEED = oracle.SCORING_SEED
"""first seed of the scoring episodes (``rollout.Evaluator``'s default)"""
GRIDS: dict[str, dict[str, tuple]] = {
    "memoryless": {"v_open": (1.0, 1.25), "balance": (0.04, 0.08, 0.12)},
    "memory": {"v_start": (1.0, 1.25), "d_switch": (16.0, 18.0), "balance": (0.08, 0.12)},
}
"""driver -> parameter -> values tried (every combination)"""
FACTORIES: dict[str, Callable[..., Callable[[np.ndarray], int]]] = {
    "memoryless": drivers.wall_follower, "memory": drivers.memory_driver}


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


def mixed(returns: np.ndarray, p=P, level: float = 0.95) -> dict[str, float]:
    """Stratified mixed value of returns (n_contexts, n) weighted by ``p``, with its
    normal ``level`` interval: ``value``, ``lo``, ``hi``, ``se``, ``n`` per context."""
    r, w = np.asarray(returns, float), np.asarray(p, float)
    if r.ndim != 2 or r.shape[0] != len(w) or r.shape[1] < 2:
        raise ValueError(f"returns must have shape ({len(w)}, n >= 2), got {r.shape}")
    v = float(w @ r.mean(axis=1))
    se = float(np.sqrt(np.sum(w ** 2 * r.var(axis=1, ddof=1) / r.shape[1])))
    z = float(np.sqrt(2) * _erfinv(level))
    return {"value": v, "lo": v - z * se, "hi": v + z * se, "se": se, "n": int(r.shape[1]),
            **{f"U={u}": float(m) for u, m in enumerate(r.mean(axis=1))}}


def _erfinv(level: float) -> float:
    from scipy.special import erfinv
    return float(erfinv(level))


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


def _grid(name: str) -> list[dict]:
    if name not in GRIDS:
        raise ValueError(f"driver={name!r} is not one of {tuple(GRIDS)}")
    keys = list(GRIDS[name])
    return [dict(zip(keys, values)) for values in itertools.product(*GRIDS[name].values())]


def make_driver(name: str, params: Mapping) -> Callable[[], Callable[[np.ndarray], int]]:
    """A factory of fresh drivers ``name`` (``"memoryless"`` or ``"memory"``) with ``params``."""
    if name not in FACTORIES:
        raise ValueError(f"driver={name!r} is not one of {tuple(FACTORIES)}")
    return lambda: FACTORIES[name](**params)


def _profile_budget(profile):
    name = profiles.current(profile)
    return name, profiles.select(BUDGETS, name)


def tuned_drivers(profile: str | None = None) -> dict[str, dict]:
    """Per driver: its grid with the tuning value of each point, the chosen parameters,
    and the chosen driver's returns on the scoring seeds (cached)."""
    name, hb = _profile_budget(profile)
    params = {"grids": GRIDS, "tune": hb.tune_per_context, "score": hb.score_per_context,
              "seeds": [TUNING_SEED, SCORING_SEED], "p": P, "env": artifacts.env_fingerprint(racing.ENV_ID),
              "code": artifacts.code_key(__name__)}

    def build(folder: Path) -> None:
        out = {}
        for driver in GRIDS:
            grid = [{"params": g, "tuning_value": float(P @ driver_returns(make_driver(driver, g),
                                                                           hb.tune_per_context, TUNING_SEED)
                                                        .mean(axis=1))} for g in _grid(driver)]
            chosen = max(grid, key=lambda row: row["tuning_value"])["params"]
            scored = driver_returns(make_driver(driver, chosen), hb.score_per_context, SCORING_SEED)
            out[driver] = {"grid": grid, "params": chosen, "returns": scored.tolist()}
        (folder / "drivers.json").write_text(json.dumps(out, indent=1))

    return artifacts.cached("headroom-drivers", params, build,
                            lambda f: json.loads((f / "drivers.json").read_text()), verbose=False)


# ---------------------------------------------------------------- PPO references
PPO_REFERENCES = ("PPO, longer budget", "PPO from the memoryless driver")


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


def ppo_reference(which: str, profile: str | None = None, progress: bool = False) -> dict:
    """One PPO reference (cached): ``"PPO, longer budget"`` continues the oracle's chosen
    policy for ``ppo_steps`` more steps; ``"PPO from the memoryless driver"`` clones the
    tuned memoryless driver into the basis policies' architecture, then runs PPO for
    ``ppo_steps`` (the oracle's settings). Returns the learning curve (steps counted
    from the policy's start; the longer one from the oracle's own steps), the start value,
    and the final policy's returns on the scoring seeds."""
    if which not in PPO_REFERENCES:
        raise ValueError(f"which={which!r} is not one of {PPO_REFERENCES}")
    name, hb = _profile_budget(profile)
    ob = profiles.select(oracle.BUDGETS, name)
    params = {"which": which, "budget": asdict(hb), "oracle": oracle.oracle_params(name),
              "code": artifacts.code_key(__name__)}
    if which == PPO_REFERENCES[1]:
        params["driver"] = tuned_drivers(name)["memoryless"]["params"]

    def build(folder: Path) -> None:
        torch.set_num_threads(1)
        b = basis.load_basis(name)
        if which == PPO_REFERENCES[0]:
            policy, _ = oracle.load_oracle(name, progress=progress)
            init, offset = policy.state_dict(), ob.steps
        else:
            data = _driver_dataset(make_driver("memoryless", params["driver"]), hb.bc_episodes, TUNING_SEED + 1)
            policy, _, _ = basis.behaviour_clone(data, np.arange(len(data)), hb.bc_epochs, 0, held_out=0.0)
            init, offset = policy.state_dict(), 0
        budget = oracle.OracleBudget(steps=hb.ppo_steps, eval_per_context=ob.eval_per_context,
                                     checkpoints=hb.checkpoints)
        report = oracle._train_candidate(dict(b.policy_kwargs), b.gamma, init, budget, progress, str(folder), which)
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
def upper_reference(profile: str | None = None) -> dict:
    """h of eq. (4) (the mean return of the expert's records) and the expert's own mixed
    value on the scoring seeds (each context's expert on its own track)."""
    name, hb = _profile_budget(profile)
    t = table2(name)
    models = experts.load_experts(name)
    own = np.array([Evaluator((0.5, 0.5), hb.score_per_context, racing.GAMMA, seed=SCORING_SEED)
                    .returns(models[u].policy)[u] for u in (0, 1)])
    return {"h": float(t.upper[0]), "expert": mixed(own)}


def references(profile: str | None = None, ppo: bool = True, progress: bool = False) -> dict[str, dict]:
    """Name -> mixed value with its 95% interval on the scoring seeds, for the oracle, the
    tuned drivers and (if ``ppo``) the PPO references; plus ``h`` (no interval: it is a
    number of the data). Cached: the oracle's key (which holds the basis stage and what it
    stands on), this stage's budget, the environment and the code."""
    name, hb = _profile_budget(profile)
    params = {"oracle": oracle.oracle_params(name), "budget": asdict(hb), "ppo": bool(ppo),
              "env": artifacts.env_fingerprint(racing.ENV_ID), "code": artifacts.code_key(__name__)}

    def build(folder: Path) -> None:
        (folder / "references.json").write_text(json.dumps(_references(name, hb, ppo, progress), indent=1))

    return artifacts.cached("headroom-references", params, build,
                            lambda f: json.loads((f / "references.json").read_text()), verbose=False)


def _references(name: str, hb: HeadroomBudget, ppo: bool, progress: bool) -> dict[str, dict]:
    policy, _ = oracle.load_oracle(name, progress=progress)
    score = Evaluator(P, hb.score_per_context, racing.GAMMA, seed=SCORING_SEED)
    out = {"oracle (PPO, chapter 07)": mixed(score.returns(policy))}
    tuned = tuned_drivers(name)
    out["driver, memoryless"] = mixed(np.array(tuned["memoryless"]["returns"]))
    out["driver with memory"] = mixed(np.array(tuned["memory"]["returns"]))
    if ppo:
        artifacts.prebuild([(ppo_reference, (which, name)) for which in PPO_REFERENCES], profiles.jobs())
        for which in PPO_REFERENCES:
            out[which] = mixed(np.array(ppo_reference(which, name, progress)["returns"]))
    up = upper_reference(name)
    out["expert, sees U"] = up["expert"]
    out["h, eq. (4)"] = {"value": up["h"], "lo": math.nan, "hi": math.nan, "se": math.nan, "n": 0}
    return out


CONTEXT_AWARE = ("expert, sees U", "h, eq. (4)")
"""rows of :func:`references` that are not context-unaware policies"""


def reference_line(refs: Mapping[str, dict]) -> tuple[str, float]:
    """The strongest context-unaware reference: ``(name, value)``."""
    cands = {k: v["value"] for k, v in refs.items() if k not in CONTEXT_AWARE}
    if not cands:
        raise ValueError("references hold no context-unaware policy")
    best = max(cands, key=cands.get)
    return best, float(cands[best])


def gap_closed(final: np.ndarray, best_basis: float, line: float) -> np.ndarray:
    """Per trial, the share of the gap from the best basis policy to the reference line
    that the output policy closes: (final - best_basis) / (line - best_basis)."""
    if not line > best_basis:
        raise ValueError(f"the reference line {line} must lie above the best basis policy {best_basis}")
    return (np.asarray(final, float) - best_basis) / (line - best_basis)


def steps_to(curve, level: float) -> float:
    """The first training step of a learning curve [(steps, value), ...] at which the
    value reaches ``level``; ``inf`` if it never does."""
    for steps, value in curve:
        if value >= level:
            return float(steps)
    return math.inf


def halfway(curve, best_basis: float, line: float, mean_length: float) -> dict:
    """What closing half the gap from the best basis policy to the reference line takes
    along a PPO learning curve: the ``level`` halfway, the first ``steps`` at which the
    curve reaches it (``inf`` if it never does within the curve) and the same in
    episodes (steps / ``mean_length``, the mean episode length of the trained policy)."""
    if not mean_length > 0:
        raise ValueError(f"mean_length={mean_length} must be > 0")
    level = best_basis + 0.5 * (line - best_basis)
    steps = steps_to(curve, level)
    return {"level": float(level), "steps": steps, "episodes": steps / mean_length,
            "budget": float(max(s for s, _ in curve)), "reached": math.isfinite(steps)}


def episode_length(policy, n: int = 40) -> float:
    """Mean episode length (steps) of ``policy`` with U ~ P(U) on the scoring seeds."""
    return float(simulate(policy, n_episodes=n, seed=SCORING_SEED).lengths.mean())
