"""Implicit Euler step of the URED-type injections of the quadrotor TDs and FTDOs.

The tracking differentiators (eq. 15, 23) and observers (eq. 11, 19) of the quadrotor
paper are driven by an error e through ``k1 phi1(e)`` and ``k2 phi2(e)`` with

    phi1(e) = sig^(1/2)(e) + mu sig^(3/2)(e)
    phi2(e) = 1/2 sign(e) + 2 mu e + 3/2 mu^2 sig^2(e)

Explicit Euler of these laws chatters with an amplitude set by the sample time (and at
200 Hz with our gains the closed loop diverges). The implicit (backward) Euler step of
Acary & Brogliato (Syst. Control Lett. 59(5):284-293, 2010) and Brogliato, Polyakov &
Efimov (IEEE TAC 65(8):3707-3713, 2020, for the super-twisting algorithm) evaluates the
injections at the new error and so needs, per channel, the root x of

    x + Ts k1 phi1(x) + Ts^2 k2 phi2(x) = c.                                       (*)

The left side is odd and strictly increasing with a jump of Ts^2 k2 at 0 (the set-valued
sign). So x = 0 when |c| <= Ts^2 k2 / 2, and the selected sign value is then
s = 2 c / (Ts^2 k2) in [-1, 1]; otherwise x has the sign of c and u = sqrt(|x|) solves a
quartic with positive coefficients, found by Newton's method from an upper bound
(monotone convergence on a convex increasing function). The selected s is the equivalent
value of ``sign``: on the sliding set it is what eq. 12's low-pass filter of lambda3 sign
needs, without numerical chattering.
"""

from __future__ import annotations

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

__all__ = ["implicit_injection"]

NEWTON_ITERATIONS = 6  # from the upper bound: rounding level after 5 over c in 1e-8..1e5 (tested)


def implicit_injection(
    c: ArrayLike, ts: float, k1: ArrayLike, k2: ArrayLike, mu: ArrayLike
) -> tuple[Array, Array]:
    """Root x of (*) and the selected sign value s (s = sign(x) when x != 0), element-wise."""
    c = jnp.asarray(c, dtype=float)
    k1, k2, mu = (jnp.asarray(v, dtype=float) for v in (k1, k2, mu))
    jump = 0.5 * ts**2 * k2
    target = jnp.abs(c) - jump
    inside = target <= 0.0
    t = jnp.where(inside, 1.0, target)
    # |x| = u^2: a1 u + a2 u^2 + a3 u^3 + a4 u^4 = t
    a1 = ts * k1
    a2 = 1.0 + 2.0 * ts**2 * k2 * mu
    a3 = ts * k1 * mu
    a4 = 1.5 * ts**2 * k2 * mu**2
    # each term alone reaching t bounds the root from above
    u = jnp.minimum(
        jnp.minimum(t / a1, jnp.sqrt(t / a2)),
        jnp.minimum(jnp.cbrt(t / a3), jnp.sqrt(jnp.sqrt(t / a4))),
    )
    for _ in range(NEWTON_ITERATIONS):
        p = (((a4 * u + a3) * u + a2) * u + a1) * u
        dp = ((4.0 * a4 * u + 3.0 * a3) * u + 2.0 * a2) * u + a1
        u = u - (p - t) / dp
    x = jnp.where(inside, 0.0, jnp.sign(c) * u * u)
    s = jnp.where(inside, c / jump, jnp.sign(c))
    return x, s
