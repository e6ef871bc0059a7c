"""Run a prepared experiment and write everything it produced, as it is produced.

Order of writing in ``DIR``: ``run.json`` (status "running", parameters, seeds,
versions) before the simulation; ``timeseries.nc`` as soon as it ends; then
``metrics.json``/``metrics.csv`` and figures; ``run.json`` is rewritten with the exit
status. A diverged trial is reported loudly and everything computed is kept.

A run whose log would not fit in memory is refused before anything is written (see
:mod:`fixedtime.costs`). Ctrl-C (KeyboardInterrupt) is honoured even inside a compiled
simulation (it runs in a worker thread the main thread waits on): ``run.json`` is
rewritten with status "interrupted", the stage and the time, and the interrupt is
re-raised for the caller to exit with 130.
"""

from __future__ import annotations

import atexit
import contextlib
import datetime as _dt
import json
import os
import platform
import sys
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import jax
import numpy as np
import pandas as pd
import xarray as xr

import fixedtime
from fixedtime.analysis.metrics import metrics_table
from fixedtime.costs import check_memory, plan_run
from fixedtime.scenarios.registry import Experiment, Scenario, prepare
from fixedtime.sim.loop import simulate, simulate_batch
from fixedtime.sim.results import git_commit, save_netcdf, to_dataset, to_jsonable

T = TypeVar("T")


_ABANDONED: list[threading.Event] = []  # "finished" flags of threads left running


def _exit_if_abandoned() -> None:
    """At exit after Ctrl-C: a thread left inside XLA cannot be finalised (the C++ runtime
    aborts), so leave at once with 130 once the streams are flushed."""
    if any(not finished.is_set() for finished in _ABANDONED):
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(130)


atexit.register(_exit_if_abandoned)


def interruptible(fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """``fn(*args, **kwargs)`` in a daemon thread, so that Ctrl-C reaches the main thread
    while XLA computes (a blocking wait on a compiled program does not return to Python
    until it ends). On KeyboardInterrupt the thread is abandoned and the process, when it
    exits, exits with 130 without finalising it."""
    box: dict[str, Any] = {}
    finished = threading.Event()  # not Thread.is_alive: an interrupted join() clears it

    def target() -> None:
        try:
            box["value"] = fn(*args, **kwargs)
        except BaseException as exc:  # noqa: BLE001 - re-raised in the caller's thread
            box["error"] = exc
        finally:
            finished.set()

    threading.Thread(target=target, name="fixedtime-simulate", daemon=True).start()
    try:
        while not finished.wait(0.1):
            pass
    except KeyboardInterrupt:
        _ABANDONED.append(finished)
        raise
    if "error" in box:
        raise box["error"]
    return box["value"]


def now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


@dataclass(frozen=True)
class RunResult:
    scenario: Scenario
    controller: str
    values: dict[str, Any]
    dataset: xr.Dataset
    metrics: pd.DataFrame
    out_dir: Path | None
    wall_time_s: float


def versions() -> dict[str, str]:
    import scipy

    return {
        "fixedtime": fixedtime.__version__,
        "git_commit": git_commit(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "xarray": xr.__version__,
    }


def simulate_experiment(exp: Experiment, attrs: Mapping[str, Any] | None = None) -> xr.Dataset:
    """Simulate and assemble the Dataset (trials batched with vmap when ``exp.batched``, as
    one single-device program: the same numbers on any number of cores)."""
    if exp.batched:
        out = simulate_batch(exp.loop, exp.x0, exp.config)
    else:
        out = simulate(exp.loop, exp.x0, exp.config)
    loop = exp.loop
    if exp.batched:  # block metadata (signal info, reasons) from the first trial
        loop = jax.tree_util.tree_map(lambda a: a[0], exp.loop)
    ds = to_dataset(out, loop, exp.config, {**dict(exp.attrs), **dict(attrs or {})}, exp.batched)
    if exp.batched and exp.trial_labels:
        ds = ds.assign_coords(trial_label=("trial", list(exp.trial_labels)))
    return ds


def scenario_metrics(scenario: Scenario, ds: xr.Dataset, values: Mapping[str, Any]) -> pd.DataFrame:
    """The scenario's metrics, or IAE/ITAE/... of ``e`` and energy/peak/TV of ``u``."""
    if scenario.metrics is not None:
        return scenario.metrics(ds, values)
    return metrics_table(ds, error="e", control=[v for v in ("u", "u_applied") if v in ds])


def _write_json(path: Path, obj: Any) -> None:
    """Write atomically (a temporary file renamed), so an interrupt leaves a readable file."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(to_jsonable(obj), indent=2) + "\n")
    os.replace(tmp, path)


def _save_netcdf(ds: xr.Dataset, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    save_netcdf(ds, tmp)
    os.replace(tmp, path)


def exit_summary(ds: xr.Dataset) -> dict[str, Any]:
    status = np.atleast_1d(ds["exit_status"].values).tolist()
    stop = np.atleast_1d(ds["stop_time"].values).tolist()
    diverged = [
        {"trial": i, "reason": s, "stop_time_s": t}
        for i, (s, t) in enumerate(zip(status, stop, strict=True))
        if s != "completed"
    ]
    return {
        "status": "completed" if not diverged else "diverged",
        "trials": len(status),
        "diverged": diverged,
    }


def run(
    scenario_id: str,
    controller: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    out_dir: str | Path | None = None,
    figures: bool = True,
    check: bool = True,
    on_stage: Callable[[str], None] | None = None,
) -> RunResult:
    """Prepare (validate), simulate, and write ``run.json``, ``timeseries.nc``,
    ``metrics.json``, ``metrics.csv`` and figures into ``out_dir`` (if given).

    ``check`` refuses (SettingError) a run whose estimated memory exceeds what the machine
    has; ``on_stage(name)`` is told "compiling", "writing", "reporting" as they start."""
    scenario, controller, values, exp = prepare(scenario_id, controller, overrides)
    if check:
        check_memory(plan_run(scenario, controller, values, exp, timed=False))
    out = Path(out_dir) if out_dir is not None else None
    record = {
        "scenario": scenario.id,
        "paper": scenario.paper,
        "controller": controller,
        "parameters": values,
        "overrides": dict(overrides or {}),
        "seeds": dict(exp.attrs).get("seeds"),
        "versions": versions(),
        "sim_config": exp.config,
        "exit": {"status": "running", "started": now()},
    }
    stage = on_stage or (lambda name: None)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        _write_json(out / "run.json", record)
    t0 = time.perf_counter()
    current = "compiling and simulating"
    try:
        stage("compiling")
        attrs = {"scenario": scenario.id, "controller": controller, "values": values}
        ds = interruptible(simulate_experiment, exp, attrs)
        wall = time.perf_counter() - t0
        if scenario.derive is not None:
            ds = scenario.derive(ds, values)
        current = "writing timeseries.nc"
        stage("writing")
        if out is not None:
            _save_netcdf(ds, out / "timeseries.nc")
        current = "computing metrics"
        metrics = scenario_metrics(scenario, ds, values)
        record["exit"] = {**exit_summary(ds), "started": record["exit"]["started"], "ended": now()}
        record["wall_time_s"] = wall
        if out is not None:
            current = "writing metrics and figures"
            metrics.to_csv(out / "metrics.csv", index=False)
            (out / "metrics.json").write_text(metrics.to_json(orient="records", indent=2) + "\n")
            _write_json(out / "run.json", record)
            if figures:
                from fixedtime.analysis.plots import plot_run

                stage("reporting")
                plot_run({controller: ds}, out, title=f"{scenario.id}: {controller}")
    except KeyboardInterrupt:
        if out is not None:
            record["exit"] = {
                **dict(record["exit"]),
                "status": "interrupted",
                "interrupted": now(),
                "stage": current,
                "elapsed_s": round(time.perf_counter() - t0, 3),
            }
            _write_json(out / "run.json", record)
        raise
    return RunResult(scenario, controller, values, ds, metrics, out, wall)
