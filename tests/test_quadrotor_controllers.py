"""Quadrotor NFTBS / FTDOB-NFTBS (eq. 14-26) and baselines, in the sampled-data loop."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fixedtime  # noqa: F401  (float64)
from fixedtime.controllers.quadrotor_baselines import (
    QuadrotorBackstepping,
    QuadrotorFTPD,
    QuadrotorPID,
)
from fixedtime.controllers.quadrotor_nftbs import (
    LoopGains,
    QuadrotorNFTBS,
    euler_rate_matrix_inv,
    h_switch,
    realisable_virtual_control,
    rotational_table2,
    xi_derivative,
)
from fixedtime.core.pytree import pytree_dataclass, replace, stack
from fixedtime.core.validate import ParameterError
from fixedtime.observers.quadrotor_ftdo import total_disturbances_from_log
from fixedtime.plants.quadrotor import (
    Quadrotor,
    QuadrotorDisturbance,
    QuadrotorParams,
    euler_rate_matrix,
    quadrotor_actuator,
)
from fixedtime.references.quadrotor import (
    QuadrotorSmoothReference,
    quadrotor_tracking_error,
)
from fixedtime.sim.loop import ClosedLoop, SimConfig, simulate_batch

P = QuadrotorParams()
CTRL_DT = 0.005  # Sec. 4: 200 Hz, plant RK4 and controller Euler at the same rate
CFG = SimConfig(t_final=14.0, dt=CTRL_DT, mode="sampled", control_dt=CTRL_DT, output_dt=0.01)
X0_CASES = (-2.0, -1.0, 2.0, 3.0)  # Sec. 4.2, eta0 = [c, c, c] (signs restored, ours)


@pytree_dataclass
class Disturbance:
    """d_eta = bias + amp sin(w t) (N), d_rho likewise (N m): known test signals."""

    bias_eta: tuple = (0.0, 0.0, 0.0)
    amp_eta: tuple = (0.0, 0.0, 0.0)
    w_eta: float = 1.0
    bias_rho: tuple = (0.0, 0.0, 0.0)
    amp_rho: tuple = (0.0, 0.0, 0.0)
    w_rho: float = 1.0

    def __call__(self, t):
        a = jnp.asarray
        return QuadrotorDisturbance(
            a(self.bias_eta) + a(self.amp_eta) * jnp.sin(self.w_eta * t),
            a(self.bias_rho) + a(self.amp_rho) * jnp.sin(self.w_rho * t),
        )


DIST = Disturbance(
    bias_eta=(0.2, -0.2, 0.4), amp_eta=(0.3, 0.3, 0.2), w_eta=1.0,
    bias_rho=(0.002, -0.002, 0.001), amp_rho=(0.003, 0.003, 0.002), w_rho=2.0,
)  # fmt: skip
HOVER = QuadrotorSmoothReference(center=(0.0, 0.0, 0.0), amp=(0.0, 0.0, 0.0), yaw_amp=0.0)
TRACK = QuadrotorSmoothReference()


NO_DIST = Disturbance()


def loop(ctrl, ref=HOVER, dist=NO_DIST, eff=1.0, t_fail=math.inf):
    act = quadrotor_actuator(P, eff, t_fail)
    return ClosedLoop(Quadrotor(P), ctrl, ref, dist, act, quadrotor_tracking_error)


def x0_at(p, psi=0.0):
    return jnp.zeros(12).at[0:3].set(jnp.asarray(p)).at[8].set(psi)


def settling_time(t, e, tol):
    bad = np.where(~(np.linalg.norm(e, axis=-1) <= tol))[0]
    return float(t[bad[-1] + 1]) if len(bad) else 0.0


@pytest.fixture(scope="module")
def ftdob_runs():
    """One compiled batch: 4 regulation cases, the failure case, a saturation-free step."""
    ctrl = QuadrotorNFTBS(sample_time=CTRL_DT)
    loops = [loop(ctrl) for _ in X0_CASES]
    loops.append(loop(ctrl, TRACK, DIST, 0.5, 10.0))
    loops.append(loop(ctrl))
    x0s = [x0_at([c] * 3) for c in X0_CASES]
    x0s += [x0_at(TRACK.trajectory(0.0).position), x0_at([-0.05, 0.05, -0.05])]
    return simulate_batch(stack(loops), jnp.stack(x0s), CFG)


@pytest.fixture(scope="module")
def nftbs_failure_run():
    ctrl = QuadrotorNFTBS(sample_time=CTRL_DT, use_observer=False)
    lp = loop(ctrl, TRACK, DIST, 0.5, 10.0)
    return simulate_batch(stack([lp]), x0_at(TRACK.trajectory(0.0).position)[None], CFG)


# ---------------------------------------------------------------- pieces


def test_h_switch_and_helpers():
    p = 0.5
    v = jnp.array([-3.0, -0.5, 0.0, 0.5, 1.0, 3.0])
    expected = np.array([-9.0, -0.5, 0.0, 0.5, 1.0, 9.0])  # exponent 1 inside, 1 + 2p outside
    np.testing.assert_allclose(h_switch(v, p), expected)
    rho = jnp.array([0.3, -0.4, 1.1])
    np.testing.assert_allclose(
        euler_rate_matrix_inv(rho) @ euler_rate_matrix(rho), np.eye(3), atol=1e-12
    )
    u = realisable_virtual_control(jnp.array([30.0, 0.0, -5.0]), 0.5, 1.0)
    assert float(u[2]) == 0.5 and abs(float(jnp.arctan2(u[0], u[2])) - 1.0) < 1e-12


def test_xi_law_inactive_without_saturation_and_bounded_step():
    z = jnp.zeros(3)
    e2 = jnp.array([3.0, -2.0, 1.0])
    for ts in (None, 0.005):
        assert np.all(xi_derivative(z, e2, z, 0.1, 1.0, 0.5, 1.0, ts) == 0.0)  # eq. 18 at rest
    du = jnp.array([-20.0, 0.0, 5.0])
    # explicit eq. 18 at xi = delta: Ts * gain > 2 -> the Euler step would overshoot
    xi = jnp.array([1.0, 0.0, 0.0])
    xi_next = xi + 0.005 * xi_derivative(xi, e2, du, 0.1, 1.0, 0.5, 1.0, 0.005)
    assert float(jnp.linalg.norm(xi_next)) < float(jnp.linalg.norm(xi)) + 0.005 * 21.0
    rate_ct = xi_derivative(xi, e2, du, 0.1, 1.0, 0.5, 1.0, None)
    gain = (14.0 + 425.0) / 1.0
    np.testing.assert_allclose(rate_ct, -xi - 0.1 * xi - 1.0 * xi - gain * xi + du)


def test_sample_time_must_match_the_loop():
    """A controller discretised for Ts runs only in the sampled loop at Ts."""
    lp = loop(QuadrotorNFTBS(sample_time=CTRL_DT))
    x0 = x0_at([0.0, 0.0, 0.0])
    for cfg in (
        SimConfig(t_final=0.01, dt=0.001, mode="sampled", control_dt=0.001, output_dt=0.01),
        SimConfig(t_final=0.01, dt=0.001, output_dt=0.01),  # continuous
    ):
        with pytest.raises(ParameterError, match="sample_time"):
            simulate_batch(stack([lp]), x0[None], cfg)


def test_validation_cites_equations():
    with pytest.raises(ParameterError, match="eq. 14 / 22"):
        LoopGains(p=1.2)
    with pytest.raises(ParameterError, match="eq. 18 / 26"):
        LoopGains(delta=0.0)
    with pytest.raises(ParameterError, match="Theorem 1"):
        QuadrotorNFTBS(eta=LoopGains(xi1=(1.5,) * 3))
    with pytest.raises(ParameterError, match="Theorem 2"):
        QuadrotorNFTBS(rho=replace(rotational_table2(), xi1=(5.0,) * 3))
    QuadrotorNFTBS(eta=LoopGains(xi1=(1.5,) * 3), use_observer=False)  # no FTDO: no theorem
    with pytest.raises(ParameterError, match="discretisation.*'implicit' or 'explicit'"):
        QuadrotorNFTBS(discretisation="trapezoid")
    with pytest.raises(ParameterError, match="sample_time"):
        QuadrotorNFTBS(sample_time=-0.005)
    with pytest.raises(ParameterError, match="Bhat-Bernstein"):
        QuadrotorFTPD(a2=1.2)


# ---------------------------------------------------------------- closed loop


def test_regulation_four_initial_positions_fixed_time(ftdob_runs):
    out = ftdob_runs
    t = np.asarray(out.time)
    assert np.all(np.asarray(out.status)[:4] == 0)
    times = []
    for k, c in enumerate(X0_CASES):
        e = np.asarray(out.signals["e"])[k, :, :3]
        times.append(settling_time(t, e, 0.02 * abs(c) * math.sqrt(3)))
        assert np.linalg.norm(e[-1]) < 1e-3
    print("FTDOB-NFTBS settling (2 % band) from eta0 = c[1,1,1], c =", X0_CASES, ":", times)
    assert max(times) < 2.5  # the paper: ~1.7 s (Fig. 6)
    assert max(times) - min(times) < 1.5


def test_no_attitude_limit_cycle_at_200Hz(ftdob_runs):
    """Sec. 4's 200 Hz with Table 2 gains: after the transient the torques are quiet (the
    explicit-Euler TDs/FTDOs diverge or cycle at 0.2 rad here, docs/assumptions.md)."""
    t = np.asarray(ftdob_runs.time)
    w = (t >= 5.0) & (t < 10.0)
    tau = np.asarray(ftdob_runs.signals["u"])[:, w, 1:4]
    e_rho = np.asarray(ftdob_runs.signals["e_rho"])[:, w, :2]
    std_tau, std_att = tau.std(axis=1).max(axis=1), e_rho.std(axis=1).max(axis=1)
    print("torque std 5-10 s [N m]:", std_tau, "roll/pitch error std [rad]:", std_att)
    assert np.all(std_tau < 0.05) and np.all(std_att < 1e-3)


def test_xi_acts_only_under_saturation(ftdob_runs):
    s = ftdob_runs.signals
    sat = np.asarray(s["sat_active_eta"])
    xi = np.asarray(s["xi_eta2"])
    # the small step never saturates: xi stays exactly zero
    assert np.all(sat[5] == 0) and np.all(xi[5] == 0.0)
    # eta0 = 3 [1,1,1] saturates u_f early: xi leaves zero, stays bounded, returns to zero
    k = 3
    assert sat[k, :50].max() == 1.0
    assert np.abs(xi[k]).max() > 1e-3
    assert np.abs(xi[k]).max() < 5.0
    t = np.asarray(ftdob_runs.time)
    assert np.abs(xi[k, t > 4.0]).max() < 1e-6 and sat[k, t > 4.0].max() == 0.0


def test_failure_ftdob_vs_nftbs_and_disturbance_estimate(ftdob_runs, nftbs_failure_run):
    t = np.asarray(ftdob_runs.time)
    win_pre, win_post = (t >= 5) & (t < 10), (t >= 10.5) & (t < 14)
    e_obs = np.asarray(ftdob_runs.signals["e"])[4, :, :3]
    e_no = np.asarray(nftbs_failure_run.signals["e"])[0, :, :3]
    assert int(ftdob_runs.status[4]) == 0 and int(nftbs_failure_run.status[0]) == 0
    mean = lambda e, w: float(np.mean(np.linalg.norm(e[w], axis=1)))  # noqa: E731
    m_obs, m_no = mean(e_obs, win_post), mean(e_no, win_post)
    print(
        f"mean |e_p| 10.5-14 s after 50 % failure: FTDOB-NFTBS {m_obs:.2e} m, NFTBS {m_no:.2e} m;"
    )
    print(f"before failure (5-10 s): {mean(e_obs, win_pre):.2e} m, {mean(e_no, win_pre):.2e} m")
    assert m_obs < 0.02 and m_obs < 0.5 * m_no
    # d_hat tracks the true total disturbance (which jumps by ~ -g/2 ... -g in z at 10 s)
    sig = {k: np.asarray(v)[4] for k, v in ftdob_runs.signals.items()}
    d_eta, d_rho = (np.asarray(a) for a in total_disturbances_from_log(sig, P))
    d_hat = sig["d_hat_eta"]
    after = (t >= 10.5) & (t < 14)
    rms = float(np.sqrt(np.mean(np.sum((d_hat[after] - d_eta[after]) ** 2, axis=1))))
    size = float(np.sqrt(np.mean(np.sum(d_eta[after] ** 2, axis=1))))
    print(f"Delta_eta after failure: RMS |Delta| {size:.2f} m/s^2, RMS |d_hat - Delta| {rms:.3f}")
    assert size > 3.0 and rms < 0.1 * size
    jump = np.mean(d_eta[after, 2]) - np.mean(d_eta[win_pre, 2])
    assert jump < -3.0  # the failure shows up in Delta_eta,z as the thrust deficit


BASELINES = (QuadrotorPID(), QuadrotorFTPD(), QuadrotorBackstepping())


@pytest.mark.parametrize("ctrl", BASELINES, ids=lambda c: type(c).__name__)
def test_baselines_hover_and_track(ctrl):
    cfg = SimConfig(t_final=8.0, dt=CTRL_DT, mode="sampled", control_dt=CTRL_DT, output_dt=0.01)
    loops = stack([loop(ctrl, HOVER), loop(ctrl, TRACK)])
    x0s = jnp.stack([x0_at([2.0, 2.0, 2.0]), x0_at(TRACK.trajectory(0.0).position + 0.3)])
    out = simulate_batch(loops, x0s, cfg)
    assert np.all(np.asarray(out.status) == 0)
    t = np.asarray(out.time)
    e = np.asarray(out.signals["e"])
    ts = settling_time(t, e[0, :, :3], 0.02 * 2 * math.sqrt(3))
    track = float(np.max(np.linalg.norm(e[1, t > 5.0, :3], axis=1)))
    yaw = float(np.max(np.abs(e[1, t > 5.0, 3])))
    print(
        f"{type(ctrl).__name__}: hover settling {ts:.2f} s, tracking max |e_p| {track:.3f} m, "
        f"|e_psi| {yaw:.4f} rad after 5 s"
    )
    assert ts < 3.0
    assert track < 0.1 and yaw < 0.02


def test_matched_gains_are_the_nftbs_linearisation_at_the_origin():
    """Backstepping with ``matched_backstepping_gains`` has the NFTBS's Jacobian at the
    origin (finite differences of eq. 14 / 22 and of the e2 terms of eq. 17 / 25), and PID
    with ``matched_pid_gains`` the same local error dynamics."""
    from fixedtime.controllers.quadrotor_baselines import (
        matched_backstepping_gains,
        matched_pid_gains,
    )
    from fixedtime.controllers.quadrotor_nftbs import (
        damping,
        rotational_table2,
        translational_table2,
        virtual_control,
    )

    g = matched_backstepping_gains()
    pid = matched_pid_gains()
    h = 1e-7
    for loop, (c1, c2), (kp, kd) in (
        (translational_table2(), ("c1", "c2"), ("kp", "kd")),
        (rotational_table2(), ("c1_r", "c2_r"), ("kp_r", "kd_r")),
    ):
        z = jnp.zeros(3)
        d_alpha = (virtual_control(z, z + h, loop) - virtual_control(z, z - h, loop)) / (2 * h)
        d_damp = (damping(z + h, loop) - damping(z - h, loop)) / (2 * h)
        np.testing.assert_allclose(-np.asarray(d_alpha), g[c1], rtol=1e-6)
        np.testing.assert_allclose(-np.asarray(d_damp), g[c2], rtol=1e-6)

        # q'' = alpha'(e, e') - e + damping(e' - alpha(e)) near 0, by finite differences
        def accel(e, ed, loop=loop):
            a = lambda x: virtual_control(jnp.zeros(3), x, loop)  # noqa: E731
            alpha_dot = jax.jvp(a, (e,), (ed,))[1]
            return alpha_dot - e + damping(ed - a(e), loop)

        de = (accel(z + h, z) - accel(z - h, z)) / (2 * h)
        ded = (accel(z, z + h) - accel(z, z - h)) / (2 * h)
        bs = QuadrotorBackstepping._step
        np.testing.assert_allclose(de, bs(jnp.ones(3), z, z, g[c1], g[c2]), rtol=1e-5)
        np.testing.assert_allclose(ded, bs(z, jnp.ones(3), z, g[c1], g[c2]), rtol=1e-5)
        np.testing.assert_allclose(-np.asarray(de), pid[kp], rtol=1e-5)
        np.testing.assert_allclose(-np.asarray(ded), pid[kd], rtol=1e-5)
    assert g["c1"] == pytest.approx((12.2,) * 3) and g["c2_r"] == pytest.approx((121.5,) * 3)


@pytree_dataclass
class EulerOfRate:
    """The controller behind it without its ``update``: the loop steps z + Ts * derivative,
    which is how the implicit TD/FTDO steps ran before the discrete-time contract."""

    inner: QuadrotorNFTBS

    @property
    def sample_time(self):
        return self.inner.sample_time

    def init(self, t0, y0, ref0):
        return self.inner.init(t0, y0, ref0)

    def output(self, t, z, y, ref):
        return self.inner.output(t, z, y, ref)

    def derivative(self, t, z, y, ref, u_applied):
        return self.inner.derivative(t, z, y, ref, u_applied)


@pytest.mark.slow  # two compiles (~28 s cold); CI runs the slow suite
def test_discrete_update_equals_the_euler_of_its_rate_to_rounding():
    """The implicit steps through ``update(t, z, y, ref, u) -> z+`` give the trajectory of
    the former rate encoding (z+ - z) / Ts multiplied back by Ts, to rounding."""
    cfg = SimConfig(t_final=3.0, dt=CTRL_DT, mode="sampled", control_dt=CTRL_DT, output_dt=0.01)
    ctrl = QuadrotorNFTBS(sample_time=CTRL_DT)
    lps = [loop(ctrl, TRACK, DIST), loop(EulerOfRate(ctrl), TRACK, DIST)]
    x0 = x0_at(TRACK.trajectory(0.0).position + jnp.asarray([0.3, -0.2, 0.1]))
    a, b = (simulate_batch(stack([lp]), x0[None], cfg) for lp in lps)
    for name in ("e_eta", "e_rho", "d_hat_eta", "u"):
        x, y = np.asarray(a.signals[name]), np.asarray(b.signals[name])
        scale = max(1.0, float(np.max(np.abs(y))))
        assert np.max(np.abs(x - y)) <= 1e-9 * scale, name
    z_next = ctrl.update(0.0, *_first_sample(ctrl, x0))
    z_rate = ctrl.derivative(0.0, *_first_sample(ctrl, x0))
    z0 = _first_sample(ctrl, x0)[0]
    euler = jax.tree_util.tree_map(lambda a, b: a + CTRL_DT * b, z0, z_rate)
    for p, q in zip(
        jax.tree_util.tree_leaves(z_next), jax.tree_util.tree_leaves(euler), strict=True
    ):
        np.testing.assert_allclose(p, q, rtol=1e-12, atol=1e-12)


def _first_sample(ctrl, x0):
    from fixedtime.sim.loop import initial_state

    lp = loop(ctrl, TRACK, DIST)
    _, z0, r0 = initial_state(lp, x0)
    y = lp.plant.measure(0.0, x0, lp.disturbance(0.0))
    ref, _ = lp.reference.output(0.0, r0, y)
    return z0, y, ref, jnp.zeros(4)
