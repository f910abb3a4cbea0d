"""Chapter 07's tables: the transfer experiment's ingredients, the oracle, the
fine-tuning search and Fig. 2b's results, and the frozen-arm sensitivity's wording."""

from __future__ import annotations

import numpy as np
import pandas as pd

from companion.book.formatting import arm, figures, interval, relation, value_text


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


SCHEME_LABELS = {"lr": "Adam step size", "update_every": "episodes between updates",
                 "replay": "episodes replayed per update", "epochs": "epochs per update",
                 "minibatch": "samples per gradient step", "gae_lambda": "GAE λ",
                 "critic_warmup": "critic-only episodes first", "anchor": "weight of KL to the clone",
                 "target_kl": "target KL"}
"""Fine-tuning scheme field -> column label (the fields the search varies; see finetune.Finetune)."""


def schemes_frame(schemes) -> pd.DataFrame:
    """The fine-tuning schemes side by side: one column per scheme, one row per setting."""
    cols = {name: {label: value_text(getattr(s, field)) if getattr(s, field) is not None else "none"
                   for field, label in SCHEME_LABELS.items()} for name, s in schemes.items()}
    return pd.DataFrame(cols).rename_axis("setting")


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


def sensitivity_relation(sens: pd.DataFrame, tie: str, scale: float) -> str:
    """How Algorithm 1 with tie rule ``tie`` stands to plain UCB at exploration scale
    ``scale`` in the frozen-arm sensitivity table (indexed by tie, scale, method), by their
    95% intervals of the worse-arm share: "fewer than", "more than" or "within the interval of"."""
    a, u = sens.loc[(tie, scale, "causal_ucb")], sens.loc[("mean", scale, "ucb")]
    return relation((float(a.lo), float(a.hi)), (float(u.lo), float(u.hi)))
