"""Nonsingular fixed-time backstepping (NFTBS, FTDOB-NFTBS) for the quadrotor, eq. 11-26.

Huang et al., Drones 9(1) 67, 2025 (the quadrotor paper), Sec. 3. A cascade: the
translational loop computes the virtual control u_eta, eq. 2 turns it into the thrust u_f
and the desired roll/pitch, and the rotational loop computes the torques. Gravity
convention: u_eta contains +g e3 (eq. 5, 11, 17 as printed), so eq. 2-3 are evaluated with
``includes_gravity=True`` (:data:`fixedtime.observers.quadrotor_ftdo.GRAVITY_IN_VIRTUAL_CONTROL`).

Translational loop (e = eta - eta_d)::

    alpha_eta = eta_d' - k11 tanh(m1 e) - k12 h(e)                                     (14)
    e2        = eta' - alpha_eta                                                        (16)
    sigma_eta = TD estimate of alpha_eta'                                               (15)
    u_eta     = -e + g e3 + (k_t/m) eta' - z_eta3 + sigma_eta
                - (k21 + xi1) tanh(m2 e2) - k22 h(e2) + xi_eta2                         (17)
    (u_f, phi_d, theta_d) = eq. 2(u_eta, psi);  u_bar_eta = eq. 3(u_eta);  du = u_bar - u

Rotational loop (rho_d = [phi_d, theta_d, psi_d], e_rho = rho - rho_d, yaw wrapped)::

    alpha_rho = rho_d' - k11 tanh(m1 e_rho) - k12 h(e_rho)                              (22)
    e2_rho    = rho' - alpha_rho                                                        (24)
    tau       = B_rho^-1 [-e_rho - A_rho - z_rho3 + sigma_rho
                          - (k21 + xi1) tanh(m2 e2_rho) - k22 h(e2_rho) + xi_rho2]      (25)
    d_tau     = B_rho sat(tau) - B_rho tau

with h(v) = sig^(1 + p + p sign(|v| - 1))(v) (exponent 1 inside |v| < 1, 1 + 2p outside)
and B_rho^-1 = J W^-1. Saturation auxiliary variables (eq. 18, 26), f = -xi - k31 sign(xi)
- k32 h(xi)::

    xi' = f - (|e2|^2 + |du|^2) / max(|xi|^2, delta^2) xi + du    if |xi| >= delta or du != 0
    xi' = f                                                         if |xi| < delta and du = 0

e2 = eta' - alpha_eta (not e' - alpha): the printed "e2_rho = e_rho' - alpha_rho" contradicts
V4' of Sec. 3.2 (and counts rho_d' twice); rho' - alpha_rho is what the proof uses. The
rates rho_d' of the attitude commands phi_d, theta_d are not given in the paper; a third TD
(eq. 15 form) estimates them, psi_d' comes from the reference. u_eta is projected onto
what a thrust vector can realise (a_z + g >= min_vertical, tilt <= max_tilt) before eq. 2;
the difference is part of du like eq. 3's saturation.

Sampling (Sec. 4: 200 Hz, controller states by Euler): ``sample_time`` must equal the
loop's control_dt. With ``discretisation="implicit"`` (default) the TDs and FTDOs take the
implicit Euler step to each sample (:mod:`fixedtime.observers.implicit_step`): they are
corrected with the current sample before the law uses them, and the loop's Euler update
lands on the stepped states. ``"explicit"`` is forward Euler of eq. 11-23 (it diverges at
200 Hz with Table 2 gains). xi always takes a linearly implicit step. With
``sample_time=None`` the blocks are continuous-time (any integrator). All gap-filling
choices: docs/assumptions.md (quadrotor_controllers).
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike

from fixedtime.core.blocks import SignalInfo
from fixedtime.core.functions import abs_pow, sat, sig
from fixedtime.core.pytree import pytree_dataclass, static_field
from fixedtime.core.validate import in_open, positive, require
from fixedtime.observers.quadrotor_ftdo import (
    GRAVITY_IN_VIRTUAL_CONTROL,
    FTDOGains,
    FTDOState,
    ftdo_derivative,
    ftdo_init,
    ftdo_sample_init,
    ftdo_sample_step,
    rotational_ftdo_gains,
    translational_ftdo_gains,
    translational_known_acceleration,
)
from fixedtime.observers.tracking_differentiator import FixedTimeTD, TDState
from fixedtime.plants.actuators import is_concrete
from fixedtime.plants.quadrotor import (
    QuadrotorMeasurement,
    QuadrotorParams,
    euler_trig,
    rotational_terms,
    saturate_virtual_control,
    thrust_and_attitude,
)
from fixedtime.references.quadrotor import QuadrotorReference, wrap_angle

__all__ = [
    "LoopGains",
    "NFTBSState",
    "QuadrotorNFTBS",
    "attitude_error",
    "damping",
    "euler_rate_matrix_inv",
    "h_switch",
    "local_linear_gains",
    "measurement_state",
    "realisable_virtual_control",
    "rotational_table2",
    "thrust_command",
    "translational_table2",
    "virtual_control",
    "xi_derivative",
]

_E3 = (0.0, 0.0, 1.0)


# ------------------------------------------------------------------ shared pieces


def h_switch(v: ArrayLike, p: float) -> Array:
    """h(v) = sig^(1 + p + p sign(|v| - 1))(v), eq. 14 / 17 / 18 / 22 / 25 / 26: v inside
    |v| <= 1 (at |v| = 1 every exponent gives v), sig^(1 + 2p)(v) outside."""
    v = jnp.asarray(v)
    return jnp.where(jnp.abs(v) > 1.0, sig(v, 1.0 + 2.0 * p), v)


def measurement_state(y: QuadrotorMeasurement) -> Array:
    """The flat plant state [eta, eta', rho, omega] rebuilt from an exact measurement."""
    return jnp.concatenate([y.position, y.velocity, y.euler, y.omega])


def euler_rate_matrix_inv(rho: ArrayLike) -> Array:
    """W(rho)^-1 (omega = W^-1 rho'): [[1, 0, -S theta], [0, C phi, S phi C theta],
    [0, -S phi, C phi C theta]]."""
    cf, sf, ct, st, _, _, _ = euler_trig(rho)
    return jnp.array([
        [1.0, 0.0, -st],
        [0.0, cf, sf * ct],
        [0.0, -sf, cf * ct],
    ])  # fmt: skip


def virtual_control(rate_d: ArrayLike, e: ArrayLike, g: LoopGains) -> Array:
    """alpha = q_d' - k11 tanh(m1 e) - k12 h(e), eq. 14 (eta) / 22 (rho)."""
    v = lambda a: jnp.asarray(a, dtype=float)  # noqa: E731
    e = jnp.asarray(e)
    return jnp.asarray(rate_d) - v(g.k11) * jnp.tanh(v(g.m1) * e) - v(g.k12) * h_switch(e, g.p)


def damping(e2: ArrayLike, g: LoopGains) -> Array:
    """-(k21 + xi1) tanh(m2 e2) - k22 h(e2): the e2 terms of eq. 17 (eta) / 25 (rho)."""
    v = lambda a: jnp.asarray(a, dtype=float)  # noqa: E731
    e2 = jnp.asarray(e2)
    return -(v(g.k21) + v(g.xi1)) * jnp.tanh(v(g.m2) * e2) - v(g.k22) * h_switch(e2, g.p)


def local_linear_gains(g: LoopGains) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(c1, c2) of the backstepping law that NFTBS reduces to near the origin (1/s).

    tanh(m x) ~ m x and h(x) = x for |x| <= 1, so eq. 14 / 22 give alpha ~ q_d' - c1 e
    with c1 = k11 m1 + k12, and the e2 terms of eq. 17 / 25 give -c2 e2 with
    c2 = (k21 + xi1) m2 + k22: the classical backstepping q'' = alpha' - e - c2 e2 of
    :class:`~fixedtime.controllers.quadrotor_baselines.QuadrotorBackstepping`."""
    c1 = tuple(float(k * m + k2) for k, m, k2 in zip(g.k11, g.m1, g.k12, strict=True))
    c2 = tuple(
        float((k + x) * m + k2) for k, x, m, k2 in zip(g.k21, g.xi1, g.m2, g.k22, strict=True)
    )
    return c1, c2


def realisable_virtual_control(
    u_eta: ArrayLike, min_vertical: ArrayLike, max_tilt: ArrayLike
) -> Array:
    """Project u_eta (gravity included) onto what a thrust vector can produce (ours).

    Eq. 2c is undefined for a_z + g <= 0 (the rotors cannot push down) and Assumption 1
    needs |phi|, |theta| < pi/2. We raise the vertical component to ``min_vertical``
    (m/s^2) and scale the horizontal part so the tilt stays below ``max_tilt`` (rad). Like
    eq. 3, the difference goes into u_bar_eta - u_eta, seen by xi (eq. 18) and the FTDO.
    """
    u = jnp.asarray(u_eta)
    fz = jnp.maximum(u[2], min_vertical)
    h2 = u[0] ** 2 + u[1] ** 2
    hmax = jnp.tan(max_tilt) * fz
    hn = jnp.sqrt(jnp.where(h2 > 0, h2, 1.0))
    scale = jnp.where(h2 > hmax**2, hmax / hn, 1.0)
    return jnp.stack([u[0] * scale, u[1] * scale, fz])


def thrust_command(
    u_eta: ArrayLike,
    psi: ArrayLike,
    params: QuadrotorParams,
    min_vertical: ArrayLike = 0.0,
    max_tilt: ArrayLike = 1.5,
) -> tuple[Array, Array, Array, Array]:
    """(u_f, phi_d, theta_d, u_bar_eta) from the virtual control, eq. 2-3 (gravity in u_eta).

    u_eta is first made realisable (:func:`realisable_virtual_control`), then eq. 2 gives
    u_f, phi_d, theta_d and eq. 3 the saturated u_bar_eta. ``psi`` is the measured yaw:
    eq. 2b-2c then invert A(rho) u_f / m = u_eta exactly for the yaw the vehicle has.
    """
    u_r = realisable_virtual_control(u_eta, min_vertical, max_tilt)
    th = thrust_and_attitude(u_r, psi, params, GRAVITY_IN_VIRTUAL_CONTROL)
    u_bar = saturate_virtual_control(u_r, params, GRAVITY_IN_VIRTUAL_CONTROL)
    return th.u_f, th.phi_d, th.theta_d, u_bar


def attitude_error(rho: ArrayLike, rho_d: ArrayLike) -> Array:
    """e_rho = rho - rho_d with the yaw component wrapped to [-pi, pi)."""
    e = jnp.asarray(rho) - jnp.asarray(rho_d)
    return e.at[2].set(wrap_angle(e[2]))


def xi_derivative(
    xi: Array,
    e2: Array,
    du: Array,
    k31: ArrayLike,
    k32: ArrayLike,
    p: ArrayLike,
    delta: ArrayLike,
    sample_time: float | None = None,
) -> Array:
    """Saturation auxiliary variable, eq. 18 / 26 (regularised inside the delta ball).

    f = -xi - k31 sign(xi) - k32 h(xi). The printed 1/|xi|^2 is replaced by
    1/max(|xi|^2, delta^2): identical wherever |xi| >= delta, and finite at xi = 0, from
    which the paper's law is undefined when du != 0 (xi(0) = 0).

    ``sample_time`` (the controller period Ts, sampled-data mode): the returned rate is
    (xi+ - xi) / Ts of a linearly implicit Euler step, in which the stiff radial terms
    -(1 + k32 |xi|^(q-1) + gain) xi are taken at xi+ and the k31 sign term stops at 0
    instead of crossing it. Explicit Euler of eq. 18 is unstable once
    Ts (|e2|^2 + |du|^2) / delta^2 > 2 (measured: xi ~ 1e200 within 0.1 s at 200 Hz).
    The fixed points and the continuous-time limit are those of eq. 18.
    """
    k31, k32, delta = jnp.asarray(k31), jnp.asarray(k32), jnp.asarray(delta)
    n2 = jnp.sum(xi**2)
    du_on = jnp.sum(du**2) > 0
    active = (n2 >= delta**2) | du_on
    gain = jnp.where(active, (jnp.sum(e2**2) + jnp.sum(du**2)) / jnp.maximum(n2, delta**2), 0.0)
    inject = jnp.where(active, du, 0.0)
    if sample_time is None:
        f = -xi - k31 * jnp.sign(xi) - k32 * h_switch(xi, p)
        return f - gain * xi + inject
    ts = float(sample_time)
    stiff = 1.0 + k32 * jnp.where(jnp.abs(xi) > 1.0, abs_pow(xi, 2.0 * p), 1.0) + gain
    towards0 = xi - ts * k31 * jnp.sign(xi)
    towards0 = jnp.where(jnp.sign(towards0) == jnp.sign(xi), towards0, 0.0)
    xi_next = (towards0 + ts * inject) / (1.0 + ts * stiff)
    return (xi_next - xi) / ts


# ------------------------------------------------------------------ gains


def _vec3(v: Any) -> tuple[float, float, float]:
    return tuple(float(a) for a in np.broadcast_to(np.asarray(v, dtype=float), (3,)))


@pytree_dataclass
class LoopGains:
    """Gains of one NFTBS loop (eq. 14-18 translational, 22-26 rotational), per channel.

    Table 2 gives p, k11, k12, m1, k21 + xi1, k22, m2; the split of k21 + xi1, the
    auxiliary-variable gains k31, k32 and delta, and the stated observer residual
    ``delta_obs`` (delta_eta / delta_rho of Lemma 4 / 5) are ours.
    """

    p: float = static_field(default=0.5)  # Table 2 p_eta / p_rho; 0 < p < 1 (eq. 14)
    k11: tuple[float, ...] = (1.2, 1.2, 1.2)  # Table 2
    k12: tuple[float, ...] = (0.2, 0.2, 0.2)  # Table 2
    m1: tuple[float, ...] = (10.0, 10.0, 10.0)  # Table 2 m_eta11
    k21: tuple[float, ...] = (1.0, 1.0, 1.0)  # ours: Table 2 gives k21 + xi1 = 5
    xi1: tuple[float, ...] = (4.0, 4.0, 4.0)  # ours (Sec. 4.1 cases: 2, 4, 5, 8)
    k22: tuple[float, ...] = (1.5, 1.5, 1.5)  # Table 2
    m2: tuple[float, ...] = (5.0, 5.0, 5.0)  # Table 2 m_eta21
    k31: tuple[float, ...] = (0.1, 0.1, 0.1)  # ours, eq. 18
    k32: tuple[float, ...] = (1.0, 1.0, 1.0)  # ours, eq. 18
    delta: float = 1.0  # ours, eq. 18 ball radius
    delta_obs: float = 1.0  # ours: stated |Delta_tilde| bound after T_1 (Lemma 4)

    def __post_init__(self) -> None:
        if not is_concrete(self):
            return
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            object.__setattr__(
                self, f.name, float(v) if f.name in ("p", "delta", "delta_obs") else _vec3(v)
            )
        in_open("LoopGains.p", self.p, 0.0, 1.0, "eq. 14 / 22: 0 < p < 1")
        for name in ("k11", "k12", "m1", "k22", "m2"):
            positive(
                f"LoopGains.{name}", getattr(self, name), "eq. 14-17 / 22-25: positive vectors"
            )
        positive("LoopGains.k21", self.k21, "eq. 17 / 25: positive vector")
        positive("LoopGains.xi1", self.xi1, "Theorem 1 / 2: xi1 > 0")
        positive("LoopGains.k31", self.k31, "eq. 18 / 26: positive vector")
        positive("LoopGains.k32", self.k32, "eq. 18 / 26: positive vector")
        positive("LoopGains.delta", self.delta, "eq. 18 / 26: delta > 0")
        positive("LoopGains.delta_obs", self.delta_obs, "Lemma 4 / 5: delta_eta > 0")

    def theorem_condition(self) -> bool:
        """Theorem 1 / 2: xi1_min > delta_obs + delta."""
        return min(self.xi1) > self.delta_obs + self.delta


def translational_table2() -> LoopGains:
    """Table 2, translational loop (k21 + xi1 = 5 split as 1 + 4)."""
    return LoopGains()


def rotational_table2() -> LoopGains:
    """Table 2, rotational loop (k21 + xi1 = 40 split as 20 + 20); delta_obs = 5 rad/s^2."""
    return LoopGains(
        p=0.5,
        k11=(20.0,) * 3,
        k12=(1.2,) * 3,
        m1=(5.0,) * 3,
        k21=(20.0,) * 3,
        xi1=(20.0,) * 3,
        k22=(1.5,) * 3,
        m2=(3.0,) * 3,
        k31=(0.1,) * 3,
        k32=(1.0,) * 3,
        delta=1.0,
        delta_obs=5.0,
    )


# ------------------------------------------------------------------ the controller


class NFTBSState(NamedTuple):
    """Controller state z: observers, tracking differentiators, auxiliary variables."""

    obs_eta: FTDOState
    obs_rho: FTDOState
    td_eta: TDState  # alpha_eta (eq. 15)
    td_rho: TDState  # alpha_rho (eq. 23)
    td_att: TDState  # (phi_d, theta_d): their rates for rho_d' (ours)
    xi_eta: Array  # xi_eta2 (eq. 18)
    xi_rho: Array  # xi_rho2 (eq. 26)
    b_eta: Array  # known acceleration of eq. 11 held since the last sample (implicit steps)
    b_rho: Array  # known acceleration of eq. 19 held since the last sample (implicit steps)


@pytree_dataclass
class QuadrotorNFTBS:
    """FTDOB-NFTBS (``use_observer=True``) or NFTBS (False: z_eta3 = z_rho3 = 0 in eq. 17,
    25; the observers still run and are logged). u = [u_f, tau_1, tau_2, tau_3]."""

    params: QuadrotorParams = dataclasses.field(default_factory=QuadrotorParams)
    eta: LoopGains = dataclasses.field(default_factory=translational_table2)
    rho: LoopGains = dataclasses.field(default_factory=rotational_table2)
    obs_eta: FTDOGains = dataclasses.field(default_factory=translational_ftdo_gains)
    obs_rho: FTDOGains = dataclasses.field(default_factory=rotational_ftdo_gains)
    td_eta: FixedTimeTD = dataclasses.field(
        default_factory=lambda: FixedTimeTD(r1=10.0, r2=100.0, mu=1.0)
    )
    td_rho: FixedTimeTD = dataclasses.field(
        default_factory=lambda: FixedTimeTD(r1=60.0, r2=1.0e6, mu=1.0)
    )
    td_att: FixedTimeTD = dataclasses.field(
        default_factory=lambda: FixedTimeTD(r1=30.0, r2=500.0, mu=1.0)
    )
    use_observer: bool = static_field(default=True)
    sample_time: float | None = static_field(default=0.005)  # s, Ts = control_dt (Sec. 4)
    discretisation: str = static_field(default="implicit")  # of the TDs/FTDOs at Ts
    min_vertical: float = 0.5  # m/s^2, realisability floor of a_z + g (ours)
    max_tilt: float = 1.0  # rad, tilt bound of the commanded thrust (ours, Assumption 1)

    signal_info: ClassVar[dict[str, SignalInfo]] = {
        "d_hat_eta": SignalInfo("m/s^2", ("x", "y", "z"), "z_eta3, estimate of Delta_eta (11)"),
        "d_hat_rho": SignalInfo("rad/s^2", ("phi", "theta", "psi"), "z_rho3 (19)"),
        "u_eta": SignalInfo("m/s^2", ("x", "y", "z"), "virtual control with +g (17)"),
        "u_bar_eta": SignalInfo("m/s^2", ("x", "y", "z"), "saturated virtual control (3)"),
        "xi_eta2": SignalInfo("m/s^2", ("x", "y", "z"), "auxiliary variable (18)"),
        "xi_rho2": SignalInfo("rad/s^2", ("phi", "theta", "psi"), "auxiliary variable (26)"),
        "rho_d": SignalInfo("rad", ("phi", "theta", "psi"), "desired attitude (2b, 2c)"),
    }

    def __post_init__(self) -> None:
        if not is_concrete(self):
            return
        require(
            self.discretisation in ("implicit", "explicit"),
            "discretisation",
            f"be 'implicit' or 'explicit' (got {self.discretisation!r})",
            "Sec. 4 (controller states stepped by Euler)",
        )
        if self.sample_time is not None:
            positive("sample_time", self.sample_time, "the controller period control_dt")
        if self.use_observer:
            for loop, name, thm in ((self.eta, "eta", "Theorem 1"), (self.rho, "rho", "Theorem 2")):
                require(
                    loop.theorem_condition(),
                    f"{name}.xi1",
                    f"satisfy xi1_min > delta_obs + delta (xi1 {loop.xi1}, delta_obs "
                    f"{loop.delta_obs}, delta {loop.delta})",
                    thm,
                )

    # -- the law -------------------------------------------------------------------------
    @property
    def _implicit(self) -> bool:
        """TDs and FTDOs stepped implicitly to each sample (sampled-data, the default)."""
        return self.sample_time is not None and self.discretisation == "implicit"

    def _td(self, name: str, state: TDState, signal: Array) -> tuple[Array, TDState]:
        """(estimate of signal', TD state at this sample) of eq. 15 / 23."""
        td = getattr(self, name)
        if self._implicit:
            new, rate = td.sample_step(state, signal, self.sample_time)
            return rate, new
        return td.rate(state, signal), state

    def _law(self, z: NFTBSState, y: QuadrotorMeasurement, ref: QuadrotorReference) -> dict:
        P, ge, gr = self.params, self.eta, self.rho
        g_e3 = P.g * jnp.asarray(_E3)
        on = 1.0 if self.use_observer else 0.0
        obs_eta, obs_rho = z.obs_eta, z.obs_rho
        if self._implicit:  # correct the observers with this sample (eq. 11, 19)
            ts = self.sample_time
            obs_eta = ftdo_sample_step(self.obs_eta, obs_eta, y.position, z.b_eta, ts)
            obs_rho = ftdo_sample_step(self.obs_rho, obs_rho, y.euler, z.b_rho, ts)
        # translational loop, eq. 14-17
        e = y.position - ref.position
        alpha_eta = virtual_control(ref.velocity, e, ge)
        e2 = y.velocity - alpha_eta
        sigma_eta, td_eta = self._td("td_eta", z.td_eta, alpha_eta)
        u_eta = (
            -e
            + g_e3
            + (P.k_t / P.m) * y.velocity
            - on * obs_eta.z3
            + sigma_eta
            + damping(e2, ge)
            + z.xi_eta
        )
        u_f, phi_d, theta_d, u_bar = thrust_command(
            u_eta, y.euler[2], P, self.min_vertical, self.max_tilt
        )
        du = u_bar - u_eta
        # rotational loop, eq. 22-25
        att_d = jnp.stack([phi_d, theta_d])
        rho_d = jnp.concatenate([att_d, jnp.asarray(ref.yaw)[None]])
        att_d_dot, td_att = self._td("td_att", z.td_att, att_d)
        rho_d_dot = jnp.concatenate([att_d_dot, jnp.asarray(ref.yaw_rate)[None]])
        e_rho = attitude_error(y.euler, rho_d)
        alpha_rho = virtual_control(rho_d_dot, e_rho, gr)
        e2_rho = y.euler_rates - alpha_rho
        sigma_rho, td_rho = self._td("td_rho", z.td_rho, alpha_rho)
        A_rho, B_rho = rotational_terms(measurement_state(y), P)
        acc_cmd = -e_rho - A_rho - on * obs_rho.z3 + sigma_rho + damping(e2_rho, gr) + z.xi_rho
        tau = P.inertia @ (euler_rate_matrix_inv(y.euler) @ acc_cmd)
        tau_sat = sat(tau, jnp.asarray(P.tau_max))
        dtau = B_rho @ (tau_sat - tau)
        return {
            "e_eta": e,
            "e2_eta": e2,
            "alpha_eta": alpha_eta,
            "sigma_eta": sigma_eta,
            "u_eta": u_eta,
            "u_bar_eta": u_bar,
            "delta_u_eta": du,
            "u_f_cmd": u_f,
            "att_d": att_d,
            "rho_d": rho_d,
            "rho_d_dot": rho_d_dot,
            "e_rho": e_rho,
            "e2_rho": e2_rho,
            "alpha_rho": alpha_rho,
            "sigma_rho": sigma_rho,
            "A_rho": A_rho,
            "delta_tau": dtau,
            "tau": tau,
            "b_eta": translational_known_acceleration(u_bar, y.velocity, P),
            "b_rho": A_rho + B_rho @ tau_sat,  # known part of eq. 19
            "states": (obs_eta, obs_rho, td_eta, td_rho, td_att),  # at this sample
        }

    # -- block contract --------------------------------------------------------------------
    def init(self, t0: Array, y0: QuadrotorMeasurement, ref0: QuadrotorReference) -> NFTBSState:
        """Observers on the measurement, xi = 0, each TD on its signal at t0 with zero rate."""
        z3 = jnp.zeros(3)
        z2 = jnp.zeros(2)
        if self._implicit:
            ts = self.sample_time
            obs_eta = ftdo_sample_init(y0.position, y0.velocity, ts)
            obs_rho = ftdo_sample_init(y0.euler, y0.euler_rates, ts)
        else:
            obs_eta = ftdo_init(y0.position, y0.velocity)
            obs_rho = ftdo_init(y0.euler, y0.euler_rates)
        alpha0 = virtual_control(ref0.velocity, y0.position - ref0.position, self.eta)
        z = NFTBSState(
            obs_eta=obs_eta,
            obs_rho=obs_rho,
            td_eta=self.td_eta.init(alpha0),
            td_rho=self.td_rho.init(z3),
            td_att=self.td_att.init(z2),
            xi_eta=z3,
            xi_rho=z3,
            b_eta=z3,
            b_rho=z3,
        )
        z = z._replace(td_att=self.td_att.init(self._law(z, y0, ref0)["att_d"]))
        return z._replace(td_rho=self.td_rho.init(self._law(z, y0, ref0)["alpha_rho"]))

    def output(
        self, t: Array, z: NFTBSState, y: QuadrotorMeasurement, ref: QuadrotorReference
    ) -> tuple[Array, dict[str, Array]]:
        return self._output(self._law(z, y, ref), z)

    def derivative(
        self,
        t: Array,
        z: NFTBSState,
        y: QuadrotorMeasurement,
        ref: QuadrotorReference,
        u_applied: Array,
    ) -> NFTBSState:
        """Eq. 11, 15, 18, 19, 23, 26. Uses the commanded (nominally saturated) inputs, never
        ``u_applied``: the controller does not know E (the failure is in Delta). With a
        sample time this is (z+ - z) / Ts of :meth:`update`."""
        return self._derivative(self._law(z, y, ref), z, y)

    def _derivative(self, k: dict, z: NFTBSState, y: QuadrotorMeasurement) -> NFTBSState:
        if self.sample_time is None:
            return self._rate(k, z, y)
        ts = self.sample_time
        return jax.tree_util.tree_map(lambda a, b: (a - b) / ts, self._next(k, z, y), z)

    def output_and_rate(
        self, t: Array, z: NFTBSState, y: QuadrotorMeasurement, ref: QuadrotorReference
    ) -> tuple[Array, dict[str, Array], Any]:
        """output and derivative from one evaluation of the law."""
        k = self._law(z, y, ref)
        u, signals = self._output(k, z)
        return u, signals, lambda u_applied: self._derivative(k, z, y)

    def update(
        self,
        t: Array,
        z: NFTBSState,
        y: QuadrotorMeasurement,
        ref: QuadrotorReference,
        u_applied: Array,
    ) -> NFTBSState:
        """The states at the next sample (sampled-data, ``sample_time`` = control_dt): the
        TDs and FTDOs stepped implicitly to this sample, xi by its linearly implicit step."""
        return self._next(self._law(z, y, ref), z, y)

    def output_and_update(
        self, t: Array, z: NFTBSState, y: QuadrotorMeasurement, ref: QuadrotorReference
    ) -> tuple[Array, dict[str, Array], Any]:
        """output and update from one evaluation of the law (see the loop)."""
        k = self._law(z, y, ref)
        u, signals = self._output(k, z)
        return u, signals, lambda u_applied: self._next(k, z, y)

    def _output(self, k: dict, z: NFTBSState) -> tuple[Array, dict[str, Array]]:
        u = jnp.concatenate([k["u_f_cmd"][None], k["tau"]])
        signals = {
            name: k[name]
            for name in (
                "e_eta", "e2_eta", "alpha_eta", "sigma_eta", "u_eta", "u_bar_eta",
                "delta_u_eta", "rho_d", "rho_d_dot", "e_rho", "e2_rho", "alpha_rho",
                "sigma_rho", "delta_tau",
            )
        }  # fmt: skip
        obs_eta, obs_rho = k["states"][:2]
        signals.update(
            d_hat_eta=obs_eta.z3,
            d_hat_rho=obs_rho.z3,
            eta_hat=obs_eta.z1,
            eta_dot_hat=obs_eta.z2,
            xi_eta2=z.xi_eta,
            xi_rho2=z.xi_rho,
            sat_active_eta=(jnp.sum(k["delta_u_eta"] ** 2) > 0).astype(float),
            sat_active_rho=(jnp.sum(k["delta_tau"] ** 2) > 0).astype(float),
        )
        return u, signals

    def _xi_rates(self, k: dict, z: NFTBSState) -> tuple[Array, Array]:
        """Eq. 18 and 26 (linearly implicit over the sample when ``sample_time`` is set)."""
        ge, gr = self.eta, self.rho
        return (
            xi_derivative(
                z.xi_eta, k["e2_eta"], k["delta_u_eta"], ge.k31, ge.k32, ge.p, ge.delta,
                self.sample_time,
            ),
            xi_derivative(
                z.xi_rho, k["e2_rho"], k["delta_tau"], gr.k31, gr.k32, gr.p, gr.delta,
                self.sample_time,
            ),
        )  # fmt: skip

    def _rate(self, k: dict, z: NFTBSState, y: QuadrotorMeasurement) -> NFTBSState:
        """Continuous-time rates of every state (explicit Euler when sampled)."""
        zeros = jnp.zeros(3)
        xi_eta, xi_rho = self._xi_rates(k, z)
        return NFTBSState(
            obs_eta=ftdo_derivative(self.obs_eta, z.obs_eta, y.position, k["b_eta"]),
            obs_rho=ftdo_derivative(self.obs_rho, z.obs_rho, y.euler, k["b_rho"]),
            td_eta=self.td_eta.derivative(z.td_eta, k["alpha_eta"]),
            td_rho=self.td_rho.derivative(z.td_rho, k["alpha_rho"]),
            td_att=self.td_att.derivative(z.td_att, k["att_d"]),
            xi_eta=xi_eta,
            xi_rho=xi_rho,
            b_eta=zeros,
            b_rho=zeros,
        )

    def _next(self, k: dict, z: NFTBSState, y: QuadrotorMeasurement) -> NFTBSState:
        """The states at the next sample (``sample_time`` set)."""
        ts = self.sample_time
        if not self._implicit:
            return jax.tree_util.tree_map(lambda a, b: a + ts * b, z, self._rate(k, z, y))
        xi_eta, xi_rho = self._xi_rates(k, z)
        return NFTBSState(
            *k["states"], z.xi_eta + ts * xi_eta, z.xi_rho + ts * xi_rho, k["b_eta"], k["b_rho"]
        )
