"""Chapter 10's tables: every stage's budgets, the artifact cache's costs and the build's
floating-point code paths."""

from __future__ import annotations

from dataclasses import asdict

import pandas as pd

from companion.book.formatting import figures, value_text


FINGERPRINT_LABELS = {"torch": "PyTorch", "torch_cpu": "PyTorch's CPU kernels", "mkl_cbwr": "MKL branch (MKL_CBWR)",
                      "openblas": "OpenBLAS core (NumPy)", "numpy": "NumPy", "machine": "machine"}
"""``numerics.fingerprint`` key -> row label"""


def fingerprint_frame(fp: dict[str, str]) -> pd.DataFrame:
    """The floating-point code paths of this build (``numerics.fingerprint``), one per row."""
    return pd.DataFrame({"this build": {FINGERPRINT_LABELS.get(k, k): v for k, v in fp.items()}})


def budgets_frame(budgets: dict[str, dict]):
    """Every budget of every stage, one column per profile: ``budgets`` maps a stage's
    name to its ``BUDGETS`` (profile -> dataclass instance). A DataFrame indexed by
    (stage, budget)."""
    rows = [{"stage": stage, "budget": field.replace("_", " "),
             **{p: value_text(asdict(inst)[field]) for p, inst in per_profile.items()}}
            for stage, per_profile in budgets.items() for field in asdict(next(iter(per_profile.values())))]
    return pd.DataFrame(rows).set_index(["stage", "budget"])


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
