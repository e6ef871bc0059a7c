"""Measures of the formation paper's runs (pure functions of arrays; no scenario imports).

The paper (Zhang, Ye, Liu, Sun 2017) claims practical finite-time convergence; its
simulation claims are tolerances reached "within" a time, so the measure that decides them
is the last time a signal is above its tolerance.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["delay_margins", "last_exceedance", "max_after", "residual_set_stats"]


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


def delay_margins(k_ij: ArrayLike, k_j1: ArrayLike, t_dot: float = 0.1) -> dict[str, float]:
    """The gain condition of Theorems 2-3, 4 l (lambda_min(K3 k_ij) - l)(1 - T') >
    lambda_max(K3 k_j1)^2, at its best l = lambda_min / 2 and K3 = I (it scales as K3^2),
    for the diagonal gains ``k_ij``, ``k_j1`` (6: attitude, then translation) and the delay
    rate bound ``t_dot`` = T': the margin lambda_min^2 (1 - T') - lambda_max^2 over the
    whole 6 x 6 matrices and per 3 x 3 block; negative means the condition fails."""
    kij, kj1 = np.asarray(k_ij, dtype=np.float64), np.asarray(k_j1, dtype=np.float64)

    def margin(a: np.ndarray, b: np.ndarray) -> float:
        return float(a.min() ** 2 * (1 - t_dot) - b.max() ** 2)

    return {
        "whole matrices": margin(kij, kj1),
        "attitude block": margin(kij[:3], kj1[:3]),
        "translation block": margin(kij[3:], kj1[3:]),
    }


def residual_set_stats(
    t: ArrayLike,
    S_norm: ArrayLike,
    delta: ArrayLike,
    eta_bound: ArrayLike,
    eta: ArrayLike,
    t_start: float,
) -> dict[str, np.ndarray]:
    """Theorem 3's residual sets against a run over ``t >= t_start``, per follower: the
    median and least Delta_i (eq. 68), the largest ||S_i||, the share of samples with
    ||S_i|| <= Delta_i, the share with Delta_i infinite (the set vacuous), the median of the
    configuration bound of eq. 81 (least over components) and the largest |eta_i^k|.
    ``S_norm``, ``delta``: (follower, time); ``eta_bound``, ``eta``: (follower, time, 6)."""
    late = np.asarray(t, dtype=np.float64) >= t_start
    S, d = np.asarray(S_norm)[:, late], np.asarray(delta)[:, late]
    return {
        "median_delta": np.median(d, axis=-1),
        "min_delta": d.min(axis=-1),
        "max_S": S.max(axis=-1),
        "share_inside": np.mean(S <= d, axis=-1),
        "share_infinite": np.mean(~np.isfinite(d), axis=-1),
        "median_eta_bound": np.median(np.asarray(eta_bound)[:, late].min(-1), axis=-1),
        "max_eta": np.abs(np.asarray(eta)[:, late]).max(axis=(1, 2)),
    }
