"""A set of trials simulated, derived and measured (no files; the chunk task's work).

The loops of the trials are stacked and simulated with ``vmap`` in batches of a fixed
width (``batch``, padded with copies of the last trial), so every trial is computed by
the same compiled program whatever the chunk size, and one worker compiles once. The
scenario's ``derive`` hook runs per trial with that trial's resolved values, padded the
same way; the chunk's metrics are one row per trial with its exit status, stop time and
sampled values.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

import jax
import numpy as np
import pandas as pd
import xarray as xr

from fixedtime.analysis.trials import wide_metrics
from fixedtime.batch.trials import BATCH, lanes
from fixedtime.core.pytree import stack
from fixedtime.runner import scenario_metrics
from fixedtime.scenarios.registry import Experiment, Scenario
from fixedtime.sim.loop import ClosedLoop, SimConfig, SimOutput, simulate_batch
from fixedtime.sim.results import to_dataset, to_jsonable


def stacked_lanes(
    loops: Sequence[ClosedLoop], x0s: Sequence[np.ndarray], start: int, batch: int
) -> tuple[ClosedLoop, np.ndarray, int]:
    """The ``batch`` lanes from ``start`` (padded, see :func:`~fixedtime.batch.trials.lanes`)
    as one stacked loop and an (batch, n_states) array, and how many lanes are real."""
    lp, n = lanes(loops, start, batch)
    xs, _ = lanes(x0s, start, batch)
    return stack(lp), np.stack(xs), n


def simulate_lanes(
    loops: Sequence[ClosedLoop], x0s: Sequence[np.ndarray], config: SimConfig, batch: int
) -> SimOutput:
    """Simulate trials in vmap batches of exactly ``batch`` lanes (the last one padded with
    copies of its last trial), so a trial's numbers do not depend on its neighbours; each
    batch one program on one device, as in a LocalCluster worker (which has one), so that
    a store, its replay and a synchronous run agree bit for bit."""
    parts = []
    for a in range(0, len(loops), batch):
        lp, xs, n = stacked_lanes(loops, x0s, a, batch)
        out = simulate_batch(lp, xs, config)
        parts.append(jax.tree_util.tree_map(lambda v, n=n: np.asarray(v)[:n], out))
    signals = {k: np.concatenate([p.signals[k] for p in parts]) for k in parts[0].signals}
    return SimOutput(
        time=np.asarray(config.times()),
        signals=signals,
        status=np.concatenate([p.status for p in parts]),
        stop_time=np.concatenate([p.stop_time for p in parts]),
        final_state=(),
    )


def drop_parameters(ds: xr.Dataset) -> xr.Dataset:
    """``ds`` without its ``parameters`` attribute (per trial, the samples hold them)."""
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
    ds = drop_parameters(to_dataset(out, exps[0].loop, cfg, None, batched=True))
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
