"""Quadrotor with drag, thrust/torque saturation and partial actuator failure.

Huang, Liu, Yang, Wen, Huang, "Disturbance-Observer-Based Fixed-Time Backstepping Control
for Quadrotors with Input Saturation and Actuator Failure", Drones 9(1) 67, 2025 (the
"quadrotor paper"), eq. 1-7 and Sec. 4. Gap-filling choices:
``docs/assumptions.md (quadrotor_plant)``.

Model (eq. 1), inertial frame S_O with z up, body frame S_B, ZYX Euler angles
rho = [phi, theta, psi] (R_OB = Rz(psi) Ry(theta) Rx(phi))::

    eta''    = A(rho) u_f / m - (k_t / m) eta' - g e3 + d_eta / m
    J omega' = -k_r omega - omega x (J omega) + d_rho + tau
    rho'     = W(rho) omega

where ``u = [u_f, tau]`` is the input *already* saturated and failed by the actuator
block (``u_applied = E sat(u)``, eq. 1-2, see :func:`quadrotor_actuator`): the plant does
not saturate again. A(rho) = R_OB e3 is the thrust direction; W(rho) maps body rates to
Euler-angle rates.

State (12): ``x = [eta (3), eta' (3), rho (3), omega (3)]``, position and velocity in
S_O (m, m/s), Euler angles (rad) and *body* angular velocity omega = [p, q, r] in S_B
(rad/s). omega, not rho', is the state because eq. 1 is written in omega (rigid-body
Euler equations); rho' = W omega is available in the measurement.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar, NamedTuple

import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike

from fixedtime.core.blocks import SignalInfo, Signals
from fixedtime.core.functions import sat
from fixedtime.core.fusion import computed_once
from fixedtime.core.linalg import inv3
from fixedtime.core.pytree import pytree_dataclass
from fixedtime.core.validate import require
from fixedtime.plants.actuators import Actuator, is_concrete

__all__ = [
    "Quadrotor",
    "QuadrotorDisturbance",
    "QuadrotorMeasurement",
    "QuadrotorParams",
    "ThrustAttitude",
    "euler_rate_matrix",
    "euler_rate_matrix_dot",
    "quadrotor_actuator",
    "quadrotor_dynamics",
    "rotation_matrix",
    "rotational_lumped_disturbance",
    "rotational_terms",
    "saturate_virtual_control",
    "thrust_and_attitude",
    "thrust_direction",
    "translational_lumped_disturbance",
    "zero_disturbance",
]

_SRC = "quadrotor paper"
_E3 = (0.0, 0.0, 1.0)


@pytree_dataclass
class QuadrotorParams:
    """Physical parameters; defaults from Sec. 4 of the quadrotor paper unless noted."""

    m: float = 0.8  # kg, mass, Sec. 4
    k_t: float = 0.00075  # N s/m, translational drag (force k_t eta'), Sec. 4 (unit ours)
    k_r: float = 0.0005  # N m s/rad, rotational drag (torque k_r omega), Sec. 4 (unit ours)
    J: tuple[tuple[float, ...], ...] = (  # kg m^2, inertia in S_B, 1e-3 diag(3.5, 3.5, 7), Sec. 4
        (3.5e-3, 0.0, 0.0),
        (0.0, 3.5e-3, 0.0),
        (0.0, 0.0, 7.0e-3),
    )
    g: float = 9.81  # m/s^2, gravity (g = [0, 0, g], z up), eq. 1 / Sec. 4
    u_f_max: float = 30.0  # N, thrust bound u_f max, eq. 2 / Sec. 4
    tau_max: tuple[float, float, float] = (15.0, 15.0, 15.0)  # N m, torque bounds, Sec. 4
    tilt_limit: float = math.pi / 2  # rad, |phi|, |theta| < pi/2, Assumption 1
    max_speed: float = 100.0  # m/s, |eta'| bound that stops a diverging trial (ours)

    def __post_init__(self) -> None:
        if not is_concrete(self):
            return
        J = np.asarray(self.J, dtype=np.float64)
        if J.shape == (3,):  # a diagonal given as 3 principal moments
            J = np.diag(J)
        require(J.shape == (3, 3), "QuadrotorParams.J", f"be 3x3 (got shape {J.shape})", _SRC)
        object.__setattr__(self, "J", tuple(tuple(float(v) for v in row) for row in J))
        object.__setattr__(self, "tau_max", tuple(float(v) for v in np.ravel(self.tau_max)))
        for name in ("m", "k_t", "k_r", "g", "u_f_max", "tilt_limit", "max_speed"):
            object.__setattr__(self, name, float(getattr(self, name)))

        def fin_pos(v: float) -> bool:
            return math.isfinite(v) and v > 0

        require(fin_pos(self.m), "QuadrotorParams.m", f"be > 0 kg (got {self.m})", "Sec. 4")
        require(fin_pos(self.g), "QuadrotorParams.g", f"be > 0 m/s^2 (got {self.g})", "eq. 1")
        for name in ("k_t", "k_r"):
            v = getattr(self, name)
            require(
                math.isfinite(v) and v >= 0,
                f"QuadrotorParams.{name}",
                f"be >= 0, drag dissipates (got {v})",
                "eq. 1",
            )
        require(
            np.allclose(J, J.T, rtol=0, atol=1e-15 * np.abs(J).max()),
            "QuadrotorParams.J",
            "be symmetric",
            "inertia tensor, eq. 1",
        )
        eig = np.linalg.eigvalsh(J) if np.all(np.isfinite(J)) else np.array([np.nan] * 3)
        require(
            bool(np.all(eig > 0)),
            "QuadrotorParams.J",
            f"be positive definite (principal moments {eig})",
            "inertia tensor, eq. 1",
        )
        tol = 1e-12 * float(eig.max())
        require(
            bool(eig[0] + eig[1] >= eig[2] - tol),
            "QuadrotorParams.J",
            f"satisfy the triangle inequality J1 + J2 >= J3 of a rigid body "
            f"(principal moments {eig})",
            "physical realisability",
        )
        require(
            self.u_f_max > 0 and not math.isnan(self.u_f_max),
            "QuadrotorParams.u_f_max",
            f"be > 0 N, inf for no saturation (got {self.u_f_max})",
            "eq. 2",
        )
        tm = np.asarray(self.tau_max)
        require(
            tm.shape == (3,) and bool(np.all(tm > 0)),
            "QuadrotorParams.tau_max",
            f"be 3 bounds > 0 N m, inf for none (got {self.tau_max})",
            "eq. 2",
        )
        require(
            0 < self.tilt_limit <= math.pi / 2,
            "QuadrotorParams.tilt_limit",
            f"lie in (0, pi/2] rad (got {self.tilt_limit})",
            "Assumption 1",
        )
        require(
            fin_pos(self.max_speed),
            "QuadrotorParams.max_speed",
            f"be > 0 m/s (got {self.max_speed})",
        )

    @property
    def inertia(self) -> Array:
        """J as a 3x3 array (kg m^2)."""
        return jnp.asarray(self.J, dtype=float)

    @property
    def input_limit(self) -> tuple[float, ...]:
        """[u_f max, tau max] (N, N m): the actuator saturation bounds of eq. 2."""
        return (self.u_f_max, *self.tau_max)


class QuadrotorDisturbance(NamedTuple):
    """Exogenous inputs w of eq. 1: d_eta force in S_O (N), d_rho torque in S_B (N m)."""

    d_eta: Array
    d_rho: Array


class QuadrotorMeasurement(NamedTuple):
    """Exact measurement (Assumption 3): eta, eta', rho, omega and rho' = W(rho) omega."""

    position: Array
    velocity: Array
    euler: Array
    omega: Array
    euler_rates: Array


class ThrustAttitude(NamedTuple):
    """Eq. 2: thrust u_f (N) and desired roll phi_d and pitch theta_d (rad)."""

    u_f: Array
    phi_d: Array
    theta_d: Array


def zero_disturbance(t: ArrayLike = 0.0) -> QuadrotorDisturbance:
    """The disturbance-free input w(t) = (0, 0)."""
    z = jnp.zeros(3) + 0.0 * jnp.asarray(t)
    return QuadrotorDisturbance(d_eta=z, d_rho=z)


# --------------------------------------------------------------------------- kinematics


def euler_trig(rho: ArrayLike) -> tuple[Array, ...]:
    """(cos phi, sin phi, cos theta, sin theta, cos psi, sin psi, tan theta), computed once
    for all their consumers (core/fusion.py): the matrices below share them."""
    phi, theta, psi = jnp.asarray(rho)
    return computed_once(
        jnp.cos(phi), jnp.sin(phi), jnp.cos(theta), jnp.sin(theta), jnp.cos(psi), jnp.sin(psi),
        jnp.tan(theta),
    )  # fmt: skip


def rotation_matrix(rho: ArrayLike) -> Array:
    """R_OB = Rz(psi) Ry(theta) Rx(phi) for rho = [phi, theta, psi] (ZYX, body to S_O)."""
    cf, sf, ct, st, cp, sp, _ = euler_trig(rho)
    return jnp.array([
        [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
        [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
        [-st, ct * sf, ct * cf],
    ])  # fmt: skip


def thrust_direction(rho: ArrayLike) -> Array:
    """A(rho) of eq. 1, the thrust direction R_OB e3:
    [Cphi Cpsi Stheta + Sphi Spsi, Cphi Spsi Stheta - Sphi Cpsi, Ctheta Cphi]."""
    cf, sf, ct, st, cp, sp, _ = euler_trig(rho)
    return jnp.array([cf * cp * st + sf * sp, cf * sp * st - sf * cp, ct * cf])


def euler_rate_matrix(rho: ArrayLike) -> Array:
    """W(rho) of eq. 1, rho' = W omega: [[1, SphiTtheta, CphiTtheta], [0, Cphi, -Sphi],
    [0, Sphi/Ctheta, Cphi/Ctheta]]. Singular at theta = +-pi/2 (Assumption 1)."""
    cf, sf, ct, _, _, _, tt = euler_trig(rho)
    return jnp.array([
        [1.0, sf * tt, cf * tt],
        [0.0, cf, -sf],
        [0.0, sf / ct, cf / ct],
    ])  # fmt: skip


def euler_rate_matrix_dot(rho: ArrayLike, rho_dot: ArrayLike) -> Array:
    """dW/dt of eq. 6 along rho' (the paper's closed form, checked against jax.jvp)."""
    dphi, dtheta = jnp.asarray(rho_dot)[0], jnp.asarray(rho_dot)[1]
    cf, sf, ct, st, _, _, tt = euler_trig(rho)
    c2 = ct**2
    return jnp.array([
        [0.0, dphi * cf * tt + dtheta * sf / c2, -dphi * sf * tt + dtheta * cf / c2],
        [0.0, -dphi * sf, -dphi * cf],
        [0.0, (dphi * cf * ct + dtheta * sf * st) / c2, (-dphi * sf * ct + dtheta * cf * st) / c2],
    ])  # fmt: skip


# --------------------------------------------------------------------------- dynamics


def quadrotor_dynamics(
    t: ArrayLike, x: ArrayLike, u: ArrayLike, w: QuadrotorDisturbance, params: QuadrotorParams
) -> Array:
    """xdot of eq. 1 for x = [eta, eta', rho, omega] and the applied u = [u_f, tau]."""
    x, u = jnp.asarray(x), jnp.asarray(u)
    v, rho, omega = x[3:6], x[6:9], x[9:12]
    u_f, tau = u[0], u[1:4]
    m, J = params.m, params.inertia
    e3 = jnp.asarray(_E3)
    acc = thrust_direction(rho) * (u_f / m) - (params.k_t / m) * v - params.g * e3
    acc = acc + jnp.asarray(w.d_eta) / m
    rho_dot = euler_rate_matrix(rho) @ omega
    torque = -params.k_r * omega - jnp.cross(omega, J @ omega) + jnp.asarray(w.d_rho) + tau
    omega_dot = inv3(J) @ torque
    return jnp.concatenate([v, acc, rho_dot, omega_dot])


def rotational_terms(x: ArrayLike, params: QuadrotorParams) -> tuple[Array, Array]:
    """(A_rho, B_rho) of eq. 7: rho'' = A_rho + B_rho tau + W J^-1 d_rho, with
    f_rho = -J^-1 [k_r omega + omega x (J omega)], A_rho = W' omega + W f_rho, B_rho = W J^-1."""
    x = jnp.asarray(x)
    rho, omega = x[6:9], x[9:12]
    J = params.inertia
    W = euler_rate_matrix(rho)
    Wdot = euler_rate_matrix_dot(rho, W @ omega)
    J_inv = inv3(J)
    f_rho = -J_inv @ (params.k_r * omega + jnp.cross(omega, J @ omega))
    B = W @ J_inv
    return Wdot @ omega + W @ f_rho, B


def translational_lumped_disturbance(
    x: ArrayLike,
    u_f_applied: ArrayLike,
    u_bar_eta: ArrayLike,
    w: QuadrotorDisturbance,
    params: QuadrotorParams,
    includes_gravity: bool = False,
) -> Array:
    """True lumped disturbance Delta_eta (Sec. 3.1, truth beside the FTDO estimate).

    Defined so that eta'' = u_bar_eta [- g e3 if includes_gravity] - (k_t/m) eta' + Delta_eta
    holds exactly: Delta_eta = d_eta/m + A(rho) E sat(u_f)/m - u_bar_eta [- g e3 unless
    includes_gravity]. ``u_f_applied`` is the plant's thrust E sat(u_f).
    """
    rho = jnp.asarray(x)[6:9]
    thrust_acc = thrust_direction(rho) * (jnp.asarray(u_f_applied) / params.m)
    commanded = _specific_thrust(u_bar_eta, params, includes_gravity)
    return jnp.asarray(w.d_eta) / params.m + thrust_acc - commanded


def rotational_lumped_disturbance(
    x: ArrayLike,
    tau_applied: ArrayLike,
    tau_saturated: ArrayLike,
    w: QuadrotorDisturbance,
    params: QuadrotorParams,
) -> Array:
    """True Delta_rho (Sec. 3.2) with rho'' = A_rho + B_rho sat(tau) + Delta_rho exactly:
    Delta_rho = B_rho (E sat(tau) - sat(tau)) + W J^-1 d_rho."""
    x = jnp.asarray(x)
    _, B = rotational_terms(x, params)
    gap = jnp.asarray(tau_applied) - jnp.asarray(tau_saturated)
    return B @ (gap + jnp.asarray(w.d_rho))


# --------------------------------------------------------------------------- input mappings


def _specific_thrust(u_eta: ArrayLike, params: QuadrotorParams, includes_gravity: bool) -> Array:
    """The commanded specific thrust vector A(rho) u_f / m that the virtual control encodes."""
    u_eta = jnp.asarray(u_eta)
    return u_eta if includes_gravity else u_eta + params.g * jnp.asarray(_E3)


def thrust_and_attitude(
    u_eta: ArrayLike, psi: ArrayLike, params: QuadrotorParams, includes_gravity: bool = False
) -> ThrustAttitude:
    """Eq. 2a-2c: virtual control u_eta = [a_x, a_y, a_z] -> (u_f, phi_d, theta_d).

    With f = [a_x, a_y, a_z + g] (eq. 2; ``includes_gravity=True`` takes f = u_eta, the
    convention of eq. 5 and 17 where u_eta already contains +g)::

        u_f     = m |f|                                         (2a)
        phi_d   = arcsin(m (f_x S psi - f_y C psi) / u_f)        (2b)
        theta_d = arctan((f_x C psi + f_y S psi) / f_z)          (2c)

    ``psi`` is the yaw used to resolve the thrust direction (the reference yaw psi_d, or
    the measured yaw). Guards: the arcsin argument is clipped to [-1, 1] (rounding);
    u_f = 0 gives phi_d = 0; (2c) is evaluated as arctan2(sign(f_z) n, |f_z|), equal to
    arctan(n / f_z) for f_z != 0 and its limit from f_z > 0 at f_z = 0 (no NaN).
    """
    f = _specific_thrust(u_eta, params, includes_gravity)
    n2 = jnp.sum(f**2)
    pos = n2 > 0
    norm = jnp.where(pos, jnp.sqrt(jnp.where(pos, n2, 1.0)), 0.0)
    u_f = params.m * norm
    s, c = jnp.sin(psi), jnp.cos(psi)
    sin_phi = (f[0] * s - f[1] * c) / jnp.where(pos, norm, 1.0)
    phi_d = jnp.where(pos, jnp.arcsin(jnp.clip(sin_phi, -1.0, 1.0)), 0.0)
    num = jnp.where(f[2] >= 0, f[0] * c + f[1] * s, -(f[0] * c + f[1] * s))
    den = jnp.abs(f[2])
    both_zero = (num == 0) & (den == 0)  # arctan2(0, 0): value 0, gradient kept finite
    theta_d = jnp.arctan2(jnp.where(both_zero, 0.0, num), jnp.where(both_zero, 1.0, den))
    return ThrustAttitude(u_f=u_f, phi_d=phi_d, theta_d=theta_d)


def saturate_virtual_control(
    u_eta: ArrayLike, params: QuadrotorParams, includes_gravity: bool = False
) -> Array:
    """Eq. 3: assign the thrust saturation to the virtual control, u_eta -> u_bar_eta.

    With r = sat(u_f)/u_f (u_f from eq. 2a, r = 1 if u_f = 0)::

        a_bar_x = r a_x,  a_bar_y = r a_y,  a_bar_z = r a_z + (r - 1) g

    so that m |[a_bar_x, a_bar_y, a_bar_z + g]| = sat(u_f) and (phi_d, theta_d) are unchanged.
    With ``includes_gravity=True`` (u_eta contains +g): u_bar_eta = r u_eta.
    """
    u_eta = jnp.asarray(u_eta)
    u_f = thrust_and_attitude(u_eta, 0.0, params, includes_gravity).u_f
    pos = u_f > 0
    r = jnp.where(pos, sat(u_f, params.u_f_max) / jnp.where(pos, u_f, 1.0), 1.0)
    if includes_gravity:
        return r * u_eta
    return r * u_eta + (r - 1.0) * params.g * jnp.asarray(_E3)


def quadrotor_actuator(
    params: QuadrotorParams,
    effectiveness: float | tuple[float, ...] = 1.0,
    t_fail: float = math.inf,
) -> Actuator:
    """The actuator of eq. 1-2 for u = [u_f, tau]: limits [u_f max, tau max], E_eta and
    E_rho = diag(E1, E2, E3) as ``effectiveness`` (scalar or 4 values) from ``t_fail`` on
    (Sec. 4.3: 0.5 from 10 s)."""
    return Actuator(limit=params.input_limit, effectiveness=effectiveness, t_fail=t_fail)


# --------------------------------------------------------------------------- the block


@pytree_dataclass
class Quadrotor:
    """The quadrotor plant block (core/blocks.py contract), eq. 1.

    ``u`` is the applied input [u_f, tau_1, tau_2, tau_3] (N, N m), already saturated and
    failed by the actuator; ``w`` is a :class:`QuadrotorDisturbance`.
    """

    params: QuadrotorParams = dataclasses.field(default_factory=QuadrotorParams)

    state_names: ClassVar[tuple[str, ...]] = (
        "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
    )  # fmt: skip
    input_names: ClassVar[tuple[str, ...]] = ("u_f", "tau_1", "tau_2", "tau_3")
    input_dim: ClassVar[int] = 4
    violation_reasons: ClassVar[tuple[str, ...]] = (
        "roll |phi| reached tilt_limit (pi/2): Assumption 1 violated",
        "pitch |theta| reached tilt_limit (pi/2): Assumption 1 violated, W(rho) singular",
        "speed |eta'| exceeded max_speed",
    )
    signal_info: ClassVar[dict[str, SignalInfo]] = {
        "position": SignalInfo("m", ("x", "y", "z"), "eta in S_O (z up)"),
        "velocity": SignalInfo("m/s", ("vx", "vy", "vz"), "eta' in S_O"),
        "euler": SignalInfo("rad", ("phi", "theta", "psi"), "ZYX roll, pitch, yaw"),
        "omega": SignalInfo("rad/s", ("p", "q", "r"), "body angular velocity in S_B"),
        "euler_rates": SignalInfo("rad/s", ("phi_dot", "theta_dot", "psi_dot"), "W(rho) omega"),
        "d_eta": SignalInfo("N", ("d_x", "d_y", "d_z"), "translational disturbance, S_O"),
        "d_rho": SignalInfo("N m", ("d_p", "d_q", "d_r"), "rotational disturbance, S_B"),
        "u": SignalInfo("N (u_f); N m (tau)", ("u_f", "tau_x", "tau_y", "tau_z"), "u_f, tau"),
        "e": SignalInfo("m (x, y, z); rad (psi)", ("x", "y", "z", "psi"), "position, yaw error"),
    }

    def dynamics(self, t: Array, x: Array, u: Array, w: QuadrotorDisturbance) -> Array:
        """xdot of eq. 1 (see :func:`quadrotor_dynamics`)."""
        return quadrotor_dynamics(t, x, u, w, self.params)

    def measure(self, t: Array, x: Array, w: Any) -> QuadrotorMeasurement:
        """Exact states (Assumption 3), with rho' = W(rho) omega."""
        x = jnp.asarray(x)
        rho, omega = x[6:9], x[9:12]
        return QuadrotorMeasurement(
            position=x[0:3],
            velocity=x[3:6],
            euler=rho,
            omega=omega,
            euler_rates=euler_rate_matrix(rho) @ omega,
        )

    def signals(self, t: Array, x: Array, w: QuadrotorDisturbance) -> Signals:
        y = self.measure(t, x, w)
        return {
            "position": y.position,
            "velocity": y.velocity,
            "euler": y.euler,
            "omega": y.omega,
            "euler_rates": y.euler_rates,
            "d_eta": jnp.asarray(w.d_eta),
            "d_rho": jnp.asarray(w.d_rho),
        }

    def violations(self, t: Array, x: Array) -> Array:
        """[|phi| >= tilt_limit, |theta| >= tilt_limit, |eta'| > max_speed]."""
        x = jnp.asarray(x)
        tilt = self.params.tilt_limit
        speed = jnp.sqrt(jnp.sum(x[3:6] ** 2))
        return jnp.stack([
            jnp.abs(x[6]) >= tilt,
            jnp.abs(x[7]) >= tilt,
            speed > self.params.max_speed,
        ])  # fmt: skip
