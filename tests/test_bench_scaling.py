"""The scaling benchmark (benchmarks/bench_scaling.py) runs end to end on a tiny grid.

The arm (arm-admittance/fig2) at N = 1 and 8 over 0.05 s, and 8 trials over 0.05 s and
0.1 s, one repeat, run as a user runs it (a subprocess): its last line is JSON with every
point timed (positive, finite), the figures are written and so is its result file, with a
row per point. Option errors name the option.
"""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

_SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_scaling.py"
TINY = ["--scenarios", "arm-admittance/fig2", "--trials", "1,8", "--horizon", "0.05"]
TINY += ["--horizons", "0.05,0.1", "--horizon-trials", "8", "--repeat", "1"]
TINY += ["--set", "output_dt=0.01"]


def run(*args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, str(_SCRIPT), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def test_tiny_grid_reports_every_point_and_plots(tmp_path):
    proc = run(*TINY, "--plot", str(tmp_path), "--results", str(tmp_path / "results"))
    assert proc.returncode == 0, proc.stderr
    record = json.loads(proc.stdout.strip().splitlines()[-1])
    got = [(p["kind"], p["n_trials"], p["horizon_s"]) for p in record["points"]]
    assert got == [("trials", 1, 0.05), ("trials", 8, 0.05)] + [
        ("horizon", 8, 0.05),
        ("horizon", 8, 0.1),
    ]
    for p in record["points"]:
        assert p["scenario"] == "arm-admittance/fig2" and p["batch"] == p["padded_lanes"] == 64
        for key in ("prepare_s_per_trial", "simulate_s_per_trial", "warmup_s"):
            assert math.isfinite(p[key]) and p[key] > 0, (key, p)
    assert record["skipped"] == [] and record["machine"]["cpus"] >= 1 and record["worker_env"]
    for name in ("scaling_trials.png", "scaling_horizon.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    assert not (tmp_path / "scaling_workers.png").exists()
    assert "arm-admittance/fig2 (nsft)" in proc.stdout
    written = json.loads((tmp_path / "results" / "scaling.json").read_text())
    assert written["benchmark"] == "scaling" and written["details"]["points"] == record["points"]
    assert [f["value"] for f in written["figures"]] == [
        p["simulate_s_per_trial"] * 1e3 for p in record["points"]
    ]
    assert written["machine"]["cores"] >= 1 and written["load"]["before"] >= 0


def test_option_errors_name_the_option(capsys, monkeypatch):
    """The script's own parser, in this process (a subprocess a case cost 4 s of imports):
    exit status 2 and the option's name on stderr, as the command line shows them."""
    monkeypatch.syspath_prepend(str(_SCRIPT.parent))  # its sibling bench_montecarlo
    spec = importlib.util.spec_from_file_location("bench_scaling", _SCRIPT)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    for args, message in [
        (["--trials", "1,x"], "--trials must be positive integers"),
        (["--trials", "0"], "--trials must be positive integers"),
        (["--horizons", "-1"], "--horizons must be positive numbers"),
        (["--repeat", "0"], "--repeat must be positive"),
        (["--scenarios", "nope/x"], "unknown scenario 'nope/x'"),
        (["--set", "nokey=1"], "--set"),
    ]:
        with pytest.raises(SystemExit) as exit_:
            bench.parse(args)
        err = capsys.readouterr().err
        assert exit_.value.code == 2 and message in err, (args, err)
