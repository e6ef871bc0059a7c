"""FTDO, FTDO-ISMC and the NTSMC/BSMC baselines on the UVMS (uvms-ftdo-ismc L53-L79).

Oracles: the URED of eq. (45) (the FTDO with the cross term must equal it); the designed
closed-loop error dynamics (with the exact model each law's tau must produce exactly the
eta'' it was designed for, at any state); and the decoupled per-axis error system of
notes Sec. 1.8, which the full-plant FTDO-ISMC loop must reproduce to discretisation
accuracy for any plant parameters (a test that M, C, D, J, J' nu, F and G agree).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fixedtime  # noqa: F401  (float64)
from fixedtime.controllers.tsm import TSMGains, tsm_surface
from fixedtime.controllers.uvms_baselines import (
    BOUNDARY_LAYER,
    BSMC_C1,
    BSMC_C2,
    NTSMC_BETA,
    SWITCH_GAIN,
    BSMCGains,
    UvmsBSMC,
    UvmsNTSMC,
)
from fixedtime.controllers.uvms_ismc import IsmcGains, UvmsFtdoIsmc
from fixedtime.core.functions import sig
from fixedtime.core.pytree import replace, stack
from fixedtime.core.validate import ParameterError
from fixedtime.disturbances.uvms import UvmsDisturbance
from fixedtime.observers.ftdo import FTDO, FTDOState
from fixedtime.observers.ured import URED, UREDState
from fixedtime.plants import uvms
from fixedtime.plants.actuators import IdealActuator
from fixedtime.references.uvms import HelixReference
from fixedtime.report import uvms as rep
from fixedtime.sim.integrators import integrate
from fixedtime.sim.loop import ClosedLoop, SimConfig, simulate, simulate_batch

P = uvms.UvmsParams()
REF = HelixReference()
RNG = np.random.default_rng(11)
IC1 = np.array([0.2, -0.2, -0.3, 0.1, 0.1, 0.0])  # notes Sec. 6 IC1, eta(0); eta'(0) = 0


def _y_ref(x, t):
    y = uvms.Uvms(P).measure(t, jnp.asarray(x), jnp.zeros(6))
    return y, REF.trajectory(t)


# --------------------------------------------------------------------------------- FTDO


def test_ftdo_with_cross_term_is_the_ured():
    h1, h2, mu = 5.0, 6.4, 1.0
    ftdo, ured = FTDO.from_ured(h1, h2, mu), URED(h1, h2, mu)
    for _ in range(20):
        z1, z2, v = (jnp.asarray(RNG.normal(0, 3, 6)) for _ in range(3))
        a = ftdo.derivative(FTDOState(z1, z2), v)
        b = ured.derivative(UREDState(z1, z2), v)
        np.testing.assert_allclose(a.z1, b.xi1, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(a.z2, b.xi2, rtol=1e-13, atol=1e-13)


def test_ftdo_table2_kappa4_term_is_a_pure_sign():
    f = FTDO()
    eps = jnp.array([-2.0, -1e-9, 0.0, 1e-9, 0.5, 3.0])
    z2d = f.derivative(FTDOState(eps, jnp.zeros(6)), jnp.zeros(6)).z2
    np.testing.assert_allclose(z2d, -10 * sig(eps, 2.0) - 10 * jnp.sign(eps), atol=0)


def test_ftdo_estimates_a_disturbance_in_fixed_time():
    """v' = d(t) (L134), phi = 0, so z2 must estimate d. From initial errors 1 m/s to
    1000 m/s the estimate settles to 0.05 within 2 s, and a hundredfold larger error
    (10 -> 1000) costs under 0.5 s more: bounded, not growing like a finite-time law's."""
    f, dist = FTDO(), UvmsDisturbance()
    e0 = jnp.array([1.0, 10.0, 100.0, 1000.0])[:, None] * jnp.ones(6)

    def field(t, s):
        v, z = s
        return (jnp.broadcast_to(dist(t), v.shape), f.derivative(z, v))

    v0 = jnp.zeros_like(e0)
    ts, (_, zs) = integrate(field, (v0, FTDOState(e0, v0)), 0.0, 1e-4, 30000)
    err = np.max(np.abs(np.asarray(zs.z2) - np.asarray(jax.vmap(dist)(ts))[:, None, :]), axis=2)
    times = [float(ts[np.where(err[:, i] > 0.05)[0][-1] + 1]) for i in range(4)]
    assert max(times) < 2.0 and times[3] - times[1] < 0.5, times


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(gamma2=0.4), r"FTDO.gamma2 must lie in \[1/2, 1\).*L66"),
        (dict(gamma2=1.0), r"FTDO.gamma2 must lie in \[1/2, 1\)"),
        (dict(gamma1=1.0), r"FTDO.gamma1 must be > 1.*L66"),
        (dict(kappa3=0.0), r"FTDO.kappa3 must be > 0"),
        (dict(kappa_cross=-1.0), r"FTDO.kappa_cross must be >= 0"),
    ],
)
def test_ftdo_refuses_bad_parameters(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        FTDO(**kwargs)


# ---------------------------------------------------------------------------- ISMC


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(mu1=1.0), r"mu1 must lie in \(0, 1\)"),
        (dict(mu1=0.0), r"mu1 must lie in \(0, 1\)"),
        (dict(mu2=1.0), r"mu2 must be > 1"),
        (dict(alpha2=0.7), r"alpha2 must equal 2 alpha1 / \(1 \+ alpha1\).*Lemma 2"),
        (dict(alpha1=1.0, alpha2=1.0), r"alpha1 must lie in \(0, 1\).*Lemma 2"),
        (dict(k2=-3.0), r"k2 must be > 0"),
        (dict(beta1=(2.0,) * 5 + (0.0,)), r"beta1 must be > 0"),
    ],
)
def test_ismc_refuses_bad_parameters(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        IsmcGains(**kwargs)


def test_ismc_accepts_other_lemma2_pairs():
    g = IsmcGains(alpha1=0.6, alpha2=2 * 0.6 / 1.6)
    assert g.alpha2 == pytest.approx(0.75)


@pytest.mark.parametrize("k", range(3))
def test_ismc_law_gives_the_designed_sliding_dynamics_and_phi(k):
    """With the exact model: s' = -k1 s - k2 sig^mu1 s - k3 sig^mu2 s - z2 + d, and the
    observer's phi equals F + G tau - eta_d'' computed from the plant itself."""
    x = jnp.concatenate([jnp.asarray(RNG.normal(0, 1, 6)), jnp.asarray(RNG.normal(0, 0.5, 6))])
    t = 0.7 * k
    y, ref = _y_ref(x, t)
    c = UvmsFtdoIsmc(model=P)
    z = c.init(t, y, ref)
    z = z._replace(
        integral=jnp.asarray(RNG.normal(0, 0.3, 6)),
        observer=FTDOState(jnp.asarray(RNG.normal(0, 0.3, 6)), jnp.asarray(RNG.normal(0, 1, 6))),
    )
    tau, s, rate = c.output_and_rate(t, z, y, ref)
    d = UvmsDisturbance()(t)
    plant = uvms.Uvms(P)
    nud = plant.dynamics(t, x, tau, d)[6:]
    terms = uvms.task_terms(P, x[:6], x[6:])
    eta_dd = terms.J @ nud + terms.Jdot_nu
    zd = rate(tau)
    sdot = eta_dd - ref.eta_ddot + zd.integral
    ss, z2 = s["s"], z.observer.z2
    want = -8 * ss - 3 * sig(ss, 0.8) - 3 * sig(ss, 1.2) - z2 + d
    np.testing.assert_allclose(sdot, want, atol=1e-10)
    phi = uvms.task_acceleration(terms, tau) - ref.eta_ddot
    want_z1 = FTDO().derivative(z.observer, y.eta_dot - ref.eta_dot, phi).z1
    np.testing.assert_allclose(zd.observer.z1, want_z1, atol=1e-10)
    # a saturated actuator: phi must use the applied input (G (u_applied - tau))
    ua = 0.5 * tau
    phi_a = uvms.task_acceleration(terms, ua) - ref.eta_ddot
    want_a = FTDO().derivative(z.observer, y.eta_dot - ref.eta_dot, phi_a).z1
    np.testing.assert_allclose(rate(ua).observer.z1, want_a, atol=1e-9)


def _error_oracle(e1_0, e2_0, dt, n):
    """The decoupled error system of notes Sec. 1.8 (exact model, d in task space)."""
    f, dist = FTDO(), UvmsDisturbance()

    def field(t, s):
        e1, e2, I, z1, z2 = s
        sv = e2 + I
        rI = 2 * sig(e1, 0.5) + 2 * sig(e2, 2 / 3)
        u = -rI - z2 - 8 * sv - 3 * sig(sv, 0.8) - 3 * sig(sv, 1.2)  # a - eta_d''
        ob = f.derivative(FTDOState(z1, z2), e2, u)
        return (e2, u + dist(t), rI, ob.z1, ob.z2)

    z = jnp.zeros(6)
    return integrate(field, (e1_0, e2_0, z, e2_0, z), 0.0, dt, n)


def _loop(controller, plant_params=P):
    return ClosedLoop(
        uvms.Uvms(plant_params),
        controller,
        REF,
        UvmsDisturbance(),
        IdealActuator(),
        uvms.task_error,
    )


def test_full_plant_ismc_reproduces_the_decoupled_error_system():
    """Notes Sec. 1.8: with the exact model the task error is independent of the plant.
    Run on a perturbed plant (model = plant) so nothing is tuned to the defaults, from
    IC1 (moving) and from e1(0) = 1 cm and 100 m in x: the two ends of the report's
    four-decade sweep, whose reduced one-channel loop must be what the full plant does.
    A fourth trial starts the FTDO 100 m/s^2 off in x (z2_0): its estimation time is the
    report's reduced observer sweep."""
    true = replace(P, m_vehicle=61.0, added_mass=(25.0, 22.0, 40.0, 11.0, 0.7, 0.1))
    r0 = REF.trajectory(0.0)
    eta_dot0 = jnp.array([0.3, -0.3, 0.2, 0.0, 0.0, 0.0])
    e0 = [IC1 - r0.eta, np.eye(6)[0] * 0.01, np.eye(6)[0] * 100.0, np.zeros(6)]
    ed0 = [eta_dot0 - r0.eta_dot] + [np.zeros(6)] * 3
    x0s = jnp.stack(
        [
            uvms.initial_state(true, r0.eta + e, r0.eta_dot + ed)
            for e, ed in zip(e0, ed0, strict=True)
        ]
    )
    cfg = SimConfig(t_final=15.0, dt=1e-3, output_dt=0.01)
    ctrl = UvmsFtdoIsmc(model=true, z2_0=(0.0,) * 6)
    loops = [_loop(ctrl, true)] * 3 + [_loop(replace(ctrl, z2_0=(-100.0,) + (0.0,) * 5), true)]
    out = simulate_batch(stack(loops), x0s, cfg)
    assert np.all(np.asarray(out.status) == 0)
    t = np.asarray(out.time)
    for j in range(3):
        ts, (e1, *_rest) = _error_oracle(jnp.asarray(e0[j]), jnp.asarray(ed0[j]), 1e-3, 15000)
        got = np.asarray(out.signals["e"][j])
        err = np.max(np.abs(got - np.asarray(e1)[::10]))
        assert err < 1e-4, (j, err)  # at 100 m: 1e-6 of the initial error
        assert np.max(np.abs(got[0])) >= 0.01 and np.max(np.abs(got[-1])) < 1e-3  # converged
    z2_err = np.abs(np.asarray(out.signals["z2"]) - np.asarray(out.signals["d"]))
    assert np.max(z2_err[0, 100:]) < 0.05  # the FTDO estimates d within the first second
    # the report's reduced sweeps (observer converged; observer alone) are what it does
    settle = t[np.where(np.abs(np.asarray(out.signals["e"][2, :, 0])) > 1e-3)[0][-1] + 1]
    g = ctrl.gains
    values = {f"ftdo-ismc.{k}": np.atleast_1d(getattr(g, k)) for k in vars(g)}
    values.update({f"ftdo-ismc.{k}": getattr(g, k) for k in ("alpha1", "alpha2", "mu1", "mu2")})
    reduced = rep.sliding_sweep(values, (100.0,), band=1e-3, t_final=15.0)[0]
    assert abs(settle - reduced) <= 0.02 * reduced, (settle, reduced)
    o = ctrl.observer
    values.update({f"ftdo-ismc.{k}": np.full(6, getattr(o, k)) for k in
                   ("kappa1", "kappa2", "kappa3", "kappa4", "kappa_cross")})  # fmt: skip
    values.update({"ftdo-ismc.gamma1": o.gamma1, "ftdo-ismc.gamma2": o.gamma2})
    t_obs = t[np.where(z2_err[3, :, 0] > rep.OBS_BAND)[0][-1] + 1]
    want = rep.observer_sweep(values, (100.0,), dt=1e-3)[0]
    assert t_obs > 1.0 and abs(t_obs - want) <= 0.011, (t_obs, want)


# ------------------------------------------------------------------------ baselines


def test_fairness_rule_equal_nominal_convergence_times():
    """The stated rule: from e1(0) = 1, e2(0) = 0, d = 0, every law's nominal per-axis error
    reaches 1 cm at the same time (to 2 %) as FTDO-ISMC's under Table 2."""
    dt, n = 1e-3, 8000
    g = TSMGains(p=5, q=3, beta=NTSMC_BETA, K=(SWITCH_GAIN,))
    sat = lambda v: jnp.clip(v / BOUNDARY_LAYER, -1, 1)  # noqa: E731

    def ismc(t, s):
        e1, e2, I = s
        sv = e2 + I
        rI = 2 * sig(e1, 0.5) + 2 * sig(e2, 2 / 3)
        return (e2, -rI - 8 * sv - 3 * sig(sv, 0.8) - 3 * sig(sv, 1.2), rI)

    def ntsmc(t, s):
        e, ed = s
        sv = tsm_surface(g, e, ed)
        return (ed, -g.beta * 0.6 * sig(ed, 2 - 5 / 3) - SWITCH_GAIN * sat(sv))

    def bsmc(t, s):
        e, ed = s
        sv = ed + BSMC_C1 * e
        return (ed, -BSMC_C1 * ed - e - BSMC_C2 * sv - SWITCH_GAIN * sat(sv))

    one, zero = jnp.ones(1), jnp.zeros(1)
    times = []
    for f, s0 in ((ismc, (one, zero, zero)), (ntsmc, (one, zero)), (bsmc, (one, zero))):
        ts, s = integrate(f, s0, 0.0, dt, n)
        bad = np.where(np.abs(np.asarray(s[0][:, 0])) > 0.01)[0]
        times.append(float(ts[bad[-1] + 1]))
    assert times[0] == pytest.approx(3.05, abs=0.01)
    assert max(times) - min(times) < 0.02 * times[0], times


@pytest.mark.parametrize("switching", ["sat", "sign"])
@pytest.mark.parametrize("k", range(2))
def test_baselines_give_their_designed_error_dynamics(switching, k):
    x = jnp.concatenate([jnp.asarray(RNG.normal(0, 1, 6)), jnp.asarray(RNG.normal(0, 0.5, 6))])
    t = 1.1 * k
    y, ref = _y_ref(x, t)
    e1, e2 = y.eta - ref.eta, y.eta_dot - ref.eta_dot
    sw = (lambda v: jnp.clip(v / 0.05, -1, 1)) if switching == "sat" else jnp.sign
    terms = uvms.task_terms(P, x[:6], x[6:])
    # NTSMC
    c = UvmsNTSMC(model=P, switching=switching)
    tau, s = c.output(t, (), y, ref)
    sv = e1 + sig(e2, 5 / 3) / NTSMC_BETA
    np.testing.assert_allclose(s["s"], sv, atol=1e-14)
    want = -NTSMC_BETA * 0.6 * sig(e2, 1 / 3) - SWITCH_GAIN * sw(sv)
    np.testing.assert_allclose(uvms.task_acceleration(terms, tau) - ref.eta_ddot, want, atol=1e-10)
    # BSMC
    c = UvmsBSMC(model=P, switching=switching)
    tau, s = c.output(t, (), y, ref)
    sv = e2 + BSMC_C1 * e1
    np.testing.assert_allclose(s["s"], sv, atol=1e-14)
    want = -BSMC_C1 * e2 - e1 - BSMC_C2 * sv - SWITCH_GAIN * sw(sv)
    np.testing.assert_allclose(uvms.task_acceleration(terms, tau) - ref.eta_ddot, want, atol=1e-10)


def test_baselines_refuse_bad_keys():
    with pytest.raises(ParameterError, match="switching must be one of"):
        UvmsNTSMC(switching="tanh")
    with pytest.raises(ParameterError, match="boundary_layer must be > 0"):
        UvmsBSMC(boundary_layer=0.0)
    with pytest.raises(ParameterError, match="K must have 6 components"):
        UvmsNTSMC(gains=TSMGains(beta=1.0, K=(2.5, 2.5)))
    with pytest.raises(ParameterError, match="c1 must be > 0"):
        BSMCGains(c1=0.0)


def test_bsmc_boundary_layer_keeps_a_small_steady_error_under_d():
    """The full plant under BSMC (sat) tracks with a bounded residual of the order of
    Phi-scaled d/(K/Phi + c2) (a boundary layer cannot reject d exactly)."""
    x0 = uvms.initial_state(P, jnp.asarray(IC1), jnp.zeros(6))
    cfg = SimConfig(t_final=6.0, dt=1e-3, output_dt=0.05, mode="sampled", control_dt=1e-3)
    out = simulate(_loop(UvmsBSMC(model=P)), x0, cfg)
    e = np.abs(np.asarray(out.signals["e"]))
    assert int(out.status) == 0 and e[-40:].max() < 0.05 and e[-40:, 0].max() > 1e-4
    assert math.isfinite(float(np.abs(np.asarray(out.signals["tau"])).max()))
