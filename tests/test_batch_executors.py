"""batch.executors: a chunk that raises is counted as errored; a real run on a 1-worker
LocalCluster killed with SIGKILL resumes to the numbers of an uninterrupted one."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from batch_support import FIG2, SYNC, arrays, assert_same_arrays, cli_script, write_plugin
from fixedtime import batch as mc
from fixedtime.scenarios.registry import get_scenario


@pytest.fixture(scope="module")
def plugin(tmp_path_factory) -> str:
    return write_plugin(tmp_path_factory)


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


@pytest.mark.slow  # a LocalCluster start-up; the synchronous resume runs by default
def test_sigkill_then_resume_on_local_cluster(plugin, tmp_path):
    """A real run (CLI, 1-worker LocalCluster) killed with SIGKILL, then resumed."""
    out = tmp_path / "killed"
    argv = ["montecarlo", "test-mc/slow", "--trials", "12", "--chunk", "2", "--workers", "1"]
    argv += ["--set", "t_final=0.3", "--set", "output_dt=0.01", "--plugin", plugin]
    script = cli_script(tmp_path / "run_mc.py", [*argv, "--out", str(out), "--no-progress"])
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


@pytest.mark.slow  # a LocalCluster start-up and a compile on a fresh cache
def test_cli_compiles_once_ahead_of_the_workers(tmp_path):
    """The CLI driver takes the workers' XLA environment and compiles the program before
    it submits a chunk; each worker loads it (no chunk traces and exports a program: the
    workers' keys are the driver's). The trials equal a synchronous in-process run, bit
    for bit; a second run finds the artifact stored."""
    out = tmp_path / "ahead"
    argv = ["montecarlo", FIG2, "--trials", "16", "--chunk", "8", "--batch", "8"]
    argv += ["--workers", "2", "--set", "t_final=0.3", "--set", "output_dt=0.01"]
    script = cli_script(tmp_path / "run_mc.py", [*argv, "--out", str(out), "--no-progress"])
    env = {**os.environ, "FIXEDTIME_JAX_CACHE": str(tmp_path / "cache")}
    subprocess.run([sys.executable, str(script)], env=env, check=True, timeout=600)
    manifest = mc.load_manifest(out)
    ahead = manifest["sessions"][-1]["compiled_ahead"]
    assert ahead["program"] == "exported" and ahead["wall_s"] > 0, ahead
    assert [c["exported"] for c in manifest["chunks"].values()] == [0, 0], manifest["chunks"]
    ref = mc.run_montecarlo(FIG2, 16, chunk=8, batch=8, out_dir=tmp_path / "sync", **SYNC)
    assert_same_arrays(arrays(out), arrays(ref.out_dir))
    warm = tmp_path / "warm"
    script = cli_script(tmp_path / "run_mc2.py", [*argv, "--out", str(warm), "--no-progress"])
    subprocess.run([sys.executable, str(script)], env=env, check=True, timeout=600)
    manifest = mc.load_manifest(warm)
    assert manifest["sessions"][-1]["compiled_ahead"]["program"] == "stored"
    assert [c["exported"] for c in manifest["chunks"].values()] == [0, 0]
    assert_same_arrays(arrays(warm), arrays(ref.out_dir))


LIBRARY_RUN = """
import json, sys
from fixedtime.batch.ahead import adopt_worker_env
adopt_worker_env()
from fixedtime import batch as mc
from fixedtime.batch.ahead import first_batch
from fixedtime.batch.executors import ChunkTask
from fixedtime.scenarios.registry import prepare
from fixedtime.sim.loop import simulate_batch

if __name__ == "__main__":
    short = {"t_final": 0.3, "output_dt": 0.01}
    args = mc.monte_carlo_args("arm-admittance/fig2", 16, chunk=8, batch=8, overrides=short)
    config = prepare(args.scenario, args.controller, args.overrides)[3].config
    simulate_batch(*first_batch(ChunkTask(args, 0, 0, 8, config)), config)
    res = mc.run_montecarlo("arm-admittance/fig2", 16, chunk=8, batch=8, workers=1,
                            overrides=short, out_dir=sys.argv[1], progress=False)
    ahead = res.manifest["sessions"][-1]["compiled_ahead"]
    exported = [c["exported"] for c in res.manifest["chunks"].values()]
    print(json.dumps({"counts": res.counts, "ahead": ahead, "exported": exported}))
"""


@pytest.mark.slow  # a LocalCluster start-up
def test_a_library_run_after_the_same_program_ran_in_memory(tmp_path):
    """A script that ran the batch's program itself (exported on its first run, loaded on
    its second), then a Monte Carlo run: the compile ahead finds the program this process
    holds, the worker loads it from the store; every trial completes, equal to a
    synchronous run."""
    script = tmp_path / "library_run.py"
    script.write_text(LIBRARY_RUN)
    env = {**os.environ, "FIXEDTIME_JAX_CACHE": str(tmp_path / "cache")}
    ref = mc.run_montecarlo(FIG2, 16, chunk=8, batch=8, out_dir=tmp_path / "sync", **SYNC)
    for run, origin in (("cold", "exported"), ("warm", "stored")):
        out = tmp_path / run
        proc = subprocess.run(
            [sys.executable, str(script), str(out)], env=env, check=True, timeout=600,
            stdout=subprocess.PIPE, text=True,
        )  # fmt: skip
        record = json.loads(proc.stdout.strip().splitlines()[-1])
        assert record["counts"]["completed"] == 16, record
        assert record["ahead"]["program"] == origin and record["exported"] == [0, 0], record
        assert_same_arrays(arrays(out), arrays(ref.out_dir))
