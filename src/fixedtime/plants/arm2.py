"""The 2-link planar arm of the admittance paper (manipulator-admittance-rbfnn, Sec. IV).

Dynamics (eq. 1): M(q) q'' + C(q, q') q' + G(q) + d = tau + tau_e, with the lumped
parameters L = [2.9, 0.76, 0.87, 3.04, 0.87] of Sec. IV::

    M11 = L1 + L2 + 2 L3 cos q2     M12 = M21 = L2 + L3 cos q2     M22 = L2
    C11 = -L3 q2' sin q2            C12 = -L3 (q1' + q2') sin q2
    C21 =  L3 q1' sin q2            C22 = 0
    G1  = L4 g cos q1 + L5 g cos(q1 + q2)      G2 = L5 g cos(q1 + q2)

In the standard parametrisation L3 = m2 l1 lc2 and L5 = m2 lc2, so L3 = L5 gives
l1 = 1 m. Angles are measured from the horizontal (G is the gradient of the potential
P = g (L4 sin q1 + L5 sin(q1 + q2))). The end-effector kinematics (eq. 3-5, needed by the
admittance model) use l1 = 1 m and the link-2 length ``l2`` (a documented choice).
"""

from __future__ import annotations

import functools
from typing import ClassVar, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from fixedtime.core.blocks import SignalInfo
from fixedtime.core.fusion import computed_once
from fixedtime.core.linalg import matvec, solve_spd
from fixedtime.core.pytree import pytree_dataclass, static_field
from fixedtime.core.validate import positive, require


@pytree_dataclass
class ArmParams:
    """Lumped parameters and geometry of the 2-link arm."""

    L: tuple[float, float, float, float, float] = (2.9, 0.76, 0.87, 3.04, 0.87)  # Sec. IV
    g: float = 9.81  # m/s^2, gravitational acceleration (Sec. IV: "g")
    l1: float = 1.0  # m, link-1 length; implied by L3 = L5 (L3 = m2 l1 lc2, L5 = m2 lc2)
    l2: float = 1.0  # m, link-2 length; not given (docs/assumptions.md)

    def __post_init__(self) -> None:
        require(len(self.L) == 5, "L", "have 5 components [L1..L5]", "Sec. IV")
        positive("L", self.L, "Sec. IV")
        L1, L2, L3 = self.L[0], self.L[1], self.L[2]
        # M must be positive definite for every q2: det = L1 L2 - L3^2 cos^2 q2 > 0
        require(L1 * L2 > L3**2, "L", "satisfy L1*L2 > L3^2 (M(q) positive definite)", "eq. 1")
        positive("g", self.g)
        positive("l1", self.l1)
        positive("l2", self.l2)


class ArmTrig(NamedTuple):
    """The angles' functions M, C and G use: cos q1, cos q2, sin q2, cos(q1 + q2)."""

    c1: Array
    c2: Array
    s2: Array
    c12: Array


def arm_trig(q: Array) -> ArmTrig:
    """:class:`ArmTrig` of q, computed once for all its consumers (core/fusion.py): XLA
    fused cos and sin into every kernel that reads M, C or G and evaluated them there,
    element by element, half of a 1000-trial batch's time (perf: libm's cos and sin)."""
    q1, q2 = q[..., 0], q[..., 1]
    return ArmTrig(*computed_once(jnp.cos(q1), jnp.cos(q2), jnp.sin(q2), jnp.cos(q1 + q2)))


def mass_matrix(p: ArmParams, q: Array, trig: ArmTrig | None = None) -> Array:
    """M(q), Sec. IV."""
    L1, L2, L3 = p.L[0], p.L[1], p.L[2]
    c2 = (trig or arm_trig(q)).c2
    m11 = L1 + L2 + 2 * L3 * c2
    m12 = L2 + L3 * c2
    m22 = jnp.full_like(c2, L2)
    return jnp.stack([jnp.stack([m11, m12], -1), jnp.stack([m12, m22], -1)], -2)


def coriolis_matrix(p: ArmParams, q: Array, qd: Array, trig: ArmTrig | None = None) -> Array:
    """C(q, q'), Sec. IV; satisfies M' = C + C^T (eq. 2)."""
    L3 = p.L[2]
    s2 = (trig or arm_trig(q)).s2
    q1d, q2d = qd[..., 0], qd[..., 1]
    c11 = -L3 * q2d * s2
    c12 = -L3 * (q1d + q2d) * s2
    c21 = L3 * q1d * s2
    c22 = jnp.zeros_like(s2)
    return jnp.stack([jnp.stack([c11, c12], -1), jnp.stack([c21, c22], -1)], -2)


def gravity_vector(p: ArmParams, q: Array, trig: ArmTrig | None = None) -> Array:
    """G(q), Sec. IV."""
    L4, L5 = p.L[3], p.L[4]
    t = trig or arm_trig(q)
    return jnp.stack([L4 * p.g * t.c1 + L5 * p.g * t.c12, L5 * p.g * t.c12], -1)


def potential_energy(p: ArmParams, q: Array) -> Array:
    """P(q) with grad P = G(q): g (L4 sin q1 + L5 sin(q1 + q2))."""
    return p.g * (p.L[3] * jnp.sin(q[..., 0]) + p.L[4] * jnp.sin(q[..., 0] + q[..., 1]))


def kinetic_energy(p: ArmParams, q: Array, qd: Array) -> Array:
    """(1/2) q'^T M(q) q'."""
    return 0.5 * jnp.einsum("...i,...ij,...j->...", qd, mass_matrix(p, q), qd)


def forward_kinematics(p: ArmParams, q: Array) -> Array:
    """End-effector position x = Xi(q) in the arm's plane (eq. 3), metres."""
    a, b = q[..., 0], q[..., 0] + q[..., 1]
    return jnp.stack(
        [p.l1 * jnp.cos(a) + p.l2 * jnp.cos(b), p.l1 * jnp.sin(a) + p.l2 * jnp.sin(b)], -1
    )


def jacobian(p: ArmParams, q: Array) -> Array:
    """J(q) = dXi/dq (eq. 4)."""
    a, b = q[..., 0], q[..., 0] + q[..., 1]
    sa, ca, sb, cb = jnp.sin(a), jnp.cos(a), jnp.sin(b), jnp.cos(b)
    row1 = jnp.stack([-p.l1 * sa - p.l2 * sb, -p.l2 * sb], -1)
    row2 = jnp.stack([p.l1 * ca + p.l2 * cb, p.l2 * cb], -1)
    return jnp.stack([row1, row2], -2)


def jacobian_dot(p: ArmParams, q: Array, qd: Array) -> Array:
    """dJ/dt at (q, q') (eq. 5)."""
    a, b = q[..., 0], q[..., 0] + q[..., 1]
    ad, bd = qd[..., 0], qd[..., 0] + qd[..., 1]
    sa, ca, sb, cb = jnp.sin(a), jnp.cos(a), jnp.sin(b), jnp.cos(b)
    row1 = jnp.stack([-p.l1 * ca * ad - p.l2 * cb * bd, -p.l2 * cb * bd], -1)
    row2 = jnp.stack([-p.l1 * sa * ad - p.l2 * sb * bd, -p.l2 * sb * bd], -1)
    return jnp.stack([row1, row2], -2)


@jax.jit
@functools.partial(jax.vmap, in_axes=(None, 0))
def terms_along(p: ArmParams, q: Array) -> tuple[Array, Array]:
    """M(q) and G(q) at each row of ``q`` (time, 2), e.g. along a logged run: one
    compiled call, not an op-by-op vmap."""
    return mass_matrix(p, q), gravity_vector(p, q)


def inertia_bounds(p: ArmParams, n: int = 721) -> tuple[float, float]:
    """(inf, sup) of the eigenvalues of M over q2 in [0, 2 pi] on ``n`` points (M depends
    on q2 only): the lambda_min(M), lambda_max(M) of Theorem 1's T1 (eq. 34-35)."""
    q = jnp.stack([jnp.zeros(n), jnp.linspace(0.0, 2 * jnp.pi, n)], axis=1)
    ev = np.linalg.eigvalsh(np.asarray(terms_along(p, q)[0]))
    return float(ev.min()), float(ev.max())


class ArmExogenous(NamedTuple):
    """Exogenous inputs of eq. 1: disturbance d and interaction torque tau_e (N m)."""

    d: Array
    tau_e: Array


class ArmMeasurement(NamedTuple):
    """What the arm's sensors give: joint angles, rates and the force-sensor torque."""

    q: Array
    qdot: Array
    tau_e: Array


@pytree_dataclass
class Arm2:
    """The plant block: state x = [q1, q2, q1', q2'] (rad, rad/s)."""

    params: ArmParams = ArmParams()
    max_rate: float = 1e3  # rad/s; a trial whose joint rate exceeds this has diverged
    state_names: tuple[str, ...] = static_field(default=("q_1", "q_2", "qdot_1", "qdot_2"))
    input_dim: int = static_field(default=2)
    violation_reasons: tuple[str, ...] = static_field(default=("joint rate beyond max_rate",))

    input_signal: ClassVar[str] = "tau"  # the applied joint torque is logged as `tau`
    signal_info: ClassVar[dict[str, SignalInfo]] = {
        "tau": SignalInfo("N m", ("1", "2"), "applied joint torque tau (eq. 1)"),
        "q": SignalInfo("rad", ("1", "2"), "joint angles"),
        "qdot": SignalInfo("rad/s", ("1", "2"), "joint rates"),
        "energy": SignalInfo("J", None, "kinetic + gravitational potential energy"),
        "d": SignalInfo("N m", ("1", "2"), "disturbance torque d of eq. 1"),
        "tau_e": SignalInfo("N m", ("1", "2"), "interaction torque tau_e"),
        "u": SignalInfo("N m", ("1", "2"), "joint torque tau"),
        "e": SignalInfo("rad", ("1", "2"), "joint tracking error"),
    }

    def dynamics(self, t: Array, x: Array, u: Array, w: ArmExogenous) -> Array:
        """q'' = M^-1 (tau + tau_e - C q' - G - d), eq. 1."""
        p = self.params
        q, qd = x[:2], x[2:]
        trig = arm_trig(q)
        cqd = matvec(coriolis_matrix(p, q, qd, trig), qd)
        rhs = u + w.tau_e - cqd - gravity_vector(p, q, trig) - w.d
        return jnp.concatenate([qd, solve_spd(mass_matrix(p, q, trig), rhs)])

    def measure(self, t: Array, x: Array, w: ArmExogenous) -> ArmMeasurement:
        return ArmMeasurement(q=x[:2], qdot=x[2:], tau_e=w.tau_e)

    def signals(self, t: Array, x: Array, w: ArmExogenous) -> dict[str, Array]:
        q, qd = x[:2], x[2:]
        energy = kinetic_energy(self.params, q, qd) + potential_energy(self.params, q)
        return {"q": q, "qdot": qd, "energy": energy, "d": w.d, "tau_e": w.tau_e}

    def violations(self, t: Array, x: Array) -> Array:
        return jnp.array([jnp.max(jnp.abs(x[2:])) > self.max_rate])
