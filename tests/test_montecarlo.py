"""Monte Carlo on Dask: counts, resume after a kill, chunking invariance, replay, divergence,
errors, refusals, metrics and summary."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pandas as pd
import pytest
import typer
import zarr
from typer.testing import CliRunner

from fixedtime.analysis import montecarlo as mc
from fixedtime.cli_montecarlo import register
from fixedtime.scenarios.registry import get_scenario
from fixedtime.settings import SettingError

FIG2 = "arm-admittance/fig2"
SHORT = {"t_final": 0.3, "output_dt": 0.01}
SYNC = {"scheduler": "synchronous", "progress": False, "overrides": SHORT}

PLUGIN = """
import dataclasses, time
from fixedtime.scenarios.arm_admittance import FIG2, _sample
from fixedtime.scenarios.registry import register_scenario

def _diverge(v, rng):
    u = rng.random()
    return {**_sample(v, rng), "qdot0": (2000.0, 0.0) if u < 0.3 else (0.0, 0.0)}

def _broken(v, rng):
    if rng.random() < 0.3:
        raise ValueError("broken trial")
    return _sample(v, rng)

def _timegrid(v, rng):
    return {"t_final": 0.3 + 0.01 * rng.integers(1, 5)}

def _slow(v, rng):
    time.sleep(0.25)
    return _sample(v, rng)

for name, fn in [("diverge", _diverge), ("broken", _broken), ("timegrid", _timegrid),
                 ("slow", _slow), ("nosample", None)]:
    register_scenario(dataclasses.replace(FIG2, id=f"test-mc/{name}", sample=fn))
"""


@pytest.fixture(scope="module")
def plugin(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("plugin") / "mc_scenarios.py"
    path.write_text(PLUGIN)
    mc._load_plugins([str(path.resolve())])
    return str(path.resolve())


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> mc.MonteCarloResult:
    """6 trials of fig2 in chunks of 3, uninterrupted."""
    out = tmp_path_factory.mktemp("mc") / "ref"
    return mc.run_montecarlo(FIG2, 6, chunk=3, out_dir=out, **SYNC)


def arrays(out_dir) -> dict[str, np.ndarray]:
    ds = mc.open_trials(out_dir).load()
    return {k: np.asarray(ds[k].values) for k in ds.variables}


def assert_same_arrays(a, b) -> None:
    assert a.keys() == b.keys()
    for k in a:
        if a[k].dtype.kind == "f":
            assert np.array_equal(a[k], b[k], equal_nan=True), k
        else:
            assert a[k].tolist() == b[k].tolist(), k


def test_counts_metrics_and_summary(reference):
    m = reference.manifest
    c = m["counts"]
    assert c == {"requested": 6, "completed": 6, "diverged": 0, "errored": 0, "pending": 0}
    assert m["chunks_done"] == [0, 1] and m["status"] == "completed"
    assert m["seed"] == 0 and m["chunk_size"] == 3 and m["overrides"] == SHORT
    assert m["scenario"] == FIG2 and m["controller"] == "nsft" and m["versions"]["jax"]
    metrics = pd.read_csv(reference.out_dir / "metrics.csv")
    assert list(metrics["trial"]) == list(range(6))
    assert "iae_e_1 [rad s]" in metrics and "energy_u_1 [N^2 m^2 s]" in metrics
    assert "sample:L_scale_1" in metrics
    summary = pd.read_csv(reference.out_dir / "summary.csv").set_index("metric")
    col = metrics["iae_e_1 [rad s]"]
    assert summary.loc["iae_e_1 [rad s]", "mean"] == pytest.approx(col.mean())
    assert summary.loc["iae_e_1 [rad s]", "std"] == pytest.approx(col.std(ddof=1))
    assert summary.loc["iae_e_1 [rad s]", "p50"] == pytest.approx(col.median())
    ds = mc.open_trials(reference.out_dir)
    assert ds["e"].dims == ("trial", "time", "e_component") and ds.sizes["trial"] == 6
    assert ds["e"].attrs["units"] == "rad"
    assert ds["e"].encoding["chunks"][0] == 3
    samples = [json.loads(s)["L_scale"] for s in ds["sample"].values]
    assert len({tuple(s) for s in samples}) == 6  # each trial perturbed differently


def test_summary_known_case():
    df = pd.DataFrame({"trial": range(6), "x [s]": [1, 2, 3, 4, 5, np.nan]})
    s = mc.summarize(df).set_index("metric").loc["x [s]"]
    assert s["count"] == 5 and s["mean"] == 3.0
    assert s["std"] == pytest.approx(np.sqrt(2.5))
    assert (s["p5"], s["p50"], s["p95"]) == pytest.approx((1.2, 3.0, 4.8))


def test_chunking_changes_nothing(reference, tmp_path):
    other = mc.run_montecarlo(FIG2, 6, chunk=2, out_dir=tmp_path / "c2", **SYNC)
    assert_same_arrays(arrays(reference.out_dir), arrays(other.out_dir))
    a = pd.read_csv(reference.out_dir / "metrics.csv")
    b = pd.read_csv(other.out_dir / "metrics.csv")
    pd.testing.assert_frame_equal(a, b)


def test_resume_after_interrupt(reference, tmp_path):
    out = tmp_path / "resume"
    part = mc.run_montecarlo(FIG2, 6, chunk=3, out_dir=out, max_chunks=1, **SYNC)
    assert part.manifest["counts"]["pending"] == 3 and part.metrics is None
    assert not (out / "metrics.csv").exists()
    # a chunk half-written when the process died: garbage in its region, not marked done
    zarr.open_array(out / mc.STORE / "e", mode="r+")[3:6] = 123.0
    done = mc.run_montecarlo(FIG2, 6, chunk=3, out_dir=out, **SYNC)
    assert done.manifest["counts"]["completed"] == 6
    assert len(done.manifest["sessions"]) == 2
    assert_same_arrays(arrays(reference.out_dir), arrays(out))
    again = mc.run_montecarlo(FIG2, 6, chunk=3, out_dir=out, **SYNC)  # nothing left to do
    assert again.manifest["chunks_done"] == [0, 1]


@pytest.mark.slow  # a LocalCluster start-up; the synchronous resume runs by default
def test_sigkill_then_resume_on_local_cluster(plugin, tmp_path):
    """A real run (CLI, 1-worker LocalCluster) killed with SIGKILL, then resumed."""
    out = tmp_path / "killed"
    code = textwrap.dedent(
        f"""
        import typer
        from fixedtime.cli_montecarlo import register
        app = typer.Typer()
        app.callback()(lambda: None)
        register(app)
        if __name__ == "__main__":
            app(["montecarlo", "test-mc/slow", "--trials", "12", "--chunk", "2",
                 "--workers", "1", "--set", "t_final=0.3", "--set", "output_dt=0.01",
                 "--plugin", {plugin!r}, "--out", {str(out)!r}, "--no-progress"])
        """
    )
    script = tmp_path / "run_mc.py"
    script.write_text(code)
    proc = subprocess.Popen([sys.executable, str(script)], start_new_session=True)
    deadline = time.time() + 90
    try:
        while time.time() < deadline:
            m = mc.load_manifest(out)
            if m is not None and m["chunks_done"]:
                break
            assert proc.poll() is None, "the run ended before it could be killed"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    killed = mc.load_manifest(out)
    assert 1 <= len(killed["chunks_done"]) < 6, killed["chunks_done"]
    args = {"chunk": 2, "plugins": [plugin], **SYNC}
    resumed = mc.run_montecarlo("test-mc/slow", 12, out_dir=out, **args)
    assert resumed.manifest["counts"]["completed"] == 12
    fresh = mc.run_montecarlo("test-mc/slow", 12, out_dir=tmp_path / "fresh", **args)
    assert_same_arrays(arrays(out), arrays(fresh.out_dir))
    pd.testing.assert_frame_equal(
        pd.read_csv(out / "metrics.csv"), pd.read_csv(fresh.out_dir / "metrics.csv")
    )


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


def test_erroring_chunk_counted(plugin, tmp_path):
    res = mc.run_montecarlo("test-mc/broken", 6, chunk=2, out_dir=tmp_path / "e", **SYNC)
    scenario = get_scenario("test-mc/broken")
    bad = set()
    for i in range(6):
        try:
            mc.trial_sample(scenario, {}, 0, i)
        except ValueError:
            bad.add(i // 2)
    assert 0 < len(bad) < 3
    c = res.counts
    assert c["errored"] == 2 * len(bad) and c["completed"] == 6 - 2 * len(bad)
    assert c["requested"] == c["completed"] + c["diverged"] + c["errored"]
    assert {e["chunk"] for e in res.manifest["errored"]} == bad
    assert all(e["error"] == "ValueError: broken trial" for e in res.manifest["errored"])
    assert res.manifest["status"] == "errors"
    metrics = pd.read_csv(res.out_dir / "metrics.csv")
    assert len(metrics) == 6 and (metrics["exit_status"] == "errored").sum() == 2 * len(bad)


def test_mismatched_arguments_refused(reference):
    with pytest.raises(SettingError, match=r"other arguments.*seed: DIR has 0, given 1"):
        mc.run_montecarlo(FIG2, 6, chunk=3, seed=1, out_dir=reference.out_dir, **SYNC)
    with pytest.raises(SettingError, match="chunk"):
        mc.run_montecarlo(FIG2, 6, chunk=2, out_dir=reference.out_dir, **SYNC)


def test_sampler_changing_time_grid_refused(plugin, tmp_path):
    # t_final not set by the user (a set key would be held fixed), so the sampler draws it
    sync = {**SYNC, "overrides": {"output_dt": 0.01}}
    with pytest.raises(SettingError, match="must share one SimConfig"):
        mc.run_montecarlo("test-mc/timegrid", 4, chunk=2, out_dir=tmp_path / "t", **sync)


def test_no_sampler_trials_identical(plugin, tmp_path):
    res = mc.run_montecarlo("test-mc/nosample", 3, chunk=3, out_dir=tmp_path / "n", **SYNC)
    assert res.manifest["sampler"] is None and "identical" in res.manifest["sampler_note"]
    e = mc.open_trials(res.out_dir)["e"].values
    assert np.array_equal(e[0], e[1]) and np.array_equal(e[0], e[2])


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


def test_grid_point_is_the_cartesian_product():
    grid = {"a": [1, 2], "b": ["x", "y", "z"]}
    points = [mc.grid_point(grid, i) for i in range(mc.grid_size(grid))]
    assert points == [{"a": a, "b": b} for a in (1, 2) for b in ("x", "y", "z")]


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


def test_sweep_cli_refuses_a_non_list_grid(tmp_path):
    app = typer.Typer()
    register(app)
    res = CliRunner().invoke(app, ["sweep", "arm-admittance/fig2", "--grid", "torque_limit=5",
                                   "--out", str(tmp_path / "x")])  # fmt: skip
    assert res.exit_code == 2 and "non-empty JSON list" in res.output


def test_a_set_key_is_not_drawn_by_the_sampler():
    """--set mass_scale=1.0 on quadrotor/table3 holds the mass fixed; the rest is drawn."""
    draws = [mc.prepare_trial("quadrotor/table3", "ftdob-nftbs", {}, 7, i) for i in range(3)]
    held = [
        mc.prepare_trial("quadrotor/table3", "ftdob-nftbs", {"mass_scale": 1.0}, 7, i)
        for i in range(3)
    ]
    assert len({d[1]["mass_scale"] for d in draws}) == 3
    assert all(h[1]["mass_scale"] == 1.0 and "mass_scale" not in h[3] for h in held)
    # the other draws are those of the free run (same seed and trial)
    assert [h[1]["inertia_scale"] for h in held] == [d[1]["inertia_scale"] for d in draws]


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
