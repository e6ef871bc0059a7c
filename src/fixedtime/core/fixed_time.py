"""Fixed-time stable scalar systems of the five papers and their settling-time bounds.

Each system is a frozen :func:`~fixedtime.core.pytree.pytree_dataclass` holding the
paper's parameters (field names are the paper's symbols in ASCII), with

* ``rhs(x)``: the scalar vector field in ``jax.numpy`` (element-wise, piecewise laws via
  ``jnp.where`` / ``jnp.sign``, never Python ``if`` on values);
* ``bound()``: the theorem's settling-time bound as a float (docstring names the
  equation);
* ``target``: the level the state must reach; 0 for exact fixed-time systems, the
  residual radius for practical ones (a settling time is the first time ``|x|`` reaches
  ``target``);
* class metadata ``name``, ``paper``, ``equation``, ``keys``, ``state`` (``"odd"``: an odd
  vector field, any real ``x0``, settling depends on ``|x0|`` only; ``"lyapunov"``: the
  state is a Lyapunov function value ``V >= 0``, initial states must be positive) and
  ``kinks`` (values of ``|x|`` where the field is not smooth; quadrature splits there).

Every gap-filling decision (garbled equations, missing defaults) is listed in
``docs/assumptions.md (fixed_time)``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from fixedtime.core import validate as v
from fixedtime.core.functions import abs_pow, sig
from fixedtime.core.pytree import pytree_dataclass, static_field

SM = "space-manipulator-dobftsmc"
ARM = "manipulator-admittance-rbfnn"
UVMS = "uvms-ftdo-ismc"
QUAD = "quadrotor-ftdob-nftbs"


# --------------------------------------------------------------------------- helpers
def _one_minus_log1p_over(u: float) -> float:
    """1 - ln(1 + u) / u, accurate also for small u (series)."""
    if u < 1e-4:
        return u / 2 - u * u / 3 + u**3 / 4
    return 1.0 - math.log1p(u) / u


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


def vector_norm(x: ArrayLike) -> Array:
    """Euclidean norm over the last axis, kept as a trailing axis of length 1."""
    x = jnp.asarray(x)
    return jnp.sqrt(jnp.sum(x * x, axis=-1, keepdims=True))


def lemma1_factor(n: int, w: float) -> float:
    """Lemma 1, eq. (2), v_j >= 0: sum v_j^w >= n^{1-w} (sum v_j)^w for w > 1, and
    sum v_j^w >= (sum v_j)^w (factor 1) for 0 < w <= 1. Returns the factor."""
    return float(n) ** (1.0 - w) if w > 1 else 1.0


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
    return q / ((q - p) * c1) * _one_minus_log1p_over(c1 / c2) + n / ((c1 + c2) * m)


def hyp2f1_1_a_ap1(a: float, z: float) -> float:
    """2F1(1, a; a + 1; -z) for 0 < a < 1, z >= 0 (closed form of the FTSS2 supremum).

    z <= 2: Pfaff transform (1+z)^{-1} 2F1(1, 1; a+1; z/(1+z)), a series of ratio <= 2/3.
    z > 2: a [pi z^{-a} / sin(pi a) - sum_k (-1)^k z^{-k-1} / (k + 1 - a)], from
    a int_0^1 t^{a-1} / (1 + z t) dt = a (int_0^inf - int_1^inf), ratio <= 1/2.
    """
    if z <= 2.0:
        y = z / (1.0 + z)
        term, total, k = 1.0, 1.0, 0
        while abs(term) > 1e-17 * abs(total) and k < 10_000:
            k += 1
            term *= k / (a + k) * y
            total += term
        return total / (1.0 + z)
    total, k, term = 0.0, 0, 1.0
    while abs(term) > 1e-17 and k < 10_000:
        term = (-1.0) ** k * z ** (-k - 1) / (k + 1 - a)
        total += term
        k += 1
    return a * (math.pi * z ** (-a) / math.sin(math.pi * a) - total)


# --------------------------------------------------------------------------- base
class FixedTimeSystem:
    """Behaviour shared by the systems below (no state; metadata are class attributes)."""

    name: ClassVar[str] = ""
    paper: ClassVar[str] = ""
    equation: ClassVar[str] = ""
    keys: ClassVar[tuple[str, ...]] = ()
    state: ClassVar[str] = "odd"
    kinks: ClassVar[tuple[float, ...]] = ()

    @property
    def target(self) -> float:
        """Level that counts as settled (0: exact fixed-time convergence)."""
        return 0.0

    @property
    def dim(self) -> int:
        """Dimension of the state the bound is about (1: the scalar field ``rhs``)."""
        return 1

    def rhs(self, x: ArrayLike) -> Array:  # pragma: no cover - overridden
        raise NotImplementedError

    def field(self, x: ArrayLike, switch: ArrayLike | None = None) -> Array:
        """The ``dim``-dimensional vector field on the last axis of ``x`` (systems with
        ``dim > 1``); ``switch`` overrides sgn(||x|| - 1) where exponents switch on a norm."""
        raise NotImplementedError(f"{self.name} has no vector form")

    def bound(self) -> float:  # pragma: no cover - overridden
        raise NotImplementedError

    def corrected_bound(self) -> float | None:
        """Our corrected bound where the printed one fails (None: none needed)."""
        return None

    def params(self) -> dict[str, Any]:
        """The parameters as a plain dict (JSON-friendly)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}  # type: ignore[arg-type]

    def _check_types(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            val = getattr(self, f.name)
            if isinstance(f.default, str):
                v.require(isinstance(val, str), f.name, f"be a string (got {val!r})", self.name)
            else:
                ok = not isinstance(val, (str, bool, type(None)))
                v.require(ok, f.name, f"be a real number (got {val!r})", self.name)


def _odd_exponents(src: str, **kw: Any) -> None:
    for k, val in kw.items():
        v.odd_positive_integer(k, val, src)


def _check_mnpq(src: str, i: str, m: Any, n: Any, p: Any, q: Any, lower: float) -> None:
    """The exponent rules shared by eq. (11), (33) and (38): m_i, n_i, p_i, q_i positive odd,
    m_i > n_i and lower * q_i < p_i < q_i (lower = 1/2, or 3/4 for eq. 33)."""
    _odd_exponents(src, **{f"m{i}": m, f"n{i}": n, f"p{i}": p, f"q{i}": q})
    v.require(m > n, f"m{i}/n{i}", f"satisfy m{i} > n{i} (got {m}/{n})", src)
    rule = f"q{i}/2" if lower == 0.5 else f"3/4 q{i}"
    v.require(lower * q < p < q, f"p{i}/q{i}", f"satisfy {rule} < p{i} < q{i} (got {p}/{q})", src)


def _check_dim(n: Any, src: str) -> None:
    ok = not isinstance(n, bool) and float(n).is_integer() and n >= 1
    v.require(ok, "n", f"be a positive integer (got {n})", src)


# --------------------------------------------------------------------------- space manipulator
@pytree_dataclass
class SmTheorem1(FixedTimeSystem):
    """Fast fixed-time stable system, Theorem 1, eq. (11):
    x' = -N(x) (c1 sig^{1+sigma0}(x) + c2 sig^{lambda0}(x)).

    On |x| >= 1: -N (c1 + c2) sig^{1 + m0/n0}(x); on |x| < 1:
    -N (c1 sig^{p0/q0}(x) + c2 sig^{2 p0/q0 - 1}(x)). Defaults: the paper gives no numbers
    for Theorem 1; we take Table 2's analogous surface values (m1, n1, p1, q1, k_a, k_b,
    s_m, s_n, s_r).
    """

    m0: int = 9  # positive odd integer, m0 > n0 (Table 2, m1)
    n0: int = 7  # positive odd integer (Table 2, n1)
    p0: int = 15  # positive odd integer, q0/2 < p0 < q0 (Table 2, p1)
    q0: int = 17  # positive odd integer (Table 2, q1)
    c1: float = 0.8  # > 0 (Table 2, k_a)
    c2: float = 0.6  # > 0 (Table 2, k_b)
    s_a: float = 0.5  # > 0, N in [1, 1 + s_a) (Table 2, s_m)
    s_b: float = 0.5  # > 0 (Table 2, s_n)
    s_c: float = 1.0  # > 0, exponent of |x| in N on |x| >= 1 (Table 2, s_r)

    name: ClassVar[str] = "sm-theorem1"
    paper: ClassVar[str] = SM
    equation: ClassVar[str] = "Theorem 1, eq. (11); bound eq. (12)/(17)"
    keys: ClassVar[tuple[str, ...]] = ("m0", "n0", "p0", "q0", "c1", "c2", "s_a", "s_b", "s_c")
    kinks: ClassVar[tuple[float, ...]] = (1.0,)

    def __post_init__(self) -> None:
        src = "Theorem 1 eq. (11)"
        self._check_types()
        _check_mnpq(src, "0", self.m0, self.n0, self.p0, self.q0, 0.5)
        for k in ("c1", "c2", "s_a", "s_b", "s_c"):
            v.positive(k, getattr(self, k), src)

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


@pytree_dataclass
class SmFTSS1(FixedTimeSystem):
    """FTSS1 of Remark 2 (Zuo): x' = -c1 sig^{m0/n0}(x) - c2 sig^{p0/q0}(x).

    With W = |x|^{1 - p0/q0} the settling time is q0/(q0-p0) int_0^{W0} dW/(c1 W^zeta + c2),
    zeta = 1 + (m0-n0) q0 / (n0 (q0-p0)) on BOTH W < 1 and W > 1 (eq. 18 prints zeta = 1
    for FTSS1, which is wrong). s_a, s_b, s_c are accepted (same keys as Theorem 1) and
    unused.
    """

    m0: int = 9
    n0: int = 7
    p0: int = 15
    q0: int = 17
    c1: float = 0.8
    c2: float = 0.6
    s_a: float = 0.5  # unused
    s_b: float = 0.5  # unused
    s_c: float = 1.0  # unused

    name: ClassVar[str] = "sm-ftss1"
    paper: ClassVar[str] = SM
    equation: ClassVar[str] = "Remark 2, FTSS1 (Zuo); bound n0/(c1(m0-n0)) + q0/(c2(q0-p0))"
    keys: ClassVar[tuple[str, ...]] = SmTheorem1.keys

    def __post_init__(self) -> None:
        SmTheorem1.__post_init__(self)  # type: ignore[arg-type]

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


@pytree_dataclass
class SmFTSS2(FixedTimeSystem):
    """FTSS2 of Remark 2 (Ni): x' = -c1 sig^{1/2 + m0/(2n0) + (m0/(2n0) - 1/2) sgn(|x|-1)}(x)
    - c2 sig^{p0/q0}(x), i.e. exponent m0/n0 on |x| > 1 and 1 on |x| < 1.

    Eq. (18) with zeta = 1 + (m0-n0) q0/(n0 (q0-p0)) is exact for FTSS2.
    """

    m0: int = 9
    n0: int = 7
    p0: int = 15
    q0: int = 17
    c1: float = 0.8
    c2: float = 0.6
    s_a: float = 0.5  # unused
    s_b: float = 0.5  # unused
    s_c: float = 1.0  # unused

    name: ClassVar[str] = "sm-ftss2"
    paper: ClassVar[str] = SM
    equation: ClassVar[str] = "Remark 2, FTSS2 (Ni), eq. (18); bound = sup of exact eq. (18)"
    keys: ClassVar[tuple[str, ...]] = SmTheorem1.keys
    kinks: ClassVar[tuple[float, ...]] = (1.0,)

    def __post_init__(self) -> None:
        SmTheorem1.__post_init__(self)  # type: ignore[arg-type]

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
        _check_mnpq(src, "1", self.m1, self.n1, self.p1, self.q1, 0.75)
        for k in ("k_a", "k_b", "s_m", "s_n", "s_r"):
            v.positive(k, getattr(self, k), src)
        _check_dim(self.n, "eq. (32), e1 in R^n")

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
            * _one_minus_log1p_over(self.k_a / self.k_b)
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
        _check_mnpq(src, "2", self.m2, self.n2, self.p2, self.q2, 0.5)
        for k in ("gamma1", "gamma2", "ss_m", "ss_n", "ss_r"):
            v.positive(k, getattr(self, k), src)
        v.nonnegative("gamma3", self.gamma3, src)
        _check_dim(self.n, "eq. (38), s in R^n")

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
        return self.q2 / (2 * (self.q2 - self.p2) * g1) * _one_minus_log1p_over(g1 / g2)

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


@pytree_dataclass
class InvariantRay(FixedTimeSystem):
    """The radial motion r = ||x|| of an n-dim system (``dim > 1``, field odd in every
    component and symmetric under permutations, as eq. 38 and 42) along the invariant ray
    x = r d, d = (1, ..., 1, 0, ..., 0)/sqrt(k) with k equal nonzero components:
    r' = d . field(r d). Its settling time is the n-dim one from x0 = r0 d, exactly (scalar
    quadrature, no simulation)."""

    system: Any = None  # a FixedTimeSystem with dim > 1 and field()
    k: int = static_field(default=1)  # number of equal nonzero components, 1..dim

    name: ClassVar[str] = "invariant-ray"
    equation: ClassVar[str] = "radial speed of an n-dim field on a k-equal-components ray"
    kinks: ClassVar[tuple[float, ...]] = (1.0,)

    def direction(self) -> Array:
        n = self.system.dim
        return jnp.where(jnp.arange(n) < self.k, 1.0 / math.sqrt(self.k), 0.0)

    def rhs(self, x: ArrayLike) -> Array:
        r = jnp.asarray(x)
        d = self.direction()
        return jnp.sum(self.system.field(r[..., None] * d) * d, axis=-1)

    def bound(self) -> float:
        return float(self.system.bound())


# --------------------------------------------------------------------------- arm
@pytree_dataclass
class ArmLemma1(FixedTimeSystem):
    """Lemma 1, eq. (12) with equality: V' = -kappa V^g1 - varsigma V^g2 + varpi.

    varpi = 0: exact, bound eq. (13), target 0. varpi > 0: practical. The right side
    vanishes at V* (``residual_level``); V reaches the band
    V_b = min{(varpi/((1-eps) kappa))^{1/g1}, (varpi/((1-eps) varsigma))^{1/g2}} > V*
    (``target``) within eq. (13) / eps (quadrotor Lemma 1 with k = 1; eq. 13 as printed
    is not a bound when varpi > 0).
    """

    kappa: float = 1.0  # > 0
    varsigma: float = 1.0  # > 0
    gamma1: float = 0.5  # in (0, 1)
    gamma2: float = 2.0  # > 1
    varpi: float = 0.0  # >= 0
    eps: float = 0.5  # in (0, 1), band parameter used only when varpi > 0

    name: ClassVar[str] = "arm-lemma1"
    paper: ClassVar[str] = ARM
    equation: ClassVar[str] = "Lemma 1, eq. (12); bound eq. (13) (divided by eps if varpi > 0)"
    keys: ClassVar[tuple[str, ...]] = ("kappa", "varsigma", "gamma1", "gamma2", "varpi", "eps")
    state: ClassVar[str] = "lyapunov"

    def __post_init__(self) -> None:
        src = "Lemma 1 eq. (12)"
        self._check_types()
        v.positive("kappa", self.kappa, src)
        v.positive("varsigma", self.varsigma, src)
        v.in_open("gamma1", self.gamma1, 0.0, 1.0, src)
        v.in_open("gamma2", self.gamma2, 1.0, math.inf, src)
        v.nonnegative("varpi", self.varpi, src)
        v.in_open("eps", self.eps, 0.0, 1.0, "practical band, quadrotor Lemma 1 (eq. 10)")

    def rhs(self, x: ArrayLike) -> Array:
        """Eq. (12) with equality."""
        V = jnp.asarray(x)
        return (
            -self.kappa * abs_pow(V, self.gamma1)
            - self.varsigma * abs_pow(V, self.gamma2)
            + self.varpi
        )

    @property
    def target(self) -> float:
        if self.varpi == 0:
            return 0.0
        w = self.varpi / (1 - self.eps)
        return min((w / self.kappa) ** (1 / self.gamma1), (w / self.varsigma) ** (1 / self.gamma2))

    def residual_level(self) -> float:
        """V* > 0 where the right side vanishes (0 if varpi = 0); never reached."""
        if self.varpi == 0:
            return 0.0
        g = lambda V: self.kappa * V**self.gamma1 + self.varsigma * V**self.gamma2 - self.varpi
        lo, hi = 0.0, max(1.0, self.target)
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if g(mid) < 0 else (lo, mid)
        return 0.5 * (lo + hi)

    def bound(self) -> float:
        """Eq. (13): 1/(kappa (1-g1)) + 1/(varsigma (g2-1)); divided by eps if varpi > 0."""
        t = 1 / (self.kappa * (1 - self.gamma1)) + 1 / (self.varsigma * (self.gamma2 - 1))
        return t if self.varpi == 0 else t / self.eps


def arm_phi(
    K3: float, K4: float, beta1: float, beta2: float, lam: float, N: float
) -> tuple[float, float]:
    """phi2, phi3 after eq. (34) in the true-model case (no weight-error terms):
    phi2 = K3 / (lam/2)^{(1+b1)/2}, phi3 = K4 N^{(1-b2)/2} / (lam/2)^{(1+b2)/2}, where the
    paper puts lam = lambda_min(M); V = 1/2 S^T M S <= lambda_max(M)/2 |S|^2 needs lambda_max.
    """
    phi2 = K3 / (0.5 * lam) ** ((1 + beta1) / 2)
    phi3 = K4 * N ** ((1 - beta2) / 2) / (0.5 * lam) ** ((1 + beta2) / 2)
    return phi2, phi3


def arm_inertia_eig_extremes(L1: Any, L2: Any, L3: Any) -> tuple[Array, Array]:
    """(inf_q lambda_min(M(q)), sup_q lambda_max(M(q))) for the arm's
    M = [[L1 + L2 + 2 L3 c, L2 + L3 c], [L2 + L3 c, L2]], c = cos q2 (Sec. IV), exactly.

    M = A + c B is affine in c in [-1, 1]; lambda_max(A + c B) is convex in c and
    lambda_min concave (max/min of the Rayleigh quotient, affine in c), so both extremes
    sit at c = +-1 (q2 = 0, pi), where the 2x2 eigenvalues are tr/2 +- sqrt((tr/2)^2 - det).
    """
    c = jnp.array([1.0, -1.0])
    m11, m12, m22 = L1 + L2 + 2 * L3 * c, L2 + L3 * c, L2
    half_tr = 0.5 * (m11 + m22)
    root = jnp.hypot(0.5 * (m11 - m22), m12)
    return jnp.min(half_tr - root), jnp.max(half_tr + root)


@pytree_dataclass
class ArmT1(FixedTimeSystem):
    """Reaching phase, comparison system of eq. (34) with zeta_2 = 0 (true model, no RBFNN
    weight errors): V' = -phi2 V^{(1+beta1)/2} - phi3 V^{(1+beta2)/2}; bound eq. (35).

    ``eig`` selects the eigenvalue of M in phi2, phi3: "min" as printed, "max" as the
    inequality V <= lambda_max(M)/2 |S|^2 requires. lambda_min(M), lambda_max(M) are the
    inf/sup over q of the eigenvalues of the model in use, M(q2) with lumped parameters
    L1, L2, L3 (:func:`arm_inertia_eig_extremes`). Defaults: Sec. IV (K3 = 50,
    lambda_min(K4) = 2, beta1 = 0.5, beta2 = 2, N = 2, L = [2.9, 0.76, 0.87]).
    """

    K3: float = 50.0  # lambda_min(K3), Sec. IV
    K4: float = 2.0  # lambda_min(K4) = min(2, 5), Sec. IV
    beta1: float = 0.5  # in (0, 1), Sec. IV
    beta2: float = 2.0  # > 1, Sec. IV
    N: int = 2  # number of joints
    L1: float = 2.9  # kg m^2, M11 = L1 + L2 + 2 L3 cos q2 (Sec. IV, ArmParams.L[0])
    L2: float = 0.76  # kg m^2, M22 (Sec. IV, ArmParams.L[1])
    L3: float = 0.87  # kg m^2, M12 = L2 + L3 cos q2 (Sec. IV, ArmParams.L[2])
    eig: str = static_field(default="min")  # "min" (paper) or "max" (correct direction)

    name: ClassVar[str] = "arm-T1"
    paper: ClassVar[str] = ARM
    equation: ClassVar[str] = "Theorem 1 stage 1, eq. (34); bound eq. (35)"
    keys: ClassVar[tuple[str, ...]] = ("K3", "K4", "beta1", "beta2", "N", "L1", "L2", "L3", "eig")
    state: ClassVar[str] = "lyapunov"

    def __post_init__(self) -> None:
        src = "eq. (25)/(34)"
        self._check_types()
        v.positive("K3", self.K3, src)
        v.positive("K4", self.K4, src)
        v.in_open("beta1", self.beta1, 0.0, 1.0, src)
        v.in_open("beta2", self.beta2, 1.0, math.inf, src)
        for k in ("L1", "L2", "L3"):
            v.positive(k, getattr(self, k), "Sec. IV")
        v.require(
            self.L1 * self.L2 > self.L3**2,
            "L1 L2",
            f"exceed L3^2 (M(q) positive definite; got {self.L1 * self.L2:.4g} <= "
            f"{self.L3**2:.4g})",
            "eq. (1)",
        )
        ok = float(self.N).is_integer() and self.N >= 1
        v.require(ok, "N", f"be a positive integer (got {self.N})", "Lemma 2 eq. (15)")
        v.require(self.eig in ("min", "max"), "eig", f'be "min" or "max" (got {self.eig!r})', src)

    @classmethod
    def from_lumped(cls, L: Any, **kw: Any) -> ArmT1:
        """From the arm's lumped parameters L = (L1, ..., L5) (``ArmParams.L``)."""
        return cls(L1=float(L[0]), L2=float(L[1]), L3=float(L[2]), **kw)

    @property
    def lambda_min_M(self) -> Array:
        """inf over q of lambda_min(M(q)) for L1, L2, L3 (exact, closed form)."""
        return arm_inertia_eig_extremes(self.L1, self.L2, self.L3)[0]

    @property
    def lambda_max_M(self) -> Array:
        """sup over q of lambda_max(M(q)) for L1, L2, L3 (exact, closed form)."""
        return arm_inertia_eig_extremes(self.L1, self.L2, self.L3)[1]

    def phi(self) -> tuple[Any, Any]:
        """(phi2, phi3) after eq. (34) with the selected eigenvalue."""
        lam = self.lambda_min_M if self.eig == "min" else self.lambda_max_M
        return arm_phi(self.K3, self.K4, self.beta1, self.beta2, lam, self.N)

    def rhs(self, x: ArrayLike) -> Array:
        """Comparison system of eq. (34) with zeta_2 = 0."""
        V = jnp.asarray(x)
        phi2, phi3 = self.phi()
        return -phi2 * abs_pow(V, (1 + self.beta1) / 2) - phi3 * abs_pow(V, (1 + self.beta2) / 2)

    def bound(self) -> float:
        """Eq. (35): T1 = 2/(phi2 (1-beta1)) + 2/(phi3 (beta2-1))."""
        phi2, phi3 = self.phi()
        return float(2 / (phi2 * (1 - self.beta1)) + 2 / (phi3 * (self.beta2 - 1)))


@pytree_dataclass
class ArmT2(FixedTimeSystem):
    """Sliding phase, eq. (36) for |e| > theta: e' = -K1 sig^rho(e) - K2 sig^alpha(e).

    Settling means reaching the band |e| <= theta (target = theta); eq. (36) is used on
    the whole line (eq. 39 inside the band is not needed to reach it). Defaults: Sec. IV.
    """

    K1: float = 5.0  # Sec. IV
    K2: float = 5.0  # Sec. IV
    rho: float = 0.7  # in (0, 1); the paper sets rho = 1 - theta (Sec. IV)
    alpha: float = 1.9  # > 1 (Sec. IV)
    theta: float = 0.3  # band radius, 0 < theta < exp(-1) (Sec. III-C, Sec. IV)

    name: ClassVar[str] = "arm-T2"
    paper: ClassVar[str] = ARM
    equation: ClassVar[str] = "Theorem 1 stage 2, eq. (36)-(37); bound eq. (38)"
    keys: ClassVar[tuple[str, ...]] = ("K1", "K2", "rho", "alpha", "theta")

    def __post_init__(self) -> None:
        src = "eq. (20)/(36)"
        self._check_types()
        v.positive("K1", self.K1, src)
        v.positive("K2", self.K2, src)
        v.in_open("rho", self.rho, 0.0, 1.0, src)
        v.in_open("alpha", self.alpha, 1.0, math.inf, src)
        v.in_open("theta", self.theta, 0.0, math.exp(-1), "Theorem 1 stage 2, after eq. (40)")

    def rhs(self, x: ArrayLike) -> Array:
        """Eq. (36)."""
        e = jnp.asarray(x)
        return -self.K1 * sig(e, self.rho) - self.K2 * sig(e, self.alpha)

    @property
    def target(self) -> float:
        return float(self.theta)

    def bound(self) -> float:
        """Eq. (38) as printed: 1/(K1 (1-rho)) + 1/(K2 (alpha-1))."""
        return 1 / (self.K1 * (1 - self.rho)) + 1 / (self.K2 * (self.alpha - 1))

    def bound_lemma1(self) -> float:
        """Lemma 1 (eq. 13) applied to eq. (37), V1 = e^2:
        kappa = 2 K1, g1 = (1+rho)/2, varsigma = 2 K2, g2 = (1+alpha)/2 (equals eq. 38)."""
        return 1 / (2 * self.K1 * (1 - (1 + self.rho) / 2)) + 1 / (
            2 * self.K2 * ((1 + self.alpha) / 2 - 1)
        )


# --------------------------------------------------------------------------- UVMS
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
        _odd_exponents(src, p=self.p, q=self.q, r=self.r)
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
        _check_dim(self.n, "L71, s in R^n")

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


# --------------------------------------------------------------------------- quadrotor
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


SYSTEMS: dict[str, type] = {
    cls.name: cls
    for cls in (
        SmTheorem1,
        SmFTSS1,
        SmFTSS2,
        SmObserver,
        SmSliding,
        SmReaching,
        ArmLemma1,
        ArmT1,
        ArmT2,
        UvmsLemma1,
        UvmsReaching,
        QuadrotorLemma1,
    )
}


def make_system(name: str, **params: Any) -> FixedTimeSystem:
    """Build a registered system by name; unknown names are refused with the choices."""
    if name not in SYSTEMS:
        raise KeyError(f"unknown system {name!r}; valid: {', '.join(SYSTEMS)}")
    return SYSTEMS[name](**params)
