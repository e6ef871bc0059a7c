"""Performance metrics of simulated responses, as the papers define them.

Every metric reduces the time axis and keeps every other axis (trials, components):

* a plain NumPy call ``metric(values, t)`` takes ``values`` with time on axis 0 (the
  component axis, where one is needed, is the last axis);
* an ``xarray.DataArray`` call ``metric(da)`` takes the time from ``da[dim]`` (``dim="time"``)
  and returns a DataArray with the remaining dims and coords (``trial``, components).

Integrals are trapezoidal on the samples as given (non-uniform grids are fine). An optional
window ``[t_start, t_end]`` is cut out exactly: the signal is linearly interpolated at the
window edges, which are inserted as samples, so windows need not fall on the sample grid
and adjacent windows add up. NaNs (a diverged run) propagate: a metric is never made up.

Sources of the definitions (see ``docs/assumptions.md (metrics)``):

* IAE, ITAE, energy: space manipulator Tables 4-6 (``IAE = int_0^t |e_1i| ds``,
  ``ITAE = int_0^t s |e_1i| ds``, ``EC = int_0^t u_i^2 ds``, per joint); UVMS Table 3
  (IAE in m s and ITAE in m s^2, per axis x, y, z, over 20 s).
* Windowed mean square error: quadrotor eq. 30-31 (Tables 1, 3, 4):
  ``|e_p|_avg = (1/(t2-t1)) int_t1^t2 (|e_x|^2 + |e_y|^2 + |e_z|^2) dt`` in m^2 and
  ``|e_psi|_avg = (1/(t2-t1)) int_t1^t2 |e_psi|^2 dt`` in deg^2, windows 5-10 s (before the
  actuator failure at 10 s) and 10-20 s (after it).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from typing import Literal

import numpy as np
import pandas as pd
import xarray as xr
from numpy.typing import ArrayLike, NDArray

Signal = ArrayLike | xr.DataArray
Result = NDArray[np.float64] | np.float64 | xr.DataArray
Window = tuple[float | None, float | None]
Kernel = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]

__all__ = [
    "iae",
    "itae",
    "ise",
    "energy",
    "windowed_mean_square",
    "settling_time",
    "overshoot",
    "peak_abs",
    "total_variation",
    "fraction_at_limit",
    "sign_changes_per_second",
    "component_dim",
    "metrics_table",
]


# ----------------------------------------------------------------------------- numerics
def _check_time(t: NDArray[np.float64]) -> None:
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"time must be 1-D with at least 2 samples, got shape {t.shape}")
    if not np.all(np.diff(t) > 0):
        raise ValueError("time must be strictly increasing")


def _interp(t: NDArray[np.float64], y: NDArray[np.float64], x: float) -> NDArray[np.float64]:
    """Linear interpolation of y (time on axis 0) at one instant x; exact at samples."""
    k = int(np.clip(np.searchsorted(t, x, side="right") - 1, 0, t.size - 2))
    if x == t[k]:
        return y[k]
    if x == t[k + 1]:
        return y[k + 1]
    frac = (x - t[k]) / (t[k + 1] - t[k])
    return y[k] + frac * (y[k + 1] - y[k])


def _window(
    t: NDArray[np.float64], y: NDArray[np.float64], t_start: float | None, t_end: float | None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Samples of (t, y) on [t_start, t_end], with interpolated samples at both edges."""
    _check_time(t)
    if y.shape[:1] != t.shape:
        raise ValueError(f"values have {y.shape[:1]} samples on axis 0, time has {t.size}")
    if t_start is None and t_end is None:
        return t, y
    lo = float(t[0]) if t_start is None else float(t_start)
    hi = float(t[-1]) if t_end is None else float(t_end)
    tol = 1e-9 * max(1.0, float(t[-1] - t[0]))
    if lo < t[0] - tol or hi > t[-1] + tol:
        raise ValueError(f"window [{lo}, {hi}] exceeds the record [{t[0]}, {t[-1]}]")
    lo, hi = max(lo, float(t[0])), min(hi, float(t[-1]))
    if not lo < hi:
        raise ValueError(f"empty window [{lo}, {hi}]")
    inner = (t > lo) & (t < hi)
    tw = np.concatenate([[lo], t[inner], [hi]])
    yw = np.concatenate([_interp(t, y, lo)[None], y[inner], _interp(t, y, hi)[None]])
    return tw, yw


def _trapz(t: NDArray[np.float64], f: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.trapezoid(f, t, axis=0)


# ----------------------------------------------------------------------- array plumbing
def component_dim(da: xr.DataArray, time_dim: str = "time", trial_dim: str = "trial") -> str | None:
    """The component dim of a variable: ``<name>_component`` if present, else the last dim
    that is neither time nor trial; None for a scalar-per-time signal."""
    if da.name is not None and f"{da.name}_component" in da.dims:
        return f"{da.name}_component"
    rest = [d for d in da.dims if d not in (time_dim, trial_dim)]
    return str(rest[-1]) if rest else None


def _apply(
    kernel: Kernel,
    x: Signal,
    t: ArrayLike | None,
    dim: str,
    t_start: float | None,
    t_end: float | None,
    *,
    reduce_component: bool = False,
    comp: str | None = None,
) -> Result:
    """Window x, run kernel(t, values) on time axis 0, and rewrap xarray input.

    With ``reduce_component`` the component axis (last for NumPy, ``comp`` or the detected
    component dim for xarray) is moved last and consumed by the kernel too.
    """
    if isinstance(x, xr.DataArray):
        if t is not None:
            raise TypeError("pass t only with NumPy input; a DataArray carries its time")
        order: list[str] = [dim]
        cdim = None
        if reduce_component:
            cdim = comp if comp is not None else component_dim(x, dim)
        rest = [str(d) for d in x.dims if d not in (dim, cdim)]
        order += rest + ([cdim] if cdim is not None else [])
        # NumPy's transpose and the coordinates' variables: xarray's own transpose and
        # coordinate DataArrays were most of a call on one trial (reports call it ~5000
        # times over the claims distribution)
        values = np.asarray(x.values, dtype=float).transpose([x.dims.index(d) for d in order])
        if reduce_component and cdim is None:
            values = values[..., None]
        t_dim = np.asarray(x.coords.variables[dim].values, dtype=float)
        tw, yw = _window(t_dim, values, t_start, t_end)
        out = kernel(tw, yw)
        gone = {dim, cdim}
        coords = {k: c for k, c in x.coords.variables.items() if not gone.intersection(c.dims)}
        return xr.DataArray(out, dims=rest, coords=coords, name=x.name)
    if t is None:
        raise TypeError("NumPy input needs the sample times t")
    values = np.asarray(x, dtype=float)
    if reduce_component and values.ndim == 1:
        values = values[:, None]
    tw, yw = _window(np.asarray(t, dtype=float), values, t_start, t_end)
    out = np.asarray(kernel(tw, yw), dtype=float)
    return out[()] if out.ndim == 0 else out


# ---------------------------------------------------------------------- integral metrics
def iae(
    e: Signal,
    t: ArrayLike | None = None,
    *,
    t_start: float | None = None,
    t_end: float | None = None,
    dim: str = "time",
) -> Result:
    """Integral of the absolute error, int |e| dt, per component.

    Space manipulator Table 4 (IAE = int_0^t |e_1i| ds); UVMS Table 3 (m s).
    """
    return _apply(lambda tw, y: _trapz(tw, np.abs(y)), e, t, dim, t_start, t_end)


def itae(
    e: Signal,
    t: ArrayLike | None = None,
    *,
    t_start: float | None = None,
    t_end: float | None = None,
    time_origin: Literal["absolute", "window"] = "absolute",
    dim: str = "time",
) -> Result:
    """Integral of time-weighted absolute error, int t |e| dt, per component.

    ``time_origin="absolute"`` weights by the record's own time coordinate (space
    manipulator Table 5: ITAE = int_0^t s |e_1i| ds; UVMS Table 3, m s^2);
    ``"window"`` weights by (t - t_start), i.e. time since the window opened.
    """
    if time_origin not in ("absolute", "window"):
        raise ValueError(f"time_origin must be 'absolute' or 'window', got {time_origin!r}")

    def kernel(tw: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
        w = tw - tw[0] if time_origin == "window" else tw
        return _trapz(tw, w.reshape((-1,) + (1,) * (y.ndim - 1)) * np.abs(y))

    return _apply(kernel, e, t, dim, t_start, t_end)


def ise(
    e: Signal,
    t: ArrayLike | None = None,
    *,
    t_start: float | None = None,
    t_end: float | None = None,
    dim: str = "time",
) -> Result:
    """Integral of the squared error, int e^2 dt, per component."""
    return _apply(lambda tw, y: _trapz(tw, y**2), e, t, dim, t_start, t_end)


def energy(
    u: Signal,
    t: ArrayLike | None = None,
    *,
    t_start: float | None = None,
    t_end: float | None = None,
    dim: str = "time",
) -> Result:
    """Control energy int u^2 dt, per component (space manipulator Table 6: EC_ui)."""
    return _apply(lambda tw, y: _trapz(tw, y**2), u, t, dim, t_start, t_end)


def windowed_mean_square(
    e: Signal,
    t: ArrayLike | None = None,
    *,
    t_start: float | None = None,
    t_end: float | None = None,
    sum_components: bool = False,
    component: str | None = None,
    dim: str = "time",
) -> Result:
    """Windowed mean square error (1/(t_end - t_start)) int e_i^2 dt, per component.

    Quadrotor eq. 30-31 (Tables 1, 3, 4), which the paper calls the "average absolute
    error" but writes, and tabulates in m^2 / deg^2, as the mean of the *squared* error.
    Its position metric |e_p|_avg sums x, y, z: pass the position error with
    ``sum_components=True`` (``component`` names the component dim of a DataArray).
    Windows there: 5-10 s (no failure) and 10-20 s (after the actuator failure at 10 s).
    """

    def kernel(tw: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
        m = _trapz(tw, y**2) / (tw[-1] - tw[0])
        return m.sum(axis=-1) if sum_components else m

    return _apply(
        kernel, e, t, dim, t_start, t_end, reduce_component=sum_components, comp=component
    )


# ---------------------------------------------------------------------- response metrics
def _settle_kernel(
    band: ArrayLike, relative: bool, min_hold: float
) -> Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]:
    """Settling time of |v| for vectors v on the last axis (length 1 for per component)."""

    def kernel(tw: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        mag = np.sqrt(np.sum(v**2, axis=-1))  # (N, ...)
        b = np.asarray(band, dtype=float) * (mag[0] if relative else 1.0)
        b = np.broadcast_to(b, mag.shape[1:])
        outside = ~(mag <= b)  # NaN counts as outside
        n = tw.size
        last = n - 1 - np.argmax(outside[::-1], axis=0)  # last sample outside the band
        ever_out = outside.any(axis=0)
        k = np.minimum(last, n - 2)
        a = np.take_along_axis(v, k[None, ..., None], axis=0)[0]
        d = np.take_along_axis(v, (k + 1)[None, ..., None], axis=0)[0] - a
        # |a + s d| = b on the segment: smallest root of |d|^2 s^2 + 2 a.d s + |a|^2 - b^2
        # (convex, positive at s=0, <= 0 at s=1), in the cancellation-free form.
        c = np.sum(a**2, axis=-1) - b**2
        p = np.sum(a * d, axis=-1)
        q = np.sum(d**2, axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            s = c / (-p + np.sqrt(np.maximum(p**2 - q * c, 0.0)))
        ts = tw[k] + np.clip(s, 0.0, 1.0) * (tw[k + 1] - tw[k]) - tw[0]
        ts = np.where(ever_out, ts, 0.0)
        ts = np.where(ever_out & (last == n - 1), np.nan, ts)
        ts = np.where(tw[-1] - (tw[0] + ts) < min_hold, np.nan, ts)
        return ts

    return kernel


def settling_time(
    x: Signal,
    t: ArrayLike | None = None,
    *,
    band: ArrayLike,
    relative: bool = False,
    norm: bool = False,
    min_hold: float = 0.0,
    t_start: float | None = None,
    t_end: float | None = None,
    component: str | None = None,
    dim: str = "time",
) -> Result:
    """Time after which |x| stays inside the band for the rest of the window, or NaN.

    Measured from the window start (``t_start``, else the first sample). The band is
    ``band`` (absolute) or ``band * |x(t_start)|`` (``relative=True``). Per component, or
    on the Euclidean norm over the component axis (``norm=True``). The exit from the band
    is located on the straight line between the last sample outside and the first inside
    (exactly, for the norm too: a quadratic in the segment parameter). NaN if the last
    sample is outside, or if it settled less than ``min_hold`` before the window end.
    """
    kernel = _settle_kernel(band, relative, min_hold)
    if norm:
        return _apply(kernel, x, t, dim, t_start, t_end, reduce_component=True, comp=component)
    return _apply(lambda tw, y: kernel(tw, y[..., None]), x, t, dim, t_start, t_end)


def overshoot(
    y: Signal,
    t: ArrayLike | None = None,
    *,
    target: ArrayLike | None = None,
    percent: bool = False,
    t_start: float | None = None,
    t_end: float | None = None,
    dim: str = "time",
) -> Result:
    """Largest excursion beyond the target, in the direction of travel, per component.

    For a step-like response from y0 = y(t_start) toward ``target`` (default: the last
    sample in the window): max(0, max_t sign(target - y0) (y - target)); as a percentage
    of the initial error |target - y0| with ``percent=True``. For an error signal use
    ``target=0``. NaN where y0 == target (no direction). Sample maximum (no refinement).
    """

    def kernel(tw: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        yf = v[-1] if target is None else np.broadcast_to(np.asarray(target, float), v.shape[1:])
        direction = np.sign(yf - v[0])
        exc = np.maximum(np.max(direction * (v - yf), axis=0), 0.0)
        exc = np.where(direction == 0, np.nan, exc)
        if percent:
            with np.errstate(invalid="ignore", divide="ignore"):
                exc = 100.0 * exc / np.abs(yf - v[0])
        return exc

    return _apply(kernel, y, t, dim, t_start, t_end)


def peak_abs(
    u: Signal,
    t: ArrayLike | None = None,
    *,
    t_start: float | None = None,
    t_end: float | None = None,
    dim: str = "time",
) -> Result:
    """Peak magnitude max_t |u|, per component (sample maximum)."""
    return _apply(lambda tw, v: np.max(np.abs(v), axis=0), u, t, dim, t_start, t_end)


def total_variation(
    u: Signal,
    t: ArrayLike | None = None,
    *,
    t_start: float | None = None,
    t_end: float | None = None,
    dim: str = "time",
) -> Result:
    """Total variation sum_k |u_{k+1} - u_k|, per component: a chattering index.

    It depends on the sample rate (a chattering input's TV grows with it; a smooth one's
    tends to int |du/dt| dt), so compare controllers only on the same output rate.
    """
    return _apply(
        lambda tw, v: np.sum(np.abs(np.diff(v, axis=0)), axis=0), u, t, dim, t_start, t_end
    )


def fraction_at_limit(
    u: Signal,
    limit: ArrayLike,
    t: ArrayLike | None = None,
    *,
    rtol: float = 1e-6,
    t_start: float | None = None,
    t_end: float | None = None,
    dim: str = "time",
) -> Result:
    """Fraction of the samples with |u| >= limit (1 - rtol), per component (``limit``
    broadcasts over the last axis): the time an actuator spends saturated, on a uniform
    grid."""
    lim = np.asarray(limit, dtype=float) * (1.0 - rtol)
    return _apply(lambda tw, v: np.mean(np.abs(v) >= lim, axis=0), u, t, dim, t_start, t_end)


def sign_changes_per_second(
    u: Signal,
    t: ArrayLike | None = None,
    *,
    t_start: float | None = None,
    t_end: float | None = None,
    dim: str = "time",
) -> Result:
    """Sign changes of u per second, per component (zero samples skipped): a chattering
    rate (sin(2 pi f t) gives 2 f)."""

    def kernel(tw: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        s = np.sign(v).reshape(v.shape[0], -1)
        n = [np.count_nonzero(np.diff(c[c != 0])) for c in s.T]
        return np.asarray(n, dtype=float).reshape(v.shape[1:]) / (tw[-1] - tw[0])

    return _apply(kernel, u, t, dim, t_start, t_end)


# --------------------------------------------------------------------------------- units
_TOKEN = re.compile(r"^([A-Za-z%°µ]+)(?:(?:\^|\*\*)([-+]?\d+(?:\.\d+)?))?$")


def _unit(units: str | None, power: int = 1, time_power: int = 0) -> str | None:
    """units**power * s**time_power as text ("N m", 2, 1 -> "N^2 m^2 s"); None if unknown."""
    if units is None:
        return None
    exps: dict[str, float] = {}
    parts = units.strip().split("/")
    for i, part in enumerate(parts):
        for tok in re.split(r"[\s*·]+", part.strip()):
            if tok in ("", "1"):
                continue
            m = _TOKEN.match(tok)
            if m is None:  # not parseable: keep the text verbatim
                head = units if power == 1 else f"({units})^{power}"
                tail = _unit("1", 1, time_power)
                return head if tail == "1" else f"{head} {tail}"
            e = float(m.group(2)) if m.group(2) else 1.0
            exps[m.group(1)] = exps.get(m.group(1), 0.0) + (-e if i > 0 else e)
    exps = {k: v * power for k, v in exps.items()}
    exps["s"] = exps.get("s", 0.0) + time_power
    text = " ".join(
        k if v == 1 else f"{k}^{int(v) if float(v).is_integer() else v}"
        for k, v in exps.items()
        if v != 0
    )
    return text or "1"


# --------------------------------------------------------------------------------- table
def _rows(res: xr.DataArray, cdim: str | None, base: dict[str, object]) -> list[dict[str, object]]:
    dims = [str(d) for d in res.dims]
    labels = [res[d].values for d in dims]
    values = np.asarray(res.values, dtype=float)
    rows = []
    for idx in np.ndindex(values.shape):
        row = dict(base)
        row.setdefault("component", None)
        for d, lab, i in zip(dims, labels, idx, strict=True):
            row["component" if d == cdim else d] = lab[i].item()
        row["value"] = float(values[idx])
        rows.append(row)
    return rows


def _names(v: str | Sequence[str] | None) -> list[str]:
    if v is None:
        return []
    return [v] if isinstance(v, str) else list(v)


def metrics_table(
    ds: xr.Dataset,
    error: str | Sequence[str] | None = "e",
    control: str | Sequence[str] | None = "u",
    *,
    band: float | None = None,
    relative_band: bool = False,
    windows: Mapping[str, Window] | Sequence[Window] | None = None,
    itae_time_origin: Literal["absolute", "window"] = "absolute",
    dim: str = "time",
) -> pd.DataFrame:
    """Tidy table of every metric: columns metric, signal, component, [trial, ...], window,
    value, unit.

    Errors get iae, itae, ise, mean_square (quadrotor eq. 31, per component), overshoot
    and overshoot_percent (target 0), and with ``band`` settling_time per component and of
    the norm (component "norm"). Controls get energy, peak_abs and total_variation.
    ``windows`` maps a label to (t_start, t_end), e.g. {"5-10 s": (5, 10), "10-20 s":
    (10, 20)}; default the whole record, labelled "all". Units derive from each variable's
    ``attrs["units"]`` (None where it is absent).
    """
    if windows is None:
        windows = {"all": (None, None)}
    elif not isinstance(windows, Mapping):
        windows = {f"[{a}, {b}]": (a, b) for a, b in windows}
    rows: list[dict[str, object]] = []
    for label, (a, b) in windows.items():
        w = {"t_start": a, "t_end": b, "dim": dim}
        for name in _names(error):
            da = ds[name]
            cdim, un = component_dim(da, dim), da.attrs.get("units")
            specs: list[tuple[str, Result, str | None]] = [
                ("iae", iae(da, **w), _unit(un, 1, 1)),
                ("itae", itae(da, time_origin=itae_time_origin, **w), _unit(un, 1, 2)),
                ("ise", ise(da, **w), _unit(un, 2, 1)),
                ("mean_square", windowed_mean_square(da, **w), _unit(un, 2, 0)),
                ("overshoot", overshoot(da, target=0.0, **w), _unit(un)),
                ("overshoot_percent", overshoot(da, target=0.0, percent=True, **w), "%"),
            ]
            if band is not None:
                st = settling_time(da, band=band, relative=relative_band, **w)
                specs.append(("settling_time", st, "s"))
            for metric, res, unit in specs:
                base = {"metric": metric, "signal": name, "window": label, "unit": unit}
                rows += _rows(res, cdim, base)  # type: ignore[arg-type]
            if band is not None and cdim is not None:
                st = settling_time(da, band=band, relative=relative_band, norm=True, **w)
                base = {"metric": "settling_time", "signal": name, "component": "norm"}
                rows += _rows(st, None, base | {"window": label, "unit": "s"})  # type: ignore[arg-type]
        for name in _names(control):
            da = ds[name]
            cdim, un = component_dim(da, dim), da.attrs.get("units")
            for metric, res, unit in [
                ("energy", energy(da, **w), _unit(un, 2, 1)),
                ("peak_abs", peak_abs(da, **w), _unit(un)),
                ("total_variation", total_variation(da, **w), _unit(un)),
            ]:
                base = {"metric": metric, "signal": name, "window": label, "unit": unit}
                rows += _rows(res, cdim, base)  # type: ignore[arg-type]
    df = pd.DataFrame(rows)
    front = ["metric", "signal", "component"]
    back = ["window", "value", "unit"]
    middle = [c for c in df.columns if c not in front + back]
    return df[front + middle + back]
