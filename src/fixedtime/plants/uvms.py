"""Underwater vehicle-manipulator system (UVMS) of the FTDO-ISMC paper (uvms-ftdo-ismc).

A vehicle in surge, sway, heave and yaw (L32) carrying a 2-link arm, Table 1 (L107-L115).
Line numbers ``Lnn`` refer to ``shared/papers/uvms-ftdo-ismc.txt``; every gap is a field
and a row of ``docs/assumptions.md`` (UVMS).

Geometry (not given; docs/assumptions.md, UVMS): a horizontal planar arm, both joint axes
parallel to z_B, joint 1 at ``mount`` in {B} (default 0.5 m forward, 0.5 m below the CG),
theta = 0 pointing along +x_B, link COMs at ``link_com`` from their joint. Frames: {E}
inertial with z up, {B} at the vehicle CG (x forward, y left, z up).

Coordinates:

* plant (its own state): q = [x_v, y_v, z_v, psi, theta1, theta2] (vehicle CG in {E}, yaw,
  joints) and nu = [u, v, w, r, theta1', theta2'] (body-frame velocities, L34); the state is
  x = [q, nu] (12,), with p_v' = R_z(psi) [u, v, w], psi' = r.
* task (L32, L133): eta = [x_ee, y_ee, z_ee, psi, theta1, theta2] = h(q), eta' = J(eta) nu
  (L35); J has det 1 everywhere, so J^-1 is closed form.

Dynamics, L39: M(theta) nu' + C(nu) nu + D(nu) nu + g = tau + tau_ext with

* M(theta) = d^2 T / d nu^2 of the kinetic energy T of the three bodies plus the added mass
  (Kirchhoff's fluid energy) 1/2 nu_v^T M_A nu_v of the vehicle and the links' added
  inertias on their absolute rates (``link_added_inertia``);
* C(nu) nu = M'(theta, theta') nu + c(nu, theta),
  c = [-r p_v, r p_u, 0, u p_v - v p_u, -dT/dtheta1, -dT/dtheta2], p = M nu: Kirchhoff's
  equations for the vehicle (a Lie subgroup of SE(3), so the roll/pitch constraint moments
  do no work) and Lagrange's for the joints; dM/dtheta in closed form (held against
  forward-mode autodiff of M(theta) in the tests; AD in the loop cost 5x the step time).
  These 6 x 6 array forms are the reference; the loop runs the same model in the scalar
  form of :mod:`fixedtime.plants.uvms_planar` (2-5x faster, equal to 1e-12, tested);
* D(nu) nu = [(X_u + X_uu |u|) u, ..., (N_r + N_rr |r|) r, d_j1 theta1', d_j2 theta2'];
* g = [0, 0, W - B, 0, 0, 0] (z up: the net weight W - B pulls along -z; default neutral).

Task space (L50-L51): eta'' = J nu' + J' nu = F + G tau + d with G = J M^-1 and
F = J' nu - J M^-1 (C nu + D nu + g) (the paper's F omits J' nu in words, L51), and in
operational-space form M_eta(eta) eta'' + h_eta(eta, eta') = tau_eta with
M_eta = J^-T M J^-1, h_eta = J^-T (C nu + D nu + g - M J^-1 J' nu), tau_eta = J^-T tau
(:func:`task_model`), the same shape as the arm's M, C, G and the space manipulator's H, C.
"""

from __future__ import annotations

from typing import ClassVar, NamedTuple

import jax
import jax.numpy as jnp
from jax import Array

from fixedtime.core.blocks import SignalInfo
from fixedtime.core.linalg import matmul, matvec
from fixedtime.core.pytree import pytree_dataclass, static_field
from fixedtime.core.validate import length, nonnegative, positive, require
from fixedtime.plants import uvms_planar as planar

_SRC = "uvms-ftdo-ismc Table 1"
LINK_ADDED_INERTIA = ("link", "joint")
DISTURBANCE_INPUTS = ("task", "generalized")
INPUT_SPACES = ("body", "task")


@pytree_dataclass
class UvmsParams:
    """Bodies, hydrodynamics and geometry of the UVMS; defaults Table 1 (L107-L115) and ours.

    Hydrodynamic coefficients are magnitudes (Table 1 prints them positive; Fossen's
    derivatives X_u' etc. would be negative), in nu order.
    """

    m_vehicle: float = 50.0  # kg, Table 1 m_v
    m_links: tuple[float, float] = (5.0, 3.0)  # kg, Table 1 m_1, m_2
    I_vehicle: float = 40.0  # kg m^2, Table 1 I_z (about z_B through the CG)
    # kg m^2, Table 1 I_1, I_2: about each link's COM, axis parallel to the joint axis (ours)
    I_links: tuple[float, float] = (1.5, 0.8)
    # Table 1 "X_u', Y_v', ...": A_u, A_v, A_w (kg), A_r (kg m^2; printed "kg"), links 1, 2
    # (kg m^2; printed "kg"), in the order of nu (ours: six numbers, six velocities)
    added_mass: tuple[float, ...] = (20.0, 30.0, 35.0, 15.0, 0.5, 0.3)
    # Table 1 X_u, Y_v, Z_w (kg/s), N_r (kg m^2/s; printed "kg/s")
    linear_damping: tuple[float, ...] = (25.0, 30.0, 30.0, 15.0)
    # Table 1 X_u|u|, Y_v|v|, Z_w|w| (kg/m), N_r|r| (kg m^2; printed "kg/m")
    quadratic_damping: tuple[float, ...] = (12.0, 15.0, 15.0, 8.0)
    link_lengths: tuple[float, float] = (0.8, 0.6)  # m, Table 1
    link_com: tuple[float, float] = (0.4, 0.3)  # m, joint i to COM of link i (ours: mid-length)
    mount: tuple[float, float, float] = (0.5, 0.0, -0.5)  # m, joint 1 in {B} (ours)
    joint_damping: tuple[float, float] = (0.0, 0.0)  # N m s/rad (ours: the paper gives none)
    net_weight: float = 0.0  # N, W - B of the whole system (ours: neutral buoyancy)
    # where the links' added inertias act: "link" on the absolute link rates r + theta1',
    # r + theta1' + theta2' (frame invariant, default), "joint" on theta1', theta2' alone
    link_added_inertia: str = static_field(default="link")

    def __post_init__(self) -> None:
        positive("m_vehicle", self.m_vehicle, _SRC)
        length("m_links", self.m_links, 2, _SRC)
        positive("m_links", self.m_links, _SRC)
        positive("I_vehicle", self.I_vehicle, _SRC)
        length("I_links", self.I_links, 2, _SRC)
        positive("I_links", self.I_links, _SRC)
        length("added_mass", self.added_mass, 6, f"{_SRC} (u, v, w, r, link 1, link 2)")
        nonnegative("added_mass", self.added_mass, f"{_SRC} (added mass is a magnitude)")
        length("linear_damping", self.linear_damping, 4, f"{_SRC} (X_u, Y_v, Z_w, N_r)")
        nonnegative("linear_damping", self.linear_damping, f"{_SRC} (damping dissipates)")
        length("quadratic_damping", self.quadratic_damping, 4, f"{_SRC} (u, v, w, r)")
        nonnegative("quadratic_damping", self.quadratic_damping, f"{_SRC} (damping dissipates)")
        length("link_lengths", self.link_lengths, 2, _SRC)
        positive("link_lengths", self.link_lengths, _SRC)
        length("link_com", self.link_com, 2, "link COM offsets")
        nonnegative("link_com", self.link_com, "link COM offsets (along the link)")
        length("mount", self.mount, 3, "arm mount in {B}")
        length("joint_damping", self.joint_damping, 2, "joint damping")
        nonnegative("joint_damping", self.joint_damping, "joint damping (dissipates)")
        require(
            self.link_added_inertia in LINK_ADDED_INERTIA,
            "link_added_inertia",
            f"be one of {LINK_ADDED_INERTIA} (got {self.link_added_inertia!r})",
        )


# ----------------------------------------------------------------------------- kinematics


def _f(x: object) -> Array:
    return jnp.asarray(x, dtype=jnp.float64)


# Small products written element-wise: inside a scan XLA fuses them into a few loop
# kernels, where a dot_general is one library call each (they dominated the step time).
# The sums over the short axes are unrolled into adds of slices: a reduce is a fusion
# root on XLA CPU, and under vmap (trial axis leading) it reduces a non-minor axis in a
# scalar loop; unrolled, the whole product is one vectorised element-wise kernel.
def small_sum(x: Array, axis: int) -> Array:
    """jnp.sum(x, axis) over a short axis as a chain of adds (same value, fusible)."""
    parts = jnp.moveaxis(x, axis, 0)
    out = parts[0]
    for k in range(1, parts.shape[0]):
        out = out + parts[k]
    return out


def rotation(psi: Array) -> Array:
    """R_z(psi): {B} to {E} (yaw only; roll = pitch = 0, L32)."""
    c, s = jnp.cos(psi), jnp.sin(psi)
    z, o = jnp.zeros_like(c), jnp.ones_like(c)
    return jnp.stack([jnp.stack([c, -s, z]), jnp.stack([s, c, z]), jnp.stack([z, z, o])])


def _arm_points(p: UvmsParams, th: Array) -> tuple[Array, Array, Array]:
    """(r_c1, r_c2, r_ee) in {B} and their theta-Jacobians (3, 2) each, as a tuple of pairs."""
    l1, l2 = _f(p.link_lengths[0]), _f(p.link_lengths[1])
    a1, a2 = _f(p.link_com[0]), _f(p.link_com[1])
    m = _f(p.mount)
    c1, s1 = jnp.cos(th[0]), jnp.sin(th[0])
    c12, s12 = jnp.cos(th[0] + th[1]), jnp.sin(th[0] + th[1])
    zero = jnp.zeros_like(c1)

    def point(x: Array, y: Array, jx: tuple, jy: tuple) -> tuple[Array, Array]:
        r = m + jnp.stack([x, y, zero])
        jac = jnp.stack([jnp.stack(jx), jnp.stack(jy), jnp.stack([zero, zero])])
        return r, jac

    c1p = point(a1 * c1, a1 * s1, (-a1 * s1, zero), (a1 * c1, zero))
    c2p = point(
        l1 * c1 + a2 * c12,
        l1 * s1 + a2 * s12,
        (-l1 * s1 - a2 * s12, -a2 * s12),
        (l1 * c1 + a2 * c12, a2 * c12),
    )
    eep = point(
        l1 * c1 + l2 * c12,
        l1 * s1 + l2 * s12,
        (-l1 * s1 - l2 * s12, -l2 * s12),
        (l1 * c1 + l2 * c12, l2 * c12),
    )
    return c1p, c2p, eep


def end_effector_body(p: UvmsParams, th: Array) -> Array:
    """r_ee in {B} (m)."""
    return _arm_points(p, th)[2][0]


def forward_kinematics(p: UvmsParams, q: Array) -> Array:
    """eta = h(q) = [p_v + R(psi) r_ee^B(theta), psi, theta1, theta2] (L32, L133)."""
    q = _f(q)
    ee = q[:3] + matvec(rotation(q[3]), end_effector_body(p, q[4:6]))
    return jnp.concatenate([ee, q[3:6]])


def inverse_kinematics(p: UvmsParams, eta: Array) -> Array:
    """q = h^-1(eta): theta = eta[4:6], psi = eta[3], p_v = eta[:3] - R(psi) r_ee^B(theta)."""
    eta = _f(eta)
    pv = eta[:3] - matvec(rotation(eta[3]), end_effector_body(p, eta[4:6]))
    return jnp.concatenate([pv, eta[3:6]])


def _ez_cross(r: Array) -> Array:
    """e_z x r."""
    return jnp.stack([-r[1], r[0], jnp.zeros_like(r[0])])


def jacobian(p: UvmsParams, q: Array) -> Array:
    """J(eta) with eta' = J nu (L35): [[R, R (e_z x r_ee), R J_arm], [0, I_3]]; det J = 1."""
    q = _f(q)
    R = rotation(q[3])
    r_ee, J_arm = _arm_points(p, q[4:6])[2]
    top = matmul(R, jnp.concatenate([jnp.eye(3), _ez_cross(r_ee)[:, None], J_arm], 1))
    bottom = jnp.concatenate([jnp.zeros((3, 3)), jnp.eye(3)], 1)
    return jnp.concatenate([top, bottom], 0)


def jacobian_inverse(p: UvmsParams, q: Array) -> Array:
    """J^-1 in closed form: [u, v, w] = R^T eta1' - (e_z x r_ee) r - J_arm theta'."""
    q = _f(q)
    R = rotation(q[3])
    r_ee, J_arm = _arm_points(p, q[4:6])[2]
    top = jnp.concatenate([R.T, -_ez_cross(r_ee)[:, None], -J_arm], 1)
    bottom = jnp.concatenate([jnp.zeros((3, 3)), jnp.eye(3)], 1)
    return jnp.concatenate([top, bottom], 0)


def q_dot(q: Array, nu: Array) -> Array:
    """q' = [R(psi) [u, v, w], r, theta'] (L35, plant coordinates)."""
    return jnp.concatenate([matvec(rotation(q[3]), nu[:3]), nu[3:6]])


def jacobian_dot_nu(p: UvmsParams, q: Array, nu: Array) -> Array:
    """J'(eta, eta') nu in closed form: with w = [u, v, w] + r e_z x r_ee + J_arm theta',
    d/dt (R w) at fixed nu is R (r e_z x w + r e_z x J_arm theta' + J_arm' theta').
    Equal to :func:`jacobian_dot_nu_autodiff` (tested)."""
    q, nu = _f(q), _f(nu)
    l1, l2 = _f(p.link_lengths[0]), _f(p.link_lengths[1])
    th, thd = q[4:6], nu[4:6]
    r_ee, J_arm = _arm_points(p, th)[2]
    Jth = matvec(J_arm, thd)
    w = nu[:3] + nu[3] * _ez_cross(r_ee) + Jth
    a1, a12 = thd[0] ** 2, (thd[0] + thd[1]) ** 2
    c1, s1 = jnp.cos(th[0]), jnp.sin(th[0])
    c12, s12 = jnp.cos(th[0] + th[1]), jnp.sin(th[0] + th[1])
    Jd_th = jnp.stack([-l1 * c1 * a1 - l2 * c12 * a12, -l1 * s1 * a1 - l2 * s12 * a12, 0 * c1])
    top = matvec(rotation(q[3]), nu[3] * _ez_cross(w + Jth) + Jd_th)
    return jnp.concatenate([top, jnp.zeros(3)])


def jacobian_dot_nu_autodiff(p: UvmsParams, q: Array, nu: Array) -> Array:
    """J' nu as one forward-mode JVP of q -> J(q) nu along q' (nu held): the reference."""
    return jax.jvp(lambda qq: matvec(jacobian(p, qq), nu), (q,), (q_dot(q, nu),))[1]


def task_state(p: UvmsParams, x: Array) -> tuple[Array, Array]:
    """(eta, eta') from the plant state x = [q, nu]."""
    q, nu = x[:6], x[6:]
    return forward_kinematics(p, q), matvec(jacobian(p, q), nu)


def initial_state(p: UvmsParams, eta0: Array, eta_dot0: Array | None = None) -> Array:
    """x0 = [q0, nu0] from task coordinates: q0 = h^-1(eta0), nu0 = J^-1 eta0'."""
    q0 = inverse_kinematics(p, eta0)
    ed = jnp.zeros(6) if eta_dot0 is None else _f(eta_dot0)
    return jnp.concatenate([q0, matvec(jacobian_inverse(p, q0), ed)])


# -------------------------------------------------------------------------------- inertia


def mass_matrix(p: UvmsParams, theta: Array) -> Array:
    """M(theta) = d^2 T / d nu^2, added mass included (L39; docs/assumptions.md, UVMS).

    T = 1/2 m_v |v|^2 + 1/2 I_z r^2 + sum_i (1/2 m_i |v_ci|^2 + 1/2 I_i w_i^2) + fluid,
    v_ci = [u, v, w] + r e_z x r_ci + (d r_ci / d theta) theta', w_1 = r + theta1',
    w_2 = r + theta1' + theta2'; fluid = 1/2 sum A_k nu_k^2 over (u, v, w, r) plus the links'
    added inertias (on w_i, or on theta_i' with ``link_added_inertia="joint"``).
    """
    th = _f(theta)
    (rc1, J1), (rc2, J2), _ = _arm_points(p, th)
    A = _f(p.added_mass)
    eye = jnp.eye(3)

    def lin(rc: Array, Jc: Array) -> Array:  # v_ci = lin @ nu (3, 6)
        return jnp.concatenate([eye, _ez_cross(rc)[:, None], Jc], 1)

    w1 = jnp.array([0.0, 0, 0, 1, 1, 0])
    w2 = jnp.array([0.0, 0, 0, 1, 1, 1])
    L1, L2 = lin(rc1, J1), lin(rc2, J2)
    m1, m2 = _f(p.m_links[0]), _f(p.m_links[1])
    I1, I2 = _f(p.I_links[0]), _f(p.I_links[1])
    if p.link_added_inertia == "link":
        I1, I2 = I1 + A[4], I2 + A[5]
        joint_added = jnp.zeros(2)
    else:
        joint_added = A[4:6]
    vehicle = jnp.concatenate(
        [jnp.full(3, _f(p.m_vehicle)) + A[:3], (_f(p.I_vehicle) + A[3])[None], joint_added]
    )
    gram = lambda L: small_sum(L[:, :, None] * L[:, None, :], 0)  # noqa: E731  L^T L
    rot = I1 * w1[:, None] * w1[None, :] + I2 * w2[:, None] * w2[None, :]
    return jnp.diag(vehicle) + m1 * gram(L1) + m2 * gram(L2) + rot


def _arm_hessians(p: UvmsParams, th: Array) -> tuple[Array, Array]:
    """d J_ci / d theta for the two link COMs: (3, 2, 2) each, H[:, j, k] = d J[:, j] / d th_k."""
    l1 = _f(p.link_lengths[0])
    a1, a2 = _f(p.link_com[0]), _f(p.link_com[1])
    c1, s1 = jnp.cos(th[0]), jnp.sin(th[0])
    c12, s12 = jnp.cos(th[0] + th[1]), jnp.sin(th[0] + th[1])
    z = jnp.zeros_like(c1)
    h1 = jnp.stack([-a1 * c1, -a1 * s1, z])
    H1 = jnp.stack([jnp.stack([h1, 0 * h1], -1), jnp.stack([0 * h1, 0 * h1], -1)], -2)
    g = jnp.stack([-a2 * c12, -a2 * s12, z])
    h00 = jnp.stack([-l1 * c1, -l1 * s1, z]) + g
    H2 = jnp.stack([jnp.stack([h00, g], -1), jnp.stack([g, g], -1)], -2)
    return H1, H2


def mass_matrix_and_derivative(p: UvmsParams, theta: Array) -> tuple[Array, Array]:
    """(M(theta), dM/dtheta (6, 6, 2)) in closed form: d(L^T L) = dL^T L + L^T dL with
    dL_k = [0 | e_z x J_c[:, k] | dJ_c / d theta_k]. Equal to AD of :func:`mass_matrix`."""
    th = _f(theta)
    (rc1, J1), (rc2, J2), _ = _arm_points(p, th)
    H1, H2 = _arm_hessians(p, th)
    m1, m2 = _f(p.m_links[0]), _f(p.m_links[1])

    def d_gram(rc: Array, Jc: Array, Hc: Array) -> Array:
        L = jnp.concatenate([jnp.eye(3), _ez_cross(rc)[:, None], Jc], 1)  # (3, 6)
        ezJ = jnp.stack([-Jc[1], Jc[0], jnp.zeros_like(Jc[0])])  # (3, 2): e_z x J[:, k]
        dL = jnp.concatenate([jnp.zeros((3, 3, 2)), ezJ[:, None, :], Hc], 1)  # (3, 6, 2)
        half = small_sum(dL[:, :, None, :] * L[:, None, :, None], 0)  # dL^T L
        return half + jnp.swapaxes(half, 0, 1)

    dM = m1 * d_gram(rc1, J1, H1) + m2 * d_gram(rc2, J2, H2)
    return mass_matrix(p, th), dM


def kinetic_energy(p: UvmsParams, x: Array) -> Array:
    """T = 1/2 nu^T M(theta) nu (J), bodies plus fluid (added mass)."""
    nu = x[6:]
    return 0.5 * jnp.sum(nu * matvec(mass_matrix(p, x[4:6]), nu))


def inertial_impulse(p: UvmsParams, x: Array) -> tuple[Array, Array]:
    """(P, L_z): linear impulse R p[0:3] in {E} and the angular impulse about the {E} z axis
    through its origin, p_r + (x_v P_y - y_v P_x); p = M nu (bodies plus fluid, Kirchhoff).
    Both are conserved with tau = 0, no damping and g = 0."""
    q, nu = x[:6], x[6:]
    pm = matvec(mass_matrix(p, q[4:6]), nu)
    P = matvec(rotation(q[3]), pm[:3])
    return P, pm[3] + q[0] * P[1] - q[1] * P[0]


# ------------------------------------------------------------------------ dynamics terms


def inertial_bias(p: UvmsParams, theta: Array, nu: Array) -> tuple[Array, Array]:
    """(M, C(nu) nu): C nu = M' nu + c with c = [-r p_v, r p_u, 0, u p_v - v p_u,
    -dT/dtheta1, -dT/dtheta2] (Kirchhoff + Lagrange; dM/dtheta closed form, tested against
    forward-mode AD of M)."""
    M, dM_dth = mass_matrix_and_derivative(p, theta)  # dM_dth: (6, 6, 2)
    pm = matvec(M, nu)
    u, v, r = nu[0], nu[1], nu[3]
    dMnu = small_sum(small_sum(dM_dth * nu[4:6], -1) * nu, -1)  # M'(theta, theta') nu
    dT = 0.5 * small_sum(small_sum(dM_dth * (nu[:, None, None] * nu[None, :, None]), 0), 0)
    c = jnp.stack([-r * pm[1], r * pm[0], jnp.zeros_like(r), u * pm[1] - v * pm[0], -dT[0], -dT[1]])
    return M, dMnu + c


def damping_force(p: UvmsParams, nu: Array) -> Array:
    """D(nu) nu: linear plus quadratic on (u, v, w, r), Table 1; viscous joint damping."""
    lin, quad = _f(p.linear_damping), _f(p.quadratic_damping)
    veh = (lin + quad * jnp.abs(nu[:4])) * nu[:4]
    return jnp.concatenate([veh, _f(p.joint_damping) * nu[4:6]])


def restoring_force(p: UvmsParams, q: Array) -> Array:
    """g(eta) = [0, 0, W - B, 0, 0, 0] (z up, roll = pitch = 0; the arm is horizontal)."""
    return jnp.zeros(6).at[2].set(_f(p.net_weight))


def potential_energy(p: UvmsParams, x: Array) -> Array:
    """(W - B) z_v, whose gradient is the restoring force (J)."""
    return _f(p.net_weight) * x[2]


def dynamics_terms(p: UvmsParams, q: Array, nu: Array) -> tuple[Array, Array]:
    """(M(theta), b) with b = C(nu) nu + D(nu) nu + g(eta), so M nu' + b = tau + tau_ext."""
    M, cnu = inertial_bias(p, q[4:6], nu)
    return M, cnu + damping_force(p, nu) + restoring_force(p, q)


class TaskTerms:
    """Everything a task-space law needs at one state (nominal or true parameters), in the
    scalar form of :mod:`fixedtime.plants.uvms_planar` (the hot path); ``J``, ``Jinv``,
    ``Jdot_nu``, ``M`` and ``b`` give the arrays (the reference forms above)."""

    def __init__(self, p: UvmsParams, q: Array, nu: Array) -> None:
        self.p, self.q, self.nu = p, q, nu
        self.kin = planar.kinematics(p, q, nu)
        self.b_list = planar.bias(p, self.kin, q, nu)
        self.jdn = planar.jacobian_dot_nu(self.kin, nu)

    @property
    def J(self) -> Array:
        return jacobian(self.p, self.q)

    @property
    def Jinv(self) -> Array:
        return jacobian_inverse(self.p, self.q)

    @property
    def Jdot_nu(self) -> Array:
        return planar.stack(self.jdn)

    @property
    def M(self) -> Array:
        return mass_matrix(self.p, self.q[4:6])

    @property
    def b(self) -> Array:
        return planar.stack(self.b_list)

    def solve(self, f: Array) -> list:
        """M^-1 f (scalars)."""
        M, heave = planar.mass_matrix(self.p, self.kin)
        return planar.solve(M, heave, f)


def task_terms(p: UvmsParams, q: Array, nu: Array) -> TaskTerms:
    return TaskTerms(p, _f(q), _f(nu))


def task_torque(terms: TaskTerms, a: Array) -> Array:
    """tau = G^-1 (a - F) = M J^-1 (a - J' nu) + b: the body-frame tau giving eta'' = a
    (= J^T (M_eta a + h_eta))."""
    x = planar.jacobian_inverse_apply(terms.kin, [a[i] - terms.jdn[i] for i in range(6)])
    pm = planar.momentum(terms.p, terms.kin, x)
    return planar.stack([m + b for m, b in zip(pm, terms.b_list, strict=True)])


def apply_G(terms: TaskTerms, f: Array) -> Array:
    """G f = J M^-1 f (L51)."""
    return planar.stack(planar.jacobian_apply(terms.kin, terms.solve(f)))


def task_acceleration(terms: TaskTerms, tau: Array) -> Array:
    """F + G tau = J M^-1 (tau - b) + J' nu (L50-L51)."""
    return apply_G(terms, tau - terms.b) + terms.Jdot_nu


def task_model(p: UvmsParams, q: Array, nu: Array) -> tuple[Array, Array]:
    """(M_eta, h_eta) of M_eta eta'' + h_eta = tau_eta = J^-T tau (operational space):
    M_eta = J^-T M J^-1 (symmetric positive definite), h_eta = J^-T (b - M J^-1 J' nu)."""
    t = task_terms(p, q, nu)
    M_eta = t.Jinv.T @ t.M @ t.Jinv
    return 0.5 * (M_eta + M_eta.T), t.Jinv.T @ (t.b - t.M @ (t.Jinv @ t.Jdot_nu))


# ----------------------------------------------------------------------------- the block


class UvmsMeasurement(NamedTuple):
    """Full state, noise-free (the paper states no sensors): task and plant coordinates."""

    eta: Array  # (6,) [x_ee, y_ee, z_ee (m), psi, theta1, theta2 (rad)]
    eta_dot: Array  # (6,) m/s, rad/s
    q: Array  # (6,) vehicle CG position (m), yaw, joints (rad)
    nu: Array  # (6,) body velocities [u, v, w (m/s), r, theta1', theta2' (rad/s)]


_ETA = ("x", "y", "z", "psi", "theta1", "theta2")
_NU = ("u", "v", "w", "r", "theta1", "theta2")
_XYZ = ("x", "y", "z")
STATE_NAMES: tuple[str, ...] = (
    "x_v", "y_v", "z_v", "psi", "theta_1", "theta_2",
    "u", "v", "w", "r", "theta_1_dot", "theta_2_dot",
)  # fmt: skip


@pytree_dataclass
class Uvms:
    """The plant block: x = [q (6), nu (6)], u = tau (6,) (or tau_eta), w = d(t) (6,).

    ``disturbance_input``: "task" (default) adds d as a task-space acceleration,
    eta'' = F + G tau + d, i.e. tau_ext = M J^-1 d (L50-L51: d = J M^-1 tau_ext);
    "generalized" takes d as tau_ext itself (N, N m). ``input_space``: "body" (default)
    u = tau of L39 (thruster forces and joint torques); "task" u = tau_eta, tau = J^T tau_eta.
    """

    params: UvmsParams = UvmsParams()
    disturbance_input: str = static_field(default="task")
    input_space: str = static_field(default="body")
    max_speed: float = 100.0  # m/s or rad/s; beyond this a trial has diverged
    state_names: tuple[str, ...] = static_field(default=STATE_NAMES)
    input_dim: int = static_field(default=6)
    violation_reasons: tuple[str, ...] = static_field(default=("body velocity beyond max_speed",))

    input_signal: ClassVar[str] = "tau"
    signal_info: ClassVar[dict[str, SignalInfo]] = {
        "tau": SignalInfo("N, N m", _NU, "applied generalized force tau (L39)"),
        "eta": SignalInfo("m, rad", _ETA, "task coordinates eta (L32)"),
        "eta_dot": SignalInfo("m/s, rad/s", _ETA, "task velocities eta' = J nu (L35)"),
        "q": SignalInfo("m, rad", STATE_NAMES[:6], "plant coordinates (vehicle CG, yaw, joints)"),
        "nu": SignalInfo("m/s, rad/s", _NU, "body-frame velocities nu (L34)"),
        "d": SignalInfo("m/s^2, rad/s^2", _ETA, "true task-space lumped disturbance d (L51)"),
        "tau_ext": SignalInfo("N, N m", _NU, "generalized disturbance force tau_ext (L39)"),
        "kinetic_energy": SignalInfo("J", None, "kinetic energy with added mass"),
        "vehicle_position": SignalInfo("m", _XYZ, "vehicle CG position in {E}"),
        "vehicle_yaw": SignalInfo("rad", None, "vehicle yaw psi"),
        "ee_position": SignalInfo("m", _XYZ, "end-effector position in {E} (path)"),
        "impulse_linear": SignalInfo("kg m/s", _XYZ, "linear impulse (bodies + fluid), {E}"),
        "impulse_angular": SignalInfo("kg m^2/s", None, "angular impulse about {E} z axis"),
        "e": SignalInfo("m, rad", _ETA, "task tracking error e1 = eta - eta_d (L56)"),
        "u": SignalInfo("N, N m", _NU, "commanded input"),
    }

    def __post_init__(self) -> None:
        require(
            self.disturbance_input in DISTURBANCE_INPUTS,
            "disturbance_input",
            f"be one of {DISTURBANCE_INPUTS} (got {self.disturbance_input!r})",
            "L50-L51, L134",
        )
        require(
            self.input_space in INPUT_SPACES,
            "input_space",
            f"be one of {INPUT_SPACES} (got {self.input_space!r})",
        )
        positive("max_speed", self.max_speed)

    def body_input(self, x: Array, u: Array) -> Array:
        """tau from the block input (identity, or J^T tau_eta)."""
        if self.input_space == "body":
            return u
        return matvec(jacobian(self.params, x[:6]).T, u)

    def dynamics(self, t: Array, x: Array, u: Array, w: Array) -> Array:
        """x' = [q', nu'], nu' = M^-1 (tau - b) + J^-1 d (task) or M^-1 (tau + d - b);
        the scalar form of :mod:`fixedtime.plants.uvms_planar` (equal to
        :func:`dynamics_terms`' arrays, tested)."""
        p = self.params
        q, nu = x[:6], x[6:]
        kin = planar.kinematics(p, q, nu)
        M, heave = planar.mass_matrix(p, kin)
        b = planar.bias(p, kin, q, nu)
        tau = self.body_input(x, u)
        w = _f(w)
        if self.disturbance_input == "task":
            f = [tau[i] - b[i] for i in range(6)]
            nud = planar.solve(M, heave, f)
            nud = [a + c for a, c in zip(nud, planar.jacobian_inverse_apply(kin, w), strict=True)]
        else:
            nud = planar.solve(M, heave, [tau[i] + w[i] - b[i] for i in range(6)])
        px, py = kin.cpsi * nu[0] - kin.spsi * nu[1], kin.spsi * nu[0] + kin.cpsi * nu[1]
        return planar.stack([px, py, nu[2], nu[3], nu[4], nu[5], *nud])

    def disturbance_terms(self, x: Array, w: Array) -> tuple[Array, Array]:
        """(d, tau_ext): the task-space lumped disturbance and the generalized force."""
        p = self.params
        q, nu = x[:6], x[6:]
        kin = planar.kinematics(p, q, nu)
        w = _f(w)
        if self.disturbance_input == "task":
            return w, planar.stack(planar.momentum(p, kin, planar.jacobian_inverse_apply(kin, w)))
        M, heave = planar.mass_matrix(p, kin)
        return planar.stack(planar.jacobian_apply(kin, planar.solve(M, heave, w))), w

    def measure(self, t: Array, x: Array, w: Array) -> UvmsMeasurement:
        q, nu = x[:6], x[6:]
        kin = planar.kinematics(self.params, q, nu)
        eta = planar.stack(planar.end_effector(kin, q))
        eta_dot = planar.stack(planar.jacobian_apply(kin, nu))
        return UvmsMeasurement(eta=eta, eta_dot=eta_dot, q=q, nu=nu)

    def signals(self, t: Array, x: Array, w: Array) -> dict[str, Array]:
        """The logs, in the scalar forms (kinetic energy 1/2 nu^T M nu, impulse M nu in
        {E} as :func:`inertial_impulse`)."""
        p = self.params
        q, nu = x[:6], x[6:]
        y = self.measure(t, x, w)
        d, tau_ext = self.disturbance_terms(x, w)
        kin = planar.kinematics(p, q, nu)
        pm = planar.momentum(p, kin, nu)
        P = jnp.stack([*planar.rotate(kin, pm[0], pm[1]), pm[2]])
        return {
            "eta": y.eta,
            "eta_dot": y.eta_dot,
            "q": q,
            "nu": nu,
            "d": d,
            "tau_ext": tau_ext,
            "kinetic_energy": 0.5 * sum(a * b for a, b in zip(pm, nu, strict=True)),
            "vehicle_position": x[:3],
            "vehicle_yaw": x[3],
            "ee_position": y.eta[:3],
            "impulse_linear": P,
            "impulse_angular": pm[3] + q[0] * P[1] - q[1] * P[0],
        }

    def violations(self, t: Array, x: Array) -> Array:
        return jnp.array([jnp.max(jnp.abs(x[6:])) > self.max_speed])


def task_error(ref: object, y: UvmsMeasurement) -> Array:
    """e1 = eta - eta_d (L56), for ``ClosedLoop.error``; ``ref`` has ``eta``."""
    return y.eta - ref.eta  # type: ignore[attr-defined]
