"""batch.ahead and the store's layout wait: the driver's compile is the program a batch
call then runs (no trace, the traced program's bits), the workers' XLA environment, and a
worker writes only once the driver has laid out the store."""

from __future__ import annotations

import os
import threading
import time

import jax
import numpy as np
import pytest

from batch_support import FIG2, SHORT
from fixedtime.batch.ahead import adopt_worker_env, first_batch, has_worker_env, worker_env
from fixedtime.batch.executors import ChunkTask
from fixedtime.batch.store import MANIFEST, wait_for_layout
from fixedtime.batch.trials import monte_carlo_args
from fixedtime.scenarios.registry import prepare
from fixedtime.sim import loop as sim_loop
from fixedtime.sim import programs


@pytest.fixture
def store(tmp_path, monkeypatch):
    was = jax.config.jax_compilation_cache_dir
    jax.config.update("jax_compilation_cache_dir", str(tmp_path))
    monkeypatch.setattr(programs, "_MEMORY", {})
    monkeypatch.delenv("FIXEDTIME_STORE_PROGRAMS", raising=False)
    yield tmp_path
    jax.config.update("jax_compilation_cache_dir", was)


def test_the_compiled_ahead_program_is_what_the_batch_runs(store, monkeypatch):
    """``compile_batch`` exports the first batch's program once; ``simulate_batch`` of the
    same shapes then runs it without a trace, with the plain traced program's bits."""
    args = monte_carlo_args(FIG2, 4, batch=4, overrides=SHORT)
    config = prepare(args.scenario, args.controller, args.overrides)[3].config
    lp, xs = first_batch(ChunkTask(args, 0, 0, 4, config))
    ref = sim_loop._simulate_batch_jit(lp, np.asarray(xs, dtype=float), config)
    assert sim_loop.compile_batch(lp, xs, config) == "exported"
    traces = []
    untraced = sim_loop._simulate
    monkeypatch.setattr(
        sim_loop, "_simulate", lambda *a, **k: (traces.append(1), untraced(*a, **k))[1]
    )
    out = sim_loop.simulate_batch(lp, xs, config)
    assert traces == []
    for a, b in zip(jax.tree.leaves(out), jax.tree.leaves(ref), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    programs.forget()  # a worker: loads the driver's artifact, traces nothing
    assert sim_loop.compile_batch(lp, xs, config) == "stored" and traces == []


def test_the_workers_env_keeps_the_users_flags_once(monkeypatch):
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_enable_fast_math=false")
    assert not has_worker_env()
    env = worker_env()
    assert env["XLA_FLAGS"].startswith("--xla_cpu_enable_fast_math=false ")
    assert "--xla_cpu_multi_thread_eigen=false" in env["XLA_FLAGS"]
    assert "device_count" not in env["XLA_FLAGS"]
    adopt_worker_env()
    assert has_worker_env() and os.environ["XLA_FLAGS"] == env["XLA_FLAGS"]
    adopt_worker_env()  # a child process adopting again adds nothing
    assert os.environ["XLA_FLAGS"] == env["XLA_FLAGS"]


def test_a_worker_waits_for_the_layout(tmp_path):
    assert not wait_for_layout(tmp_path, timeout=0.1)
    threading.Timer(0.2, (tmp_path / MANIFEST).touch).start()
    t0 = time.perf_counter()
    assert wait_for_layout(tmp_path, timeout=10.0)
    assert time.perf_counter() - t0 >= 0.15
