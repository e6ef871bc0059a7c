"""Fixed-time disturbance observer (FTDO), uvms-ftdo-ismc L61-L66, and URED-type differentiator.

For each channel (element-wise; gains scalar or one per channel), with the measured signal
v (the UVMS paper: v = e2, the task velocity error) and a known drift phi::

    eps1 = z1 - v
    z1'  = -kappa1 sig^g1(eps1) - kappa2 sig^g2(eps1) + z2 + phi                      (L64)
    z2'  = -kappa3 sig^(2 g1 - 1)(eps1) - kappa4 sig^(2 g2 - 1)(eps1)
           - kappa_cross sig^(g1 + g2 - 1)(eps1)                                        (L65)

z1 estimates v and z2 the unknown part of v' - phi (the lumped disturbance d of L51).
The paper's observer has kappa_cross = 0; a positive kappa_cross gives the cross term of
the uniform robust exact differentiator (Cruz-Zavala, Moreno and Fridman, IEEE TAC 56(11),
2011): with phi1 = sig^(1/2) + mu sig^(3/2), the URED's z2 injection h2 phi1' phi1 is this
block with gamma = (3/2, 1/2), kappa1 = h1 mu, kappa2 = h1, kappa3 = 3/2 h2 mu^2,
kappa4 = h2 / 2, kappa_cross = 2 h2 mu (:meth:`FTDO.from_ured`; equal to
:mod:`fixedtime.observers.ured` eq. 45, tested).

Exponents: gamma1 > 1 and 1/2 <= gamma2 < 1 (L66 prints 0 < gamma2 < 1, but
2 gamma2 - 1 < 0 would be a negative power of eps1, singular at eps1 = 0). Table 2's
gamma2 = 0.5 makes the kappa4 term kappa4 sign(eps1) (sig^0 = sign, sign(0) = 0).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from fixedtime.core.functions import sig
from fixedtime.core.pytree import pytree_dataclass, static_field
from fixedtime.core.validate import nonnegative, positive, require

__all__ = ["FTDO", "FTDOState", "ftdo_rhs"]

_SRC = "uvms-ftdo-ismc L66"


class FTDOState(NamedTuple):
    """z1 (estimate of v) and z2 (estimate of the disturbance / derivative), shape of v."""

    z1: Array
    z2: Array


def _concrete(obj: object) -> bool:
    return not any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(obj))


def ftdo_rhs(
    state: FTDOState,
    v: ArrayLike,
    phi: ArrayLike,
    kappa: tuple[ArrayLike, ArrayLike, ArrayLike, ArrayLike, ArrayLike],
    gamma1: float,
    gamma2: float,
) -> FTDOState:
    """(z1', z2') of L64-L65 plus the optional cross term; kappa = (k1, k2, k3, k4, k_cross)."""
    k1, k2, k3, k4, kc = (jnp.asarray(k, dtype=float) for k in kappa)
    eps = state.z1 - jnp.asarray(v)
    z1d = -k1 * sig(eps, gamma1) - k2 * sig(eps, gamma2) + state.z2 + jnp.asarray(phi)
    z2d = -k3 * sig(eps, 2 * gamma1 - 1) - k4 * sig(eps, 2 * gamma2 - 1)
    z2d = z2d - kc * sig(eps, gamma1 + gamma2 - 1)
    return FTDOState(z1=z1d, z2=z2d)


@pytree_dataclass
class FTDO:
    """Gains of L64-L65; defaults Table 2 (L121-L124). Exponents are static (structure, not
    data: exact fast powers); each gain a scalar or one value per channel."""

    kappa1: float | tuple[float, ...] = 5.0  # Table 2 kappa_1 = diag(5, ..., 5)
    kappa2: float | tuple[float, ...] = 5.0  # Table 2 kappa_2 = diag(5, ..., 5)
    kappa3: float | tuple[float, ...] = 10.0  # Table 2 kappa_3 = diag(10, ..., 10)
    kappa4: float | tuple[float, ...] = 10.0  # Table 2 kappa_4 = diag(10, ..., 10)
    gamma1: float = static_field(default=1.5)  # Table 2; > 1 (L66)
    gamma2: float = static_field(default=0.5)  # Table 2; in [1/2, 1) (L66, corrected)
    kappa_cross: float | tuple[float, ...] = 0.0  # URED cross term; 0 in the paper (ours)

    def __post_init__(self) -> None:
        if not _concrete(self):
            return
        for name in ("kappa1", "kappa2", "kappa3", "kappa4"):
            positive(f"FTDO.{name}", getattr(self, name), f"{_SRC} (positive definite diagonal)")
        nonnegative("FTDO.kappa_cross", self.kappa_cross, "URED cross term (Cruz-Zavala 2011)")
        g1, g2 = float(self.gamma1), float(self.gamma2)
        require(g1 > 1.0, "FTDO.gamma1", f"be > 1 (got {g1})", _SRC)
        require(
            0.5 <= g2 < 1.0,
            "FTDO.gamma2",
            f"lie in [1/2, 1) so that 2 gamma2 - 1 >= 0 (no negative power of eps1 at 0) "
            f"(got {g2})",
            f"{_SRC} (printed 0 < gamma2 < 1)",
        )

    @classmethod
    def from_ured(cls, h1: float, h2: float, mu: float) -> FTDO:
        """The URED of eq. (45) (space manipulator paper) as this block (module docstring)."""
        return cls(
            kappa1=h1 * mu,
            kappa2=h1,
            kappa3=1.5 * h2 * mu**2,
            kappa4=0.5 * h2,
            gamma1=1.5,
            gamma2=0.5,
            kappa_cross=2.0 * h2 * mu,
        )

    def init(self, v0: ArrayLike, z2_0: ArrayLike | None = None) -> FTDOState:
        """z1(0) = v(0) (eps1(0) = 0), z2(0) = z2_0 (default 0: no prior knowledge)."""
        v0 = jnp.asarray(v0, dtype=float)
        z2 = (
            jnp.zeros_like(v0)
            if z2_0 is None
            else jnp.asarray(z2_0, dtype=float) * jnp.ones_like(v0)
        )
        return FTDOState(z1=v0, z2=z2)

    def estimate(self, state: FTDOState) -> Array:
        """z2, the disturbance (or derivative) estimate."""
        return state.z2

    def derivative(self, state: FTDOState, v: ArrayLike, phi: ArrayLike = 0.0) -> FTDOState:
        """L64-L65 driven by the measured v and the known drift phi."""
        kappa = (self.kappa1, self.kappa2, self.kappa3, self.kappa4, self.kappa_cross)
        return ftdo_rhs(state, v, phi, kappa, float(self.gamma1), float(self.gamma2))
