"""Chapter 08's tables: the racing map, the intersected bounds, online against frozen arms,
and the learner's headroom (the references, the halfway points and the long curves)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from companion.book.formatting import figures, interval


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
