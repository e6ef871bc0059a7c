"""Compile a LocalCluster run's program once, in the driver, while its workers start.

A worker is pinned to one core before its XLA backend starts, so it compiles on one
thread, and every worker compiled the same program: the first chunk of
``formation/montecarlo`` compiled for ~20 s in each of two workers at once (measured).
(Widening a pinned worker's affinity later does not help: XLA sizes its compile threads
when its backend starts; a worker whose backend started unpinned simulated 20 % slower.)

So the command-line driver, which simulates nothing itself, takes the workers' XLA
environment before its backend starts (:func:`adopt_worker_env`). While the cluster
starts, a thread of the driver compiles the first batch's program (:class:`CompileAhead`)
and writes it, serialized, into a private directory with a flag file beside it. Each
worker prepares its first chunk, waits for the flag and loads the program
(:func:`load_ahead`): no trace and no compile of its own (a UVMS worker had spent 2.4 s
tracing only to find the program in the persistent cache). In a process whose backend
already runs with other flags (a library call), or if the driver's compile fails, each
worker compiles as before. Either way the program, and so every result, is the same.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from fixedtime.batch.simulate import stacked_lanes
from fixedtime.batch.store import WAIT_S, wait_for_file
from fixedtime.batch.trials import prepare_trial
from fixedtime.sim.loop import adopt_program, compile_batch, has_program, has_stored_batch
from fixedtime.sim.programs import read_program, write_program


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

    return jax.local_device_count() == 1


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


PROGRAM = "program"  # beside the flag file: the program, as sim.programs writes it
# a worker process's loaded programs by flag (None: the driver wrote none), read once: a
# chunk whose first batch the program does not take (a sweep's static key) reads no file
_PROGRAMS: dict[Path, Any] = {}


def load_ahead(exps: list, batch: int, config: Any, flag: Path) -> bool:
    """In a worker: wait for the driver's compile (its flag file), then load its program
    for :func:`fixedtime.sim.loop.simulate_batch`, or the stored one the driver found
    (:mod:`fixedtime.sim.programs`); whether it is loaded (False: the driver found it in
    JAX's cache, or failed, and this worker's call traces it and loads or compiles it).
    Once per process: a later chunk finds the program loaded."""
    lp, xs = _first_lanes(exps, batch)
    if has_program(lp, xs, config):
        return True
    if flag not in _PROGRAMS:
        wait_for_file(flag, WAIT_S)
        _PROGRAMS[flag] = read_program(flag.with_name(PROGRAM))
    compiled = _PROGRAMS[flag]
    if compiled is None:  # the driver found it stored (or in JAX's cache, or failed)
        return has_stored_batch(lp, xs, config)
    return adopt_program(compiled, lp, xs, config)


class CompileAhead:
    """A driver thread compiling ``task``'s first batch and writing it for the workers
    (:data:`PROGRAM`, in a private directory); its flag file appears when it is done (or
    failed: the workers then compile)."""

    def __init__(self, task: Any) -> None:
        self.dir = Path(tempfile.mkdtemp(prefix="fixedtime-compiling-"))
        self.flag, self.record = self.dir / "done", {}
        # set once the program is traced: the driver's own traces (the plan, the store's
        # layout) wait for it, since they would share the GIL with it on the critical path
        self.traced = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(task,), daemon=True)
        self._thread.start()

    def _run(self, task: Any) -> None:
        t0 = time.perf_counter()
        try:
            compiled, source = compile_batch(*first_batch(task), task.config, self.traced.set)
            # only a program XLA compiled here serializes whole: one loaded from the
            # persistent cache (or, in a process that ran it before, from JAX's memory)
            # serializes without its kernels (measured, jax 0.10.2: "Function ... not
            # found" where it is run); then the workers trace it and load it themselves.
            # A stored one (fixedtime.sim.programs) they load from the store, untraced.
            if source == "compiled":
                write_program(self.dir / PROGRAM, compiled)
            self.record = {"wall_s": round(time.perf_counter() - t0, 3), "program": source}
        except Exception as exc:  # noqa: BLE001 - the workers compile instead
            self.record = {"failed": f"{type(exc).__name__}: {exc}"}
        finally:
            self.traced.set()
            with contextlib.suppress(OSError):  # removed already: the run has ended
                self.flag.touch()

    def remove(self) -> None:
        """Remove the directory (the thread, if still compiling, then fails quietly)."""
        shutil.rmtree(self.dir, ignore_errors=True)

    def finish(self) -> dict:
        """Wait for the thread; the manifest's record of it. Removes the directory."""
        self._thread.join()
        self.remove()
        return self.record
