"""Predefined-time disturbance observer (space manipulator eq. 20-31) and URED (eq. 45)."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fixedtime  # noqa: F401  (float64)
from fixedtime.bounds import SmObserver
from fixedtime.core.pytree import replace, stack
from fixedtime.core.validate import ParameterError
from fixedtime.disturbances.signals import Zero
from fixedtime.observers.predefined_time_observer import (
    SEC41_GAINS,
    SEC41_INITIAL_STATES,
    SEC41_T_D,
    PredefinedTimeDOB,
    PredefinedTimeGains,
    Sec41Signal,
    SignalSource,
    StandaloneObserver,
    disturbance_estimate,
    observer_rate,
    predefined_gain,
)
from fixedtime.observers.ured import URED
from fixedtime.plants.actuators import IdealActuator
from fixedtime.references.joint import ConstantJointReference
from fixedtime.sim.integrators import integrate
from fixedtime.sim.loop import ClosedLoop, SimConfig, simulate_batch


def settle_time(t: np.ndarray, err: np.ndarray, tol: float) -> float:
    """First time after which |err| stays <= tol (inf if it never does)."""
    bad = np.nonzero(np.abs(err) > tol)[0]
    if len(bad) == 0:
        return float(t[0])
    return float(t[bad[-1] + 1]) if bad[-1] + 1 < len(t) else math.inf


def test_gain_matches_core_observer_system():
    g = PredefinedTimeGains()
    for n in (1, 7):
        ref = SmObserver(T_d=g.T_d, delta_d=g.delta_d, lambda_d1=4.0, lambda_d2=3.0, n=n).gain()
        assert float(predefined_gain(g, n)) == pytest.approx(float(ref), rel=1e-14)


def test_error_dynamics_are_eq25():
    """With the exact y_d' the observer error obeys eq. (25) identically."""
    g = PredefinedTimeGains()
    rng = np.random.default_rng(1)
    x_hat, x_d, xdot = (jnp.asarray(rng.normal(size=7)) for _ in range(3))
    ed_dot = xdot - observer_rate(g, x_hat, x_d, g.l_k * xdot)
    e = x_d - x_hat
    sm = SmObserver(T_d=g.T_d, delta_d=g.delta_d, l_k=g.l_k, k_d=g.k_d, n=7)
    np.testing.assert_allclose(ed_dot, sm.rhs(e), rtol=1e-12, atol=1e-12)
    # eq. (31): F_d - F_hat = l_d e_d, F_d = x_d' + l_d x_d
    e_f = (xdot + g.l_d * x_d) - disturbance_estimate(g, x_hat, g.l_k * xdot)
    np.testing.assert_allclose(e_f, g.l_d * e, rtol=1e-12)


def test_theorem2_settles_before_T_d_from_errors_over_six_decades():
    """Vector observer (n = 7), exact y_d': every e_d(0) from 1e-3 to 1e3 settles < T_d
    and below eq. (28)."""
    g = PredefinedTimeGains()  # Table 2, T_d = 0.5
    sig = Sec41Signal()
    phase = jnp.arange(7.0)

    def x_d(t):
        return jnp.sin(t + phase) * (1 + phase) + sig.value(t)

    def field(t, xh):
        xdot = jax.jacfwd(x_d)(t)
        return observer_rate(g, xh, x_d(t), g.l_k * xdot, 7)

    e0 = jnp.asarray([1e-3, -1e-2, 1e-1, -1.0, 10.0, -100.0, 1000.0])
    dt = 1e-4
    t, xs = integrate(field, x_d(0.0) - e0, 0.0, dt, 6000)
    err = np.asarray(jax.vmap(x_d)(t)) - np.asarray(xs)
    t = np.asarray(t)
    sm = SmObserver(T_d=g.T_d, delta_d=g.delta_d, l_k=g.l_k, k_d=g.k_d, n=7)
    for i in range(7):
        ts = settle_time(t, err[:, i], 1e-8)
        assert ts < g.T_d, (float(e0[i]), ts)
        assert ts <= float(sm.bound_x0(e0[i])) + 2 * dt
    # the largest initial error takes longest, but not longer than T_d
    ts_all = [settle_time(t, err[:, i], 1e-8) for i in range(7)]
    assert ts_all[-1] == max(ts_all)


def test_ured_converges_to_known_derivative_in_fixed_time():
    """Eq. (45) on v = 2 sin(t) + 0.5 cos(3t) (|v''| <= 6.5 < h2/2), per channel, from
    wrong initial derivative estimates of very different size."""
    u = URED(h1=10.0, h2=50.0, mu=2.0)

    def v(t):
        return (2 * jnp.sin(t) + 0.5 * jnp.cos(3 * t)) * jnp.ones(3)

    def vdot(t):
        return (2 * jnp.cos(t) - 1.5 * jnp.sin(3 * t)) * jnp.ones(3)

    st0 = u.init(v(0.0), jnp.asarray([-1.0, 100.0, 1e4]))
    t, st = integrate(lambda tt, s: u.derivative(s, v(tt)), st0, 0.0, 1e-4, 40000)
    err = np.asarray(st.xi2) - np.asarray(jax.vmap(vdot)(t))
    t = np.asarray(t)
    for i in range(3):
        assert settle_time(t, err[:, i], 1e-2) < 2.0
    assert np.abs(err[-10000:]).max() < 5e-3
    # xi2 is the derivative estimate, not xi1 (xi1 tracks v itself)
    assert np.abs(np.asarray(st.xi1)[-1] - np.asarray(v(t[-1]))).max() < 1e-4


def test_ured_refuses_bad_gains():
    with pytest.raises(ParameterError, match=r"h2.*eq. \(45\)"):
        URED(h2=-1.0)
    with pytest.raises(ParameterError, match=r"mu.*eq. \(45\)"):
        URED(mu=0.0)


@pytest.mark.parametrize(
    "kw, pattern",
    [
        ({"T_d": 0.0}, r"T_d must be > 0.*eq. \(22\)"),
        ({"delta_d": 1.0}, r"delta_d must lie in \(0, 1\).*eq. \(22\)"),
        ({"lambda_d1": -4.0}, r"lambda_d1 must be > 0"),
        ({"l_d": 0.0}, r"l_d must be > 0.*eq. \(19\)"),
    ],
)
def test_observer_refuses_bad_gains(kw, pattern):
    with pytest.raises(ParameterError, match=pattern):
        PredefinedTimeGains(**kw)


def test_dob_init_and_shapes():
    dob = PredefinedTimeDOB()
    st = dob.init(jnp.zeros(7))
    np.testing.assert_allclose(st.z_d, [0.1, 0.15, -0.1, -0.15, 0.05, -0.05, 0.1])
    with pytest.raises(ParameterError, match="ydot_source"):
        PredefinedTimeDOB(ydot_source="magic")


def test_sec41_signal_seeded():
    a, b = Sec41Signal.from_seed(3), Sec41Signal.from_seed(3)
    assert a.rand == b.rand and 0 <= a.rand < 1
    assert Sec41Signal.from_seed(0).rand == Sec41Signal().rand
    t = jnp.linspace(0, 5, 11)
    fd = (a.value(t + 1e-6) - a.value(t - 1e-6)) / 2e-6
    np.testing.assert_allclose(a.rate(t), fd, atol=1e-8)


_ERR = lambda ref, y: y.x  # noqa: E731


def _run_standalone(observers, dt=1e-4, t_final=11.0):
    loops = stack(
        [
            ClosedLoop(
                SignalSource(), o, ConstantJointReference((0.0,)), Zero(1), IdealActuator(), _ERR
            )
            for o in observers
        ]
    )
    out = simulate_batch(
        loops, jnp.zeros((len(observers), 1)), SimConfig(t_final=t_final, dt=dt, output_dt=1e-3)
    )
    assert np.all(np.asarray(out.status) == 0)
    return np.asarray(out.time), {k: np.asarray(v) for k, v in out.signals.items()}


def test_sec41_experiment_settles_before_each_T_d():
    """Figs. 4-5 (URED on y_d, Sec. 4.1 gains): x_hat -> x_d before T_d for six initial
    states (T_d = 1) and for T_d in {0.5, ..., 10} (x_hat(0) = 2); larger T_d, later."""
    obs = [StandaloneObserver(x_hat0=x) for x in SEC41_INITIAL_STATES]
    obs += [StandaloneObserver(gains=replace(SEC41_GAINS, T_d=T), x_hat0=2.0) for T in SEC41_T_D]
    t, s = _run_standalone(obs)
    np.testing.assert_allclose(s["x_signal"], s["x_true"], atol=1e-12)
    T_ds = [1.0] * 6 + list(SEC41_T_D)
    ts = [settle_time(t, s["e_d"][i], 1e-4) for i in range(12)]
    for T_d, tsi in zip(T_ds, ts, strict=True):
        assert tsi < T_d, (T_d, tsi)
    assert all(a < b for a, b in zip(ts[6:], ts[7:], strict=False)), ts[6:]
    # after settling the estimate is limited by the URED's discretisation error only
    assert np.abs(s["e_d"][:, -1000:]).max() < 2e-4
    assert np.abs(s["F_hat"][:, -1000:] - s["F_true"][:, -1000:]).max() < 1e-2
