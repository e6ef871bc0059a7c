"""What every paper's measures, perturbations and figures share: a run's time vector,
first-crossing times, ratios, windowed peaks, signals played at other times, and saving a
figure.

A measure reads a :class:`~fixedtime.report.claims.Run` (``dataset``, ``values``); a
perturbation (the building block of a check's ``breaks``) returns a
:class:`~fixedtime.report.claims.TrialRun` with some signals changed, through
:func:`~fixedtime.report.claims.perturb`. The perturbations here interpolate linearly in
time (:func:`interp_time`) and work on any signal with a ``time`` dimension.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from fixedtime.report.claims import Run, RunMap, TrialRun, perturb  # noqa: E402


# ----------------------------------------------------------------------------- figures
def save_figure(fig: plt.Figure, path: Path, dpi: int = 110) -> Path:
    """``fig`` laid out tight, written to ``path`` at ``dpi`` and closed."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


# ----------------------------------------------------------------------------- measures
def time_of(run: Run | xr.Dataset) -> np.ndarray:
    """The time vector [s] of a run (or of a dataset), as floats."""
    return np.asarray(getattr(run, "dataset", run)["time"].values, float)


def first_time(ok: np.ndarray, t: np.ndarray) -> float:
    """First time from which ``ok`` holds for good (NaN if the last sample fails)."""
    bad = np.nonzero(~np.asarray(ok, bool))[0]
    if len(bad) == 0:
        return float(t[0])
    return float(t[bad[-1] + 1]) if bad[-1] + 1 < len(t) else float("nan")


def ratio(a: float, b: float) -> float:
    """``a / b``, NaN unless ``b > 0`` (a ratio of times, errors or gains)."""
    return a / b if b > 0 else float("nan")


def abs_max(da: xr.DataArray, lo: float, hi: float) -> float:
    """max |da| over ``lo <= t <= hi`` (NaN on an empty window)."""
    w = np.abs(da.sel(time=slice(lo, hi)).values)
    return float(w.max()) if w.size else float("nan")


def inf_norm(da: xr.DataArray) -> np.ndarray:
    """max over components of |da| at each time (|da| for a scalar signal)."""
    comp = [d for d in da.dims if d != "time"]
    return np.asarray(np.abs(da).max(comp).values, float) if comp else np.abs(da.values)


# ----------------------------------------------------------------------------- perturbations
def interp_time(run: Run, var: str, source_t: np.ndarray) -> np.ndarray:
    """``var`` resampled at ``source_t`` (clamped to the run): the signal played at other
    times, in the order (time, ...)."""
    da = run.dataset[var]
    t = time_of(run)
    vals = np.asarray(da.transpose("time", ...).values, float)
    flat = vals.reshape(len(t), -1)
    out = np.stack([np.interp(source_t, t, flat[:, k]) for k in range(flat.shape[1])], axis=1)
    return out.reshape(vals.shape)


def played_at(run: Run, var: str, source_t: np.ndarray) -> xr.DataArray:
    """``var`` resampled at ``source_t`` (:func:`interp_time`) in its own dimension order
    (a batch's ``trial`` may come before ``time``)."""
    da = run.dataset[var]
    return da.transpose("time", ...).copy(data=interp_time(run, var, source_t)).transpose(*da.dims)


def stretched(run: Run, names: str | Sequence[str], factor: float) -> TrialRun:
    """``x(t / factor)`` for each signal of ``names``: the same transient, ``factor`` times
    slower."""
    names = (names,) if isinstance(names, str) else tuple(names)
    return perturb(run, **{n: played_at(run, n, time_of(run) / factor) for n in names})


def delayed(run: Run, var: str, delay: float) -> TrialRun:
    """``var(t - delay)``, held at its initial value before ``delay``."""
    return perturb(run, **{var: played_at(run, var, time_of(run) - delay)})


def windowed(run: Run, var: str, lo: float, hi: float, f: Callable) -> TrialRun:
    """``var`` with ``f`` applied to its samples at ``lo <= t <= hi``."""
    da = run.dataset[var]
    mask = ((da.time >= lo) & (da.time <= hi)).values
    vals = np.asarray(da.values, float).copy()
    vals[mask] = f(vals[mask])
    return perturb(run, **{var: vals})


def scaled(run: Run, var: str, factor: float) -> TrialRun:
    """``factor x var`` at every sample."""
    return perturb(run, **{var: np.asarray(run.dataset[var].values, float) * factor})


def offset_after(run: Run, var: str, t0: float, value: float | np.ndarray) -> TrialRun:
    """``var + value`` from ``t0`` on (``var`` with time as its first dimension; an array
    ``value`` broadcasts over the dimensions after time, e.g. one value per component)."""
    vals = np.asarray(run.dataset[var].values, float).copy()
    vals[time_of(run) >= t0] += value
    return perturb(run, **{var: vals})


def replaced(runs: RunMap, name: str, f: Callable[[Run], Run]) -> RunMap:
    """``runs`` with run ``name`` replaced by ``f(runs[name])``: a ``breaks`` of one run."""
    return {**runs, name: f(runs[name])}
