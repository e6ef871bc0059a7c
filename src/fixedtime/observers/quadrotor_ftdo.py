"""Fixed-time disturbance observers of the quadrotor paper (eq. 11-12 and 19-20).

Huang et al., Drones 9(1) 67, 2025, Sec. 3.1-3.2. Both loops are second-order systems
``q'' = b(t) + Delta`` with a known part ``b`` and a total disturbance ``Delta``:

* translational (eq. 5, gravity inside the virtual control, see below)::

      eta'' = u_bar_eta - g e3 - (k_t/m) eta' + Delta_eta,
      Delta_eta = d_eta/m + A(rho) E_eta sat(u_f)/m - u_bar_eta

* rotational (eq. 7)::

      rho'' = A_rho + B_rho sat(tau) + Delta_rho,
      Delta_rho = B_rho (E_rho - I) sat(tau) + W J^-1 d_rho

The observer (eq. 11 / 19, with q_tilde = q - z1)::

    z1' = fal1(q_tilde) + z2
    z2' = fal2(q_tilde) + b
    z3' = (fal3(q_tilde) - z3) / t_c

    fal1(e) = lambda1 (sig^(1/2)(e) + sig^(3/2)(e))                       (12)
    fal2(e) = lambda2 (1/2 sign(e) + 2 e + 3/2 sig^2(e))                   (12)
    fal3(e) = lambda3 sign(e)                                              (12)

z1, z2, z3 estimate q, q', Delta. Why the signs: with e1 = q - z1, e2 = q' - z2 the error
system is e1' = e2 - fal1(e1), e2' = Delta - fal2(e1), a uniform robust exact
differentiator (fal2 = fal1' fal1 / lambda-scaled) perturbed by Delta. On the sliding set
e1 = e2 = 0 the equivalent value of fal2 is Delta, i.e. [sign e1]_eq = 2 Delta / lambda2,
so the low-pass filtered lambda3 sign(e1) tends to (2 lambda3 / lambda2) Delta: it is an
unbiased estimate when lambda3 = lambda2 / 2, our default. The super-twisting sliding
condition at the origin is lambda2 / 2 > D_bar; Lemma 4/5 as printed asks for less
(lambda2 > D_bar on its second branch). We validate Lemma 4/5 and choose defaults that
satisfy both (docs/assumptions.md (quadrotor_controllers)).

Gravity convention: the controllers in this package use the eq. 5/11/17 reading, in which
the virtual control u_eta already contains +g e3 (``includes_gravity=True`` of
:mod:`fixedtime.plants.quadrotor`); the true Delta_eta below uses the same convention.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike

from fixedtime.core.functions import sat
from fixedtime.core.pytree import pytree_dataclass
from fixedtime.core.validate import positive, require
from fixedtime.observers.implicit_step import implicit_injection
from fixedtime.observers.tracking_differentiator import td_phi1, td_phi2
from fixedtime.plants.actuators import is_concrete
from fixedtime.plants.quadrotor import (
    QuadrotorDisturbance,
    QuadrotorParams,
    euler_rate_matrix,
    euler_rate_matrix_dot,
    quadrotor_dynamics,
    rotational_lumped_disturbance,
    rotational_terms,
    translational_lumped_disturbance,
)

__all__ = [
    "FTDOGains",
    "FTDOState",
    "GRAVITY_IN_VIRTUAL_CONTROL",
    "fal1",
    "fal2",
    "fal3",
    "ftdo_derivative",
    "ftdo_init",
    "ftdo_sample_init",
    "ftdo_sample_step",
    "lemma45_holds",
    "rotational_ftdo_gains",
    "total_disturbances_from_log",
    "translational_ftdo_gains",
    "translational_known_acceleration",
    "true_rotational_disturbance",
    "true_translational_disturbance",
]

# The virtual control u_eta contains +g e3 (eq. 5, 11, 17 as printed); eq. 2-3 are then
# evaluated with includes_gravity=True. One convention for the whole package.
GRAVITY_IN_VIRTUAL_CONTROL = True


def fal1(e: ArrayLike, lam1: ArrayLike) -> Array:
    """fal1(e) = lambda1 (sig^(1/2)(e) + sig^(3/2)(e)), eq. 12 / 20 (= lambda1 phi1 of the TD
    with mu = 1)."""
    return jnp.asarray(lam1) * td_phi1(e, 1.0)


def fal2(e: ArrayLike, lam2: ArrayLike, s: ArrayLike | None = None) -> Array:
    """fal2(e) = lambda2 (1/2 sign(e) + 2 e + 3/2 sig^2(e)), eq. 12 / 20 (= lambda2 phi2 of
    the TD with mu = 1); ``s`` replaces sign(e) by a selection in [-1, 1]."""
    return jnp.asarray(lam2) * td_phi2(e, 1.0, s)


def fal3(e: ArrayLike, lam3: ArrayLike) -> Array:
    """fal3(e) = lambda3 sign(e), eq. 12 / 20."""
    return jnp.asarray(lam3) * jnp.sign(jnp.asarray(e))


def lemma45_holds(lam1: ArrayLike, lam2: ArrayLike, d_bar: ArrayLike) -> np.ndarray:
    """Per channel: (lambda1, lambda2) in Omega_lambda of Lemma 4 (eq. 13) / Lemma 5 (eq. 21).

    Omega = {0 < l1 <= 2 sqrt(D), l2 > l1^2/8 + 2 D^2/l1^2} U {l1 > 2 sqrt(D), l2 > D}
    (square root and inequality signs restored; the two branches meet at l1 = 2 sqrt(D),
    where both bounds equal D).
    """
    l1, l2, d = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (lam1, lam2, d_bar)))
    root = 2.0 * np.sqrt(d)
    with np.errstate(divide="ignore", invalid="ignore"):
        low = (l1 > 0) & (l1 <= root) & (l2 > l1**2 / 8.0 + 2.0 * d**2 / l1**2)
    high = (l1 > root) & (l2 > d)
    return np.atleast_1d(low | high)


def _vec3(v: Any) -> tuple[float, float, float]:
    arr = np.broadcast_to(np.asarray(v, dtype=float), (3,))
    return tuple(float(a) for a in arr)


@pytree_dataclass
class FTDOGains:
    """Gains of one FTDO (eq. 11-12 or 19-20), per channel (3 values or a scalar).

    ``d_bar`` is the stated bound D_bar on |Delta| (Lemma 4/5); ``lambda3 = None`` means
    lambda2 / 2 (the unbiased equivalent-injection choice, see the module docstring).
    ``name`` and ``lemma`` only label validation messages.
    """

    lambda1: tuple[float, ...] = (10.0, 10.0, 10.0)
    lambda2: tuple[float, ...] = (40.0, 40.0, 40.0)
    lambda3: tuple[float, ...] | None = None
    t_c: float = 0.05  # s, t_eta / t_rho of eq. 11 / 19 (ours)
    d_bar: tuple[float, ...] = (15.0, 15.0, 15.0)  # D_bar of Lemma 4 / 5 (ours)

    def __post_init__(self) -> None:
        if not is_concrete(self):
            return
        for name in ("lambda1", "lambda2", "d_bar"):
            object.__setattr__(self, name, _vec3(getattr(self, name)))
        if self.lambda3 is None:
            object.__setattr__(self, "lambda3", tuple(0.5 * v for v in self.lambda2))
        object.__setattr__(self, "lambda3", _vec3(self.lambda3))
        object.__setattr__(self, "t_c", float(self.t_c))
        src = "Lemma 4 (eq. 13) / Lemma 5 (eq. 21)"
        positive("FTDOGains.d_bar", self.d_bar, f"D_bar bounds |Delta|, {src}")
        positive("FTDOGains.lambda1", self.lambda1, f"{src}: lambda_1j > 0")
        positive("FTDOGains.lambda2", self.lambda2, f"{src}: lambda_2j > 0")
        positive("FTDOGains.lambda3", self.lambda3, "eq. 12 / 20: lambda_3 positive vector")
        positive("FTDOGains.t_c", self.t_c, "eq. 11 / 19: t_eta, t_rho > 0")
        ok = lemma45_holds(self.lambda1, self.lambda2, self.d_bar)
        require(
            bool(np.all(ok)),
            "(FTDOGains.lambda1, lambda2)",
            "lie in Omega_lambda = {0 < l1 <= 2 sqrt(D), l2 > l1^2/8 + 2 D^2/l1^2} U "
            f"{{l1 > 2 sqrt(D), l2 > D}} per channel (lambda1 {self.lambda1}, lambda2 "
            f"{self.lambda2}, D_bar {self.d_bar}; fails on channels "
            f"{[i for i, v in enumerate(ok) if not v]})",
            src,
        )


def translational_ftdo_gains() -> FTDOGains:
    """Our translational FTDO (eq. 11-12): D_bar = 15 m/s^2 covers the 50 % thrust loss at
    hover (g E ~ 4.9 m/s^2 rising to g as the command doubles) plus d_eta/m and attitude lag;
    lambda1 = 10 > 2 sqrt(15) (second branch of Lemma 4), lambda2 = 40 > 2 D_bar."""
    return FTDOGains(lambda1=(10.0,) * 3, lambda2=(40.0,) * 3, t_c=0.05, d_bar=(15.0,) * 3)


def rotational_ftdo_gains() -> FTDOGains:
    """Our rotational FTDO (eq. 19-20): D_bar = 50 rad/s^2 (0.175 N m on J_xx = 3.5e-3);
    lambda1 = 20 > 2 sqrt(50), lambda2 = 150 > 2 D_bar (Lemma 5, second branch)."""
    return FTDOGains(lambda1=(20.0,) * 3, lambda2=(150.0,) * 3, t_c=0.02, d_bar=(50.0,) * 3)


class FTDOState(NamedTuple):
    """z1 (estimate of q), z2 (of q'), z3 (of Delta), eq. 11 / 19."""

    z1: Array
    z2: Array
    z3: Array


def ftdo_init(q0: ArrayLike, qdot0: ArrayLike) -> FTDOState:
    """Start on the measurement: z1 = q(0), z2 = q'(0), z3 = 0 (not stated: ours)."""
    q0 = jnp.asarray(q0, dtype=float)
    return FTDOState(q0, jnp.asarray(qdot0, dtype=float), jnp.zeros_like(q0))


def ftdo_derivative(g: FTDOGains, s: FTDOState, q: ArrayLike, b: ArrayLike) -> FTDOState:
    """Eq. 11 / 19 with q_tilde = q - z1 and the known acceleration b."""
    e = jnp.asarray(q) - s.z1
    lam1, lam2, lam3 = (jnp.asarray(v, dtype=float) for v in (g.lambda1, g.lambda2, g.lambda3))
    return FTDOState(
        z1=fal1(e, lam1) + s.z2,
        z2=fal2(e, lam2) + jnp.asarray(b),
        z3=(fal3(e, lam3) - s.z3) / g.t_c,
    )


def translational_known_acceleration(
    u_bar_eta: ArrayLike, eta_dot: ArrayLike, params: QuadrotorParams
) -> Array:
    """b_eta = u_bar_eta - g e3 - (k_t/m) eta', the known part of eq. 5 / 11 (u_bar_eta with
    gravity inside, :data:`GRAVITY_IN_VIRTUAL_CONTROL`)."""
    e3 = jnp.asarray((0.0, 0.0, 1.0))
    return jnp.asarray(u_bar_eta) - params.g * e3 - (params.k_t / params.m) * jnp.asarray(eta_dot)


def ftdo_sample_init(q0: ArrayLike, qdot0: ArrayLike, ts: float) -> FTDOState:
    """The state one sample before t0 such that :func:`ftdo_sample_step` at t0 returns
    (q0, q'0, 0): z1 = q0 - Ts q'0, z2 = q'0, z3 = 0 (with b_prev = 0)."""
    q0, qdot0 = (jnp.asarray(v, dtype=float) for v in (q0, qdot0))
    return FTDOState(q0 - ts * qdot0, qdot0, jnp.zeros_like(q0))


def ftdo_sample_step(
    g: FTDOGains, s: FTDOState, q: ArrayLike, b_prev: ArrayLike, ts: float
) -> FTDOState:
    """Eq. 11 / 19 stepped to the sample q_k (sampled-data, implicit injections).

    ``s`` is the estimate at the previous sample and ``b_prev`` the known acceleration
    held since then (the zero-order-held input). The known part is integrated exactly over
    the hold, the injections by implicit Euler at the new error e = q_k - z1_k::

        z2_k = z2 + Ts (b_prev + fal2(e))
        z1_k = z1 + Ts z2 + Ts^2/2 b_prev + Ts fal1(e) + Ts^2 fal2(e)
        z3_k = (z3 + (Ts/t_c) lambda3 s) / (1 + Ts/t_c)

    with s the selected sign (:func:`~fixedtime.observers.implicit_step.implicit_injection`).
    For a constant Delta on the sliding set, fal2 = Delta and z3 -> (2 lambda3/lambda2) Delta
    within a few samples, with no numerical chattering; z2 then lags q' by Ts Delta / 2.
    """
    lam1, lam2, lam3 = (jnp.asarray(v, dtype=float) for v in (g.lambda1, g.lambda2, g.lambda3))
    q, b_prev = jnp.asarray(q, dtype=float), jnp.asarray(b_prev, dtype=float)
    c = q - s.z1 - ts * s.z2 - 0.5 * ts**2 * b_prev
    e, sel = implicit_injection(c, ts, lam1, lam2, 1.0)
    a = ts / g.t_c
    return FTDOState(
        z1=q - e,
        z2=s.z2 + ts * (b_prev + fal2(e, lam2, sel)),
        z3=(s.z3 + a * lam3 * sel) / (1.0 + a),
    )


# ------------------------------------------------------------------ truth beside estimates


def true_translational_disturbance(
    x: ArrayLike,
    u_applied: ArrayLike,
    u_bar_eta: ArrayLike,
    w: QuadrotorDisturbance,
    params: QuadrotorParams,
) -> Array:
    """True Delta_eta = d_eta/m + A(rho) E sat(u_f)/m - u_bar_eta (Sec. 3.1).

    ``u_applied`` is the actuator output [E sat(u_f), ...]; ``u_bar_eta`` the controller's
    eq. 3 virtual control (gravity included). Reuses
    :func:`fixedtime.plants.quadrotor.translational_lumped_disturbance`.
    """
    return translational_lumped_disturbance(
        x, jnp.asarray(u_applied)[0], u_bar_eta, w, params, GRAVITY_IN_VIRTUAL_CONTROL
    )


def true_rotational_disturbance(
    x: ArrayLike,
    u_applied: ArrayLike,
    u_cmd: ArrayLike,
    w: QuadrotorDisturbance,
    params: QuadrotorParams,
) -> Array:
    """True Delta_rho = B_rho (E sat(tau) - sat(tau)) + W J^-1 d_rho (Sec. 3.2, eq. 7).

    sat(tau) uses the nominal bounds tau_max (what the controller knows); ``u_applied`` is
    the actuator output. Reuses :func:`rotational_lumped_disturbance`.
    """
    tau_sat = sat(jnp.asarray(u_cmd)[1:4], jnp.asarray(params.tau_max))
    return rotational_lumped_disturbance(x, jnp.asarray(u_applied)[1:4], tau_sat, w, params)


def total_disturbances_from_log(
    signals: dict[str, Any], plant: QuadrotorParams, model: QuadrotorParams | None = None
) -> tuple[Array, Array]:
    """(Delta_eta, Delta_rho) true, per logged sample, from a closed-loop log.

    By the observers' own definition q'' = b + Delta (eq. 5, 7, 11, 19): the true plant's
    accelerations (``plant``, with u_applied and the logged d) minus the known part b that
    the controller computes with its ``model`` (default: the plant),
    b_eta = u_bar_eta - g e3 - (k_t/m) eta' and b_rho = A_rho + B_rho sat(tau). With
    model = plant this is Sec. 3's Delta (failure included, tested against
    :func:`true_translational_disturbance` / :func:`true_rotational_disturbance`); under a
    model error (Monte Carlo mass and J) it also holds that mismatch, which the FTDO sees.

    Needs the plant signals (position, velocity, euler, omega, d_eta, d_rho), ``u`` and
    ``u_applied`` (logged by the simulator) and the controller's ``u_bar_eta``. Works on
    any leading axes (time, trial); NaN samples (stopped trials) stay NaN.
    """
    model = plant if model is None else model
    pos = jnp.asarray(signals["position"])
    lead = pos.shape[:-1]
    x = jnp.concatenate(
        [jnp.asarray(signals[k]) for k in ("position", "velocity", "euler", "omega")], axis=-1
    ).reshape(-1, 12)
    u = jnp.asarray(signals["u"]).reshape(-1, 4)
    ua = jnp.asarray(signals["u_applied"]).reshape(-1, 4)
    ub = jnp.asarray(signals["u_bar_eta"]).reshape(-1, 3)
    de = jnp.asarray(signals["d_eta"]).reshape(-1, 3)
    dr = jnp.asarray(signals["d_rho"]).reshape(-1, 3)
    d_eta, d_rho = _total_batch(plant, model, x, u, ua, ub, de, dr)
    return d_eta.reshape(*lead, 3), d_rho.reshape(*lead, 3)


def _total_one(plant, model, x, u, ua, u_bar, d_eta, d_rho):
    xdot = quadrotor_dynamics(0.0, x, ua, QuadrotorDisturbance(d_eta, d_rho), plant)
    b_eta = translational_known_acceleration(u_bar, x[3:6], model)
    rho, omega = x[6:9], x[9:12]
    W = euler_rate_matrix(rho)
    rho_ddot = euler_rate_matrix_dot(rho, W @ omega) @ omega + W @ xdot[9:12]
    A_rho, B_rho = rotational_terms(x, model)
    b_rho = A_rho + B_rho @ sat(u[1:4], jnp.asarray(model.tau_max))
    return xdot[3:6] - b_eta, rho_ddot - b_rho


_total_batch = jax.jit(jax.vmap(_total_one, in_axes=(None, None, 0, 0, 0, 0, 0, 0)))
