"""The UVMS plant (uvms-ftdo-ismc L32-L51, Table 1) held against physics and Pinocchio.

Independent references: finite differences of the forward kinematics; the conservation of
kinetic energy and of the inertial impulse (bodies plus fluid) of a free system; a
q-coordinate Lagrangian by automatic differentiation (added mass included); and, with the
added mass zero, Pinocchio's model of the same bodies (a prismatic-z joint, a planar joint
whose velocity is the body-frame (u, v, r), and two revolute-z joints).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fixedtime  # noqa: F401  (float64)
from fixedtime.core.pytree import replace
from fixedtime.core.validate import ParameterError
from fixedtime.disturbances.uvms import UvmsDisturbance, sample_uvms_params
from fixedtime.plants import uvms
from fixedtime.sim.integrators import integrate

P = uvms.UvmsParams()
RNG = np.random.default_rng(20240610)
STATES = [
    np.concatenate(
        [RNG.uniform(-2, 2, 3), RNG.uniform(-math.pi, math.pi, 3), RNG.normal(0, 0.5, 6)]
    )
    for _ in range(6)
]
X0 = np.array([0.3, -0.2, -1.0, 0.4, 0.6, -0.9, 0.4, -0.3, 0.2, 0.3, 0.8, -0.7])


def _free(p: uvms.UvmsParams) -> uvms.UvmsParams:
    return replace(p, linear_damping=(0.0,) * 4, quadratic_damping=(0.0,) * 4)


# ------------------------------------------------------------------------- kinematics


@pytest.mark.parametrize("x", STATES)
def test_jacobian_matches_finite_differences_of_forward_kinematics(x):
    q = jnp.asarray(x[:6])
    J = np.asarray(uvms.jacobian(P, q))
    h = 1e-6
    for k in range(6):
        e = jnp.zeros(6).at[k].set(1.0)
        qd = uvms.q_dot(q, e)  # the direction of q moved by a unit nu_k
        fd = (uvms.forward_kinematics(P, q + h * qd) - uvms.forward_kinematics(P, q - h * qd)) / (
            2 * h
        )
        np.testing.assert_allclose(J[:, k], fd, atol=1e-8)
    assert abs(float(jnp.linalg.det(uvms.jacobian(P, q))) - 1.0) < 1e-12
    np.testing.assert_allclose(
        uvms.jacobian(P, q) @ uvms.jacobian_inverse(P, q), np.eye(6), atol=1e-13
    )


@pytest.mark.parametrize("x", STATES[:3])
def test_jacobian_dot_matches_finite_differences(x):
    q, nu = jnp.asarray(x[:6]), jnp.asarray(x[6:])
    h = 1e-6
    qd = uvms.q_dot(q, nu)
    fd = (uvms.jacobian(P, q + h * qd) - uvms.jacobian(P, q - h * qd)) @ nu / (2 * h)
    np.testing.assert_allclose(uvms.jacobian_dot_nu(P, q, nu), fd, atol=1e-8)


@pytest.mark.parametrize("x", STATES)
def test_task_coordinates_round_trip(x):
    q = jnp.asarray(x[:6])
    np.testing.assert_allclose(
        uvms.inverse_kinematics(P, uvms.forward_kinematics(P, q)), q, atol=1e-14
    )
    eta, eta_dot = jnp.asarray(x[:6]) + 1.0, jnp.asarray(x[6:])
    x0 = uvms.initial_state(P, eta, eta_dot)
    e2, ed2 = uvms.task_state(P, x0)
    np.testing.assert_allclose(e2, eta, atol=1e-14)
    np.testing.assert_allclose(ed2, eta_dot, atol=1e-14)


# ------------------------------------------------------------------------ inertia


@pytest.mark.parametrize("mode", uvms.LINK_ADDED_INERTIA)
@pytest.mark.parametrize("x", STATES)
def test_mass_matrix_symmetric_positive_definite_and_hessian_of_energy(x, mode):
    p = replace(P, link_added_inertia=mode)
    th, nu = jnp.asarray(x[4:6]), jnp.asarray(x[6:])
    M = np.asarray(uvms.mass_matrix(p, th))
    np.testing.assert_array_equal(M, M.T)
    assert np.linalg.eigvalsh(M)[0] > 0.1
    hess = jax.hessian(lambda v: uvms.kinetic_energy(p, jnp.concatenate([jnp.asarray(x[:6]), v])))(
        nu
    )
    np.testing.assert_allclose(hess, M, atol=1e-12)


def test_mass_matrix_closed_form_of_the_notes_at_zero_joints():
    """Cross-check (not a target): the notes' SymPy closed form, joint-rate added inertia."""
    p = replace(P, link_added_inertia="joint")
    m1, m2, l1, l2, xm = 5.0, 3.0, 0.8, 0.6, 0.5
    M = np.asarray(uvms.mass_matrix(p, jnp.zeros(2)))
    assert M[0, 0] == pytest.approx(20 + 58) and M[2, 2] == pytest.approx(35 + 58)
    m24 = (l1 * m1 / 2 + l1 * m2) + l2 * m2 / 2 + (m1 + m2) * xm
    m44 = 15 + 40 + 1.5 + 0.8 + m1 * l1**2 / 4 + m2 * l1**2 + m2 * l2**2 / 4 + m2 * l1 * l2
    m44 += (m1 + 2 * m2) * l1 * xm + m2 * l2 * xm + (m1 + m2) * xm**2
    assert M[1, 3] == pytest.approx(m24, abs=1e-12) and M[3, 3] == pytest.approx(m44, abs=1e-12)
    assert M[5, 5] == pytest.approx(0.3 + 0.8 + m2 * l2**2 / 4, abs=1e-12)


def test_mount_height_changes_only_the_end_effector_height():
    q = jnp.asarray(STATES[0][:6])
    lo = replace(P, mount=(0.5, 0.0, 0.0))
    np.testing.assert_array_equal(uvms.mass_matrix(lo, q[4:6]), uvms.mass_matrix(P, q[4:6]))
    np.testing.assert_array_equal(uvms.jacobian(lo, q), uvms.jacobian(P, q))
    d = uvms.forward_kinematics(lo, q) - uvms.forward_kinematics(P, q)
    np.testing.assert_allclose(d, [0, 0, 0.5, 0, 0, 0], atol=1e-15)


# ----------------------------------------------------------- conservation and dissipation


def _simulate(plant: uvms.Uvms, x0: np.ndarray, t_end: float, dt: float = 1e-3):
    f = lambda t, x: plant.dynamics(t, x, jnp.zeros(6), jnp.zeros(6))  # noqa: E731
    _, xs = jax.jit(lambda x: integrate(f, x, 0.0, dt, int(round(t_end / dt))))(jnp.asarray(x0))
    return xs


def test_free_system_conserves_energy_and_inertial_impulse():
    p = _free(P)
    xs = _simulate(uvms.Uvms(p), X0, 20.0)
    T = np.asarray(jax.vmap(lambda x: uvms.kinetic_energy(p, x))(xs))
    Pl, L = jax.vmap(lambda x: uvms.inertial_impulse(p, x))(xs)
    Pl, L = np.asarray(Pl), np.asarray(L)
    assert np.max(np.abs(T / T[0] - 1)) < 1e-8
    scale = np.max(np.abs(Pl[0]))
    assert np.max(np.abs(Pl - Pl[0])) / scale < 1e-8
    assert np.max(np.abs(L - L[0])) / abs(L[0]) < 1e-8
    assert np.ptp(xs[:, 4]) > 0.5  # the arm really moved (the test is not trivial)


def test_flipping_the_kirchhoff_terms_breaks_impulse_conservation(monkeypatch):
    """The impulse test is sensitive to the gyroscopic/Munk terms (energy is not)."""
    from fixedtime.plants import uvms_planar as pl

    p = _free(P)
    real = pl.coriolis  # the loop's C(nu) nu (scalar hot path)

    def flipped(pp, kin, nu):
        cnu = real(pp, kin, nu)
        pm = pl.momentum(pp, kin, nu)
        u, v, r = nu[0], nu[1], nu[3]
        kirchhoff = [-r * pm[1], r * pm[0], 0.0, u * pm[1] - v * pm[0], 0.0, 0.0]
        return [c - 2 * k for c, k in zip(cnu, kirchhoff, strict=True)]

    monkeypatch.setattr(pl, "coriolis", flipped)
    xs = _simulate(uvms.Uvms(p), X0, 2.0)
    Pl, _ = jax.vmap(lambda x: uvms.inertial_impulse(p, x))(xs)
    assert np.max(np.abs(np.asarray(Pl) - np.asarray(Pl[0]))) > 1e-2


def test_net_weight_total_energy_conserved_and_sinks():
    p = replace(_free(P), net_weight=20.0)  # 20 N heavier than buoyant
    xs = _simulate(uvms.Uvms(p), X0, 5.0)
    E = np.asarray(jax.vmap(lambda x: uvms.kinetic_energy(p, x) + uvms.potential_energy(p, x))(xs))
    assert np.max(np.abs(E - E[0])) / np.max(np.abs(E)) < 1e-9
    assert float(xs[-1, 8]) < float(xs[0, 8])  # heave velocity driven down (z up)


def test_damping_never_increases_energy():
    xs = _simulate(uvms.Uvms(P), X0 * 3, 10.0)
    T = np.asarray(jax.vmap(lambda x: uvms.kinetic_energy(P, x))(xs))
    assert np.all(np.diff(T) <= 1e-12 * T[0])
    # power balance: the energy lost is the work of the damping forces, int nu . D(nu) nu
    power = np.asarray(jax.vmap(lambda x: x[6:] @ uvms.damping_force(P, x[6:]))(xs))
    work = np.sum(0.5 * (power[1:] + power[:-1])) * 1e-3
    assert T[0] - T[-1] == pytest.approx(work, rel=1e-5)
    assert T[-1] < 0.2 * T[0]


# ------------------------------------------------------- independent Lagrangian (AD)


def _lagrangian_acceleration(p, q, qdot, tau_q):
    """q'' from L(q, q') = 1/2 nu^T M nu, nu = T(psi) q', by autodiff (independent path)."""

    def T(q, qd):
        Rt = uvms.rotation(q[3]).T
        nu = jnp.concatenate([Rt @ qd[:3], qd[3:]])
        return 0.5 * nu @ uvms.mass_matrix(p, q[4:6]) @ nu

    Mq = jax.hessian(T, argnums=1)(q, qdot)
    mixed = jax.jacfwd(jax.grad(T, argnums=1), argnums=0)(q, qdot)
    rhs = tau_q - mixed @ qdot + jax.grad(T, argnums=0)(q, qdot)
    return jnp.linalg.solve(Mq, rhs)


@pytest.mark.parametrize("mode", uvms.LINK_ADDED_INERTIA)
@pytest.mark.parametrize("x", STATES[:4])
def test_kirchhoff_lagrange_equals_q_coordinate_lagrangian_with_added_mass(x, mode):
    p = replace(_free(P), link_added_inertia=mode)
    q, nu = jnp.asarray(x[:6]), jnp.asarray(x[6:])
    tau = jnp.asarray(RNG.normal(0, 10, 6))
    nud = uvms.Uvms(p).dynamics(0.0, jnp.concatenate([q, nu]), tau, jnp.zeros(6))[6:]
    qd = uvms.q_dot(q, nu)
    Rt = uvms.rotation(q[3]).T
    tau_q = jnp.concatenate([Rt.T @ tau[:3], tau[3:]])  # power: tau . nu = tau_q . q'
    qdd = _lagrangian_acceleration(p, q, qd, tau_q)
    # nu' = d/dt (R^T p_v') = R^T p_v'' - r S R^T p_v'
    r = nu[3]
    lin = Rt @ qdd[:3] - r * jnp.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 0]]) @ (Rt @ qd[:3])
    np.testing.assert_allclose(nud, jnp.concatenate([lin, qdd[3:]]), atol=1e-10)


# ------------------------------------------------------------------------- task space


@pytest.mark.parametrize("x", STATES[:4])
def test_task_model_operational_space_form(x):
    xj = jnp.asarray(x)
    q, nu = xj[:6], xj[6:]
    tau = jnp.asarray(RNG.normal(0, 10, 6))
    nud = uvms.Uvms(P).dynamics(0.0, xj, tau, jnp.zeros(6))[6:]
    eta_dd = uvms.jacobian(P, q) @ nud + uvms.jacobian_dot_nu(P, q, nu)
    M_eta, h_eta = uvms.task_model(P, q, nu)
    assert np.linalg.eigvalsh(M_eta)[0] > 0
    Jinv = uvms.jacobian_inverse(P, q)
    np.testing.assert_allclose(M_eta @ eta_dd + h_eta, Jinv.T @ tau, atol=1e-9)
    terms = uvms.task_terms(P, q, nu)
    np.testing.assert_allclose(uvms.task_acceleration(terms, tau), eta_dd, atol=1e-11)
    a = jnp.asarray(RNG.normal(0, 1, 6))
    np.testing.assert_allclose(
        uvms.task_acceleration(terms, uvms.task_torque(terms, a)), a, atol=1e-11
    )
    # input_space="task": u = tau_eta gives the same motion as tau = J^T tau_eta
    tp = uvms.Uvms(P, input_space="task")
    np.testing.assert_allclose(
        tp.dynamics(0.0, xj, Jinv.T @ tau, jnp.zeros(6)),
        uvms.Uvms(P).dynamics(0.0, xj, tau, jnp.zeros(6)),
        atol=1e-10,
    )


def test_disturbance_enters_task_space_exactly_or_as_generalized_force():
    d = UvmsDisturbance()
    t = 1.3
    np.testing.assert_allclose(
        d(t),
        [2 * math.sin(0.65), 1.5 * math.cos(0.39), math.sin(0.52), 0.5 * math.sin(0.78),
         0.8 * math.cos(0.26), 0.6 * math.sin(0.325)],
        atol=1e-15,
    )  # fmt: skip
    x = jnp.asarray(STATES[1])
    tau = jnp.asarray(RNG.normal(0, 10, 6))
    terms = uvms.task_terms(P, x[:6], x[6:])
    for mode in uvms.DISTURBANCE_INPUTS:
        plant = uvms.Uvms(P, disturbance_input=mode)
        w = d(t)
        nud = plant.dynamics(t, x, tau, w)[6:]
        eta_dd = terms.J @ nud + terms.Jdot_nu
        d_task, tau_ext = plant.disturbance_terms(x, w)
        np.testing.assert_allclose(eta_dd - uvms.task_acceleration(terms, tau), d_task, atol=1e-11)
        np.testing.assert_allclose(nud, plant.dynamics(t, x, tau + tau_ext, 0 * w)[6:], atol=1e-11)
        if mode == "task":
            np.testing.assert_allclose(d_task, w, atol=0)
        else:
            np.testing.assert_allclose(tau_ext, w, atol=0)


def test_signals_and_measurement():
    plant = uvms.Uvms(P)
    x = jnp.asarray(STATES[2])
    s = plant.signals(0.0, x, jnp.zeros(6))
    for key in ("eta", "eta_dot", "q", "nu", "d", "kinetic_energy", "vehicle_position",
                "vehicle_yaw", "ee_position", "impulse_linear", "impulse_angular"):  # fmt: skip
        assert key in s and key in plant.signal_info
    y = plant.measure(0.0, x, jnp.zeros(6))
    np.testing.assert_allclose(y.eta_dot, uvms.jacobian(P, x[:6]) @ x[6:], atol=0)
    assert len(plant.state_names) == 12


# ------------------------------------------------------------------------- Pinocchio

pin = pytest.importorskip("pinocchio")
PIN_TOL = 1e-12


def _pinocchio_model(p: uvms.UvmsParams, gravity: float = 0.0):
    """PZ (world heave) -> planar (local u, v, r) -> RZ -> RZ; the same bodies."""
    model = pin.Model()
    model.gravity.linear = np.array([0.0, 0.0, -gravity])
    jz = model.addJoint(0, pin.JointModelPZ(), pin.SE3.Identity(), "heave")
    jp = model.addJoint(jz, pin.JointModelPlanar(), pin.SE3.Identity(), "planar")
    Iv = np.diag([7.0, 9.0, p.I_vehicle])  # roll/pitch inertias never enter a 4-DOF vehicle
    model.appendBodyToJoint(jp, pin.Inertia(p.m_vehicle, np.zeros(3), Iv), pin.SE3.Identity())
    j1 = model.addJoint(jp, pin.JointModelRZ(), pin.SE3(np.eye(3), np.asarray(p.mount)), "joint1")
    I1 = np.diag([0.1, p.I_links[0], p.I_links[0]])
    model.appendBodyToJoint(
        j1, pin.Inertia(p.m_links[0], np.array([p.link_com[0], 0, 0]), I1), pin.SE3.Identity()
    )
    j2 = model.addJoint(
        j1, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([p.link_lengths[0], 0, 0])), "joint2"
    )
    I2 = np.diag([0.1, p.I_links[1], p.I_links[1]])
    model.appendBodyToJoint(
        j2, pin.Inertia(p.m_links[1], np.array([p.link_com[1], 0, 0]), I2), pin.SE3.Identity()
    )
    return model


PERM = [2, 0, 1, 3, 4, 5]  # pinocchio v = [w, u, v, r, th1', th2'] = nu[PERM]


def _pin_q(q):
    return np.array([q[2], q[0], q[1], math.cos(q[3]), math.sin(q[3]), q[4], q[5]])


@pytest.mark.parametrize("x", STATES)
def test_mass_matrix_and_bias_match_pinocchio_without_added_mass(x):
    p = replace(_free(P), added_mass=(0.0,) * 6)
    model = _pinocchio_model(p)
    data = model.createData()
    q, nu = x[:6], x[6:]
    qp, vp = _pin_q(q), nu[PERM]
    Mp = pin.crba(model, data, qp)
    Mp = np.triu(Mp) + np.triu(Mp, 1).T
    M, b = uvms.dynamics_terms(p, jnp.asarray(q), jnp.asarray(nu))
    np.testing.assert_allclose(np.asarray(M)[np.ix_(PERM, PERM)], Mp, rtol=0, atol=PIN_TOL)
    np.testing.assert_allclose(
        np.asarray(b)[PERM], pin.nonLinearEffects(model, data, qp, vp), rtol=0, atol=PIN_TOL
    )
    # forward dynamics too
    tau = RNG.normal(0, 10, 6)
    nud = uvms.Uvms(p).dynamics(0.0, jnp.asarray(x), jnp.asarray(tau), jnp.zeros(6))[6:]
    np.testing.assert_allclose(
        np.asarray(nud)[PERM], pin.aba(model, data, qp, vp, tau[PERM]), atol=1e-11
    )
    # end effector: joint-2 frame point at (l2, 0, 0)
    pin.forwardKinematics(model, data, qp)
    ee = data.oMi[model.getJointId("joint2")].act(np.array([p.link_lengths[1], 0, 0]))
    np.testing.assert_allclose(uvms.forward_kinematics(p, jnp.asarray(q))[:3], ee, atol=PIN_TOL)


def test_net_weight_matches_pinocchio_generalized_gravity():
    p = replace(P, added_mass=(0.0,) * 6)
    g = 9.81
    total = p.m_vehicle + sum(p.m_links)
    model = _pinocchio_model(p, gravity=g)
    data = model.createData()
    q = STATES[3][:6]
    grav = pin.computeGeneralizedGravity(model, data, _pin_q(q))
    ours = uvms.restoring_force(replace(p, net_weight=total * g), jnp.asarray(q))
    np.testing.assert_allclose(np.asarray(ours)[PERM], grav, atol=1e-11)


# -------------------------------------------------------------------------- Monte Carlo


def test_sampler_scales_every_coefficient_within_bounds_and_is_reproducible():
    a, da = sample_uvms_params(P, np.random.default_rng(7))
    b, db = sample_uvms_params(P, np.random.default_rng(7))
    assert a == b and da == db
    pairs = [(a.m_vehicle, P.m_vehicle)] + list(zip(a.m_links, P.m_links, strict=True))
    for name in ("added_mass", "linear_damping", "quadratic_damping"):
        pairs += list(zip(getattr(a, name), getattr(P, name), strict=True))
    ratios = np.array([s / n for s, n in pairs])
    assert ratios.size == 17 and np.all((ratios >= 0.8) & (ratios <= 1.2))
    assert len(set(np.round(ratios, 12))) == 17  # independent draws
    assert a.I_vehicle == P.I_vehicle and a.I_links == P.I_links
    shift = np.mod(np.array(da.phase) - np.array(UvmsDisturbance().phase), 2 * math.pi)
    assert np.all(shift > 0) and len(set(np.round(shift, 12))) == 6
    c, _ = sample_uvms_params(P, np.random.default_rng(7), scale_inertias=True)
    assert c.added_mass == a.added_mass and c.I_vehicle != P.I_vehicle


# ------------------------------------------------------------------------------ refusals


@pytest.mark.parametrize(
    "change, match",
    [
        (dict(m_vehicle=0.0), r"m_vehicle must be > 0.*Table 1"),
        (dict(m_links=(5.0, -3.0)), r"m_links must be > 0"),
        (dict(I_vehicle=-1.0), r"I_vehicle must be > 0"),
        (dict(I_links=(0.0, 0.8)), r"I_links must be > 0"),
        (dict(link_lengths=(0.8, 0.0)), r"link_lengths must be > 0"),
        (dict(linear_damping=(25.0, -1.0, 30.0, 15.0)), r"linear_damping must be >= 0.*dissipates"),
        (dict(quadratic_damping=(12.0, 15.0, 15.0, -8.0)), r"quadratic_damping must be >= 0"),
        (dict(added_mass=(20.0, 30.0, 35.0, 15.0, 0.5)), r"added_mass must have 6 components"),
        (dict(added_mass=(-20.0, 30.0, 35.0, 15.0, 0.5, 0.3)), r"added_mass must be >= 0"),
        (dict(link_added_inertia="fluid"), r"link_added_inertia must be one of"),
    ],
)
def test_bad_parameters_are_refused(change, match):
    with pytest.raises(ParameterError, match=match):
        uvms.UvmsParams(**change)


def test_bad_plant_keys_are_refused():
    with pytest.raises(ParameterError, match="disturbance_input must be one of"):
        uvms.Uvms(disturbance_input="body")
    with pytest.raises(ParameterError, match="input_space must be one of"):
        uvms.Uvms(input_space="joint")


@pytest.mark.parametrize("mode", uvms.LINK_ADDED_INERTIA)
@pytest.mark.parametrize("x", STATES)
def test_closed_form_derivatives_equal_autodiff(x, mode):
    p = replace(P, link_added_inertia=mode)
    q, nu = jnp.asarray(x[:6]), jnp.asarray(x[6:])
    M, dM = uvms.mass_matrix_and_derivative(p, q[4:6])
    np.testing.assert_array_equal(M, uvms.mass_matrix(p, q[4:6]))
    np.testing.assert_allclose(
        dM, jax.jacfwd(lambda th: uvms.mass_matrix(p, th))(q[4:6]), atol=1e-13
    )
    np.testing.assert_allclose(
        uvms.jacobian_dot_nu(p, q, nu), uvms.jacobian_dot_nu_autodiff(p, q, nu), atol=1e-13
    )


@pytest.mark.parametrize("added", ["link", "joint"])
def test_scalar_hot_path_equals_the_array_reference(added):
    """plants/uvms_planar.py (the loop's dynamics, measurement and task terms) against the
    6 x 6 array forms here (themselves held to Pinocchio and autodiff): M, b, M^-1 f, J x,
    J^-1 x, J' nu, h(q) and M x to rounding, at random states and a non-default geometry."""
    from fixedtime.plants import uvms_planar as pl

    p = replace(
        uvms.UvmsParams(link_added_inertia=added),
        joint_damping=(0.3, 0.2),
        net_weight=5.0,
        mount=(0.4, 0.1, -0.3),
    )
    rng = np.random.default_rng(7)
    for _ in range(10):
        q, nu, f = (jnp.asarray(rng.normal(size=6) * 2) for _ in range(3))
        M, b = uvms.dynamics_terms(p, q, nu)
        kin = pl.kinematics(p, q, nu)
        Mp, heave = pl.mass_matrix(p, kin)
        full = np.zeros((6, 6))
        for a, i in enumerate(pl.PLANAR):
            for c, j in enumerate(pl.PLANAR):
                full[i, j] = Mp[a][c]
        full[2, 2] = heave
        np.testing.assert_allclose(full, M, atol=1e-12)
        np.testing.assert_allclose(pl.stack(pl.bias(p, kin, q, nu)), b, atol=1e-12)
        np.testing.assert_allclose(
            pl.stack(pl.solve(Mp, heave, f)), jnp.linalg.solve(M, f), atol=1e-12
        )
        np.testing.assert_allclose(pl.stack(pl.momentum(p, kin, f)), M @ f, atol=1e-12)
        J, Jinv = uvms.jacobian(p, q), uvms.jacobian_inverse(p, q)
        np.testing.assert_allclose(pl.stack(pl.jacobian_apply(kin, f)), J @ f, atol=1e-13)
        np.testing.assert_allclose(
            pl.stack(pl.jacobian_inverse_apply(kin, f)), Jinv @ f, atol=1e-13
        )
        np.testing.assert_allclose(
            pl.stack(pl.jacobian_dot_nu(kin, nu)), uvms.jacobian_dot_nu(p, q, nu), atol=1e-12
        )
        np.testing.assert_allclose(
            pl.stack(pl.end_effector(kin, q)), uvms.forward_kinematics(p, q), atol=1e-14
        )
        x = jnp.concatenate([q, nu])
        for where in ("task", "generalized"):
            plant = uvms.Uvms(p, disturbance_input=where)
            sig = plant.signals(0.0, x, f)
            np.testing.assert_allclose(sig["kinetic_energy"], uvms.kinetic_energy(p, x), rtol=1e-13)
            P_ref, L_ref = uvms.inertial_impulse(p, x)
            np.testing.assert_allclose(sig["impulse_linear"], P_ref, atol=1e-11)
            np.testing.assert_allclose(sig["impulse_angular"], L_ref, atol=1e-11)
            M_inv_f = jnp.linalg.solve(M, f)
            want = (f, M @ (Jinv @ f)) if where == "task" else (J @ M_inv_f, f)
            np.testing.assert_allclose(sig["d"], want[0], atol=1e-12)
            np.testing.assert_allclose(sig["tau_ext"], want[1], atol=1e-11)
