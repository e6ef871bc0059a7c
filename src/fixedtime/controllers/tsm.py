"""Feng-Yu-Man non-singular terminal sliding mode (NTSM), plant-agnostic core.

Y. Feng, X. Yu and Z. Man, "Non-singular terminal sliding mode control of rigid
manipulators", Automatica 38(12), 2159-2167, 2002. For any fully actuated mechanical model
M(x) x'' + h(x, x') = u + d (the arm's M, C q' + G; the UVMS's task-space M_eta, h_eta),
with e = x - x_r, p, q positive odd, 1 < p/q < 2, beta > 0, per channel::

    s = e + beta^-1 sig^(p/q)(e')
    a = x_r'' - beta (q/p) sig^(2 - p/q)(e')              (equivalent acceleration)
    u = M (a - K sw(s)) + h                                 (sw = sign in the paper)

so e'' = -beta (q/p) sig^(2-p/q)(e') - K sw(s) + M^-1 d and
s' = beta^-1 (p/q) |e'|^(p/q-1) (-K sw(s) + M^-1 d): the reaching law channel by channel
if K_i > |(M^-1 d)_i| (derivation in :mod:`fixedtime.controllers.arm_tsm`). The
switching term is premultiplied by M so the reaching condition holds per channel.

Used by :class:`fixedtime.controllers.arm_tsm.ArmTSM` and
:class:`fixedtime.controllers.uvms_baselines.UvmsNTSMC`. ``TSMGains()`` defaults are the
arm baseline's (their derivation is in the field comments); other plants pass their own.
"""

from __future__ import annotations

from collections.abc import Callable

import jax.numpy as jnp
from jax import Array

from fixedtime.core.functions import abs_pow, sat_boundary_layer, sig
from fixedtime.core.linalg import matvec
from fixedtime.core.pytree import pytree_dataclass, static_field
from fixedtime.core.validate import nonnegative, odd_positive_integer, positive, require

__all__ = [
    "SWITCHING",
    "TSMGains",
    "switching_function",
    "tsm_equivalent_acceleration",
    "tsm_errors",
    "tsm_reaching_rate",
    "tsm_surface",
    "tsm_switch",
]

_SRC = "Feng, Yu & Man 2002 (arm paper ref. [9])"

SWITCHING = ("sign", "sat")


@pytree_dataclass
class TSMGains:
    """Gains of the NTSM; defaults are the arm baseline's (none are given by the arm paper,
    see assumptions)."""

    # p, q: the Feng-Yu-Man example (p/q = 5/3); positive odd, 1 < p/q < 2
    p: int = static_field(default=5)
    q: int = static_field(default=3)
    # beta: on s = 0, e' = -(beta e)^(q/p); beta = 24 gives |e'| = 4.4 rad/s at |e| = 0.5 rad,
    # the NSFT's sliding-phase rate K1 h(0.5) + K2 0.5^alpha there (eq. 36), so both
    # manifolds are equally fast at the comparison study's largest initial error
    beta: float = 24.0
    # K (rad/s^2): switching acceleration, chosen for the same peak-torque scale: in the
    # Sec. IV-A run (exact model, dt = 1 ms, no saturation) K = 20 gives a peak |tau|_inf of
    # about 125 N m (reached when s first hits 0 and sign(s) starts switching), the NSFT's
    # being 160 N m at t = 0; both are above, and clipped by, the same 50 N m limit
    K: tuple[float, ...] = (20.0, 20.0)

    def __post_init__(self) -> None:
        odd_positive_integer("p", self.p, _SRC)
        odd_positive_integer("q", self.q, _SRC)
        r = int(self.p) / int(self.q)
        require(1.0 < r < 2.0, "p/q", f"lie in (1, 2) (got {self.p}/{self.q})", _SRC)
        positive("beta", self.beta, _SRC)
        nonnegative("K", self.K, f"{_SRC} (reaching needs K_i > |(M^-1 d)_i|)")


def tsm_surface(g: TSMGains, e: Array, edot: Array) -> Array:
    """s = e + beta^-1 sig^(p/q)(e'), e = x - x_r."""
    return e + sig(edot, g.p / g.q) / g.beta


def tsm_errors(
    g: TSMGains, x: Array, xdot: Array, x_r: Array, xdot_r: Array
) -> tuple[Array, Array, Array]:
    """e = x - x_r, e' = x' - x_r' and the surface s of :func:`tsm_surface`."""
    e = jnp.asarray(x) - jnp.asarray(x_r)
    edot = jnp.asarray(xdot) - jnp.asarray(xdot_r)
    return e, edot, tsm_surface(g, e, edot)


def tsm_reaching_rate(g: TSMGains, edot: Array) -> Array:
    """beta^-1 (p/q) |e'|^(p/q-1): the factor of the reaching law (module docstring)."""
    return (g.p / g.q) * abs_pow(edot, g.p / g.q - 1.0) / g.beta


def tsm_equivalent_acceleration(g: TSMGains, edot: Array, ref_ddot: Array) -> Array:
    """a = x_r'' - beta (q/p) sig^(2 - p/q)(e'): the acceleration that keeps s' = 0."""
    return ref_ddot - g.beta * (g.q / g.p) * sig(edot, 2.0 - g.p / g.q)


def tsm_switch(g: TSMGains, M: Array, sw: Array) -> Array:
    """-M (K sw(s)): the switching force, premultiplied by the model's inertia."""
    return -matvec(M, jnp.asarray(g.K) * sw)


def check_switching(kind: str, width: float, width_name: str = "Phi") -> None:
    """Refuse an unknown sw(s) kind or a boundary layer that is not > 0, naming the key."""
    require(kind in SWITCHING, "switching", f"be one of {SWITCHING} (got {kind!r})")
    require(float(width) > 0, width_name, f"be > 0 (got {width})", "sat(s / Phi) needs Phi > 0")


def switching_function(kind: str, width: float) -> Callable[[Array], Array]:
    """sw(s): ``"sign"`` (the ideal law) or ``"sat"``, the boundary layer sat(s / width)."""
    require(kind in SWITCHING, "switching", f"be one of {SWITCHING} (got {kind!r})")
    if kind == "sign":
        return jnp.sign
    return lambda s: sat_boundary_layer(s, width)
