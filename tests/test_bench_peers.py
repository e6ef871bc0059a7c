"""The head-to-head benchmark's peers compute our loop (benchmarks/bench_peers.py).

On a 0.2 s horizon (200 RK4 steps of arm-admittance/fig2), each peer's q(t) equals ours
to 1e-8 rad: the NumPy step loop and SciPy's solve_ivp with the fixed-step RK4 solver
always run; python-control, OpenSMC and numba (the ``bench`` extra) are skipped when
not installed (numba, which compiles for 10-20 s, only in the slow suite).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_peers.py"
_spec = importlib.util.spec_from_file_location("bench_peers", _PATH)
bp = importlib.util.module_from_spec(_spec)
sys.modules["bench_peers"] = bp
_spec.loader.exec_module(bp)

T_FINAL, OUT_DT, TOL = 0.2, 0.01, 1e-8


@pytest.fixture(scope="module", params=["tsm", "nsft"])
def case(request):
    p = bp.problem(request.param, T_FINAL, OUT_DT)
    return p, bp.run_ours(p)()


def test_problem_follows_the_scenario(case):
    p, q = case
    assert p.L == (2.9, 0.76, 0.87, 3.04, 0.87) and p.limit == 50.0 and p.dt == 1e-3
    assert q.shape == (round(T_FINAL / OUT_DT) + 1, 2)
    np.testing.assert_array_equal(q[0], p.q0)


def test_numpy_loop_reproduces_ours(case):
    p, q = case
    assert np.max(np.abs(bp.run_numpy(p) - q)) <= TOL


def test_scipy_fixed_step_reproduces_ours(case):
    p, q = case
    assert np.max(np.abs(bp.run_scipy(p) - q)) <= TOL


def test_check_flags_a_mismatch(case):
    p, q = case
    failures: list[str] = []
    bp.check("x", q + 2 * TOL, q, TOL, failures)
    assert len(failures) == 1 and "1e-08" in failures[0]
    bp.check("x", q, q, TOL, failures)
    assert len(failures) == 1


def test_python_control_reproduces_ours(case):
    pytest.importorskip("control")
    p, q = case
    assert np.max(np.abs(bp.run_python_control(p) - q)) <= TOL


def test_opensmc_reproduces_ours_held(case):
    pytest.importorskip("opensmc")
    p, _ = case
    if p.law == "tsm":
        pytest.skip("the u-held loop compiles once more; nsft covers OpenSMC's simulator")
    q_held = bp.run_ours(p, sampled=True)()
    assert np.max(np.abs(bp.run_opensmc(p) - q_held)) <= TOL


@pytest.mark.slow  # numba compiles for 10-20 s
def test_numba_reproduces_ours_single_and_batch(case):
    pytest.importorskip("numba")
    p, q = case
    kernels = bp.numba_kernels()
    assert np.max(np.abs(bp.run_numba(p, kernels) - q)) <= TOL
    go, x0s, Ls = bp.ours_batch(p, 3)  # true arm perturbed per trial, model nominal
    qb = bp.run_numba_batch(p, kernels, x0s, Ls)
    assert np.max(np.abs(qb - go())) <= TOL
