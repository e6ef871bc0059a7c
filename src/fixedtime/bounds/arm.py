"""Theorems of the manipulator admittance paper (RBFNN): Lemma 1 (eq. 12-13) and the
reaching (eq. 34-35) and sliding (eq. 36-38) phases of Theorem 1, with the inertia
eigenvalue extremes they need."""

from __future__ import annotations

import math
from typing import Any, ClassVar

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from fixedtime.bounds.base import (
    FixedTimeSystem,
    register,
)
from fixedtime.core import validate as v
from fixedtime.core.functions import abs_pow, sig
from fixedtime.core.pytree import pytree_dataclass, static_field

ARM = "manipulator-admittance-rbfnn"


@register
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


@register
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


@register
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
