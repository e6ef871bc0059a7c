"""Theorems of the space manipulator paper (DOBFTSMC): Theorem 1's fast fixed-time
system (eq. 11) with the FTSS1/FTSS2 of Remark 2, the observer error (Theorem 2, eq. 25),
the sliding (eq. 42) and reaching (eq. 39) phases, and the eq. (11) exponent and gain
functions the controller shares (:mod:`fixedtime.controllers.space_dobftsmc`)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from fixedtime.bounds.base import (
    FixedTimeSystem,
    check_dim,
    check_odd_exponents,
    hyp2f1_1_a_ap1,
    one_minus_log1p_over,
    register,
    vector_norm,
)
from fixedtime.core import validate as v
from fixedtime.core.functions import abs_pow, sig
from fixedtime.core.pytree import pytree_dataclass, static_field

SM = "space-manipulator-dobftsmc"


def switch_sgn(x: ArrayLike) -> Array:
    """sgn(|x| - 1): +1 outside the unit interval, -1 inside, 0 on |x| = 1 (eq. 11)."""
    return jnp.sign(jnp.abs(jnp.asarray(x)) - 1.0)


def sigma_from_switch(s: ArrayLike, m: Any, n: Any, p: Any, q: Any) -> Array:
    """sigma = m/(2n) (1 + s) + (p/(2q) - 1/2)(1 - s) for a switch value s = sgn(r - 1)."""
    s = jnp.asarray(s)
    return m / (2 * n) * (1 + s) + (p / (2 * q) - 0.5) * (1 - s)


def lambda_from_switch(s: ArrayLike, m: Any, n: Any, p: Any, q: Any) -> Array:
    """lambda = (p/q + m/(2n)) + (1 - p/q + m/(2n)) s for a switch value s = sgn(r - 1)."""
    return (p / q + m / (2 * n)) + (1 - p / q + m / (2 * n)) * jnp.asarray(s)


def sigma_exponent(x: ArrayLike, m: Any, n: Any, p: Any, q: Any) -> Array:
    """sigma(x) = m/(2n) (1 + sgn(|x|-1)) + (p/(2q) - 1/2)(1 - sgn(|x|-1)) (eq. 11, 33, 38).

    Equals m/n on |x| > 1 and p/q - 1 on |x| < 1.
    """
    return sigma_from_switch(switch_sgn(x), m, n, p, q)


def lambda_exponent(x: ArrayLike, m: Any, n: Any, p: Any, q: Any) -> Array:
    """lambda(x) = (p/q + m/(2n)) + (1 - p/q + m/(2n)) sgn(|x|-1) (eq. 11, 33).

    Equals 1 + m/n on |x| > 1 and 2p/q - 1 on |x| < 1. (Eq. 38 prints sigma_2/2 where
    m_2/(2 n_2) is meant; this function is the eq. 11 form used for all three.)
    """
    return lambda_from_switch(switch_sgn(x), m, n, p, q)


def check_mnpq(src: str, i: str, m: Any, n: Any, p: Any, q: Any, lower: float) -> None:
    """The exponent rules shared by eq. (11), (33) and (38): m_i, n_i, p_i, q_i positive odd,
    m_i > n_i and lower * q_i < p_i < q_i (lower = 1/2, or 3/4 for eq. 33)."""
    check_odd_exponents(src, **{f"m{i}": m, f"n{i}": n, f"p{i}": p, f"q{i}": q})
    v.require(m > n, f"m{i}/n{i}", f"satisfy m{i} > n{i} (got {m}/{n})", src)
    rule = f"q{i}/2" if lower == 0.5 else f"3/4 q{i}"
    v.require(lower * q < p < q, f"p{i}/q{i}", f"satisfy {rule} < p{i} < q{i} (got {p}/{q})", src)


def gain_n(x: ArrayLike, s_a: Any, s_b: Any, s_c: Any) -> Array:
    """N(x) = 1 + 2 s_a arctan(s_b |x|^{s_c'}) / pi, s_c' = s_c on |x| >= 1, 1 on |x| < 1
    (Theorem 1; eq. 32 and 38 use the same form). 1 <= N < 1 + s_a."""
    ax = jnp.abs(jnp.asarray(x))
    expo = jnp.where(ax >= 1.0, s_c, 1.0)
    return 1.0 + 2.0 * s_a * jnp.arctan(s_b * abs_pow(ax, expo)) / jnp.pi


def theorem1_bound(m: float, n: float, p: float, q: float, c1: float, c2: float) -> float:
    """Eq. (12)/(17): q/((q-p) c1) (1 - (c2/c1) ln(1 + c1/c2)) + n/((c1 + c2) m).

    Exact supremum over x0 of the settling time of eq. (11) with N = 1 (eq. 16 with
    Psi(0) -> infinity); valid for real ratios m/n > 0 and 0 < p/q < 1.
    """
    return q / ((q - p) * c1) * one_minus_log1p_over(c1 / c2) + n / ((c1 + c2) * m)


@dataclasses.dataclass(frozen=True)
class _Theorem1Parameters(FixedTimeSystem):
    """The parameters of Theorem 1, eq. (11), and their checks (Remark 2's FTSS1 and FTSS2
    take the same keys)."""

    m0: int = 9  # positive odd integer, m0 > n0 (Table 2, m1)
    n0: int = 7  # positive odd integer (Table 2, n1)
    p0: int = 15  # positive odd integer, q0/2 < p0 < q0 (Table 2, p1)
    q0: int = 17  # positive odd integer (Table 2, q1)
    c1: float = 0.8  # > 0 (Table 2, k_a)
    c2: float = 0.6  # > 0 (Table 2, k_b)
    s_a: float = 0.5  # > 0, N in [1, 1 + s_a) (Table 2, s_m)
    s_b: float = 0.5  # > 0 (Table 2, s_n)
    s_c: float = 1.0  # > 0, exponent of |x| in N on |x| >= 1 (Table 2, s_r)

    keys: ClassVar[tuple[str, ...]] = ("m0", "n0", "p0", "q0", "c1", "c2", "s_a", "s_b", "s_c")

    def __post_init__(self) -> None:
        src = "Theorem 1 eq. (11)"
        self._check_types()
        check_mnpq(src, "0", self.m0, self.n0, self.p0, self.q0, 0.5)
        for k in ("c1", "c2", "s_a", "s_b", "s_c"):
            v.positive(k, getattr(self, k), src)


@register
@pytree_dataclass
class SmTheorem1(_Theorem1Parameters):
    """Fast fixed-time stable system, Theorem 1, eq. (11):
    x' = -N(x) (c1 sig^{1+sigma0}(x) + c2 sig^{lambda0}(x)).

    On |x| >= 1: -N (c1 + c2) sig^{1 + m0/n0}(x); on |x| < 1:
    -N (c1 sig^{p0/q0}(x) + c2 sig^{2 p0/q0 - 1}(x)). Defaults: the paper gives no numbers
    for Theorem 1; we take Table 2's analogous surface values (m1, n1, p1, q1, k_a, k_b,
    s_m, s_n, s_r).
    """

    name: ClassVar[str] = "sm-theorem1"
    paper: ClassVar[str] = SM
    equation: ClassVar[str] = "Theorem 1, eq. (11); bound eq. (12)/(17)"
    kinks: ClassVar[tuple[float, ...]] = (1.0,)

    def sigma0(self, x: ArrayLike) -> Array:
        """sigma_0 of eq. (11): m0/n0 on |x| > 1, p0/q0 - 1 on |x| < 1."""
        return sigma_exponent(x, self.m0, self.n0, self.p0, self.q0)

    def lambda0(self, x: ArrayLike) -> Array:
        """lambda_0 of eq. (11): 1 + m0/n0 on |x| > 1, 2 p0/q0 - 1 on |x| < 1."""
        return lambda_exponent(x, self.m0, self.n0, self.p0, self.q0)

    def rhs(self, x: ArrayLike) -> Array:
        """Eq. (11)."""
        x = jnp.asarray(x)
        n = gain_n(x, self.s_a, self.s_b, self.s_c)
        return -n * (self.c1 * sig(x, 1 + self.sigma0(x)) + self.c2 * sig(x, self.lambda0(x)))

    def rho(self) -> float:
        """rho = 1 + m0 q0 / (n0 (q0 - p0)) of eq. (14)-(15)."""
        return 1 + self.m0 * self.q0 / (self.n0 * (self.q0 - self.p0))

    def bound(self) -> float:
        """Eq. (12)/(17); the supremum over x0 of the settling time when N -> 1."""
        return theorem1_bound(self.m0, self.n0, self.p0, self.q0, self.c1, self.c2)


@register
@pytree_dataclass
class SmFTSS1(_Theorem1Parameters):
    """FTSS1 of Remark 2 (Zuo): x' = -c1 sig^{m0/n0}(x) - c2 sig^{p0/q0}(x).

    With W = |x|^{1 - p0/q0} the settling time is q0/(q0-p0) int_0^{W0} dW/(c1 W^zeta + c2),
    zeta = 1 + (m0-n0) q0 / (n0 (q0-p0)) on BOTH W < 1 and W > 1 (eq. 18 prints zeta = 1
    for FTSS1, which is wrong). s_a, s_b, s_c are accepted (same keys as Theorem 1) and
    unused.
    """

    name: ClassVar[str] = "sm-ftss1"
    paper: ClassVar[str] = SM
    equation: ClassVar[str] = "Remark 2, FTSS1 (Zuo); bound n0/(c1(m0-n0)) + q0/(c2(q0-p0))"

    def zeta(self) -> float:
        """zeta = 1 + (m0 - n0) q0 / (n0 (q0 - p0)) (Remark 2)."""
        return 1 + (self.m0 - self.n0) * self.q0 / (self.n0 * (self.q0 - self.p0))

    def rhs(self, x: ArrayLike) -> Array:
        """FTSS1 (odd-ratio powers written as sig)."""
        x = jnp.asarray(x)
        return -self.c1 * sig(x, self.m0 / self.n0) - self.c2 * sig(x, self.p0 / self.q0)

    def bound(self) -> float:
        """Zuo/Polyakov bound n0/(c1 (m0-n0)) + q0/(c2 (q0-p0)) (not an exact supremum)."""
        return self.n0 / (self.c1 * (self.m0 - self.n0)) + self.q0 / (self.c2 * (self.q0 - self.p0))


@register
@pytree_dataclass
class SmFTSS2(_Theorem1Parameters):
    """FTSS2 of Remark 2 (Ni): x' = -c1 sig^{1/2 + m0/(2n0) + (m0/(2n0) - 1/2) sgn(|x|-1)}(x)
    - c2 sig^{p0/q0}(x), i.e. exponent m0/n0 on |x| > 1 and 1 on |x| < 1.

    Eq. (18) with zeta = 1 + (m0-n0) q0/(n0 (q0-p0)) is exact for FTSS2. s_a, s_b, s_c are
    accepted (same keys as Theorem 1) and unused.
    """

    name: ClassVar[str] = "sm-ftss2"
    paper: ClassVar[str] = SM
    equation: ClassVar[str] = "Remark 2, FTSS2 (Ni), eq. (18); bound = sup of exact eq. (18)"
    kinks: ClassVar[tuple[float, ...]] = (1.0,)

    zeta = SmFTSS1.zeta

    def rhs(self, x: ArrayLike) -> Array:
        """FTSS2."""
        x = jnp.asarray(x)
        r = self.m0 / (2 * self.n0)
        expo = 0.5 + r + (r - 0.5) * switch_sgn(x)
        return -self.c1 * sig(x, expo) - self.c2 * sig(x, self.p0 / self.q0)

    def bound(self) -> float:
        """Closed-form supremum over x0 of eq. (18) (W(0) -> infinity):

        q0/(q0-p0) [ln(1 + c1/c2)/c1 + 2F1(1, a; a+1; -c2/c1) / (c1 (zeta-1))],
        a = (zeta-1)/zeta, since int_1^inf dW/(c1 W^zeta + c2) is that hypergeometric.
        """
        z = self.zeta()
        a = (z - 1) / z
        lo = math.log1p(self.c1 / self.c2) / self.c1
        hi = hyp2f1_1_a_ap1(a, self.c2 / self.c1) / (self.c1 * (z - 1))
        return self.q0 / (self.q0 - self.p0) * (lo + hi)

    def bound_simple(self) -> float:
        """Cruder bound q0/(q0-p0) [ln(1 + c1/c2)/c1 + 1/(c1 (zeta-1))] (c2 dropped)."""
        z = self.zeta()
        return (
            self.q0
            / (self.q0 - self.p0)
            * (math.log1p(self.c1 / self.c2) / self.c1 + 1 / (self.c1 * (z - 1)))
        )


@register
@pytree_dataclass
class SmObserver(FixedTimeSystem):
    """Observer error dynamics, eq. (25), one component (n is the dimension factor only):
    e' = -l_k k_d e - n^{delta_d/4} pi / (2 delta_d T_d sqrt(ld1 ld2))
         (ld1 sig^{1+delta_d}(e) + ld2 sig^{1-delta_d}(e)). Defaults: Table 2.
    """

    T_d: float = 0.5  # s, predefined time, > 0 (Table 2)
    delta_d: float = 0.2  # in (0, 1) (Table 2)
    lambda_d1: float = 4.0  # > 0 (Table 2)
    lambda_d2: float = 3.0  # > 0 (Table 2)
    l_k: float = 0.5  # > 0 (Table 2)
    k_d: float = 3.0  # > 0 (Table 2)
    n: int = 1  # dimension factor n^{delta_d/4} in eq. (22)/(25); scalar state: 1

    name: ClassVar[str] = "sm-observer"
    paper: ClassVar[str] = SM
    equation: ClassVar[str] = "Theorem 2, eq. (25); bound eq. (29) T_e <= T_d (and eq. 28)"
    keys: ClassVar[tuple[str, ...]] = (
        "T_d",
        "delta_d",
        "lambda_d1",
        "lambda_d2",
        "l_k",
        "k_d",
        "n",
    )

    def __post_init__(self) -> None:
        src = "Theorem 2 eq. (22)"
        self._check_types()
        v.positive("T_d", self.T_d, src)
        v.in_open("delta_d", self.delta_d, 0.0, 1.0, src)
        for k in ("lambda_d1", "lambda_d2", "l_k", "k_d"):
            v.positive(k, getattr(self, k), src)
        ok = float(self.n).is_integer() and self.n >= 1
        v.require(ok, "n", f"be a positive integer (got {self.n})", src)

    def gain(self) -> Any:
        """n^{delta_d/4} pi / (2 delta_d T_d sqrt(lambda_d1 lambda_d2)) of eq. (22)."""
        d = self.delta_d
        return (
            self.n ** (d / 4)
            * jnp.pi
            / (2 * d * self.T_d * (self.lambda_d1 * self.lambda_d2) ** 0.5)
        )

    def rhs(self, x: ArrayLike) -> Array:
        """Eq. (25)."""
        e = jnp.asarray(x)
        d = self.delta_d
        nl = self.lambda_d1 * sig(e, 1 + d) + self.lambda_d2 * sig(e, 1 - d)
        return -self.l_k * self.k_d * e - self.gain() * nl

    def bound(self) -> float:
        """Eq. (29): T_e <= T_d."""
        return float(self.T_d)

    def bound_x0(self, x0: ArrayLike) -> Any:
        """Eq. (28): (2 T_d/pi) arctan(chi_d(0)), chi_d = n^{-delta_d/4} sqrt(ld1/ld2)
        V_d^{delta_d/2} with V_d = e_d^2 (scalar), i.e. chi_d(0) = ... |e0|^{delta_d}."""
        d = self.delta_d
        chi = self.n ** (-d / 4) * (self.lambda_d1 / self.lambda_d2) ** 0.5 * abs_pow(x0, d)
        return 2 * self.T_d / jnp.pi * jnp.arctan(chi)


@register
@pytree_dataclass
class SmSliding(FixedTimeSystem):
    """Sliding phase, eq. (42) on s = 0 (first branch of eq. 33):
    e1' = -N(e1) (k_a sig^{1+2 sigma1}(e1) + k_b sig^{2 lambda1 - 1}(e1)). Defaults: Table 2.

    ``rhs`` is the one-joint (scalar) field; it equals Theorem 1's with m0/n0 = 2 m1/n1,
    p0/q0 = 2 p1/q1 - 1, c1 = k_a, c2 = k_b. ``field`` is the n-joint law (key ``n``) as
    eq. (32)-(33) and ``controllers.space_dobftsmc`` use it: sigma1, lambda1 and N switch
    on ||e1||, sig acts per joint. ``bound()`` is eq. (44) as printed, the supremum for
    n = 1 only; ``corrected_bound()`` puts Lemma 1's factor into eq. (43) (see there).
    """

    m1: int = 9  # Table 2
    n1: int = 7  # Table 2
    p1: int = 15  # 3/4 q1 < p1 < q1 (Table 2)
    q1: int = 17  # Table 2
    k_a: float = 0.8  # Table 2
    k_b: float = 0.6  # Table 2
    s_m: float = 0.5  # Table 2
    s_n: float = 0.5  # Table 2
    s_r: float = 1.0  # Table 2
    n: int = static_field(default=1)  # number of joints (dim of e1); 7 in Sec. 4

    name: ClassVar[str] = "sm-sliding"
    paper: ClassVar[str] = SM
    equation: ClassVar[str] = "sliding phase eq. (42)-(43); bound eq. (44)"
    keys: ClassVar[tuple[str, ...]] = (
        "m1",
        "n1",
        "p1",
        "q1",
        "k_a",
        "k_b",
        "s_m",
        "s_n",
        "s_r",
        "n",
    )
    kinks: ClassVar[tuple[float, ...]] = (1.0,)

    def __post_init__(self) -> None:
        src = "eq. (33)"
        self._check_types()
        check_mnpq(src, "1", self.m1, self.n1, self.p1, self.q1, 0.75)
        for k in ("k_a", "k_b", "s_m", "s_n", "s_r"):
            v.positive(k, getattr(self, k), src)
        check_dim(self.n, "eq. (32), e1 in R^n")

    @property
    def dim(self) -> int:
        return int(self.n)

    def rhs(self, x: ArrayLike) -> Array:
        """Eq. (42)."""
        e = jnp.asarray(x)
        s1 = sigma_exponent(e, self.m1, self.n1, self.p1, self.q1)
        l1 = lambda_exponent(e, self.m1, self.n1, self.p1, self.q1)
        n = gain_n(e, self.s_m, self.s_n, self.s_r)
        return -n * (self.k_a * sig(e, 1 + 2 * s1) + self.k_b * sig(e, 2 * l1 - 1))

    def field(self, x: ArrayLike, switch: ArrayLike | None = None) -> Array:
        """Eq. (42) for e1 in R^n (last axis): exponents and N on ||e1|| (eq. 32-33)."""
        e = jnp.asarray(x)
        r = vector_norm(e)
        sw = switch_sgn(r) if switch is None else jnp.asarray(switch)
        a = 1 + 2 * sigma_from_switch(sw, self.m1, self.n1, self.p1, self.q1)
        b = 2 * lambda_from_switch(sw, self.m1, self.n1, self.p1, self.q1) - 1
        N = gain_n(r, self.s_m, self.s_n, self.s_r)
        return -N * (self.k_a * sig(e, a) + self.k_b * sig(e, b))

    def inner_time(self) -> float:
        """q1/(2 (q1-p1) k_a) (1 - (k_b/k_a) ln(1 + k_a/k_b)): ||e1|| from 1 to 0, N = 1."""
        return (
            self.q1
            / (2 * (self.q1 - self.p1) * self.k_a)
            * one_minus_log1p_over(self.k_a / self.k_b)
        )

    def outer_time(self) -> float:
        """n1/(2 (k_a+k_b) m1): |e1| from infinity to 1, N = 1, one joint."""
        return self.n1 / (2 * (self.k_a + self.k_b) * self.m1)

    def bound(self) -> float:
        """Eq. (44) as printed: n1/(2 (k_a+k_b) m1) + q1/(2 (q1-p1) k_a) (1 - (k_b/k_a)
        ln(1 + k_a/k_b)); the one-joint supremum (N -> 1), not a bound for n > 1."""
        return self.outer_time() + self.inner_time()

    def corrected_bound(self) -> float:
        """Eq. (44) with Lemma 1 in eq. (43): on ||e1|| > 1, V2 = ||e1||^2,
        sum |e1i|^{2+2m1/n1} >= n^{-m1/n1} V2^{1+m1/n1}, so the outer term is multiplied
        by n^{m1/n1}; inside, the exponents p1/q1 and 2p1/q1 - 1 are < 1 and the sum is
        >= V2^w (factor 1). An upper bound for every e1(0) in R^n (docs/assumptions.md)."""
        return self.inner_time() + float(self.n) ** (self.m1 / self.n1) * self.outer_time()


@register
@pytree_dataclass
class SmReaching(FixedTimeSystem):
    """Reaching phase, eq. (39) with e_f = 0:
    s' = -N(s) (gamma1 sig^{1+2 sigma2}(s) + gamma2 sig^{2 lambda2 - 1}(s) + gamma3 s),
    lambda2 as eq. (11) (m2/(2 n2) where eq. 38 prints sigma2/2). Defaults: Table 2.

    ``rhs`` is the one-joint (scalar) field; ``field`` the n-joint law (key ``n``) of
    eq. (38) and ``controllers.space_dobftsmc.reaching_law``: sigma2, lambda2 and N switch
    on ||s||, sig acts per joint. ``bound()`` is T_r as printed (one joint);
    ``corrected_bound()`` puts Lemma 1's factor into eq. (40).
    """

    m2: int = 9  # Table 2
    n2: int = 7  # Table 2
    p2: int = 15  # q2/2 < p2 < q2 (Table 2)
    q2: int = 17  # Table 2
    gamma1: float = 0.8  # Table 2
    gamma2: float = 0.6  # Table 2
    gamma3: float = 0.4  # >= 0 (Table 2)
    ss_m: float = 0.5  # Table 2
    ss_n: float = 1.2  # Table 2
    ss_r: float = 2.0  # Table 2
    n: int = static_field(default=1)  # number of joints (dim of s); 7 in Sec. 4

    name: ClassVar[str] = "sm-reaching"
    paper: ClassVar[str] = SM
    equation: ClassVar[str] = "reaching phase eq. (39)/(41); T_r after eq. (41) in eq. (12) form"
    keys: ClassVar[tuple[str, ...]] = (
        "m2",
        "n2",
        "p2",
        "q2",
        "gamma1",
        "gamma2",
        "gamma3",
        "ss_m",
        "ss_n",
        "ss_r",
        "n",
    )
    kinks: ClassVar[tuple[float, ...]] = (1.0,)

    def __post_init__(self) -> None:
        src = "eq. (38)"
        self._check_types()
        check_mnpq(src, "2", self.m2, self.n2, self.p2, self.q2, 0.5)
        for k in ("gamma1", "gamma2", "ss_m", "ss_n", "ss_r"):
            v.positive(k, getattr(self, k), src)
        v.nonnegative("gamma3", self.gamma3, src)
        check_dim(self.n, "eq. (38), s in R^n")

    @property
    def dim(self) -> int:
        return int(self.n)

    def field(self, x: ArrayLike, switch: ArrayLike | None = None) -> Array:
        """Eq. (39), e_f = 0, for s in R^n (last axis): exponents and N on ||s|| (eq. 38)."""
        s = jnp.asarray(x)
        r = vector_norm(s)
        sw = switch_sgn(r) if switch is None else jnp.asarray(switch)
        s2 = sigma_from_switch(sw, self.m2, self.n2, self.p2, self.q2)
        l2 = lambda_from_switch(sw, self.m2, self.n2, self.p2, self.q2)
        N = gain_n(r, self.ss_m, self.ss_n, self.ss_r)
        nl = self.gamma1 * sig(s, 1 + 2 * s2) + self.gamma2 * sig(s, 2 * l2 - 1) + self.gamma3 * s
        return -N * nl

    def rhs(self, x: ArrayLike) -> Array:
        """Eq. (39) with e_f = 0."""
        s = jnp.asarray(x)
        s2 = sigma_exponent(s, self.m2, self.n2, self.p2, self.q2)
        l2 = lambda_exponent(s, self.m2, self.n2, self.p2, self.q2)
        n = gain_n(s, self.ss_m, self.ss_n, self.ss_r)
        nl = self.gamma1 * sig(s, 1 + 2 * s2) + self.gamma2 * sig(s, 2 * l2 - 1) + self.gamma3 * s
        return -n * nl

    def rho_inner(self) -> tuple[float, float]:
        """rho1 = gamma1 2^{1+sigma2}, rho2 = gamma2 2^{lambda2} of eq. (41) on |s| < 1
        (the smaller of the two regions' values): gamma1 2^{p2/q2}, gamma2 2^{2p2/q2-1}."""
        r = self.p2 / self.q2
        return self.gamma1 * 2**r, self.gamma2 * 2 ** (2 * r - 1)

    def bound(self) -> float:
        """T_r after eq. (41), in the form of eq. (12):
        q2/((q2-p2) rho1) (1 - (rho2/rho1) ln(1 + rho1/rho2)) + n2/((rho1+rho2) m2),
        rho's from :meth:`rho_inner` (a valid, conservative bound; see docs)."""
        r1, r2 = self.rho_inner()
        return theorem1_bound(self.m2, self.n2, self.p2, self.q2, r1, r2)

    def inner_time(self) -> float:
        """q2/(2 (q2-p2) gamma1) (1 - (g2/g1) ln(1 + g1/g2)): ||s|| from 1 to 0 (N = 1,
        gamma3 = 0)."""
        g1, g2 = self.gamma1, self.gamma2
        return self.q2 / (2 * (self.q2 - self.p2) * g1) * one_minus_log1p_over(g1 / g2)

    def outer_time(self) -> float:
        """n2/(2 (g1+g2) m2): |s| from infinity to 1 (N = 1, gamma3 = 0), one joint."""
        return self.n2 / (2 * (self.gamma1 + self.gamma2) * self.m2)

    def bound_derived(self) -> float:
        """Our derivation: the exact supremum over s0 of the one-joint settling time of
        eq. (39) with e_f = 0, N = 1, gamma3 = 0 (eq. 44's form with gamma's):
        q2/(2 (q2-p2) gamma1) (1 - (g2/g1) ln(1 + g1/g2)) + n2/(2 (g1+g2) m2) <= bound()."""
        return self.outer_time() + self.inner_time()

    def corrected_bound(self) -> float:
        """``bound_derived`` with Lemma 1 in eq. (40): on ||s|| > 1,
        sum |s_i|^{2+2m2/n2} >= n^{-m2/n2} ||s||^{2+2m2/n2}, so the outer term is
        multiplied by n^{m2/n2}; inside, the exponents 2p2/q2 and 4p2/q2 - 2 halve to
        w <= 1 (factor 1). An upper bound for every s(0) in R^n (docs/assumptions.md)."""
        return self.inner_time() + float(self.n) ** (self.m2 / self.n2) * self.outer_time()
