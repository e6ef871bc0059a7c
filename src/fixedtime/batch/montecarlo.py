"""Monte Carlo runs and parameter sweeps of any registered scenario, chunked on Dask.

:func:`run_montecarlo` creates or resumes ``DIR`` (:mod:`fixedtime.batch.store`), runs the
chunks not yet done (:mod:`fixedtime.batch.executors`), records each in the manifest as it
arrives and, once every chunk has run, assembles ``metrics.csv`` and ``summary.csv``;
:func:`run_sweep` is the same over a grid; :func:`replay_trial` computes one trial alone
by the same program, equal to the store's bit for bit; :func:`estimate_cost` estimates a run
before it starts.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from fixedtime.analysis.trials import summarize
from fixedtime.batch.ahead import CompileAhead, has_worker_env
from fixedtime.batch.executors import ChunkTask, Outcome, open_executor
from fixedtime.batch.simulate import derived_trials, trials_dataset
from fixedtime.batch.store import (
    MANIFEST,
    STORE,
    check_arguments,
    create_store,
    load_manifest,
    new_manifest,
    open_trials,
    save_manifest,
    store_template,
    update_counts,
    utc_now,
    write_atomic,
    write_chunk_files,
)
from fixedtime.batch.trials import (
    BATCH,
    MonteCarloArgs,
    check_config,
    grid_size,
    monte_carlo_args,
    prepare_trial,
)
from fixedtime.costs import MemoryLimitError, Plan, check_memory, plan_montecarlo
from fixedtime.progress import Progress
from fixedtime.runner import RunResult, exit_summary, scenario_metrics, versions
from fixedtime.scenarios.registry import Experiment, Scenario, get_scenario, prepare
from fixedtime.settings import DEFAULT_CHUNK, SettingError
from fixedtime.sim.loop import SimConfig
from fixedtime.sim.results import save_netcdf, to_jsonable

ERRORED = "errored"


@dataclass(frozen=True)
class MonteCarloResult:
    out_dir: Path
    manifest: dict[str, Any]
    metrics: pd.DataFrame | None  # None until every chunk has run
    summary: pd.DataFrame | None

    @property
    def counts(self) -> dict[str, int]:
        return dict(self.manifest["counts"])

    def open(self) -> xr.Dataset:
        """The trials store (lazy)."""
        return open_trials(self.out_dir)


def errored_metrics(trials: Sequence[int]) -> pd.DataFrame:
    return pd.DataFrame({"trial": list(trials), "exit_status": ERRORED, "stop_time [s]": np.nan})


def _diverged(ds: xr.Dataset) -> list[dict[str, Any]]:
    status = ds["exit_status"].values.astype(str)
    return [
        {"trial": int(t), "reason": str(s), "stop_time_s": float(st)}
        for t, s, st in zip(ds["trial"].values, status, ds["stop_time"].values, strict=True)
        if s != "completed"
    ]


# ----------------------------------------------------------------------------- the run


def _error_text(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def _finish(out_dir: Path, manifest: dict, args: MonteCarloArgs) -> tuple[Any, Any]:
    """Assemble metrics.csv and summary.csv once every chunk has run."""
    if manifest["counts"]["pending"]:
        return None, None
    parts = []
    for index in range(args.n_chunks):
        rec = manifest["chunks"][str(index)]
        if rec["state"] == "done":
            parts.append(pd.read_csv(out_dir / "metrics.d" / f"chunk-{index:06d}.csv"))
        else:
            parts.append(errored_metrics(range(rec["start"], rec["stop"])))
    metrics = pd.concat(parts, ignore_index=True)
    summary = summarize(metrics)
    write_atomic(out_dir / "metrics.csv", metrics.to_csv(index=False))
    write_atomic(out_dir / "summary.csv", summary.to_csv(index=False))
    return metrics, summary


def _start(out: Path, args: MonteCarloArgs) -> tuple[dict, SimConfig, Callable[[], None] | None]:
    """Resume DIR, or refuse a sampler that changes trial 0's SimConfig: (manifest,
    config, create). For a new DIR the manifest is not on disk yet: ``create()`` writes the
    store's full layout, then the manifest (see :func:`wait_for_layout`)."""
    scenario, _, values, nominal = prepare(args.scenario, args.controller, args.overrides)
    manifest = load_manifest(out)
    if manifest is not None:
        check_arguments(manifest, args, out)
        if not (out / STORE).exists():
            raise SettingError(f"{out / MANIFEST} exists but {out / STORE} is missing")
        return manifest, nominal.config, None
    _, _, exp0, _ = _trial0(args)
    if exp0 is not None:
        check_config(exp0.config, nominal.config, 0, args.scenario)
    manifest = update_counts(new_manifest(args, scenario, nominal.config), args.n_trials)
    attrs = {
        "scenario": args.scenario,
        "controller": args.controller,
        "seed": args.seed,
        "n_trials": args.n_trials,
        "overrides": json.dumps(to_jsonable(dict(args.overrides))),
        "manifest": MANIFEST,
    }

    def create() -> None:
        out.mkdir(parents=True, exist_ok=True)
        template = store_template(nominal, scenario, values, args.batch)
        create_store(out / STORE, template, args, attrs)
        (out / "metrics.d").mkdir(exist_ok=True)
        save_manifest(out, manifest)

    return manifest, nominal.config, create


def _trial0(args: MonteCarloArgs) -> tuple[Any, Any, Experiment | None, Any]:
    """Trial 0 prepared (to refuse a sampler that changes the SimConfig before any work);
    a trial-0 that cannot be built is left to its chunk (counted as errored)."""
    try:
        return prepare_trial(
            args.scenario, args.controller, args.overrides, args.seed, 0, args.grid, args.model
        )
    except (SettingError, ValueError):
        return None, None, None, None


class MonteCarloInterrupted(KeyboardInterrupt):
    """Ctrl-C during a Monte Carlo run: the manifest and the chunks done are on disk."""

    def __init__(self, out_dir: Path, done: int, total: int) -> None:
        super().__init__(f"{done} of {total} chunks done in {out_dir}")
        self.out_dir, self.done, self.total = out_dir, done, total


def estimate_cost(
    args: MonteCarloArgs,
    out_dir: str | Path | None = None,
    workers: int = 2,
    scheduler: str | None = None,
    timed: bool = True,
) -> Plan:
    """The cost estimate (:class:`~fixedtime.costs.Plan`: steps, memory, disk, time) of the
    run from trial 0 (its draw, or the grid's first point), counting only the chunks
    ``out_dir``'s manifest does not already hold."""
    t0 = time.perf_counter()
    scenario, values, exp0, _ = prepare_trial(
        args.scenario, args.controller, args.overrides, args.seed, 0, args.grid, args.model
    )
    prepare_s = time.perf_counter() - t0
    pending = None
    manifest = load_manifest(Path(out_dir)) if out_dir is not None else None
    if manifest is not None and manifest.get("arguments") == args.identity():
        done = {int(i) for i in manifest.get("chunks_done", [])}
        pending = sum(
            b - a for i in range(args.n_chunks) if i not in done for a, b in [args.bounds(i)]
        )
    return plan_montecarlo(
        scenario,
        args.controller,
        values,
        exp0,
        n_trials=args.n_trials,
        chunk=args.chunk,
        batch=args.batch,
        workers=1 if scheduler == "synchronous" else workers,
        pending_trials=pending,
        prepare_s=prepare_s,
        timed=timed,
        command="sweep" if args.grid else "montecarlo",
    )


def run_montecarlo(
    scenario_id: str,
    n_trials: int,
    *,
    controller: str | None = None,
    seed: int = 0,
    chunk: int = DEFAULT_CHUNK,
    batch: int = BATCH,
    workers: int = 2,
    scheduler: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    out_dir: str | Path,
    plugins: Sequence[str | Path] = (),
    progress: bool = True,
    max_chunks: int | None = None,
    grid: Mapping[str, Sequence[Any]] | None = None,
    check: bool = True,
    model: str = "sample",
) -> MonteCarloResult:
    """Run (or resume) ``n_trials`` trials of a scenario into ``out_dir``.

    ``grid`` makes it a sweep (see :func:`run_sweep`): trial i is the i-th point of the
    Cartesian product of the grid, and ``n_trials`` must equal its size. ``model``
    ``"spread"`` draws from the scenario's claims distribution instead of its Monte Carlo
    model (the reports' claim fractions).

    ``scheduler``: None starts a ``LocalCluster`` of ``workers`` processes (one thread
    each); an address uses that cluster; ``"synchronous"`` runs in this process without
    Dask. ``max_chunks`` stops after that many chunks (an interrupted run, for tests).
    ``check`` refuses a run whose chunks would not fit in memory (see :func:`estimate_cost`).
    Ctrl-C raises :class:`MonteCarloInterrupted` once the cluster is shut down and the
    manifest (consistent: only chunks on disk are marked done) records the session.
    """
    args = monte_carlo_args(
        scenario_id,
        n_trials,
        controller=controller,
        seed=seed,
        chunk=chunk,
        batch=batch,
        workers=workers,
        overrides=overrides,
        plugins=plugins,
        grid=grid,
        model=model,
    )
    abs_plugins = tuple(str(Path(p).resolve()) for p in plugins)
    # a LocalCluster's program is compiled once, by this process on every core, from now
    # on: beside the plan, the store and the workers' start, and done before the first
    # chunk is submitted (fixedtime.batch.ahead); the program is the same for every chunk
    # (padded lanes), so chunk 0's first batch serves
    ahead = None
    if scheduler is None and has_worker_env():
        _, _, _, nominal = prepare(args.scenario, args.controller, args.overrides)
        ahead = CompileAhead(ChunkTask(args, 0, *args.bounds(0), nominal.config, abs_plugins))
    return _run(args, out_dir, workers, scheduler, abs_plugins, progress, max_chunks, check, ahead)


def _run(
    args: MonteCarloArgs,
    out_dir: str | Path,
    workers: int,
    scheduler: str | None,
    abs_plugins: tuple[str, ...],
    progress: bool,
    max_chunks: int | None,
    check: bool,
    ahead: CompileAhead | None,
) -> MonteCarloResult:
    out = Path(out_dir)
    with ThreadPoolExecutor(1, thread_name_prefix="fixedtime-plan") as pool:
        # the memory check (a trace of the trial) runs while the cluster starts
        checked = pool.submit(_check_memory, args, workers, scheduler) if check else None
        manifest, config, create = _start(out, args)
        todo = [
            i
            for i in range(args.n_chunks)
            if manifest["chunks"].get(str(i), {}).get("state") != "done"
        ]
        if max_chunks is not None:
            todo = todo[:max_chunks]
        # workers on this machine write their own chunks (the driver only keeps the
        # manifest); behind a scheduler address they may not share our files: the driver
        # writes
        shared = str(out.resolve()) if scheduler is None or scheduler == "synchronous" else None
        tasks = [ChunkTask(args, i, *args.bounds(i), config, abs_plugins, shared) for i in todo]
        with open_executor(workers, scheduler) as run:
            if checked is not None:
                checked.result()
            manifest["sessions"].append(
                {"started": utc_now(), "workers": workers, "scheduler": scheduler or "LocalCluster"}
            )
            if create is None:
                (out / "metrics.d").mkdir(exist_ok=True)
                save_manifest(out, manifest)
            if ahead is not None:  # the workers load what it compiled
                manifest["sessions"][-1]["compiled_ahead"] = ahead.finish()
            try:
                # a new DIR's store is laid out while the first chunks (submitted now)
                # prepare, trace and simulate; their workers wait for it before writing
                outcomes = run(tasks) if todo else iter(())
                if create is not None:
                    create()
                    create = None
                if todo:
                    _run_tasks(out, args, manifest, tasks, outcomes, progress)
                metrics, summary = _finish(out, manifest, args)
            except KeyboardInterrupt as exc:
                if create is None:  # DIR is on disk
                    manifest["sessions"][-1] |= {"ended": utc_now(), "exit": "interrupted"}
                    save_manifest(out, manifest)
                done = len(manifest["chunks_done"])
                raise MonteCarloInterrupted(out, done, args.n_chunks) from exc
    manifest["sessions"][-1] |= {"ended": utc_now(), "exit": manifest["status"]}
    save_manifest(out, manifest)
    return MonteCarloResult(out, manifest, metrics, summary)


def _check_memory(args: MonteCarloArgs, workers: int, scheduler: str | None) -> None:
    """Refuse a run whose chunks would not fit in memory (:func:`estimate_cost`); a trial 0 that
    cannot be built is left to its chunk (errored)."""
    try:
        check_memory(estimate_cost(args, None, workers, scheduler, timed=False))
    except MemoryLimitError:
        raise
    except ValueError:
        pass


def _run_tasks(
    out: Path,
    args: MonteCarloArgs,
    manifest: dict,
    tasks: Sequence[ChunkTask],
    outcomes: Iterator[Outcome],
    progress: bool,
) -> None:
    """Record the outcomes as they arrive, writing each chunk (unless its worker did) and
    the manifest; progress per chunk (stage compiling until the first chunk is in, then
    simulating; writing per chunk)."""
    done0 = len(manifest["chunks_done"])
    desc = f"{'sweep' if args.grid else 'montecarlo'} {args.scenario}"
    with Progress(desc, args.n_chunks, "chunk", progress, initial=done0) as bar:
        bar.stage("compiling", f"first chunk ({len(tasks)} to run)")
        for task, result, exc in outcomes:
            rec: dict[str, Any] = {"start": task.start, "stop": task.stop}
            if exc is not None:
                rec |= {"state": ERRORED, "error": _error_text(exc)}
            else:
                if not result.written:
                    bar.stage("writing", f"chunk {task.index}")
                    write_chunk_files(out, result.dataset, result.metrics, args, task.index)
                rec |= {
                    "state": "done",
                    "diverged": _diverged(result.dataset),
                    "wall_time_s": round(result.wall_time_s, 3),
                    "stages_s": dict(result.stages),
                    "exported": result.exported,
                }
            manifest["chunks"][str(task.index)] = rec
            save_manifest(out, update_counts(manifest, args.n_trials))
            bar.advance(1, stage="simulating")
        bar.stage("writing", "metrics.csv, summary.csv")


# ----------------------------------------------------------------------------- replay


def run_sweep(
    scenario_id: str, grid: Mapping[str, Sequence[Any]], **kwargs: Any
) -> MonteCarloResult:
    """A parameter sweep: one trial per point of the Cartesian product of ``grid`` (key ->
    values of scenario or ``<controller>.<key>`` keys), batched, on Dask, streamed to Zarr
    and resumable exactly like :func:`run_montecarlo`; no random draws."""
    return run_montecarlo(scenario_id, grid_size(grid), grid=grid, **kwargs)


def replay_trial(
    scenario_id: str,
    trial: int,
    *,
    controller: str | None = None,
    seed: int = 0,
    batch: int = BATCH,
    overrides: Mapping[str, Any] | None = None,
    out_dir: str | Path | None = None,
    figures: bool = False,
    grid: Mapping[str, Sequence[Any]] | None = None,
) -> RunResult:
    """Trial ``trial`` of a Monte Carlo run, alone and without Dask, computed by the same
    ``batch``-lane program (so it equals the store's trial bit for bit), written like
    ``fixedtime run`` writes: run.json, timeseries.nc, metrics.csv, metrics.json."""
    scenario = get_scenario(scenario_id)
    controller = controller or scenario.default_controller
    overrides = dict(overrides or {})
    scenario, values, exp, sample = prepare_trial(
        scenario_id, controller, overrides, seed, trial, grid
    )
    t0 = time.perf_counter()
    ds = trials_dataset([exp], [sample], [trial], batch)
    ds = derived_trials(scenario, ds, [values], batch).isel(trial=0)
    wall = time.perf_counter() - t0
    ds.attrs.update(
        {
            "scenario": scenario.id,
            "controller": controller,
            "values": json.dumps(to_jsonable(values)),
            "parameters": json.dumps(to_jsonable(exp.loop)),
            "seeds": json.dumps({"seed": seed, "trial": trial}),
        }
    )
    metrics = scenario_metrics(scenario, ds, values)
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        _write_replay(out, ds, metrics, scenario, controller, values, overrides, sample, wall)
        if figures:
            from fixedtime.analysis.plots import plot_run

            plot_run({controller: ds}, out, title=f"{scenario.id}: {controller}, trial {trial}")
    return RunResult(scenario, controller, values, ds, metrics, out, wall)


def _write_replay(
    out: Path,
    ds: xr.Dataset,
    metrics: pd.DataFrame,
    scenario: Scenario,
    controller: str,
    values: Mapping[str, Any],
    overrides: Mapping[str, Any],
    sample: Mapping[str, Any],
    wall: float,
) -> None:
    out.mkdir(parents=True, exist_ok=True)
    seeds = json.loads(ds.attrs["seeds"])
    record = {
        "scenario": scenario.id,
        "paper": scenario.paper,
        "controller": controller,
        "parameters": values,
        "overrides": dict(overrides),
        "sample": dict(sample),
        "seeds": seeds,
        "versions": versions(),
        "sim_config": json.loads(ds.attrs["sim_config"]),
        "exit": exit_summary(ds),
        "wall_time_s": wall,
    }
    save_netcdf(ds, out / "timeseries.nc")
    metrics.to_csv(out / "metrics.csv", index=False)
    (out / "metrics.json").write_text(metrics.to_json(orient="records", indent=2) + "\n")
    (out / "run.json").write_text(json.dumps(to_jsonable(record), indent=2) + "\n")
