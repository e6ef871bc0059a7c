"""Ctrl-C (SIGINT) stops cleanly: exit code 130, what was written stays readable, and a
Monte Carlo run resumes to the same numbers as an uninterrupted one."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from batch_support import PLUGIN, SYNC, arrays, assert_same_arrays
from fixedtime import batch as mc
from fixedtime.batch.trials import load_plugins_once

FIG2 = "arm-admittance/fig2"
CLI = [sys.executable, "-c", "from fixedtime.cli import app; app()"]


def _start(args: list[str]) -> subprocess.Popen:
    """The CLI in its own process group with SIGINT at its default (a shell may start
    test runners with SIGINT ignored, and children inherit that)."""

    def child() -> None:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        os.setpgrp()

    return subprocess.Popen(
        [*CLI, *args], preexec_fn=child, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def _wait_for(proc: subprocess.Popen, ready, timeout: float = 120) -> None:
    deadline = time.time() + timeout
    while time.time() < deadline:
        if ready():
            return
        assert proc.poll() is None, f"ended before it could be interrupted: {proc.communicate()}"
        time.sleep(0.05)
    proc.kill()
    raise AssertionError("never got ready")


def _ctrl_c(proc: subprocess.Popen, timeout: float = 30) -> tuple[int, str, float]:
    """SIGINT to the process group (as a terminal's Ctrl-C), then (code, stderr, seconds)."""
    t0 = time.time()
    os.killpg(proc.pid, signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    return proc.returncode, err, time.time() - t0


def _record(out: Path) -> dict | None:
    try:
        return json.loads((out / "run.json").read_text())
    except (OSError, json.JSONDecodeError):
        return None


def test_run_interrupted_during_simulation_records_it(tmp_path):
    out = tmp_path / "run"
    # 2e6 steps (about a minute), a small log: SIGINT lands inside the compiled scan
    proc = _start(["run", FIG2, "--set", "t_final=2000", "--set", "output_dt=1", "--out", str(out)])
    _wait_for(proc, lambda: (_record(out) or {}).get("exit", {}).get("status") == "running")
    time.sleep(1.0)
    code, err, seconds = _ctrl_c(proc)
    assert code == 130, err
    assert seconds < 10  # not after the simulation ends
    assert "interrupted" in err and "Rerun the same command" in err
    record = _record(out)
    assert record["exit"]["status"] == "interrupted"
    assert record["exit"]["stage"] == "compiling and simulating"
    assert record["exit"]["interrupted"] and record["exit"]["elapsed_s"] > 0
    assert record["parameters"]["t_final"] == 2000
    assert not (out / "timeseries.nc").exists()


def test_compare_interrupted_keeps_finished_controllers(tmp_path):
    """The first controller completes and stays readable; the second, interrupted inside
    its simulation, says so in its run.json; exit 130."""
    out = tmp_path / "cmp"
    # 2e5 steps each (a few seconds): tsm completes, nsft is interrupted inside its scan
    proc = _start(
        ["compare", FIG2, "--controllers", "tsm,nsft", "--set", "t_final=200",
         "--set", "output_dt=1", "--out", str(out), "--no-progress"]
    )  # fmt: skip
    _wait_for(
        proc, lambda: (_record(out / "nsft") or {}).get("exit", {}).get("status") == "running",
        timeout=300,
    )  # fmt: skip
    time.sleep(0.5)
    code, err, _ = _ctrl_c(proc)
    assert code == 130, err
    assert "interrupted" in err and "Rerun the same command" in err
    assert _record(out / "tsm")["exit"]["status"] == "completed"
    assert (out / "tsm" / "timeseries.nc").exists()
    assert _record(out / "nsft")["exit"]["status"] == "interrupted"


def _mc_args(plugin: Path, out: Path, scheduler: list[str]) -> list[str]:
    return [
        "montecarlo",
        "test-mc/slow",
        "--trials",
        "12",
        "--chunk",
        "2",
        *scheduler,
        "--set",
        "t_final=0.3",
        "--set",
        "output_dt=0.01",
        "--plugin",
        str(plugin),
        "--out",
        str(out),
        "--no-progress",
    ]


@pytest.fixture(scope="module")
def plugin(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("plugin") / "mc_scenarios.py"
    path.write_text(PLUGIN)
    load_plugins_once([str(path.resolve())])
    return path.resolve()


def _interrupt_montecarlo(plugin: Path, out: Path, scheduler: list[str]) -> dict:
    proc = _start(_mc_args(plugin, out, scheduler))
    _wait_for(proc, lambda: bool((mc.load_manifest(out) or {}).get("chunks_done")))
    code, err, seconds = _ctrl_c(proc)
    assert code == 130, err
    assert seconds < 20
    assert "interrupted: montecarlo test-mc/slow" in err and "Rerun the same command" in err
    manifest = mc.load_manifest(out)
    done = manifest["chunks_done"]
    assert 1 <= len(done) < 6, done
    assert manifest["sessions"][-1]["exit"] == "interrupted"
    assert manifest["counts"]["completed"] == 2 * len(done)
    # the store opens and every chunk marked done holds finished trials
    ds = mc.open_trials(out)
    for i in done:
        chunk = ds.isel(trial=slice(2 * i, 2 * i + 2)).load()
        assert np.all(np.isfinite(chunk["e"].values)), i
        assert {str(s) for s in chunk["exit_status"].values} == {"completed"}
    return manifest


def _resume_matches_fresh(plugin: Path, out: Path, tmp_path: Path) -> None:
    args = {"chunk": 2, "plugins": [str(plugin)], **SYNC}
    resumed = mc.run_montecarlo("test-mc/slow", 12, out_dir=out, **args)
    assert resumed.manifest["counts"]["completed"] == 12
    assert len(resumed.manifest["sessions"]) == 2
    fresh = mc.run_montecarlo("test-mc/slow", 12, out_dir=tmp_path / "fresh", **args)
    assert_same_arrays(arrays(out), arrays(fresh.out_dir))
    pd.testing.assert_frame_equal(
        pd.read_csv(out / "metrics.csv"), pd.read_csv(fresh.out_dir / "metrics.csv")
    )


@pytest.mark.slow  # moved from the default run: it kept that run near 15 min
def test_montecarlo_ctrl_c_synchronous_then_resume(plugin, tmp_path):
    out = tmp_path / "sync"
    _interrupt_montecarlo(plugin, out, ["--scheduler", "synchronous"])
    _resume_matches_fresh(plugin, out, tmp_path)


@pytest.mark.slow
def test_montecarlo_ctrl_c_on_local_cluster_then_resume(plugin, tmp_path):
    """Ctrl-C to the group (driver and Dask workers): the cluster is shut down, no traceback
    from the workers, the manifest consistent."""
    out = tmp_path / "cluster"
    _interrupt_montecarlo(plugin, out, ["--workers", "1"])
    _resume_matches_fresh(plugin, out, tmp_path)
