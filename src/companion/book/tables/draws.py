"""Chapter 11's tables and counts: the pipeline run again at other seeds, pooled over the
draws (the experts, Table 2, the references, the claims and the other readings); and the
words and numbers it glues into its prose (``readings_counts`` and the ``*_words``
functions, each a dict glue name -> value that the chapter glues in a loop)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from companion.book.claims import list_words, p_text, words
from companion.book.formatting import arm, figures, interval, listed, wrapped
from companion.racing.experts import TRACK_NAMES


def draws_experts_frame(summaries: list[dict]) -> pd.DataFrame:
    """Per draw: each expert's own-track return beside its track's reference, whether the
    acceptance rule passed it and after how many PPO runs, and the trap in both readings."""
    yes = {True: "yes", False: "no"}
    rows = {}
    for s in summaries:
        r = {}
        for u, e in s["experts"].items():
            track = TRACK_NAMES[int(u)]
            ref = "" if e["reference"] is None else f" (reference {figures(e['reference'])})"
            r[f"{track} expert: V on its track"] = figures(e["own_track_return"]) + ref
            r[f"{track} expert: accepted, runs"] = f"{yes[e['accepted']]}, {e['runs_needed']}"
        r["trap, experts' reading"] = yes[s["trap"]["experts"]]
        r["trap, clones' reading"] = yes[s["trap"]["clones"]]
        rows[s["seed"]] = r
    return pd.DataFrame(rows).T.rename_axis("pipeline seed")


DRAW_TABLE2 = {"E[V|mu_k]": "E[V | μ]", "E[V|do(expert)]": "E[V | do(μ)], experts",
               "E[V|do(mu_k)]": "E[V | do(μ)], clones", "l_k": "l", "h_k eq. (4)": "h, eq. (4)"}
"""the Table 2 values that the draws chapter sets beside the paper's, with their labels"""


def draws_table2_label(key: str) -> str:
    """The row label of a pooled Table 2 value, ``"mu_1 E[V|do(expert)]"`` -> ``"μ₁: E[V | do(μ)], experts"``."""
    a, q = key.split(" ", 1)
    return f"{arm(int(a.split('_')[1]))}: {DRAW_TABLE2[q]}"


def draws_table2_frame(pooled: dict) -> pd.DataFrame:
    """Table 2 over the draws: per arm and value, each draw's number, the median and the
    spread (standard deviation) over draws, and the paper's."""
    rows = {}
    for key, v in pooled["table2"].items():
        rows[draws_table2_label(key)] = {**{f"seed {s}": figures(x) for s, x in zip(pooled["seeds"], v["per_draw"])},
                      "median": figures(v["median"]), "spread (sd)": figures(v["sd"], 2), "paper": figures(v["paper"])}
    return pd.DataFrame(rows).T


def draws_references_frame(summaries: list[dict]) -> pd.DataFrame:
    """Per draw: the best basis policy's start value, each oracle candidate's value
    (PPO without U, from random weights and from that basis policy; the one chosen on the
    selection seeds, the oracle, marked), whether the oracle is above that start, and the
    reference line (chapter 08's strongest context-unaware policy) with its name. A
    summary written before the candidates were recorded shows the oracle alone."""
    rows = {}
    for s in summaries:
        h, line, o = s["headline"], s["reference_line"], s.get("oracle", {})
        row = {"best basis policy at the start": figures(max(h["basis_values"]))}
        for name, v in o.get("candidates", {}).items():
            row[f"PPO {name}"] = figures(v) + (" (chosen)" if name == o.get("chosen") else "")
        if not o.get("candidates"):   # the chosen candidate's value is the oracle's
            row["oracle π*"] = figures(h["oracle_value"])
        row |= {"oracle above the start": "yes" if h["oracle_value"] > max(h["basis_values"]) else "no",
                "reference line": f"{figures(line['value'])} ({line['name']})"}
        rows[s["seed"]] = row
    return pd.DataFrame(rows).T.rename_axis("pipeline seed")


MANY_DRAWS = 1000
"""beyond this many draws a count is not worth printing: the effect is about 0"""


def draws_count(n: float, about: bool = True) -> str:
    """``about 6 draws`` (``6 draws`` without ``about``), or ``more than 1,000 draws``
    beyond :data:`MANY_DRAWS`."""
    if n > MANY_DRAWS:
        return f"more than {MANY_DRAWS:,} draws"
    return f"{'about ' if about else ''}{int(n):,} draws"


def _settle_cell(c: dict) -> str:
    from companion.studies.draws import settle

    s = settle(c)
    return "—" if s is None else f"{draws_count(s[1], about=False)} to {s[0]} it"


FUTURE = "size of a future study: draws for 80% power (not a verdict)"
"""the claims table's column of :func:`companion.studies.draws.settle`'s draws"""


def counts_text(c: dict) -> str:
    """The three counts of a claim pooled over draws, side by side, as every page gives
    them: ``"holds in 1, not established in 1, refuted in 3 of 5 draws"``."""
    return (f"holds in {c['holds_in']}, not established in {c['unsettled_in']}, refuted in "
            f"{c['refuted_in']} of {c['draws']} draws")


def spread_text(c: dict) -> str:
    """The spread between draws of a pooled claim: ``"sd 0.0221 between draws, I² 48%"``
    (I² over the draws with a within-draw standard error, their count said where some draw
    has none; no I² with fewer than two)."""
    sd = "—" if c.get("between_sd") is None else figures(c["between_sd"], 3)
    k, n = c.get("se_draws") or 0, c["draws"]
    if c.get("i2") is None:
        return f"sd {sd} between draws, no I² with {k} of {n} draws having a within-draw standard error"
    some = "" if k == n else f" over the {k} of {n} draws with a within-draw standard error"
    return f"sd {sd} between draws, I² {c['i2']:.0%}{some}"


def random_effects_text(c: dict) -> str:
    """The DerSimonian-Laird random-effects estimate with its 95% interval,
    ``"0.233 [0.202, 0.263]"``, or a dash where fewer than two draws have a standard error."""
    return "—" if c.get("re_estimate") is None else interval(c["re_estimate"], c["re_lo"], c["re_hi"])


def draws_claims_frame(pooled: dict) -> pd.DataFrame:
    """Each claim pooled over draws (the draw as the unit): the mean effect with its 95% t
    interval over draws, the Holm-adjusted p, the verdict, the draws in which it holds, is
    not established and is refuted on its own trials (:func:`counts_text`'s counts), the
    between-draw spread, I-squared and the DerSimonian-Laird random-effects estimate
    (:func:`companion.studies.draws.heterogeneity`) beside the within-draw intervals'
    widths, and for a claim not established the size of a future study, the draws at which
    the test over draws would have 80% power to establish or refute it at its observed
    effect (:func:`companion.studies.draws.settle`; a size, not a verdict); rows (list,
    claim), the paper's claims first, each list its own Holm family."""
    from companion.racing.results import FAMILIES, family

    lists = {name: c.get("list", family(name)) for name, c in pooled["claims"].items()}

    def order(kv):   # the paper's list first, then the book's, then any other list
        return FAMILIES.index(lists[kv[0]]) if lists[kv[0]] in FAMILIES else len(FAMILIES)

    rows = {}
    for name, c in sorted(pooled["claims"].items(), key=order):
        widths = [hi - lo for lo, hi in c["within_draw"] if lo is not None and hi is not None]
        rows[(list_words(lists[name]), words(name))] = {"effect over draws [95%]": interval(c["estimate"], c["lo"], c["hi"]),
                      "Holm p": p_text(c.get("holm_p", np.nan)),
                      "verdict over draws": c["verdict"],
                      "draws: holds / not established / refuted":
                          f"{c['holds_in']} / {c['unsettled_in']} / {c['refuted_in']} of {c['draws']}",
                      "spread between draws (sd)": "—" if c["between_sd"] is None else figures(c["between_sd"], 2),
                      "I²": "—" if c["i2"] is None else f"{c['i2']:.0%}" + (
                          "" if c["se_draws"] == c["draws"] else f" ({c['se_draws']} draws)"),
                      "random effects (DL) [95%]": random_effects_text(c),
                      "mean width of a draw's interval": figures(float(np.mean(widths)), 2) if widths else "—",
                      FUTURE: _settle_cell(c)}
    out = pd.DataFrame(rows).T
    out.index.names = ["list", "claim"]
    return out


VERDICT_COLUMNS = ("effect over draws [95%]", "Holm p", "verdict over draws",
                   "draws: holds / not established / refuted")
"""the columns of :func:`draws_claims_frame` that say the verdict; the others say the spread"""


def draws_claims_tables(pooled: dict) -> tuple:
    """:func:`draws_claims_frame` as two tables that fit the book's column, each wrapped
    (:func:`companion.book.formatting.wrapped`): the verdicts (:data:`VERDICT_COLUMNS`),
    then the spread between draws and the size of a future study."""
    frame = draws_claims_frame(pooled)
    spread = [c for c in frame.columns if c not in VERDICT_COLUMNS]
    return wrapped(frame[list(VERDICT_COLUMNS)]), wrapped(frame[spread])


def readings_counts(over: dict | None) -> dict[str, str]:
    """Glue values for each claim of :func:`companion.studies.draws.pooled_readings`:
    ``r_<key>_holds`` ("2 of 5"), ``r_<key>_unsettled`` and ``r_<key>_refuted`` (the draws
    where it is not established and refuted), ``r_<key>_pooled`` (the verdict over the
    draws) and ``r_<key>_spread`` (:func:`spread_text`), ``<key>`` from
    :data:`companion.studies.readings.KEYS`; dashes when there are no pooled readings."""
    from companion.studies import readings

    out = {}
    for name, key in readings.KEYS.items():
        o = over[name] if over else None
        out[f"r_{key}_holds"] = f"{o['holds_in']} of {o['draws']}" if o else "—"
        out[f"r_{key}_unsettled"] = f"{o['verdicts'].count('not established')}" if o else "—"
        out[f"r_{key}_refuted"] = f"{o['verdicts'].count('refuted')}" if o else "—"
        out[f"r_{key}_pooled"] = o["verdict"] if o else "not computed"
        out[f"r_{key}_spread"] = spread_text(o) if o else "—"
    return out


DASH = "—"
"""what a glued count says when there are no draws to show"""

_TABLE2_NAMES = ("n_draws", "n_accepted", "trap_experts", "trap_clones", "trap_experts_accepted",
                 "trap_clones_accepted", "close_to_paper", "most_variable", "observed_spread",
                 "run_spread")


def draws_table2_words(pooled: dict | None) -> dict[str, str | int]:
    """What chapter 11 says of the experts and Table 2 over the draws, from
    :func:`companion.studies.draws.pooled`'s ``pooled`` (None when there are no draws to
    show: every value a dash). ``n_draws`` (an integer, as ``pooled`` gives it); the draws
    whose experts both met the rule (``n_accepted``, "4 of 5"); per reading ``r`` of
    :data:`companion.studies.draws.READINGS`, the draws where the trap holds
    (``trap_<r>``) and the same among the accepted draws (``trap_<r>_accepted``); how
    many of Table 2's simulated and observed values ("E[V" rows) have a median within 0.05
    of the paper's (``close_to_paper``, "3 of 6"); the most variable of those with its
    spread (``most_variable``); and the largest spread of the observed means
    (``observed_spread``) and of the values when run (``run_spread``), three decimals."""
    from companion.studies.draws import READINGS

    if pooled is None:
        return dict.fromkeys(_TABLE2_NAMES, DASH)
    n = pooled["draws"]
    out: dict[str, str | int] = {"n_draws": n, "n_accepted": f"{pooled['accepted']} of {n}"}
    for r in READINGS:
        out[f"trap_{r}"] = f"{pooled['trap'][r]} of {n}"
        out[f"trap_{r}_accepted"] = f"{pooled['trap_with_accepted_experts'][r]} of {pooled['accepted']}"
    mid = {k: v["median"] for k, v in pooled["table2"].items()}
    paper = {k: v["paper"] for k, v in pooled["table2"].items()}
    close = [k for k in mid if "E[V" in k and abs(mid[k] - paper[k]) <= 0.05]
    out["close_to_paper"] = f"{len(close)} of {sum('E[V' in k for k in mid)}"
    sd = {k: v["sd"] for k, v in pooled["table2"].items() if "E[V" in k}
    top = max(sd, key=sd.get)
    out["most_variable"] = f"{draws_table2_label(top)}, spread {sd[top]:.3f}"
    out["observed_spread"] = f"{max(v for k, v in sd.items() if 'E[V|mu_k]' in k):.3f}"
    out["run_spread"] = f"{max(v for k, v in sd.items() if 'do(' in k):.3f}"
    return out


_REFERENCE_NAMES = ("oracle_below", "line_names", "line_above", "warm_lost", "scratch_below", "line_values")
WARM = "from the best basis policy"
"""the oracle candidate that starts from the best basis policy (the other: "from scratch")"""


def draws_references_words(summaries: list[dict] | None) -> dict[str, str]:
    """What chapter 11 says of the references over the draws (``summaries``, one per draw,
    as :func:`draws_references_frame` reads them; None when there are no draws to show:
    every value a dash): the draws whose oracle ends no higher than the best basis policy
    starts (``oracle_below``, "2 of 5 draws (pipeline seeds 1, 3)", the seeds only if
    any), of those whose chosen oracle run is the one from that basis policy and ended
    below its start (``warm_lost``, a count), the draws whose run from random weights
    ends below the start (``scratch_below``, among the summaries that record the
    candidates), the reference lines' names (``line_names``, quoted, sorted), the draws
    where the line is above the oracle (``line_above``) and the line's values
    (``line_values``: "the same value in every draw" or "values from 0.281 to 0.317")."""
    if summaries is None:
        return dict.fromkeys(_REFERENCE_NAMES, DASH)
    h = [s["headline"] for s in summaries]
    below = [s["seed"] for s, x in zip(summaries, h) if x["oracle_value"] <= max(x["basis_values"])]
    lines = sorted({s["reference_line"]["name"] for s in summaries})
    above = sum(s["reference_line"]["value"] > x["oracle_value"] for s, x in zip(summaries, h))
    start = {s["seed"]: max(s["headline"]["basis_values"]) for s in summaries}
    lost = [s["seed"] for s in summaries if s.get("oracle", {}).get("chosen") == WARM
            and s["oracle"]["candidates"][WARM] < start[s["seed"]]]
    scratch = [s["oracle"]["candidates"]["from scratch"] < start[s["seed"]]
               for s in summaries if "oracle" in s]
    values = {s["reference_line"]["value"] for s in summaries}
    return {"oracle_below": f"{len(below)} of {len(summaries)} draws"
                            + (f" (pipeline seeds {listed(below)})" if below else ""),
            "line_names": ", ".join(f"“{n}”" for n in lines),
            "line_above": f"{above} of {len(summaries)}",
            "warm_lost": f"{len(lost)}",
            "scratch_below": f"{sum(scratch)} of {len(scratch)}",
            "line_values": ("the same value in every draw" if len(values) == 1 else
                            f"values from {min(values):.3f} to {max(values):.3f}")}
