"""The 2-link arm of the admittance paper held against eq. 2, energy and Pinocchio.

The Pinocchio model is built here from a body set that reproduces the paper's lumped
parameters L (Sec. IV); see docs/assumptions.md (arm_plant) for the choice.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pinocchio as pin
import pytest

import fixedtime  # noqa: F401  (float64)
from fixedtime.core.pytree import replace, stack
from fixedtime.core.validate import ParameterError
from fixedtime.plants import arm2
from fixedtime.sim.integrators import integrate

P = arm2.ArmParams()
PIN_TOL = 1e-10
N_STATES = 25

# Body set (docs/assumptions.md (arm_plant)): lc1 = lc2 = 0.5 m, l1 = 1 m, l2 = 1 m.
LC1 = LC2 = 0.5


def _bodies(p: arm2.ArmParams) -> dict[str, float]:
    L1, L2, L3, L4, L5 = p.L
    m2 = L5 / LC2
    m1 = (L4 - m2 * p.l1) / LC1
    return {
        "m1": m1,
        "m2": m2,
        "I1": L1 - m1 * LC1**2 - m2 * p.l1**2,
        "I2": L2 - m2 * LC2**2,
    }


def _pin_model(p: arm2.ArmParams) -> tuple[pin.Model, int]:
    b = _bodies(p)
    model = pin.Model()
    model.gravity.linear = np.array([0.0, -p.g, 0.0])  # q measured from the horizontal
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "joint1")
    model.appendBodyToJoint(
        j1, pin.Inertia(b["m1"], np.array([LC1, 0, 0]), np.diag([b["I1"]] * 3)), pin.SE3.Identity()
    )
    j2 = model.addJoint(
        j1, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([p.l1, 0, 0])), "joint2"
    )
    model.appendBodyToJoint(
        j2, pin.Inertia(b["m2"], np.array([LC2, 0, 0]), np.diag([b["I2"]] * 3)), pin.SE3.Identity()
    )
    tip = pin.Frame("tip", j2, pin.SE3(np.eye(3), np.array([p.l2, 0, 0])), pin.FrameType.OP_FRAME)
    return model, model.addFrame(tip)


@pytest.fixture(scope="module")
def pin_arm():
    model, fid = _pin_model(P)
    return model, model.createData(), fid


def _states(seed: int = 0, n: int = N_STATES) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-np.pi, np.pi, 2), rng.normal(0.0, 2.0, 2)) for _ in range(n)]


def _full(m: np.ndarray) -> np.ndarray:
    return np.triu(m) + np.triu(m, 1).T  # crba fills the upper triangle


# --- the body set ---------------------------------------------------------------------


def test_body_set_reproduces_L_with_positive_masses_and_inertias():
    b = _bodies(P)
    assert b["m2"] == pytest.approx(1.74) and b["m1"] == pytest.approx(2.6)
    assert all(v > 0 for v in b.values()), b
    L1, L2, L3, L4, L5 = P.L
    m1, m2, I1, I2 = b["m1"], b["m2"], b["I1"], b["I2"]
    assert m1 * LC1**2 + I1 + m2 * P.l1**2 == pytest.approx(L1)
    assert m2 * LC2**2 + I2 == pytest.approx(L2)
    assert m2 * P.l1 * LC2 == pytest.approx(L3)  # the L3 = L5 l1 consistency (l1 = 1 m)
    assert m1 * LC1 + m2 * P.l1 == pytest.approx(L4)
    assert m2 * LC2 == pytest.approx(L5)


# --- eq. 2: M' = C + C^T ---------------------------------------------------------------


@pytest.mark.parametrize("q, qd", _states(1))
def test_mass_matrix_derivative_is_C_plus_CT(q, qd):
    q, qd = jnp.asarray(q), jnp.asarray(qd)
    _, mdot = jax.jvp(lambda qq: arm2.mass_matrix(P, qq), (q,), (qd,))
    c = arm2.coriolis_matrix(P, q, qd)
    np.testing.assert_allclose(mdot, c + c.T, rtol=0, atol=1e-13)
    n = mdot - 2 * c
    np.testing.assert_allclose(n, -n.T, rtol=0, atol=1e-13)
    assert float(jnp.max(jnp.abs(c))) > 0 or float(jnp.abs(jnp.sin(q[1]))) < 1e-8


def test_mass_matrix_symmetric_positive_definite():
    for q, _ in _states(2):
        m = np.asarray(arm2.mass_matrix(P, jnp.asarray(q)))
        np.testing.assert_array_equal(m, m.T)
        assert np.all(np.linalg.eigvalsh(m) > 0)


def test_params_refuse_indefinite_mass_matrix():
    with pytest.raises(ParameterError, match="L1\\*L2 > L3"):
        replace(P, L=(0.5, 0.76, 0.87, 3.04, 0.87))
    with pytest.raises(ParameterError, match="L"):
        replace(P, L=(2.9, 0.76, -0.87, 3.04, 0.87))


# --- energy conservation (tau = d = tau_e = 0) ------------------------------------------


def _energy_drift(dt: float, t_end: float = 2.0) -> float:
    plant = arm2.Arm2()
    w = arm2.ArmExogenous(d=jnp.zeros(2), tau_e=jnp.zeros(2))
    f = lambda t, x: plant.dynamics(t, x, jnp.zeros(2), w)
    x0 = jnp.array([0.3, 1.0, 1.5, -2.0])  # joint rates reach ~14 rad/s: not a gentle test
    _, xs = integrate(f, x0, 0.0, dt, int(round(t_end / dt)))
    energy = jax.vmap(lambda x: plant.signals(0.0, x, w)["energy"])(xs)
    return float(jnp.max(jnp.abs(energy - energy[0])))


def test_energy_conserved_at_fourth_order_under_rk4():
    coarse, fine = _energy_drift(0.005), _energy_drift(0.0025)
    # E(0) = 20.04 J; drift over 2 s: ~5.5e-6 J at dt = 5 ms, ~3.5e-7 J at 2.5 ms.
    assert fine < 5e-7
    order = np.log2(coarse / fine)
    assert 3.6 < order < 4.4, (coarse, fine, order)


def test_gravity_is_gradient_of_potential():
    for q, _ in _states(3):
        q = jnp.asarray(q)
        np.testing.assert_allclose(
            jax.grad(lambda qq: arm2.potential_energy(P, qq))(q),
            arm2.gravity_vector(P, q),
            rtol=0,
            atol=1e-13,
        )


# --- agreement with Pinocchio -----------------------------------------------------------


@pytest.mark.parametrize("q, qd", _states(4))
def test_dynamics_terms_match_pinocchio(pin_arm, q, qd):
    model, data, _ = pin_arm
    jq, jqd = jnp.asarray(q), jnp.asarray(qd)
    m = arm2.mass_matrix(P, jq)
    c = arm2.coriolis_matrix(P, jq, jqd)
    g = arm2.gravity_vector(P, jq)
    np.testing.assert_allclose(m, _full(pin.crba(model, data, q)), rtol=0, atol=PIN_TOL)
    np.testing.assert_allclose(
        c @ jqd + g, pin.nonLinearEffects(model, data, q, qd), rtol=0, atol=PIN_TOL
    )
    np.testing.assert_allclose(
        c @ jqd + g, pin.rnea(model, data, q, qd, np.zeros(2)), rtol=0, atol=PIN_TOL
    )
    np.testing.assert_allclose(g, pin.computeGeneralizedGravity(model, data, q), atol=PIN_TOL)
    # The paper's C is the Christoffel-symbol form, which is also Pinocchio's choice.
    np.testing.assert_allclose(
        c, pin.computeCoriolisMatrix(model, data, q, qd), rtol=0, atol=PIN_TOL
    )


@pytest.mark.parametrize("q, qd", _states(5))
def test_kinematics_match_pinocchio_tip_frame(pin_arm, q, qd):
    model, data, fid = pin_arm
    jq, jqd = jnp.asarray(q), jnp.asarray(qd)
    pin.framesForwardKinematics(model, data, q)
    pos = data.oMf[fid].translation
    np.testing.assert_allclose(arm2.forward_kinematics(P, jq), pos[:2], rtol=0, atol=PIN_TOL)
    assert abs(pos[2]) < PIN_TOL
    jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(arm2.jacobian(P, jq), jac[:2], rtol=0, atol=PIN_TOL)
    pin.computeJointJacobiansTimeVariation(model, data, q, qd)
    jdot = pin.getFrameJacobianTimeVariation(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(arm2.jacobian_dot(P, jq, jqd), jdot[:2], rtol=0, atol=PIN_TOL)


def test_kinematics_self_consistent_under_autodiff():
    for q, qd in _states(6, 5):
        q, qd = jnp.asarray(q), jnp.asarray(qd)
        np.testing.assert_allclose(
            jax.jacfwd(lambda qq: arm2.forward_kinematics(P, qq))(q),
            arm2.jacobian(P, q),
            atol=1e-13,
        )
        _, jdot = jax.jvp(lambda qq: arm2.jacobian(P, qq), (q,), (qd,))
        np.testing.assert_allclose(arm2.jacobian_dot(P, q, qd), jdot, atol=1e-13)


def test_other_link_lengths_match_pinocchio():
    p = replace(P, l2=0.7)
    model, fid = _pin_model(p)
    data = model.createData()
    for q, _ in _states(7, 5):
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(
            arm2.forward_kinematics(p, jnp.asarray(q)), data.oMf[fid].translation[:2], atol=PIN_TOL
        )


# --- the plant block --------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(10))
def test_plant_dynamics_match_pinocchio_aba(pin_arm, seed):
    model, data, _ = pin_arm
    rng = np.random.default_rng(100 + seed)
    q, qd = rng.uniform(-np.pi, np.pi, 2), rng.normal(0.0, 2.0, 2)
    tau, tau_e, d = rng.normal(0, 10, 2), rng.normal(0, 3, 2), rng.normal(0, 2, 2)
    plant = arm2.Arm2()
    x = jnp.concatenate([jnp.asarray(q), jnp.asarray(qd)])
    w = arm2.ArmExogenous(d=jnp.asarray(d), tau_e=jnp.asarray(tau_e))
    xdot = plant.dynamics(0.0, x, jnp.asarray(tau), w)
    qdd = pin.aba(model, data, q, qd, tau + tau_e - d)
    np.testing.assert_allclose(xdot[:2], qd, rtol=0, atol=0)
    np.testing.assert_allclose(xdot[2:], qdd, rtol=0, atol=PIN_TOL)


def test_plant_measure_and_signals():
    plant = arm2.Arm2()
    x = jnp.array([0.1, 0.2, 0.3, 0.4])
    w = arm2.ArmExogenous(d=jnp.array([1.0, 2.0]), tau_e=jnp.array([3.0, 4.0]))
    y = plant.measure(0.0, x, w)
    np.testing.assert_array_equal(y.q, x[:2])
    np.testing.assert_array_equal(y.qdot, x[2:])
    np.testing.assert_array_equal(y.tau_e, w.tau_e)
    s = plant.signals(0.0, x, w)
    e = arm2.kinetic_energy(P, x[:2], x[2:]) + arm2.potential_energy(P, x[:2])
    np.testing.assert_allclose(s["energy"], e)
    assert set(s) <= set(arm2.Arm2.signal_info)


def test_violations_flag_excessive_joint_rates():
    plant = arm2.Arm2(max_rate=50.0)
    assert plant.violations(0.0, jnp.array([0.0, 0.0, 49.0, -49.0])).tolist() == [False]
    assert plant.violations(0.0, jnp.array([0.0, 0.0, 0.0, -51.0])).tolist() == [True]
    assert plant.violations(0.0, jnp.array([0.0, 0.0, 51.0, 0.0])).tolist() == [True]
    # angles are not rates: large angles do not count
    assert plant.violations(0.0, jnp.array([100.0, -100.0, 0.0, 0.0])).tolist() == [False]
    assert len(plant.violation_reasons) == 1


def test_plant_block_jits_and_vmaps_over_params():
    plants = [arm2.Arm2(params=replace(P, g=g)) for g in (9.81, 1.62)]
    batch = stack(plants)
    x = jnp.array([0.3, 1.0, 0.0, 0.0])
    w = arm2.ArmExogenous(d=jnp.zeros(2), tau_e=jnp.zeros(2))
    out = jax.jit(jax.vmap(lambda pl: pl.dynamics(0.0, x, jnp.zeros(2), w)))(batch)
    for i, pl in enumerate(plants):
        np.testing.assert_allclose(out[i], pl.dynamics(0.0, x, jnp.zeros(2), w), atol=1e-14)


def test_terms_along_a_run_are_m_and_g_at_each_sample():
    p = arm2.ArmParams()
    q = jnp.asarray(np.random.default_rng(0).uniform(-np.pi, np.pi, (7, 2)))
    M, G = arm2.terms_along(p, q)
    for k in range(len(q)):
        np.testing.assert_allclose(M[k], arm2.mass_matrix(p, q[k]), rtol=1e-14)
        np.testing.assert_allclose(G[k], arm2.gravity_vector(p, q[k]), rtol=1e-14)


def test_inertia_bounds_are_the_extreme_eigenvalues_of_m_over_q2():
    """Closed form for M = [[a, b], [b, c]]: (a + c) / 2 -+ sqrt(((a - c) / 2)^2 + b^2),
    a = L1 + L2 + 2 L3 cos q2, b = L2 + L3 cos q2, c = L2, over the same q2 grid; a grid
    20 times finer moves neither bound by more than 1e-5."""
    for L in ((2.9, 0.76, 0.87, 3.04, 0.87), (3.2, 0.7, 0.9, 3.0, 0.9)):
        p = arm2.ArmParams(L=L)

        def eig(n, sign, L=L):
            L1, L2, L3 = L[:3]
            c2 = np.cos(np.linspace(0.0, 2 * np.pi, n))
            a, b, c = L1 + L2 + 2 * L3 * c2, L2 + L3 * c2, L2
            return (a + c) / 2 + sign * np.sqrt(((a - c) / 2) ** 2 + b**2)

        lmin, lmax = arm2.inertia_bounds(p)
        assert lmin == pytest.approx(eig(721, -1).min(), rel=1e-12)
        assert lmax == pytest.approx(eig(721, 1).max(), rel=1e-12)
        assert 0 < lmin < lmax
        assert lmin == pytest.approx(eig(14401, -1).min(), abs=1e-5)
        assert lmax == pytest.approx(eig(14401, 1).max(), abs=1e-5)
