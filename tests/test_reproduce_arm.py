"""`fixedtime reproduce arm-admittance` end to end (slow: about a minute)."""

from __future__ import annotations

import pandas as pd
import pytest
import xarray as xr

from fixedtime.report.claims import mutation_flips
from fixedtime.report.reproduce import reproduce_paper

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    path = tmp_path_factory.mktemp("repro") / "arm-admittance"
    reproduce_paper("arm-admittance", path)
    return path


def test_figures_tables_and_report_written(out):
    for name in (
        "fig2.png",
        "fig3.png",
        "fig4.png",
        "fig5.png",
        "report.md",
        "report.html",
        "claims.csv",
        "fig2_settling.csv",
        "fig3-5_numbers.csv",
    ):
        assert (out / name).stat().st_size > 0, name
    claims = pd.read_csv(out / "claims.csv")
    assert set(claims.holds) <= {"yes", "NO", "n/a"}
    text = (out / "report.md").read_text()
    for claim in claims.claim:
        assert claim in text


def test_physical_invariants_of_the_interaction_study(out):
    ds = xr.open_dataset(out / "runs" / "fig3-5" / "nsft-rbf" / "timeseries.nc")
    assert str(ds.exit_status.values) == "completed"
    for var in ("q_des", "q_ref", "tau", "q", "qdot", "e"):
        assert var in ds, var
    assert float(abs(ds.tau).max()) <= 50.0 + 1e-12  # the actuator limit
    tau_e = ds.tau_e.isel(tau_e_component=0)
    on = ds.time[(tau_e > 0).values]
    assert float(on.min()) == pytest.approx(8.0) and float(on.max()) < 16.0
    # eq. 7 is driven only by tau_e: q_r departs from q_d only while tau_e acts (or starts)
    dev = abs(ds.q_ref - ds.q_des.values).max("q_ref_component")
    assert float(dev.sel(time=slice(8.5, 16)).min()) > 10 * float(dev.sel(time=slice(7, 8)).max())


def test_theorem_stage_two_holds(out):
    claims = pd.read_csv(out / "claims.csv").set_index("claim")
    assert claims.loc["From S = 0, |e_i| <= theta within T2 (eq. 38)", "holds"] == "yes"


def _saved_runs(out):
    from fixedtime.report import arm_admittance as arm
    from fixedtime.report.runs import RunSource

    provider = RunSource("arm-admittance", "replay")
    return arm, {
        name: provider.run(r.scenario, r.controller, dict(r.overrides), out / "runs" / r.directory)
        for name, r in arm.RUNS.items()
    }


def test_every_held_claim_flips_under_its_breaks_on_the_real_runs(out):
    arm, runs = _saved_runs(out)
    checks = arm.PAPER.checks({k: r.values for k, r in runs.items()})
    held = [c for c in checks if c.decide(runs).holds]
    assert len(held) >= 8
    for check in held:
        assert mutation_flips(check, runs) == (True, False), check.claim


def test_claims_over_the_distribution_are_reported(out):
    claims = pd.read_csv(out / "claims.csv")
    spread = claims[claims["holds over trials [%]"].notna()]
    assert len(spread) >= 6
    assert all(" of 64" in str(x) for x in spread["holds over trials [%]"])
    assert (out / "runs" / "claims" / "tsm" / "manifest.json").exists()
