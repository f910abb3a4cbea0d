"""Chapter 08's tables: the racing map, the intersected bounds, online against frozen arms,
and the learner's headroom (the references, the halfway points and the long curves); and
the words and numbers its racing half glues into its prose (the ``*_words`` functions,
each a dict glue name -> value that the chapter glues in a loop)."""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from companion.book.formatting import figures, interval, listed, relation, sig

if TYPE_CHECKING:
    from companion.racing.basis import BasisBudget
    from companion.racing.transfer import TransferBudget
    from companion.studies.racemap import RaceMapBudget


def intersected_frame(inter: pd.DataFrame) -> pd.DataFrame:
    """The intersected-bounds study for reading (``intersect.grid_intersected`` rows): per
    driver share, the regret ratio with its interval, the worse arm's mean cap against the
    better arm's value, and the shares of runs pruned or with disagreeing datasets."""
    out = pd.DataFrame({
        "regret ratio, Alg. 1 / UCB [95%]": [interval(r.estimate, r.lo, r.hi, 2) for r in inter.itertuples()],
        "worse arm's cap h": [figures(v) for v in inter.h_sub],
        "better arm's value": [figures(v) for v in inter.value_best],
        "runs pruned on line 1": [f"{v:.0%}" for v in inter.pruned],
        "runs whose datasets disagree": [f"{v:.0%}" for v in inter.disagree]},
        index=pd.Index([f"{q:.2f}" for q in inter.share], name="share each driver plays its arm"))
    return out


def racing_map_frame(cells):
    """One row per P(U = 0) of :func:`companion.studies.racemap.racing_map`: the Table 2 numbers
    of the arm that looks best in the data and of the best arm, the common cap h, the lower
    bounds, and the frozen-arm differences Alg. 1 - UCB with their 95% intervals."""
    rows = {}
    for c in cells:
        r = rows.setdefault(c["p_context"], {})
        g, b = c["greedy_arm"], c["best_arm"]
        r.update({"K": c["k"], "cap h = E[V]": figures(c["h"]),
                  "lower bounds lₖ": " / ".join(figures(x) for x in c["lower"]),
                  "data's best arm: E[V | μ]": figures(c["empirical_mean"][g]),
                  "its E[V | do(μ)]": figures(c["true_value"][g]),
                  "best E[V | do(μ)]": figures(c["true_value"][b]), "trap": "yes" if c["trap"] else "no"})
        r[{"worse_share": "worse-arm share, Alg. 1 - UCB", "regret": "regret, Alg. 1 - UCB"}[c["measure"]]] = \
            interval(c["estimate"], c["lo"], c["hi"])
    frame = pd.DataFrame(rows).T
    frame.index.name = "P(U = 0)"
    return frame


def online_frame(both: pd.DataFrame) -> pd.DataFrame:
    """:func:`companion.studies.readout.online_vs_frozen` for reading: the two
    differences Alg. 1 - UCB as intervals, the agreements as yes/no, the trials."""
    yes = {True: "yes", False: "no"}
    return pd.DataFrame({"online: Alg. 1 - UCB": [interval(*v) for v in both["online"]],
                         "frozen arms: Alg. 1 - UCB": [interval(*v) for v in both["frozen"]],
                         "same sign": [yes[bool(v)] for v in both["same sign"]],
                         "online interval contains the frozen estimate": [yes[bool(v)] for v in both["contains"]],
                         "trials": both["trials"].astype(int).tolist()}, index=both.index)


def references_frame(refs, line: str | None = None, outside: Sequence[str] = ()):
    """The headroom references: mixed value with its 95% interval, the value per track,
    whether each is in the learner's class (not one of ``outside``) and which is the line."""
    out = pd.DataFrame({name: {"mixed value [95%]": interval(r["value"], r.get("lo", np.nan), r.get("hi", np.nan)),
                               "in the learner's class": "no" if name in outside else "yes",
                               "straight (U=0)": figures(r.get("U=0", np.nan)),
                               "curved (U=1)": figures(r.get("U=1", np.nan)),
                               "episodes per track": r.get("n", 0) or "",
                               "reference line": "yes" if name == line else ""} for name, r in refs.items()}).T
    return out


def halfway_frame(half: dict[str, dict]) -> pd.DataFrame:
    """``headroom.halfway`` per learning curve: the level, the PPO steps and episodes to
    reach it (censored where the curve never does: "not within N steps"; "above it from
    its start" where the curve's first point is already there), and the budget."""
    rows = {}
    for name, h in half.items():
        censored = f"not within {h['budget']:,.0f}"
        start = h.get("at_start")
        rows[name] = {"halfway level": figures(h["level"]),
                      "PPO steps to reach it": (f"above it from its start ({h['steps']:,.0f})" if start else
                                                f"{h['steps']:,.0f}" if h["reached"] else censored),
                      "episodes to reach it": f"{h['episodes']:,.0f}" if h["reached"] and not start else "-",
                      "PPO steps in the curve": f"{h['budget']:,.0f}"}
    return pd.DataFrame.from_dict(rows, orient="index").rename_axis("learning curve")


def long_frame(rows: dict[str, dict]) -> pd.DataFrame:
    """:func:`companion.studies.readout.long_rows` for reading: per scheme, the final value
    with its interval over runs, the best checkpoint, the share of the gap closed at the end
    and the episode at which the mean curve reaches halfway ("not within N" if never)."""
    out = {}
    for name, r in rows.items():
        m, lo, hi = r["final"]
        out[name] = {"final value [95% over runs]": interval(m, lo, hi) if r["runs"] > 1 else figures(m),
                     "best checkpoint": f"{figures(r['peak'][0])} at episode {r['peak'][1]:,.0f}",
                     "share of the gap closed at the end": figures(r["closed"], 2),
                     "episodes to halfway": (f"{r['halfway_at']:,.0f}" if np.isfinite(r["halfway_at"])
                                             else f"not within {r['budget']:,.0f}"),
                     "runs": r["runs"]}
    return pd.DataFrame.from_dict(out, orient="index").rename_axis("scheme")


def _pull(scheme) -> str:
    return f", a pull of {scheme.anchor:g} towards the clone" if scheme.anchor else ", no pull towards the clone"


def long_sentences(long: dict, rows: dict[str, dict], horizon: int, schemes: dict) -> dict[str, str]:
    """Chapter 08's sentences on the long curves (:func:`companion.studies.search.long_curves`
    and :func:`companion.studies.readout.long_rows`): where each mean curve reaches halfway
    (``reach``), the share of the gap each closes at the end (``closed``), and how the two
    schemes differ and whether the budget separates them (``why``); ``schemes`` maps a
    scheme's name to its :class:`~companion.racing.finetune.Finetune`."""
    def reach(name, r):
        if not np.isfinite(r["halfway_at"]):
            return f"*{name}* does not reach it within {r['budget']:,.0f} episodes"
        return (f"*{name}* reaches it at episode {r['halfway_at']:,.0f}, "
                f"{r['halfway_at'] / horizon:.1f} times the experiment's horizon")

    chosen = long["chosen"]
    others = [n for n in rows if n != chosen]
    out = {"reach": "; ".join(reach(n, r) for n, r in rows.items()),
           "closed": " and ".join(f"{r['closed']:.2f} ({n})" for n, r in rows.items())}
    if not others:
        out["why"] = "Only one scheme is shown: the search's best is line 6's own."
        return out
    a, b = schemes[chosen], schemes[others[0]]
    split = np.isfinite(rows[others[0]]["halfway_at"]) != np.isfinite(rows[chosen]["halfway_at"])
    out["why"] = (f"The two schemes' runs differ in the scheme alone: {chosen} updates every {a.update_every} episodes "
                  f"({a.epochs} epochs at step size {a.lr:g}{_pull(a)}), {others[0]} every {b.update_every} "
                  f"({b.epochs} epochs at {b.lr:g}{_pull(b)}). "
                  + ("Within this budget the scheme decides how far line 6 gets, not the network or the start: "
                     "the same clone, on the same episodes' seeds, reaches halfway with one scheme and not with "
                     "the other." if split else
                     "Both schemes end on the same side of halfway, so this budget does not separate them."))
    return out


def racing_map_words(p_grid: Sequence[float], online_p: Sequence[float], race: RaceMapBudget,
                     headline: TransferBudget, basis: BasisBudget) -> dict[str, str]:
    """What the racing map's introduction says of its budgets: the grid of P(U = 0)
    (``race_grid``, "0.5, 0.7"), the map's episodes per track for E[V | do(mu_k)] and its
    frozen-arm trials per P(U) (``race_table_n``, ``race_replay_n``, from ``race``), the
    headline's Table 2 episodes and frozen-arm trials (``headline_table_n`` from ``basis``,
    ``headline_replay_n`` from ``headline``), and where the online pipeline also runs
    (``online_ps``, "P(U = 0) = 0.5 and P(U = 0) = 0.9")."""
    return {"race_grid": ", ".join(f"{p:g}" for p in p_grid),
            "race_table_n": f"{race.table_per_context:,}",
            "race_replay_n": f"{race.replay_trials:,}",
            "headline_table_n": f"{basis.n_eval_episodes:,}",
            "headline_replay_n": f"{headline.sensitivity_trials:,}",
            "online_ps": " and ".join(f"P(U = 0) = {q:g}" for q in online_p)}


def trap_words(cross: Mapping, h: Sequence[float]) -> dict[str, str]:
    """What chapter 08 says of the trap along P(U = 0), from
    :func:`companion.studies.readout.trap_crossing`'s ``cross``: the crossing ``p_star``
    (two decimals), the values with and without the trap (``trap_ps``, ``no_trap_ps``),
    whether the near cells fall on the predicted side too (``near_text``); and the range of
    the common cap ``h`` = E[V] over the map (``h_lo``, ``h_hi``, three decimals)."""
    return {"p_star": f"{cross['p_star']:.2f}",
            "trap_ps": listed(cross["trap_ps"]),
            "no_trap_ps": listed(cross["no_trap_ps"]),
            "near_text": ("every cell, the near ones included, falls on the side of p⋆ it predicts"
                          if cross["near_ok"] else "a cell within 0.05 of p⋆ falls on the other side"),
            "h_lo": f"{np.min(h):.3f}",
            "h_hi": f"{np.max(h):.3f}"}


def _signed(share: pd.DataFrame, p: float) -> str:
    """``share``'s row ``p`` as "+0.012 [-0.034, +0.058]" (signs always shown)."""
    return f"{share.loc[p, 'estimate']:+.3f} [{share.loc[p, 'lo']:+.3f}, {share.loc[p, 'hi']:+.3f}]"


def frozen_arm_words(one: pd.DataFrame, effects: Mapping, regret_effects: Mapping) -> dict[str, str | int]:
    """What chapter 08 says of Algorithm 1 on frozen arms across P(U = 0): ``one`` is
    :func:`companion.studies.readout.worse_share_rows` (the worse-arm share, Alg. 1 less UCB,
    per P(U = 0), with ``trap``, ``n`` trials and ``episodes``), ``effects`` and
    ``regret_effects`` :func:`companion.studies.readout.clear_effects` of that share and of
    the regret. Returns whether every clear gain falls where the trap holds
    (``gain_trap_text``), the regret's clear gains and losses in a sentence
    (``regret_text``), the trials and episodes per cell (``race_trials``,
    ``race_episodes``, integers), the share's clear gains and losses (``gain_ps``,
    ``loss_ps``), the share at the paper's P(U = 0) = 0.7 (``share07``) and at every cell
    without the trap (``share_notrap``, "no such cell" if none)."""
    share = one[["estimate", "lo", "hi"]]
    gains, losses = (listed(regret_effects[k], "none") for k in ("gain_ps", "loss_ps"))
    return {"gain_trap_text": ("Every clear gain falls where the trap holds" if effects["gains_at_trap"]
                               else "Clear gains appear with and without the trap"),
            "regret_text": ("In regret against the best frozen arm, Algorithm 1's is clearly "
                            f"lower at P(U = 0) = {gains} and clearly higher at {losses}"),
            "race_trials": int(one.n.iloc[0]),
            "race_episodes": int(one.episodes.iloc[0]),
            "gain_ps": listed(effects["gain_ps"]),
            "loss_ps": listed(effects["loss_ps"]),
            "share07": _signed(share, 0.7),
            "share_notrap": "; ".join(f"{_signed(share, p)} at {p:g}" for p in share.index
                                      if not one.loc[p, "trap"]) or "no such cell"}


def worse_share_frame(one: pd.DataFrame) -> pd.DataFrame:
    """The worse-arm share, Alg. 1 less UCB, with its 95% interval per P(U = 0)
    (:func:`companion.studies.readout.worse_share_rows`), for reading (:func:`sig`)."""
    return sig(one[["estimate", "lo", "hi"]]
               .rename(columns={"estimate": "worse-arm share, Alg. 1 - UCB", "lo": "95% low", "hi": "95% high"})
               .rename_axis("P(U = 0)"))


def _place(a: Mapping, b: Mapping) -> str:
    """Reference ``a``'s place beside ``b``, by their 95% intervals."""
    return relation((a["lo"], a["hi"]), (b["lo"], b["hi"]), ("below", "above", "within the interval of"))


def references_words(refs: Mapping[str, Mapping], line_name: str, context_aware: Collection[str],
                     with_memory: str, *, oracle_07: float, oracle_07_n: int, clock_params: Mapping[str, float],
                     bc_family: str, bc_start: float, bc_final: float) -> dict[str, str | int]:
    """What chapter 08 says of the headroom references (``refs``:
    :func:`companion.racing.ceiling.references`, each with ``value``, ``lo``, ``hi``,
    ``U=0``, ``U=1``; among them ``"h, eq. (4)"``, ``"oracle (PPO, chapter 07)"``, the
    wall follower, the speed clock and ``with_memory``, the driver with memory).

    ``h_text``: eq. (4)'s argument says that with optimal experts no context-unaware
    policy (no row but ``context_aware``) exceeds h; the sentence says whether one does.
    Then the reference line (``line_name``, ``line_value`` with its interval), ``h_value``,
    the oracle here (``oracle_ref``) and in chapter 07 (``oracle_07``, on ``oracle_07_n``
    evaluation episodes per track, an integer), the three drivers' values with their
    intervals (``wall_ref``, ``clock_ref``, ``mem_ref``) and per track, where each stands
    beside another by their intervals ("below", "above", "within the interval of":
    ``clock_vs_oracle``, ``wall_vs_oracle``, ``clock_vs_wall``, ``mem_vs_clock``), the
    tuned clock's parameters (``clock_params``), and the driver cloned for the PPO
    reference with its start and final values (``bc_family``, ``bc_start``, ``bc_final``)."""
    h = refs["h, eq. (4)"]["value"]
    mem, wall, clock = refs[with_memory], refs["driver, wall follower"], refs["driver, speed clock"]
    orc = refs["oracle (PPO, chapter 07)"]
    above_h = [k for k, v in refs.items() if k not in context_aware and v["value"] > h]
    line = refs[line_name]
    out: dict[str, str | int] = {
        "h_text": ("No context-unaware reference exceeds h = {:.3f}, as the argument above "
                   "requires".format(h) if not above_h else
                   "Here {} exceed{} h = {:.3f}: this draw's experts are not optimal in their own "
                   "tracks, so h is no bound (chapter 05 says whether they met the acceptance "
                   "rule)".format(", ".join(above_h), "s" if len(above_h) == 1 else "", h)),
        "line_name": line_name,
        "line_value": f"{line['value']:.3f} [{line['lo']:.3f}, {line['hi']:.3f}]",
        "h_value": f"{h:.3f}",
        "oracle_ref": f"{orc['value']:.3f}",
        "oracle_07": f"{oracle_07:.3f}",
        "oracle_07_n": oracle_07_n}
    for key, r in (("wall", wall), ("clock", clock), ("mem", mem)):
        out[f"{key}_ref"] = interval(r["value"], r["lo"], r["hi"])
    out |= {"clock_straight": f"{clock['U=0']:.3f}", "wall_straight": f"{wall['U=0']:.3f}",
            "clock_curved": f"{clock['U=1']:.3f}", "wall_curved": f"{wall['U=1']:.3f}",
            "clock_vs_oracle": _place(clock, orc), "wall_vs_oracle": _place(wall, orc),
            "clock_vs_wall": _place(clock, wall), "mem_straight": f"{mem['U=0']:.3f}",
            "mem_vs_clock": _place(mem, clock),
            "clock_params": ", ".join(f"{k} = {v:g}" for k, v in clock_params.items()),
            "bc_family": bc_family, "bc_start": f"{bc_start:.3f}", "bc_final": f"{bc_final:.3f}"}
    return out


def gap_words(closed: tuple[float, float, float], best_basis: float, online_steps: int,
              fastest: str, record: Mapping, mean_length: float) -> dict[str, str]:
    """What chapter 08 says of the gap that line 6 closes: the share closed with its 95%
    interval (``closed``, :func:`companion.studies.readout.gap_closed`), the best basis
    policy's start value (``best_basis``), the episodes per trial (``online_steps``), and
    what the curve ``fastest`` to halfway takes (``half_text``; ``record`` is its
    :func:`companion.studies.readout.fastest` record; a budget in episodes at
    ``mean_length`` steps an episode when no curve gets there) to reach the level
    ``half_level``."""
    c_m, c_lo, c_hi = closed
    return {"closed": f"{c_m:.2f} [{c_lo:.2f}, {c_hi:.2f}]",
            "best_basis": f"{best_basis:.3f}",
            "online_steps": f"{int(online_steps)}",
            "half_text": (f"{record['steps']:,.0f} PPO steps, about {record['episodes']:,.0f} episodes ({fastest})"
                          if record["reached"]
                          else f"more than {record['budget']:,.0f} PPO steps, about "
                               f"{record['budget'] / mean_length:,.0f} episodes: no curve here reaches it"),
            "half_level": f"{record['level']:.3f}"}
