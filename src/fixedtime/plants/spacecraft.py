"""Rigid spacecraft on SE(3) and a formation of followers about a virtual leader.

Zhang, Ye, Liu, Sun, "Adaptive fuzzy finite-time control for spacecraft formation with
communication delays and changing topologies", J. Franklin Inst. 2017 (the "formation
paper"), Sec. 2.2 (eq. 1-27) and Sec. 4 (eq. 83). The paper claims *practical finite-time*
convergence (to residual sets, Theorem 3), not fixed-time. Gap-filling choices:
``docs/assumptions.md (formation)``; reading of the garbled formulas:
``docs/papers/formation-notes.md``.

One spacecraft (eq. 1-10), SI units, angular first::

    C' = C omega^x,   R' = C v                                    (1), chi' = chi V^ (3)
    Xi V' = ad*_V Xi V + f(Xi) + Gamma_c + Gamma_d                 (10)

with C the rotation body -> inertial, R the position in the Earth-centred inertial frame,
V = [omega; v] the body velocities, Xi = diag(J, m I) and f = [M_g; f_g] (eq. 6-9)::

    f_g = -m mu R_b/r^3                               central gravity
          - 3 mu/r^5 J_1 R_b + 15/2 mu (R_b^T J R_b)/r^7 R_b    second-order, extended body (7)
          + m C^T a_J2(R)                                        J2 (8)
    M_g = 3 mu/r^5 R_b x J R_b                                   gravity gradient (9)

with R_b = C^T R and J_1 = tr(J) I/2 + J. The extended-body force and the gravity-gradient
torque are the force and torque of MacCullagh's potential
U_2 = -mu tr(J)/(2 r^3) + 3 mu R_b^T J R_b/(2 r^5); J2 is the standard zonal term
a_J2 = -grad(mu J2 Re^2 (3 z^2/r^2 - 1)/(2 r^3)). Each is a switch of :class:`Gravity`.

State of one body (13): ``[R (3, m), q (4, wxyz, body -> inertial), omega (3, rad/s),
v_I (3, m/s)]`` with v_I = C v = R' the *inertial* velocity: the translational row of
eq. 10, m v' + m omega x v = f_g + u, is integrated as m v_I' = C (f_g + u), the same
physics, so an attitude integration error never leaks into the orbit (with body-frame v a
tumbling body needs ~100x smaller steps for the same orbit accuracy, docs/assumptions.md).
The body velocity v = C^T v_I is what the measurement and the logs give. The quaternion is
integrated by the same RK4 as the rest with a norm-restoring term (``quat_gain``) and
normalised wherever it is read.

The formation (:class:`Formation`): the virtual leader's 13 states, then n followers' 13
states each, stepped together. Followers have their own true mass and inertia
(eq. 83: Xi_i1 = Xi + Delta Xi_i) and their own disturbance (eq. 84,
:mod:`fixedtime.disturbances.formation`); the input u is [tau_c,i; u_c,i] per follower,
(6 n,), angular first. The leader (:class:`VirtualLeader`) is a named option. Signals and
the measurement carry, per follower, the relative configuration of eq. 13-21:
chi_i/o = chi_o^-1 chi_i, chi_1 = chi_di^-1 chi_i/o, eta = log(chi_1) = [Phi; phi],
V_tilde = V_i - Ad_{chi_i/o^-1} V_o.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from typing import Any, ClassVar, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike

from fixedtime.core import se3
from fixedtime.core.blocks import SignalInfo, Signals
from fixedtime.core.linalg import inner, inv3, matmul, matvec
from fixedtime.core.pytree import pytree_dataclass, static_field
from fixedtime.core.validate import ParameterError, length, nonnegative, positive, require

__all__ = [
    "BODY_STATE",
    "LEADER_MODELS",
    "MU_EARTH",
    "PRINTED_CHI_O",
    "PRINTED_V_O",
    "Formation",
    "FormationMeasurement",
    "FormationParams",
    "Gravity",
    "R_EARTH",
    "VirtualLeader",
    "angular_momentum",
    "body_dynamics",
    "body_state",
    "check_initial_state",
    "follower_state_from_relative",
    "gravity_potential",
    "gravity_wrench",
    "j2_acceleration",
    "mechanical_energy",
    "orthonormalize",
    "relative_state",
    "tetrahedron_offsets",
]

_SRC = "formation paper"

MU_EARTH = 3.9860047e14  # m^3/s^2, after eq. 9 (398600.47 km^3/s^2)
J2_EARTH = 1.08263e-3  # 1, after eq. 9
R_EARTH = 6.37814e6  # m, equatorial radius, after eq. 9 (6378.14 km)

# Sec. 4: the leader's initial configuration (displacement printed in km, here m) and
# velocity (printed in rad/s and km/s, here rad/s and m/s).
PRINTED_CHI_O: tuple[tuple[float, ...], ...] = (
    (-0.7660, -0.6428, 0.0, -5268.96e3),
    (0.4545, -0.5417, -0.7071, 3126.25e3),
    (0.4545, -0.5416, 0.7071, 3126.25e3),
    (0.0, 0.0, 0.0, 1.0),
)
PRINTED_V_O: tuple[float, ...] = (0.0, 0.0, 0.0011, 0.0, 7612.6, 0.0)

BODY_STATE: tuple[str, ...] = (
    "R_x", "R_y", "R_z", "q_w", "q_x", "q_y", "q_z",
    "omega_x", "omega_y", "omega_z", "vI_x", "vI_y", "vI_z",
)  # fmt: skip
N_BODY = len(BODY_STATE)

LEADER_MODELS = ("keplerian", "j2", "printed")

Matrix3 = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]


# ----------------------------------------------------------------------------- gravity


@pytree_dataclass
class Gravity:
    """The gravity model of eq. 6-9; each term can be switched off (static flags)."""

    mu: float = MU_EARTH  # m^3/s^2, after eq. 9
    j2: float = J2_EARTH  # 1, after eq. 9
    r_e: float = R_EARTH  # m, after eq. 9
    include_j2: bool = static_field(default=True)  # eq. 8
    extended_body: bool = static_field(default=True)  # second-order terms of eq. 7
    gravity_gradient: bool = static_field(default=True)  # M_g, eq. 9

    def __post_init__(self) -> None:
        positive("Gravity.mu", self.mu, "after eq. 9")
        nonnegative("Gravity.j2", self.j2, "after eq. 9")
        positive("Gravity.r_e", self.r_e, "after eq. 9")


POINT_MASS = Gravity(include_j2=False, extended_body=False, gravity_gradient=False)


def j2_acceleration(R: ArrayLike, g: Gravity) -> Array:
    """a_J2 in the inertial frame (eq. 8 divided by m, before C^T), m/s^2:
    -(3 J2 mu Re^2 / (2 r^5)) [x (1 - 5 z^2/r^2), y (1 - 5 z^2/r^2), z (3 - 5 z^2/r^2)]."""
    R = jnp.asarray(R)
    r2 = inner(R, R)
    r = jnp.sqrt(r2)
    k = 5.0 * R[2] ** 2 / r2
    c = -1.5 * g.j2 * g.mu * g.r_e**2 / r**5
    return c * R * jnp.array([1.0 - k, 1.0 - k, 3.0 - k])


def gravity_wrench(R: ArrayLike, C: ArrayLike, J: ArrayLike, m: ArrayLike, g: Gravity) -> Array:
    """f(Xi) = [M_g; f_g] in the body frame (eq. 6-9), N m and N."""
    R, C, J = jnp.asarray(R), jnp.asarray(C), jnp.asarray(J)
    Rb = matvec(C.T, R)
    r2 = inner(R, R)  # from R, not R_b: exactly independent of the attitude
    r = jnp.sqrt(r2)
    mu = g.mu
    f = -m * mu / (r2 * r) * Rb
    torque = jnp.zeros(3)
    if g.extended_body:
        J1 = 0.5 * jnp.trace(J) * jnp.eye(3) + J
        f = f - 3.0 * mu / r**5 * matvec(J1, Rb) + 7.5 * mu * inner(Rb, matvec(J, Rb)) / r**7 * Rb
    if g.include_j2:
        f = f + m * matvec(C.T, j2_acceleration(R, g))
    if g.gravity_gradient:
        torque = 3.0 * mu / r**5 * jnp.cross(Rb, matvec(J, Rb))
    return jnp.concatenate([torque, f])


def gravity_potential(R: ArrayLike, C: ArrayLike, J: ArrayLike, m: ArrayLike, g: Gravity) -> Array:
    """The potential energy (J) whose force and torque :func:`gravity_wrench` returns:
    -mu m/r, + MacCullagh's U_2 if ``extended_body``, + m mu J2 Re^2 (3 z^2/r^2 - 1)/(2 r^3)
    if ``include_j2``. With ``extended_body`` but not ``gravity_gradient`` (or the reverse)
    the wrench is not the gradient of one potential and energy is not conserved."""
    R, C, J = jnp.asarray(R), jnp.asarray(C), jnp.asarray(J)
    Rb = C.T @ R
    r = jnp.sqrt(R @ R)
    U = -g.mu * m / r
    if g.extended_body:
        U = U - g.mu * jnp.trace(J) / (2 * r**3) + 1.5 * g.mu * (Rb @ J @ Rb) / r**5
    if g.include_j2:
        U = U + m * g.mu * g.j2 * g.r_e**2 * (3 * R[2] ** 2 / r**2 - 1) / (2 * r**3)
    return U


# ----------------------------------------------------------------------------- one body


class BodyState(NamedTuple):
    R: Array  # (3,) position in the inertial frame, m
    q: Array  # (4,) attitude quaternion wxyz, body -> inertial (not necessarily unit)
    omega: Array  # (3,) body angular velocity, rad/s
    v_I: Array  # (3,) inertial velocity R' = C v, m/s

    @property
    def C(self) -> Array:
        return se3.quat_to_rotation(self.q)

    @property
    def v(self) -> Array:
        """Body translational velocity C^T v_I, m/s (eq. 1)."""
        return matvec(self.C.T, self.v_I)

    @property
    def V(self) -> Array:
        """[omega; v], angular first (eq. 4)."""
        return jnp.concatenate([self.omega, self.v])

    @property
    def chi(self) -> Array:
        return se3.matrix(self.C, self.R)


def split_body(x: ArrayLike) -> BodyState:
    x = jnp.asarray(x)
    return BodyState(x[0:3], x[3:7], x[7:10], x[10:13])


def body_state(C: ArrayLike, R: ArrayLike, V: ArrayLike) -> Array:
    """The 13 states of a body from its configuration (C, R) and body velocity [omega; v]."""
    V = jnp.asarray(V, dtype=jnp.float64)
    C = jnp.asarray(C, dtype=jnp.float64)
    q = se3.rotation_to_quat(C)
    return jnp.concatenate([jnp.asarray(R, dtype=jnp.float64), q, V[:3], C @ V[3:]])


def _quat_rate(q: Array, omega: Array, gain: ArrayLike) -> Array:
    """q' = q (x) (0, omega) / 2 + gain (1 - |q|^2) q (the second term is zero on |q| = 1)."""
    w, u = q[0], q[1:]
    dq = 0.5 * jnp.concatenate([(-inner(u, omega))[None], w * omega + jnp.cross(u, omega)])
    return dq + gain * (1.0 - inner(q, q)) * q


def body_dynamics(
    x: ArrayLike,
    wrench: ArrayLike,
    J: ArrayLike,
    m: ArrayLike,
    g: Gravity,
    quat_gain: ArrayLike = 1.0,
) -> Array:
    """xdot of one spacecraft (eq. 1 and 10) under the body wrench [tau; u] (control plus
    disturbance, N m and N); gravity f(Xi) from ``g`` is added here.

    Rotation: J omega' = -omega x J omega + M_g + tau (eq. 5, the first row of ad*_V Xi V).
    Translation: m v_I' = C (f_g + u) (eq. 5's m v' + m omega x v = f_g + u in the inertial
    frame). The second row of ad*_V Xi V, -m omega x v, is thereby exact, and the first
    row's -v x (m v) = 0 is not evaluated (in floating point it is ~1e-6 N m of noise at
    7.6 km/s, as large as the gravity-gradient torque).
    """
    s = split_body(x)
    J = jnp.asarray(J)
    C = s.C
    f = gravity_wrench(s.R, C, J, m, g) + jnp.asarray(wrench)
    omega_dot = matvec(inv3(J), f[:3] - jnp.cross(s.omega, matvec(J, s.omega)))
    vI_dot = matvec(C, f[3:]) / m
    return jnp.concatenate([s.v_I, _quat_rate(s.q, s.omega, quat_gain), omega_dot, vI_dot])


def mechanical_energy(x: ArrayLike, J: ArrayLike, m: ArrayLike, g: Gravity) -> Array:
    """Kinetic (translational + rotational) plus gravitational potential energy, J."""
    s = split_body(x)
    J = jnp.asarray(J)
    kinetic = 0.5 * m * (s.v_I @ s.v_I) + 0.5 * s.omega @ J @ s.omega
    return kinetic + gravity_potential(s.R, s.C, J, m, g)


def angular_momentum(x: ArrayLike, J: ArrayLike, m: ArrayLike) -> Array:
    """Total angular momentum about the Earth's centre in the inertial frame, kg m^2/s:
    m R x v_I + C J omega."""
    s = split_body(x)
    return m * jnp.cross(s.R, s.v_I) + s.C @ (jnp.asarray(J) @ s.omega)


# ----------------------------------------------------------------------------- leader


def orthonormalize(C: ArrayLike) -> tuple[np.ndarray, float]:
    """(nearest rotation by the polar decomposition, ||C^T C - I||_F of the input)."""
    C = np.asarray(C, dtype=np.float64)
    U, _, Vt = np.linalg.svd(C)
    D = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(U @ Vt)))])
    return U @ D @ Vt, float(np.linalg.norm(C.T @ C - np.eye(3)))


def _as_tuple(a: np.ndarray) -> Any:
    return tuple(tuple(float(v) for v in row) for row in np.asarray(a))


@pytree_dataclass
class VirtualLeader:
    """The virtual leader of Sec. 4 (Remark 2), a named ``model``:

    * ``"keplerian"`` (default): the circle of radius r = |R_o(0)| through the printed
      position, in the plane of the printed orbit normal (C_o(0)'s third column), body frame
      = orbit frame [R^, h^ x R^, h^], V_o = [0, 0, n, 0, n r, 0], n = sqrt(mu/r^3);
      point-mass gravity (V_o' = 0 on the circle).
    * ``"j2"``: the same initial state, point mass + J2 translational gravity, torque-free
      constant spin omega_o (no gravity moment, Remark 2).
    * ``"printed"``: chi_o(0) as printed (re-orthonormalised) and the printed V_o held
      constant, chi_o(t) = chi_o(0) exp(t V_o^) (needs ~0.05 m/s^2 of non-gravitational
      acceleration: the leader is virtual).

    A non-orthonormal ``chi0`` rotation is replaced by its polar factor with a warning that
    states ||C^T C - I||; beyond 1e-2, or with det < 0, it is refused.
    """

    model: str = static_field(default="keplerian")
    chi0: tuple[tuple[float, ...], ...] = PRINTED_CHI_O  # m; Sec. 4 (km in the paper)
    V0: tuple[float, ...] = PRINTED_V_O  # rad/s, m/s; Sec. 4 ("printed" model only)
    gravity: Gravity = dataclasses.field(default_factory=lambda: POINT_MASS)

    def __post_init__(self) -> None:
        if not _concrete(self.chi0):
            return
        require(self.model in LEADER_MODELS, "VirtualLeader.model", f"be one of {LEADER_MODELS}")
        X = np.asarray(self.chi0, dtype=np.float64)
        require(X.shape == (4, 4), "VirtualLeader.chi0", f"be 4x4 (got {X.shape})", "eq. 2")
        require(bool(np.all(np.isfinite(X))), "VirtualLeader.chi0", "be finite", "eq. 2")
        require(
            np.array_equal(X[3], [0.0, 0.0, 0.0, 1.0]),
            "VirtualLeader.chi0",
            "have the bottom row [0, 0, 0, 1]",
            "eq. 2",
        )
        require(
            float(np.linalg.det(X[:3, :3])) > 0,
            "VirtualLeader.chi0",
            "have a rotation block with det > 0 (a proper rotation, SO(3))",
            "eq. 1",
        )
        C, err = orthonormalize(X[:3, :3])
        require(
            err <= 1e-2,
            "VirtualLeader.chi0",
            f"have an orthonormal rotation block (||C^T C - I|| = {err:.3g} > 1e-2)",
            "eq. 1",
        )
        if err > 1e-12:
            warnings.warn(
                f"VirtualLeader.chi0: rotation block not orthonormal (||C^T C - I||_F = "
                f"{err:.3g}, det = {np.linalg.det(X[:3, :3]):.6f}); replaced by its polar "
                f"factor, the nearest rotation (largest entry change "
                f"{np.abs(X[:3, :3] - C).max():.3g})",
                stacklevel=3,
            )
            X[:3, :3] = C
            object.__setattr__(self, "chi0", _as_tuple(X))
        length("VirtualLeader.V0", self.V0, 6, "Sec. 4")
        r = float(np.linalg.norm(X[:3, 3]))
        require(r > self.gravity.r_e, "VirtualLeader.chi0", f"put |R_o| = {r:.6g} m above r_e")

    @property
    def radius(self) -> float:
        """|R_o(0)|, m (6878.14 km by default: 500 km altitude, docs/assumptions.md)."""
        return float(np.linalg.norm(np.asarray(self.chi0)[:3, 3]))

    @property
    def mean_motion(self) -> float:
        """n = sqrt(mu / r^3), rad/s."""
        return math.sqrt(self.gravity.mu / self.radius**3)

    def circle_frame(self) -> np.ndarray:
        """C_o(0) of the circle: [R^, h^ x R^, h^] with h^ the printed third column made
        perpendicular to R_o(0)."""
        X = np.asarray(self.chi0)
        x = X[:3, 3] / np.linalg.norm(X[:3, 3])
        z = X[:3, 2] - (X[:3, 2] @ x) * x
        z = z / np.linalg.norm(z)
        return np.column_stack([x, np.cross(z, x), z])

    def initial_velocity(self) -> np.ndarray:
        """V_o(0) = [omega_o; v_o] in the leader body frame."""
        if self.model == "printed":
            return np.asarray(self.V0, dtype=np.float64)
        n = self.mean_motion
        return np.array([0.0, 0.0, n, 0.0, n * self.radius, 0.0])

    def initial_configuration(self) -> np.ndarray:
        """chi_o(0), 4x4."""
        X = np.array(self.chi0, dtype=np.float64)
        if self.model != "printed":
            X[:3, :3] = self.circle_frame()
        return X

    def initial_state(self) -> Array:
        X = self.initial_configuration()
        return body_state(X[:3, :3], X[:3, 3], self.initial_velocity())

    def acceleration(self, x: ArrayLike) -> Array:
        """The leader's inertial acceleration v_I', m/s^2: point mass (+ J2), or
        C (omega x v) for ``"printed"`` (constant body velocity)."""
        s = split_body(x)
        if self.model == "printed":
            return matvec(s.C, jnp.cross(s.omega, s.v))
        R = s.R
        a = -self.gravity.mu * R / inner(R, R) ** 1.5
        if self.model == "j2":
            a = a + j2_acceleration(R, self.gravity)
        return a

    def velocity_rate(self, x: ArrayLike) -> Array:
        """V_o' = [0; -omega x v + C^T v_I'] (eq. 25-27 need it; 0 for ``"printed"``, and 0
        up to round-off on the Keplerian circle). omega_o is constant: torque-free spin
        about a principal axis, no gravity moment (Remark 2)."""
        s = split_body(x)
        if self.model == "printed":
            return jnp.zeros(6)
        lin = -jnp.cross(s.omega, s.v) + matvec(s.C.T, self.acceleration(x))
        return jnp.concatenate([jnp.zeros(3), lin])

    def dynamics(self, x: ArrayLike, quat_gain: ArrayLike = 1.0) -> Array:
        """xdot of the leader's 13 states: chi_o' = chi_o V_o^, omega_o' = 0,
        v_I' = :meth:`acceleration`."""
        s = split_body(x)
        return jnp.concatenate(
            [s.v_I, _quat_rate(s.q, s.omega, quat_gain), jnp.zeros(3), self.acceleration(x)]
        )

    def analytic(self, t: ArrayLike) -> tuple[Array, Array]:
        """(chi_o(t), V_o) in closed form for ``"keplerian"`` (the circle) and ``"printed"``
        (chi_o(0) exp(t V_o^)); used by the tests against the integrated leader."""
        require(self.model != "j2", "VirtualLeader.model", "not be 'j2' (no closed form)")
        V = jnp.asarray(self.initial_velocity())
        X0 = jnp.asarray(self.initial_configuration())
        return X0 @ se3.exp(jnp.asarray(t) * V), V


def _concrete(value: Any) -> bool:
    return not any(isinstance(v, jax.core.Tracer) for v in jax.tree_util.tree_leaves(value))


# ----------------------------------------------------------------------------- formation


def tetrahedron_offsets(apex_height: str = "printed") -> tuple[tuple[float, float, float], ...]:
    """R_if, i = 1..4, in the leader body frame (Sec. 4), m. ``apex_height``: ``"printed"``
    z_2 = 5 sqrt(3/2) = 6.1237 m (the literal reading), ``"regular"`` z_2 = 5 sqrt(2/3)."""
    require(apex_height in ("printed", "regular"), "apex_height", "be 'printed' or 'regular'")
    z2 = 5 * math.sqrt(1.5) if apex_height == "printed" else 5 * math.sqrt(2 / 3)
    return (
        (0.0, 0.0, 0.0),
        (5.0, 5 * math.sqrt(3) / 6, z2),
        (5.0, 5 * math.sqrt(3) / 2, 0.0),
        (10.0, 0.0, 0.0),
    )


def _inertia_matrix(J: Any) -> np.ndarray:
    J = np.asarray(J, dtype=np.float64)
    return np.diag(J) if J.shape == (3,) else J


def _check_inertia(name: str, J: np.ndarray, source: str) -> None:
    require(J.shape == (3, 3), name, f"be 3x3 or 3 principal moments (got {J.shape})", source)
    require(bool(np.all(np.isfinite(J))), name, "be finite", source)
    require(
        np.allclose(J, J.T, rtol=0, atol=1e-12 * np.abs(J).max()),
        name,
        "be symmetric",
        "inertia tensor",
    )
    eig = np.linalg.eigvalsh(J)
    require(
        bool(np.all(eig > 0)),
        name,
        f"be positive definite, no negative or zero principal moment (eigenvalues {eig})",
        "inertia tensor",
    )
    require(
        bool(eig[0] + eig[1] >= eig[2] * (1 - 1e-12)),
        name,
        f"satisfy the triangle inequality I1 + I2 >= I3 of a rigid body (eigenvalues {eig})",
        "physical realisability",
    )


@pytree_dataclass
class FormationParams:
    """The followers of Sec. 4: nominal Xi, the true Xi_i1 = Xi + Delta Xi_i of eq. 83 and
    the desired offsets R_if (C_id = I: attitudes equal the leader's)."""

    m: float = 100.0  # kg, nominal mass, Sec. 4 ("the same as [22]")
    J: Matrix3 = ((22.0, 0.0, 0.0), (0.0, 20.0, 0.0), (0.0, 0.0, 23.0))  # kg m^2, Sec. 4
    # Delta J_i = inertia_uncertainty[i] J, Delta m_i = mass_uncertainty[i] m, eq. 83
    inertia_uncertainty: tuple[float, ...] = (0.3, 0.4, 0.3, 0.4)  # 1, eq. 83
    mass_uncertainty: tuple[float, ...] = (0.1, 0.15, 0.2, 0.2)  # 1, eq. 83
    offsets: tuple[tuple[float, float, float], ...] = tetrahedron_offsets()  # m, Sec. 4, Fig. 2

    def __post_init__(self) -> None:
        if not _concrete((self.m, self.J)):
            return
        J = _inertia_matrix(self.J)
        _check_inertia("FormationParams.J", J, "Sec. 4")
        object.__setattr__(self, "J", _as_tuple(J))
        positive("FormationParams.m", self.m, "Sec. 4")
        n = len(self.offsets)
        require(n >= 1, "FormationParams.offsets", "list at least one follower", "Sec. 4")
        for name in ("inertia_uncertainty", "mass_uncertainty"):
            vals = getattr(self, name)
            length(f"FormationParams.{name}", vals, n, "eq. 83 (one per follower)")
            object.__setattr__(self, name, tuple(float(v) for v in vals))
        for i, off in enumerate(self.offsets):
            length(f"FormationParams.offsets[{i}]", off, 3, "Sec. 4")
        for i in range(n):
            m_i = self.m * (1 + self.mass_uncertainty[i])
            require(
                m_i > 0,
                f"FormationParams.mass_uncertainty[{i}]",
                f"leave a positive true mass (m (1 + dm) = {m_i:g} kg)",
                "eq. 83",
            )
            _check_inertia(
                f"true inertia of follower {i + 1} (J (1 + inertia_uncertainty[{i}]))",
                J * (1 + self.inertia_uncertainty[i]),
                "eq. 83",
            )

    @property
    def n(self) -> int:
        return len(self.offsets)

    @property
    def nominal_inertia(self) -> Array:
        return jnp.asarray(self.J, dtype=jnp.float64)

    @property
    def true_masses(self) -> Array:
        """(n,) kg: m (1 + Delta_m,i), eq. 83."""
        return self.m * (1 + jnp.asarray(self.mass_uncertainty, dtype=jnp.float64))

    @property
    def true_inertias(self) -> Array:
        """(n, 3, 3) kg m^2: J (1 + Delta_J,i), eq. 83."""
        scale = 1 + jnp.asarray(self.inertia_uncertainty, dtype=jnp.float64)
        return scale[:, None, None] * self.nominal_inertia[None]

    def desired(self) -> Array:
        """(n, 4, 4) chi_di = [[I, R_if], [0, 1]] (eq. 14 with C_id = I)."""
        off = jnp.asarray(self.offsets, dtype=jnp.float64)
        return jax.vmap(lambda r: se3.matrix(jnp.eye(3), r))(off)


class RelativeState(NamedTuple):
    """Eq. 13-21 for one follower."""

    chi_rel: Array  # (4, 4) chi_i/o = chi_o^-1 chi_i
    eta: Array  # (6,) [Phi; phi] = log(chi_di^-1 chi_i/o)
    V_rel: Array  # (6,) V_tilde = V_i - Ad_{chi_i/o^-1} V_o


def relative_state(
    chi_o: Array, V_o: Array, chi_i: Array, V_i: Array, chi_d: Array
) -> RelativeState:
    """chi_i/o, eta_i and V_tilde_i (eq. 13-21) of a follower w.r.t. the leader."""
    chi_rel = matmul(se3.inverse(chi_o), chi_i)
    eta = se3.log(matmul(se3.inverse(chi_d), chi_rel))
    V_rel = V_i - matvec(se3.Ad_inv(chi_rel), V_o)
    return RelativeState(chi_rel, eta, V_rel)


def follower_state_from_relative(
    leader_x: ArrayLike, C_rel: ArrayLike, R_rel: ArrayLike, V_rel: ArrayLike | None = None
) -> Array:
    """A follower's 13 states from chi_i/o = [[C_rel, R_rel], [0, 1]] (R_rel in the leader
    body frame, m) and V_tilde (default 0): chi_i = chi_o chi_i/o,
    V_i = V_tilde + Ad_{chi_i/o^-1} V_o (eq. 21)."""
    s = split_body(leader_x)
    chi_rel = se3.matrix(jnp.asarray(C_rel, dtype=jnp.float64), jnp.asarray(R_rel, jnp.float64))
    chi_i = s.chi @ chi_rel
    V_t = jnp.zeros(6) if V_rel is None else jnp.asarray(V_rel, dtype=jnp.float64)
    V_i = V_t + se3.Ad_inv(chi_rel) @ s.V
    return body_state(chi_i[:3, :3], chi_i[:3, 3], V_i)


class FormationMeasurement(NamedTuple):
    """Perfect full-state feedback (docs/assumptions.md, formation): leader and followers."""

    chi_o: Array  # (4, 4) leader configuration
    V_o: Array  # (6,) leader body velocity [omega_o; v_o]
    V_o_dot: Array  # (6,) its rate (eq. 25)
    chi: Array  # (n, 4, 4) follower configurations chi_i
    V: Array  # (n, 6) follower body velocities [omega_i; v_i]
    chi_rel: Array  # (n, 4, 4) chi_i/o
    eta: Array  # (n, 6) [Phi_i; phi_i]
    V_rel: Array  # (n, 6) V_tilde_i


_XYZ = ("x", "y", "z")
_SIX = ("ang_x", "ang_y", "ang_z", "lin_x", "lin_y", "lin_z")
_F = ("follower",)  # per-follower signals carry a follower axis in the results


@pytree_dataclass
class Formation:
    """The formation plant: x = [leader (13), follower 1 (13), ..., follower n (13)],
    u = [tau_c,1; u_c,1; ...] (6 n,), w = Gamma_d (n, 6) of eq. 84 (body frames)."""

    params: FormationParams = dataclasses.field(default_factory=FormationParams)
    leader: VirtualLeader = dataclasses.field(default_factory=VirtualLeader)
    gravity: Gravity = dataclasses.field(default_factory=Gravity)  # eq. 6-9, all terms
    # 1/s, pulls |q| back to 1 against integration drift (ours); RK4 keeps this term stable
    # for quat_gain * dt < 1.39 (2 quat_gain dt inside RK4's real stability interval 2.78)
    quat_gain: float = 1.0
    theta_limit: float = math.pi - 1e-6  # rad, theta < pi: log bijective (Remark 2, 4)

    signal_info: ClassVar[dict[str, SignalInfo]] = {
        "eta": SignalInfo("rad (Phi); m (phi)", _SIX, "[Phi_i; phi_i] per follower, eq. 16", _F),
        "V_rel": SignalInfo("rad/s; m/s", _SIX, "V_tilde_i per follower, eq. 21", _F),
        "position": SignalInfo("m", _XYZ, "R_i per follower, inertial frame", _F),
        "attitude": SignalInfo("1", ("w", "x", "y", "z"), "quaternion body -> inertial", _F),
        "omega": SignalInfo("rad/s", _XYZ, "omega_i per follower, body frame", _F),
        "v": SignalInfo("m/s", _XYZ, "v_i per follower, body frame", _F),
        "relative_position": SignalInfo("m", _XYZ, "R_i/o in the leader body frame", _F),
        "theta": SignalInfo("rad", None, "rotation angle |Phi_i| per follower", _F),
        "disturbance": SignalInfo("N m; N", _SIX, "Gamma_d,i, eq. 84", _F),
        "leader_position": SignalInfo("m", _XYZ, "R_o, inertial frame"),
        "leader_attitude": SignalInfo("1", ("w", "x", "y", "z"), "leader quaternion"),
    }

    def __post_init__(self) -> None:
        if not _concrete(self.theta_limit):
            return
        nonnegative("Formation.quat_gain", self.quat_gain)
        require(
            0 < float(self.theta_limit) < math.pi,
            "Formation.theta_limit",
            f"lie in (0, pi): the log map of eq. 19 is bijective only for theta in (-pi, pi) "
            f"(got {self.theta_limit})",
            "Remark 2",
        )

    @property
    def n(self) -> int:
        return self.params.n

    @property
    def state_names(self) -> tuple[str, ...]:
        names = tuple(f"leader_{s}" for s in BODY_STATE)
        for i in range(1, self.n + 1):
            names += tuple(f"f{i}_{s}" for s in BODY_STATE)
        return names

    @property
    def input_dim(self) -> int:
        return 6 * self.n

    @property
    def violation_reasons(self) -> tuple[str, ...]:
        return (
            "relative attitude error theta reached theta_limit (~pi): log map of eq. 19 "
            "no longer bijective (Remark 4)",
            "a spacecraft's orbit radius fell below the Earth's equatorial radius",
        )

    def split(self, x: ArrayLike) -> tuple[Array, Array]:
        """(leader (13,), followers (n, 13))."""
        x = jnp.asarray(x)
        return x[:N_BODY], x[N_BODY:].reshape(self.n, N_BODY)

    def dynamics(self, t: Array, x: Array, u: Array, w: Array) -> Array:
        """xdot: the leader's model, and eq. 1, 10 with the true Xi_i1 and f(Xi_i1) per
        follower under Gamma_c,i + Gamma_d,i."""
        xl, xf = self.split(x)
        p = self.params
        wrench = jnp.asarray(u).reshape(self.n, 6) + jnp.asarray(w).reshape(self.n, 6)
        f = jax.vmap(lambda xi, wi, J, m: body_dynamics(xi, wi, J, m, self.gravity, self.quat_gain))
        xf_dot = f(xf, wrench, p.true_inertias, p.true_masses)
        return jnp.concatenate([self.leader.dynamics(xl, self.quat_gain), xf_dot.reshape(-1)])

    def measure(self, t: Array, x: Array, w: Any) -> FormationMeasurement:
        xl, xf = self.split(x)
        lead = split_body(xl)
        chi_o, V_o = lead.chi, lead.V
        bodies = jax.vmap(split_body)(xf)
        chi = jax.vmap(lambda b: b.chi)(bodies)
        V = jax.vmap(lambda b: b.V)(bodies)
        rel = jax.vmap(lambda c, v, d: relative_state(chi_o, V_o, c, v, d))(
            chi, V, self.params.desired()
        )
        return FormationMeasurement(
            chi_o, V_o, self.leader.velocity_rate(xl), chi, V, rel.chi_rel, rel.eta, rel.V_rel
        )

    def signals(self, t: Array, x: Array, w: Any) -> Signals:
        y = self.measure(t, x, w)
        xl, xf = self.split(x)
        unit = lambda q: q / jnp.linalg.norm(q, axis=-1, keepdims=True)  # noqa: E731
        return {
            "eta": y.eta,
            "V_rel": y.V_rel,
            "position": xf[:, 0:3],
            "attitude": unit(xf[:, 3:7]),
            "omega": xf[:, 7:10],
            "v": y.V[:, 3:],
            "relative_position": y.chi_rel[:, :3, 3],
            "theta": jnp.linalg.norm(y.eta[:, :3], axis=-1),
            "disturbance": jnp.asarray(w, dtype=jnp.float64).reshape(self.n, 6),
            "leader_position": xl[0:3],
            "leader_attitude": unit(xl[3:7]),
        }

    def attitude_errors(self, x: Array) -> Array:
        """(n,) theta_i = |Phi_i| from the quaternions: with C_id = I (eq. 14) the angle of
        C_o^T C_i, 2 atan2(|vec|, |w|) of q_o* q_i (equal to |eta_i[:3]|, tested; no SE(3)
        log, so the per-step violation check stays cheap)."""
        xl, xf = self.split(x)
        qo = xl[3:7] / jnp.linalg.norm(xl[3:7])
        qi = xf[:, 3:7] / jnp.linalg.norm(xf[:, 3:7], axis=-1, keepdims=True)
        w = qo[0] * qi[:, 0] + qi[:, 1:] @ qo[1:]
        vec = qo[0] * qi[:, 1:] - qi[:, :1] * qo[1:] - jnp.cross(qo[1:], qi[:, 1:])
        return 2.0 * jnp.arctan2(jnp.linalg.norm(vec, axis=-1), jnp.abs(w))

    def violations(self, t: Array, x: Array) -> Array:
        xl, xf = self.split(x)
        radii = jnp.linalg.norm(jnp.concatenate([xl[None, :3], xf[:, :3]]), axis=-1)
        theta = self.attitude_errors(x)
        return jnp.stack([jnp.any(theta >= self.theta_limit), jnp.any(radii < self.gravity.r_e)])

    def initial_state(
        self, C_rel: ArrayLike, R_rel: ArrayLike, V_rel: ArrayLike | None = None
    ) -> Array:
        """x0 from per-follower chi_i/o(0) ((n, 3, 3) rotations, (n, 3) positions in the
        leader body frame) and V_tilde_i(0) ((n, 6), default 0), checked by
        :func:`check_initial_state`."""
        xl = self.leader.initial_state()
        C_rel = jnp.asarray(C_rel, dtype=jnp.float64).reshape(self.n, 3, 3)
        R_rel = jnp.asarray(R_rel, dtype=jnp.float64).reshape(self.n, 3)
        V_rel = jnp.zeros((self.n, 6)) if V_rel is None else jnp.asarray(V_rel).reshape(self.n, 6)
        x0 = _assemble(xl, C_rel, R_rel, V_rel)
        check_initial_state(self, x0)
        return x0


@jax.jit
def _assemble(xl: Array, C_rel: Array, R_rel: Array, V_rel: Array) -> Array:
    f = jax.vmap(lambda C, R, V: follower_state_from_relative(xl, C, R, V))
    return jnp.concatenate([xl, f(C_rel, R_rel, V_rel).reshape(-1)])


@jax.jit
def _eta_of(plant: Formation, x: Array) -> Array:
    return plant.measure(0.0, x, None).eta


def check_initial_state(plant: Formation, x0: ArrayLike) -> None:
    """Refuse, before any run, an initial state outside the paper's domain: finite, unit
    quaternions (to 1e-9), every follower's rotation error theta < theta_limit < pi
    (eq. 19: theta in (-pi, pi); Remark 4), radii above r_e."""
    x0 = np.asarray(x0, dtype=np.float64)
    require(
        x0.shape == (len(plant.state_names),),
        "x0",
        f"have {len(plant.state_names)} components (leader + {plant.n} followers x 13)",
    )
    require(bool(np.all(np.isfinite(x0))), "x0", "be finite")
    xl, xf = plant.split(x0)
    quats = np.concatenate([np.asarray(xl)[None, 3:7], np.asarray(xf)[:, 3:7]])
    norms = np.linalg.norm(quats, axis=-1)
    require(bool(np.all(np.abs(norms - 1) < 1e-9)), "x0", f"hold unit quaternions (|q| = {norms})")
    theta = np.linalg.norm(np.asarray(_eta_of(plant, jnp.asarray(x0)))[:, :3], axis=-1)
    bad = [i + 1 for i, th in enumerate(theta) if not th < float(plant.theta_limit)]
    if bad:
        raise ParameterError(
            f"x0 must give every follower a rotation error theta in (-pi, pi), below "
            f"theta_limit = {float(plant.theta_limit):.9g} rad (eq. 19, Remark 4): followers "
            f"{bad} have theta = {[float(theta[i - 1]) for i in bad]}"
        )
    radii = np.linalg.norm(
        np.concatenate([np.asarray(xl)[None, :3], np.asarray(xf)[:, :3]]), axis=-1
    )
    require(
        bool(np.all(radii > plant.gravity.r_e)), "x0", f"put every body above r_e (|R| = {radii})"
    )
