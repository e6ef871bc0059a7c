"""Settling against the initial error of the UVMS paper's reduced closed loops (uvms-ftdo-ismc):
whether a phase of its theorem is fixed-time (the time bounded over all initial errors).

Both loops are integrated per channel with the fixed-step RK4 of
:func:`fixedtime.sim.integrators.integrate`, every initial error at once (one compiled
program), and timed by :func:`entry_times` on the step grid:

- :func:`ismc_sliding_settling`: FTDO-ISMC's task-space error of one channel with the
  observer converged (exact model: independent of the plant), the integral sliding surface
  of L71 and the reaching law of L91::

      e1' = e2,   s = e2 + I,   I' = beta1 sig^alpha1(e1) + beta2 sig^alpha2(e2),
      s'  = -k1 s - k2 sig^mu1(s) - k3 sig^mu2(s)

- :func:`ftdo_estimation_settling`: the FTDO's estimate errors (L81-L89, phi cancelling
  with the exact model) under a sinusoidal disturbance of derivative
  ``d'(t) = amplitude frequency cos(frequency t + phase)``::

      eps1' = -kappa1 sig^g1(eps1) - kappa2 sig^g2(eps1) + eps2
      eps2' = -kappa3 sig^(2 g1 - 1)(eps1) - kappa4 sig^(2 g2 - 1)(eps1)
              - kappa_cross sig^(g1 + g2 - 1)(eps1) - d'(t)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from fixedtime.core.functions import sig
from fixedtime.sim.integrators import integrate


def entry_times(ok: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Per column of ``ok`` (time first): the first time from which it holds for good,
    NaN where the last sample fails."""
    ok = np.asarray(ok, bool).reshape(len(t), -1)
    bad = ~ok
    after_last_bad = np.where(bad.any(0), len(t) - np.argmax(bad[::-1], axis=0), 0)
    got = after_last_bad < len(t)
    return np.where(got, np.asarray(t)[np.minimum(after_last_bad, len(t) - 1)], np.nan)


def ismc_sliding_settling(
    e1_0: Sequence[float],
    *,
    beta1: Any,
    beta2: Any,
    k1: Any,
    k2: Any,
    k3: Any,
    alpha1: Any,
    alpha2: Any,
    mu1: Any,
    mu2: Any,
    band: float,
    t_final: float = 60.0,
    dt: float = 1e-3,
) -> np.ndarray:
    """Time [s] from which |e1| <= ``band`` for good, from each e1(0) of ``e1_0`` with
    e2(0) = I(0) = 0 (so s(0) = 0: the sliding phase, Lemma 2); NaN where not settled by
    ``t_final``."""

    def f(t: Any, x: Any) -> Any:
        e1, e2, integral = x
        s = e2 + integral
        rate = beta1 * sig(e1, alpha1) + beta2 * sig(e2, alpha2)
        sd = -k1 * s - k2 * sig(s, mu1) - k3 * sig(s, mu2)
        return (e2, sd - rate, rate)

    x0 = jnp.asarray(e1_0, float)
    z = jnp.zeros_like(x0)
    ts, xs = jax.jit(lambda x: integrate(f, x, 0.0, dt, int(round(t_final / dt))))((x0, z, z))
    return entry_times(np.abs(np.asarray(xs[0])) <= band, np.asarray(ts))


def ftdo_estimation_settling(
    eps0: Sequence[float],
    *,
    kappa1: Any,
    kappa2: Any,
    kappa3: Any,
    kappa4: Any,
    kappa_cross: Any,
    gamma1: Any,
    gamma2: Any,
    amplitude: Any,
    frequency: Any,
    phase: Any,
    band: float,
    t_final: float = 5.0,
    dt: float = 1e-4,
) -> np.ndarray:
    """Time [s] from which |eps2| = |z2 - d| <= ``band`` for good, from eps1(0) = 0 and
    eps2(0) = -eps0 for each entry of ``eps0``; NaN where not settled by ``t_final``.
    ``dt`` small (0.1 ms): the sig^(2 g1 - 1) term is stiff at large errors."""

    def f(t: Any, x: Any) -> Any:
        e1, e2 = x
        d_dot = amplitude * frequency * jnp.cos(frequency * t + phase)
        r1 = -kappa1 * sig(e1, gamma1) - kappa2 * sig(e1, gamma2) + e2
        r2 = (
            -kappa3 * sig(e1, 2 * gamma1 - 1)
            - kappa4 * sig(e1, 2 * gamma2 - 1)
            - kappa_cross * sig(e1, gamma1 + gamma2 - 1)
        )
        return (r1, r2 - d_dot)

    x0 = jnp.asarray(eps0, float)
    n = int(round(t_final / dt))
    ts, xs = jax.jit(lambda x: integrate(f, x, 0.0, dt, n))((jnp.zeros_like(x0), -x0))
    return entry_times(np.abs(np.asarray(xs[1])) <= band, np.asarray(ts))
