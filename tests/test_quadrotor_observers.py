"""Quadrotor FTDO (eq. 11-12, 19-20), true lumped disturbances, fixed-time TD (eq. 15, 23)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fixedtime  # noqa: F401  (float64)
from fixedtime.core.validate import ParameterError
from fixedtime.observers.implicit_step import implicit_injection
from fixedtime.observers.quadrotor_ftdo import (
    FTDOGains,
    fal1,
    fal2,
    fal3,
    ftdo_derivative,
    ftdo_init,
    ftdo_sample_init,
    ftdo_sample_step,
    lemma45_holds,
    rotational_ftdo_gains,
    translational_ftdo_gains,
    true_rotational_disturbance,
    true_translational_disturbance,
)
from fixedtime.observers.tracking_differentiator import FixedTimeTD, td_phi1, td_phi2
from fixedtime.plants.quadrotor import (
    QuadrotorDisturbance,
    QuadrotorParams,
    quadrotor_dynamics,
    rotational_terms,
    saturate_virtual_control,
    thrust_and_attitude,
)
from fixedtime.sim.integrators import integrate

DT = 2e-4


def run_observer(gains: FTDOGains, delta_fn, e0: float, t_final: float = 3.0):
    """q'' = b(t) + Delta(t) with b = sin t (known), observer started e0 away in q."""

    def field(t, X):
        q, qd, s = X
        b = jnp.sin(t) * jnp.ones(3)
        qdd = b + delta_fn(t)
        return (qd, qdd, ftdo_derivative(gains, s, q, b))

    q0, qd0 = jnp.zeros(3), jnp.zeros(3)
    s0 = ftdo_init(q0 + e0, qd0)
    ts, (q, qd, s) = integrate(field, (q0, qd0, s0), 0.0, DT, int(t_final / DT))
    return np.asarray(ts), np.asarray(jax.vmap(delta_fn)(ts)), np.asarray(s.z3), (s, qd)


def settling(ts, err, tol):
    bad = np.where(np.max(np.abs(err), axis=-1) > tol)[0]
    return ts[bad[-1] + 1] if len(bad) else 0.0


def test_fal_functions_closed_forms():
    e = jnp.array([-4.0, -0.25, 0.0, 0.25, 4.0])
    np.testing.assert_allclose(fal1(e, 2.0), 2 * np.sign(e) * (np.abs(e) ** 0.5 + np.abs(e) ** 1.5))
    np.testing.assert_allclose(
        fal2(e, 3.0), 3 * (0.5 * np.sign(e) + 2 * e + 1.5 * np.sign(e) * e**2)
    )
    np.testing.assert_allclose(fal3(e, 5.0), 5 * np.sign(e))
    # fal2 = fal1' fal1 / lambda1^2 * lambda2 (the URED structure the signs rely on)
    x = 0.7
    d1 = jax.grad(lambda v: fal1(v, 1.0))(x)
    np.testing.assert_allclose(d1 * fal1(x, 1.0), fal2(x, 1.0), rtol=1e-12)
    np.testing.assert_allclose(
        td_phi2(x, 0.3), jax.grad(lambda v: td_phi1(v, 0.3))(x) * td_phi1(x, 0.3)
    )


def test_lemma_sets_and_messages():
    assert lemma45_holds(10.0, 16.0, 15.0)[0]  # l1 > 2 sqrt(15), l2 > D
    assert not lemma45_holds(10.0, 14.0, 15.0)[0]
    l1 = 4.0  # below 2 sqrt(15): l2 > l1^2/8 + 2 D^2 / l1^2 = 2 + 28.125
    assert lemma45_holds(l1, 30.2, 15.0)[0] and not lemma45_holds(l1, 30.0, 15.0)[0]
    with pytest.raises(ParameterError, match=r"Lemma 4 \(eq. 13\)"):
        FTDOGains(lambda1=10.0, lambda2=14.0, d_bar=15.0)
    with pytest.raises(ParameterError, match="eq. 11 / 19"):
        FTDOGains(t_c=0.0)
    g = translational_ftdo_gains()
    assert g.lambda3 == tuple(0.5 * v for v in g.lambda2)
    # our defaults also meet the super-twisting condition lambda2 / 2 > D_bar
    for g in (translational_ftdo_gains(), rotational_ftdo_gains()):
        assert min(g.lambda2) / 2 > max(g.d_bar)


@pytest.mark.parametrize("gains", [translational_ftdo_gains(), rotational_ftdo_gains()])
def test_observer_constant_disturbance_fixed_time(gains):
    """z3 -> Delta (constant) with a settling time bounded over initial errors 1e-2..1e2."""
    delta = jnp.array([0.6, -0.4, 0.2]) * gains.d_bar[0]
    times = []
    for e0 in (1e-2, 1.0, 1e1, 1e2):
        ts, d, z3, s = run_observer(gains, lambda t: delta, e0)
        err = z3 - d
        times.append(settling(ts, err, 0.05 * gains.d_bar[0]))
        assert np.max(np.abs(err[-2000:])) < 0.05 * gains.d_bar[0]
        obs, qd = s
        assert np.max(np.abs(np.asarray(obs.z2 - qd)[-1])) < 2e-4 * max(
            gains.lambda2
        )  # z2 -> q', chatter ~ lambda2 dt
    print("FTDO settling (s) for e0 = 1e-2, 1, 10, 100:", times)
    assert max(times) < 1.5
    # fixed time: the settling function saturates; x10 initial error adds < 0.15 s
    # (a finite-time observer's would grow like sqrt(e0): x3.2 per decade)
    assert times[3] - times[2] < 0.15


def test_observer_sinusoidal_disturbance_rotational():
    g = rotational_ftdo_gains()
    w = 3.0
    amp = jnp.array([30.0, -20.0, 10.0])
    ts, d, z3, _ = run_observer(g, lambda t: amp * jnp.sin(w * t), 0.5, t_final=4.0)
    late = ts > 1.0
    err = np.abs(z3[late] - d[late])
    # bound: the first-order filter of eq. 19 lags by ~ t_c w |A|, plus 5 % chattering
    assert np.max(err) < 1.2 * g.t_c * w * 30.0 + 0.05 * 30.0
    g2 = translational_ftdo_gains()
    amp2 = jnp.array([8.0, 5.0, -3.0])
    ts, d, z3, _ = run_observer(g2, lambda t: amp2 * jnp.sin(2.0 * t), 1.0, t_final=4.0)
    err2 = np.max(np.abs(z3[ts > 1.0] - d[ts > 1.0]))
    assert err2 < 1.2 * g2.t_c * 2.0 * 8.0 + 0.05 * 8.0


def test_true_disturbances_close_the_models():
    """eta'' = u_bar - g e3 - k_t/m eta' + Delta_eta and rho'' = A_rho + B_rho sat(tau) +
    Delta_rho hold exactly for the plant of eq. 1 with saturation and 50 % failure."""
    P = QuadrotorParams()
    x = jnp.array([0.1, 0.2, 0.3, 0.5, -0.4, 0.2, 0.2, -0.15, 0.7, 0.3, -0.2, 0.1])
    u_eta = jnp.array([10.0, -12.0, 30.0])  # saturates u_f (|u_eta| m > 30 N)
    th = thrust_and_attitude(u_eta, x[8], P, True)
    u_bar = saturate_virtual_control(u_eta, P, True)
    u_cmd = jnp.array([th.u_f, 20.0, -1.0, 0.5])  # tau_1 beyond 15 N m
    E = jnp.array([0.5, 0.5, 0.5, 0.5])
    u_app = E * jnp.clip(u_cmd, -jnp.array(P.input_limit), jnp.array(P.input_limit))
    w = QuadrotorDisturbance(jnp.array([0.3, -0.2, 0.5]), jnp.array([0.01, 0.02, -0.01]))
    xdot = quadrotor_dynamics(0.0, x, u_app, w, P)
    d_eta = true_translational_disturbance(x, u_app, u_bar, w, P)
    lhs = xdot[3:6]
    rhs = u_bar - P.g * jnp.array([0.0, 0.0, 1.0]) - P.k_t / P.m * x[3:6] + d_eta
    np.testing.assert_allclose(lhs, rhs, atol=1e-12)
    A, B = rotational_terms(x, P)
    rho_ddot = jax.jvp(lambda xx: quadrotor_dynamics(0.0, xx, u_app, w, P)[6:9], (x,), (xdot,))[1]
    tau_sat = jnp.clip(u_cmd[1:], -15.0, 15.0)
    d_rho = true_rotational_disturbance(x, u_app, u_cmd, w, P)
    np.testing.assert_allclose(rho_ddot, A + B @ tau_sat + d_rho, rtol=1e-10, atol=1e-9)
    # the failure dominates: Delta_rho with E = 1 and w = 0 vanishes
    zero = QuadrotorDisturbance(jnp.zeros(3), jnp.zeros(3))
    u_ok = jnp.clip(u_cmd, -jnp.array(P.input_limit), jnp.array(P.input_limit))
    np.testing.assert_allclose(
        true_rotational_disturbance(x, u_ok, u_cmd, zero, P), 0.0, atol=1e-12
    )


def test_td_tracks_signal_and_derivative():
    td = FixedTimeTD(r1=10.0, r2=100.0, mu=1.0)

    def sig_(t):
        return jnp.array([jnp.sin(2 * t), 0.5 * jnp.cos(3 * t)])

    def dsig(t):
        return np.array([2 * np.cos(2 * t), -1.5 * np.sin(3 * t)])

    times = []
    for off in (0.01, 1.0, 50.0):
        s0 = td.init(sig_(0.0) + off)
        ts, ss = integrate(lambda t, s: td.derivative(s, sig_(t)), s0, 0.0, DT, int(4.0 / DT))
        rate = np.asarray(jax.vmap(lambda s, t: td.rate(s, sig_(t)))(ss, ts))
        ts = np.asarray(ts)
        a_err = np.asarray(ss.alpha_hat) - np.asarray(jax.vmap(sig_)(ts))
        r_err = rate - np.stack([dsig(t) for t in ts])
        times.append(settling(ts, r_err, 0.05))
        late = ts > 2.0
        assert np.max(np.abs(a_err[late])) < 1e-4
        assert np.max(np.abs(r_err[late])) < 0.05
    print("TD derivative settling (s) for offsets 0.01, 1, 50:", times)
    assert max(times) < 2.0


def test_td_validation():
    with pytest.raises(ParameterError, match="eq. 15/23"):
        FixedTimeTD(r1=-1.0)


# ---------------------------------------------------------------- implicit (sampled) steps
TS = 0.005  # Sec. 4: 200 Hz


@pytest.mark.parametrize("k1,k2,mu", [(60.0, 1e6, 1.0), (10.0, 100.0, 1.0), (20.0, 150.0, 0.3)])
def test_implicit_injection_solves_the_backward_euler_equation(k1, k2, mu):
    """Root of x + Ts k1 phi1(x) + Ts^2 k2 phi2(x) = c, checked against SciPy's brentq."""
    from scipy.optimize import brentq

    rng = np.random.default_rng(0)
    c = np.concatenate([[0.0], rng.normal(size=20) * 10.0 ** rng.uniform(-8, 4, 20)])
    x, s = (np.asarray(a) for a in implicit_injection(jnp.asarray(c), TS, k1, k2, mu))
    jump = 0.5 * TS**2 * k2

    def lhs(v, sel=None):
        return v + TS * k1 * float(td_phi1(v, mu)) + TS**2 * k2 * float(td_phi2(v, mu, sel))

    for ci, xi, si in zip(c, x, s, strict=True):
        assert abs(si) <= 1.0
        if abs(ci) <= jump:  # inside the set-valued jump: x = 0, s selects the sign value
            assert xi == 0.0 and abs(lhs(0.0, si) - ci) <= 1e-12 * max(1.0, abs(ci))
        else:
            ref = brentq(lambda v, ci=ci: lhs(v) - ci, *sorted((0.0, ci)), xtol=1e-300)
            assert si == np.sign(ci)
            np.testing.assert_allclose(xi, ref, rtol=1e-11, atol=1e-300)


def test_implicit_td_is_exact_on_a_parabola_and_does_not_chatter():
    """alpha = a t^2 with r2/2 > |alpha''|: after a finite transient the implicit TD sits on
    the sliding set, where its rate is the backward difference 2 a t - a Ts, exactly."""
    td = FixedTimeTD(r1=10.0, r2=100.0, mu=1.0)
    a = 3.0
    s = td.init(jnp.asarray([1.0]))  # 1 away from alpha(0) = 0
    rates = []
    for k in range(400):  # 2 s
        t = k * TS
        s, r = td.sample_step(s, jnp.asarray([a * t * t]), TS)
        rates.append(float(r[0]))
    t = np.arange(400) * TS
    err = np.asarray(rates) - (2 * a * t - a * TS)
    assert np.max(np.abs(err[t > 1.0])) < 1e-9
    # the explicit Euler TD at the same rate chatters around the derivative
    s = td.init(jnp.asarray([1.0]))
    expl = []
    for k in range(400):
        al = jnp.asarray([a * (k * TS) ** 2])
        expl.append(float(td.rate(s, al)[0]))
        s = jax.tree_util.tree_map(lambda u, v: u + TS * v, s, td.derivative(s, al))
    assert np.std(np.diff(np.asarray(expl)[t > 1.0])) > 1e3 * np.std(np.diff(err[t > 1.0]))


@pytest.mark.parametrize("gains", [translational_ftdo_gains(), rotational_ftdo_gains()])
def test_implicit_ftdo_recovers_a_constant_disturbance_exactly(gains):
    """q'' = b_k + Delta under a zero-order hold (b_k random, held per sample): z1 -> q,
    z3 -> Delta with no chattering; eq. 11 / 19 stepped by ftdo_sample_step."""
    rng = np.random.default_rng(1)
    delta = jnp.asarray([1.5, -2.0, 0.7])
    q, qd = jnp.zeros(3), jnp.zeros(3)
    s = ftdo_sample_init(q + 0.2, qd, TS)  # start 0.2 off in q
    b_prev = jnp.zeros(3)
    z3, z1_err = [], []
    for _ in range(600):  # 3 s
        s = ftdo_sample_step(gains, s, q, b_prev, TS)
        z3.append(np.asarray(s.z3))
        z1_err.append(np.asarray(s.z1 - q))
        b = jnp.asarray(rng.normal(size=3) * 5.0)  # the next held input
        acc = b + delta
        q, qd = q + TS * qd + 0.5 * TS**2 * acc, qd + TS * acc  # exact under the hold
        b_prev = b
    z3 = np.asarray(z3)
    late = z3[-100:]
    np.testing.assert_allclose(late, np.broadcast_to(delta, late.shape), atol=1e-9)
    assert np.max(np.abs(np.asarray(z1_err)[-100:])) < 1e-12  # on the sliding set: z1 = q
