"""The cost estimate of a run (--dry-run): counts equal the SimConfig's, the estimated log
equals the bytes a short run produces, an oversized run is refused before anything is
written."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from typer.testing import CliRunner

from fixedtime import costs as P
from fixedtime.cli import app
from fixedtime.runner import run
from fixedtime.scenarios.registry import load_builtin, prepare
from fixedtime.settings import SettingError

FIG2 = "arm-admittance/fig2"
SHORT = {"t_final": 0.3, "output_dt": 0.01}
runner = CliRunner()


@pytest.fixture(scope="module")
def fig2():
    load_builtin()
    scenario, controller, values, exp = prepare(FIG2, "nsft", SHORT)
    plan = P.plan_run(scenario, controller, values, exp, timed=False)
    result = run(FIG2, "nsft", SHORT, None, figures=False)
    return exp, plan, result.dataset


def test_counts_equal_the_sim_config(fig2):
    exp, plan, ds = fig2
    cfg = exp.config
    assert plan.output_samples == cfg.n_outputs == ds.sizes["time"] == 31
    assert plan.steps == round((cfg.t_final - cfg.t0) / cfg.dt) == 300
    assert plan.control_samples is None  # continuous mode


def test_sampled_mode_counts_controller_samples():
    load_builtin()
    _, _, _, exp = prepare("quadrotor/table3", None, {"t_final": 2.0})
    cfg = exp.config
    assert cfg.mode == "sampled"
    steps, control, samples = P.step_counts(cfg)
    assert control == round(2.0 / cfg.control_dt)
    assert steps == control * cfg.substeps
    assert samples == cfg.n_outputs


def test_estimated_log_equals_the_dataset_bytes(fig2):
    _, plan, ds = fig2
    timed = [v for v in ds.data_vars if "time" in ds[v].dims]
    assert {c.name for c in plan.channels} == set(timed)
    for c in plan.channels:
        assert c.shape == ds[c.name].shape[1:], c.name
    # the float64 log, exactly: samples x values x 8 bytes
    log = sum(ds[v].nbytes for v in timed if ds[v].dtype == np.float64)
    assert plan.log_bytes == log == 8 * plan.output_samples * plan.channel_values
    # the whole Dataset (what the NetCDF file holds, coordinates and status included),
    # within 0.1 % (the width of the exit-status string differs)
    assert plan.file_bytes == pytest.approx(ds.nbytes, rel=1e-3)


def test_estimate_scales_with_the_horizon():
    load_builtin()
    sc, c, v, short = prepare(FIG2, "nsft", SHORT)
    _, _, _, long = prepare(FIG2, "nsft", {**SHORT, "t_final": 3.0})
    a = P.plan_run(sc, c, v, short, timed=False)
    b = P.plan_run(sc, c, v, long, timed=False)
    assert b.log_bytes / a.log_bytes == pytest.approx(301 / 31)
    assert b.steps == 10 * a.steps


def test_check_memory_refuses_with_the_estimate_and_the_keys(fig2):
    _, plan, _ = fig2
    P.check_memory(plan, available=plan.memory_bytes)  # fits: no error
    with pytest.raises(SettingError) as err:
        P.check_memory(plan, available=plan.memory_bytes - 1)
    text = str(err.value)
    assert P.human_bytes(plan.memory_bytes) in text
    assert "t_final" in text and "output_dt" in text


def test_available_memory_is_plausible():
    avail = P.available_memory()
    assert avail is not None and 1 << 20 < avail < 1 << 50


def test_probe_measures_compile_and_steps():
    load_builtin()
    _, _, _, exp = prepare(FIG2, "nsft", {"t_final": 5.0})
    pr = P.probe(exp, steps=200)
    assert pr.steps == 200 and pr.lanes == 1
    assert pr.first_s >= pr.second_s > 0
    assert pr.per_step_s == pytest.approx(pr.second_s / 200)


def test_cli_refuses_a_run_too_big_for_memory_at_once(tmp_path):
    out = tmp_path / "huge"
    t0 = time.perf_counter()
    res = runner.invoke(app, ["run", FIG2, "--set", "t_final=1e9", "--out", str(out)])
    elapsed = time.perf_counter() - t0
    assert res.exit_code == 2, res.output
    assert "memory" in res.output and "t_final" in res.output and "TiB" in res.output
    assert not out.exists()  # refused before anything was written
    assert elapsed < 10  # no simulation (one would take days)


def test_cli_dry_run_prints_the_plan_and_writes_nothing(tmp_path):
    out = tmp_path / "dry"
    args = ["run", FIG2, "--set", "t_final=1e9", "--out", str(out), "--dry-run", "--json"]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    plan = json.loads(res.output)
    assert plan["integration_steps"] == 10**12 and plan["output_samples"] == 10**12 + 1
    assert plan["memory_bytes"] > 1 << 40
    assert plan["probe"]["steps"] == P.PROBE_STEPS and plan["time_s"] > 1e6
    assert not out.exists()
    text = runner.invoke(app, ["run", FIG2, *_short(), "--dry-run"])
    assert text.exit_code == 0, text.output
    assert "output samples  31 per trial" in text.output and "NetCDF" in text.output


def test_compare_dry_run_plans_each_controller(tmp_path):
    res = runner.invoke(
        app, ["compare", FIG2, "--controllers", "nsft,tsm", *_short(), "--dry-run", "--json"]
    )
    assert res.exit_code == 0, res.output
    plan = json.loads(res.output)
    assert plan["controllers"] == ["nsft", "tsm"] and len(plan["parts"]) == 2
    assert plan["log_bytes"] == sum(p["log_bytes"] for p in plan["parts"])
    assert plan["time_s"] == pytest.approx(sum(p["time_s"] for p in plan["parts"]))


def _short() -> list[str]:
    return [x for k, v in SHORT.items() for x in ("--set", f"{k}={v}")]


def test_montecarlo_plan_matches_the_store_and_counts_pending(tmp_path):
    from fixedtime import batch as mc

    dry = tmp_path / "dry"
    args = ["montecarlo", FIG2, "--trials", "4", "--chunk", "2", "--batch", "2", *_short()]
    res = runner.invoke(app, [*args, "--scheduler", "synchronous", "--out", str(dry), "--dry-run"])
    assert res.exit_code == 0, res.output
    assert "Zarr store" in res.output and "2 chunk(s) of 2 trials" in res.output
    assert not dry.exists()
    out = tmp_path / "mc"
    kw = dict(chunk=2, batch=2, overrides=SHORT)
    mc.run_montecarlo(FIG2, 4, out_dir=out, scheduler="synchronous", progress=False, **kw)
    plan = mc.estimate_cost(mc.monte_carlo_args(FIG2, 4, **kw), out, timed=False)
    assert plan.trials == 4 and plan.output_samples == 31
    assert "0 chunk(s)" in plan.notes[0]  # every chunk is done: nothing pending
    store = mc.open_trials(out)
    signals = sum(store[v].nbytes for v in store.data_vars if "time" in store[v].dims)
    assert 8 * plan.output_samples * plan.channel_values * 4 == signals  # exactly
    # the whole uncompressed store within 2 % (strings are objects there, JSON samples)
    assert plan.file_bytes == pytest.approx(store.nbytes, rel=2e-2)


def test_montecarlo_too_big_is_refused_before_the_store(tmp_path):
    from fixedtime import batch as mc

    out = tmp_path / "huge"
    with pytest.raises(P.MemoryLimitError, match="--chunk"):
        mc.run_montecarlo(FIG2, 4, out_dir=out, overrides={"t_final": 1e9}, progress=False)
    assert not out.exists()
