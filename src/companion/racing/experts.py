"""Context-aware PPO experts and the expert dataset tau_D (Sec. 2.2 and Sec. 4).

The paper trains one PPO policy per track, each on its own track only; together they
are the context-aware expert pi_e*(s, a, U). The expert then drives N = 300 episodes,
U ~ P(U) drawn afresh each time, and the record tau_i = (s_0, a_0, ..., V_i) of every
episode goes into tau_D -- without U. Here:

- :func:`load_experts` trains (or loads from the cache) ``{0: PPO, 1: PPO}`` and raises
  :class:`ExpertUnreliable` if an expert does not finish its own track reliably;
- :func:`load_dataset` rolls out the dataset; the :class:`ExpertDataset` it returns has
  no context field at all. The hidden contexts are written to a separate file that only
  :func:`load_hidden_contexts`, a diagnostic, reads; no learner code calls it.

Dataset actions are *sampled* from each expert's action distribution, not its argmax:
the paper's expert only "approximately solves" the problem (Sec. 2.1), the samples give
the clustering and behaviour cloning varied trajectories, and the basis policies that
clone this distribution are then evaluated the same way (see :mod:`companion.racing.basis`).
"""

from __future__ import annotations

import itertools
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from joblib import Parallel, delayed
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv
from tqdm.auto import tqdm

from companion.pipeline import artifacts, profiles
from companion.racing.env import ENV_ID, P_STRAIGHT
from companion.racing import drivers
from companion.racing.rollout import episode_seed, run, simulate, task_gamma


@dataclass(frozen=True)
class ExpertBudget:
    """What the expert stage spends under one profile, and the rule that accepts an expert.

    An expert is accepted on its own track alone (the rule was added after the seed-0
    headline results had been read, when a crawling expert was found; it reads nothing
    downstream, and the draws at other pipeline seeds test it out of sample): it
    finishes at least ``min_finish_rate`` of ``eval_episodes`` episodes, and its mean
    return there is at most ``margin`` below the track's reference, the best scripted
    driver that knows the track (:func:`track_references`). PPO runs are trained with
    seeds ``seed, seed + 1, ...``; the expert is the first run that the rule accepts, up to
    ``max_runs``. No run is chosen by what it leads to downstream (Table 2, the trap)."""

    timesteps: tuple[int, int]
    """PPO environment steps of each run, for the expert of context 0 (straight) and 1 (curved)"""
    max_runs: tuple[int, int]
    """the most PPO runs per expert; if none is accepted, the expert is the run with the
    best mean return on its own track, and it is reported as not accepted"""
    eval_episodes: int
    """episodes on its own track that judge a run"""
    min_finish_rate: float
    """share of those episodes that must reach the finish line"""
    margin: float
    """how far below its track's reference a run's mean return may lie (return units)"""
    n_episodes: int
    """expert episodes in the dataset tau_D (the paper: 300)"""
    seed: int = 0
    """seed of PPO, of the context draws and of the dataset's rollouts"""

    def __post_init__(self):
        if len(self.timesteps) != 2 or min(self.timesteps) < 1:
            raise ValueError(f"timesteps={self.timesteps} must be two positive step counts")
        if len(self.max_runs) != 2 or min(self.max_runs) < 1:
            raise ValueError(f"max_runs={self.max_runs} must be two positive numbers of PPO runs")
        if not self.margin >= 0:
            raise ValueError(f"margin={self.margin} must be >= 0")
        if self.eval_episodes < 1:
            raise ValueError(f"eval_episodes={self.eval_episodes} must be >= 1")
        if not 0.0 <= self.min_finish_rate <= 1.0:
            raise ValueError(f"min_finish_rate={self.min_finish_rate} must be in [0, 1]")
        if self.n_episodes < 2:
            raise ValueError(f"n_episodes={self.n_episodes} must be >= 2")


BUDGETS = {
    "ci": ExpertBudget(timesteps=(49_152, 196_608), max_runs=(1, 2), eval_episodes=40, min_finish_rate=0.95,
                       margin=0.15, n_episodes=120),
    "full": ExpertBudget(timesteps=(98_304, 327_680), max_runs=(4, 6), eval_episodes=200, min_finish_rate=0.95,
                         margin=0.05, n_episodes=300),
}
"""The full profile's margin, 0.05, is a tenth of the straight track's reference return;
the ci profile's experts train a third as long and are held to a looser 0.15."""

TUNING_SEED = 70_000
"""first reset seed of the episodes on which the curved track's reference driver is tuned"""
CURVED_GRID = {"v_target": (0.75, 1.0, 1.25), "balance": (0.04, 0.08, 0.12)}
"""the wall followers (:func:`companion.racing.drivers.wall_follower`) tried as the
curved track's reference"""

N_ENVS = 8
"""environment copies per PPO rollout (a DummyVecEnv: one process, one torch thread)"""
PPO_KWARGS: dict = dict(n_steps=256, batch_size=256, n_epochs=10, learning_rate=3e-4,
                        gae_lambda=0.95, clip_range=0.2, ent_coef=0.0)
"""PPO settings shared by both experts; gamma is the environment's GAMMA.

SB3's defaults except for the batching (the "fast" preset of benchmarks/calibrate_racing.py):
8 copies x 256 steps make the same 2,048-step rollout as SB3's 1 x 2,048, but the policy
acts on 8 observations at once and an epoch takes 8 minibatches of 256 instead of 32 of
64, several times the steps per second on this machine. On the curved track the outcome
depends on the seed (some runs settle into a slow, safe lap), hence ``runs`` per expert."""
POLICY_KWARGS: dict = dict(net_arch=dict(pi=[64, 64], vf=[64, 64]))
"""The actor-critic architecture of the experts and of every basis policy."""


class ExpertUnreliable(RuntimeError):
    """An expert that does not reach its own track's finish reliably: never used."""


def env_gamma(env_id: str) -> float:
    """The discount factor gamma of the return V of the task ``env_id``."""
    return task_gamma(gym.make(env_id))


def finished_flag(info: dict) -> bool:
    """Did the episode that produced ``info`` reach the finish line?"""
    return bool(info.get("finished", False))


class ForcedContext(gym.Wrapper):
    """Every reset forces the context U (an expert trains on its own track only)."""

    def __init__(self, env: gym.Env, context: int):
        super().__init__(env)
        self.context = int(context)

    def reset(self, *, seed=None, options=None):
        return self.env.reset(seed=seed, options={**(options or {}), "context": self.context})


class _Curve(BaseCallback):
    """Records (timestep, discounted return, finished) of every training episode."""

    def __init__(self, gamma: float, total: int, desc: str, progress: bool):
        super().__init__()
        self.gamma, self.rows = gamma, []
        self.bar = tqdm(total=total, desc=desc, disable=not progress, leave=False)

    def _on_training_start(self) -> None:
        n = self.training_env.num_envs
        self.acc, self.disc = np.zeros(n), np.ones(n)

    def _on_step(self) -> bool:
        r, dones, infos = self.locals["rewards"], self.locals["dones"], self.locals["infos"]
        self.acc += self.disc * r
        self.disc *= self.gamma
        for j in np.flatnonzero(dones):
            self.rows.append((self.num_timesteps, self.acc[j], float(finished_flag(infos[j]))))
            self.acc[j], self.disc[j] = 0.0, 1.0
        self.bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        self.bar.close()


def train_expert(context: int, timesteps: int, seed: int, env_id: str = ENV_ID,
                 ppo_kwargs: dict | None = None, progress: bool = False) -> tuple[PPO, np.ndarray]:
    """Train the PPO expert pi_e*(., ., U=context) on its own track only (Sec. 4).

    :returns: the model and its learning curve, rows (timestep, V of the episode, finished).
    """
    torch.set_num_threads(1)
    gamma = env_gamma(env_id)
    venv = DummyVecEnv([lambda: ForcedContext(gym.make(env_id, p_straight=P_STRAIGHT), context)] * N_ENVS)
    model = PPO("MlpPolicy", venv, gamma=gamma, seed=seed, device="cpu", verbose=0,
                policy_kwargs=POLICY_KWARGS, **(PPO_KWARGS if ppo_kwargs is None else ppo_kwargs))
    curve = _Curve(gamma, timesteps, f"expert U={context}", progress)
    model.learn(total_timesteps=timesteps, callback=curve)
    return model, np.array(curve.rows, dtype=float).reshape(-1, 3)


# ---------------------------------------------------------------- cached stages
def _params(budget: ExpertBudget, env_id: str) -> dict:
    return {"budget": asdict(budget) | {"n_episodes": None}, "ppo": PPO_KWARGS, "n_envs": N_ENVS,
            "policy": POLICY_KWARGS, "env": artifacts.env_fingerprint(env_id), "p_straight": P_STRAIGHT,
            "gamma": env_gamma(env_id), "code": artifacts.code_key(__name__)}


@dataclass(frozen=True)
class Experts:
    """The chosen expert per context, its learning curve and check, and every PPO run."""

    models: dict[int, PPO]
    curves: dict[int, np.ndarray]
    """per context, the chosen run's (timestep, V, finished) of every training episode"""
    report: dict[int, dict]
    """per context, the chosen run on its own track over ``episodes`` evaluation episodes:
    finish rate, mean return and steps with sampled actions (as in the dataset;
    "finish_rate" is checked against "threshold"), the same with greedy (argmax) actions,
    and its "seed" """
    runs: dict[int, list[dict]]
    """per context, the same report for every PPO run (the chosen one included)"""
    run_curves: dict[int, list[np.ndarray]]
    chosen: dict[int, int]
    """per context, the index of the chosen run in ``runs`` (the first accepted one)"""
    references: dict[int, dict | None]
    """per context, the track's reference driver and its mean return (:func:`track_references`)"""

    def accepted(self, u: int) -> bool:
        """Whether the expert of context ``u`` meets the acceptance rule (else no run did)."""
        return accepted(self.report[u])

    def runs_needed(self, u: int) -> int:
        """How many PPO runs it took to find the expert of context ``u`` (its run's index + 1)."""
        return self.chosen[u] + 1


def run_seed(budget: ExpertBudget, u: int, j: int) -> int:
    """The PPO seed of run ``j`` of the expert for context ``u``."""
    return budget.seed + j


def eval_seed(budget: ExpertBudget, u: int) -> int:
    """The first reset seed of the episodes on its own track that judge the runs of expert ``u``."""
    return budget.seed + 10_000 * (u + 1)


def _driver_returns(driver, env_id: str, n: int, context: int, seed: int) -> np.ndarray:
    """Returns of a scripted ``driver`` (observation -> action) on the episodes that
    :func:`companion.racing.rollout.simulate` drives with the same ``seed`` and ``context``."""
    envs = [gym.make(env_id, p_straight=P_STRAIGHT) for _ in range(min(16, n))]
    starts = [(episode_seed(seed, e), {"context": int(context)}) for e in range(n)]
    return run(envs, starts, lambda obs, ids: [driver(o) for o in obs], task_gamma(envs[0])).returns


def track_references(budget: ExpertBudget, env_id: str = ENV_ID) -> dict[int, dict]:
    """Per track, the best scripted driver that knows the track, scored on the episodes
    that judge the experts' runs: the straight track's is
    :func:`~companion.racing.drivers.straight_driver` (full speed ahead); the curved
    track's is the best wall follower of :data:`CURVED_GRID`, tuned on other episodes
    (:data:`TUNING_SEED`). Such a driver is context-aware by construction (it is picked
    per track), as the paper's expert is. An environment without the racing track's
    observations has no reference (None): its runs are judged by their finish rate alone."""
    if env_id != ENV_ID:
        return {0: None, 1: None}
    tune = max(10, budget.eval_episodes // 4)
    grid = [dict(zip(CURVED_GRID, v)) for v in itertools.product(*CURVED_GRID.values())]
    tuned = max(grid, key=lambda g: float(_driver_returns(drivers.wall_follower(**g), env_id, tune, 1,
                                                          TUNING_SEED).mean()))
    out = {}
    for u, (name, driver) in enumerate((("straight_driver", drivers.straight_driver),
                                        (f"wall_follower({', '.join(f'{k}={v:g}' for k, v in tuned.items())})",
                                         drivers.wall_follower(**tuned)))):
        r = _driver_returns(driver, env_id, budget.eval_episodes, u, eval_seed(budget, u))
        out[u] = {"driver": name, "mean_return": float(r.mean())}
    return out


def accepted(rep: dict) -> bool:
    """The acceptance rule of :class:`ExpertBudget` on a run's report."""
    ok = rep["finish_rate"] >= rep["threshold"]
    return bool(ok and (rep["reference"] is None or rep["mean_return"] >= rep["reference"] - rep["margin"]))


def _build_experts(budget: ExpertBudget, env_id: str, jobs: int, progress: bool):
    refs = {}

    def one(u: int, j: int, folder: Path) -> None:
        model, curve = train_expert(u, budget.timesteps[u], run_seed(budget, u, j), env_id, progress=progress)
        ev, greedy = (simulate(model.policy, env_id, budget.eval_episodes, context=u, sample=sample,
                               seed=eval_seed(budget, u)) for sample in (True, False))
        other = simulate(model.policy, env_id, budget.eval_episodes, context=1 - u,
                         seed=budget.seed + 10_000 * (u + 1) + 5_000)
        model.save(folder / f"expert_{u}_{j}.zip")
        np.save(folder / f"curve_{u}_{j}.npy", curve)
        (folder / f"report_{u}_{j}.json").write_text(json.dumps({
            "seed": run_seed(budget, u, j), "finish_rate": float(ev.finished.mean()), "mean_return": float(ev.returns.mean()),
            "mean_steps": float(ev.lengths.mean()), "episodes": budget.eval_episodes,
            "threshold": budget.min_finish_rate, "greedy_finish_rate": float(greedy.finished.mean()),
            "greedy_mean_return": float(greedy.returns.mean()), "greedy_mean_steps": float(greedy.lengths.mean()),
            "other_finish_rate": float(other.finished.mean()), "other_mean_return": float(other.returns.mean()),
            "reference": None if refs[u] is None else refs[u]["mean_return"], "margin": budget.margin}))

    def build(folder: Path) -> None:
        refs.update(track_references(budget, env_id))
        (folder / "references.json").write_text(json.dumps(refs))
        n_jobs, trained, choice = jobs, {0: 0, 1: 0}, {}
        while len(choice) < 2:
            # the next runs of each expert still without an accepted run, the longest first, so
            # that the short ones fill the processes at the end; which run is chosen does not
            # depend on how many run at once (the first accepted seed)
            open_ = [u for u in (0, 1) if u not in choice]
            per = max(1, n_jobs // len(open_))
            batch = [(u, j) for u in open_ for j in range(trained[u], min(trained[u] + per, budget.max_runs[u]))]
            batch.sort(key=lambda r: (-budget.timesteps[r[0]], r[1]))
            Parallel(n_jobs=min(n_jobs, len(batch)))(delayed(one)(u, j, folder) for u, j in batch)
            for u in open_:
                trained[u] = max([trained[u]] + [j + 1 for v, j in batch if v == u])
                reps = [json.loads((folder / f"report_{u}_{j}.json").read_text()) for j in range(trained[u])]
                ok = [j for j, r in enumerate(reps) if accepted(r)]
                if ok:
                    choice[u] = ok[0]
                elif trained[u] >= budget.max_runs[u]:   # none accepted: the best on its own track
                    choice[u] = max(range(len(reps)), key=lambda j: (reps[j]["finish_rate"] >= reps[j]["threshold"],
                                                                     reps[j]["mean_return"]))
        (folder / "choice.json").write_text(json.dumps(choice))
    return build


def _load_experts(folder: Path) -> Experts:
    choice = {int(u): j for u, j in json.loads((folder / "choice.json").read_text()).items()}
    n = {u: len(list(folder.glob(f"report_{u}_*.json"))) for u in (0, 1)}
    runs = {u: [json.loads((folder / f"report_{u}_{j}.json").read_text()) for j in range(n[u])] for u in (0, 1)}
    curves = {u: [np.load(folder / f"curve_{u}_{j}.npy") for j in range(n[u])] for u in (0, 1)}
    refs = {int(u): r for u, r in json.loads((folder / "references.json").read_text()).items()}
    return Experts(models={u: PPO.load(folder / f"expert_{u}_{choice[u]}.zip", device="cpu") for u in (0, 1)},
                   curves={u: curves[u][choice[u]] for u in (0, 1)},
                   report={u: runs[u][choice[u]] for u in (0, 1)}, runs=runs, run_curves=curves, chosen=choice,
                   references=refs)


def expert_bundle(config: profiles.Config, *, budget: ExpertBudget | None = None, env_id: str = ENV_ID) -> Experts:
    """The cached :class:`Experts` (``budget``, if given, instead of ``config``'s, which then
    says only how to run); raises :class:`ExpertUnreliable` naming a failed expert."""
    budget = budget or config.budget(BUDGETS)
    bundle = artifacts.cached("experts", _params(budget, env_id),
                              _build_experts(budget, env_id, config.jobs, config.progress),
                              _load_experts, verbose=False)
    for u, rep in bundle.report.items():
        if rep["finish_rate"] < rep["threshold"]:
            raise ExpertUnreliable(
                f"expert for context U={u} finished {rep['finish_rate']:.1%} of {rep['episodes']} episodes on "
                f"its own track, below the threshold {rep['threshold']:.0%}, in the best of "
                f"{len(bundle.runs[u])} PPO run(s) of {budget.timesteps[u]} steps")
    return bundle


def load_experts(config: profiles.Config, **kw) -> dict[int, PPO]:
    """``{0: PPO, 1: PPO}``: the context-aware expert pi_e*, cached (see :func:`expert_bundle`)."""
    return expert_bundle(config, **kw).models


# ---------------------------------------------------------------- the expert dataset tau_D
@dataclass(frozen=True)
class ExpertDataset:
    """tau_D = {tau_1, ..., tau_N} as the learner receives it (Sec. 2.2): no context field.

    Episode i has ``observations[i]`` (T_i, d) -- the states s_t at which the actions were
    taken --, ``actions[i]`` (T_i,), ``rewards[i]`` (T_i,) and ``returns[i]`` = V_i.
    """

    observations: tuple[np.ndarray, ...]
    actions: tuple[np.ndarray, ...]
    rewards: tuple[np.ndarray, ...]
    returns: np.ndarray
    gamma: float

    def __len__(self) -> int:
        return len(self.returns)

    @property
    def lengths(self) -> np.ndarray:
        return np.array([len(a) for a in self.actions])


def check_p(p: float) -> float:
    """``p`` as a float if it is a probability strictly between 0 and 1, else ``ValueError``."""
    if isinstance(p, bool) or not isinstance(p, (int, float, np.floating)) or not 0.0 < float(p) < 1.0:
        raise ValueError(f"p_straight={p!r} must be a probability in (0, 1): both tracks must occur")
    return float(p)


def dataset_params(budget: ExpertBudget, env_id: str, p_straight: float = P_STRAIGHT) -> dict:
    """The key of tau_D drawn with P(U = 0) = ``p_straight``."""
    return {"experts": _params(budget, env_id), "n_episodes": budget.n_episodes, "seed": budget.seed,
            "p_straight": check_p(p_straight)}


def _build_dataset(config: profiles.Config, budget: ExpertBudget, env_id: str, p_straight: float):
    progress = config.progress

    def build(folder: Path) -> None:
        experts = load_experts(config, budget=budget, env_id=env_id)
        # U_i = 0 iff u_i < P(U = 0), with the same uniforms u_i at every P(U): the datasets of
        # two values of P(U) differ only in the episodes whose context the threshold moves
        hidden = (np.random.default_rng([budget.seed, 7]).random(budget.n_episodes) >= p_straight).astype(np.int64)
        episodes: list = [None] * budget.n_episodes
        for u in (0, 1):   # U ~ P(U) per episode, then the expert for U drives
            ids = np.flatnonzero(hidden == u)
            ro = simulate(experts[u].policy, env_id, seed=budget.seed + 1, context=u, sample=True,
                          keep=True, episode_ids=ids, progress=progress)
            if np.any(ro.contexts != u):
                raise RuntimeError(f"the environment ignored the forced context U={u}")
            for k, i in enumerate(ids):   # the states s_0 .. s_{T-1} at which the actions were taken
                episodes[i] = (ro.observations[k][:-1], ro.actions[k], ro.rewards[k], ro.returns[k])
        obs, act, rew, ret = zip(*episodes)
        np.savez(folder / "dataset.npz", observations=np.concatenate(obs), actions=np.concatenate(act),
                 rewards=np.concatenate(rew), offsets=np.cumsum([0] + [len(a) for a in act]),
                 returns=np.array(ret), gamma=env_gamma(env_id))
        np.save(folder / "hidden_contexts.npy", hidden)   # kept apart: diagnostics only
    return build


def _dataset_folder(config: profiles.Config, budget, env_id, p_straight=P_STRAIGHT) -> Path:
    budget = budget or config.budget(BUDGETS)
    return artifacts.cached("dataset", dataset_params(budget, env_id, p_straight),
                            _build_dataset(config, budget, env_id, check_p(p_straight)), lambda f: f,
                            verbose=False)


def load_dataset(config: profiles.Config, *, budget: ExpertBudget | None = None, env_id: str = ENV_ID,
                 p_straight: float = P_STRAIGHT) -> ExpertDataset:
    """The expert dataset tau_D (cached; trains the experts first if needed). No context in it.
    ``p_straight`` re-draws it with another P(U = 0), the experts unchanged (chapter 08);
    ``budget``, if given, replaces ``config``'s."""
    with np.load(_dataset_folder(config, budget, env_id, p_straight) / "dataset.npz") as z:
        cut = z["offsets"][1:-1]
        split = [tuple(np.split(z[k], cut)) for k in ("observations", "actions", "rewards")]
        return ExpertDataset(*split, returns=z["returns"].copy(), gamma=float(z["gamma"]))


def load_hidden_contexts(config: profiles.Config, *, budget: ExpertBudget | None = None,
                         env_id: str = ENV_ID, p_straight: float = P_STRAIGHT) -> np.ndarray:
    """DIAGNOSTIC ONLY: the hidden context U of each dataset episode.

    The learner never sees these; they exist to score the clustering (adjusted Rand
    index) and to colour figures. No learner code may call this function.
    """
    return np.load(_dataset_folder(config, budget, env_id, p_straight=p_straight) / "hidden_contexts.npy")


def track_returns(policies: dict, episodes: int, seed: int, env_id: str = ENV_ID) -> dict[str, list[list[float]]]:
    """Diagnostic: each policy (name -> policy) driven ``episodes`` times on each track, U
    forced; name -> per track u, [mean V, finish rate]. Not something the learner can do."""
    return {name: [[float(r.returns.mean()), float(r.finished.mean())] for u in (0, 1)
                   for r in [simulate(pol, env_id, episodes, seed=seed + u, context=u)]]
            for name, pol in policies.items()}


TRACK_NAMES = {0: "straight", 1: "curved"}
"""The tracks' names, by context U."""
