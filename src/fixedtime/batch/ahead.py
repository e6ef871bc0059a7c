"""A LocalCluster run's program compiled once, by the driver, before it submits a chunk.

A worker is pinned to one core before its XLA backend starts, so it compiles on one
thread, and every worker would compile the same program (the first chunk of
``formation/montecarlo``: ~20 s in each of two workers at once). So the command-line
driver takes the workers' XLA environment (:func:`adopt_worker_env`, before its backend
starts) and, while the cluster starts, a thread of it exports and compiles the first
batch's program (:class:`CompileAhead`): the artifact goes to the store and XLA's
executable to JAX's persistent cache (:mod:`fixedtime.sim.programs`), under the keys the
workers compute, so each worker loads both and neither traces nor compiles. In another
XLA environment (a library call) the workers compile as before; the program, and every
result, is the same either way.
"""

from __future__ import annotations

import os
import threading
import time
from typing import Any

import numpy as np

from fixedtime.batch.simulate import stacked_lanes
from fixedtime.batch.trials import prepare_trial
from fixedtime.sim.loop import compile_batch

_WORKER_FLAGS = ("--xla_cpu_multi_thread_eigen=false", "intra_op_parallelism_threads=1")


def worker_env() -> dict[str, str]:
    """A worker's XLA flags: the user's plus no intra-op threads (on a pinned core XLA's
    Eigen pool only time-slices with itself: 2.8-3.0 -> 2.4 us a trial-step)."""
    flags = os.environ.get("XLA_FLAGS", "").split()
    return {"XLA_FLAGS": " ".join([*flags, *(f for f in _WORKER_FLAGS if f not in flags)])}


def adopt_worker_env() -> bool:
    """Give this process the workers' XLA environment (True): call it before JAX's backend
    starts (a command's first line), as XLA reads its flags then."""
    os.environ.update(worker_env())
    return has_worker_env()


def has_worker_env() -> bool:
    """This process has the workers' XLA flags (:func:`adopt_worker_env`)."""
    return all(f in os.environ.get("XLA_FLAGS", "").split() for f in _WORKER_FLAGS)


def first_batch(task: Any) -> tuple[Any, np.ndarray]:
    """The stacked loops and initial states of the first ``batch`` lanes of ``task`` (a
    ChunkTask), exactly as :func:`fixedtime.batch.simulate.simulate_lanes` forms them."""
    a = task.args
    exps = [
        prepare_trial(a.scenario, a.controller, a.overrides, a.seed, i, a.grid, a.model)[2]
        for i in range(task.start, min(task.stop, task.start + a.batch))
    ]
    lp, xs, _ = stacked_lanes([e.loop for e in exps], [np.asarray(e.x0) for e in exps], 0, a.batch)
    return lp, xs


class CompileAhead:
    """A driver thread compiling ``task``'s first batch (:func:`compile_batch`);
    :meth:`finish` waits for it and returns the manifest's record of it."""

    def __init__(self, task: Any) -> None:
        self.record: dict = {}
        self._thread = threading.Thread(target=self._run, args=(task,), daemon=True)
        self._thread.start()

    def _run(self, task: Any) -> None:
        t0 = time.perf_counter()
        try:
            source = compile_batch(*first_batch(task), task.config)
            self.record = {"wall_s": round(time.perf_counter() - t0, 3), "program": source}
        except Exception as exc:  # noqa: BLE001 - the workers compile instead
            self.record = {"failed": f"{type(exc).__name__}: {exc}"}

    def finish(self) -> dict:
        self._thread.join()
        return self.record
