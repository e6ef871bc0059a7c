"""`fixedtime reproduce uvms` end to end with a small claims distribution (slow: ~4 min)."""

from __future__ import annotations

import pandas as pd
import pytest

from fixedtime.report.claims import mutation_flips
from fixedtime.report.reproduce import reproduce_paper

pytestmark = pytest.mark.slow
TRIALS = 2


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    path = tmp_path_factory.mktemp("repro") / "uvms"
    reproduce_paper("uvms", path, claims_trials=TRIALS)
    return path


def test_figures_tables_and_report_written(out):
    for name in (
        "fig_path.png",
        "fig_e1.png",
        "fig_e2.png",
        "fig_d_z2.png",
        "fig_tau.png",
        "fig_s.png",
        "fig_sweep.png",
        "report.md",
        "report.html",
        "claims.csv",
        "table3.csv",
        "table3_consistency.csv",
        "chattering.csv",
        "bounds.csv",
        "sweep.csv",
        "montecarlo.csv",
    ):
        assert (out / name).stat().st_size > 0, name
    t3 = pd.read_csv(out / "table3.csv")
    assert list(t3.columns) == ["metric", "axis", "controller", "ours", "published", "ratio"]
    assert len(t3) == 18
    claims = pd.read_csv(out / "claims.csv")
    text = (out / "report.md").read_text()
    for claim in claims.claim:
        assert claim in text
    assert "NOT fixed-time" in text


def test_montecarlo_table_has_the_three_controllers(out):
    mc = pd.read_csv(out / "montecarlo.csv")
    assert list(mc.controller) == ["FTDO-ISMC", "NTSMC", "BSMC"]
    assert (mc.trials == 8).all()
    ftdo = mc.iloc[0]
    assert ftdo["max |d_lumped - d| (mismatch)"] > 0.01  # the mismatch is in d_lumped
    assert ftdo["max |z2 - d_lumped| after 1 s"] < 0.05


def test_sweep_spans_four_decades_and_grows(out):
    sweep = pd.read_csv(out / "sweep.csv")
    x, t = sweep.iloc[:, 0], sweep.iloc[:, 1]
    assert x.min() <= 0.01 and x.max() >= 100.0
    assert t.iloc[-1] > 3 * t[x == 1.0].iloc[0]


def test_every_held_claim_flips_under_its_breaks_on_the_real_runs(out):
    from fixedtime.report.paper import gather
    from fixedtime.report.runs import RunSource
    from fixedtime.report.uvms import PAPER

    runs = gather(PAPER, RunSource("uvms", "replay"), out / "runs")
    checks = PAPER.checks({k: r.values for k, r in runs.items()})
    held = [c for c in checks if c.decide(runs).holds]
    assert len(held) >= 8
    for check in held:
        assert mutation_flips(check, runs) == (True, False), check.claim


def test_claims_over_the_distribution_are_reported(out):
    claims = pd.read_csv(out / "claims.csv")
    spread = claims[claims["holds over trials [%]"].notna()]
    assert len(spread) >= 8
    assert all(f" of {TRIALS}" in str(x) for x in spread["holds over trials [%]"])
