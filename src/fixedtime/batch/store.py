"""The files of a Monte Carlo run: the Zarr store of its trials, its manifest, atomic writes.

Results stream into ``DIR/trials.zarr`` (one Zarr chunk per trial-chunk);
``DIR/manifest.json`` records the arguments, the counts and which chunks are done. A chunk
is marked done only after its arrays and metrics are on disk (fsynced), so a run killed at
any moment and started again with the same arguments ends bit-identical to an
uninterrupted one; a DIR made with other arguments is refused.

Files in ``DIR``: ``manifest.json``, ``trials.zarr`` (dims ``trial``, ``time`` and the
component dims of :func:`fixedtime.sim.results.to_dataset`, plus ``exit_status``,
``stop_time`` and the JSON ``sample`` per trial), ``metrics.d/chunk-NNNNNN.csv`` while
running, and at the end ``metrics.csv`` (one row per trial) and ``summary.csv``.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import shutil
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from fixedtime.batch.simulate import derived_trials, drop_parameters
from fixedtime.batch.trials import MonteCarloArgs
from fixedtime.costs import zero_output
from fixedtime.runner import versions
from fixedtime.scenarios.registry import Experiment, Scenario
from fixedtime.settings import SettingError
from fixedtime.sim.loop import SimConfig
from fixedtime.sim.results import to_dataset, to_jsonable

FORMAT = "fixedtime-montecarlo/1"
STORE, MANIFEST = "trials.zarr", "manifest.json"
WAIT_S = 900.0  # a worker waits at most this long for the driver (its compile, a layout)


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


def wait_for_file(path: Path, timeout: float) -> bool:
    """Wait up to ``timeout`` s for ``path`` to exist; whether it does."""
    t0 = time.perf_counter()
    while not path.exists():
        if time.perf_counter() - t0 > timeout:
            return False
        time.sleep(0.02)
    return True


# ----------------------------------------------------------------------------- the store


def store_template(
    exp: Experiment, scenario: Scenario, values: Mapping[str, Any], batch: int
) -> xr.Dataset:
    """A one-trial Dataset with the shapes, coords and units of every signal (shapes from
    ``jax.eval_shape``). Its derive hook runs on ``batch`` padded lanes, as a chunk's does:
    the same program, which the workers then load from the persistent cache."""
    out = zero_output(exp.loop, exp.x0, exp.config, exp.config)  # the plan's trace, cached
    ds = to_dataset(out, exp.loop, exp.config, None, batched=True)
    ds["sample"] = ("trial", np.array(["{}"], object))
    return drop_parameters(derived_trials(scenario, ds, [values], batch))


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


def wait_for_layout(out_dir: Path, timeout: float = WAIT_S) -> bool:
    """A run's first chunks start before the driver has laid out a new store; the layout
    is complete once the manifest exists (written after it)."""
    return wait_for_file(out_dir / MANIFEST, timeout)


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


def utc_now() -> str:
    """The current UTC time in ISO 8601, to the second (the manifest's timestamps)."""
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
        "created": utc_now(),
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


def remove_run(out_dir: Path) -> None:
    """Delete the Monte Carlo run in ``out_dir`` (its manifest first, so that a removal cut
    short never leaves a store that claims to be complete); other files stay."""
    out = Path(out_dir)
    (out / MANIFEST).unlink(missing_ok=True)
    for name in (STORE, "metrics.d"):
        shutil.rmtree(out / name, ignore_errors=True)
    for name in ("metrics.csv", "summary.csv"):
        (out / name).unlink(missing_ok=True)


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
