"""Baselines of the quadrotor paper's Sec. 4.3: PID, fixed-time PD (FTPD), backstepping (BS).

Each is a cascade like the NFTBS: a position law gives the virtual control u_eta (gravity
included), eq. 2 (through :func:`fixedtime.controllers.quadrotor_nftbs.thrust_command`,
with the same realisability projection) gives u_f, phi_d, theta_d, and an attitude law
gives the torques. Errors e = eta - eta_d, e_rho = rho - rho_d (yaw wrapped); the
attitude loops use rho_d' = [0, 0, psi_d'] (no differentiator: the baselines have none).

The paper gives none of their gains ("carefully adjusted to achieve uniform convergence
times"); ours ("paper-style") were tuned so that the four Sec. 4.2 regulation cases
settle (2 % band) in the same 1-2.5 s range as the NFTBS, see docs/assumptions.md
(quadrotor_controllers). Settling alone leaves the gain level free: near the origin the NFTBS
with Table 2 gains is a backstepping law with much higher gains. The "matched" baselines
(:func:`matched_backstepping_gains`, :func:`matched_pid_gains`) take exactly those local
linear gains. FTPD has no local linear gain (sig^a with a < 1 has an infinite slope at 0),
so the procedure does not apply to it.

FTPD: the paper's ref. [37] is not identifiable from our copy of the paper (its reference
list is missing). We use the standard bi-limit homogeneous fixed-time PD for a double
integrator x'' = v::

    v = -k1 sig^a1(e) - k2 sig^a2(e') - k3 sig^b1(e) - k4 sig^b2(e'),
    0 < a2 < 1, a1 = a2 / (2 - a2);   1 < b2 < 2, b1 = b2 / (2 - b2)

The (a1, a2) pair is the finite-time PD of Bhat and Bernstein, "Continuous finite-time
stabilization of the translational and rotational double integrators", IEEE TAC 43(5),
678-682, 1998 (homogeneous of negative degree); the (b1, b2) pair is homogeneous of
positive degree, and the sum is homogeneous in the bi-limit, hence globally fixed-time
stable (Andrieu, Praly and Astolfi, "Homogeneous approximation, recursive observer
design, and output feedback", SIAM J. Control Optim. 47(4), 1814-1850, 2008). Both loops
are feedback-linearised to x'' = v (translational: + g e3 + (k_t/m) eta'; rotational:
tau = J W^-1 (v - A_rho)).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax.numpy as jnp
from jax import Array

from fixedtime.controllers.contract import StatelessController
from fixedtime.controllers.quadrotor_nftbs import (
    LoopGains,
    attitude_error,
    euler_rate_matrix_inv,
    local_linear_gains,
    measurement_state,
    rotational_table2,
    thrust_command,
    translational_table2,
)
from fixedtime.core.functions import sig
from fixedtime.core.pytree import pytree_dataclass
from fixedtime.core.validate import in_open, positive, require
from fixedtime.plants.actuators import is_concrete
from fixedtime.plants.quadrotor import QuadrotorMeasurement, QuadrotorParams, rotational_terms
from fixedtime.references.quadrotor import QuadrotorReference

__all__ = [
    "PIDState",
    "QuadrotorBackstepping",
    "QuadrotorFTPD",
    "QuadrotorPID",
    "matched_backstepping_gains",
    "matched_pid_gains",
]

_E3 = (0.0, 0.0, 1.0)


def _v(a) -> Array:
    return jnp.asarray(a, dtype=float)


def _attitude_errors(
    y: QuadrotorMeasurement, ref: QuadrotorReference, phi_d: Array, theta_d: Array
) -> tuple[Array, Array, Array]:
    rho_d = jnp.stack([phi_d, theta_d, jnp.asarray(ref.yaw)])
    rho_d_dot = jnp.stack([0.0 * phi_d, 0.0 * phi_d, jnp.asarray(ref.yaw_rate)])
    return rho_d, attitude_error(y.euler, rho_d), y.euler_rates - rho_d_dot


def _torque(v_rho: Array, y: QuadrotorMeasurement, params: QuadrotorParams, invert: bool) -> Array:
    """tau = J W^-1 (v - A_rho) (invert) or tau = J W^-1 v (no model terms)."""
    if invert:
        A_rho, _ = rotational_terms(measurement_state(y), params)
        v_rho = v_rho - A_rho
    return params.inertia @ (euler_rate_matrix_inv(y.euler) @ v_rho)


def _assemble(
    u_eta: Array, y: QuadrotorMeasurement, ref: QuadrotorReference, params, min_v, max_tilt
):
    u_f, phi_d, theta_d, u_bar = thrust_command(u_eta, y.euler[2], params, min_v, max_tilt)
    return u_f, phi_d, theta_d, u_bar


# ------------------------------------------------------------------ matched gains


def matched_backstepping_gains(
    eta: LoopGains | None = None, rho: LoopGains | None = None
) -> dict[str, tuple[float, ...]]:
    """c1, c2, c1_r, c2_r (1/s) of :class:`QuadrotorBackstepping` equal to the NFTBS's local
    linear gains (:func:`~fixedtime.controllers.quadrotor_nftbs.local_linear_gains`; Table 2
    by default)."""
    c1, c2 = local_linear_gains(eta or translational_table2())
    c1_r, c2_r = local_linear_gains(rho or rotational_table2())
    return {"c1": c1, "c2": c2, "c1_r": c1_r, "c2_r": c2_r}


def matched_pid_gains(
    eta: LoopGains | None = None, rho: LoopGains | None = None
) -> dict[str, tuple[float, ...]]:
    """kp, kd, kp_r, kd_r of :class:`QuadrotorPID` giving the NFTBS's local linear error
    dynamics: backstepping q'' = -(1 + c1 c2) e - (c1 + c2) e' (1/s^2, 1/s). The integral
    gains have no NFTBS counterpart and are left to the caller."""
    g = matched_backstepping_gains(eta, rho)

    def pd(c1: tuple, c2: tuple) -> tuple[tuple[float, ...], tuple[float, ...]]:
        kp = tuple(1.0 + a * b for a, b in zip(c1, c2, strict=True))
        return kp, tuple(a + b for a, b in zip(c1, c2, strict=True))

    (kp, kd), (kp_r, kd_r) = pd(g["c1"], g["c2"]), pd(g["c1_r"], g["c2_r"])
    return {"kp": kp, "kd": kd, "kp_r": kp_r, "kd_r": kd_r}


# ------------------------------------------------------------------ PID


class PIDState(NamedTuple):
    """Integrals of the position and attitude errors (m s, rad s)."""

    int_eta: Array
    int_rho: Array


@pytree_dataclass
class QuadrotorPID:
    """PID cascade (no model inversion in the attitude loop, gains per unit inertia).

    u_eta = g e3 + eta_d'' - kp e - ki int e - kd (eta' - eta_d')
    tau   = J W^-1 (-kp_r e_rho - ki_r int e_rho - kd_r e_rho')
    """

    params: QuadrotorParams = dataclasses.field(default_factory=QuadrotorParams)
    kp: tuple[float, float, float] = (9.0, 9.0, 9.0)  # 1/s^2 (ours)
    ki: tuple[float, float, float] = (0.1, 0.1, 0.1)  # 1/s^3 (ours)
    kd: tuple[float, float, float] = (5.5, 5.5, 5.5)  # 1/s (ours)
    kp_r: tuple[float, float, float] = (400.0, 400.0, 400.0)  # 1/s^2 (ours)
    ki_r: tuple[float, float, float] = (50.0, 50.0, 50.0)  # 1/s^3 (ours)
    kd_r: tuple[float, float, float] = (40.0, 40.0, 40.0)  # 1/s (ours)
    min_vertical: float = 0.5  # m/s^2, as the NFTBS
    max_tilt: float = 1.0  # rad, as the NFTBS

    def __post_init__(self) -> None:
        if not is_concrete(self):
            return
        for name in ("kp", "kd", "kp_r", "kd_r"):
            positive(f"QuadrotorPID.{name}", getattr(self, name), "PID gains > 0")
        for name in ("ki", "ki_r"):
            v = getattr(self, name)
            require(all(float(a) >= 0 for a in v), f"QuadrotorPID.{name}", "be >= 0")

    def _law(self, z: PIDState, y, ref):
        P = self.params
        e = y.position - ref.position
        u_eta = (
            P.g * _v(_E3)
            + ref.acceleration
            - _v(self.kp) * e
            - _v(self.ki) * z.int_eta
            - _v(self.kd) * (y.velocity - ref.velocity)
        )
        u_f, phi_d, theta_d, u_bar = _assemble(u_eta, y, ref, P, self.min_vertical, self.max_tilt)
        rho_d, e_rho, e_rho_dot = _attitude_errors(y, ref, phi_d, theta_d)
        v_rho = -_v(self.kp_r) * e_rho - _v(self.ki_r) * z.int_rho - _v(self.kd_r) * e_rho_dot
        tau = _torque(v_rho, y, P, invert=False)
        return e, e_rho, u_f, tau, u_eta, u_bar, rho_d

    def init(self, t0, y0, ref0) -> PIDState:
        return PIDState(jnp.zeros(3), jnp.zeros(3))

    def output(self, t, z: PIDState, y, ref):
        e, e_rho, u_f, tau, u_eta, u_bar, rho_d = self._law(z, y, ref)
        sig_ = {"u_eta": u_eta, "u_bar_eta": u_bar, "rho_d": rho_d, "e_rho": e_rho}
        return jnp.concatenate([u_f[None], tau]), sig_

    def derivative(self, t, z: PIDState, y, ref, u_applied) -> PIDState:
        e, e_rho, *_ = self._law(z, y, ref)
        return PIDState(e, e_rho)


# ------------------------------------------------------------------ fixed-time PD


def ftpd(e: Array, edot: Array, k: tuple, a2: float, b2: float) -> Array:
    """Bi-limit homogeneous fixed-time PD (module docstring), k = (k1, k2, k3, k4)."""
    a1, b1 = a2 / (2.0 - a2), b2 / (2.0 - b2)
    k1, k2, k3, k4 = (_v(x) for x in k)
    return -k1 * sig(e, a1) - k2 * sig(edot, a2) - k3 * sig(e, b1) - k4 * sig(edot, b2)


@pytree_dataclass
class QuadrotorFTPD(StatelessController):
    """Fixed-time PD cascade, both loops feedback-linearised (stateless, z = ())."""

    params: QuadrotorParams = dataclasses.field(default_factory=QuadrotorParams)
    k: tuple[float, float, float, float] = (4.0, 4.0, 2.0, 1.5)  # position (ours)
    k_r: tuple[float, float, float, float] = (150.0, 25.0, 100.0, 5.0)  # attitude (ours)
    a2: float = 0.7  # in (0, 1), a1 = a2/(2 - a2) (Bhat-Bernstein 1998)
    b2: float = 1.3  # in (1, 2), b1 = b2/(2 - b2) (bi-limit, Andrieu et al. 2008)
    min_vertical: float = 0.5
    max_tilt: float = 1.0

    def __post_init__(self) -> None:
        if not is_concrete(self):
            return
        positive("QuadrotorFTPD.k", self.k, "fixed-time PD gains > 0")
        positive("QuadrotorFTPD.k_r", self.k_r, "fixed-time PD gains > 0")
        in_open("QuadrotorFTPD.a2", self.a2, 0.0, 1.0, "Bhat-Bernstein 1998 (0 < a2 < 1)")
        in_open("QuadrotorFTPD.b2", self.b2, 1.0, 2.0, "bi-limit homogeneity (1 < b2 < 2)")

    def output(self, t, z, y, ref):
        P = self.params
        e, edot = y.position - ref.position, y.velocity - ref.velocity
        v = ftpd(e, edot, self.k, self.a2, self.b2)
        u_eta = P.g * _v(_E3) + (P.k_t / P.m) * y.velocity + ref.acceleration + v
        u_f, phi_d, theta_d, u_bar = _assemble(u_eta, y, ref, P, self.min_vertical, self.max_tilt)
        rho_d, e_rho, e_rho_dot = _attitude_errors(y, ref, phi_d, theta_d)
        acc = jnp.stack([0.0, 0.0, jnp.asarray(ref.yaw_acc)])
        v_rho = acc + ftpd(e_rho, e_rho_dot, self.k_r, self.a2, self.b2)
        tau = _torque(v_rho, y, P, invert=True)
        sig_ = {"u_eta": u_eta, "u_bar_eta": u_bar, "rho_d": rho_d, "e_rho": e_rho}
        return jnp.concatenate([u_f[None], tau]), sig_


# ------------------------------------------------------------------ backstepping


@pytree_dataclass
class QuadrotorBackstepping(StatelessController):
    """Classical backstepping, each loop (stateless, exact alpha' since alpha is linear)::

        alpha = q_d' - c1 e,  e2 = q' - alpha,  alpha' = q_d'' - c1 (q' - q_d')
        q''_cmd = alpha' - e - c2 e2   (V = e^2/2 + e2^2/2, V' = -c1 e^2 - c2 e2^2)

    translational: u_eta = q''_cmd + g e3 + (k_t/m) eta'; rotational:
    tau = J W^-1 (q''_cmd - A_rho), with phi_d'' = theta_d'' = 0 (no differentiator).
    """

    params: QuadrotorParams = dataclasses.field(default_factory=QuadrotorParams)
    c1: tuple[float, float, float] = (1.8, 1.8, 1.8)  # 1/s (ours)
    c2: tuple[float, float, float] = (3.0, 3.0, 3.0)  # 1/s (ours)
    c1_r: tuple[float, float, float] = (15.0, 15.0, 15.0)  # 1/s (ours)
    c2_r: tuple[float, float, float] = (25.0, 25.0, 25.0)  # 1/s (ours)
    min_vertical: float = 0.5
    max_tilt: float = 1.0

    def __post_init__(self) -> None:
        if not is_concrete(self):
            return
        for name in ("c1", "c2", "c1_r", "c2_r"):
            positive(f"QuadrotorBackstepping.{name}", getattr(self, name), "backstepping gains")

    @staticmethod
    def _step(e, edot, acc_d, c1, c2):
        c1, c2 = _v(c1), _v(c2)
        e2 = edot + c1 * e  # q' - alpha with alpha = q_d' - c1 e
        alpha_dot = acc_d - c1 * edot
        return alpha_dot - e - c2 * e2

    def output(self, t, z, y, ref):
        P = self.params
        e, edot = y.position - ref.position, y.velocity - ref.velocity
        u_eta = self._step(e, edot, ref.acceleration, self.c1, self.c2)
        u_eta = u_eta + P.g * _v(_E3) + (P.k_t / P.m) * y.velocity
        u_f, phi_d, theta_d, u_bar = _assemble(u_eta, y, ref, P, self.min_vertical, self.max_tilt)
        rho_d, e_rho, e_rho_dot = _attitude_errors(y, ref, phi_d, theta_d)
        acc = jnp.stack([0.0, 0.0, jnp.asarray(ref.yaw_acc)])
        v_rho = self._step(e_rho, e_rho_dot, acc, self.c1_r, self.c2_r)
        tau = _torque(v_rho, y, P, invert=True)
        sig_ = {"u_eta": u_eta, "u_bar_eta": u_bar, "rho_d": rho_d, "e_rho": e_rho}
        return jnp.concatenate([u_f[None], tau]), sig_
