"""The results of the transfer experiment: Fig. 2b's statistics and the paper's claims.

:class:`TransferResult` holds every trial of the three methods (paired by trial: common
random numbers), the oracle's value and the start values of the basis policies; it
computes one number per trial for each statistic and tests the claims about Fig. 2b with
:mod:`companion.stats` (three verdicts) in two lists, each Holm-corrected on its own
(:data:`FAMILIES`): the paper's claims (:data:`PAPER_IDS`) and
the tests that the book adds.
:func:`run_experiment` runs (or loads) the whole experiment at a profile's budgets.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from companion import stats as cl
from companion.stats import mean_ci
from companion.pipeline import numerics
from companion.racing.ceiling import reference_line, references
from companion.racing.oracle import load_oracle
from companion.pipeline import profiles
from companion.racing.replay import sensitivity
from companion.racing.transfer import BUDGETS, METHODS, racing_setup, starts_and_pools, run_trials


FOUND_TOL = 0.05
"""an output policy within this of the best basis policy's start value has "found" it"""
PAPER, OURS = "paper", "ours"
FAMILIES = (PAPER, OURS)
"""the two lists of claims, by their identifiers (the pages' words for them:
``companion.book.claims.LIST_WORDS``); each is its own Holm family"""
PAPER_IDS = ("found_vs_ucb", "found_vs_di", "spread_vs_ucb", "spread_vs_di", "final_vs_di", "worse_arm_vs_ucb")
"""the claims that the paper's text makes about Fig. 2b, by identifier (the words of the
paper each one tests: ``companion.book.claims.SOURCES``)"""


def family(name: str) -> str:
    """The list a claim belongs to: :data:`PAPER` if the paper's text makes it, else :data:`OURS`."""
    return PAPER if name in PAPER_IDS else OURS


@dataclass
class TransferResult:
    """All trials of the three methods, the oracle and the start values (Fig. 2b's data)."""

    profile: str
    runs: dict[str, dict[str, np.ndarray]]
    """method -> returns, arms, contexts of shape (trials, E); evals of shape (trials, checkpoints)"""
    eval_at: np.ndarray
    """episode count at each checkpoint"""
    oracle_value: float
    basis_values: np.ndarray
    """mixed value of each basis policy before any online episode"""
    di_value: float
    """mixed value of pi_DI before any online episode"""
    start_by_context: np.ndarray | None = None
    """value in each context at the start: one row per basis policy, then pi_DI"""
    window: int = 20
    """moving-average window of the per-episode return curves"""
    sens: object = field(default=None, repr=False)
    """the sensitivity DataFrame, if computed"""
    line_value: float | None = None
    """the reference line: the strongest context-unaware reference (``ceiling.reference_line``);
    None: the oracle's value stands in"""
    line_name: str = "oracle"
    """what the reference line is"""

    @property
    def line(self) -> float:
        """The reference line's value, the top of every "gap closed"."""
        return float(self.oracle_value if self.line_value is None else self.line_value)

    @property
    def best_arm(self) -> int:
        return int(np.argmax(self.basis_values))

    @property
    def episodes(self) -> int:
        return self.runs[METHODS[0]]["returns"].shape[1]

    @property
    def trials(self) -> int:
        return self.runs[METHODS[0]]["returns"].shape[0]

    @property
    def halfway(self) -> float:
        """The level halfway from the best basis policy's start value to the reference line."""
        best = self.basis_values.max()
        return float(best + 0.5 * (self.line - best))

    @property
    def gap(self) -> float:
        """The reference line less the best basis policy's start value: the room that
        online improvement has (not positive if the line is no better than the basis)."""
        return float(self.line - self.basis_values.max())

    @property
    def found_level(self) -> float:
        """The level that counts as having found a good policy: the best basis policy's
        start value less ``FOUND_TOL`` (the speed in the paper's "fewer episodes")."""
        return float(self.basis_values.max() - FOUND_TOL)

    def per_trial(self, method: str) -> dict[str, np.ndarray]:
        """One number per trial for each statistic of the table."""
        r = self.runs[method]
        return {"final": r["evals"][:, -1],
                "found": np.array([reach(c, self.eval_at, self.found_level) for c in r["evals"]]),
                "reach": np.array([reach(c, self.eval_at, self.halfway) for c in r["evals"]]),
                "regret": (self.oracle_value - r["returns"]).sum(axis=1),
                "worse": (r["arms"] != self.best_arm).mean(axis=1) if method != "direct_imitation"
                else np.full(self.trials, np.nan),
                "settle": np.array([settling_episode(c, self.eval_at) for c in r["evals"]]),
                "closure": (r["evals"][:, -1] - self.basis_values.max()) / self.gap
                if self.gap > 0 else np.full(self.trials, np.nan)}

    def spread(self, method: str, trials: np.ndarray | None = None) -> float:
        """Mean over episodes of the across-trial SD of the smoothed return curve."""
        r = self.runs[method]["returns"]
        r = r if trials is None else r[trials]
        return float(smooth(r, self.window).std(axis=0, ddof=1).mean())

    def table(self):
        """Per method: final return, regret vs the oracle, worse-arm share, settling, spread."""
        rows = []
        for m in METHODS:
            s = self.per_trial(m)
            row = {"method": m}
            for key, name in (("final", "final return"), ("regret", "cumulative regret"),
                              ("worse", "share on worse arm"), ("found", "episodes to best-basis level"),
                              ("reach", "episodes to halfway"),
                              ("settle", "episodes to settle")):
                mean, lo, hi = mean_ci(s[key]) if not np.isnan(s[key]).all() else (np.nan,) * 3
                row.update({name: mean, f"{name} lo": lo, f"{name} hi": hi})
            row["spread"] = self.spread(m)
            rows.append(row)
        return pd.DataFrame(rows).set_index("method")

    def claim_lists(self, trials=slice(None)) -> dict[str, list[cl.Claim]]:
        """The claims about Fig. 2b tested on the paired trials selected by ``trials``, in
        the two lists of :data:`FAMILIES`, each Holm-corrected on its own (:mod:`companion.stats`)."""
        claims = self._claims(trials)
        return {f: cl.adjust([c for c in claims if family(c.name) == f]) for f in FAMILIES}

    def claim_list(self, trials=slice(None)) -> list[cl.Claim]:
        """Both lists of :meth:`claim_lists` in one, the paper's first (each claim adjusted
        within its own list)."""
        return [c for claims in self.claim_lists(trials).values() for c in claims]

    def _claims(self, trials) -> list[cl.Claim]:
        s = {m: {k: v[trials] for k, v in self.per_trial(m).items()} for m in METHODS}
        a, out = s["causal_ucb"], []
        for other, name, tag in (("ucb", "UCB", "ucb"), ("direct_imitation", "DI", "di")):
            out.append(cl.paired_claim(f"found_vs_{tag}", f"found(Alg. 1) - found({name})",
                                       a["found"] - s[other]["found"], "<0", unit="episodes"))
            out.append(cl.paired_claim(f"regret_vs_{tag}", f"regret(Alg. 1) - regret({name})",
                                       a["regret"] - s[other]["regret"], "<0", unit="return × episodes"))
            curves = {m: smooth(self.runs[m]["returns"][trials], self.window) for m in ("causal_ucb", other)}
            out.append(cl.spread_claim(f"spread_vs_{tag}", f"variability(Alg. 1) - variability({name})",
                                       curves["causal_ucb"], curves[other], "<0", unit="return"))
        out.append(cl.paired_claim("final_vs_di", "final(Alg. 1) - final(DI)",
                                   a["final"] - s["direct_imitation"]["final"], ">0", unit="return"))
        out.append(cl.paired_claim("worse_arm_vs_ucb", "share(Alg. 1) - share(UCB)",
                                   a["worse"] - s["ucb"]["worse"], "<0", unit="share of episodes"))
        out.append(cl.paired_claim("gain_over_start", "final(Alg. 1) - best start value",
                                   a["final"] - self.basis_values.max(), ">0", unit="return"))
        if self.gap > 0:
            out.append(cl.one_sample_claim("half_gap", "closure fraction (against 0.5)",
                                           a["closure"], ">0", threshold=0.5, unit="fraction of the gap"))
        return out

    def halves_agree(self) -> dict[str, bool]:
        """Claim -> whether its verdict is the same on trials [0::2] and [1::2]."""
        first, second = (self.claim_list(h) for h in cl.HALVES)
        return {a.name: a.verdict == b.verdict for a, b in zip(first, second)}

    def by_context(self):
        """Value in each context: the start policies, and each method's output at the end."""
        names = [f"mu_{k} at start" for k in range(len(self.basis_values))] + ["pi_DI at start"]
        rows = dict(zip(names, self.start_by_context)) if self.start_by_context is not None else {}
        for m in METHODS:
            rows[f"{m} at end"] = self.runs[m]["evals_by_context"][:, -1].mean(axis=0)
        return pd.DataFrame(rows, index=[f"U={u}" for u in range(len(next(iter(rows.values()))))]).T

    def to_json(self) -> dict:
        """The ``transfer --json`` document: returns, arms and evaluations per trial, per method."""
        methods = {m: {k: self.runs[m][k].tolist() for k in ("returns", "arms", "evals")} for m in METHODS}
        return {"profile": self.profile, "episodes": self.episodes, "trials": self.trials,
                "best_arm": self.best_arm, "oracle_value": self.oracle_value,
                "reference_line": {"name": self.line_name, "value": self.line},
                "basis_values": self.basis_values.tolist(), "direct_imitation_value": self.di_value,
                "eval_at": self.eval_at.tolist(), "methods": methods, "claims": cl.to_json(self.claim_list())}


def collect(profile: str, trials: list[dict], eval_every: int, ref: dict, oracle_value: float,
            line: tuple[str, float] | None = None) -> TransferResult:
    """Stack the per-trial results of :func:`run_trials` into a :class:`TransferResult`;
    ``line`` is the reference line ``(name, value)`` (default: the oracle)."""
    runs = {m: {k: np.stack([t[m][k] for t in trials]) for k in trials[0][m]} for m in METHODS}
    n_eval = runs[METHODS[0]]["evals"].shape[1]
    return TransferResult(profile, runs, eval_every * np.arange(1, n_eval + 1), float(oracle_value),
                          np.asarray(ref["basis_values"], float), float(ref["di_value"]),
                          ref.get("by_context"), line_value=None if line is None else float(line[1]),
                          line_name="oracle" if line is None else line[0])


def headline(t, result: TransferResult) -> dict:
    """The headline numbers of one draw, as the reference file (:mod:`companion.verify`)
    and the draws (:mod:`companion.studies.draws`) store them: Table 2 (a
    :class:`companion.racing.table2.Table2`), the oracle and start values, each method's
    statistics and every claim with all its fields."""
    arms = {f"mu_{k}": {"P(mu_k)": float(t.p[k]), "E[V|mu_k]": float(t.empirical_mean[k]),
                        "E[V|do(mu_k)]": float(t.true_value[k]), "E[V|do(expert)]": float(t.expert_value[k]),
                        "l_k": float(t.lower[k]), "h_k eq. (4)": float(t.upper[k]), "h_k eq. (3)": float(t.upper3[k])}
            for k in range(len(t.p))}
    table = result.table()
    stats = {}
    for m in table.index:
        for col in table.columns:
            if col.endswith((" lo", " hi")) or not np.isfinite(table.loc[m, col]):
                continue
            lo, hi = table.loc[m].get(f"{col} lo", np.nan), table.loc[m].get(f"{col} hi", np.nan)
            stats[f"{m}: {col}"] = {"value": float(table.loc[m, col]),
                                    "half_width": float((hi - lo) / 2) if np.isfinite(lo) else None}
    claims = {c["name"]: {"list": family(c["name"]), **{k: v for k, v in c.items() if k != "name"}}
              for c in cl.to_json(result.claim_list())}   # its list and every Claim field
    return {"profile": result.profile, "trials": result.trials, "episodes": result.episodes,
            "numerics": numerics.fingerprint(), "table2": arms,
            "oracle_value": result.oracle_value, "basis_values": result.basis_values.tolist(),
            "transfer": stats, "claims": claims}


def run_experiment(config: profiles.Config, sensitivity_study: bool = True) -> TransferResult:
    """The whole racing experiment at the profile's budgets (everything cached)."""
    budget = config.budget(BUDGETS)
    setup = racing_setup(config)
    _, oracle_value = load_oracle(config)
    ref = starts_and_pools(setup, budget.pool_per_context)
    line = reference_line(references(config))
    result = collect(config.profile, run_trials(setup, budget.trials, config),
                     setup.eval_every, ref, oracle_value, line)
    if sensitivity_study:
        result.sens = sensitivity(setup, ref["pools"], budget.sensitivity_trials, result.best_arm)
    return result


def smooth(returns: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average of each row (the first points average what exists so far)."""
    c = np.cumsum(np.asarray(returns, dtype=float), axis=-1)
    c[..., window:] = c[..., window:] - c[..., :-window]
    return c / np.minimum(np.arange(1, returns.shape[-1] + 1), window)


def reach(curve: np.ndarray, at: np.ndarray, level: float) -> float:
    """First checkpoint episode at which ``curve`` reaches ``level``; E + M if it never does."""
    hit = np.flatnonzero(curve >= level)
    return float(at[hit[0]]) if len(hit) else float(at[-1] + (at[1] - at[0] if len(at) > 1 else at[0]))


def settling_episode(curve: np.ndarray, at: np.ndarray, tol: float = 0.05) -> float:
    """First checkpoint episode after which ``curve`` stays within ``tol`` of its final value."""
    far = np.flatnonzero(np.abs(curve - curve[-1]) > tol)
    return float(at[far[-1] + 1]) if len(far) else float(at[0])
