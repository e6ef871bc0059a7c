"""Where the chunks of a run are computed: in this process, on a Dask LocalCluster (one
pinned core and one XLA device a worker, quiet, SIGINT left to the driver), or on the
cluster behind a scheduler address.

A chunk of trials is one task, :func:`run_chunk` (module-level: Dask pickles it by
reference): it prepares each trial through the registry, simulates the chunk
(:mod:`fixedtime.batch.simulate`) and, when the worker shares the driver's files, writes
and fsyncs its chunk itself (:mod:`fixedtime.batch.store`).
"""

from __future__ import annotations

import contextlib
import os
import time
import uuid
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import xarray as xr

from fixedtime.batch.ahead import worker_env
from fixedtime.batch.simulate import chunk_metrics, derived_trials, trials_dataset
from fixedtime.batch.store import WAIT_S, wait_for_layout, write_chunk_files
from fixedtime.batch.trials import MonteCarloArgs, check_config, load_plugins_once, prepare_trial
from fixedtime.runner import interruptible
from fixedtime.scenarios.registry import resolve
from fixedtime.sim import programs
from fixedtime.sim.loop import SimConfig

# ----------------------------------------------------------------------------- the task


@dataclass(frozen=True)
class ChunkTask:
    """One Dask task: trials ``start .. stop - 1``."""

    args: MonteCarloArgs
    index: int
    start: int
    stop: int
    config: SimConfig  # every trial must have exactly this time grid
    plugins: tuple[str, ...] = ()
    # DIR when the worker shares the driver's files (this process, a LocalCluster): the
    # worker then writes and fsyncs its chunk itself and returns only the exit statuses
    out_dir: str | None = None


@dataclass(frozen=True)
class ChunkResult:
    index: int
    dataset: xr.Dataset  # dims trial (global indices), time, components; statuses alone
    metrics: pd.DataFrame  # wide, one row per trial
    wall_time_s: float
    written: bool = False  # the chunk's arrays and metrics are on disk already
    stages: Mapping[str, float] = field(default_factory=dict)  # wall s: prepare, simulate, ...
    exported: int = 0  # programs the chunk traced and exported (0: loaded, or held)


def pin_to_core(core: int) -> int:
    """Pin every thread of this process (and so the threads it creates later) to ``core``.

    XLA's CPU runtime keeps a second thread busy (measured: 1.75 CPU-seconds per second of
    a single batched simulation, and the same batch 9 % faster pinned to one core), so two
    unpinned workers on two cores contend for both."""
    for tid in os.listdir("/proc/self/task"):
        with contextlib.suppress(OSError):
            os.sched_setaffinity(int(tid), {core})
    return core


def pin_local_workers(client: Any) -> None:
    """One core per LocalCluster worker (ours alone on this machine); skipped where
    affinity cannot be set or there are more workers than cores."""
    if not hasattr(os, "sched_setaffinity") or not os.path.isdir("/proc/self/task"):
        return
    cores = sorted(os.sched_getaffinity(0))
    addrs = sorted(client.scheduler_info()["workers"])
    if len(addrs) > len(cores):
        return
    for addr, core in zip(addrs, cores, strict=False):
        client.run(pin_to_core, core, workers=[addr])


def run_chunk(task: ChunkTask) -> ChunkResult:
    """Prepare, simulate and measure trials ``task.start .. task.stop - 1`` (a Dask task);
    the wall time of each stage goes to the manifest (``stages_s``)."""
    t0 = time.perf_counter()
    stages: dict[str, float] = {}

    def lap(name: str) -> None:
        stages[name] = round(time.perf_counter() - t0 - sum(stages.values()), 3)

    load_plugins_once(task.plugins)
    exported = len(programs.EXPORTED)
    a = task.args
    exps, samples, values_all = [], [], []
    for i in range(task.start, task.stop):
        scenario, values, exp, sample = prepare_trial(
            a.scenario, a.controller, a.overrides, a.seed, i, a.grid, a.model
        )
        check_config(exp.config, task.config, i, a.scenario)
        exps.append(exp)
        samples.append(sample)
        values_all.append(values)
    lap("prepare")
    trials = list(range(task.start, task.stop))
    ds = trials_dataset(exps, samples, trials, a.batch)
    lap("simulate")
    ds = derived_trials(scenario, ds, values_all, a.batch)
    lap("derive")
    nominal = resolve(scenario, a.controller, a.overrides)
    metrics = chunk_metrics(scenario, ds, nominal)
    lap("metrics")
    exported = len(programs.EXPORTED) - exported
    if task.out_dir is None:
        wall = time.perf_counter() - t0
        return ChunkResult(task.index, ds, metrics, wall, stages=stages, exported=exported)
    if not wait_for_layout(Path(task.out_dir)):
        raise TimeoutError(f"the store of {task.out_dir} was not laid out within {WAIT_S} s")
    write_chunk_files(Path(task.out_dir), ds, metrics, a, task.index)
    lap("write")
    statuses = ds[["exit_status", "stop_time"]]
    wall = time.perf_counter() - t0
    return ChunkResult(task.index, statuses, metrics, wall, True, stages, exported)


# ----------------------------------------------------------------------------- executors


Outcome = tuple[ChunkTask, ChunkResult | None, BaseException | None]
Executor = Callable[[Sequence[ChunkTask]], Iterator[Outcome]]


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored meanwhile (in the main thread; elsewhere nothing changes)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


# A LocalCluster worker runs on one core (pin_local_workers): the worker's statistical
# profiler and frequent monitors preempt the simulation there (measured, UVMS at 64 lanes:
# 2.44 -> 2.09-2.17 us a trial-step without them)
_QUIET_WORKER = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}


@contextlib.contextmanager
def open_executor(workers: int, scheduler: str | None) -> Iterator[Executor]:
    """Yields ``run(tasks)`` iterating (task, result, exception) as tasks finish:
    in-process for ``scheduler="synchronous"``, else on a Dask cluster."""
    if scheduler == "synchronous":

        def run_local(tasks: Sequence[ChunkTask]):
            for t in tasks:
                try:  # in a thread the main thread waits on, so that Ctrl-C is honoured
                    yield t, interruptible(run_chunk, t), None
                except Exception as exc:  # noqa: BLE001 - recorded as an errored chunk
                    yield t, None, exc

        yield run_local
        return

    import logging

    import dask
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        # the worker processes ignore SIGINT (they inherit the disposition): Ctrl-C on a
        # terminal reaches the whole process group, and the driver shuts them down itself
        with _sigint_ignored(), dask.config.set(_QUIET_WORKER):
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                env=worker_env(),
                dashboard_address=":0",
                silence_logs=logging.CRITICAL,
            )
    client = Client(cluster if cluster is not None else scheduler)
    if cluster is not None:
        pin_local_workers(client)
    window = 2 * max(1, len(client.nthreads()) or workers)

    def run_dask(tasks: Sequence[ChunkTask]) -> Iterator[Outcome]:
        """Submits the first ``window`` tasks now, the rest as tasks finish."""
        queue = list(tasks)
        pending: dict[Any, ChunkTask] = {}

        def submit() -> Any:
            t = queue.pop(0)
            key = f"mc-chunk-{t.index}-{uuid.uuid4().hex[:8]}"
            fut = client.submit(run_chunk, t, pure=False, key=key)
            pending[fut] = t
            return fut

        ac = as_completed([submit() for _ in range(min(window, len(queue)))])

        def outcomes() -> Iterator[Outcome]:
            for fut in ac:
                t = pending.pop(fut)
                try:
                    yield t, fut.result(), None
                except Exception as exc:  # noqa: BLE001 - recorded as an errored chunk
                    yield t, None, exc
                fut.release()
                if queue:
                    ac.add(submit())

        return outcomes()

    try:
        yield run_dask
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
