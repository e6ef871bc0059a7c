"""Slow: the full quadrotor reproduction writes every figure and table."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from fixedtime.report.reproduce import reproduce_paper


@pytest.mark.slow
def test_quadrotor_reproduction(tmp_path):
    summary = reproduce_paper("quadrotor", tmp_path)
    for k in range(3, 13):
        assert (tmp_path / f"fig{k}.png").stat().st_size > 0
    for name in ("table1", "table3", "table4"):
        df = pd.read_csv(tmp_path / f"{name}.csv")
        assert list(df.columns) == ["metric", "controller", "ours", "published", "ratio"]
        np.testing.assert_allclose(df.ratio, df.ours / df.published)
    assert len(pd.read_csv(tmp_path / "table3.csv")) == 20
    assert (tmp_path / "report.md").exists() and (tmp_path / "report.html").exists()
    claims = {c.claim: c for c in summary.claims}
    thrust = claims["After the failure the applied thrust stays within E x 30 N"]
    assert thrust.holds and thrust.ours <= 15.0 + 1e-9
    rate = pd.read_csv(tmp_path / "rate_200Hz.csv").set_index("configuration")
    assert rate.loc["200 Hz, implicit (default)", "exit"] == "completed"
    assert rate.loc["200 Hz, implicit (default)", "std tau_1 6-9 s [N m]"] < 0.05
    assert claims["The closed loop runs at the paper's 200 Hz with Table 2 gains"].holds
