"""Monte Carlo runs and parameter sweeps of any registered scenario, chunked on Dask.

Trial ``i`` draws its overrides from ``scenario.sample(values, rng_i)`` with
``rng_i = trial_generators(seed, 1, start=i)[0]``, so it does not depend on the other
trials, on the chunking, or on how many workers ran. A chunk of trials is one Dask task:
each trial is prepared through the registry, the loops are stacked and simulated with
``vmap`` in batches of a fixed width (``batch``, padded with copies of the last trial), so
every trial is computed by the same compiled program whatever the chunk size, and one
worker compiles once. Results stream into ``DIR/trials.zarr`` (one Zarr chunk per
trial-chunk); ``DIR/manifest.json`` records the arguments, the counts and which chunks are
done. A chunk is marked done only after its arrays and metrics are on disk (fsynced), so a
run killed at any moment and started again with the same arguments ends bit-identical to
an uninterrupted one.

Files in ``DIR``: ``manifest.json``, ``trials.zarr`` (dims ``trial``, ``time`` and the
component dims of :func:`fixedtime.sim.results.to_dataset`, plus ``exit_status``,
``stop_time`` and the JSON ``sample`` per trial), ``metrics.d/chunk-NNNNNN.csv`` while
running, and at the end ``metrics.csv`` (one row per trial) and ``summary.csv``.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import math
import os
import time
import uuid
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jax
import numpy as np
import pandas as pd
import xarray as xr

from fixedtime.core.pytree import stack
from fixedtime.core.seeding import trial_generators
from fixedtime.plan import MemoryLimitError, Plan, check_memory, plan_montecarlo
from fixedtime.progress import Progress
from fixedtime.runner import RunResult, exit_summary, interruptible, scenario_metrics, versions
from fixedtime.scenarios.registry import (
    Experiment,
    Scenario,
    get_scenario,
    load_plugin,
    prepare,
    resolve,
)
from fixedtime.settings import DEFAULT_BATCH, DEFAULT_CHUNK, SettingError
from fixedtime.sim.loop import ClosedLoop, SimConfig, SimOutput, output_shapes, simulate_batch
from fixedtime.sim.results import save_netcdf, to_dataset, to_jsonable

FORMAT = "fixedtime-montecarlo/1"
BATCH = DEFAULT_BATCH  # vmap width: every trial is computed in a batch of this many lanes
ERRORED = "errored"
STORE, MANIFEST = "trials.zarr", "manifest.json"

# ----------------------------------------------------------------------------- arguments


@dataclass(frozen=True)
class MonteCarloArgs:
    """What determines the results; a DIR made with other arguments is refused."""

    scenario: str
    controller: str
    n_trials: int
    seed: int
    chunk: int
    batch: int
    overrides: Mapping[str, Any] = field(default_factory=dict)
    grid: Mapping[str, tuple] = field(default_factory=dict)  # a sweep: key -> values
    model: str = "sample"  # the draws: Scenario.sample (Monte Carlo) or .spread (claims)

    def identity(self) -> dict[str, Any]:
        ident = {
            "scenario": self.scenario,
            "controller": self.controller,
            "n_trials": self.n_trials,
            "seed": self.seed,
            "chunk": self.chunk,
            "batch": self.batch,
            "overrides": dict(self.overrides),
        }
        if self.grid:
            ident["grid"] = {k: list(v) for k, v in self.grid.items()}
        if self.model != "sample":
            ident["model"] = self.model
        return to_jsonable(ident)

    @property
    def n_chunks(self) -> int:
        return math.ceil(self.n_trials / self.chunk)

    def bounds(self, index: int) -> tuple[int, int]:
        return index * self.chunk, min((index + 1) * self.chunk, self.n_trials)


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


# ----------------------------------------------------------------------------- one trial


def grid_size(grid: Mapping[str, Sequence[Any]]) -> int:
    return math.prod(len(v) for v in grid.values()) if grid else 0


def grid_point(grid: Mapping[str, Sequence[Any]], trial: int) -> dict[str, Any]:
    """The ``trial``-th point of the Cartesian product of ``grid`` (last key fastest)."""
    out: dict[str, Any] = {}
    for key in reversed(list(grid)):
        values = list(grid[key])
        trial, j = divmod(trial, len(values))
        out[key] = values[j]
    return {k: out[k] for k in grid}


def trial_sample(
    scenario: Scenario,
    values: Mapping[str, Any],
    seed: int,
    trial: int,
    grid: Mapping[str, Sequence[Any]] | None = None,
    model: str = "sample",
) -> dict:
    """Trial ``trial``'s overrides: the grid point of a sweep (deterministic: the
    scenario's sampler is not drawn), else the draw of the scenario's ``model`` sampler
    (``sample``: the Monte Carlo model; ``spread``: the claims distribution); empty
    without one."""
    if grid:
        return grid_point(grid, trial)
    sampler = sampler_of(scenario, model)
    if sampler is None:
        return {}
    rng = trial_generators(seed, 1, start=trial)[0]
    return dict(sampler(values, rng))


MODELS = ("sample", "spread")


def sampler_of(scenario: Scenario, model: str) -> Any:
    if model not in MODELS:
        raise SettingError(f"model must be one of {MODELS}, got {model!r}")
    return scenario.sample if model == "sample" else scenario.spread


def prepare_trial(
    scenario_id: str,
    controller: str,
    overrides: Mapping[str, Any],
    seed: int,
    trial: int,
    grid: Mapping[str, Sequence[Any]] | None = None,
    model: str = "sample",
) -> tuple[Scenario, dict[str, Any], Experiment, dict[str, Any]]:
    """(scenario, resolved values, experiment, sample) of one trial. A key the user set
    (``overrides``) is held fixed: the sampler's draw of it is dropped."""
    scenario = get_scenario(scenario_id)
    nominal = resolve(scenario, controller, overrides)
    sample = trial_sample(scenario, nominal, seed, trial, grid, model)
    if not grid:
        sample = {k: v for k, v in sample.items() if k not in overrides}
    _, _, values, exp = prepare(scenario_id, controller, {**dict(overrides), **sample})
    return scenario, values, exp, sample


def check_config(config: SimConfig, reference: SimConfig, trial: int, scenario_id: str) -> None:
    """Refuse a trial whose time grid differs: vmap needs one SimConfig for a batch."""
    if config != reference:
        raise SettingError(
            f"the sampler of {scenario_id} changed the simulation config of trial {trial} "
            f"({config} instead of {reference}); Monte Carlo trials must share one SimConfig "
            "(t_final, dt, output_dt, events): sample physical parameters, not the time grid"
        )


def lanes(items: Sequence[Any], start: int, batch: int) -> tuple[list, int]:
    """``items[start : start + batch]`` padded to ``batch`` with copies of its last item,
    and how many are real: every batch is computed by the same ``batch``-lane program."""
    part = list(items[start : start + batch])
    return part + [part[-1]] * (batch - len(part)), len(part)


def simulate_lanes(
    loops: Sequence[ClosedLoop], x0s: Sequence[np.ndarray], config: SimConfig, batch: int
) -> SimOutput:
    """Simulate trials in vmap batches of exactly ``batch`` lanes (the last one padded with
    copies of its last trial), so a trial's numbers do not depend on its neighbours."""
    parts = []
    for a in range(0, len(loops), batch):
        lp, n = lanes(loops, a, batch)
        xs, _ = lanes(x0s, a, batch)
        out = simulate_batch(stack(lp), np.stack(xs), config)
        parts.append(jax.tree_util.tree_map(lambda v, n=n: np.asarray(v)[:n], out))
    signals = {k: np.concatenate([p.signals[k] for p in parts]) for k in parts[0].signals}
    return SimOutput(
        time=np.asarray(config.times()),
        signals=signals,
        status=np.concatenate([p.status for p in parts]),
        stop_time=np.concatenate([p.stop_time for p in parts]),
        final_state=(),
    )


def _drop_parameters(ds: xr.Dataset) -> xr.Dataset:
    ds.attrs.pop("parameters", None)  # per-trial: the samples are stored instead
    return ds


def trials_dataset(
    exps: Sequence[Experiment],
    samples: Sequence[Mapping[str, Any]],
    trials: Sequence[int],
    batch: int,
) -> xr.Dataset:
    """Simulate trials (one SimConfig) into a Dataset with global ``trial`` labels."""
    cfg = exps[0].config
    out = simulate_lanes([e.loop for e in exps], [e.x0 for e in exps], cfg, batch)
    ds = _drop_parameters(to_dataset(out, exps[0].loop, cfg, None, batched=True))
    ds = ds.assign_coords(trial=np.asarray(trials, dtype=np.int64))
    ds["sample"] = ("trial", np.array([json.dumps(to_jsonable(s)) for s in samples], object))
    return ds


def derived_trials(
    scenario: Scenario,
    ds: xr.Dataset,
    values: Sequence[Mapping[str, Any]],
    batch: int = BATCH,
) -> xr.Dataset:
    """The scenario's ``derive`` hook (truth beside estimates, named inputs), each trial with
    its own resolved values (sampled plant parameters differ): through ``derive_trials`` in
    groups of exactly ``batch`` trials (the last padded with copies of its last trial, as
    :func:`simulate_lanes` does), else trial by trial."""
    if scenario.derive is None:
        return ds
    if scenario.derive_trials is not None:
        parts = []
        for a in range(0, len(values), batch):
            vals, n = lanes(values, a, batch)
            idx, _ = lanes(range(len(values)), a, batch)
            sub = ds.isel(trial=slice(a, a + n) if n == batch else idx)  # a view if unpadded
            parts.append(scenario.derive_trials(sub, vals).isel(trial=slice(0, n)))
    elif len(values) == 1:
        return scenario.derive(ds, values[0])
    else:
        parts = [scenario.derive(ds.isel(trial=[j]), v) for j, v in enumerate(values)]
    # what the hook adds is stacked along ``trial`` with NumPy (an xarray concat of whole
    # per-trial datasets would copy every logged signal again)
    out = ds.copy()
    for name, first in parts[0].data_vars.items():
        if name in ds.data_vars:
            continue
        axis = first.dims.index("trial")
        data = np.concatenate([p[name].values for p in parts], axis=axis)
        coords = {c: first.coords[c] for c in first.coords if "trial" not in first.coords[c].dims}
        out[name] = xr.DataArray(data, dims=first.dims, coords=coords, attrs=first.attrs)
    return out


# ----------------------------------------------------------------------------- metrics


def _columns(tidy: pd.DataFrame) -> pd.Series:
    """``metric_signal[_component][_window] [unit]`` per row (vectorized)."""
    name = tidy["metric"].astype(str) + "_" + tidy["signal"].astype(str)
    if "component" in tidy:
        comp = tidy["component"]
        name = name.where(comp.isna(), name + "_" + comp.astype(str))
    if "window" in tidy:
        win = tidy["window"]
        name = name.where(win.isna() | win.isin(["all"]), name + "_" + win.astype(str))
    if "unit" in tidy:
        unit = tidy["unit"]
        name = name.where(unit.isna(), name + " [" + unit.astype(str) + "]")
    return name


def wide_metrics(tidy: pd.DataFrame) -> pd.DataFrame:
    """Tidy metrics (a ``trial`` column) -> one row per trial, one column per metric,
    named with units: ``iae_e_1 [rad s]``. No metrics (e.g. a horizon shorter than every
    metric window) gives the trial column alone."""
    if tidy.empty:
        return pd.DataFrame({"trial": pd.Series(dtype=np.int64)})
    tidy = tidy.assign(column=_columns(tidy))
    order = list(pd.unique(tidy["column"]))
    wide = tidy.pivot(index="trial", columns="column", values="value")[order]
    wide.columns.name = None
    return wide.reset_index()


def _flatten_sample(sample: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in sample.items():
        arr = np.asarray(value)
        if arr.ndim == 0:
            out[f"sample:{key}"] = value if arr.dtype.kind in "biuf" else str(value)
        else:
            for j, v in enumerate(arr.ravel().tolist()):
                out[f"sample:{key}_{j + 1}"] = v
    return out


def chunk_metrics(scenario: Scenario, ds: xr.Dataset, values: Mapping[str, Any]) -> pd.DataFrame:
    """Wide metrics of a chunk with exit status, stop time and the sampled values."""
    wide = wide_metrics(scenario_metrics(scenario, ds, values))
    head = pd.DataFrame(
        {
            "trial": ds["trial"].values,
            "exit_status": ds["exit_status"].values.astype(str),
            "stop_time [s]": ds["stop_time"].values,
        }
    )
    samples = pd.DataFrame(
        [_flatten_sample(json.loads(s)) for s in ds["sample"].values], index=head.index
    )
    return head.merge(wide, on="trial", how="left").join(samples)


def errored_metrics(trials: Sequence[int]) -> pd.DataFrame:
    return pd.DataFrame({"trial": list(trials), "exit_status": ERRORED, "stop_time [s]": np.nan})


def summarize(metrics: pd.DataFrame, percentiles: Sequence[float] = (5, 50, 95)) -> pd.DataFrame:
    """Per numeric column: count of finite values, mean, std (ddof 1) and percentiles, over
    the finite values (diverged and errored trials have NaN metrics and do not count)."""
    rows = []
    for col in metrics.columns:
        if col == "trial" or not pd.api.types.is_numeric_dtype(metrics[col]):
            continue
        x = metrics[col].to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        row: dict[str, Any] = {"metric": col, "count": int(x.size)}
        row["mean"] = float(np.mean(x)) if x.size else np.nan
        row["std"] = float(np.std(x, ddof=1)) if x.size > 1 else np.nan
        for p in percentiles:
            row[f"p{p:g}"] = float(np.percentile(x, p)) if x.size else np.nan
        rows.append(row)
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- the task

_LOADED_PLUGINS: set[str] = set()


def _load_plugins(paths: Sequence[str]) -> None:
    for p in paths:
        if p not in _LOADED_PLUGINS:
            load_plugin(p)
            _LOADED_PLUGINS.add(p)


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

    _load_plugins(task.plugins)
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
    if task.out_dir is None:
        return ChunkResult(task.index, ds, metrics, time.perf_counter() - t0, stages=stages)
    write_chunk_files(Path(task.out_dir), ds, metrics, a, task.index)
    lap("write")
    statuses = ds[["exit_status", "stop_time"]]
    wall = time.perf_counter() - t0
    return ChunkResult(task.index, statuses, metrics, wall, written=True, stages=stages)


# ----------------------------------------------------------------------------- durable files


def _fsync_path(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so a kill leaves either the old or the new file."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_path(path.parent)


def _fsync_chunk_files(store: Path, index: int) -> None:
    """fsync every file of trial-chunk ``index`` (key ``<var>/c/<index>/...``)."""
    for var in store.iterdir():
        root = var / "c" / str(index)
        if root.is_file():
            _fsync_path(root)
        elif root.is_dir():
            for dirpath, _, files in os.walk(root):
                for f in files:
                    _fsync_path(Path(dirpath) / f)
                _fsync_path(Path(dirpath))
    _fsync_path(store)


# ----------------------------------------------------------------------------- the store


def _template(exp: Experiment, scenario: Scenario, values: Mapping[str, Any]) -> xr.Dataset:
    """A one-trial Dataset with the shapes, coords and units of every signal (no compile:
    shapes come from ``jax.eval_shape``)."""
    shapes = output_shapes(exp.loop, exp.x0, exp.config)
    zeros = jax.tree_util.tree_map(lambda s: np.zeros((1, *s.shape), s.dtype), shapes)
    out = zeros._replace(time=np.asarray(exp.config.times()))
    ds = to_dataset(out, exp.loop, exp.config, None, batched=True)
    ds["sample"] = ("trial", np.array(["{}"], object))
    return _drop_parameters(derived_trials(scenario, ds, [values], 1))


def _objects(var: xr.Variable) -> xr.Variable:
    """Text as variable-length strings (Zarr v3 "string"; fixed-width is not in the spec)."""
    return var.astype(object) if var.dtype.kind in "US" else var


def create_store(path: Path, template: xr.Dataset, args: MonteCarloArgs, attrs: dict) -> None:
    """The full layout, written once: NaN (or "") until a chunk fills its region."""
    import dask.array as da

    n, k = args.n_trials, args.chunk
    data = {}
    for name, var in template.data_vars.items():
        shape, chunks = (n, *var.shape[1:]), (k, *var.shape[1:])
        if var.dtype.kind in "OUS":
            arr: Any = np.full(n, "", dtype=object)
            encoding_chunks = (k,)
        else:
            arr = da.full(shape, np.nan, dtype=float, chunks=chunks)
            encoding_chunks = chunks
        # uncompressed: zstd saved ~20 % of the float64 logs for twice the write time
        encoding = {"chunks": encoding_chunks, "compressors": None}
        data[name] = xr.Variable(var.dims, arr, var.attrs, encoding)
    coords = {c: _objects(template[c].variable) for c in template.coords if c != "trial"}
    ds = xr.Dataset(data, coords=coords).assign_coords(trial=np.arange(n, dtype=np.int64))
    ds.attrs.update({**template.attrs, **attrs})
    ds.to_zarr(path, mode="w", compute=False, consolidated=False)


def write_chunk(path: Path, ds: xr.Dataset, args: MonteCarloArgs, index: int) -> None:
    """Write one trial-chunk into its region and fsync it."""
    start, stop = args.bounds(index)
    ds = ds.drop_vars([v for v in ds.variables if "trial" not in ds[v].dims or v == "trial"])
    for name in ds.data_vars:
        if ds[name].dtype.kind in "US":
            ds[name] = ds[name].astype(object)
    ds.attrs = {}
    ds.to_zarr(path, region={"trial": slice(start, stop)}, mode="r+", consolidated=False)
    _fsync_chunk_files(path, index)


def write_chunk_files(
    out_dir: Path, ds: xr.Dataset, metrics: pd.DataFrame, args: MonteCarloArgs, index: int
) -> None:
    """Chunk ``index``'s arrays into the store and its metrics CSV, both fsynced."""
    write_chunk(out_dir / STORE, ds, args, index)
    write_atomic(out_dir / "metrics.d" / f"chunk-{index:06d}.csv", metrics.to_csv(index=False))


def open_trials(out_dir: str | Path) -> xr.Dataset:
    """``DIR/trials.zarr``, lazily (strings come back as NumPy ``StringDType``)."""
    return xr.open_zarr(Path(out_dir) / STORE, consolidated=False)


# ----------------------------------------------------------------------------- manifest


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def new_manifest(args: MonteCarloArgs, scenario: Scenario, config: SimConfig) -> dict:
    return {
        "format": FORMAT,
        "arguments": args.identity(),
        "scenario": args.scenario,
        "controller": args.controller,
        "seed": args.seed,
        "chunk_size": args.chunk,
        "batch_width": args.batch,
        "n_chunks": args.n_chunks,
        "overrides": to_jsonable(dict(args.overrides)),
        "sampler": _sampler_name(scenario),
        "sampler_note": None
        if scenario.sample is not None
        else "the scenario has no sampler: every trial is identical",
        "sim_config": to_jsonable(config),
        "versions": versions(),
        "created": _now(),
        "sessions": [],
        "status": "running",
        "chunks": {},
        "counts": {},
        "diverged": [],
        "errored": [],
    }


def _sampler_name(scenario: Scenario) -> str | None:
    s = scenario.sample
    return None if s is None else f"{getattr(s, '__module__', '?')}.{getattr(s, '__qualname__', s)}"


def load_manifest(out_dir: Path) -> dict | None:
    path = out_dir / MANIFEST
    return json.loads(path.read_text()) if path.exists() else None


def check_arguments(manifest: dict, args: MonteCarloArgs, out_dir: Path) -> None:
    """Refuse to mix runs: the arguments must be those the DIR was made with."""
    old, new = manifest.get("arguments", {}), args.identity()
    if manifest.get("format") != FORMAT or old != new:
        diff = {k: (old.get(k), new.get(k)) for k in new if old.get(k) != new.get(k)}
        lines = "; ".join(f"{k}: DIR has {a!r}, given {b!r}" for k, (a, b) in diff.items())
        raise SettingError(
            f"{out_dir} holds a Monte Carlo run made with other arguments ({lines or 'format'}); "
            "rerun with the same arguments to resume, or choose another --out"
        )


def update_counts(manifest: dict, n_trials: int) -> dict:
    """Recompute counts and the diverged/errored lists from the chunk records."""
    diverged, errored, completed = [], [], 0
    for key in sorted(manifest["chunks"], key=int):
        rec = manifest["chunks"][key]
        if rec["state"] == "done":
            diverged += rec["diverged"]
            completed += rec["stop"] - rec["start"] - len(rec["diverged"])
        else:
            errored += [
                {"trial": i, "chunk": int(key), "error": rec["error"]}
                for i in range(rec["start"], rec["stop"])
            ]
    pending = n_trials - completed - len(diverged) - len(errored)
    manifest["diverged"], manifest["errored"] = diverged, errored
    manifest["counts"] = {
        "requested": n_trials,
        "completed": completed,
        "diverged": len(diverged),
        "errored": len(errored),
        "pending": pending,
    }
    manifest["chunks_done"] = sorted(
        int(k) for k, r in manifest["chunks"].items() if r["state"] == "done"
    )
    manifest["status"] = "running" if pending else ("completed" if not errored else "errors")
    return manifest


def save_manifest(out_dir: Path, manifest: dict) -> None:
    write_atomic(out_dir / MANIFEST, json.dumps(to_jsonable(manifest), indent=2) + "\n")


def _diverged(ds: xr.Dataset) -> list[dict[str, Any]]:
    status = ds["exit_status"].values.astype(str)
    return [
        {"trial": int(t), "reason": str(s), "stop_time_s": float(st)}
        for t, s, st in zip(ds["trial"].values, status, ds["stop_time"].values, strict=True)
        if s != "completed"
    ]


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


def _worker_env() -> dict[str, str]:
    """One XLA device a worker (its batch is one program on its core) and no intra-op
    threads: on a pinned core XLA's Eigen pool only time-slices with itself (measured:
    2.8-3.0 -> 2.4 us a trial-step)."""
    flags = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
    user = os.environ.get("XLA_FLAGS", "")
    return {"FIXEDTIME_HOST_DEVICES": "1", "XLA_FLAGS": f"{user} {flags}".strip()}


@contextlib.contextmanager
def _executor(workers: int, scheduler: str | None) -> Iterator[Executor]:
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
                env=_worker_env(),
                dashboard_address=":0",
                silence_logs=logging.CRITICAL,
            )
    client = Client(cluster if cluster is not None else scheduler)
    if cluster is not None:
        pin_local_workers(client)
    window = 2 * max(1, len(client.nthreads()) or workers)

    def run_dask(tasks: Sequence[ChunkTask]):
        queue = list(tasks)
        pending: dict[Any, ChunkTask] = {}

        def submit() -> Any:
            t = queue.pop(0)
            key = f"mc-chunk-{t.index}-{uuid.uuid4().hex[:8]}"
            fut = client.submit(run_chunk, t, pure=False, key=key)
            pending[fut] = t
            return fut

        ac = as_completed([submit() for _ in range(min(window, len(queue)))])
        for fut in ac:
            t = pending.pop(fut)
            try:
                yield t, fut.result(), None
            except Exception as exc:  # noqa: BLE001 - recorded as an errored chunk
                yield t, None, exc
            fut.release()
            if queue:
                ac.add(submit())

    try:
        yield run_dask
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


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


def _start(out: Path, args: MonteCarloArgs) -> tuple[dict, SimConfig]:
    """Create or resume DIR: manifest and store layout up front; returns (manifest, config)."""
    scenario, _, values, nominal = prepare(args.scenario, args.controller, args.overrides)
    manifest = load_manifest(out)
    if manifest is not None:
        check_arguments(manifest, args, out)
        if not (out / STORE).exists():
            raise SettingError(f"{out / MANIFEST} exists but {out / STORE} is missing")
        return manifest, nominal.config
    _, _, exp0, _ = _trial0(args)
    if exp0 is not None:
        check_config(exp0.config, nominal.config, 0, args.scenario)
    out.mkdir(parents=True, exist_ok=True)
    attrs = {
        "scenario": args.scenario,
        "controller": args.controller,
        "seed": args.seed,
        "n_trials": args.n_trials,
        "overrides": json.dumps(to_jsonable(dict(args.overrides))),
        "manifest": MANIFEST,
    }
    create_store(out / STORE, _template(nominal, scenario, values), args, attrs)
    manifest = update_counts(new_manifest(args, scenario, nominal.config), args.n_trials)
    save_manifest(out, manifest)
    return manifest, nominal.config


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


def monte_carlo_args(
    scenario_id: str,
    n_trials: int,
    *,
    controller: str | None = None,
    seed: int = 0,
    chunk: int = DEFAULT_CHUNK,
    batch: int = BATCH,
    workers: int = 2,
    overrides: Mapping[str, Any] | None = None,
    plugins: Sequence[str | Path] = (),
    grid: Mapping[str, Sequence[Any]] | None = None,
    model: str = "sample",
) -> MonteCarloArgs:
    """Validated arguments (plugins loaded, every grid value checked against its key's
    rule before anything runs)."""
    if n_trials < 1 or chunk < 1 or batch < 1 or workers < 1:
        raise SettingError("trials, chunk, batch and workers must all be >= 1")
    for p in plugins:
        _load_plugins([str(Path(p).resolve())])
    scenario = get_scenario(scenario_id)
    grid = {k: tuple(v) for k, v in (grid or {}).items()}
    if grid:
        if any(len(v) == 0 for v in grid.values()):
            raise SettingError("every swept key needs at least one value")
        if int(n_trials) != grid_size(grid):
            raise SettingError(f"a sweep has {grid_size(grid)} trials (the grid's size)")
        for key, values in grid.items():
            for value in values:
                resolve(scenario, controller or scenario.default_controller, {key: value})
    if model != "sample" and sampler_of(scenario, model) is None:
        raise SettingError(f"{scenario_id} has no {model!r} sampler")
    return MonteCarloArgs(
        scenario_id,
        controller or scenario.default_controller,
        int(n_trials),
        int(seed),
        int(chunk),
        int(batch),
        dict(overrides or {}),
        grid,
        model,
    )


def plan(
    args: MonteCarloArgs,
    out_dir: str | Path | None = None,
    workers: int = 2,
    scheduler: str | None = None,
    timed: bool = True,
) -> Plan:
    """The plan of the run from trial 0 (its draw, or the grid's first point), counting
    only the chunks ``out_dir``'s manifest does not already hold."""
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
    ``check`` refuses a run whose chunks would not fit in memory (see :func:`plan`).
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
    if check:
        try:
            check_memory(plan(args, None, workers, scheduler, timed=False))
        except MemoryLimitError:
            raise
        except ValueError:  # a trial 0 that cannot be built is left to its chunk (errored)
            pass
    out = Path(out_dir)
    manifest, config = _start(out, args)
    manifest["sessions"].append(
        {"started": _now(), "workers": workers, "scheduler": scheduler or "LocalCluster"}
    )
    save_manifest(out, manifest)
    todo = [
        i for i in range(args.n_chunks) if manifest["chunks"].get(str(i), {}).get("state") != "done"
    ]
    if max_chunks is not None:
        todo = todo[:max_chunks]
    abs_plugins = tuple(str(Path(p).resolve()) for p in plugins)
    # workers on this machine write their own chunks (the driver only keeps the manifest);
    # behind a scheduler address they may not share our files, so the driver writes
    shared = str(out.resolve()) if scheduler is None or scheduler == "synchronous" else None
    tasks = [ChunkTask(args, i, *args.bounds(i), config, abs_plugins, shared) for i in todo]
    (out / "metrics.d").mkdir(exist_ok=True)
    try:
        if todo:
            _run_tasks(out, args, manifest, tasks, workers, scheduler, progress)
        metrics, summary = _finish(out, manifest, args)
    except KeyboardInterrupt as exc:
        manifest["sessions"][-1] |= {"ended": _now(), "exit": "interrupted"}
        save_manifest(out, manifest)
        done = len(manifest["chunks_done"])
        raise MonteCarloInterrupted(out, done, args.n_chunks) from exc
    manifest["sessions"][-1] |= {"ended": _now(), "exit": manifest["status"]}
    save_manifest(out, manifest)
    return MonteCarloResult(out, manifest, metrics, summary)


def _run_tasks(
    out: Path,
    args: MonteCarloArgs,
    manifest: dict,
    tasks: Sequence[ChunkTask],
    workers: int,
    scheduler: str | None,
    progress: bool,
) -> None:
    """Run the tasks, writing each chunk and the manifest as it arrives; progress per chunk
    (stage compiling until the first chunk is in, then simulating; writing per chunk)."""
    done0 = len(manifest["chunks_done"])
    desc = f"{'sweep' if args.grid else 'montecarlo'} {args.scenario}"
    with Progress(desc, args.n_chunks, "chunk", progress, initial=done0) as bar:
        bar.stage("compiling", f"first chunk ({len(tasks)} to run)")
        with _executor(workers, scheduler) as run:
            for task, result, exc in run(tasks):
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
            from fixedtime.report.figures import plot_run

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
