"""analysis.trials: one row per trial from tidy metrics, and the summary over the finite
values."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from fixedtime.analysis.trials import summarize, wide_metrics


def test_summary_known_case():
    df = pd.DataFrame({"trial": range(6), "x [s]": [1, 2, 3, 4, 5, np.nan]})
    s = summarize(df).set_index("metric").loc["x [s]"]
    assert s["count"] == 5 and s["mean"] == 3.0
    assert s["std"] == pytest.approx(np.sqrt(2.5))
    assert (s["p5"], s["p50"], s["p95"]) == pytest.approx((1.2, 3.0, 4.8))


def test_wide_metrics_names_columns_with_component_window_and_unit():
    tidy = pd.DataFrame(
        {
            "trial": [0, 0, 1, 1],
            "metric": ["iae", "mse", "iae", "mse"],
            "signal": ["e", "e_p", "e", "e_p"],
            "component": ["1", None, "1", None],
            "window": ["all", "5-10", "all", "5-10"],
            "unit": ["rad s", None, "rad s", None],
            "value": [1.0, 2.0, 3.0, 4.0],
        }
    )
    wide = wide_metrics(tidy)
    assert list(wide.columns) == ["trial", "iae_e_1 [rad s]", "mse_e_p_5-10"]
    assert wide["iae_e_1 [rad s]"].tolist() == [1.0, 3.0]
    assert wide["mse_e_p_5-10"].tolist() == [2.0, 4.0]
    empty = wide_metrics(tidy.iloc[:0])
    assert list(empty.columns) == ["trial"] and empty["trial"].dtype == np.int64
