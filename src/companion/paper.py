"""The paper's printed numbers, quoted (never computed): Example 1, Table 2, the claims.

Liu, Zhang, Shen, Zavlanos (L4DC 2021). Everything here is copied from the paper's text
so that the chapters can set it beside our own results; nothing in the package derives a
result from these numbers except where a chapter says so (the V_l that Table 2 implies).
"""

from __future__ import annotations

PAPER_EXAMPLE1 = {"E[r|do(a=0)]": 6.0, "E[r|do(a=1)]": 6.5, "E[r|a=0]": 10.0, "E[r|a=1]": 3.7,
                  "pi_DI(a=1)": 0.5}
"""Example 1 as printed."""

PAPER_TABLE2 = {"empirical_mean": (0.479, 0.244), "true_value": (-0.10, 0.22), "lower": (-0.89, -2.69),
                "upper": (0.407, 0.407)}
"""Table 2 as printed: rows mu_0, mu_1."""

PAPER_TRIALS = 10
"""Trials per curve of Figure 2b (its caption)."""

PAPER_CLAIMS = {
    "found_vs_ucb": "Alg. 1 finds the best basis policy much faster than UCB without bounds",
    "found_vs_di": "Alg. 1 needs fewer episodes than direct imitation",
    "spread_vs_ucb": "Alg. 1 has the lowest training variance (vs UCB)",
    "spread_vs_di": "Alg. 1 has the lowest training variance (vs direct imitation)",
    "final_vs_di": "Alg. 1 improves the learner's policy faster than imitation learning",
    "worse_arm_vs_ucb": "the caps cut the exploration of the worse basis policy",
}
"""The claims the paper's text makes about Figure 2b (paraphrased), keyed by the claims'
identifiers (``companion.racing.results.PAPER_IDS``). No cached stage imports this module:
what the paper printed is set beside our results, never an input of them."""
