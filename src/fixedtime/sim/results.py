"""Simulation results as ``xarray.Dataset``: named signals, units, parameters, status.

Dimensions: ``time`` (s), ``trial`` when batched, the axes a block names in its
``SignalInfo.leading`` (``follower`` for a formation, labelled 1..n), and one component
dimension per vector signal (``<name>_component``, labelled from the blocks'
``signal_info``).
Attributes hold the parameters (JSON), the seeds, the package version and git commit,
so a saved NetCDF file says how it was made.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

import fixedtime
from fixedtime.core.blocks import SignalInfo
from fixedtime.sim.loop import ClosedLoop, SimConfig, SimOutput


def to_jsonable(obj: Any) -> Any:
    """Parameters (dataclasses, tuples, arrays) as plain JSON values."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out: dict[str, Any] = {"type": type(obj).__name__}
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if callable(value) and not dataclasses.is_dataclass(value):
                out[f.name] = getattr(value, "__name__", repr(value))
            else:
                out[f.name] = to_jsonable(value)
        return out
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, (bool, str)) or obj is None:
        return obj
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    arr = np.asarray(obj)
    if arr.ndim == 0:
        v = float(arr)
        return v if math.isfinite(v) else str(v)
    return [to_jsonable(v) for v in arr.tolist()]


def git_commit() -> str:
    """The commit of the checkout the package runs from ('unknown' outside git)."""
    try:
        here = Path(fixedtime.__file__).resolve().parent
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5
        )
        commit = out.stdout.strip() or "unknown"
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
        return commit + ("-dirty" if dirty and commit != "unknown" else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def signal_infos(loop: ClosedLoop) -> dict[str, SignalInfo]:
    info: dict[str, SignalInfo] = {}
    for block in (loop.plant, loop.reference, loop.controller):
        info.update(getattr(type(block), "signal_info", {}) or {})
    if "u" in info and "u_applied" not in info:
        info["u_applied"] = dataclasses.replace(info["u"], description="input after actuator")
    return info


def to_dataset(
    out: SimOutput,
    loop: ClosedLoop,
    cfg: SimConfig,
    attrs: dict[str, Any] | None = None,
    batched: bool = False,
) -> xr.Dataset:
    """Assemble a Dataset from a (possibly batched) :class:`SimOutput`."""
    infos = signal_infos(loop)
    lead = ("trial", "time") if batched else ("time",)
    data_vars = {}
    for name, value in out.signals.items():
        arr = np.asarray(value)
        info = infos.get(name, SignalInfo())
        extra = arr.shape[len(lead) :]
        named = tuple(info.leading)[: len(extra)]  # e.g. ("follower",): labelled 1..n
        dims = list(lead)
        coords = {}
        for dim, n in zip(named, extra, strict=False):
            dims.append(dim)
            coords[dim] = list(range(1, n + 1))
        rest = extra[len(named) :]
        for i, n in enumerate(rest):
            dim = f"{name}_component" if len(rest) == 1 else f"{name}_dim{i}"
            dims.append(dim)
            labels = info.components if (len(rest) == 1 and info.components) else None
            if labels is not None and len(labels) == n:
                coords[dim] = list(labels)
            else:
                coords[dim] = [str(j + 1) for j in range(n)]
        da = xr.DataArray(arr, dims=dims, coords=coords)
        da.attrs["units"] = info.unit
        if info.description:
            da.attrs["long_name"] = info.description
        data_vars[name] = da
    ds = xr.Dataset(data_vars, coords={"time": np.asarray(out.time)})
    ds["time"].attrs["units"] = "s"
    reasons = loop.reasons()
    codes = np.atleast_1d(np.asarray(out.status))
    status = np.array([reasons[c] if c < len(reasons) else f"code {c}" for c in codes])
    stop = np.atleast_1d(np.asarray(out.stop_time))
    if batched:
        ds["exit_status"] = ("trial", status)
        ds["stop_time"] = ("trial", stop)
        ds = ds.assign_coords(trial=np.arange(len(codes)))
    else:
        ds["exit_status"] = ((), status[0])
        ds["stop_time"] = ((), stop[0])
    ds["stop_time"].attrs["units"] = "s"
    meta = {
        "fixedtime_version": fixedtime.__version__,
        "git_commit": git_commit(),
        "sim_config": json.dumps(to_jsonable(cfg)),
        "parameters": json.dumps(to_jsonable(loop)),
    }
    for k, v in (attrs or {}).items():
        meta[k] = v if isinstance(v, str) else json.dumps(to_jsonable(v))
    ds.attrs.update(meta)
    return ds


def save_netcdf(ds: xr.Dataset, path: str | Path) -> Path:
    """Write ``ds`` to NetCDF (string variables and JSON attributes survive)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ds.to_netcdf(path)
    return path
