"""RunSource provider: a saved run replays as it was simulated; a missing, unfinished or
different run is refused with its directory named; Ctrl-C in `reproduce` exits 130."""

from __future__ import annotations

import json

import pandas as pd
import pytest
import xarray as xr
from typer.testing import CliRunner

from fixedtime.cli import app
from fixedtime.report.runs import ReplayError, RunSource

SHORT = {"t_final": 0.2}


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "arm-admittance" / "runs" / "fig2" / "nsft"
    res = RunSource("arm-admittance").run("arm-admittance/fig2", "nsft", SHORT, out)
    return res, out


def test_replay_equals_the_simulated_run(saved):
    res, out = saved
    runs = RunSource("arm-admittance", "replay")
    back = runs.run("arm-admittance/fig2", "nsft", SHORT, out)
    assert runs.loaded == ["fig2/nsft"] and runs.simulated == []
    xr.testing.assert_equal(back.dataset[["e", "u", "s"]], res.dataset[["e", "u", "s"]])
    pd.testing.assert_frame_equal(back.metrics, res.metrics)
    assert back.values == res.values and back.wall_time_s == res.wall_time_s
    assert str(back.dataset.exit_status.values) == "completed"


def test_replay_refuses_other_parameters_and_names_the_directory(saved):
    _, out = saved
    with pytest.raises(ReplayError, match=r"fig2/nsft was made with other parameters.*t_final"):
        RunSource("arm-admittance", "replay").run(
            "arm-admittance/fig2", "nsft", {"t_final": 0.3}, out
        )
    with pytest.raises(ReplayError, match=r"controller: saved 'nsft', now 'tsm'"):
        RunSource("arm-admittance", "replay").run("arm-admittance/fig2", "tsm", SHORT, out)


def test_replay_refuses_a_missing_or_unfinished_run(saved, tmp_path):
    missing = tmp_path / "res" / "arm-admittance" / "runs" / "fig2" / "tsm"
    msg = (
        rf"{missing} is missing: run `fixedtime reproduce arm-admittance --out {tmp_path / 'res'}`"
    )
    with pytest.raises(ReplayError, match=msg):
        RunSource("arm-admittance", "replay").run("arm-admittance/fig2", "tsm", SHORT, missing)
    _, out = saved
    unfinished = tmp_path / "runs" / "x"
    unfinished.mkdir(parents=True)
    rec = json.loads((out / "run.json").read_text())
    rec["exit"] = {"status": "running"}
    (unfinished / "run.json").write_text(json.dumps(rec))
    with pytest.raises(ReplayError, match="unfinished"):
        RunSource("arm-admittance", "replay").run("arm-admittance/fig2", "nsft", SHORT, unfinished)


def test_resume_loads_what_is_saved_and_simulates_the_rest(saved, tmp_path):
    _, out = saved
    runs = RunSource("arm-admittance", "resume")
    runs.run("arm-admittance/fig2", "nsft", SHORT, out)
    runs.run("arm-admittance/fig2", "nsft", SHORT, tmp_path / "runs" / "new")
    assert runs.loaded == ["fig2/nsft"] and runs.simulated == ["new"]


def test_report_command_refuses_a_tree_without_runs(tmp_path):
    r = CliRunner().invoke(app, ["report", str(tmp_path), "--no-progress"])
    assert r.exit_code == 2
    assert "holds no saved reproduction" in r.output and "fixedtime reproduce all" in r.output


def test_ctrl_c_in_reproduce_exits_130_and_says_how_to_continue(monkeypatch, tmp_path):
    from fixedtime.report import paper

    def interrupted(paper, out_dir, runs, claims_trials=0):
        runs.stage("simulating", "fig2/tsm")
        raise KeyboardInterrupt

    monkeypatch.setattr(paper, "reproduce", interrupted)
    r = CliRunner().invoke(
        app, ["reproduce", "arm-admittance", "--out", str(tmp_path), "--no-progress"]
    )
    assert r.exit_code == 130
    assert "interrupted: arm-admittance, while simulating fig2/tsm" in r.output
    assert "--resume" in r.output and f"fixedtime report {tmp_path}" in r.output


def test_simulate_starts_a_saved_store_afresh_and_resume_reads_it(tmp_path):
    """`reproduce` without --resume simulates its Monte Carlo stores again (a store left by
    an earlier run, perhaps of other code, is not read back); with --resume it is."""
    from fixedtime.batch import load_manifest

    out = tmp_path / "arm-admittance" / "runs" / "claims" / "nsft"
    kw = {"seed": 0, "scheduler": "synchronous", "overrides": SHORT}
    first = RunSource("arm-admittance").montecarlo("arm-admittance/fig2", 4, out, **kw)
    (out / "metrics.d" / "stray.csv").write_text("left by an older run\n")
    again = RunSource("arm-admittance")
    second = again.montecarlo("arm-admittance/fig2", 4, out, **kw)
    assert again.simulated == ["claims/nsft"]
    assert len(load_manifest(out)["sessions"]) == 1  # a new store, not a resumed one
    assert not (out / "metrics.d" / "stray.csv").exists()
    xr.testing.assert_identical(first, second)
    resumed = RunSource("arm-admittance", "resume")
    resumed.montecarlo("arm-admittance/fig2", 4, out, **kw)
    assert resumed.loaded == ["claims/nsft"] and resumed.simulated == []
