"""Baselines of the space manipulator comparison (Sec. 4.2): FTSMC (eq. 46-47) and
ANFTSMC (eq. 48-49), parameters of Table 3.

space-manipulator-dobftsmc, Sec. 4.2. Errors e1 = q - q_d, e2 = q' - q_d' (eq. 10);
H0, C0 q' from the controller's model (as DOBFTSMC). Per joint i.

FTSMC, after Ref. [33] (Zuo's nonsingular fixed-time surface; FTSS1 of Remark 2)::

    k       = m1/n1 - p1/q1 (> 1; its numerator is even, so e^k = |e|^k)
    sigma_i = 1 / (alpha_1i |e1i|^k + beta_1i)
    Phi_i   = -alpha_1i k sig^{k-1}(e1i) sigma_i^2 e2i       (= sigma_i')
    s       = e1 + sig^{q1/p1}(sigma e2)                                           (46)
    u1      = C0 q' + H0 q_d'' - H0 zeta sat(s) - H0 sigma^-1 Phi e2
              - (p1/q1) H0 sigma^{-q1/p1} sig^{2 - q1/p1}(e2)
    u2      = -(p1/q1) H0 sigma^{-q1/p1} (gamma_a sig^{m2/n2}(s) + gamma_b sig^{p2/q2}(s))

The printed term (p1/q1) sigma^-1 diag(|sigma_i e2i|^{1-q1/p1}) e2 equals
(p1/q1) sigma^{-q1/p1} sig^{2-q1/p1}(e2), written so (no 0 to a negative power). Then
s' = |e2|^{q1/p1-1} [(q1/p1) sigma^{q1/p1} (f_dis - zeta sat(s))
     - gamma_a sig^{m2/n2}(s) - gamma_b sig^{p2/q2}(s)] and on s = 0,
e2 = -alpha_1 sig^{m1/n1}(e1) - beta_1 sig^{p1/q1}(e1) (FTSS1). sat is eq. (47).

ANFTSMC, after Ref. [34] (Ni's fast fixed-time system; FTSS2 of Remark 2)::

    alpha1  = 1/2 + m1/(2n1) + (m1/(2n1) - 1/2) sgn(||e1|| - 1)   (m1/n1 outside, 1 inside)
    alpha2  = 1/2 + m2/(2n2) + (m2/(2n2) - 1/2) sgn(||s|| - 1)
    s_rho_i = l1 e + l2 e^2 sgn(e) if s_bar_i != 0 and |e1i| < eps0, else sig^{p1/q1}(e1i)
              l1 = (2 - p1/q1) eps0^{p1/q1-1}, l2 = (p1/q1 - 1) eps0^{p1/q1-2}        (49)
    s_bar   = e2 + K_a sig^{alpha1}(e1) + K_b sig^{p1/q1}(e1)
    s       = e2 + K_a sig^{alpha1}(e1) + K_b s_rho(e1)                                (48)
    u1      = C0 q' + H0 q_d'' - H0 (alpha1 K_a diag(|e1i|^{alpha1-1}) e2 + K_b s_rho')
    u2      = -H0 (gamma_a sig^{alpha2}(s) + gamma_b sig^{p2/q2}(s)) - H0 k eta_hat tanh(s/eps)
    eta_hat' = k s^T tanh(s/eps)

so s' = -(gamma_a sig^{alpha2}(s) + gamma_b sig^{p2/q2}(s)) - k eta_hat tanh(s/eps) + f_dis.
Decisions on garbled parts: docs/assumptions.md (space_controllers).
"""

from __future__ import annotations

from typing import Any, ClassVar

import jax
import jax.numpy as jnp
from jax import Array

from fixedtime.controllers.contract import StatelessController
from fixedtime.controllers.space_dobftsmc import SpaceManipulatorModel, safe_norm
from fixedtime.core.blocks import SignalInfo
from fixedtime.core.functions import abs_pow, sat_boundary_layer, sig
from fixedtime.core.pytree import pytree_dataclass
from fixedtime.core.validate import length, nonnegative, odd_positive_integer, positive, require
from fixedtime.references.joint import JointReference

__all__ = ["ANFTSMC", "ANFTSMCGains", "FTSMC", "FTSMCGains", "anftsmc_surface", "ftsmc_surface"]


def _concrete(obj: object) -> bool:
    return not any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(obj))


def _odd(src: str, obj: Any, names: tuple[str, ...]) -> None:
    for k in names:
        odd_positive_integer(k, getattr(obj, k), src)


# ----------------------------------------------------------------------------- FTSMC
@pytree_dataclass
class FTSMCGains:
    """Eq. (46)-(47). Defaults: Table 3 (FTSMC)."""

    m1: int = 9  # Table 3
    n1: int = 5  # Table 3
    p1: int = 7  # Table 3
    q1: int = 9  # Table 3
    m2: int = 5  # Table 3
    n2: int = 3  # Table 3
    p2: int = 5  # Table 3
    q2: int = 9  # Table 3
    gamma_a: float = 2.0  # gamma_alpha, Table 3
    gamma_b: float = 2.0  # gamma_beta, Table 3
    alpha1: tuple[float, ...] = (1.5, 1.8, 1.5, 1.6, 1.8, 1.8, 1.2)  # Table 3
    beta1: tuple[float, ...] = (0.8, 1.2, 1.2, 1.0, 0.8, 1.0, 1.2)  # Table 3
    zeta: float = 0.8  # Table 3
    eps0: float = 0.01  # boundary layer of eq. (47), Table 3

    def __post_init__(self) -> None:
        if not _concrete(self):
            return
        src = "eq. (46)"
        _odd(src, self, ("m1", "n1", "p1", "q1", "m2", "n2", "p2", "q2"))
        require(self.m1 > self.n1, "m1/n1", f"be > 1 (got {self.m1}/{self.n1})", src)
        require(self.m2 > self.n2, "m2/n2", f"be > 1 (got {self.m2}/{self.n2})", src)
        require(
            0.5 < self.p1 / self.q1 < 1,
            "p1/q1",
            f"lie in (1/2, 1) (got {self.p1}/{self.q1})",
            src,
        )
        require(0 < self.p2 / self.q2 < 1, "p2/q2", f"lie in (0, 1) (got {self.p2}/{self.q2})", src)
        require(
            self.m1 / self.n1 - self.p1 / self.q1 > 1,
            "m1/n1 - p1/q1",
            f"be > 1 (got {self.m1 / self.n1 - self.p1 / self.q1:.4g})",
            src,
        )
        length("beta1", self.beta1, len(tuple(self.alpha1)), src)
        positive("alpha1", self.alpha1, src)
        positive("beta1", self.beta1, src)
        for k in ("gamma_a", "gamma_b", "zeta"):
            positive(k, getattr(self, k), src)
        positive("eps0", self.eps0, "eq. (47)")

    @property
    def n_joints(self) -> int:
        return len(tuple(self.alpha1))


def ftsmc_surface(g: FTSMCGains, e1: Array, e2: Array) -> dict[str, Array]:
    """sigma, Phi (= sigma'), s of eq. (46)."""
    k = g.m1 / g.n1 - g.p1 / g.q1
    a1 = jnp.asarray(g.alpha1, dtype=float)
    b1 = jnp.asarray(g.beta1, dtype=float)
    sigma = 1.0 / (a1 * abs_pow(e1, k) + b1)
    Phi = -a1 * k * sig(e1, k - 1) * sigma**2 * e2
    s = e1 + sig(sigma * e2, g.q1 / g.p1)
    return {"sigma": sigma, "Phi": Phi, "s": s}


@pytree_dataclass
class FTSMC(StatelessController):
    """Fixed-time terminal SMC baseline, eq. (46) with sat of eq. (47) for sgn; stateless."""

    gains: FTSMCGains = FTSMCGains()
    model: Any = SpaceManipulatorModel()

    signal_info: ClassVar[dict[str, SignalInfo]] = {
        "s": SignalInfo("rad", None, "sliding variable s, eq. (46)"),
        "norm_s": SignalInfo("rad", None, "||s||"),
        "u1": SignalInfo("N m", None, "eq. (46) u1"),
        "u2": SignalInfo("N m", None, "eq. (46) u2"),
    }

    def __post_init__(self) -> None:
        n = getattr(self.model, "n_joints", None)
        if n is not None:
            require(self.gains.n_joints == n, "alpha1", f"have {n} entries (joints)", "eq. (46)")

    def output(
        self, t: Array, z: tuple, y: Any, ref: JointReference
    ) -> tuple[Array, dict[str, Array]]:
        g = self.gains
        e1 = y.q - ref.q
        e2 = y.qdot - ref.qdot
        H0 = self.model.inertia(y.q)
        c0 = self.model.bias(y.q, y.qdot)
        sf = ftsmc_surface(g, e1, e2)
        sigma, s = sf["sigma"], sf["s"]
        r = g.p1 / g.q1
        w = sigma ** (-g.q1 / g.p1)
        v1 = (
            ref.qddot
            - g.zeta * sat_boundary_layer(s, g.eps0)
            - sf["Phi"] * e2 / sigma
            - r * w * sig(e2, 2 - g.q1 / g.p1)
        )
        u1 = c0 + H0 @ v1
        u2 = -H0 @ (r * w * (g.gamma_a * sig(s, g.m2 / g.n2) + g.gamma_b * sig(s, g.p2 / g.q2)))
        return u1 + u2, {"s": s, "norm_s": safe_norm(s), "u1": u1, "u2": u2}


# ----------------------------------------------------------------------------- ANFTSMC
@pytree_dataclass
class ANFTSMCGains:
    """Eq. (48)-(49). Defaults: Table 3 (ANFTSMC); eta0 not given (0)."""

    m1: int = 9  # Table 3
    n1: int = 7  # Table 3
    p1: int = 11  # Table 3
    q1: int = 13  # Table 3
    m2: int = 9  # Table 3
    n2: int = 7  # Table 3
    p2: int = 9  # Table 3
    q2: int = 13  # Table 3
    gamma_a: float = 0.8  # Table 3
    gamma_b: float = 1.5  # Table 3
    k: float = 2.8  # adaptation / robust gain, Table 3
    K_a: tuple[float, ...] = (0.6, 0.8, 1.0, 0.8, 1.2, 0.8, 0.8)  # diagonal, Table 3
    K_b: tuple[float, ...] = (0.8, 1.2, 1.2, 1.0, 0.8, 1.0, 1.0)  # diagonal, Table 3
    eps0: float = 0.001  # patch half-width of eq. (49), Table 3
    eps: float = 0.01  # tanh width, Table 3
    eta0: float = 0.0  # eta_hat(0): not given (ours)

    def __post_init__(self) -> None:
        if not _concrete(self):
            return
        src = "eq. (48)"
        _odd(src, self, ("m1", "n1", "p1", "q1", "m2", "n2", "p2", "q2"))
        require(self.m1 > self.n1, "m1/n1", f"be > 1 (got {self.m1}/{self.n1})", src)
        require(self.m2 > self.n2, "m2/n2", f"be > 1 (got {self.m2}/{self.n2})", src)
        require(0 < self.p1 / self.q1 < 1, "p1/q1", f"lie in (0, 1) (got {self.p1}/{self.q1})", src)
        require(0 < self.p2 / self.q2 < 1, "p2/q2", f"lie in (0, 1) (got {self.p2}/{self.q2})", src)
        length("K_b", self.K_b, len(tuple(self.K_a)), src)
        positive("K_a", self.K_a, src + " (positive definite)")
        positive("K_b", self.K_b, src + " (positive definite)")
        for name in ("gamma_a", "gamma_b", "k", "eps"):
            positive(name, getattr(self, name), src)
        positive("eps0", self.eps0, "eq. (49)")
        nonnegative("eta0", self.eta0, src)

    @property
    def n_joints(self) -> int:
        return len(tuple(self.K_a))


def _switch_exponent(x_norm: Array, m: int, n: int) -> Array:
    """1/2 + m/(2n) + (m/(2n) - 1/2) sgn(x - 1): m/n above 1, 1 below (eq. 48-49)."""
    r = m / (2 * n)
    return 0.5 + r + (r - 0.5) * jnp.sign(x_norm - 1.0)


def _s_rho(e: Array, r: float, eps0: float, mask: Array) -> Array:
    """Eq. (49): the quadratic patch (value and slope continuous) where ``mask``."""
    l1 = (2 - r) * eps0 ** (r - 1)
    l2 = (r - 1) * eps0 ** (r - 2)
    e_safe = jnp.where(mask, eps0, e)
    return jnp.where(mask, l1 * e + l2 * e * e * jnp.sign(e), sig(e_safe, r))


def anftsmc_surface(g: ANFTSMCGains, e1: Array, e2: Array) -> dict[str, Array]:
    """alpha1, s_bar, s (eq. 48) and the time derivative of its e1 part."""
    r = g.p1 / g.q1
    Ka = jnp.asarray(g.K_a, dtype=float)
    Kb = jnp.asarray(g.K_b, dtype=float)
    a1 = _switch_exponent(safe_norm(e1), g.m1, g.n1)
    sb = e2 + Ka * sig(e1, a1) + Kb * sig(e1, r)
    mask = (sb != 0) & (jnp.abs(e1) < g.eps0)
    rho, rho_dot = jax.jvp(lambda e: _s_rho(e, r, g.eps0, mask), (e1,), (e2,))
    # d/dt sig^{alpha1}(e1) = alpha1 |e1|^{alpha1-1} e2 (alpha1 piecewise constant)
    pw = jnp.where(a1 == 1.0, 1.0, abs_pow(e1, a1 - 1.0))
    offset_dot = a1 * Ka * pw * e2 + Kb * rho_dot
    return {
        "alpha1": a1,
        "s_bar": sb,
        "s": sb - Kb * sig(e1, r) + Kb * rho,
        "offset_dot": offset_dot,
    }


@pytree_dataclass
class ANFTSMC:
    """Adaptive nonsingular fast terminal SMC baseline, eq. (48)-(49); z = eta_hat."""

    gains: ANFTSMCGains = ANFTSMCGains()
    model: Any = SpaceManipulatorModel()

    signal_info: ClassVar[dict[str, SignalInfo]] = {
        "s": SignalInfo("rad/s", None, "sliding variable s, eq. (48)"),
        "norm_s": SignalInfo("rad/s", None, "||s||"),
        "eta_hat": SignalInfo("", None, "adaptive gain eta_hat, eq. (48)"),
        "u1": SignalInfo("N m", None, "eq. (48) u1"),
        "u2": SignalInfo("N m", None, "eq. (48) u2"),
    }

    def __post_init__(self) -> None:
        n = getattr(self.model, "n_joints", None)
        if n is not None:
            require(self.gains.n_joints == n, "K_a", f"have {n} entries (joints)", "eq. (48)")

    def init(self, t0: Array, y0: Any, ref0: JointReference) -> Array:
        return jnp.asarray(self.gains.eta0, dtype=float)

    def output(
        self, t: Array, z: Array, y: Any, ref: JointReference
    ) -> tuple[Array, dict[str, Array]]:
        g = self.gains
        e1 = y.q - ref.q
        e2 = y.qdot - ref.qdot
        H0 = self.model.inertia(y.q)
        c0 = self.model.bias(y.q, y.qdot)
        sf = anftsmc_surface(g, e1, e2)
        s = sf["s"]
        a2 = _switch_exponent(safe_norm(s), g.m2, g.n2)
        u1 = c0 + H0 @ (ref.qddot - sf["offset_dot"])
        reach = g.gamma_a * sig(s, a2) + g.gamma_b * sig(s, g.p2 / g.q2)
        u2 = -H0 @ (reach + g.k * z * jnp.tanh(s / g.eps))
        return u1 + u2, {"s": s, "norm_s": safe_norm(s), "eta_hat": z, "u1": u1, "u2": u2}

    def derivative(self, t: Array, z: Array, y: Any, ref: JointReference, u_applied: Array):
        s = anftsmc_surface(self.gains, y.q - ref.q, y.qdot - ref.qdot)["s"]
        return self.gains.k * s @ jnp.tanh(s / self.gains.eps)
