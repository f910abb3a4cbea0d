"""Another reading of two of the paper's speed claims: a secondary analysis.

Chapter 07 tests the paper's claims about Fig. 2b by statistics fixed before their results
were seen. An audit of our numbers by independent code (the errata chapter says when)
pointed out that two of the paper's sentences admit another reading. This module computes
that reading beside the first; the verdicts of chapters 07 and 11 do not change with it.

- "finds the best basis policy function much faster than MAB without causal bounds"
  (Sec. 4 of :cite:`liu2021learning`). Chapter 07 counts the episodes until the output
  policy's *value* reaches the best basis policy's level (``found``). The evaluation grid
  (every M episodes) floors that count at M. Read literally, the sentence is about the
  *arm*: :func:`episodes_to_best_arm` counts, per episode, when the arm the method would
  output (line 10's mu_k*, :func:`companion.racing.transfer.output_arm`) becomes the best
  basis policy and stays it.
- "improves the learner's policy faster compared to existing imitation learning methods"
  (abstract). Chapter 07 tests the level reached: the final value, and the episodes to the
  best basis policy's level. Read as a rate, it is each method's gain over the policy it
  starts from: :func:`gain`.

The two claims form their own Holm list (:data:`LIST`).
"""

from __future__ import annotations

import numpy as np

from companion import stats
from companion.racing.results import TransferResult
from companion.racing.transfer import output_arm
from companion.ucb import CausalUCB

LIST = "readings"
"""the identifier of the Holm list of :func:`claims` (apart from chapter 07's two lists;
its words on the pages: ``companion.book.claims.LIST_WORDS``)"""

ARM_FOUND = "arm_vs_ucb_per_episode"
GAIN = "gain_vs_di"
NAMES = (ARM_FOUND, GAIN)
"""the two claims' identifiers (their words on the pages: ``companion.book.claims.WORDS``)"""
KEYS = {ARM_FOUND: "arm", GAIN: "gain"}
"""each claim's short name in the chapters' glue keys"""
FIRST_READING = {ARM_FOUND: "found_vs_ucb", GAIN: "final_vs_di"}
"""the claim of chapter 07 that reads the same words of the paper another way (the words:
``companion.book.claims.SOURCES`` of that claim)"""


def output_arms(arms, returns, n_arms: int) -> np.ndarray:
    """Line 10's mu_k* after each episode of one trial, replayed from the arms it played
    and their returns (T_k and V_hat_k are all that line 10 reads)."""
    arms, returns = np.asarray(arms), np.asarray(returns, float)
    if arms.shape != returns.shape or arms.ndim != 1:
        raise ValueError(f"arms {arms.shape} and returns {returns.shape} must be one trial's, of one shape")
    bandit, out = CausalUCB(n_arms), np.empty(len(arms), dtype=int)
    for i, (k, v) in enumerate(zip(arms, returns)):
        bandit.update(int(k), float(v))
        out[i] = output_arm(bandit)
    return out


def episodes_to_best_arm(result: TransferResult, method: str) -> np.ndarray:
    """Per trial: the episodes played when the arm the method would output becomes the
    best basis policy (highest start value) for good; E + 1, censored, if it is not the
    best one after the last episode."""
    r, k = result.runs[method], len(result.basis_values)
    out = []
    for arms, returns in zip(r["arms"], r["returns"]):
        wrong = np.flatnonzero(output_arms(arms, returns, k) != result.best_arm)
        out.append(1 if not len(wrong) else int(wrong[-1]) + 2)
    return np.array(out, dtype=float)


def gain(result: TransferResult, method: str) -> np.ndarray:
    """Per trial: the final value of the method's output policy less the start value of
    the policy it began as (the basis policy it outputs at the end, or pi_DI)."""
    r = result.runs[method]
    final = r["evals"][:, -1]
    if method == "direct_imitation":
        return final - result.di_value
    k = len(result.basis_values)
    ends = [output_arms(a, v, k)[-1] for a, v in zip(r["arms"], r["returns"])]
    return final - result.basis_values[np.array(ends, dtype=int)]


def claims(result: TransferResult) -> list[stats.Claim]:
    """Both claims on the paired trials of ``result``, Holm-corrected as one list."""
    found = {m: episodes_to_best_arm(result, m) for m in ("causal_ucb", "ucb")}
    gains = {m: gain(result, m) for m in ("causal_ucb", "direct_imitation")}
    return stats.adjust([
        stats.paired_claim(ARM_FOUND, "arm found(Alg. 1) - arm found(UCB)",
                           found["causal_ucb"] - found["ucb"], "<0", unit="episodes"),
        stats.paired_claim(GAIN, "gain(Alg. 1) - gain(DI)",
                           gains["causal_ucb"] - gains["direct_imitation"], ">0", unit="return")])


def censored(result: TransferResult, method: str) -> int:
    """Trials in which the method's output arm is not the best one at the end."""
    return int((episodes_to_best_arm(result, method) > result.episodes).sum())
