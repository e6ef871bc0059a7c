"""Theorems of the UVMS paper (FTDO-ISMC): Lemma 1 and the reaching phase of its
theorem (L91-L97)."""

from __future__ import annotations

import math
from typing import ClassVar

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from fixedtime.bounds.base import (
    FixedTimeSystem,
    check_dim,
    check_odd_exponents,
    register,
)
from fixedtime.core import validate as v
from fixedtime.core.functions import sig
from fixedtime.core.pytree import pytree_dataclass, static_field

UVMS = "uvms-ftdo-ismc"


@register
@pytree_dataclass
class UvmsLemma1(FixedTimeSystem):
    """Lemma 1: y' = -k1 y^{p/q} - k2 y^{r/q}, p < q < r positive odd (odd-ratio powers as
    sig). The paper gives no numbers for this lemma; defaults are ours."""

    k1: float = 1.0  # > 0
    k2: float = 1.0  # > 0
    p: int = 3  # positive odd, p < q
    q: int = 5  # positive odd
    r: int = 7  # positive odd, r > q

    name: ClassVar[str] = "uvms-lemma1"
    paper: ClassVar[str] = UVMS
    equation: ClassVar[str] = "Lemma 1: T <= q/(k1 (q-p)) + q/(k2 (r-q))"
    keys: ClassVar[tuple[str, ...]] = ("k1", "k2", "p", "q", "r")

    def __post_init__(self) -> None:
        src = "Lemma 1"
        self._check_types()
        v.positive("k1", self.k1, src)
        v.positive("k2", self.k2, src)
        check_odd_exponents(src, p=self.p, q=self.q, r=self.r)
        v.require(
            self.p < self.q < self.r,
            "p, q, r",
            f"satisfy p < q < r (got {self.p}, {self.q}, {self.r})",
            src,
        )

    def rhs(self, x: ArrayLike) -> Array:
        y = jnp.asarray(x)
        return -self.k1 * sig(y, self.p / self.q) - self.k2 * sig(y, self.r / self.q)

    def bound(self) -> float:
        """Lemma 1: q/(k1 (q-p)) + q/(k2 (r-q))."""
        return self.q / (self.k1 * (self.q - self.p)) + self.q / (self.k2 * (self.r - self.q))


@register
@pytree_dataclass
class UvmsReaching(FixedTimeSystem):
    """Reaching phase of the theorem (L91-L97), after the observer has converged (z2 = d):
    s' = -k1 s - k2 sig^mu1(s) - k3 sig^mu2(s) per channel (L78 in the exact loop, notes
    Sec. 1.8), s in R^n (key ``n``, 6 in the paper). Defaults: Table 2.

    The paper stops at "by Lemma 1, T_s <= T_s,max" and computes nothing. From its L96,
    V' <= -lambda2 V^{(mu1+1)/2} - lambda3 V^{(mu2+1)/2} (dropping lambda1 V) and Lemma 1:
    T_s,max = 2 / (lambda2 (1 - mu1)) + 2 / (lambda3 (mu2 - 1)) with
    lambda2 = 2^{(mu1+1)/2} k2, lambda3 = 2^{(mu2+1)/2} k3 as printed (:meth:`bound`), and
    lambda3 = n^{(1-mu2)/2} 2^{(mu2+1)/2} k3 corrected (:meth:`corrected_bound`): for
    mu2 > 1, sum |s_i|^{mu2+1} >= n^{(1-mu2)/2} ||s||^{mu2+1}, not >= ||s||^{mu2+1} (L94).
    Because the loop is decoupled per channel, the exact supremum over s(0) in R^n is the
    scalar one, int_0^inf ds / (k1 s + k2 s^mu1 + k3 s^mu2) (:meth:`exact_supremum`).
    """

    k1: float = 8.0  # Table 2 (>= 0 here: the bound drops it)
    k2: float = 3.0  # Table 2
    k3: float = 3.0  # Table 2
    mu1: float = 0.8  # Table 2, in (0, 1)
    mu2: float = 1.2  # Table 2, > 1
    n: int = static_field(default=6)  # channels (dim of s); 6 in the paper

    name: ClassVar[str] = "uvms-reaching"
    paper: ClassVar[str] = UVMS
    equation: ClassVar[str] = "reaching phase L91-L97 (V_c = s^T s / 2, Lemma 1)"
    keys: ClassVar[tuple[str, ...]] = ("k1", "k2", "k3", "mu1", "mu2", "n")
    kinks: ClassVar[tuple[float, ...]] = (1.0,)

    def __post_init__(self) -> None:
        src = "L78, Table 2"
        self._check_types()
        v.nonnegative("k1", self.k1, src)
        v.positive("k2", self.k2, src)
        v.positive("k3", self.k3, src)
        v.in_open("mu1", self.mu1, 0.0, 1.0, "L78 (0 < mu1 < 1)")
        v.require(self.mu2 > 1.0, "mu2", f"be > 1 (got {self.mu2})", "L78 (mu2 > 1)")
        check_dim(self.n, "L71, s in R^n")

    @property
    def dim(self) -> int:
        return int(self.n)

    def rhs(self, x: ArrayLike) -> Array:
        s = jnp.asarray(x)
        return -self.k1 * s - self.k2 * sig(s, self.mu1) - self.k3 * sig(s, self.mu2)

    def field(self, x: ArrayLike, switch: ArrayLike | None = None) -> Array:
        """The same law on every channel of s in R^n (last axis; nothing switches)."""
        return self.rhs(x)

    def lambdas(self, corrected: bool) -> tuple[float, float]:
        """(lambda2, lambda3) of L96; ``corrected`` adds n^{(1-mu2)/2} to lambda3."""
        l2 = 2 ** ((self.mu1 + 1) / 2) * self.k2
        l3 = 2 ** ((self.mu2 + 1) / 2) * self.k3
        if corrected:
            l3 *= float(self.n) ** ((1 - self.mu2) / 2)
        return l2, l3

    def _lemma1(self, corrected: bool) -> float:
        l2, l3 = self.lambdas(corrected)
        return 2 / (l2 * (1 - self.mu1)) + 2 / (l3 * (self.mu2 - 1))

    def bound(self) -> float:
        """T_s,max from L96 and Lemma 1 with the paper's lambda3 (no norm factor)."""
        return self._lemma1(False)

    def corrected_bound(self) -> float:
        """T_s,max with lambda3 = n^{(1-mu2)/2} 2^{(mu2+1)/2} k3 (the L94 norm inequality)."""
        return self._lemma1(True)

    def exact_supremum(self) -> float:
        """sup over s(0) of the reaching time: int_0^inf ds / |rhs(s)| (scipy quad)."""
        from scipy.integrate import quad

        def f(s: float) -> float:
            return 1.0 / (self.k1 * s + self.k2 * s**self.mu1 + self.k3 * s**self.mu2)

        return float(quad(f, 0.0, 1.0, limit=200)[0] + quad(f, 1.0, math.inf, limit=200)[0])
