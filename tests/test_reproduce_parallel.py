"""`fixedtime reproduce all` runs papers in parallel processes: each in its own process
with one XLA device, the longest first, a failing paper reported after the others finish,
and Ctrl-C stopping every paper with each named. Stand-in papers (tests/repro_support.py)
keep it fast; `test_reproduce_parallel_equals_serial` (slow) runs real papers."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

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


def test_papers_run_at_once_in_their_own_processes_longest_first(tmp_path, papers):
    plan = {"short": {"sleep": 0.2}, "long": {"sleep": 2.0}, "mid": {"sleep": 1.0}}
    keys = papers(tmp_path, plan, walls={"long": 30.0, "mid": 20.0, "short": 10.0})
    got = dict(rp.reproduce_papers(keys, tmp_path, jobs=2))
    assert set(got) == set(plan) and all(s.ok for s in got.values())
    ran = {k: _ran(tmp_path, k) for k in plan}
    pids = {r["pid"] for r in ran.values()}
    assert os.getpid() not in pids and len(pids) == 3  # one process a paper
    assert all("intra_op_parallelism_threads=1" in r["xla_flags"] for r in ran.values())
    assert all("device_count" not in r["xla_flags"] for r in ran.values())
    # long and mid start together; short waits for mid, the first to finish
    assert ran["mid"]["start"] < ran["long"]["end"] and ran["long"]["start"] < ran["mid"]["end"]
    assert ran["short"]["start"] >= ran["mid"]["end"] - 0.05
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
from fixedtime.report import reproduce as rp
rp.REPRODUCTIONS.clear()
rp.REPRODUCTIONS.update({{"one": "{fake}", "two": "{fake}"}})
sys.argv = ["fixedtime", "reproduce", "all", "--out", "{out}", "--no-progress", "--jobs", "2"]
app()
"""


def test_ctrl_c_stops_every_paper_and_names_each(tmp_path):
    (tmp_path / "plan.json").write_text(json.dumps({"one": {"sleep": 60}, "two": {"sleep": 60}}))
    script = textwrap.dedent(SCRIPT.format(fake=FAKE, out=tmp_path))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).parent), *sys.path])}
    proc = subprocess.Popen(
        [sys.executable, "-c", script], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, start_new_session=True,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:  # both papers started (each writes its dir)
        if all((tmp_path / k).is_dir() for k in ("one", "two")):
            break
        time.sleep(0.2)
    time.sleep(2.0)
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal sends: the whole group
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted: " in err and "--resume" in err
    assert "one, while simulating one/run" in err and "two, while simulating two/run" in err


@pytest.mark.slow
def test_reproduce_parallel_equals_serial(tmp_path):
    """Two real papers in two processes give the numbers of one process, bit for bit (the
    claims distributions aside: Monte Carlo stores, compared in docs/benchmarks.md)."""
    from results_support import result_differences

    keys = ["arm-admittance", "uvms"]
    par = dict(rp.reproduce_papers(keys, tmp_path / "par", claims_trials=0, jobs=2))
    ser = dict(rp.reproduce_papers(keys, tmp_path / "ser", claims_trials=0, jobs=1))
    assert set(par) == set(ser) == set(keys)
    assert result_differences(tmp_path / "par", tmp_path / "ser") == []
    for key in keys:
        assert [c.holds for c in par[key].claims] == [c.holds for c in ser[key].claims]
