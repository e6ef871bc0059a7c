"""Slow: the full quadrotor reproduction writes every figure and table, and every claim
that holds on its runs is flipped by its ``breaks``."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from fixedtime.report import quadrotor_claims as q
from fixedtime.report.paper import gather
from fixedtime.report.quadrotor import PAPER
from fixedtime.report.reproduce import reproduce_paper
from fixedtime.report.runs import RunSource


@pytest.mark.slow
def test_quadrotor_reproduction(tmp_path):
    summary = reproduce_paper("quadrotor", tmp_path, claims_trials=0)
    out = tmp_path / "quadrotor" if (tmp_path / "quadrotor").exists() else tmp_path
    for k in range(3, 13):
        assert (out / f"fig{k}.png").stat().st_size > 0
    for name in ("table1", "table3", "table4"):
        df = pd.read_csv(out / f"{name}.csv")
        assert list(df.columns) == ["metric", "controller", "ours", "published", "ratio"]
        np.testing.assert_allclose(df.ratio, df.ours / df.published)
    assert len(pd.read_csv(out / "table3.csv")) == 4 * len(q.CONTROLLERS)  # published: 5
    cmp = pd.read_csv(out / "table3_compare.csv")
    assert {"TV u_f [N]", "tau at limit [%]", "tau sign changes [1/s]"} <= set(cmp.columns)
    assert (out / "report.md").exists() and (out / "report.html").exists()
    claims = {c.claim: c for c in summary.claims}
    assert not any("applied thrust" in c for c in claims)  # a tautology, not a claim
    rate = pd.read_csv(out / "rate_200Hz.csv").set_index("configuration")
    assert rate.loc["200 Hz, implicit (default)", "exit"] == "completed"
    assert claims["The closed loop runs at the paper's 200 Hz with Table 2 gains"].holds

    # every held claim's breaks flips it on the real runs (replayed, not simulated)
    named = gather(PAPER, RunSource("quadrotor", mode="replay"), out / "runs")
    held = 0
    for check in q.all_checks({k: r.values for k, r in named.items()}):
        if check.rule.holds(check.value(named)):
            held += 1
            assert not check.rule.holds(check.value(check.breaks(named))), check.claim
    assert held == sum(bool(c.holds) for c in summary.claims)
