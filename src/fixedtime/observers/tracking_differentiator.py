"""Fixed-time tracking differentiator (quadrotor paper, eq. 15 and 23).

Huang et al., Drones 9(1) 67, 2025, Sec. 3.1-3.2, after refs. [35, 36] (the uniform robust
exact differentiator of Cruz-Zavala, Moreno and Fridman, IEEE TAC 56(11), 2011). For a
signal alpha(t) (any shape, element-wise) with state (alpha_hat, sigma_2)::

    alpha_tilde = alpha - alpha_hat
    sigma       = alpha_hat' = sigma_2 + r1 (sig^(1/2)(alpha_tilde) + mu sig^(3/2)(alpha_tilde))
    sigma_2'    = r2 (1/2 sign(alpha_tilde) + 2 mu alpha_tilde + 3/2 mu^2 sig^2(alpha_tilde))

``sigma`` estimates alpha'. The sigma_2 injection is phi2 = phi1' phi1 with
phi1 = sig^(1/2) + mu sig^(3/2) (the URED structure, and exactly the form printed in
eq. 12 of the same paper); eq. 15 as extracted prints ``sign`` without the 1/2. We keep
the 1/2 for consistency with eq. 12 and the Lyapunov construction of [35]
(docs/assumptions.md (quadrotor_controllers)). Exactness needs |alpha''| <= L with
r2 / 2 > L (super-twisting condition at the origin).
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from fixedtime.core.functions import sig
from fixedtime.core.pytree import pytree_dataclass
from fixedtime.core.validate import positive
from fixedtime.observers.implicit_step import implicit_injection
from fixedtime.plants.actuators import is_concrete

__all__ = ["FixedTimeTD", "TDState", "td_phi1", "td_phi2"]


class TDState(NamedTuple):
    """alpha_hat (estimate of alpha) and sigma_2 (the integral part of alpha_hat')."""

    alpha_hat: Array
    sigma2: Array


def td_phi1(e: ArrayLike, mu: ArrayLike) -> Array:
    """phi1(e) = sig^(1/2)(e) + mu sig^(3/2)(e) (eq. 15, first injection)."""
    return sig(e, 0.5) + jnp.asarray(mu) * sig(e, 1.5)


def td_phi2(e: ArrayLike, mu: ArrayLike, s: ArrayLike | None = None) -> Array:
    """phi2(e) = phi1'(e) phi1(e) = 1/2 sign(e) + 2 mu e + 3/2 mu^2 sig^2(e) (eq. 15).

    ``s`` replaces sign(e) by a selection in [-1, 1] (the implicit step at e = 0)."""
    e = jnp.asarray(e)
    mu = jnp.asarray(mu)
    s = jnp.sign(e) if s is None else jnp.asarray(s)
    return 0.5 * s + 2.0 * mu * e + 1.5 * mu**2 * sig(e, 2.0)


@pytree_dataclass
class FixedTimeTD:
    """Gains of the fixed-time TD of eq. 15 / 23 (not given in the paper: ours, documented).

    Each gain is a scalar or one value per channel (broadcast against alpha).
    """

    r1: float | tuple[float, ...] = 10.0  # 1/s^(1/2) scaled, eq. 15 (ours)
    r2: float | tuple[float, ...] = 100.0  # eq. 15 (ours): r2/2 bounds |alpha''|
    mu: float | tuple[float, ...] = 1.0  # eq. 15 (ours): weight of the high-order terms

    def __post_init__(self) -> None:
        if not is_concrete(self):
            return
        positive("FixedTimeTD.r1", self.r1, "eq. 15/23 (r1 > 0)")
        positive("FixedTimeTD.r2", self.r2, "eq. 15/23 (r2 > 0)")
        positive("FixedTimeTD.mu", self.mu, "eq. 15/23 (mu > 0)")

    def init(self, alpha0: ArrayLike) -> TDState:
        """Start on the signal with zero rate: alpha_hat(0) = alpha(0), sigma_2(0) = 0."""
        a = jnp.asarray(alpha0, dtype=float)
        return TDState(alpha_hat=a, sigma2=jnp.zeros_like(a))

    def rate(self, s: TDState, alpha: ArrayLike) -> Array:
        """sigma = alpha_hat', the estimate of alpha' (eq. 15 second line)."""
        e = jnp.asarray(alpha) - s.alpha_hat
        return s.sigma2 + jnp.asarray(self.r1, dtype=float) * td_phi1(e, self.mu)

    def sample_step(self, s: TDState, alpha: ArrayLike, ts: float) -> tuple[TDState, Array]:
        """Implicit Euler step to the sample alpha_k: (state at k, rate sigma_k).

        ``s`` holds (alpha_hat, sigma_2) of the previous sample. With e = alpha_k -
        alpha_hat_k, the step alpha_hat_k = alpha_hat + Ts (sigma_2,k + r1 phi1(e)),
        sigma_2,k = sigma_2 + Ts r2 phi2(e) is solved for e
        (:func:`fixedtime.observers.implicit_step.implicit_injection`); sigma_k =
        (alpha_hat_k - alpha_hat) / Ts. On the sliding set (e = 0) this is the backward
        difference of alpha, without numerical chattering.
        """
        alpha = jnp.asarray(alpha, dtype=float)
        r1, r2 = (jnp.asarray(v, dtype=float) for v in (self.r1, self.r2))
        c = alpha - s.alpha_hat - ts * s.sigma2
        e, sel = implicit_injection(c, ts, r1, r2, self.mu)
        new = TDState(alpha_hat=alpha - e, sigma2=s.sigma2 + ts * r2 * td_phi2(e, self.mu, sel))
        return new, (new.alpha_hat - s.alpha_hat) / ts

    def derivative(self, s: TDState, alpha: ArrayLike) -> TDState:
        """(alpha_hat', sigma_2') of eq. 15 driven by the current alpha."""
        e = jnp.asarray(alpha) - s.alpha_hat
        return TDState(
            alpha_hat=self.rate(s, alpha),
            sigma2=jnp.asarray(self.r2, dtype=float) * td_phi2(e, self.mu),
        )
