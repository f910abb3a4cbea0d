"""Chapter 09's tables: the choices of V_l and V_u on the paper's Table 2 (section 4), the
simulator's deviations from the paper's (section 5), the paper's words read another way,
in one draw, beside chapter 07's reading of the same words (section 8), and what the
paper gives no number for (section 9)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from companion.book.claims import p_text, source, words
from companion.book.formatting import interval


def readings_frame(other, first, trials: int) -> pd.DataFrame:
    """:mod:`companion.studies.readings`' claims in one draw (``other``), each beside the
    paper's words it reads and the verdict of chapter 07's claim on the same words
    (found in ``first``, chapter 07's claims)."""
    from companion.studies import readings

    firsts = {c.name: c for c in first}
    rows = {}
    for c in other:
        f = firsts[readings.FIRST_READING[c.name]]
        rows[words(c.name)] = {"the paper's words": source(f.name),
                        "chapter 07's reading": f"{words(f.name)}: {f.verdict}",
                        "this reading: effect [95%]": f"{interval(c.estimate, c.lo, c.hi)} {c.unit}".strip(),
                        "Holm p": p_text(c.holm_p), "verdict": c.verdict}
    return pd.DataFrame(rows).T.rename_axis(f"this draw ({trials} trials)")


def vl_choice_row(v_l: float, v_u: float, bound4: tuple[Sequence[float], Sequence[float]],
                  bound3: tuple[Sequence[float], Sequence[float]], pruned: Sequence[bool]) -> dict[str, float | str]:
    """One row of section 4's table, for the range ``[v_l, v_u]``: the range, the lower
    bounds l₀, l₁ and the common cap h of bound (4) (``bound4``, its ``(lower, upper)``),
    the caps h₀, h₁ of bound (3) (``bound3``'s upper), and whether line 1 prunes an arm
    ("yes" or "no"; ``pruned`` is line 1's mask of pruned arms,
    :func:`companion.ucb.pruned_arms`). The numbers are passed through as they are."""
    (l4, h4), (_, h3) = bound4, bound3
    return {"Vₗ": v_l, "Vᵤ": v_u, "l₀": l4[0], "l₁": l4[1],
            "h, bound (4)": h4[0], "h₀, bound (3)": h3[0], "h₁, bound (3)": h3[1],
            "line 1 prunes": "yes" if np.any(pruned) else "no"}


def deviations_markdown(max_contacts: int, gamma: float, v_min: float, v_max: float) -> str:
    """Section 5's list, in Markdown, of every way our pymunk simulator departs from the
    paper's Unity one, one bullet ("- **what**: our choice") a deviation; the numbers are
    the simulator's (:mod:`companion.racing.env`): ``max_contacts`` contact steps end an
    episode, the discount ``gamma``, the speed range ``[v_min, v_max]``."""
    deviations = {
        "physics": "a kinematic car (speed and heading integrated per step) with pymunk "
                   "walls and ray queries, not Unity's rigid bodies",
        "track geometry": "the straight and curved tracks' lengths, width and curves are "
                          "our calibration (chapter 04's table of constants)",
        "contact": "on contact the car stays where it was and keeps its speed; "
                   "the paper does not say what a collision does",
        "episode end on contact":
            f"after MAX_CONTACTS = {max_contacts} contact steps (not in the paper), "
            "so a car cannot collect -0.08 for hundreds of steps",
        "discount": f"the return V is discounted with γ = {gamma}; "
                    "the paper writes γ ≤ 1 without a value",
        "speed limits": f"speed in [{v_min}, {v_max}] units/step: "
                        "a car cannot stand still",
    }
    return "\n".join(f"- **{what}**: {choice}" for what, choice in deviations.items())


def unstated_frame(*, episodes: int, trials: int, gamma: float, oracle_steps: int,
                   silhouette_tol: float, min_finish_rate: float, margin: float) -> pd.DataFrame:
    """Section 9's table: what the experiments need and the paper does not state, and
    what this companion uses (one column, "this companion"). From the profile's budgets:
    the transfer experiment's ``episodes`` and ``trials`` per curve, the oracle's PPO
    ``oracle_steps``, the experts' acceptance rule (``min_finish_rate`` of its own track's
    episodes finished, within ``margin`` of the best scripted driver); and the discount
    ``gamma`` and the silhouette tolerance of K, ``silhouette_tol``. ``episodes`` and
    ``gamma`` are shown as they are (an integer, a float), the rest in words."""
    gaps = {
        "horizon of the transfer experiment (episodes)": episodes,
        "exploration function f(i) and its scale":
            "f(i) = log i, scale 1 (the paper asks for 'a non-increasing function f(i)')",
        "tie rule of line 5": "the higher V̂ₖ, then the lower index",
        "discount γ": gamma,
        "Vₗ, Vᵤ of Theorem 1": "from the reward rules (section 4)",
        "trials per curve": f"{trials} (the paper's Fig. 2b caption: 10)",
        "what Fig. 2b shows": "the paper's text; its image files are empty in the LaTeX "
                              "source we have",
        "PPO settings of line 6": "SB3's on SB3-sized batches (chapter 07's search)",
        "the oracle": f"PPO, {oracle_steps:,} steps, "
                      "the better of two starts",
        "number of clusters K":
            "the paper: 'can be determined using Principle Component Analsysis' [sic]; "
            "ours: the smallest K whose mean "
            f"silhouette is within {silhouette_tol:g} of the best (chapter 06)",
        "the reference of 'gap closed'":
            "none in the paper; ours: the strongest policy found inside the learner's "
            "class, context-unaware and memoryless (chapter 08's reference line)",
        "pipeline seeds": "none in the paper; ours: seed 0 for the book, five draws side "
                          "by side (chapter 11)",
        "how good an expert must be":
            "the paper: it 'approximately solves' its track; ours: it finishes "
            f"{min_finish_rate:.0%} of its own track's episodes and comes within "
            f"{margin:g} of the best scripted driver of that track (chapter 05)",
    }
    return pd.Series(gaps, name="this companion").to_frame()
