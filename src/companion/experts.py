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
clone this distribution are then evaluated the same way (see :mod:`companion.basis`).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv
from tqdm.auto import tqdm

from . import artifacts, profiles

ENV_ID = "companion/ContextRacing-v0"
P_STRAIGHT = 0.7
"""P(U = 0), the share of straight tracks (Sec. 4)."""


@dataclass(frozen=True)
class ExpertBudget:
    """What the expert stage spends under one profile."""

    timesteps: tuple[int, int]
    """PPO environment steps for the expert of context 0 (straight) and 1 (curved)"""
    runs: tuple[int, int]
    """PPO runs per expert, seeds ``seed, seed + 1, ...``; the expert is the reliable run
    with the best mean return on its own track"""
    eval_episodes: int
    """episodes on its own track that decide whether an expert is reliable"""
    min_finish_rate: float
    """share of those episodes that must reach the finish line (else ExpertUnreliable)"""
    n_episodes: int
    """expert episodes in the dataset tau_D (the paper: 300)"""
    seed: int = 0
    """seed of PPO, of the context draws and of the dataset's rollouts"""

    def __post_init__(self):
        if len(self.timesteps) != 2 or min(self.timesteps) < 1:
            raise ValueError(f"timesteps={self.timesteps} must be two positive step counts")
        if len(self.runs) != 2 or min(self.runs) < 1:
            raise ValueError(f"runs={self.runs} must be two positive numbers of PPO runs")
        if self.eval_episodes < 1:
            raise ValueError(f"eval_episodes={self.eval_episodes} must be >= 1")
        if not 0.0 <= self.min_finish_rate <= 1.0:
            raise ValueError(f"min_finish_rate={self.min_finish_rate} must be in [0, 1]")
        if self.n_episodes < 2:
            raise ValueError(f"n_episodes={self.n_episodes} must be >= 2")


BUDGETS = {
    "ci": ExpertBudget(timesteps=(49_152, 196_608), runs=(1, 4), eval_episodes=40, min_finish_rate=0.95,
                       n_episodes=120),
    "full": ExpertBudget(timesteps=(98_304, 327_680), runs=(2, 4), eval_episodes=200, min_finish_rate=0.95,
                         n_episodes=300),
}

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


# ---------------------------------------------------------------- environment helpers
def _env_module(env_id: str):
    import importlib

    entry = gym.spec(env_id).entry_point
    return importlib.import_module(entry.split(":")[0] if isinstance(entry, str) else entry.__module__)


def _code_digest(source: str) -> str:
    """SHA-256 of Python source as the interpreter sees it: comments and docstrings
    dropped, so a reworded docstring keeps the cache but any change of code rebuilds."""
    import ast
    import hashlib
    import textwrap

    tree = ast.parse(textwrap.dedent(source))
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr) \
                and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str):
            node.body = body[1:] or [ast.Pass()]
    return hashlib.sha256(ast.dump(tree).encode()).hexdigest()[:16]


def env_fingerprint(env_id: str) -> dict:
    """What identifies the environment in a cache key: its id, registration kwargs, version
    and a digest of its module's code, so that any change to the environment rebuilds."""
    import inspect

    spec, module = gym.spec(env_id), _env_module(env_id)
    return {"id": env_id, "kwargs": spec.kwargs, "max_episode_steps": spec.max_episode_steps,
            "version": getattr(module, "ENV_VERSION", None), "code": _code_digest(inspect.getsource(module))}


def code_hash(*objects) -> str:
    """Digest of the code of the functions/classes that build an artifact (part of its key)."""
    import inspect

    return _code_digest("\n".join(inspect.getsource(o) for o in objects))


def env_gamma(env_id: str) -> float:
    """The discount factor gamma of the return V (``GAMMA`` of the environment's module)."""
    return float(_env_module(env_id).GAMMA)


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


@dataclass
class Rollouts:
    """Episodes driven by one policy; per-step arrays only when kept."""

    returns: np.ndarray
    """V_i = sum_t gamma^t r_t of each episode"""
    lengths: np.ndarray
    finished: np.ndarray
    contexts: np.ndarray
    """info["context"] of each episode: for evaluation only, never into the dataset"""
    observations: list[np.ndarray] | None = None
    actions: list[np.ndarray] | None = None
    rewards: list[np.ndarray] | None = None


def simulate(probs, env_id: str, n_episodes: int | None = None, *, seed: int, context: int | None = None,
             sample: bool = True, keep: bool = False, episode_ids=None, n_envs: int = 16,
             progress: bool = False) -> Rollouts:
    """Drive ``probs`` (``obs (n, d) -> action probabilities (n, A)``) for many episodes at once.

    Episode ``i`` resets with a seed drawn from ``(seed, i)`` and samples its actions from
    its own generator, so its outcome does not depend on the batching. ``context=None``
    lets the environment draw U ~ P(U) (an intervention do(policy)); an int forces it.
    """
    ids = np.arange(n_episodes) if episode_ids is None else np.asarray(episode_ids, dtype=int)
    n = len(ids)
    if n < 1:
        raise ValueError(f"simulate needs at least one episode, got n_episodes={n_episodes}, episode_ids={episode_ids}")
    gamma, opts = env_gamma(env_id), (None if context is None else {"context": int(context)})
    envs = [gym.make(env_id, p_straight=P_STRAIGHT) for _ in range(min(n_envs, n))]
    out = Rollouts(np.zeros(n), np.zeros(n, int), np.zeros(n, bool), np.zeros(n, int))
    traj = [([], [], []) for _ in range(n)]
    rngs, obs, slot, queue = [None] * n, [None] * len(envs), [-1] * len(envs), iter(range(n))
    bar = tqdm(total=n, desc="episodes", disable=not progress, leave=False)

    def start(j: int) -> None:
        i = next(queue, -1)
        slot[j] = i
        if i >= 0:
            ss = np.random.SeedSequence([seed, int(ids[i])])
            rngs[i] = np.random.default_rng(ss)
            obs[j], info = envs[j].reset(seed=int(ss.generate_state(1)[0]), options=opts)
            out.contexts[i] = info.get("context", -1)

    for j in range(len(envs)):
        start(j)
    while any(i >= 0 for i in slot):
        live = [j for j in range(len(envs)) if slot[j] >= 0]
        p = probs(np.stack([obs[j] for j in live]))
        for j, pj in zip(live, p):
            i = slot[j]
            a = int((np.cumsum(pj) < rngs[i].random() * pj.sum()).sum()) if sample else int(np.argmax(pj))
            a = min(a, len(pj) - 1)
            if keep:
                traj[i][0].append(obs[j]), traj[i][1].append(a)
            obs[j], r, term, trunc, info = envs[j].step(a)
            out.returns[i] += gamma ** out.lengths[i] * r
            out.lengths[i] += 1
            if keep:
                traj[i][2].append(r)
            if term or trunc:
                out.finished[i] = finished_flag(info)
                bar.update()
                start(j)
    bar.close()
    if keep:
        out.observations = [np.asarray(o, dtype=np.float32) for o, _, _ in traj]
        out.actions = [np.asarray(a, dtype=np.int64) for _, a, _ in traj]
        out.rewards = [np.asarray(r, dtype=np.float64) for _, _, r in traj]
    return out


def _ensure_registered(env_id: str) -> None:
    if env_id == ENV_ID:
        import companion.racing  # noqa: F401  (registers the environment)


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
    _ensure_registered(env_id)
    torch.set_num_threads(1)
    gamma = env_gamma(env_id)
    venv = DummyVecEnv([lambda: ForcedContext(gym.make(env_id, p_straight=P_STRAIGHT), context)] * N_ENVS)
    model = PPO("MlpPolicy", venv, gamma=gamma, seed=seed, device="cpu", verbose=0,
                policy_kwargs=POLICY_KWARGS, **(PPO_KWARGS if ppo_kwargs is None else ppo_kwargs))
    curve = _Curve(gamma, timesteps, f"expert U={context}", progress)
    model.learn(total_timesteps=timesteps, callback=curve)
    return model, np.array(curve.rows, dtype=float).reshape(-1, 3)


def policy_probs(policy):
    """``obs (n, d) -> action probabilities (n, A)`` of an SB3 policy (or a PPO model)."""
    policy = getattr(policy, "policy", policy)

    def probs(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            dist = policy.get_distribution(torch.as_tensor(obs, dtype=torch.float32))
            return dist.distribution.probs.numpy()
    return probs


# ---------------------------------------------------------------- cached stages
def _params(budget: ExpertBudget, env_id: str) -> dict:
    import stable_baselines3

    return {"budget": asdict(budget) | {"n_episodes": None}, "ppo": PPO_KWARGS, "n_envs": N_ENVS,
            "policy": POLICY_KWARGS,
            "env": env_fingerprint(env_id), "p_straight": P_STRAIGHT, "gamma": env_gamma(env_id),
            "sb3": stable_baselines3.__version__, "torch": torch.__version__,
            "code": code_hash(ForcedContext, _Curve, train_expert, policy_probs, simulate, _build_experts,
                              _load_experts)}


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
    """per context, the index of the chosen run in ``runs``"""


def _build_experts(budget: ExpertBudget, env_id: str, jobs: int, progress: bool):
    from joblib import Parallel, delayed

    def one(u: int, j: int, folder: Path) -> None:
        model, curve = train_expert(u, budget.timesteps[u], budget.seed + j, env_id, progress=progress)
        ev, greedy = (simulate(policy_probs(model), env_id, budget.eval_episodes, context=u, sample=sample,
                               seed=budget.seed + 10_000 * (u + 1)) for sample in (True, False))
        model.save(folder / f"expert_{u}_{j}.zip")
        np.save(folder / f"curve_{u}_{j}.npy", curve)
        (folder / f"report_{u}_{j}.json").write_text(json.dumps({
            "seed": budget.seed + j, "finish_rate": float(ev.finished.mean()), "mean_return": float(ev.returns.mean()),
            "mean_steps": float(ev.lengths.mean()), "episodes": budget.eval_episodes,
            "threshold": budget.min_finish_rate, "greedy_finish_rate": float(greedy.finished.mean()),
            "greedy_mean_return": float(greedy.returns.mean()), "greedy_mean_steps": float(greedy.lengths.mean())}))

    def build(folder: Path) -> None:
        Parallel(n_jobs=profiles.jobs(jobs))(delayed(one)(u, j, folder)
                                             for u in (0, 1) for j in range(budget.runs[u]))
        choice = {}
        for u in (0, 1):   # the reliable run with the best return on its own track (else the most reliable)
            reps = [json.loads((folder / f"report_{u}_{j}.json").read_text()) for j in range(budget.runs[u])]
            choice[u] = max(range(len(reps)), key=lambda j: (reps[j]["finish_rate"] >= budget.min_finish_rate,
                                                             reps[j]["mean_return"], reps[j]["finish_rate"]))
        (folder / "choice.json").write_text(json.dumps(choice))
    return build


def _load_experts(folder: Path) -> Experts:
    choice = {int(u): j for u, j in json.loads((folder / "choice.json").read_text()).items()}
    n = {u: len(list(folder.glob(f"report_{u}_*.json"))) for u in (0, 1)}
    runs = {u: [json.loads((folder / f"report_{u}_{j}.json").read_text()) for j in range(n[u])] for u in (0, 1)}
    curves = {u: [np.load(folder / f"curve_{u}_{j}.npy") for j in range(n[u])] for u in (0, 1)}
    return Experts(models={u: PPO.load(folder / f"expert_{u}_{choice[u]}.zip", device="cpu") for u in (0, 1)},
                   curves={u: curves[u][choice[u]] for u in (0, 1)},
                   report={u: runs[u][choice[u]] for u in (0, 1)}, runs=runs, run_curves=curves, chosen=choice)


def expert_bundle(profile: str | None = None, *, budget: ExpertBudget | None = None, env_id: str = ENV_ID,
                  jobs: int | None = None, progress: bool = False) -> Experts:
    """The cached :class:`Experts`; raises :class:`ExpertUnreliable` naming a failed expert."""
    budget = budget or profiles.select(BUDGETS, profile)
    _ensure_registered(env_id)
    bundle = artifacts.cached("experts", _params(budget, env_id), _build_experts(budget, env_id, jobs, progress),
                              _load_experts, verbose=False)
    for u, rep in bundle.report.items():
        if rep["finish_rate"] < rep["threshold"]:
            raise ExpertUnreliable(
                f"expert for context U={u} finished {rep['finish_rate']:.1%} of {rep['episodes']} episodes on "
                f"its own track, below the threshold {rep['threshold']:.0%}, in the best of {budget.runs[u]} "
                f"PPO run(s) of {budget.timesteps[u]} steps")
    return bundle


def runs_frame(bundle: Experts):
    """Every PPO run of both experts on its own track, the chosen ones marked (a DataFrame)."""
    import pandas as pd

    rows = [{"expert": f"U={u} ({TRACK_NAMES[u]})", "seed": r["seed"], "chosen": j == bundle.chosen[u],
             "finish rate": r["finish_rate"], "mean V": r["mean_return"], "mean steps": r["mean_steps"],
             "mean V, greedy": r["greedy_mean_return"], "mean steps, greedy": r["greedy_mean_steps"]}
            for u, reps in bundle.runs.items() for j, r in enumerate(reps)]
    return pd.DataFrame(rows).set_index(["expert", "seed"]).round(3)


def load_experts(profile: str | None = None, **kw) -> dict[int, PPO]:
    """``{0: PPO, 1: PPO}``: the context-aware expert pi_e*, cached (see :func:`expert_bundle`)."""
    return expert_bundle(profile, **kw).models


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


def _dataset_params(budget: ExpertBudget, env_id: str) -> dict:
    return {"experts": _params(budget, env_id), "n_episodes": budget.n_episodes, "seed": budget.seed,
            "code": code_hash(_build_dataset)}


def _build_dataset(budget: ExpertBudget, env_id: str, jobs: int, progress: bool):
    def build(folder: Path) -> None:
        experts = load_experts(budget=budget, env_id=env_id, jobs=jobs, progress=progress)
        hidden = (np.random.default_rng([budget.seed, 7]).random(budget.n_episodes) >= P_STRAIGHT).astype(np.int64)
        episodes: list = [None] * budget.n_episodes
        for u in (0, 1):   # U ~ P(U) per episode, then the expert for U drives
            ids = np.flatnonzero(hidden == u)
            ro = simulate(policy_probs(experts[u]), env_id, seed=budget.seed + 1, context=u, sample=True,
                          keep=True, episode_ids=ids, progress=progress)
            if np.any(ro.contexts != u):
                raise RuntimeError(f"the environment ignored the forced context U={u}")
            for k, i in enumerate(ids):
                episodes[i] = (ro.observations[k], ro.actions[k], ro.rewards[k], ro.returns[k])
        obs, act, rew, ret = zip(*episodes)
        np.savez(folder / "dataset.npz", observations=np.concatenate(obs), actions=np.concatenate(act),
                 rewards=np.concatenate(rew), offsets=np.cumsum([0] + [len(a) for a in act]),
                 returns=np.array(ret), gamma=env_gamma(env_id))
        np.save(folder / "hidden_contexts.npy", hidden)   # kept apart: diagnostics only
    return build


def _dataset_folder(profile, budget, env_id, jobs=None, progress=False) -> Path:
    budget = budget or profiles.select(BUDGETS, profile)
    _ensure_registered(env_id)
    return artifacts.cached("dataset", _dataset_params(budget, env_id),
                            _build_dataset(budget, env_id, jobs, progress), lambda f: f, verbose=False)


def load_dataset(profile: str | None = None, *, budget: ExpertBudget | None = None, env_id: str = ENV_ID,
                 jobs: int | None = None, progress: bool = False) -> ExpertDataset:
    """The expert dataset tau_D (cached; trains the experts first if needed). No context in it."""
    with np.load(_dataset_folder(profile, budget, env_id, jobs, progress) / "dataset.npz") as z:
        cut = z["offsets"][1:-1]
        split = [tuple(np.split(z[k], cut)) for k in ("observations", "actions", "rewards")]
        return ExpertDataset(*split, returns=z["returns"].copy(), gamma=float(z["gamma"]))


def load_hidden_contexts(profile: str | None = None, *, budget: ExpertBudget | None = None,
                         env_id: str = ENV_ID) -> np.ndarray:
    """DIAGNOSTIC ONLY: the hidden context U of each dataset episode.

    The learner never sees these; they exist to score the clustering (adjusted Rand
    index) and to colour figures. No learner code may call this function.
    """
    return np.load(_dataset_folder(profile, budget, env_id) / "hidden_contexts.npy")


def track_returns(policies: dict, episodes: int, seed: int, env_id: str = ENV_ID) -> dict[str, list[list[float]]]:
    """Diagnostic: each policy (name -> policy) driven ``episodes`` times on each track, U
    forced; name -> per track u, [mean V, finish rate]. Not something the learner can do."""
    return {name: [[float(r.returns.mean()), float(r.finished.mean())] for u in (0, 1)
                   for r in [simulate(policy_probs(pol), env_id, episodes, seed=seed + u, context=u)]]
            for name, pol in policies.items()}


# ---------------------------------------------------------------- figures
TRACK_NAMES = {0: "straight", 1: "curved"}


def plot_learning_curves(ax, bundle: Experts, window: int = 25) -> None:
    """Training returns V against PPO timesteps, as a running mean over ``window`` episodes:
    every PPO run thin, the run chosen as the expert thick, one colour per track."""
    for u, runs in bundle.run_curves.items():
        others = [j for j in range(len(runs)) if j != bundle.chosen[u]]
        for j, c in enumerate(runs):
            w, chosen = max(1, min(window, len(c))), j == bundle.chosen[u]
            label = (f"expert U={u} ({TRACK_NAMES[u]}), seed {bundle.runs[u][j]['seed']}" if chosen
                     else f"other runs, U={u}" if j == others[0] else None)
            ax.plot(c[w - 1:, 0], np.convolve(c[:, 1], np.ones(w) / w, mode="valid"), color=f"C{u}",
                    lw=1.8 if chosen else 0.7, alpha=1.0 if chosen else 0.45, label=label)
    ax.set_xlabel("PPO timesteps on its own track")
    ax.set_ylabel(f"episode return V (mean of {window})")
    ax.legend(fontsize=8)


def driver(policy, seed: int, sample: bool = True):
    """``obs -> action`` of an SB3 policy or PPO model, sampling from its own generator."""
    probs, rng = policy_probs(policy), np.random.default_rng(seed)

    def act(obs: np.ndarray) -> int:
        p = probs(obs[None])[0]
        return int(rng.choice(len(p), p=p / p.sum())) if sample else int(np.argmax(p))
    return act


def draw_driven(axes, policies: dict, episodes: int = 3, seed: int = 0, env_id: str = ENV_ID) -> None:
    """Drive each of ``policies`` (name -> policy) ``episodes`` times on each track (U forced,
    for the figure) and draw the car's path on ``axes[u]`` with racing.draw_track."""
    from matplotlib.lines import Line2D

    from . import racing

    env, colors = gym.make(env_id), [f"C{j}" for j in range(len(policies))]
    for u, ax in zip((0, 1), axes):
        racing.draw_track(ax, u, title=f"U={u}: {TRACK_NAMES[u]} track")
        for (name, pol), col in zip(policies.items(), colors):
            eps = [racing.rollout(env, driver(pol, seed + i), seed + i, context=u) for i in range(episodes)]
            racing.draw_track(ax, u, eps, color=col, alpha=0.8)
    axes[-1].legend([Line2D([], [], color=c) for c in colors], list(policies), loc="center left",
                    bbox_to_anchor=(1.0, 0.5))


# ---------------------------------------------------------------- command line
def run_experts(args) -> int:
    """``python -m companion experts``: train (or load) both experts, print the check."""
    bundle = expert_bundle(args.profile, jobs=args.jobs, progress=True)
    for u, rep in bundle.report.items():
        print(f"expert U={u}: finish rate {rep['finish_rate']:.1%} over {rep['episodes']} episodes, "
              f"mean V = {rep['mean_return']:.3f}")
    if args.json:
        Path(args.json).write_text(json.dumps({str(u): r for u, r in bundle.report.items()}, indent=1))
    return 0


def run_dataset(args) -> int:
    """``python -m companion dataset``: roll out tau_D (U dropped) and summarise it."""
    data = load_dataset(args.profile, jobs=args.jobs, progress=True)
    print(f"{len(data)} expert episodes, mean length {data.lengths.mean():.1f}, "
          f"mean V = {data.returns.mean():.3f} (min {data.returns.min():.3f}, max {data.returns.max():.3f})")
    if args.json:
        Path(args.json).write_text(json.dumps({"n_episodes": len(data), "returns": data.returns.tolist()}))
    return 0
