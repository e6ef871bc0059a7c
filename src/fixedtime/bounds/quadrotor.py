"""Theorem of the quadrotor paper (FTDOB-NFTBS): Lemma 1 (eq. 10), practical fixed
time."""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from fixedtime.bounds.base import (
    FixedTimeSystem,
    register,
)
from fixedtime.core import validate as v
from fixedtime.core.functions import abs_pow
from fixedtime.core.pytree import pytree_dataclass

QUAD = "quadrotor-ftdob-nftbs"


@register
@pytree_dataclass
class QuadrotorLemma1(FixedTimeSystem):
    """Lemma 1 (eq. 10), practical fixed time: V' = -(alpha V^p + beta V^q)^k + mu.

    Settling = first time V reaches the residual level (``target``)
    min{alpha^{-1/p} (mu/(1-eps^k))^{1/(pk)}, beta^{-1/q} (mu/(1-eps^k))^{1/(qk)}}.
    Defaults follow the paper's use of the lemma (k = 1, p = 1/2, q = 1 + p_rho with
    p_rho = 1/2); alpha, beta, mu, eps are ours.
    """

    alpha: float = 2.0  # > 0
    beta: float = 2.0  # > 0
    p: float = 0.5  # > 0, p k < 1
    q: float = 1.5  # > 0, q k > 1
    k: float = 1.0  # > 0
    mu: float = 0.1  # > 0 (0 < mu < inf)
    eps: float = 0.5  # in (0, 1)

    name: ClassVar[str] = "quad-lemma1"
    paper: ClassVar[str] = QUAD
    equation: ClassVar[str] = "Lemma 1 (practical fixed time); bound and residual set after it"
    keys: ClassVar[tuple[str, ...]] = ("alpha", "beta", "p", "q", "k", "mu", "eps")
    state: ClassVar[str] = "lyapunov"

    def __post_init__(self) -> None:
        src = "Lemma 1"
        self._check_types()
        for key in ("alpha", "beta", "p", "q", "k", "mu"):
            v.positive(key, getattr(self, key), src)
        v.require(self.p * self.k < 1, "p k", f"be < 1 (got {self.p * self.k})", src)
        v.require(self.q * self.k > 1, "q k", f"be > 1 (got {self.q * self.k})", src)
        v.in_open("eps", self.eps, 0.0, 1.0, src)

    def rhs(self, x: ArrayLike) -> Array:
        V = jnp.asarray(x)
        inner = self.alpha * abs_pow(V, self.p) + self.beta * abs_pow(V, self.q)
        return -abs_pow(inner, self.k) + self.mu

    @property
    def target(self) -> float:
        """Residual level: min{alpha^{-1/p} w^{1/(pk)}, beta^{-1/q} w^{1/(qk)}},
        w = mu/(1 - eps^k) (the extraction prints 1/(pk) in both; 1/(qk) is meant)."""
        w = self.mu / (1 - self.eps**self.k)
        pk, qk = self.p * self.k, self.q * self.k
        return min(
            self.alpha ** (-1 / self.p) * w ** (1 / pk), self.beta ** (-1 / self.q) * w ** (1 / qk)
        )

    def bound(self) -> float:
        """Lemma 1: 1/(alpha^k eps^k (1-pk)) + 1/(beta^k eps^k (qk-1))."""
        ek = self.eps**self.k
        return 1 / (self.alpha**self.k * ek * (1 - self.p * self.k)) + 1 / (
            self.beta**self.k * ek * (self.q * self.k - 1)
        )
