"""The free-floating space manipulator held against an independent Pinocchio model.

The reference is Pinocchio's free-flyer model of the same bodies (built here from the same
parameters, base frame at the base COM): its joint-space inertia (crba), its forward
dynamics (aba) on all 13 DoF and its centroidal momentum.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fixedtime  # noqa: F401  (float64)
from fixedtime.core.validate import ParameterError
from fixedtime.plants import space_manipulator as sm
from fixedtime.sim.integrators import integrate

pin = pytest.importorskip("pinocchio")

P = sm.SpaceManipulatorParams()
DT = 1e-3
T_END = 1.5
N_STEPS = int(round(T_END / DT))
Q0 = np.array([0.3, -0.4, 0.5, 0.8, -0.6, 0.7, -0.2])
QD0 = np.array([0.2, -0.1, 0.15, -0.2, 0.3, -0.25, 0.1])
R_B0 = np.array([0.1, -0.2, 0.3])
QUAT0 = np.array([0.9, 0.1, -0.3, 0.2]) / np.linalg.norm([0.9, 0.1, -0.3, 0.2])  # wxyz


def torque(t):
    """u + d: a smooth test torque plus the disturbance of Sec. 4 (N m)."""
    k = jnp.arange(1, 8)
    u = 0.5 * jnp.sin(0.7 * k * t + 0.3 * k) + 0.2
    d = jnp.array([0.03, 0.03, 0.01, 0.01, 0.02, 0.01, 0.02]) * jnp.sin(
        jnp.array([1.0, 2, 1, 2, 1, 3, 3]) * t
    )
    return u, d


def _tensor(i6):
    a, b, c, d, e, f = i6
    return np.array([[a, d, e], [d, b, f], [e, f, c]])


def pinocchio_model(p: sm.SpaceManipulatorParams):
    """Free-flyer root (base frame at the base COM) and seven revolute joints."""
    model = pin.Model()
    model.gravity.setZero()
    jid = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    model.appendBodyToJoint(
        jid, pin.Inertia(p.masses[0], np.zeros(3), _tensor(p.inertias[0])), pin.SE3.Identity()
    )
    placement = np.asarray(p.b[0])
    for i in range(7):
        joint = pin.JointModelRevoluteUnaligned(np.asarray(p.axes[i], dtype=float))
        jid = model.addJoint(jid, joint, pin.SE3(np.eye(3), placement), f"joint_{i + 1}")
        inertia = pin.Inertia(p.masses[i + 1], np.asarray(p.a[i]), _tensor(p.inertias[i + 1]))
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        placement = np.asarray(p.a[i]) + np.asarray(p.b[i + 1])
    return model


def pin_config(r_B, quat_wxyz, q):
    w, x, y, z = quat_wxyz / np.linalg.norm(quat_wxyz)
    return np.concatenate([r_B, [x, y, z, w], q])


def crba_full(model, data, qp):
    M = pin.crba(model, data, qp)
    return np.triu(M) + np.triu(M, 1).T


def zero_momentum_base_velocity(model, data, qp, qd):
    M = crba_full(model, data, qp)
    return -np.linalg.solve(M[:6, :6], M[:6, 6:] @ qd)


@pytest.fixture(scope="module")
def model_data():
    model = pinocchio_model(P)
    return model, model.createData()


@pytest.fixture(scope="module")
def ours():
    """Our trajectory (RK4, dt = 1 ms) with the work of u + d integrated alongside."""
    plant = sm.SpaceManipulator(P)

    def f(t, xw):
        x = xw[:21]
        u, d = torque(t)
        return jnp.concatenate([plant.dynamics(t, x, u, d), (x[7:14] @ (u + d))[None]])

    x0 = sm.initial_state(Q0, QD0, R_B0, QUAT0)
    run = jax.jit(lambda x: integrate(f, x, 0.0, DT, N_STEPS)[1])
    xs = np.asarray(run(jnp.concatenate([x0, jnp.zeros(1)])))
    sig = jax.jit(jax.vmap(lambda x, t: plant.signals(t, x, torque(t)[1])))
    ts = DT * np.arange(N_STEPS + 1)
    return ts, xs[:, :21], xs[:, 21], jax.tree_util.tree_map(np.asarray, sig(xs[:, :21], ts))


@pytest.fixture(scope="module")
def reference(model_data):
    """Pinocchio's 13-DoF forward dynamics (aba), RK4 at the same step, zero momentum."""
    model, data = model_data

    def deriv(t, s):
        r, quat_xyzw, q, v = s[:3], s[3:7], s[7:14], s[14:]
        quat_xyzw = quat_xyzw / np.linalg.norm(quat_xyzw)
        R = pin.Quaternion(quat_xyzw).toRotationMatrix()
        u, d = torque(t)
        tau = np.concatenate([np.zeros(6), np.asarray(u + d)])
        qp = np.concatenate([r, quat_xyzw, q])
        a = pin.aba(model, data, qp, v, tau)
        x, y, z, w = quat_xyzw
        om = v[3:6]
        dquat = 0.5 * np.concatenate([w * om + np.cross([x, y, z], om), [-np.dot([x, y, z], om)]])
        return np.concatenate([R @ v[:3], dquat, v[6:], a])

    qp0 = pin_config(R_B0, QUAT0, Q0)
    v0 = np.concatenate([zero_momentum_base_velocity(model, data, qp0, QD0), QD0])
    s = np.concatenate([qp0, v0])
    out = [s]
    for k in range(N_STEPS):
        t, t1 = k * DT, (k + 1) * DT
        k1 = deriv(t, s)
        k2 = deriv(t + DT / 2, s + DT / 2 * k1)
        k3 = deriv(t + DT / 2, s + DT / 2 * k2)
        k4 = deriv(t1, s + DT * k3)
        s = s + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(s)
    return np.array(out)


# --------------------------------------------------------------------------- parameters


def test_defaults_are_table_1():
    assert P.masses == (100.0, 4.25, 7.0, 7.0, 4.25, 4.25, 4.25, 4.25)
    assert P.inertias[0][:3] == (2000.0, 2000.0, 2000.0)
    assert P.inertias[7][:3] == (1.28, 1.28, 0.05)
    assert P.b[0] == (0.6, 0.0, 0.0) and P.a[1] == (0.25, 0.0, 0.25)


@pytest.mark.parametrize(
    "change, words",
    [
        ({"masses": (100.0, -4.25, 7, 7, 4.25, 4.25, 4.25, 4.25)}, "masses"),
        ({"inertias": P.inertias[:7] + ((0.05, 0.05, 1.28, 0, 0, 0),)}, "triangle"),
        ({"inertias": P.inertias[:7] + ((1.0, 1.0, 1.0, 2.0, 0, 0),)}, "positive definite"),
        ({"axes": P.axes[:6] + ((0.0, 0.0, 2.0),)}, "unit vector"),
        ({"a": P.a[:6]}, "7 vectors"),
    ],
)
def test_validation_names_parameter_and_rule(change, words):
    with pytest.raises(ParameterError, match=words):
        dataclasses.replace(P, **change)


def test_nominal_scales_masses_only_by_default():
    nom = sm.nominal(P)
    assert np.allclose(nom.masses, 0.9 * np.asarray(P.masses))
    assert nom.inertias == P.inertias
    both = sm.nominal(P, 0.9, scale_inertias=True)
    assert np.allclose(both.inertias, 0.9 * np.asarray(P.inertias))


# ------------------------------------------------------------------ inertia and Coriolis


def test_inertia_is_schur_complement_of_pinocchio_crba(model_data):
    """Both our M(q) (link Jacobians; composite rigid bodies) and both H(q) (the Schur
    complement of the Jacobian M, the reference; CRBA, the fast path) against crba."""
    model, data = model_data
    rng = np.random.default_rng(1)
    qs = rng.uniform(-np.pi, np.pi, (6, 7))
    Ms = np.asarray(jax.jit(jax.vmap(lambda q: sm.full_inertia(P, q)))(qs))
    M_crba = np.asarray(jax.jit(jax.vmap(lambda q: sm._assemble(sm._crba(sm._spatial(P, q)))))(qs))
    Hs = np.asarray(jax.jit(jax.vmap(lambda q: sm.inertia_matrix(P, q)))(qs))
    H_refs = np.asarray(jax.jit(jax.vmap(lambda q: sm.reference_inertia_matrix(P, q)))(qs))
    for q, M_ours, M_fast, H, H_ref in zip(qs, Ms, M_crba, Hs, H_refs, strict=True):
        M = crba_full(model, data, pin_config(np.zeros(3), np.array([1.0, 0, 0, 0]), q))
        H_pin = M[6:, 6:] - M[:6, 6:].T @ np.linalg.solve(M[:6, :6], M[:6, 6:])
        np.testing.assert_allclose(M_ours, M, atol=1e-10)
        np.testing.assert_allclose(M_fast, M, atol=1e-10)
        np.testing.assert_allclose(H, H_pin, atol=1e-11)
        np.testing.assert_allclose(H_ref, H_pin, atol=1e-11)
        np.testing.assert_allclose(H, H_ref, atol=1e-12)
        np.testing.assert_allclose(H, H.T, atol=0)
        assert np.linalg.eigvalsh(H)[0] > 0.05  # kg m^2: well inside positive definite


@jax.jit
@jax.vmap
def _both_paths(q, qd):
    H, b = sm.dynamics_terms(P, q, qd)
    H_ref, b_ref = sm.reference_dynamics_terms(P, q, qd)
    return H, b, H_ref, b_ref, sm.base_twist(P, q, qd), -sm._schur(P, q)[1] @ qd


@pytest.mark.slow  # moved from the default run: it kept that run near 15 min
def test_fast_path_equals_autodiff_reference():
    """dynamics_terms (CRBA + Newton-Euler) against reference_dynamics_terms (Jacobian
    Schur complement + AD of the kinetic energy), 64 random states, rates up to ~3 rad/s."""
    rng = np.random.default_rng(5)
    qs, qds = rng.uniform(-np.pi, np.pi, (64, 7)), 1.5 * rng.normal(size=(64, 7))
    H, b, H_ref, b_ref, nu, nu_ref = (np.asarray(a) for a in _both_paths(qs, qds))
    scale = np.abs(b_ref).max(axis=1, keepdims=True)  # N m; up to ~1e2 here
    np.testing.assert_allclose(H, H_ref, atol=1e-12)
    assert (np.abs(b - b_ref) / np.maximum(scale, 1.0)).max() < 1e-12
    np.testing.assert_allclose(nu, nu_ref, atol=1e-13)
    # the public pieces are the shared ones
    np.testing.assert_allclose(sm.bias_torque(P, qs[0], qds[0]), b[0], atol=1e-13)
    np.testing.assert_allclose(sm.bias_torque_autodiff(P, qs[0], qds[0]), b_ref[0], atol=1e-13)


@pytest.mark.slow  # moved from the default run: it kept that run near 15 min
def test_plant_method_selects_the_path():
    rng = np.random.default_rng(6)
    x = sm.initial_state(rng.uniform(-np.pi, np.pi, 7), rng.normal(size=7), R_B0, QUAT0)
    u, d = rng.normal(size=7), rng.normal(size=7)
    fast = sm.SpaceManipulator(P).dynamics(0.0, x, u, d)
    ref = sm.SpaceManipulator(P, method="reference").dynamics(0.0, x, u, d)
    np.testing.assert_allclose(fast, ref, atol=1e-12)
    for method in ("fast", "reference"):
        qdd = sm.joint_acceleration(P, x[:7], x[7:14], u + d, method=method)
        np.testing.assert_allclose(qdd, fast[7:14], atol=1e-12)
    with pytest.raises(ParameterError, match="method"):
        sm.SpaceManipulator(P, method="aba")


def test_inertia_does_not_depend_on_base_pose(model_data):
    model, data = model_data
    q = np.array([0.1, 0.2, -0.3, 0.4, 0.5, -0.6, 0.7])
    M1 = crba_full(model, data, pin_config(np.zeros(3), np.array([1.0, 0, 0, 0]), q))
    M2 = crba_full(model, data, pin_config(np.array([5.0, -3, 2]), QUAT0, q))
    np.testing.assert_allclose(M1, M2, atol=1e-10)  # local base twist: M(q) only


@jax.jit
def _coriolis_terms(q, qd, tau):
    C = sm.coriolis_matrix(P, q, qd)
    Hdot = jax.jvp(lambda s: sm.inertia_matrix(P, s), (q,), (qd,))[1]
    qdd = sm.joint_acceleration(P, q, qd, tau)
    return C, Hdot, sm.bias_torque(P, q, qd), qdd, sm.bias_torque_autodiff(P, q, qd)


def test_coriolis_christoffel_skew_and_bias_agree(model_data):
    model, data = model_data
    rng = np.random.default_rng(2)
    q, qd, tau = rng.uniform(-np.pi, np.pi, 7), rng.normal(size=7), rng.normal(size=7)
    C, Hdot, b, qdd, b_ad = (np.asarray(a) for a in _coriolis_terms(q, qd, tau))
    N = Hdot - 2 * C
    np.testing.assert_allclose(N + N.T, 0, atol=1e-11)
    np.testing.assert_allclose(C @ qd, b, atol=1e-11)
    # against Pinocchio: C qdot = tau - H qddot with qddot from aba at zero momentum
    qp = pin_config(np.zeros(3), np.array([1.0, 0, 0, 0]), q)
    v = np.concatenate([np.asarray(sm.base_twist(P, q, qd)), qd])
    a = pin.aba(model, data, qp, v, np.concatenate([np.zeros(6), tau]))
    H = np.asarray(sm.inertia_matrix(P, q))
    np.testing.assert_allclose(tau - H @ a[6:], b, atol=1e-11)
    np.testing.assert_allclose(tau - H @ a[6:], b_ad, atol=1e-11)
    np.testing.assert_allclose(qdd, a[6:], atol=1e-12)
    # Pinocchio's 13-DoF bias (rnea at zero acceleration) reduced as in eq. 9
    nle = pin.nonLinearEffects(model, data, qp, v)
    K = np.linalg.solve(crba_full(model, data, qp)[:6, :6], crba_full(model, data, qp)[:6, 6:])
    np.testing.assert_allclose(nle[6:] - K.T @ nle[:6], b, atol=1e-11)


@pytest.mark.slow
def test_bias_equals_jvp_and_grad_through_H():
    """The literal form (jvp and grad through H itself; ~20 s to compile)."""
    rng = np.random.default_rng(4)
    q, qd = rng.uniform(-np.pi, np.pi, 7), rng.normal(size=7)
    literal = jax.jit(sm.bias_torque_autodiff_H)(P, q, qd)
    np.testing.assert_allclose(literal, sm.bias_torque_autodiff(P, q, qd), atol=1e-11)
    np.testing.assert_allclose(literal, sm.bias_torque(P, q, qd), atol=1e-11)


def test_base_twist_carries_zero_momentum(model_data):
    model, data = model_data
    rng = np.random.default_rng(3)
    q, qd = rng.uniform(-np.pi, np.pi, 7), rng.normal(size=7)
    qp = pin_config(np.zeros(3), np.array([1.0, 0, 0, 0]), q)
    nu = np.asarray(sm.base_twist(P, q, qd))
    np.testing.assert_allclose(nu, zero_momentum_base_velocity(model, data, qp, qd), atol=1e-13)
    T = float(sm.kinetic_energy(P, q, qd))
    v = np.concatenate([nu, qd])
    assert T == pytest.approx(0.5 * v @ crba_full(model, data, qp) @ v, rel=1e-12)


# ---------------------------------------------------------------------- trajectories


def test_joint_trajectory_matches_pinocchio_aba(ours, reference):
    _, xs, _, _ = ours
    err_q = np.abs(xs[:, 0:7] - reference[:, 7:14]).max()
    err_qd = np.abs(xs[:, 7:14] - reference[:, 20:27]).max()
    assert err_q < 1e-11 and err_qd < 1e-11, (err_q, err_qd)  # measured ~1e-15
    assert np.abs(xs[-1, 0:7] - Q0).max() > 0.1  # the arm actually moved


def test_base_pose_matches_pinocchio(ours, reference):
    _, xs, _, _ = ours
    np.testing.assert_allclose(xs[:, 14:17], reference[:, 0:3], atol=1e-11)
    quat_pin_wxyz = np.concatenate([reference[:, 6:7], reference[:, 3:6]], axis=1)
    quat_pin_wxyz /= np.linalg.norm(quat_pin_wxyz, axis=1, keepdims=True)
    np.testing.assert_allclose(xs[:, 17:21], quat_pin_wxyz, atol=1e-11)
    assert np.abs(xs[-1, 17:21] - QUAT0).max() > 1e-4  # the base actually rotated


def test_momentum_stays_zero_along_our_motion(ours, model_data):
    model, data = model_data
    _, xs, _, sig = ours
    assert np.abs(sig["momentum_linear"]).max() < 1e-12
    assert np.abs(sig["momentum_angular"]).max() < 1e-11
    coms = []
    for x in xs[:: N_STEPS // 10]:
        qp = pin_config(x[14:17], x[17:21], x[0:7])
        v = np.concatenate([np.asarray(sm.base_twist(P, x[0:7], x[7:14])), x[7:14]])
        h = pin.computeCentroidalMomentum(model, data, qp, v)
        assert np.abs(h.vector).max() < 1e-11
        coms.append(pin.centerOfMass(model, data, qp))
    # the system COM is fixed in the inertial frame along the integrated base position
    assert np.abs(np.array(coms) - coms[0]).max() < 1e-11


def test_kinetic_energy_change_equals_work(ours):
    _, _, work, sig = ours
    dT = sig["kinetic_energy"] - sig["kinetic_energy"][0]
    assert np.abs(dT - work).max() < 1e-10
    assert np.abs(work).max() > 1e-2


def test_signals_and_contract():
    plant = sm.SpaceManipulator()
    assert len(plant.state_names) == 21 and plant.input_dim == 7
    x = sm.initial_state(Q0, QD0)
    sig = plant.signals(0.0, x, jnp.zeros(7))
    assert set(sig) == set(plant.signal_info) - {"e", "u"}  # e, u: units of loop signals
    y = plant.measure(0.0, x, jnp.zeros(7))
    np.testing.assert_array_equal(y.q, Q0)
    fast = sm.initial_state(Q0, 20.0 * np.ones(7))
    assert bool(plant.violations(0.0, fast)[0]) and not bool(plant.violations(0.0, x)[0])
