"""Tables of many trials (pure functions of their metrics; no simulation).

Tidy metrics with a ``trial`` column become one row per trial and one column per metric,
named with units (:func:`wide_metrics`); :func:`summarize` gives per metric the count of
finite values, mean, std and percentiles over the finite values (diverged and errored
trials have NaN metrics and do not count).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd


def _columns(tidy: pd.DataFrame) -> pd.Series:
    """``metric_signal[_component][_window] [unit]`` per row (vectorized)."""
    name = tidy["metric"].astype(str) + "_" + tidy["signal"].astype(str)
    if "component" in tidy:
        comp = tidy["component"]
        name = name.where(comp.isna(), name + "_" + comp.astype(str))
    if "window" in tidy:
        win = tidy["window"]
        name = name.where(win.isna() | win.isin(["all"]), name + "_" + win.astype(str))
    if "unit" in tidy:
        unit = tidy["unit"]
        name = name.where(unit.isna(), name + " [" + unit.astype(str) + "]")
    return name


def wide_metrics(tidy: pd.DataFrame) -> pd.DataFrame:
    """Tidy metrics (a ``trial`` column) -> one row per trial, one column per metric,
    named with units: ``iae_e_1 [rad s]``. No metrics (e.g. a horizon shorter than every
    metric window) gives the trial column alone."""
    if tidy.empty:
        return pd.DataFrame({"trial": pd.Series(dtype=np.int64)})
    tidy = tidy.assign(column=_columns(tidy))
    order = list(pd.unique(tidy["column"]))
    wide = tidy.pivot(index="trial", columns="column", values="value")[order]
    wide.columns.name = None
    return wide.reset_index()


def summarize(metrics: pd.DataFrame, percentiles: Sequence[float] = (5, 50, 95)) -> pd.DataFrame:
    """Per numeric column: count of finite values, mean, std (ddof 1) and percentiles, over
    the finite values (diverged and errored trials have NaN metrics and do not count)."""
    rows = []
    for col in metrics.columns:
        if col == "trial" or not pd.api.types.is_numeric_dtype(metrics[col]):
            continue
        x = metrics[col].to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        row: dict[str, Any] = {"metric": col, "count": int(x.size)}
        row["mean"] = float(np.mean(x)) if x.size else np.nan
        row["std"] = float(np.std(x, ddof=1)) if x.size > 1 else np.nan
        for p in percentiles:
            row[f"p{p:g}"] = float(np.percentile(x, p)) if x.size else np.nan
        rows.append(row)
    return pd.DataFrame(rows)
