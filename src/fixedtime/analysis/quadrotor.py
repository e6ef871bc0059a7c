"""Measures of the quadrotor paper's runs (pure functions of arrays; no scenario imports).

Sec. 4.3 judges a run piecewise: from each reference step until the next (Table 4's set
points), after the actuator failure, and by how fast the FTDO output z_eta3 follows the
true total disturbance Delta_eta (Figs. 7, 10). Inputs are judged by their chattering.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from fixedtime.analysis.metrics import (
    fraction_at_limit,
    sign_changes_per_second,
    total_variation,
)

__all__ = ["input_chattering", "peak_outside_steps", "recovery_time", "step_segments"]

_EPS = 1e-9  # s: "before" a time means at least this much earlier


def step_segments(
    t: ArrayLike, steps: Sequence[float], after: float | None = None
) -> list[tuple[float, float]]:
    """``[step, last sample before the next step]`` for every reference step (those at or
    after ``after`` if given) that has a sample after it."""
    t = np.asarray(t, dtype=np.float64)
    ends = [*steps[1:], t[-1] + 1.0]
    out = []
    for a, b in zip(steps, ends, strict=True):
        last = t[t < b - _EPS]
        if after is not None and a < after:
            continue
        if last.size and last[-1] > a:
            out.append((float(a), float(last[-1])))
    return out


def peak_outside_steps(
    t: ArrayLike, x: ArrayLike, t0: float, steps: Sequence[float], skip: float
) -> float:
    """max |x| from ``t0`` on, leaving out ``skip`` s after each step at or after ``t0``
    (the step transient itself); NaN if no sample is left. Time on the first axis."""
    t = np.asarray(t, dtype=np.float64)
    keep = t >= t0
    for s in steps:
        if s >= t0:
            keep &= ~((t >= s) & (t < s + skip))
    x = np.abs(np.asarray(x, dtype=np.float64)[keep])
    return float(x.max()) if x.size else float("nan")


def recovery_time(t: ArrayLike, err: ArrayLike, band: float, t0: float, t1: float) -> float:
    """Time after ``t0`` from which ``err < band`` holds up to ``t1`` (exclusive): 0 if it
    holds throughout, NaN if it fails on the last sample before ``t1``."""
    t = np.asarray(t, dtype=np.float64)
    w = (t >= t0) & (t < t1)
    bad = np.nonzero(np.asarray(err, dtype=np.float64)[w] >= band)[0]
    if not bad.size:
        return 0.0
    if bad[-1] + 1 >= np.count_nonzero(w):
        return float("nan")
    return float(t[w][bad[-1] + 1] - t0)


def input_chattering(u: ArrayLike, t: ArrayLike, limits: Sequence[float]) -> dict[str, float]:
    """Chattering of the inputs ``u`` = [u_f, tau_1, tau_2, tau_3] (time first): total
    variation of u_f (N) and of the torques (N m, summed), the time at the thrust and the
    torque limits (%, |u| >= limit: the actuator saturates; the worst torque), torque sign
    changes per second (mean over the three channels)."""
    v, t = np.asarray(u, dtype=np.float64), np.asarray(t, dtype=np.float64)
    tv = np.asarray(total_variation(v, t))
    at = np.asarray(fraction_at_limit(v, np.asarray(limits, dtype=np.float64), t))
    sc = np.asarray(sign_changes_per_second(v[:, 1:], t))
    return {
        "TV u_f [N]": float(tv[0]),
        "TV tau [N m]": float(tv[1:].sum()),
        "u_f at limit [%]": 100 * float(at[0]),
        "tau at limit [%]": 100 * float(at[1:].max()),
        "tau sign changes [1/s]": float(sc.mean()),
    }
