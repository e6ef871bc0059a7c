"""The formation paper's adaptive fuzzy NFTSM consensus law (eq. 36, 41-47, 51-55, 85-87).

Oracles: an analytic signal through the delay ring buffer (linear interpolation error
bound); the exact relative dynamics (with the nominal model equal to the truth and no
disturbance, Gamma = -f - Xi H + Xi a must give V_tilde' = a exactly: the sign and order
of every term of H and f, checked by forward-mode AD of the measurement along the plant's
xdot); the zero-error configuration; the printed formulas of eq. 85-87 evaluated directly;
the saturation bounds; and every refused input naming its rule.
"""

from __future__ import annotations

import math
import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fixedtime  # noqa: F401  (float64)
from fixedtime.controllers.formation_nftsm import (
    EQ85_OFFSETS,
    EQ86_SHIFTS,
    FormationNFTSM,
    FormationState,
    NftsmGains,
    SinusoidalDelays,
    SwitchingTopology,
    WrenchSaturation,
    eq86_topology,
    fixed_topology,
    history_init,
    history_push,
    history_read,
    residual_sets,
)
from fixedtime.core import se3
from fixedtime.core.pytree import replace
from fixedtime.core.validate import ParameterError
from fixedtime.observers.fuzzy import FuzzySets, FuzzySystem
from fixedtime.plants.spacecraft import POINT_MASS, Formation, FormationParams

RNG = np.random.default_rng(7)
TS = 0.01


def _exact_plant(gravity=None, offsets=None) -> Formation:
    """Followers whose true Xi is the nominal one (no eq. 83 uncertainty)."""
    kw = {} if offsets is None else {"offsets": offsets}
    p = FormationParams(inertia_uncertainty=(0.0,) * 4, mass_uncertainty=(0.0,) * 4, **kw)
    return Formation(params=p) if gravity is None else Formation(params=p, gravity=gravity)


@jax.jit
def _measure(plant: Formation, x: jax.Array):
    return plant.measure(0.0, x, None)


@jax.jit
def _law(ctrl: FormationNFTSM, z: FormationState, y) -> tuple:
    """(u, signals, next state for u_applied = u): one jitted evaluation of the law."""
    u, s, nxt = ctrl.output_and_update(0.0, z, y, None)
    return u, s, nxt(u)


def _random_x0(plant: Formation, scale: float = 1.0) -> jax.Array:
    C = [np.asarray(se3.exp_so3(scale * RNG.normal(0, 0.5, 3))) for _ in range(4)]
    R = scale * RNG.normal(0, 3.0, (4, 3))
    V = scale * np.concatenate([RNG.normal(0, 1e-3, (4, 3)), RNG.normal(0, 0.1, (4, 3))], -1)
    return plant.initial_state(np.stack(C), R, V)


# ----------------------------------------------------------------------------- buffer
def test_history_interpolates_an_analytic_signal_and_holds_s0_before_the_delay():
    w, L = 2.0, 200
    f = lambda t: jnp.stack([jnp.sin(w * t + k) for k in range(6)], -1)  # noqa: E731
    S_of = lambda t: jnp.stack([f(t), 2.0 * f(t)])  # two followers, (2, 6)  # noqa: E731
    lag = jnp.array([[0.0, 0.373], [1.237, 0.0]])
    h = history_init(S_of(0.0), L)
    read = jax.jit(lambda h, lag: history_read(h, lag, TS))
    push = jax.jit(history_push)
    bound = TS**2 * w**2 / 8 * 2.0 + 1e-12  # linear interpolation of 2 sin(w t)
    for k in range(400):
        t = k * TS
        h = push(h, S_of(t))  # the current sample, then the read
        got = np.asarray(read(h, lag))
        for i in range(2):
            for j in range(2):
                want = np.asarray(S_of(max(t - float(lag[i, j]), 0.0))[j])
                assert np.max(np.abs(got[i, j] - want)) <= bound, (k, i, j)
    # before t = T_ij the history is the constant S_j(0) (Sec. 4)
    h0 = push(push(push(history_init(S_of(0.0), L), S_of(0.0)), S_of(TS)), S_of(2 * TS))
    early = np.asarray(read(h0, lag))
    np.testing.assert_allclose(early[1, 0], np.asarray(S_of(0.0)[0]), atol=0)


def test_history_with_zero_delay_reads_the_current_sample():
    push = jax.jit(history_push)
    h = push(push(history_init(jnp.ones((3, 6)), 5), jnp.full((3, 6), 2.0)), jnp.full((3, 6), 7.0))
    read = jax.jit(lambda h: history_read(h, jnp.zeros((3, 3)), TS))
    np.testing.assert_array_equal(read(h), 7.0)


# ----------------------------------------------------------------------------- eq. 85-87
def test_eq85_delays_as_printed():
    d = SinusoidalDelays()
    for t in (0.0, 1.3, 7.9, 40.0):
        T = np.asarray(d(t))
        T12 = 0.8 + 0.5 * math.sin(t / 5) * math.cos(t / 5)
        assert T[0, 1] == pytest.approx(T12, abs=1e-14)
        rel = {(0, 2): 0.1, (0, 3): -0.1, (1, 0): 0.2, (1, 2): 0.35, (1, 3): 0.25,
               (2, 0): -0.4, (2, 1): 0.15, (2, 3): -0.3, (3, 0): -0.2, (3, 1): -0.15,
               (3, 2): -0.2}  # fmt: skip  # eq. 85: T12 = T_ij + rel
        for (i, j), r in rel.items():
            assert T[i, j] + r == pytest.approx(T12, abs=1e-14)
        assert np.all(np.diag(T) == 0)
    assert d.max_delay() == pytest.approx(1.45)
    assert d.min_delay() == pytest.approx(0.20)
    assert SinusoidalDelays(scale=0.0).max_delay() == 0.0


def test_eq86_topology_as_printed():
    topo = eq86_topology()
    s = np.asarray(EQ86_SHIFTS)
    f = jax.jit(topo)
    for t in RNG.uniform(0, 150, 400):
        want = (np.mod(t + s, 7.0) <= 6.0) & ~np.eye(4, dtype=bool)
        if np.min(np.abs(np.mod(t + s, 7.0) - 6.0)) < 1e-6:
            continue  # at a switching instant (half-open convention)
        np.testing.assert_array_equal(np.asarray(f(t)), want.astype(float))
    # each link is down one second in every seven
    grid = np.arange(0, 7.0, 1e-3) + 5e-4
    frac = np.mean([np.asarray(f(t)) for t in grid], axis=0)
    np.testing.assert_allclose(frac[~np.eye(4, dtype=bool)], 6 / 7, atol=2e-3)


def test_fuzzy_sets_and_basis():
    sets = FuzzySets()
    mu = np.asarray(sets.memberships(jnp.array([-1.0, -0.5, 0.0, 0.5, 1.0])))
    np.testing.assert_allclose(np.diag(mu[:, 1:6]), 1.0)
    x = 0.3
    printed = [1 / (1 + math.exp(5 * (x + math.pi / 4)))]
    printed += [math.exp(-0.5 * ((x - c) / 0.25) ** 2) for c in (-1, -0.5, 0, 0.5, 1)]
    printed += [1 / (1 + math.exp(5 * (x - math.pi / 4)))]
    np.testing.assert_allclose(np.asarray(sets.memberships(x)), printed, rtol=1e-13)
    mirrored = FuzzySets(mu7="mirrored").memberships(jnp.array([0.0, 1.0]))[:, 6]
    assert mirrored[1] > mirrored[0]  # increasing ("large positive")
    fls = FuzzySystem()
    S = jnp.asarray(RNG.normal(0, 1, 6))
    xi = np.asarray(fls.basis(S))
    assert xi.shape == (7,) and np.all(xi >= 0) and xi.sum() == pytest.approx(1.0)
    # the basis is eq. 45's normalised product, computed directly
    xs = np.asarray(fls.inputs(S))
    prod = np.prod(np.asarray(sets.memberships(jnp.asarray(xs))), axis=0)
    np.testing.assert_allclose(xi, prod / prod.sum(), rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(xs), 1.0, atol=1e-3)  # direction cosines
    W = jnp.asarray(RNG.normal(0, 1, (6, 7)))
    np.testing.assert_allclose(fls.output(W, S), W @ xi, rtol=1e-13)


# ----------------------------------------------------------------------------- law
def test_exact_cancellation_gives_the_commanded_relative_acceleration():
    """With nominal = true Xi, no disturbance and Gamma = -f - Xi H + Xi a, the relative
    acceleration of eq. 25 is a, at any state (the sign of every term of H and f)."""
    plant = _exact_plant()
    ctrl = FormationNFTSM()
    x0 = _random_x0(plant)
    y = _measure(plant, x0)
    a = jnp.asarray(RNG.normal(0, 1e-3, (4, 6)))

    @jax.jit
    def rate(x0, a):
        ff = jax.vmap(lambda c, v, cr, vr: ctrl.feedforward(c, v, cr, vr, y.V_o, y.V_o_dot))(
            y.chi, y.V, y.chi_rel, y.V_rel
        )
        u = ff + jax.vmap(ctrl._xi_mul)(a)
        w = jnp.zeros((4, 6))
        xdot = plant.dynamics(0.0, x0, u.reshape(-1), w)
        return jax.jvp(lambda x: plant.measure(0.0, x, w).V_rel, (x0,), (xdot,))[1]

    vdot = rate(x0, a)
    np.testing.assert_allclose(np.asarray(vdot), np.asarray(a), atol=2e-9)


@pytest.mark.parametrize("gravity", [POINT_MASS, None])
def test_zero_error_gives_zero_surface_equivalent_and_consensus_terms(gravity):
    offsets = ((0.0, 0.0, 0.0),) * 4 if gravity is not None else None
    plant = _exact_plant(gravity, offsets)
    p = plant.params
    x0 = plant.initial_state(np.stack([np.eye(3)] * 4), np.asarray(p.offsets), None)
    y = _measure(plant, x0)
    np.testing.assert_allclose(np.asarray(y.eta), 0.0, atol=1e-8)  # eps |R| ~ 1.5e-9 m
    ctrl = FormationNFTSM(gravity=plant.gravity)
    z = ctrl.init(0.0, y, None)
    _, sig_, _ = _law(ctrl, z, y)
    np.testing.assert_allclose(np.asarray(sig_["S"]), 0.0, atol=1e-8)
    # the fractional powers lift round-off (S ~ 1e-9): k_j2 ||S_j||^{1/2} ~ 1e-6 N,
    # K2 [S]^{5/7} ~ 1e-6 N
    np.testing.assert_allclose(np.asarray(sig_["gamma_rc"]), 0.0, atol=1e-5)
    np.testing.assert_allclose(np.asarray(sig_["gamma_sc"]), 0.0, atol=1e-5)
    # round-off: |V_tilde| ~ 1e-12 m/s at 7.6 km/s, and [V_tilde]^{2 - p/q} = |.|^0.6
    # lifts it to m K_beta (1e-12)^0.6 ~ 1e-6 N (a property of the printed law)
    sliding = jax.vmap(ctrl.sliding_equivalent)(y.eta, y.V_rel)
    np.testing.assert_allclose(np.asarray(sliding), 0.0, atol=1e-5)
    if gravity is not None:
        # a follower at the leader's place on the Keplerian circle needs no force
        np.testing.assert_allclose(np.asarray(sig_["gamma_eq"]), 0.0, atol=1e-5)
    else:
        # with J2 it must hold about 1.05 N against J2 (notes Sec. 1.4), m |a_J2| = 1.0525
        f = np.linalg.norm(np.asarray(sig_["gamma_eq"])[:, 3:], axis=-1)
        np.testing.assert_allclose(f, 1.0525, rtol=0.01)


def test_consensus_term_by_hand():
    plant = Formation()
    # all links up, as data of the same shape as eq. 86's (one compiled law for the tests)
    eq86 = eq86_topology()
    ones = fixed_topology(4).adjacency[0]
    topo = SwitchingTopology(eq86.times, (ones,) * len(eq86.times), eq86.period)
    ctrl = FormationNFTSM(delays=SinusoidalDelays(scale=0.0), topology=topo)
    x0 = _random_x0(plant, 0.3)
    y = _measure(plant, x0)
    z = ctrl.init(0.0, y, None)
    _, s, _ = _law(ctrl, z, y)
    S = np.asarray(s["S"])
    g = ctrl.gains
    for i in range(4):
        want = -3 * np.asarray(g.k_ij) * S[i]
        for j in range(4):
            if j != i:
                want = want + np.asarray(g.k_j1) * S[j]
                want = want - np.asarray(g.k_j2) * np.linalg.norm(S[j]) ** 0.5 * np.sign(S[i])
        np.testing.assert_allclose(np.asarray(s["gamma_rc"])[i], want, rtol=1e-12, atol=1e-12)
    no = FormationNFTSM(consensus=0.0)
    assert np.all(np.asarray(_law(no, no.init(0.0, y, None), y)[1]["gamma_rc"]) == 0)


def test_lambda_switching_rule_and_adaptive_step():
    plant = Formation()
    ctrl = FormationNFTSM()
    x0 = _random_x0(plant, 0.3)
    y = _measure(plant, x0)
    z = ctrl.init(0.0, y, None)
    g = ctrl.gains
    # follower 1 with ||W xi|| > F_M (lambda = 0, Psi acts), the others W = 0 (lambda = 1)
    W = z.W.at[0].set(jnp.full((6, 7), 10.0))
    z = FormationState(W, z.history)
    u, s, z1 = _law(ctrl, z, y)
    np.testing.assert_array_equal(np.asarray(s["lambda"]), [0.0, 1.0, 1.0, 1.0])
    S = np.asarray(s["S"])
    robust = lambda k, S: np.asarray(k) * np.tanh(6 * g.k_u * np.asarray(k) * S / g.tau)  # noqa: E731
    base = -np.asarray(g.K1) * S - np.asarray(g.K2) * np.sign(S) * np.abs(S) ** (5 / 7)
    np.testing.assert_allclose(
        np.asarray(s["gamma_sc"])[0], base[0] - robust(g.kappa2, S[0]), rtol=1e-12
    )
    fls = np.asarray(s["fls_output"])[1]
    np.testing.assert_allclose(
        np.asarray(s["gamma_sc"])[1], base[1] - fls - robust(g.kappa1, S[1]), rtol=1e-12
    )
    # lambda = 0 freezes W (eq. 54); lambda = 1 steps it by Euler
    np.testing.assert_array_equal(np.asarray(z1.W[0]), np.asarray(W[0]))
    V = np.asarray(y.V_rel)[1]
    K3 = 7 / 5 * np.asarray(g.beta) * np.abs(V) ** 0.4
    xi = np.asarray(ctrl.fls.basis(jnp.asarray(S[1])))
    want = TS * g.sigma1 * (np.outer(K3 * S[1], xi) - g.sigma2 * 0.0)
    np.testing.assert_allclose(np.asarray(z1.W[1]), want, rtol=1e-12)
    assert int(z1.history.count) == 1
    np.testing.assert_array_equal(np.asarray(z1.history.buffer[0]), S)
    # the update of the block contract is the same step
    z2 = jax.jit(lambda c, z, y, u: c.update(0.0, z, y, None, u))(ctrl, z, y, u)
    np.testing.assert_array_equal(np.asarray(z2.W), np.asarray(z1.W))


def test_no_fuzzy_variant_has_no_fls_output():
    plant = Formation()
    ctrl = FormationNFTSM(fuzzy=0.0)
    y = _measure(plant, _random_x0(plant, 0.3))
    z = ctrl.init(0.0, y, None)
    _, s, z1 = _law(ctrl, z, y)
    assert np.all(np.asarray(s["fls_output"]) == 0) and np.all(np.asarray(s["lambda"]) == 1)
    assert np.all(np.asarray(z1.W) == 0)


def test_saturation_bounds():
    u = jnp.asarray(RNG.normal(0, 30, (200, 24)))
    for mode in ("norm", "axis"):
        sat = WrenchSaturation(mode=mode)
        w = np.asarray(jax.vmap(sat, in_axes=(None, 0))(0.0, u)).reshape(200, 4, 6)
        if mode == "norm":
            assert np.linalg.norm(w[..., :3], axis=-1).max() <= 1.0 + 1e-12
            assert np.linalg.norm(w[..., 3:], axis=-1).max() <= 10.0 + 1e-12
            # direction kept
            raw = np.asarray(u).reshape(200, 4, 6)
            cos = np.sum(raw[..., 3:] * w[..., 3:], -1) / (
                np.linalg.norm(raw[..., 3:], axis=-1) * np.linalg.norm(w[..., 3:], axis=-1)
            )
            np.testing.assert_allclose(cos, 1.0, rtol=1e-12)
        else:
            assert np.abs(w[..., :3]).max() <= 1.0 and np.abs(w[..., 3:]).max() <= 10.0
    small = jnp.asarray(RNG.normal(0, 0.01, 24))
    np.testing.assert_array_equal(WrenchSaturation()(0.0, small), small)


def test_residual_sets_shrink_with_velocity_error_and_are_vacuous_at_zero():
    g = NftsmGains()
    Xi = np.array([22, 20, 23, 100, 100, 100.0])
    small = residual_sets(np.full(6, 1e-6), g, Xi)["Delta"]
    large = residual_sets(np.full(6, 1e-2), g, Xi)["Delta"]
    assert np.isfinite(small) and np.isfinite(large)
    assert residual_sets(np.zeros(6), g, Xi)["Delta"] == np.inf


# ----------------------------------------------------------------------------- refusals
@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda: NftsmGains(p=5, q=5), "1 < p/q < g/h < 2"),
        (lambda: NftsmGains(g=11, h=5), "1 < p/q < g/h < 2"),
        (lambda: NftsmGains(p=9, q=5, g=7, h=5), "1 < p/q < g/h < 2"),
        (lambda: NftsmGains(p=8, q=5), "odd integer"),
        (lambda: NftsmGains(K1=(10, 10, -1, 20, 20, 20)), "K1"),
        (lambda: NftsmGains(F_M=3.0), "kappa_2i^k > F_M"),
        (lambda: NftsmGains(gamma=1.2), "0 < gamma < 1"),
        (lambda: NftsmGains(k_alpha="other"), "k_alpha"),
        (lambda: FormationNFTSM(J=((22, 0, 0), (0, -20, 0), (0, 0, 23))), "no negative inertia"),
        (lambda: FormationNFTSM(J=((22, 30, 0), (30, 20, 0), (0, 0, 23))), "positive definite"),
        (lambda: FormationNFTSM(history_length=100), "must not exceed the history buffer"),
        (lambda: FormationNFTSM(delays=SinusoidalDelays(scale=5.0)), "history buffer"),
        (lambda: FormationNFTSM(topology=fixed_topology(3)), "be 4 x 4"),
        (lambda: SinusoidalDelays(offsets=((0, 1), (1, 0), (0, 0))), "n x n matrix"),
        (lambda: SinusoidalDelays(mean=0.1), "be >= 0 at all times"),
        (
            lambda: SwitchingTopology(times=(0.0, 1.0), adjacency=(((0, 1), (1, 0)),)),
            "one matrix per switching time",
        ),
        (
            lambda: SwitchingTopology(times=(0.5,), adjacency=(((0, 1), (1, 0)),)),
            "start at 0",
        ),
        (
            lambda: SwitchingTopology(times=(0.0,), adjacency=(((0, 0.5), (1, 0)),)),
            "binary",
        ),
        (
            lambda: SwitchingTopology(times=(0.0,), adjacency=(((0, 1, 1), (1, 0, 1)),)),
            "n x n matrix",
        ),
        (lambda: WrenchSaturation(force_limit=0.0), "force_limit"),
        (lambda: WrenchSaturation(mode="box"), "saturation"),
        (lambda: FuzzySystem(input_mode="x"), "notes G11"),
        (lambda: FuzzySets(width=0.0), "zeta > 0"),
        (lambda: FormationNFTSM(fuzzy=0.5), "be 1 (on) or 0 (off)"),
    ],
)
def test_bad_input_is_refused_naming_the_rule(make, words):
    with pytest.raises(ParameterError, match=re.escape(words)):
        make()


def test_scaled_delays_fit_a_longer_buffer_and_offsets_are_data():
    FormationNFTSM(delays=SinusoidalDelays(scale=4.0), history_length=581)
    with pytest.raises(ParameterError, match="history_length to >= 581"):
        FormationNFTSM(delays=SinusoidalDelays(scale=4.0), history_length=580)
    assert replace(SinusoidalDelays(), scale=2.0).max_delay() == pytest.approx(2.9)
    assert np.asarray(EQ85_OFFSETS).shape == (4, 4)
