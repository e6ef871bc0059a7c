"""`fixedtime reproduce formation` end to end with a small claims distribution (slow: the
150 s runs, the nine-variant ablation batch, 8 Monte Carlo and 2 claims trials)."""

from __future__ import annotations

import pandas as pd
import pytest

from fixedtime.report.claims import mutation_flips
from fixedtime.report.reproduce import reproduce_paper

pytestmark = [pytest.mark.slow, pytest.mark.filterwarnings("ignore:VirtualLeader.chi0")]
TRIALS = 2


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    path = tmp_path_factory.mktemp("repro") / "formation"
    reproduce_paper("formation", path, claims_trials=TRIALS)
    return path


def test_figures_tables_and_report_written(out):
    for name in (
        "fig3_attitude.png",
        "fig4_rate.png",
        "fig5_position.png",
        "fig6_velocity.png",
        "fig7_torque.png",
        "fig8_force.png",
        "fig9_sliding.png",
        "fig_ablation.png",
        "report.md",
        "report.html",
        "claims.csv",
        "followers.csv",
        "readings.csv",
        "ablation.csv",
        "theorem3.csv",
        "bounds.csv",
        "montecarlo.csv",
        "step_size.csv",
    ):
        assert (out / name).stat().st_size > 0, name
    text = (out / "report.md").read_text()
    for claim in pd.read_csv(out / "claims.csv").claim:
        assert claim in text
    assert "practical finite-time" in text and "not fixed-time" in text


def test_ablation_has_every_variant_and_the_paper_run_converges(out):
    abl = pd.read_csv(out / "ablation.csv")
    assert len(abl) == 9 and abl.variant.iloc[0] == "the paper's law"
    paper = abl.iloc[0]
    assert paper["steady max abs(Phi) [deg]"] < 2e-3
    assert paper["steady max abs(phi) [mm]"] < 1.0


def test_the_10_ms_step_is_adequate(out):
    step = pd.read_csv(out / "step_size.csv")
    late = step[step["t [s]"] >= 30]
    # measured: within 4 % at 30-40 s (attitude) and 1 % (position), as the notes found
    assert late["abs(Phi) ratio"].between(0.9, 1.1).all()
    assert late["abs(phi) ratio"].between(0.95, 1.05).all()


def test_montecarlo_and_theorem3_tables(out):
    mc = pd.read_csv(out / "montecarlo.csv")
    assert (mc.trials == 8).all()
    done = mc[mc.quantity == "share completed"]["mean"].iloc[0]
    assert done == 1.0
    th = pd.read_csv(out / "bounds.csv")
    assert len(th) == 4 and th.bound.str.contains("Theorem 3").all()


def test_measured_numbers_are_the_papers_steady_state_not_its_timeline(out):
    fol = pd.read_csv(out / "followers.csv")
    assert (fol["steady max abs(Phi) [deg]"] < 2e-3).all()
    assert (fol["steady max abs(omega_t) [deg/s]"] < 4e-4).all()
    assert (fol["attitude 2e-3 deg reached [s]"] > 30).any()  # the 30 s claim fails
    assert (fol["position 1 mm reached [s]"] < 85).all()


def test_every_held_claim_flips_under_its_breaks_on_the_real_runs(out):
    from fixedtime.report import formation, formation_claims
    from fixedtime.report.paper import gather
    from fixedtime.report.runs import RunSource

    runs = gather(formation.PAPER, RunSource("formation", "replay"), out / "runs")
    held = [c for c in formation_claims.checks() if c.decide(runs).holds]
    assert len(held) >= 5
    for check in held:
        assert mutation_flips(check, runs) == (True, False), check.claim


def test_claims_over_the_distribution_are_reported(out):
    claims = pd.read_csv(out / "claims.csv")
    spread = claims[claims["holds over trials [%]"].notna()]
    assert len(spread) >= 8
    assert spread["holds over trials [%]"].str.contains(f"of {TRIALS}").all()
