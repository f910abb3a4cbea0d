"""Chapter 04's tables: the racing environment's constants, its observation and the
hand-written drivers' results."""

from __future__ import annotations

import numpy as np
import pandas as pd

from companion.book.formatting import value_text
from companion.racing import env as racing


def constants_frame():
    """Every constant of the environment: name, value, meaning, origin (a DataFrame)."""
    rows = [(n, value_text(getattr(racing, n)), m, o) for n, (m, o) in racing.CONSTANTS.items()]
    return pd.DataFrame(rows, columns=["constant", "value", "meaning", "from"]).set_index("constant")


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
