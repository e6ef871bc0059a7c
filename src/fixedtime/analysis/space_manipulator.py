"""Measures of the space manipulator paper's runs (space-manipulator-dobftsmc): the lumped
uncertainty estimate's settling (Figs. 7, 13), where eq. (38) applies its "far" exponent,
and the sliding motion of eq. (42) integrated on the 7-joint vector field.

Pure functions of logged signals and gains; the report's claims read them
(:mod:`fixedtime.report.space_claims`).
"""

from __future__ import annotations

from functools import lru_cache
from types import SimpleNamespace
from typing import Any

import numpy as np
import xarray as xr

from fixedtime.analysis.metrics import settling_time
from fixedtime.bounds import lambda_exponent, sigma_exponent

F_BAND = 0.1  # ||f_true - f_hat|| band, a fraction of max ||f_true|| over t > 0.5 s
# e1(0) of the sliding-phase test of eq. (44): per joint 0.01 .. 0.8 rad, and 10 rad on one
SLIDING_STARTS = (0.01, 0.1, 0.5, 0.8)
SURFACE_KEYS = ("m1", "n1", "p1", "q1", "k_a", "k_b", "delta", "s_m", "s_n", "s_r")


def observer_times(ds: xr.Dataset) -> dict[str, Any]:
    """||f_true - f_hat|| against :data:`F_BAND` x max_{t > 0.5} ||f_true||: the settling
    time ``settle``, the first entry into the band ``first``, the intervals outside it after
    that entry ``exits``, the ``scale`` max ||f_true|| and the ``band``."""
    t = np.asarray(ds.time.values, dtype=float)
    ft, fh = np.asarray(ds.f_true.values), np.asarray(ds.f_hat.values)
    e_f = np.linalg.norm(ft - fh, axis=-1)
    f_scale = float(np.nanmax(np.linalg.norm(ft[t > 0.5], axis=-1))) if (t > 0.5).any() else 0
    band = F_BAND * f_scale
    settle = float(settling_time(e_f, t, band=band)) if band > 0 else float("nan")
    inside = e_f <= band
    first = float(t[np.argmax(inside)]) if inside.any() else float("nan")
    exits: list[tuple[float, float]] = []
    if inside.any():
        k0 = int(np.argmax(inside))
        edges = np.flatnonzero(np.diff(np.r_[0, (~inside[k0:]).astype(int), 0]))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            exits.append((float(t[k0 + a]), float(t[min(k0 + b, t.size - 1)])))
    return {"settle": settle, "first": first, "exits": exits, "scale": f_scale, "band": band}


def reaching_regimes(ds: xr.Dataset) -> dict[str, float]:
    """Eq. (38) switches its exponents on ||s||: the time with ||s|| > 1 while some
    |s_i| < 1 (the "far" exponent 1 + 2 m2/n2 applied to components below 1)
    ``time_far_small`` and its share of the run, ||s(0)||, max_i |s_i(0)| and the first
    time ||s|| < 1."""
    t = np.asarray(ds.time.values, dtype=float)
    s = np.asarray(ds.s.values, dtype=float)
    ns = np.linalg.norm(s, axis=-1)
    far_small = (ns > 1) & (np.abs(s) < 1).any(axis=-1)
    below = np.flatnonzero(ns < 1)
    dt = np.diff(t, append=t[-1])
    return {
        "share_far_small": float(np.sum(dt[far_small]) / (t[-1] - t[0])),
        "time_far_small": float(np.sum(dt[far_small])),
        "norm_s0": float(ns[0]),
        "max_abs_s0": float(np.max(np.abs(s[0]))),
        "first_below_1": float(t[below[0]]) if below.size else float("nan"),
    }


def sliding_time(g: Any, e0: np.ndarray, dt: float = 1e-3, t_max: float = 20.0) -> float:
    """Time of the sliding motion of eq. (42) on s = 0, e1' = -N(e1)(k_a sig^a(e1) +
    k_b sig^b(e1)) with the exponents switched on ||e1|| (the n-joint vector field), from
    ``e0`` to ||e1|| < 1e-6 (RK4 at ``dt``); NaN if not reached by ``t_max``. ``g``: the
    surface gains (``SurfaceGains``: m1, n1, p1, q1, k_a, k_b, s_m, s_n, s_r)."""
    pieces = {}
    for side, x in (("out", 2.0), ("in", 0.5)):  # the exponents are constant on each side
        a = 1 + 2 * float(sigma_exponent(x, g.m1, g.n1, g.p1, g.q1))
        b = 2 * float(lambda_exponent(x, g.m1, g.n1, g.p1, g.q1)) - 1
        pieces[side] = (a, b)

    def f(e: np.ndarray) -> np.ndarray:
        ne = float(np.sqrt(e @ e))
        a, b = pieces["out" if ne > 1 else "in"]
        N = 1 + 2 * g.s_m * np.arctan(g.s_n * ne ** (g.s_r if ne >= 1 else 1.0)) / np.pi
        m = np.abs(e)
        return -N * np.sign(e) * (g.k_a * m**a + g.k_b * m**b)

    e, t = np.asarray(e0, dtype=float), 0.0
    while t < t_max:
        if np.sqrt(e @ e) < 1e-6:
            return t
        k1 = f(e)
        k2 = f(e + dt / 2 * k1)
        k3 = f(e + dt / 2 * k2)
        k4 = f(e + dt * k3)
        e, t = e + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), t + dt
    return float("nan")


def worst_sliding_time(g: Any, n: int = 7) -> tuple[float, float]:
    """(largest :func:`sliding_time` over e1(0) = x (1, .., 1), x in
    :data:`SLIDING_STARTS`, and (10, 0, .., 0) rad on ``n`` joints; the ||e1(0)|| of it)."""
    return _worst_sliding(tuple(getattr(g, k) for k in SURFACE_KEYS), n)


@lru_cache(maxsize=16)
def _worst_sliding(gains: tuple, n: int) -> tuple[float, float]:
    g = SimpleNamespace(**dict(zip(SURFACE_KEYS, gains, strict=True)))
    starts = [np.full(n, x) for x in SLIDING_STARTS] + [np.r_[10.0, np.zeros(n - 1)]]
    times = [sliding_time(g, e0) for e0 in starts]
    k = int(np.nanargmax(times)) if np.isfinite(times).any() else 0
    return float(np.max(times)), float(np.linalg.norm(starts[k]))
