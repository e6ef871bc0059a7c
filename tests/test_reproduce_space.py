"""Slow: the space manipulator reproduction end to end (Figs. 4-14, Tables 4-6)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from fixedtime.batch import open_trials
from fixedtime.report.reproduce import REPRODUCTIONS, reproduce_paper
from fixedtime.report.space_manipulator import PAPER

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("space")
    return reproduce_paper("space-manipulator", out, claims_trials=2), out


@pytest.fixture(scope="module")
def replayed(reproduced):
    """The reproduction's runs replayed from its directory (not re-simulated), by name."""
    from fixedtime.report.paper import gather
    from fixedtime.report.runs import RunSource

    _, out = reproduced
    return gather(PAPER, RunSource("space-manipulator", "replay"), out / "runs")


def test_registered():
    assert REPRODUCTIONS["space-manipulator"] == "fixedtime.report.space_manipulator"


def test_every_figure_and_table_is_written(reproduced):
    summary, out = reproduced
    for k in range(4, 15):
        assert (out / f"fig{k}.png").stat().st_size > 0, k
    assert (out / "fig4-5_settling_vs_Td.png").exists()
    for name in ("table4_iae.csv", "table5_itae.csv", "table6_ec.csv"):
        df = pd.read_csv(out / name)
        assert list(df.columns) == ["metric", "joint", "controller", "ours", "published", "ratio"]
        assert len(df) == 21 and set(df.controller) == {"DOBFTSMC", "FTSMC", "ANFTSMC"}
        np.testing.assert_allclose(df.ratio, df.ours / df.published)
    iae = pd.read_csv(out / "table4_iae.csv").set_index(["joint", "controller"]).published
    assert iae[("q1", "DOBFTSMC")] == 0.1153 and iae[("q1", "FTSMC")] == 0.1351
    assert iae[("q1", "ANFTSMC")] == 0.1280
    text = (out / "report.md").read_text()
    assert "Table 4" in text and "Table 6" in text and "Ref. [43]" in text
    assert len(summary.claims) == 19
    assert "holds over trials [%]" in text and "NOT A BOUND (as printed)" in text
    assert "sign changes [1/s]" in text
    assert (out / "tables4-6_chattering.csv").exists() and (out / "fig7_variants.csv").exists()


def test_every_held_claim_flips_when_broken_on_the_real_runs(reproduced, replayed):
    """Mutation test on the reproduction's own runs (replayed, not re-simulated)."""
    from fixedtime.report.claims import mutation_flips

    summary, _ = reproduced
    checks = PAPER.checks({k: r.values for k, r in replayed.items()})
    held = 0
    for check, claim in zip(checks, summary.claims, strict=True):
        assert check.claim == claim.claim
        if claim.holds:
            assert mutation_flips(check, replayed) == (True, False), check.claim
            held += 1
    assert held >= 10


def test_spread_claims_carry_a_fraction_over_the_trials(reproduced, replayed):
    summary, _ = reproduced
    checks = PAPER.checks({k: r.values for k, r in replayed.items()})
    for check, claim in zip(checks, summary.claims, strict=True):
        assert (claim.trials == 2) == check.spread, claim.claim
        if check.spread:
            assert 0 <= claim.fraction <= 1 and claim.ci is not None


def test_about_1_2_s_fails_honestly_and_fig7_shows_the_ured_lag(reproduced):
    summary, out = reproduced
    c = next(c for c in summary.claims if "about 1.2 s" in c.claim)
    assert c.holds is False and 1.5 < c.ours < 1.9  # 1.67 s: outside 1.2 s +-25 %
    f7 = pd.read_csv(out / "fig7_variants.csv").set_index("DOBFTSMC variant")
    paper = f7.iloc[0]
    assert paper["outside the band after it"] != "never"
    exact = f7.loc["y_d' exact"]
    assert (
        exact["max ||f_true - f_hat|| on t in [0.45, 0.8] s [rad/s^2]"]
        < paper["max ||f_true - f_hat|| on t in [0.45, 0.8] s [rad/s^2]"]
    )


def test_observer_settles_before_every_T_d(reproduced):
    _, out = reproduced
    df = pd.read_csv(out / "fig4-5_settling.csv")
    main = df[df.band == 1e-3]
    assert len(main) == 12
    assert np.isfinite(main["settling [s]"]).all()
    assert (main["settling / T_d"] < 1).all()


def test_montecarlo_has_thirty_completed_trials(reproduced):
    _, out = reproduced
    ds = open_trials(out / "runs" / "montecarlo")
    assert ds.sizes["trial"] == 30
    assert all(str(s) == "completed" for s in ds.exit_status.values)
    gains = [eval_sample(s)["disturbance_gain"] for s in ds["sample"].values]
    assert len(set(gains)) == 30


def eval_sample(text: object) -> dict:
    import json

    return json.loads(str(text))
