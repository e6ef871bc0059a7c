"""Compile a LocalCluster run's program once, in the driver, while its workers start.

A worker is pinned to one core before its XLA backend starts, so it compiles on one
thread, and every worker compiled the same program: the first chunk of
``formation/montecarlo`` compiled for ~20 s in each of two workers at once (measured).
(Widening a pinned worker's affinity later does not help: XLA sizes its compile threads
when its backend starts; a worker whose backend started unpinned simulated 20 % slower.)

So the command-line driver, which simulates nothing itself, takes the workers' XLA
environment before its backend starts (:func:`adopt_worker_env`). While the cluster
starts, a thread of the driver compiles the first batch's program on every core into
JAX's persistent cache (:class:`CompileAhead`); each worker meanwhile prepares its first
chunk and traces the program, waits for the driver's flag file, and loads the program
from the cache instead of compiling it. Without a persistent cache, or in a process whose
backend already runs with other flags (a library call), nothing changes: each worker
compiles. Either way the program, and so every result, is the same.
"""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from fixedtime.batch.plans import prepare_trial
from fixedtime.batch.simulate import stacked_lanes
from fixedtime.sim.loop import lower_batch

WAIT_S = 900.0  # a worker waits at most this long for the driver's compile


def worker_env() -> dict[str, str]:
    """One XLA device a worker (its batch is one program on its core) and no intra-op
    threads: on a pinned core XLA's Eigen pool only time-slices with itself (measured:
    2.8-3.0 -> 2.4 us a trial-step). From the user's XLA_FLAGS, not this process's: ours
    add one device per core, which had split each worker's batch over two devices."""
    import fixedtime

    flags = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
    user = fixedtime.USER_XLA_FLAGS
    return {"FIXEDTIME_HOST_DEVICES": "1", "XLA_FLAGS": f"{user} {flags}".strip()}


def _backend_started() -> bool:
    try:
        from jax._src import xla_bridge
    except ImportError:  # pragma: no cover - a JAX without the module: assume started
        return True
    started = getattr(xla_bridge, "backends_are_initialized", None)
    return True if started is None else bool(started())


def adopt_worker_env() -> bool:
    """Give this process the workers' XLA environment if its backend has not started
    (the command-line driver of a LocalCluster run); True if it now has it."""
    if not _backend_started():
        os.environ.update(worker_env())
    return has_worker_env()


def has_worker_env() -> bool:
    """This process compiles exactly the workers' programs (same flags, one device)."""
    env = worker_env()
    if any(os.environ.get(k) != v for k, v in env.items()):
        return False
    import jax

    return bool(jax.config.jax_compilation_cache_dir) and jax.local_device_count() == 1


def _first_lanes(exps: list, batch: int) -> tuple[Any, np.ndarray]:
    """The first ``batch`` lanes of ``exps``, exactly as
    :func:`fixedtime.batch.simulate.simulate_lanes` forms them."""
    lp, xs, _ = stacked_lanes([e.loop for e in exps], [np.asarray(e.x0) for e in exps], 0, batch)
    return lp, xs


def first_batch(task: Any) -> tuple[Any, np.ndarray]:
    """The stacked loops and initial states of the first ``batch`` lanes of ``task`` (a
    ChunkTask)."""
    a = task.args
    exps = [
        prepare_trial(a.scenario, a.controller, a.overrides, a.seed, i, a.grid, a.model)[2]
        for i in range(task.start, min(task.stop, task.start + a.batch))
    ]
    return _first_lanes(exps, a.batch)


def trace_and_wait(exps: list, batch: int, config: Any, flag: Path) -> float:
    """In a worker: trace the first batch's program (kept by JAX for the real call), then
    wait for the driver's compile (its flag file); the seconds waited."""
    lower_batch(*_first_lanes(exps, batch), config)
    t0 = time.perf_counter()
    while not flag.exists() and time.perf_counter() - t0 < WAIT_S:
        time.sleep(0.02)
    return time.perf_counter() - t0


class CompileAhead:
    """A driver thread compiling ``task``'s first batch into the persistent cache; its
    flag file appears when it is done (or failed: the workers then compile)."""

    def __init__(self, task: Any, flag: Path) -> None:
        self.flag, self.record = flag, {}
        self._thread = threading.Thread(target=self._run, args=(task,), daemon=True)
        self._thread.start()

    def _run(self, task: Any) -> None:
        t0 = time.perf_counter()
        try:
            lower_batch(*first_batch(task), task.config).compile()
            self.record = {"wall_s": round(time.perf_counter() - t0, 3)}
        except Exception as exc:  # noqa: BLE001 - the workers compile instead
            self.record = {"failed": f"{type(exc).__name__}: {exc}"}
        finally:
            self.flag.touch()

    def finish(self) -> dict:
        """Wait for the thread; the manifest's record of it. Removes the flag file."""
        self._thread.join()
        self.flag.unlink(missing_ok=True)
        return self.record
