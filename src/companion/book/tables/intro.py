"""The landing page's words and numbers (``book/intro.md``): each function returns a dict
glue name -> value, which the page glues in a loop; the headline draw's trap and Table 2,
its claims and their counts over the draws, the other reading of the paper's words,
Example 1, the check of Theorem 1, and the racing runs' ties and compute."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from companion.book.tables.draws import counts_text, draws_count, readings_counts, spread_text

if TYPE_CHECKING:
    from companion.racing.table2 import Table2
    from companion.stats import Claim


HEADLINE_CLAIMS = {"di": "final_vs_di", "worse": "worse_arm_vs_ucb", "found": "found_vs_ucb",
                   "spread": "spread_vs_ucb"}
"""the landing page's glue-name prefix -> the claim of chapter 07 it states (its name in
:meth:`companion.racing.results.TransferResult.claim_list`): beats direct imitation, fewer
episodes on the worse arm than plain UCB, fewer episodes than plain UCB, less variance
than plain UCB"""


def headline_words(profile: str, t: Table2, trials: int, trap: bool, pooled: Mapping | None) -> dict[str, str | int]:
    """The racing half in a few words, for profile ``profile``'s headline draw: whether the
    trap reproduces (``trap``, in both readings of Table 2; ``trap_head``, ``trap_body``),
    whether Theorem 1's bounds of Table 2 ``t`` contain both experts' true values
    (``bounds_text``: every ``lower <= expert_value <= upper``), in how many of the draws
    the trap holds (``trap_draws``, from :func:`companion.studies.draws.pooled`'s
    ``pooled``, None when there are no draws), the ``profile`` and the ``trials`` (an
    integer), and Table 2's observed means and true values of arms 0 and 1 (``obs0``,
    ``obs1``, ``do0``, ``do1``, three decimals)."""
    bounds_hold = bool(np.all((t.lower <= t.expert_value) & (t.expert_value <= t.upper)))
    return {"trap_head": "The trap reproduces." if trap else "The trap does not reproduce in this draw.",
            "trap_body": ("but run on every episode it is the worse one" if trap else
                          "and run on every episode it is not the worse one"),
            "bounds_text": ("contain both true values" if bounds_hold else
                            "do not contain both true values (eq. (4)'s assumption fails here)"),
            "trap_draws": (f"in {pooled['trap']['experts']} of {pooled['draws']} draws" if pooled
                           else "in a count of draws that chapter 11 gives once `make draws` has run"),
            "profile": profile,
            "trials": trials,
            "obs0": f"{t.empirical_mean[0]:.3f}",
            "obs1": f"{t.empirical_mean[1]:.3f}",
            "do0": f"{t.expert_value[0]:.3f}",
            "do1": f"{t.expert_value[1]:.3f}"}


def claim_words(claims: Sequence[Claim], pooled: Mapping | None,
                names: Mapping[str, str] = HEADLINE_CLAIMS) -> dict[str, str]:
    """For each glue prefix ``key`` of ``names`` (prefix -> claim name), the claim of
    ``claims`` (this draw's) in three glue values: ``<key>_verdict``, ``<key>_effect``
    (the estimate with its 95% interval, three significant figures) and ``<key>_draws``,
    its counts over the draws of ``pooled`` (:func:`companion.studies.draws.pooled`; None
    when there are no draws): the draws in which it holds, is not established and is
    refuted (:func:`companion.book.tables.draws.counts_text`), the spread between them
    (:func:`companion.book.tables.draws.spread_text`), its verdict pooled over them and,
    for a claim not established, the size of a future study that would settle it, said
    as such (:func:`companion.studies.draws.settle`)."""
    from companion.studies.draws import settle

    verdict = {c.name: c for c in claims}
    out = {}
    for key, name in names.items():
        v = verdict[name]
        out[f"{key}_verdict"] = v.verdict
        out[f"{key}_effect"] = f"{v.estimate:.3g} [{v.lo:.3g}, {v.hi:.3g}]"
        c = pooled["claims"][name] if pooled else None
        s = settle(c) if c else None   # draws to settle a claim not established
        out[f"{key}_draws"] = (f"over the draws it {counts_text(c)} ({spread_text(c)}); "
                               f"pooled over them, {c['verdict']}"
                               + (f"; the size of a future study, not a verdict: {draws_count(s[1])} "
                                  f"would have 80% power to {s[0]} it" if s else "")
                               if c else "its count over draws is in chapter 11 once `make draws` has run")
    return out


def reading_words(other: Sequence[Claim], over: Mapping | None) -> dict[str, str]:
    """The paper's words read another way (:func:`companion.studies.readings.claims` of
    this draw, ``other``): each reading's verdict (``r_<key>``, ``<key>`` from
    :data:`companion.studies.readings.KEYS`), then its counts over the draws
    (:func:`companion.book.tables.draws.readings_counts` of ``over``,
    :func:`companion.studies.draws.pooled_readings`; None without draws)."""
    from companion.studies import readings

    named = {c.name: c for c in other}
    return {f"r_{key}": named[name].verdict for name, key in readings.KEYS.items()} | readings_counts(over)


def example1_words(obs: np.ndarray, do: np.ndarray, di: np.ndarray) -> dict[str, str]:
    """Example 1 in numbers, from its observational means ``obs``, interventional means
    ``do`` and direct imitation's action shares ``di``: the records' means, action 0 first
    (``ex_obs``, "10 against 3.7"), the true values, action 1 first as the sentence reads
    (``ex_do``), direct imitation's value ``di @ do`` (``ex_di``) and whether it lies
    between the two true values (``ex_di_side``)."""
    value = float(di @ do)
    return {"ex_obs": f"{obs[0]:g} against {obs[1]:g}",
            "ex_do": f"{do[1]:g} against {do[0]:g}",
            "ex_di": f"{value:g}",
            "ex_di_side": "between the two" if do.min() < value < do.max() else "not between them"}


def theorem1_words(check: Mapping[str, int]) -> dict[str, str]:
    """:func:`companion.bandit.model.check_theorem1`'s counts, thousands separated: the
    models (``thm_models``), the violations of eq. (3) (``thm_eq3``), the models that meet
    eq. (4)'s assumption (``thm_met``) and eq. (4)'s violations with the assumption met
    (``thm_eq4_met``) and not met (``thm_eq4_not``)."""
    return {"thm_models": f"{check['models']:,}",
            "thm_eq3": f"{check['eq3_violations']:,}",
            "thm_met": f"{check['assumption_holds']:,}",
            "thm_eq4_met": f"{check['eq4_violations_assumption']:,}",
            "thm_eq4_not": f"{check['eq4_violations_no_assumption']:,}"}


def racing_words(ties: np.ndarray, inventory: Iterable[Mapping]) -> dict[str, str]:
    """The racing runs in two numbers: the share of Algorithm 1's choices after its first
    pulls that were ties at the cap (``tie_share``, a percentage; ``ties`` per run, from
    :func:`companion.racing.transfer.tie_share`) and the core-minutes that the cached
    stages of ``inventory`` (:func:`companion.pipeline.artifacts.inventory`) took to build
    (``core_minutes``; a stage with no recorded time counts 0)."""
    minutes = sum(r["build_seconds"] or 0 for r in inventory) / 60
    return {"tie_share": f"{np.mean(ties):.0%}", "core_minutes": f"{minutes:,.0f}"}
