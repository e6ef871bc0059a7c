"""Measures of the formation paper's runs (pure functions of arrays; no scenario imports).

The paper (Zhang, Ye, Liu, Sun 2017) claims practical finite-time convergence; its
simulation claims are tolerances reached "within" a time, so the measure that decides them
is the last time a signal is above its tolerance.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["last_exceedance", "max_after"]


def last_exceedance(t: ArrayLike, x: ArrayLike, tol: float) -> float:
    """The last sample time at which ``x > tol`` (``t[0]`` if never; NaN if ``x`` has
    NaN, a run that stopped). ``x`` has time on its last axis; any other axes are reduced
    by max first."""
    t = np.asarray(t, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    if x.ndim > 1:
        x = x.reshape(-1, x.shape[-1]).max(axis=0)
    if np.isnan(x).any():
        return float("nan")
    above = np.flatnonzero(x > tol)
    return float(t[above[-1]]) if above.size else float(t[0])


def max_after(t: ArrayLike, x: ArrayLike, t_start: float) -> float:
    """max of ``x`` over samples with ``t >= t_start`` (time on the last axis)."""
    t = np.asarray(t, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    return float(np.max(x[..., t >= t_start - 1e-9]))
