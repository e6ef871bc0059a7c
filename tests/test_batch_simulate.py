"""batch.simulate: chunking invariance (fixed vmap width), a diverging trial among
completed ones, and each trial's derived signals in the store."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from batch_support import FIG2, SYNC, arrays, assert_same_arrays, run_reference, write_plugin
from fixedtime import batch as mc
from fixedtime.scenarios.registry import get_scenario


@pytest.fixture(scope="module")
def plugin(tmp_path_factory) -> str:
    return write_plugin(tmp_path_factory)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> mc.MonteCarloResult:
    """6 trials of fig2 in chunks of 3, uninterrupted."""
    return run_reference(tmp_path_factory)


def test_chunking_changes_nothing(reference, tmp_path):
    other = mc.run_montecarlo(FIG2, 6, chunk=2, out_dir=tmp_path / "c2", **SYNC)
    assert_same_arrays(arrays(reference.out_dir), arrays(other.out_dir))
    a = pd.read_csv(reference.out_dir / "metrics.csv")
    b = pd.read_csv(other.out_dir / "metrics.csv")
    pd.testing.assert_frame_equal(a, b)


def test_diverging_trial_counted_others_complete(plugin, tmp_path):
    res = mc.run_montecarlo("test-mc/diverge", 6, chunk=3, out_dir=tmp_path / "d", **SYNC)
    scenario = get_scenario("test-mc/diverge")
    values = {k: p.value for k, p in scenario.params.items()}
    bad = [i for i in range(6) if mc.trial_sample(scenario, values, 0, i)["qdot0"][0] > 0]
    assert 0 < len(bad) < 6
    c = res.counts
    assert c["diverged"] == len(bad) and c["completed"] == 6 - len(bad) and c["errored"] == 0
    assert [d["trial"] for d in res.manifest["diverged"]] == bad
    for d in res.manifest["diverged"]:
        assert d["reason"] == "joint rate beyond max_rate" and d["stop_time_s"] < 0.3
    metrics = pd.read_csv(res.out_dir / "metrics.csv").set_index("trial")
    assert (metrics.loc[bad, "exit_status"] == "joint rate beyond max_rate").all()
    assert metrics.loc[bad, "iae_e_1 [rad s]"].isna().all()
    summary = pd.read_csv(res.out_dir / "summary.csv").set_index("metric")
    assert summary.loc["iae_e_1 [rad s]", "count"] == 6 - len(bad)


@pytest.mark.slow  # moved from the default run: it kept that run near 15 min
def test_store_holds_each_trials_derived_signals(tmp_path):
    """The scenario's derive hook runs per trial with that trial's sampled values: the
    quadrotor store has thrust/torque and d_true, and replay equals the store."""
    over = {"t_final": 0.5, "output_dt": 0.05}
    kw = {"scheduler": "synchronous", "progress": False, "overrides": over, "batch": 2}
    res = mc.run_montecarlo("quadrotor/table3", 3, chunk=3, out_dir=tmp_path / "q", **kw)
    ds = mc.open_trials(res.out_dir).load()
    for var in ("thrust", "thrust_cmd", "torque", "torque_cmd", "d_true_eta", "d_true_rho"):
        assert var in ds and np.isfinite(ds[var].values).all(), var
    np.testing.assert_array_equal(ds.thrust.values, ds.u_applied.values[..., 0])
    rep = mc.replay_trial("quadrotor/table3", 2, overrides=over, batch=2).dataset
    np.testing.assert_array_equal(rep.d_true_eta.values, ds.d_true_eta.values[2])
    # each trial's truth uses its own (sampled) plant: trial 2 alone, run with its draw
    _, values, _, sample = mc.prepare_trial("quadrotor/table3", "ftdob-nftbs", over, 0, 2)
    assert "mass_scale" in sample
    from fixedtime.runner import run

    single = run("quadrotor/table3", "ftdob-nftbs", {**over, **sample}, None, False).dataset
    np.testing.assert_allclose(single.d_true_eta.values, ds.d_true_eta.values[2], atol=1e-9)
