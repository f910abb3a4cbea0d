"""Small fabricated draws summaries for the draws tests (tests/test_draws_asserts.py,
tests/test_draws_heterogeneity.py): each claim's JSON form in each draw built from made-up
trials by the package's own claim rules, so that every draw is self-consistent."""

from __future__ import annotations

import numpy as np

from companion import stats
from companion.racing.results import family
from companion.studies import readings

MEANS = {"final_vs_di": (0.20, 0.25, 0.23), "regret_vs_di": (-6.0, -16.0, -10.0),
         "half_gap": (0.1, 0.48, 0.9)}
"""claim -> its mean in each of three draws (``half_gap``'s threshold is 0.5)"""
SIDES = {"final_vs_di": ">0", "regret_vs_di": "<0", "half_gap": ">0"}
READING_MEANS = {readings.ARM_FOUND: (0.3, -6.0, -14.0), readings.GAIN: (-0.04, -0.01, 0.02)}


def _claims(means: dict, sides: dict, d: int, rng) -> list[dict]:
    out = []
    for name, m in means.items():
        threshold = 0.5 if name == "half_gap" else 0.0
        x = rng.normal(0, 0.05 + abs(m[d]) / 4, 6)
        x = x - x.mean() + m[d]   # each draw's mean exactly as given
        c = (stats.one_sample_claim(name, "s", x, sides.get(name, "<0"), threshold=threshold)
             if name == "half_gap" else stats.paired_claim(name, "s", x, sides.get(name, "<0")))
        out.append(c)
    return out


def summaries(seeds=(0, 1, 2)) -> list[dict]:
    """Three draws' summaries with headline claims in both lists and the other readings."""
    rng = np.random.default_rng(7)
    arms = {f"mu_{k}": {"E[V|mu_k]": 0.5 - 0.3 * k, "E[V|do(mu_k)]": 0.1 * k, "E[V|do(expert)]": 0.1 * k,
                        "l_k": -2.0, "h_k eq. (4)": 0.39} for k in (0, 1)}
    out = []
    for d, seed in enumerate(seeds):
        head = _claims(MEANS, SIDES, d, rng)
        paper = stats.adjust([c for c in head if family(c.name) == "paper"])
        ours = stats.adjust([c for c in head if family(c.name) != "paper"])
        other = stats.adjust(_claims(READING_MEANS, {readings.ARM_FOUND: "<0", readings.GAIN: ">0"}, d, rng))
        out.append({"seed": seed, "profile": "ci", "numerics": {}, "code": "c0",
                    "experts": {str(u): {"accepted": True, "runs_needed": 1, "own_track_return": 0.4,
                                         "reference": 0.45, "finish_rate": 1.0} for u in (0, 1)},
                    "trap": {"experts": True, "clones": d != 1},
                    "headline": {"table2": arms, "claims": {c["name"]: {k: v for k, v in c.items() if k != "name"}
                                                            for c in stats.to_json(paper + ours)}},
                    "readings": {c["name"]: {k: v for k, v in c.items() if k != "name"}
                                 for c in stats.to_json(other)}})
    return out
