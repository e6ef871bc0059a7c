"""plants/spacecraft.py and disturbances/formation.py (formation paper, eq. 1-27, 83-84):
conservation laws, gravity against the gradient of its potential, the relative kinematics
against core/se3, the leader models, and parameter refusal."""

from __future__ import annotations

import math
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fixedtime  # noqa: F401  (float64)
from fixedtime.core import se3
from fixedtime.core.blocks import Plant
from fixedtime.core.pytree import replace
from fixedtime.core.validate import ParameterError
from fixedtime.disturbances.formation import FormationDisturbance, zero_formation_disturbance
from fixedtime.plants import spacecraft as sc
from fixedtime.sim.integrators import integrate

with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # the printed chi_o is re-orthonormalised (tested below)
    LEADER = sc.VirtualLeader()
    PRINTED = sc.VirtualLeader(model="printed")
    J2_LEADER = sc.VirtualLeader(model="j2")

J = np.diag([22.0, 20.0, 23.0])
M = 100.0
PM = sc.POINT_MASS
WITH_J2 = sc.Gravity(extended_body=False, gravity_gradient=False)
PERIOD = 2 * math.pi / LEADER.mean_motion
ORBIT_DT = 5.0  # s: RK4 drift ~2e-12 per orbit here (2.9e-11 at 10 s, 9.3e-10 at 20 s)


def _orbit(x0, gravity, dt=ORBIT_DT, t_end=PERIOD, J=J, m=M, quat_gain=0.0):
    n = round(t_end / dt)
    f = lambda t, x: sc.body_dynamics(x, jnp.zeros(6), J, m, gravity, quat_gain)  # noqa: E731
    return jax.jit(lambda x: integrate(f, x, 0.0, t_end / n, n))(jnp.asarray(x0))


def _drift(values) -> float:
    v = np.asarray(values)
    return float(np.abs(v - v[0]).max() / np.abs(v[0]).max())


def _tumbling_state() -> np.ndarray:
    x0 = np.asarray(LEADER.initial_state()).copy()
    x0[7:10] = [0.01, -0.02, 0.015]  # rad/s, a tumbling body on the leader's orbit
    return x0


# ----------------------------------------------------------------------------- orbits


def test_point_mass_orbit_conserves_energy_and_angular_momentum_over_one_orbit() -> None:
    _, xs = _orbit(_tumbling_state(), PM)
    E = jax.vmap(lambda x: sc.mechanical_energy(x, J, M, PM))(xs)
    H = jax.vmap(lambda x: sc.angular_momentum(x, J, M))(xs)
    assert _drift(E) < 1e-10
    assert _drift(H) < 1e-10
    # the orbit is the leader's circle: one period brings it back (RK4 phase error only)
    assert float(np.linalg.norm(xs[-1, :3] - xs[0, :3])) < 1e-3


def test_j2_orbit_conserves_energy_with_the_j2_potential_and_polar_angular_momentum() -> None:
    _, xs = _orbit(_tumbling_state(), WITH_J2)
    E = jax.vmap(lambda x: sc.mechanical_energy(x, J, M, WITH_J2))(xs)
    H = np.asarray(jax.vmap(lambda x: sc.angular_momentum(x, J, M))(xs))
    assert _drift(E) < 1e-10
    assert _drift(H[:, 2]) < 1e-10
    # J2 is really acting: the in-plane components and the point-mass energy are not conserved
    assert np.abs(H[:, :2] - H[0, :2]).max() / np.linalg.norm(H[0]) > 1e-3
    E_pm = jax.vmap(lambda x: sc.mechanical_energy(x, J, M, PM))(xs)
    assert _drift(E_pm) > 1e-6


def test_maccullagh_force_and_gravity_gradient_torque_exchange_energy_and_momentum() -> None:
    """A scaled problem where the second-order terms matter (mu = 1, r ~ 3, J ~ m r^2 / 20):
    orbit + spin + U_2 energy and total angular momentum are conserved only because the
    extended-body force (eq. 7) and the gravity-gradient torque (eq. 9) come from the same
    potential; dropping the torque breaks the angular momentum balance."""
    g = sc.Gravity(mu=1.0, include_j2=False)
    Jt = np.diag([0.3, 0.5, 0.7])
    C0 = np.asarray(se3.exp_so3(np.array([0.4, -0.7, 0.2])))
    x0 = sc.body_state(
        C0, [3.0, 0.0, 0.0], np.concatenate([[0.05, -0.1, 0.2], C0.T @ [0, 0.6, 0.1]])
    )
    _, xs = _orbit(x0, g, dt=0.02, t_end=40.0, J=Jt, m=1.0)
    E = jax.vmap(lambda x: sc.mechanical_energy(x, Jt, 1.0, g))(xs)
    H = np.asarray(jax.vmap(lambda x: sc.angular_momentum(x, Jt, 1.0))(xs))
    assert _drift(E) < 1e-10
    assert np.abs(H - H[0]).max() / np.linalg.norm(H[0]) < 1e-10
    spin = np.asarray(jax.vmap(lambda x: sc.split_body(x).C @ (Jt @ x[7:10]))(xs))
    assert np.abs(spin - spin[0]).max() > 1e-3  # the torque really moves spin momentum
    g_bad = replace(g, gravity_gradient=False)
    _, xb = _orbit(x0, g_bad, dt=0.02, t_end=40.0, J=Jt, m=1.0)
    Hb = np.asarray(jax.vmap(lambda x: sc.angular_momentum(x, Jt, 1.0))(xb))
    assert np.abs(Hb - Hb[0]).max() / np.linalg.norm(Hb[0]) > 1e-4


def test_gravity_wrench_is_minus_the_gradient_of_its_potential() -> None:
    """Force in the body frame = -C^T dU/dR; torque = -dU/d eps for C -> C exp(eps^x)."""
    rng = np.random.default_rng(0)
    Jg = np.array([[22.0, 0.5, -0.3], [0.5, 20.0, 0.2], [-0.3, 0.2, 23.0]])
    for scale, g in [(7.0e6, sc.Gravity()), (3.0, sc.Gravity(mu=1.0, j2=0.3, r_e=1.0))]:
        for _ in range(5):
            R = rng.normal(size=3)
            R = scale * (1 + 0.1 * rng.uniform()) * R / np.linalg.norm(R)
            C = np.asarray(se3.exp_so3(rng.normal(size=3)))
            Jr = Jg if scale > 1e3 else Jg / 100

            def U(R_, eps, C=C, Jr=Jr, g=g):
                return sc.gravity_potential(R_, C @ se3.exp_so3(eps), Jr, M, g)

            dR, deps = jax.grad(U, argnums=(0, 1))(jnp.asarray(R), jnp.zeros(3))
            w = np.asarray(sc.gravity_wrench(R, C, Jr, M, g))
            np.testing.assert_allclose(w[3:], -C.T @ np.asarray(dR), rtol=1e-12, atol=0)
            np.testing.assert_allclose(
                w[:3], -np.asarray(deps), rtol=1e-9, atol=1e-13 * np.abs(w[:3]).max()
            )


def test_gravity_magnitudes_at_the_leader_orbit() -> None:
    """Cross-checks with docs/papers/formation-notes.md Sec. 1.4: |a_J2| = 0.010525 m/s^2 at
    R_o(0); central 8.4255 m/s^2; extended-body and gravity-gradient terms tiny."""
    X = LEADER.initial_configuration()
    R, C = X[:3, 3], X[:3, :3]
    assert float(np.linalg.norm(sc.j2_acceleration(R, sc.Gravity()))) == pytest.approx(
        0.010525, rel=1e-4
    )
    w = np.asarray(sc.gravity_wrench(R, C, J, M, PM))
    assert float(np.linalg.norm(w[3:])) / M == pytest.approx(8.4255, rel=1e-4)
    ext = np.asarray(sc.gravity_wrench(R, C, J, M, sc.Gravity(include_j2=False))) - w
    assert np.linalg.norm(ext[3:]) < 1e-9  # N: the second-order force
    C_tilt = C @ np.asarray(se3.exp_so3([0.3, 0.2, 0.1]))
    gg = np.asarray(sc.gravity_wrench(R, C_tilt, J, M, sc.Gravity()))[:3]
    assert 1e-7 < np.linalg.norm(gg) < 1e-5  # N m


# ----------------------------------------------------------------------------- rotation


def test_torque_free_rotation_conserves_energy_and_body_momentum_magnitude() -> None:
    """No gravity moment (point mass): T = omega^T J omega / 2, |J omega| and the inertial
    spin momentum C J omega are constant (the last ties the quaternion to Euler's equations)."""
    Jt = np.diag([22.0, 20.0, 35.0])
    x0 = np.asarray(LEADER.initial_state()).copy()
    x0[7:10] = [0.1, -0.05, 0.07]
    _, xs = _orbit(x0, PM, dt=0.01, t_end=200.0, J=Jt, quat_gain=1.0)
    w = np.asarray(xs[:, 7:10])
    T = 0.5 * np.einsum("ti,ij,tj->t", w, Jt, w)
    hb = np.linalg.norm(w @ Jt, axis=1)
    hI = np.asarray(jax.vmap(lambda x: sc.split_body(x).C @ (Jt @ x[7:10]))(xs))
    assert _drift(T) < 1e-12 and _drift(hb) < 1e-12
    assert np.abs(hI - hI[0]).max() / hb[0] < 1e-10
    assert np.abs(w - w[0]).max() > 1e-2  # the body rates really vary (not a trivial spin)


def test_quaternion_rk4_matches_the_exact_symmetric_top() -> None:
    """The reference for the attitude integration (RK4 on the quaternion + norm gain): for
    J = diag(I1, I1, I3) the exact motion is C(t) = exp(t (h/I1)^x) C0 exp(-t lambda e3^x),
    lambda = (I3 - I1) omega_3 / I1, h = C0 J omega0 (inertial)."""
    I1, I3 = 20.0, 32.0
    Jt = np.diag([I1, I1, I3])
    x0 = np.asarray(LEADER.initial_state()).copy()
    w0 = np.array([0.08, -0.03, 0.12])
    x0[7:10] = w0
    ts, xs = _orbit(x0, PM, dt=0.01, t_end=100.0, J=Jt, quat_gain=1.0)
    C0 = np.asarray(sc.split_body(x0).C)
    h = C0 @ Jt @ w0
    lam = (I3 - I1) * w0[2] / I1
    exact = lambda t: se3.exp_so3(t * h / I1) @ C0 @ se3.exp_so3(-t * lam * np.array([0, 0, 1.0]))  # noqa: E731
    for k in (0, len(ts) // 2, len(ts) - 1):
        C_num = np.asarray(sc.split_body(xs[k]).C)
        np.testing.assert_allclose(C_num, exact(float(ts[k])), atol=1e-11)
    assert abs(float(np.linalg.norm(xs[-1, 3:7])) - 1) < 1e-10  # the norm gain holds it


def test_state_rates_are_eq_1_and_eq_10() -> None:
    """xdot gives C' = C omega^x, R' = C v (eq. 1), and the body velocity rate
    V' = (omega', -omega x v + C^T v_I') equals Xi^-1 (ad*_V Xi V + f + Gamma) (eq. 10)."""
    rng = np.random.default_rng(3)
    g = sc.Gravity()
    Jt = np.array([[22.0, 0.4, 0.1], [0.4, 20.0, -0.3], [0.1, -0.3, 23.0]])
    C = np.asarray(se3.exp_so3(rng.normal(size=3)))
    V = np.concatenate([rng.normal(size=3) * 0.05, rng.normal(size=3)])
    x = sc.body_state(C, np.asarray(LEADER.initial_configuration())[:3, 3], V)
    wrench = rng.normal(size=6)
    xdot = np.asarray(sc.body_dynamics(x, wrench, Jt, M, g))
    Cdot = jax.jvp(lambda x_: sc.split_body(x_).C, (jnp.asarray(x),), (jnp.asarray(xdot),))[1]
    np.testing.assert_allclose(Cdot, C @ se3.hat3(V[:3]), atol=1e-15)
    np.testing.assert_allclose(xdot[:3], C @ V[3:], rtol=1e-14)
    Vdot = np.concatenate([xdot[7:10], -np.cross(V[:3], V[3:]) + C.T @ xdot[10:13]])
    Xi = np.block([[Jt, np.zeros((3, 3))], [np.zeros((3, 3)), M * np.eye(3)]])
    f = np.asarray(sc.gravity_wrench(x[:3], C, Jt, M, g))
    rhs = np.asarray(se3.coad(V)) @ Xi @ V + f + wrench
    np.testing.assert_allclose(Vdot, np.linalg.solve(Xi, rhs), rtol=1e-10, atol=1e-12)


# ----------------------------------------------------------------------------- leader


def test_printed_chi_o_is_reorthonormalised_with_a_warning_stating_the_error() -> None:
    with pytest.warns(UserWarning, match=r"\|\|C\^T C - I\|\|_F = 0\.000154"):
        lead = sc.VirtualLeader()
    C = np.asarray(lead.chi0)[:3, :3]
    np.testing.assert_allclose(C.T @ C, np.eye(3), atol=1e-15)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an orthonormal chi_o (now stored) gives none
        replace(lead, model="j2")
    # 500 km, not the text's 400 km; n = 1.10678e-3 rad/s (notes Sec. 2)
    assert lead.radius - sc.R_EARTH == pytest.approx(500.0e3, abs=1.0)
    assert lead.mean_motion == pytest.approx(1.1067826e-3, rel=1e-7)


def test_keplerian_leader_integrates_to_its_analytic_circle() -> None:
    plant = sc.Formation(leader=LEADER)
    xl0 = LEADER.initial_state()
    f = lambda t, x: LEADER.dynamics(x, 0.0)  # noqa: E731
    n = round(PERIOD / ORBIT_DT)
    ts, xs = jax.jit(lambda x: integrate(f, x, 0.0, PERIOD / n, n))(xl0)
    for k in (n // 3, n):
        X, V = LEADER.analytic(ts[k])
        s = sc.split_body(xs[k])
        np.testing.assert_allclose(s.R, X[:3, 3], rtol=0, atol=1e-3)
        np.testing.assert_allclose(s.C, X[:3, :3], atol=1e-12)
        np.testing.assert_allclose(s.V, V, rtol=1e-10, atol=1e-5)  # m/s: RK4 at 5 s
    # V_o' = 0 on the circle; body frame = orbit frame [R^, v^, h^]
    np.testing.assert_allclose(LEADER.velocity_rate(xl0), 0.0, atol=1e-11)
    C0 = np.asarray(sc.split_body(xl0).C)
    R0 = np.asarray(xl0[:3])
    np.testing.assert_allclose(C0[:, 0], R0 / np.linalg.norm(R0), atol=1e-15)
    assert plant.leader.model == "keplerian"


def test_printed_leader_is_chi_exp_tV_and_needs_thrust() -> None:
    xl0 = PRINTED.initial_state()
    f = lambda t, x: PRINTED.dynamics(x, 0.0)  # noqa: E731
    ts, xs = jax.jit(lambda x: integrate(f, x, 0.0, 0.01, 15000))(xl0)
    X, V = PRINTED.analytic(ts[-1])
    np.testing.assert_allclose(xs[-1, :3], X[:3, 3], rtol=0, atol=1e-4)
    np.testing.assert_allclose(sc.split_body(xs[-1]).V, V, atol=1e-10)
    # the non-gravitational acceleration it implies: |a - g| = 0.0516 m/s^2 (notes Sec. 2)
    gap = PRINTED.acceleration(xl0) - LEADER.acceleration(xl0)
    assert float(np.linalg.norm(gap)) == pytest.approx(0.0516, rel=2e-2)


def test_j2_leader_drifts_from_the_circle() -> None:
    xl0 = J2_LEADER.initial_state()
    f = lambda t, x: J2_LEADER.dynamics(x, 0.0)  # noqa: E731
    _, xs = jax.jit(lambda x: integrate(f, x, 0.0, 0.5, 300))(xl0)
    X, _ = LEADER.analytic(150.0)
    gap = float(np.linalg.norm(xs[-1, :3] - X[:3, 3]))
    # 0.5 |a_J2| t^2 ~ 118 m at 150 s
    assert 50.0 < gap < 200.0
    assert float(np.linalg.norm(J2_LEADER.velocity_rate(xl0)[3:])) == pytest.approx(
        0.010525, rel=1e-3
    )


# ----------------------------------------------------------------------------- formation


def _plant(**kw) -> sc.Formation:
    return sc.Formation(leader=kw.pop("leader", LEADER), **kw)


def _at_desired(plant: sc.Formation) -> jax.Array:
    n = plant.n
    return plant.initial_state(np.broadcast_to(np.eye(3), (n, 3, 3)), plant.params.offsets)


def test_followers_at_their_desired_configuration_have_zero_error() -> None:
    plant = _plant()
    x0 = _at_desired(plant)
    y = _measure(plant, x0)
    np.testing.assert_allclose(y.eta, 0.0, atol=1e-9)  # m: round-off of 7e6 m positions
    np.testing.assert_allclose(y.V_rel, 0.0, atol=1e-12)
    np.testing.assert_allclose(y.chi_rel[:, :3, 3], np.asarray(plant.params.offsets), atol=1e-9)
    # and a follower at a known error reads it back (eta = log of chi_1, eq. 16)
    eta_true = np.array([0.3, -0.2, 0.5, 1.0, 2.0, -0.5])
    chi1 = np.asarray(se3.exp(eta_true))
    C_rel = np.stack([chi1[:3, :3]] + [np.eye(3)] * 3)
    R_rel = np.asarray(plant.params.offsets) + np.stack([chi1[:3, 3]] + [np.zeros(3)] * 3)
    y = _measure(plant, plant.initial_state(C_rel, R_rel))
    np.testing.assert_allclose(y.eta[0], eta_true, atol=1e-9)
    # the violation check's quaternion angle is |Phi_i| of the log map (eq. 16-19)
    rng = np.random.default_rng(3)
    for _ in range(5):
        Cs = np.stack([np.asarray(se3.exp_so3(v)) for v in rng.normal(size=(4, 3))])
        x = plant.initial_state(Cs, np.asarray(plant.params.offsets))
        theta = np.linalg.norm(np.asarray(_measure(plant, x).eta[:, :3]), axis=-1)
        np.testing.assert_allclose(plant.attitude_errors(x), theta, atol=1e-12)


def test_follower_on_the_leader_orbit_stays_at_zero_error_without_control() -> None:
    """Follower 1's offset is 0: with the same gravity as the Keplerian leader (point mass),
    no disturbance and no control it flies the leader's orbit: eta stays ~0."""
    plant = _plant(gravity=PM)
    x0 = _at_desired(plant)
    w = zero_formation_disturbance()(0.0)
    f = lambda t, x: plant.dynamics(t, x, jnp.zeros(24), w)  # noqa: E731
    _, xs = jax.jit(lambda x: integrate(f, x, 0.0, 0.5, 400))(x0)
    y = _measure(plant, xs[-1])
    np.testing.assert_allclose(y.eta[0], 0.0, atol=1e-7)
    np.testing.assert_allclose(y.V_rel[0], 0.0, atol=1e-10)
    assert float(np.abs(y.eta[1:, 3:]).max()) > 1e-4  # the offset ones drift (Hill motion)


def test_formation_steps_each_follower_with_its_own_mass_inertia_and_disturbance() -> None:
    plant = _plant()
    p = plant.params
    np.testing.assert_allclose(p.true_masses, [110.0, 115.0, 120.0, 120.0])
    np.testing.assert_allclose(p.true_inertias[1], 1.4 * J)
    rng = np.random.default_rng(5)
    C_rel = np.stack([np.asarray(se3.exp_so3(rng.normal(size=3) * 0.5)) for _ in range(4)])
    R_rel = rng.normal(size=(4, 3)) * 3
    V_rel = rng.normal(size=(4, 6)) * 0.01
    x = plant.initial_state(C_rel, R_rel, V_rel)
    u = rng.normal(size=24)
    d = FormationDisturbance()
    w = d(3.0)
    xdot = np.asarray(jax.jit(plant.dynamics)(3.0, x, u, w))
    _, xf = plant.split(x)
    for i in range(4):
        ref = sc.body_dynamics(
            xf[i], u[6 * i : 6 * i + 6] + w[i], p.true_inertias[i], p.true_masses[i], plant.gravity
        )
        np.testing.assert_allclose(xdot[13 * (i + 1) : 13 * (i + 2)], ref, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(xdot[:13], LEADER.dynamics(x[:13]), rtol=1e-14)
    # the state round-trips the relative velocity
    y = _measure(plant, x)
    np.testing.assert_allclose(y.V_rel, V_rel, atol=1e-11)


@jax.jit
def _measure_jvp(plant, x, xdot, w):
    return jax.jvp(lambda x_: plant.measure(1.0, x_, w), (x,), (xdot,))


_measure = jax.jit(lambda plant, x: plant.measure(0.0, x, None))


@pytest.mark.parametrize(
    "leader",
    [
        J2_LEADER,  # V_o' != 0: exercises the -Ad^-1 V_o' term
        pytest.param(LEADER, marks=pytest.mark.slow),
        pytest.param(PRINTED, marks=pytest.mark.slow),
    ],
    ids=["j2", "keplerian", "printed"],
)
def test_eta_rate_is_G_V_rel_and_V_rel_rate_is_eq_25(leader: sc.VirtualLeader) -> None:
    """Along the plant's own motion: d eta/dt = G(eta) V_tilde (eq. 23) and
    dV_tilde/dt = V_i' + ad_{V_tilde} Ad^-1 V_o - Ad^-1 V_o' (eq. 25), by forward-mode AD."""
    plant = _plant(leader=leader)
    rng = np.random.default_rng(6)
    C_rel = np.stack([np.asarray(se3.exp_so3(rng.normal(size=3))) for _ in range(4)])
    x = plant.initial_state(C_rel, rng.normal(size=(4, 3)) * 5, rng.normal(size=(4, 6)) * 0.02)
    u, w = rng.normal(size=24), FormationDisturbance()(1.0)
    xdot = plant.dynamics(1.0, x, u, w)
    y, ydot = _measure_jvp(plant, x, xdot, w)
    for i in range(4):
        np.testing.assert_allclose(ydot.eta[i], se3.G(y.eta[i]) @ y.V_rel[i], atol=1e-10)
        Adi = se3.Ad_inv(y.chi_rel[i])
        rhs = ydot.V[i] + se3.ad(y.V_rel[i]) @ Adi @ y.V_o - Adi @ y.V_o_dot
        np.testing.assert_allclose(ydot.V_rel[i], rhs, atol=1e-10)
    np.testing.assert_allclose(ydot.V_o, y.V_o_dot, atol=1e-12)


def test_block_contract_signals_and_violations() -> None:
    plant = _plant()
    assert isinstance(plant, Plant)
    assert len(plant.state_names) == 13 * 5 and plant.input_dim == 24
    x0 = _at_desired(plant)
    w = FormationDisturbance()(0.0)
    sig = jax.jit(plant.signals)(0.0, x0, w)
    assert set(sig) == set(plant.signal_info)
    for name, arr in sig.items():
        comps = plant.signal_info[name].components
        assert arr.shape[-1:] == ((len(comps),) if comps else arr.shape[-1:])
    assert sig["eta"].shape == (4, 6) and sig["theta"].shape == (4,)
    np.testing.assert_allclose(np.linalg.norm(sig["attitude"], axis=-1), 1.0, atol=1e-15)
    viol = jax.jit(lambda p, x: p.violations(0.0, x))
    np.testing.assert_array_equal(viol(plant, x0), [False, False])
    # a follower turned by pi - 1e-7 about its x axis trips the theta violation
    C_pi = np.stack([np.asarray(se3.exp_so3([math.pi - 1e-7, 0, 0]))] + [np.eye(3)] * 3)
    with pytest.raises(ParameterError, match=r"theta in \(-pi, pi\).*followers \[1\]"):
        plant.initial_state(C_pi, plant.params.offsets)
    xb = np.asarray(x0).copy()
    xb[13 + 3 : 13 + 7] = se3.rotation_to_quat(np.asarray(sc.split_body(x0[:13]).C) @ C_pi[0])
    assert bool(viol(plant, jnp.asarray(xb))[0])


def test_disturbance_eq_84() -> None:
    d = FormationDisturbance()
    t = 7.3
    out = np.asarray(d(t))
    for i in range(1, 5):
        a, b = 0.005, 0.05
        expect = [
            a * math.sin(0.2 * t + i), a * math.cos(0.25 * t + i), -a * math.sin(0.15 * t + i),
            b * math.sin(0.1 * t + i), b * math.cos(0.15 * t + i), -b * math.sin(0.2 * t + i),
        ]  # fmt: skip
        np.testing.assert_allclose(out[i - 1], expect, rtol=1e-14)
    np.testing.assert_array_equal(zero_formation_disturbance()(t), np.zeros((4, 6)))
    with pytest.raises(ParameterError, match="torque_amplitude must be >= 0"):
        FormationDisturbance(torque_amplitude=-1.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"J": (22.0, -20.0, 23.0)}, "positive definite, no negative"),
        ({"J": ((22.0, 30.0, 0.0), (30.0, 20.0, 0.0), (0.0, 0.0, 23.0))}, "positive definite"),
        ({"J": ((22.0, 1.0, 0.0), (0.0, 20.0, 0.0), (0.0, 0.0, 23.0))}, "symmetric"),
        ({"J": (1.0, 1.0, 3.0)}, "triangle inequality"),
        ({"m": 0.0}, r"m must be > 0"),
        ({"mass_uncertainty": (0.1, -1.5, 0.2, 0.2)}, r"positive true mass"),
        ({"inertia_uncertainty": (0.3, 0.4, -1.0, 0.4)}, r"true inertia of follower 3"),
        ({"mass_uncertainty": (0.1, 0.2)}, r"have 4 components"),
    ],
)
def test_formation_parameters_are_refused_naming_the_rule(kwargs: dict, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        sc.FormationParams(**kwargs)


def test_leader_and_plant_options_are_refused_naming_the_rule() -> None:
    bad = np.array(sc.PRINTED_CHI_O)
    bad[0, 0] = 0.5  # far from orthonormal
    with pytest.raises(ParameterError, match="orthonormal"):
        sc.VirtualLeader(chi0=tuple(map(tuple, bad)))
    mirror = np.array(sc.PRINTED_CHI_O)
    mirror[:3, 0] *= -1
    with pytest.raises(ParameterError, match="det > 0"):
        sc.VirtualLeader(chi0=tuple(map(tuple, mirror)))
    with pytest.raises(ParameterError, match="model must be one of"):
        sc.VirtualLeader(model="circular")
    with pytest.raises(ParameterError, match=r"theta_limit must lie in \(0, pi\)"):
        sc.Formation(leader=LEADER, theta_limit=math.pi)
    with pytest.raises(ParameterError, match="apex_height"):
        sc.tetrahedron_offsets("flat")
    assert sc.tetrahedron_offsets("regular")[1][2] == pytest.approx(4.0825, abs=1e-4)
