"""The book's tables: data frames with human labels, built from the package's results.

Presentation only: nothing cached imports this module, so changing a label or a format
rebuilds nothing.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import asdict

import numpy as np
import pandas as pd

from companion.racing import env as racing
from companion.racing.experts import TRACK_NAMES, accepted
from companion.paper import PAPER_TABLE2


def _value(v):
    """A constant or budget as a table shows it: tuples (one entry per track) joined,
    floats to four significant figures, integers with thousands separated."""
    if isinstance(v, tuple):
        return ", ".join(_value(x) for x in v)
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return figures(v, 4)
    return f"{v:,}" if isinstance(v, int) else str(v)


NBSP = "\u00a0"
"""the no-break space: between the parts of a number, an interval or a relation sign and
its number, so that a table cell or a line of prose never breaks inside them"""

SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
"""an exponent as superscripts (every one of them is in DejaVu Sans): "-5" -> "⁻⁵" """


def figures(v: float, digits: int = 3) -> str:
    """``v`` to ``digits`` significant figures, trailing zeros dropped: in plain notation,
    1874.3 -> "1,870", 6.5 -> "6.5", -0.6999999999999993 -> "-0.7", 0.01123 -> "0.0112";
    below 10^-4 in scientific notation, 0.0000982 -> "9.82 × 10⁻⁵" (no-break spaces
    around the ×), where plain notation would open with four zeros."""
    v = float(v)
    if not np.isfinite(v):
        return "" if np.isnan(v) else str(v)
    if abs(v) < 1e-9:   # zero, or the rounding noise of an exact computation
        return "0"
    rounded = float(f"{v:.{digits}g}")
    if abs(rounded) < 1e-4:
        mantissa, exponent = f"{rounded:.{digits - 1}e}".split("e")
        mantissa = mantissa.rstrip("0").rstrip(".") if "." in mantissa else mantissa
        return f"{mantissa}{NBSP}×{NBSP}10{str(int(exponent)).translate(SUPERSCRIPT)}"
    decimals = max(0, digits - 1 - int(np.floor(np.log10(abs(rounded)))))
    text = f"{rounded:,.{decimals}f}"
    return text.rstrip("0").rstrip(".") if "." in text else text


def relation(a: tuple[float, float], b: tuple[float, float],
             words: tuple[str, str, str] = ("fewer than", "more than", "within the interval of")) -> str:
    """How interval ``a = (lo, hi)`` stands to interval ``b``: wholly below it (the first
    word), wholly above it (the second) or overlapping it (the third)."""
    return words[0] if a[1] < b[0] else words[1] if a[0] > b[1] else words[2]


def sensitivity_relation(sens: pd.DataFrame, tie: str, scale: float) -> str:
    """How Algorithm 1 with tie rule ``tie`` stands to plain UCB at exploration scale
    ``scale`` in the frozen-arm sensitivity table (indexed by tie, scale, method), by their
    95% intervals of the worse-arm share: "fewer than", "more than" or "within the interval of"."""
    a, u = sens.loc[(tie, scale, "causal_ucb")], sens.loc[("mean", scale, "ucb")]
    return relation((float(a.lo), float(a.hi)), (float(u.lo), float(u.hi)))


_NUMBER = r"[-−]?\d[\d.,]*(?:\s×\s10[⁻⁰¹²³⁴⁵⁶⁷⁸⁹]+)?"
_UNBROKEN = re.compile(rf"\[{_NUMBER},\s{_NUMBER}\]|[<>≤≥]\s{_NUMBER}|{_NUMBER}")
"""what a line must not break inside: "[lo, hi]", "< 0.0001", "9.8 × 10⁻⁵" """


def unbroken(text):
    """``text`` with no-break spaces inside every interval's brackets ("[0.0072, 0.0378]"),
    between a relation sign and its number ("< 0.0001") and inside every number in
    scientific notation, so that a table cell wraps, if it must, only between them: an
    estimate and its interval may stand on two lines ("0.0225" over "[0.0072, 0.0378]"),
    an interval never does; anything but a string is returned as it is."""
    if not isinstance(text, str):
        return text
    return _UNBROKEN.sub(lambda m: re.sub(r"\s", NBSP, m.group(0)), text)


def listed(values, empty: str = "none") -> str:
    """Numbers as a sentence lists them: "0.5, 0.6, 0.9" (``empty`` for none)."""
    return ", ".join(f"{v:g}" for v in values) or empty


def interval(m: float, lo: float, hi: float, digits: int = 3) -> str:
    """"m [lo, hi]" by :func:`figures`; just ``m`` when there is no interval."""
    return f"{figures(m, digits)} [{figures(lo, digits)}, {figures(hi, digits)}]" if np.isfinite(lo) \
        else figures(m, digits)


def sig(df, digits: int = 3):
    """``df`` (a DataFrame, or a Series shown as one) with every float as text by
    :func:`figures`, for reading."""
    def text(v):
        return figures(v, digits) if isinstance(v, (float, np.floating)) else v
    return df.map(text) if isinstance(df, pd.DataFrame) else df.map(text).to_frame()


def corner(df):
    """``df`` with a lone row-index name moved into the header's corner cell.

    pandas prints a named index on a header row of its own, empty but for that name; the
    name of the columns it prints in the corner of the header row instead. Moving a
    single-level index's name there (when the columns have none) saves the empty row; any
    other frame is returned as it is."""
    if isinstance(df, pd.DataFrame) and df.index.nlevels == 1 and df.columns.nlevels == 1 \
            and df.index.name is not None and df.columns.name is None:
        return df.rename_axis(index=None, columns=df.index.name)
    return df


def show_frames_with_corner_names() -> None:
    """In a running IPython kernel, render every DataFrame through :func:`corner`, its
    cells through :func:`unbroken` (its HTML only: the frame itself, and its text repr,
    are unchanged). Called by
    :func:`companion.book.plotting.use_style`; outside IPython it does nothing."""
    try:
        from IPython import get_ipython
    except ImportError:
        return
    shell = get_ipython()
    if shell is not None:
        shell.display_formatter.formatters["text/html"].for_type(
            pd.DataFrame, lambda df: corner(df.map(unbroken))._repr_html_())


def wrapped(df, digits: int = 3):
    """``df`` for reading: every cell's full text, wrapped within its column (never cut
    with "..."), headers and row names broken only between words, floats by
    :func:`figures`, intervals never broken (:func:`unbroken`; a pandas Styler)."""
    def text(v):
        return unbroken(figures(v, digits) if isinstance(v, (float, np.floating)) else v)
    th = [("white-space", "normal"), ("overflow-wrap", "normal"), ("text-align", "left")]
    return (corner(df).style.format(text, na_rep="", escape="html").set_table_attributes('class="dataframe"')
              .format_index(escape="html", axis=0).format_index(escape="html", axis=1)
              .set_properties(**{"white-space": "normal", "text-align": "left"})
              .set_table_styles([{"selector": "th", "props": th}]))


def constants_frame():
    """Every constant of the environment: name, value, meaning, origin (a DataFrame)."""
    rows = [(n, _value(getattr(racing, n)), m, o) for n, (m, o) in racing.CONSTANTS.items()]
    return pd.DataFrame(rows, columns=["constant", "value", "meaning", "from"]).set_index("constant")


def budgets_frame(budgets: dict[str, dict]):
    """Every budget of every stage, one column per profile: ``budgets`` maps a stage's
    name to its ``BUDGETS`` (profile -> dataclass instance). A DataFrame indexed by
    (stage, budget)."""
    rows = [{"stage": stage, "budget": field.replace("_", " "),
             **{p: _value(asdict(inst)[field]) for p, inst in per_profile.items()}}
            for stage, per_profile in budgets.items() for field in asdict(next(iter(per_profile.values())))]
    return pd.DataFrame(rows).set_index(["stage", "budget"])


def observation_frame(obs: np.ndarray | None = None):
    """The observation's entries: index, name, bounds, and the values of ``obs`` if given."""
    space = racing.ContextRacingEnv().observation_space
    df = pd.DataFrame({"entry": racing.OBSERVATION, "min": space.low, "max": space.high})
    if obs is not None:
        df["value"] = obs
    return df.rename_axis("index")


def driver_frame(stats: dict[tuple[str, int], dict[str, float]]):
    """One row per (driver, track) of :func:`evaluate` results (a DataFrame)."""
    rows = [{"driver": name, "track": f"U={u} ({'straight' if u == 0 else 'curved'})",
             "mean return V": s["return"], "SE of the mean": s["se"], "finish rate": s["finish_rate"],
             "mean steps": s["steps"], "mean contact steps": s["contacts"]} for (name, u), s in stats.items()]
    return pd.DataFrame(rows).set_index(["driver", "track"])


def runs_frame(bundle):
    """Every PPO run of both experts on its own track, the chosen ones marked (a DataFrame)."""
    rows = [{"expert": f"U={u} ({TRACK_NAMES[u]})", "seed": r["seed"], "chosen": "yes" if j == bundle.chosen[u] else "",
             "accepted": "yes" if accepted(r) else "no",
             "finish rate": r["finish_rate"], "mean return V": r["mean_return"],
             "track's reference": "" if r["reference"] is None else r["reference"], "mean steps": r["mean_steps"],
             "mean return V, greedy actions": r["greedy_mean_return"],
             "mean steps, greedy actions": r["greedy_mean_steps"]}
            for u, reps in bundle.runs.items() for j, r in enumerate(reps)]
    return pd.DataFrame(rows).set_index(["expert", "seed"])


SUB = str.maketrans("0123456789k", "₀₁₂₃₄₅₆₇₈₉ₖ")
"""digits (and k) as subscripts, for arm names in tables: "μ" + "0".translate(SUB) is μ₀"""


def arm(k) -> str:
    """The book's name of basis policy ``k`` in a table: μ₀, μ₁, ..."""
    return "μ" + str(k).translate(SUB)


TABLE2_ROWS = {"p": "P(μₖ), share of the records", "empirical_mean": "E[V | μₖ], mean in the data",
               "true_value": "E[V | do(μₖ)], clone run", "true_value_se": "standard error of the clone run",
               "expert_value": "E[V | do(μₖ)], expert run", "lower": "lₖ, lower bound",
               "upper": "hₖ, eq. (4)", "upper3": "hₖ, eq. (3)"}
"""Table2 field -> row label; the paper prints the mean, one true value, lₖ and hₖ (eq. (4))."""
PAPER_FIELDS = {"empirical_mean": "empirical_mean", "expert_value": "true_value", "lower": "lower",
                "upper": "upper"}
"""Table2 field -> the paper's printed row beside it: its one "true value" is the expert's run
(its Sec. 4), so it sits beside ``expert_value``; the clones' values have no printed twin."""


def table2_frame(t, paper: bool = True):
    """The Table 2 analogue for reading: one row per quantity, one column per basis policy
    (ours, and the paper's printed value beside it, blank where it prints none); the
    paper's one "true value" row is set beside the experts' values, as its text defines it."""
    cols = {}
    for k in range(len(t.p)):
        cols[f"{arm(k)}, ours"] = {label: figures(float(getattr(t, f)[k])) for f, label in TABLE2_ROWS.items()}
        if paper and k < 2:
            cols[f"{arm(k)}, paper"] = {TABLE2_ROWS[f]: figures(PAPER_TABLE2[q][k]) for f, q in PAPER_FIELDS.items()}
    return pd.DataFrame(cols).reindex(list(TABLE2_ROWS.values())).fillna("").rename_axis("Table 2")


def policy_label(name: str) -> str:
    """A policy's code name as the book's tables name it: mu_0 -> μ₀ (clone), pi_DI ->
    direct imitation (π_DI), expert_1 -> expert, curved track."""
    if name.startswith("mu_"):
        return f"{arm(name[3:])} (clone)"
    if name.startswith("expert_"):
        return f"expert, {TRACK_NAMES[int(name[7:])]} track"
    return {"pi_DI": "direct imitation (π_DI)"}.get(name, name)


def clone_report_frame(b, episodes: int | None = None):
    """Held-out action accuracy and return per track (finish rate) of every clone and expert;
    with ``episodes`` (the forced-track episodes per track behind them) the track columns
    say how many, so that they are not read as another table's estimate of the same value."""
    runs = "" if episodes is None else f" ({episodes:,} episodes)"
    rows = {}
    for name, per_track in b.track_returns.items():
        test, train = b.accuracy.get(name, [float("nan")] * 2)
        rows[policy_label(name)] = {
            "held-out accuracy": figures(test, 2) if np.isfinite(test) else "",
            "train accuracy": figures(train, 2) if np.isfinite(train) else "",
            **{f"V, {TRACK_NAMES[u]} track{runs}": figures(v) for u, (v, _) in enumerate(per_track)},
            **{f"finished, {TRACK_NAMES[u]} track": f"{f:.0%}" for u, (_, f) in enumerate(per_track)}}
    return pd.DataFrame(rows).T.rename_axis("policy")


METHOD_LABELS = {"causal_ucb": "Algorithm 1", "ucb": "UCB without bounds", "direct_imitation": "direct imitation"}
"""How the book names the three methods of Fig. 2b."""

_TRANSFER_COLUMNS = {"final return": "final value", "cumulative regret": "regret vs the oracle",
                     "share on worse arm": "share of episodes on a worse arm",
                     "episodes to best-basis level": "episodes to the best basis policy's level",
                     "episodes to halfway": "episodes to halfway to the reference line",
                     "episodes to settle": "episodes to settle", "spread": "spread across trials"}


def transfer_frame(table: pd.DataFrame, censor_at: float | None = None) -> pd.DataFrame:
    """``TransferResult.table()`` for reading: human labels, "mean [95% interval]" with three
    significant figures; an episode count whose interval reaches ``censor_at`` (the count
    given to a curve that never gets there, E + M) is marked as censored."""
    out = {}
    for col, label in _TRANSFER_COLUMNS.items():
        if col not in table.columns:
            continue
        cells = []
        for m in table.index:
            v = table.loc[m, col]
            lo, hi = table.loc[m].get(f"{col} lo", np.nan), table.loc[m].get(f"{col} hi", np.nan)
            if not np.isfinite(v):
                cells.append("")
            elif censor_at is not None and col.startswith("episodes") and np.isclose(v, censor_at):
                cells.append(f"never (counted as {v:.0f})")
            else:
                text = interval(v, lo, hi)
                if censor_at is not None and col.startswith("episodes") and hi >= censor_at:
                    text += " (some trials never)"
                cells.append(text)
        out[label] = cells
    return pd.DataFrame(out, index=[METHOD_LABELS.get(m, m) for m in table.index])


def range_frame(frame: pd.DataFrame) -> pd.DataFrame:
    """``table2.range_comparison`` for reading: three significant figures, a yes/no column."""
    out = frame.copy()
    for col in out.columns:
        if out[col].dtype == bool or col == "bounds hold":
            out[col] = np.where(out[col].astype(bool), "yes", "no")
        else:
            out[col] = [figures(float(v)) for v in out[col]]
    return out.rename(columns=symbol_label, index=lambda n: n.replace("paper-implied V_l", "Vₗ implied by the paper's Table 2"))


def symbol_label(name: str) -> str:
    """A code name of the paper's symbols as the book prints them: V_l -> Vₗ, l_0 -> l₀,
    "h_1 eq. (3)" -> "h₁, eq. (3)"; other names unchanged."""
    name = {"V_l": "Vₗ", "V_u": "Vᵤ"}.get(name, name)
    m = re.match(r"^([lh])_(\d+|k)(.*)$", name)
    if m:
        rest = m.group(3).strip()
        name = m.group(1) + m.group(2).translate(SUB) + (f", {rest}" if rest else "")
    return name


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


def table2_readings(t) -> pd.DataFrame:
    """Table 2's two readings side by side (the true value as the experts' run without
    their context, the paper's reading, and as the clones' run, the deployed policies): the
    arm with the highest mean in the data, the arm with the highest true value, and
    whether eqs. (3) and (4) both contain every true value."""
    readings = {"experts (the paper's reading)": t.expert_value, "clones (deployed)": t.true_value}
    contains = {n: bool(np.all((t.lower <= v) & (v <= t.upper)) and np.all((t.lower3 <= v) & (v <= t.upper3)))
                for n, v in readings.items()}
    return pd.DataFrame({
        "highest mean in the data": arm(int(np.argmax(t.empirical_mean))),
        "highest true value": {n: arm(int(np.argmax(v))) for n, v in readings.items()},
        "bounds (3) and (4) contain the true values": {n: "yes" if ok else "no" for n, ok in contains.items()},
    }).rename_axis("true value of")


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
    return "—" if s is None else f"{draws_count(s[1], about=False)} to {s[0]}"


def draws_claims_frame(pooled: dict) -> pd.DataFrame:
    """Each claim pooled over draws (the draw as the unit): the mean effect with its 95% t
    interval over draws, the Holm-adjusted p, the verdict, the draws in which it holds on
    its own trials, the within-draw intervals' widths beside the between-draw spread, and
    for a claim not established the draws that would establish or refute it at its
    observed effect with 80% power (:func:`companion.studies.draws.settle`);
    rows (list, claim), the paper's claims first, each list its own Holm family."""
    from companion.racing.results import FAMILIES, family

    lists = {name: c.get("list", family(name)) for name, c in pooled["claims"].items()}

    def order(kv):   # the paper's list first, then the book's, then any other list
        return FAMILIES.index(lists[kv[0]]) if lists[kv[0]] in FAMILIES else len(FAMILIES)

    rows = {}
    for name, c in sorted(pooled["claims"].items(), key=order):
        widths = [hi - lo for lo, hi in c["within_draw"] if lo is not None and hi is not None]
        rows[(lists[name], name)] = {"effect over draws [95%]": interval(c["estimate"], c["lo"], c["hi"]),
                      "Holm p": "—" if not np.isfinite(c.get("holm_p", np.nan)) else
                      ("< 0.0001" if c["holm_p"] < 1e-4 else figures(c["holm_p"], 2)),
                      "verdict over draws": c["verdict"],
                      "holds in draws": f"{c['holds_in']} of {c['draws']}",
                      "spread between draws (sd)": figures(float(np.std(c["per_draw"], ddof=1)) if c["draws"] > 1 else 0.0, 2),
                      "mean width of a draw's interval": figures(float(np.mean(widths)), 2) if widths else "—",
                      "draws to settle it (80% power)": _settle_cell(c)}
    out = pd.DataFrame(rows).T
    out.index.names = ["list", "claim"]
    return out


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


def readings_counts(over: dict | None) -> dict[str, str]:
    """Glue values for each claim of :func:`companion.studies.draws.pooled_readings`:
    ``r_<key>_holds`` ("2 of 5"), ``r_<key>_refuted`` and ``r_<key>_pooled`` (the verdict
    over the draws), ``<key>`` from :data:`companion.studies.readings.KEYS`; dashes when
    there are no pooled readings."""
    from companion.studies import readings

    out = {}
    for name, key in readings.KEYS.items():
        o = over[name] if over else None
        out[f"r_{key}_holds"] = f"{o['holds_in']} of {o['draws']}" if o else "—"
        out[f"r_{key}_refuted"] = f"{o['verdicts'].count('refuted')}" if o else "—"
        out[f"r_{key}_pooled"] = o["verdict"] if o else "not computed"
    return out


def readings_frame(other, first, trials: int) -> pd.DataFrame:
    """:mod:`companion.studies.readings`' claims in one draw (``other``), each beside the
    paper's words it reads and the verdict of chapter 07's claim on the same words
    (found in ``first``, chapter 07's claims)."""
    from companion.book.claims import p_text
    from companion.studies import readings

    firsts = {c.name: c for c in first}
    rows = {}
    for c in other:
        f = firsts[readings.FIRST_READING[c.name]]
        words, where = readings.QUOTES[c.name]
        rows[c.name] = {"the paper's words": f"“{words}” ({where})",
                        "chapter 07's reading": f"{f.name}: {f.verdict}",
                        "this reading: effect [95%]": f"{interval(c.estimate, c.lo, c.hi)} {c.unit}".strip(),
                        "Holm p": p_text(c.holm_p), "verdict": c.verdict}
    return pd.DataFrame(rows).T.rename_axis(f"this draw ({trials} trials)")


def costs_frame(inventory: list[dict]) -> pd.DataFrame:
    """The artifact cache's inventory (:func:`companion.pipeline.artifacts.inventory`) per
    stage: results, compute time, size on disk and the machines that built them."""
    inv = pd.DataFrame(inventory)
    costs = (inv.groupby("stage", sort=False)
                .agg(results=("folder", "size"), seconds=("build_seconds", "sum"), MB=("megabytes", "sum"),
                     machine=("machine", lambda m: "; ".join(sorted(set(m))))))
    return pd.DataFrame({"results in the cache": costs.results,
                         "compute time (s)": [figures(s) if s >= 1 else f"{s:.1f}" for s in costs.seconds],
                         "size on disk": [f"{figures(mb)} MB" if mb >= 0.1 else f"{figures(1024 * mb)} KB"
                                          for mb in costs.MB],
                         "machine": costs.machine})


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


def search_sentence(s: dict) -> str:
    """:func:`companion.studies.search.summary`'s counts as a sentence."""
    def verb(n, one, many):
        return one if n == 1 else many
    return (f"Of the {s['schemes']} schemes, {s['up']} {verb(s['up'], 'raises', 'raise')} the policy within "
            f"E episodes beyond {verb(s['up'], 'its', 'their')} interval (the lower end of the change above "
            f"zero) and {s['down']} {verb(s['down'], 'lowers', 'lower')} it beyond "
            f"{verb(s['down'], 'its', 'their')} interval.")


def search_frame(ranking: pd.DataFrame) -> pd.DataFrame:
    """The fine-tuning search for reading: each scheme's change over its start with its
    95% interval, the share of the gap to the reference line closed, and the seconds per run."""
    out = pd.DataFrame(index=ranking.index)
    change = ranking["final"] - ranking["start"]
    out["change over the start"] = [interval(c, lo - s0, hi - s0) for c, lo, hi, s0 in
                                    zip(change, ranking["lo"], ranking["hi"], ranking["start"])]
    out["share of the gap closed"] = [figures(g, 2) for g in ranking["gap closed"]]
    out["seconds per run"] = [f"{x:.0f}" for x in ranking["seconds per run"]]
    return out


SCHEME_LABELS = {"lr": "Adam step size", "update_every": "episodes between updates",
                 "replay": "episodes replayed per update", "epochs": "epochs per update",
                 "minibatch": "samples per gradient step", "gae_lambda": "GAE λ",
                 "critic_warmup": "critic-only episodes first", "anchor": "weight of KL to the clone",
                 "target_kl": "target KL"}
"""Fine-tuning scheme field -> column label (the fields the search varies; see finetune.Finetune)."""


def schemes_frame(schemes) -> pd.DataFrame:
    """The fine-tuning schemes side by side: one column per scheme, one row per setting."""
    cols = {name: {label: _value(getattr(s, field)) if getattr(s, field) is not None else "none"
                   for field, label in SCHEME_LABELS.items()} for name, s in schemes.items()}
    return pd.DataFrame(cols).rename_axis("setting")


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


def arms_frame(setup, ref: dict, oracle_value: float) -> pd.DataFrame:
    """The transfer experiment's ingredients: each arm's bounds from Table 2 and the mixed
    value at the start of every policy the methods start from, with the oracle's."""
    rows = {f"{arm(k)} (basis policy)": {"lower bound lₖ": figures(lo), "cap hₖ": figures(hi),
                                         "mixed value at the start": figures(v)}
            for k, (lo, hi, v) in enumerate(zip(setup.lower, setup.upper, ref["basis_values"]))}
    rows["direct imitation (π_DI)"] = {"mixed value at the start": figures(ref["di_value"])}
    rows["oracle (π*)"] = {"mixed value at the start": figures(oracle_value)}
    return pd.DataFrame.from_dict(rows, orient="index").fillna("").rename_axis("policy")


def oracle_frame(candidates: pd.DataFrame) -> pd.DataFrame:
    """The oracle candidates (``oracle.oracle_candidates``): the value on the selection seeds
    that chose between them, the value on the evaluation seeds, the training time."""
    return pd.DataFrame({"value on the selection seeds": [figures(v) for v in candidates["selection_value"]],
                         "value on the evaluation seeds": [figures(v) for v in candidates["value"]],
                         "training (s)": [f"{s:.0f}" for s in candidates["seconds"]],
                         "chosen": ["yes" if c else "" for c in candidates["chosen"]]},
                        index=pd.Index([f"PPO {n}" for n in candidates.index], name="oracle candidate"))


FINGERPRINT_LABELS = {"torch": "PyTorch", "torch_cpu": "PyTorch's CPU kernels", "mkl_cbwr": "MKL branch (MKL_CBWR)",
                      "openblas": "OpenBLAS core (NumPy)", "numpy": "NumPy", "machine": "machine"}
"""``numerics.fingerprint`` key -> row label"""


def fingerprint_frame(fp: dict[str, str]) -> pd.DataFrame:
    """The floating-point code paths of this build (``numerics.fingerprint``), one per row."""
    return pd.DataFrame({"this build": {FINGERPRINT_LABELS.get(k, k): v for k, v in fp.items()}})


PPO_LABELS = {"n_steps": "steps per environment per rollout", "batch_size": "minibatch size",
              "n_epochs": "epochs per update", "learning_rate": "Adam step size", "gae_lambda": "GAE λ",
              "clip_range": "clip range ε", "ent_coef": "entropy weight"}
"""stable-baselines3 PPO argument -> row label"""


def ppo_settings_frame(ppo_kwargs: dict, policy_kwargs: dict, gamma: float, n_envs: int, budget) -> pd.DataFrame:
    """The experts' PPO settings for reading: SB3's arguments by what they mean (the name in
    brackets), the network as layer widths, and the per-track budgets as "straight / curved"."""
    rows = {f"{PPO_LABELS.get(k, k)} ({k})": _value(v) for k, v in ppo_kwargs.items()}
    rows["discount γ"] = _value(gamma)
    rows["environments per rollout"] = _value(n_envs)
    for k, v in policy_kwargs.items():
        if k == "net_arch" and isinstance(v, dict):
            v = "; ".join(f"{'actor' if part == 'pi' else 'critic' if part == 'vf' else part}: "
                          f"{' x '.join(map(str, widths))}" for part, widths in v.items())
        rows[f"network ({k})"] = v if isinstance(v, str) else _value(v)
    rows["PPO steps per run, straight / curved"] = " / ".join(_value(x) for x in budget.timesteps)
    rows["most PPO runs per expert, straight / curved"] = " / ".join(_value(x) for x in budget.max_runs)
    rows["PPO seed of run j"] = f"{budget.seed} + j"
    rows["acceptance: finish rate on its own track at least"] = f"{budget.min_finish_rate:.0%}"
    rows["acceptance: mean return at most this far below the track's reference"] = _value(budget.margin)
    return pd.DataFrame({"value": rows}).rename_axis(None)


def feature_label(name: str) -> str:
    """A trajectory feature of ``basis.trajectory_features`` in words: "q90[2]" -> "90th
    percentile of last action 0: maintain speed"."""
    stats = {"mean": "mean", "std": "spread", "q10": "10th percentile", "q50": "median", "q90": "90th percentile"}
    if "[" not in name:
        return name
    stat, index = name[:-1].split("[")
    return f"{stats.get(stat, stat)} of {racing.OBSERVATION[int(index)]}"


def loadings_frame(loadings) -> pd.DataFrame:
    """``basis.top_loadings`` as a table: each feature in words and its weight."""
    return pd.DataFrame({"weight": [figures(w, 2) for _, w in loadings]},
                        index=pd.Index([feature_label(n) for n, _ in loadings], name="feature"))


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
