"""batch.montecarlo: replay equals the store, sweeps, and the ``montecarlo`` and ``sweep``
commands (run, replay, refusals)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import typer
from typer.testing import CliRunner

from batch_support import FIG2, SHORT, run_reference
from fixedtime import batch as mc
from fixedtime.cli.montecarlo import register
from fixedtime.settings import SettingError


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> mc.MonteCarloResult:
    """6 trials of fig2 in chunks of 3, uninterrupted."""
    return run_reference(tmp_path_factory)


def test_replay_equals_store(reference, tmp_path):
    store = mc.open_trials(reference.out_dir).load()
    rep = mc.replay_trial(FIG2, 4, overrides=SHORT, out_dir=tmp_path / "t4")
    for name in rep.dataset.data_vars:
        a, b = rep.dataset[name].values, store[name].sel(trial=4).values
        if a.dtype.kind == "f":
            assert np.array_equal(a, b, equal_nan=True), name
        else:
            assert str(a) == str(b), name
    for f in ("run.json", "timeseries.nc", "metrics.csv", "metrics.json"):
        assert (tmp_path / "t4" / f).exists(), f
    record = json.loads((tmp_path / "t4" / "run.json").read_text())
    assert record["seeds"] == {"seed": 0, "trial": 4}
    assert record["exit"]["status"] == "completed"


def test_sweep_runs_each_grid_point_and_replays(tmp_path):
    grid = {"nsft.K3": [[20.0, 20.0], [80.0, 80.0]], "torque_limit": [40.0, 60.0]}
    res = mc.run_sweep("arm-admittance/fig2", grid, controller="nsft", chunk=3, batch=4,
                       scheduler="synchronous", overrides=SHORT, out_dir=tmp_path / "sw",
                       progress=False)  # fmt: skip
    assert res.counts["requested"] == res.counts["completed"] == 4
    m = pd.read_csv(tmp_path / "sw" / "metrics.csv")
    assert list(m["sample:torque_limit"]) == [40.0, 60.0, 40.0, 60.0]
    assert list(m["sample:nsft.K3_1"]) == [20.0, 20.0, 80.0, 80.0]
    # every point is the deterministic run with those keys: peak applied torque = its limit
    peak = m[[c for c in m.columns if c.startswith("peak_abs_u_applied_1")][0]]
    assert np.allclose(peak, m["sample:torque_limit"])
    one = mc.replay_trial("arm-admittance/fig2", 3, controller="nsft", batch=4,
                          overrides=SHORT, grid=grid)  # fmt: skip
    store = res.open()
    np.testing.assert_array_equal(one.dataset.u.values, store.u.isel(trial=3).values)
    with pytest.raises(SettingError, match="valid keys"):
        mc.run_sweep("arm-admittance/fig2", {"nope": [1]}, scheduler="synchronous",
                     out_dir=tmp_path / "bad", progress=False)  # fmt: skip


def test_cli_run_replay_and_refusal(reference, tmp_path):
    app = typer.Typer()
    app.callback()(lambda: None)
    register(app)
    cli = CliRunner()
    out = tmp_path / "cli"
    common = ["montecarlo", FIG2, "--set", "t_final=0.3", "--set", "output_dt=0.01"]
    common += ["--out", str(out), "--scheduler", "synchronous", "--no-progress"]
    res = cli.invoke(app, [*common, "--trials", "4", "--chunk", "2"])
    assert res.exit_code == 0, res.output
    assert "4 trials: 4 completed, 0 diverged, 0 errored" in res.output
    res = cli.invoke(app, [*common, "--trial", "3"])
    assert res.exit_code == 0, res.output
    assert (out / "trial-3" / "timeseries.nc").exists()
    res = cli.invoke(app, [*common, "--trials", "4", "--chunk", "2", "--seed", "5"])
    assert res.exit_code == 2 and "other arguments" in res.output
    res = cli.invoke(app, [*common, "--trial", "9"])
    assert res.exit_code == 2 and "out of range" in res.output


def test_sweep_cli_refuses_a_non_list_grid(tmp_path):
    app = typer.Typer()
    register(app)
    res = CliRunner().invoke(app, ["sweep", "arm-admittance/fig2", "--grid", "torque_limit=5",
                                   "--out", str(tmp_path / "x")])  # fmt: skip
    assert res.exit_code == 2 and "non-empty JSON list" in res.output
