"""`fixedtime reproduce all` runs papers in parallel processes: one process a job, each
with one XLA device, taking the next paper (the longest first) when it finishes one; a
failing paper reported after the others finish, and Ctrl-C stopping every paper with each
named. Stand-in papers (tests/repro_support.py) keep it fast;
`test_reproduce_parallel_equals_serial` (slow) runs real papers."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import pytest

from fixedtime.batch.processes import TasksFailed, Worker, run_in_processes
from fixedtime.report import reproduce as rp

FAKE = "repro_support"


@pytest.fixture
def papers(monkeypatch):
    def register(tmp_path: Path, plan: dict, walls: dict | None = None) -> list[str]:
        for key in plan:
            monkeypatch.setitem(rp.REPRODUCTIONS, key, FAKE)
        monkeypatch.setattr(rp, "COLD_WALL_S", walls or {})
        (tmp_path / "plan.json").write_text(json.dumps(plan))
        return list(plan)

    return register


def _ran(tmp_path: Path, key: str) -> dict:
    return json.loads((tmp_path / key / "ran.json").read_text())


def test_papers_run_at_once_in_one_process_a_job_longest_first(tmp_path, papers):
    # sleeps longer than the processes' start can differ on a loaded machine (1.1 s seen)
    plan = {"short": {"sleep": 0.2}, "long": {"sleep": 6.0}, "mid": {"sleep": 3.0}}
    keys = papers(tmp_path, plan, walls={"long": 30.0, "mid": 20.0, "short": 10.0})
    got = dict(rp.reproduce_papers(keys, tmp_path, jobs=2))
    assert set(got) == set(plan) and all(s.ok for s in got.values())
    ran = {k: _ran(tmp_path, k) for k in plan}
    pids = {r["pid"] for r in ran.values()}
    assert os.getpid() not in pids and len(pids) == 2  # one process a job
    assert all("intra_op_parallelism_threads=1" in r["xla_flags"] for r in ran.values())
    assert all("device_count" not in r["xla_flags"] for r in ran.values())
    # long and mid start together; short waits for mid, the first to finish
    assert ran["mid"]["start"] < ran["long"]["end"] and ran["long"]["start"] < ran["mid"]["end"]
    assert ran["short"]["start"] >= ran["mid"]["end"] - 0.05
    assert ran["short"]["pid"] == ran["mid"]["pid"]  # in the process that finished mid
    for k in plan:  # each paper's summary.json, as a serial run writes it
        assert json.loads((tmp_path / k / "summary.json").read_text())["key"] == k


def test_a_failing_paper_is_reported_after_the_others_finish(tmp_path, papers, capsys):
    keys = papers(tmp_path, {"bad": {"fail": True}, "good": {"sleep": 1.0}})
    done = []
    with pytest.raises(rp.ReproductionFailed, match=r"reproduction failed in: bad"):
        for key, _ in rp.reproduce_papers(keys, tmp_path, jobs=2):
            done.append(key)
    assert done == ["good"]
    assert "RuntimeError: bad was told to fail" in capsys.readouterr().err


def test_a_paper_whose_process_dies_fails_and_the_next_takes_a_new_process(
    tmp_path, papers, capsys
):
    plan = {"dies": {"die": True}, "slow": {"sleep": 6.0}, "after": {}}
    keys = papers(tmp_path, plan, walls={"dies": 30.0, "slow": 20.0, "after": 10.0})
    done = []
    with pytest.raises(rp.ReproductionFailed, match=r"reproduction failed in: dies"):
        for key, _ in rp.reproduce_papers(keys, tmp_path, jobs=2):
            done.append(key)
    assert sorted(done) == ["after", "slow"]
    assert "[dies] its process ended with exit code 3" in capsys.readouterr().err
    pids = {k: _ran(tmp_path, k)["pid"] for k in ("slow", "after")}
    assert pids["after"] != pids["slow"]  # a new process, started while slow still ran


def test_the_pool_runs_any_module_level_function_costliest_first():
    """batch.processes knows nothing of papers: any module-level function, by task name;
    a task that raises fails the run once the others are done."""
    import operator

    tasks = {"one": (1, 2), "two": (3, 4), "bad": (1, "x")}
    cost = {"two": 3.0, "bad": 2.0, "one": 1.0}
    got = []
    with pytest.raises(TasksFailed, match="bad"):
        for name, value in run_in_processes(operator.add, tasks, 1, cost=cost.get):
            got.append((name, value))
    assert got == [("two", 7), ("one", 3)]  # one process, the costliest first


def test_jobs_must_be_positive(tmp_path, papers):
    keys = papers(tmp_path, {"a": {}})
    with pytest.raises(ValueError, match="jobs must be >= 1, got 0"):
        list(rp.reproduce_papers(keys, tmp_path, jobs=0))


# The command as a terminal runs it: SIGINT raises KeyboardInterrupt even when the tests run
# in a background job, which starts with SIGINT ignored (and Python then keeps it ignored).
SCRIPT = """
import signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)
from fixedtime.cli import app
from fixedtime.batch.processes import TasksFailed, Worker, run_in_processes
from fixedtime.report import reproduce as rp
rp.REPRODUCTIONS.clear()
rp.REPRODUCTIONS.update({{k: "{fake}" for k in {keys!r}}})
sys.argv = ["fixedtime", "reproduce", "all", "--out", "{out}", "--no-progress", "--jobs", "2"]
app()
"""


def _command(tmp_path: Path, plan: dict, **popen: Any) -> subprocess.Popen:
    """``fixedtime reproduce all --jobs 2`` of stand-in papers, started once two of them
    have (each writes its directory)."""
    (tmp_path / "plan.json").write_text(json.dumps(plan))
    script = textwrap.dedent(SCRIPT.format(fake=FAKE, out=tmp_path, keys=list(plan)))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).parent), *sys.path])}
    proc = subprocess.Popen(
        [sys.executable, "-c", script], env=env, start_new_session=True, **popen
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and sum((tmp_path / k).is_dir() for k in plan) < 2:
        time.sleep(0.1)
    return proc


def _interrupt(tmp_path: Path, plan: dict, group: bool) -> tuple[int, str, str]:
    """The command sent SIGINT 2 s after two papers started: to its whole process group
    (Ctrl-C) or to the command alone."""
    proc = _command(tmp_path, plan, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(2.0)
    (os.killpg if group else os.kill)(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    return proc.returncode, out, err


def test_ctrl_c_stops_every_paper_and_names_each(tmp_path):
    code, _, err = _interrupt(tmp_path, {"one": {"sleep": 60}, "two": {"sleep": 60}}, True)
    assert code == 130, err
    assert "interrupted: " in err and "--resume" in err
    assert "one, while simulating one/run" in err and "two, while simulating two/run" in err


def test_sigint_to_the_command_alone_stops_its_processes_after_5_s(tmp_path):
    """The papers' processes are sent SIGINT 5 s after the command had it; a paper that
    finishes meanwhile is reported, and its process, which would have taken the next
    paper, exits."""
    plan = {"first": {"sleep": 60}, "second": {"sleep": 4.0}, "third": {"sleep": 60}}
    t0 = time.monotonic()
    code, out, err = _interrupt(tmp_path, plan, False)
    assert code == 130, err
    assert "second: 1 claims reproduced" in out
    assert "first, while simulating first/run" in err and "third" not in err
    assert not (tmp_path / "third").exists()  # not started after the interrupt
    assert time.monotonic() - t0 < 40


def _gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except FileNotFoundError:
        return True
    return state in ("Z", "X")  # exited, not yet reaped


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
def test_processes_end_when_the_command_is_killed(tmp_path):
    """Killed (SIGKILL: nothing runs in it), the command leaves no process waiting for a
    next paper: each finishes the paper it had and exits."""
    proc = _command(tmp_path, {"first": {"sleep": 2}, "second": {"sleep": 2}})
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not all(
        (tmp_path / k / "ran.json").exists() for k in ("first", "second")
    ):
        time.sleep(0.1)
    pids = [_ran(tmp_path, k)["pid"] for k in ("first", "second")]
    end = time.monotonic() + 15
    while time.monotonic() < end and not all(_gone(p) for p in pids):
        time.sleep(0.2)
    assert all(_gone(p) for p in pids), pids


@pytest.mark.slow
def test_reproduce_parallel_equals_serial(tmp_path):
    """Two real papers in two processes, and the same two one after the other in one
    reproduction process (what a process does when it takes the next paper), give the
    numbers of one process, bit for bit (the claims distributions aside: their Monte Carlo
    stores are not compared here)."""
    import multiprocessing as mp

    from results_support import result_differences

    keys = ["uvms", "arm-admittance"]
    par = dict(rp.reproduce_papers(keys, tmp_path / "par", claims_trials=0, jobs=2))
    ser = dict(rp.reproduce_papers(keys, tmp_path / "ser", claims_trials=0, jobs=1))
    ctx = mp.get_context("spawn")
    results = ctx.Queue()
    worker = Worker.start(ctx, rp._reproduce_in_process, results, 0)
    for key in keys:
        args = (key, rp.REPRODUCTIONS[key], tmp_path / "one" / key, "simulate", False, 0)
        worker.inbox.put((key, args))
    one = {}
    for _ in keys:
        key, status, summary = results.get(timeout=1800)
        assert status == "done", summary
        one[key] = summary
    worker.end()
    assert set(par) == set(ser) == set(one) == set(keys)
    assert result_differences(tmp_path / "par", tmp_path / "ser") == []
    assert result_differences(tmp_path / "one", tmp_path / "ser") == []
    for key in keys:
        assert [c.holds for c in par[key].claims] == [c.holds for c in ser[key].claims]
        assert [c.holds for c in one[key].claims] == [c.holds for c in ser[key].claims]
