"""core/se3.py: SE(3) in the formation paper's angular-first order, held against jaxlie,
Pinocchio (linear-first), scipy's matrix exponential, automatic differentiation, finite
differences and the power series of the right Jacobian."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import expm

import fixedtime  # noqa: F401  (float64)
from fixedtime.core import se3

# jitted once: eager dispatch of these small functions dominates the test time otherwise
se3_exp = jax.jit(se3.exp)
se3_log = jax.jit(se3.log)
se3_G = jax.jit(se3.G)
se3_G_inv = jax.jit(se3.G_inv)
se3_Ad = jax.jit(se3.Ad)
se3_Ad_inv = jax.jit(se3.Ad_inv)
se3_ad = jax.jit(se3.ad)
se3_S = jax.jit(se3.S_matrix)
se3_S_inv = jax.jit(se3.S_inv)
se3_T = jax.jit(se3.T_matrix)
se3_hat = jax.jit(se3.hat)

ANGLES = (1e-12, 1e-9, 1e-6, 1e-4, 1e-2, 0.3, 0.5 - 1e-9, 0.5, 1.0, 2.0, 3.0, math.pi - 1e-6)


def _eta(theta: float, rng: np.random.Generator, scale: float = 3.0) -> np.ndarray:
    axis = rng.normal(size=3)
    return np.concatenate([theta * axis / np.linalg.norm(axis), scale * rng.normal(size=3)])


def _random_etas(n: int, seed: int, theta_max: float = math.pi - 1e-3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.stack([_eta(rng.uniform(0.0, theta_max), rng) for _ in range(n)])


def _jr_series(eta: np.ndarray, terms: int = 60) -> np.ndarray:
    """J_r(eta) = sum_k (-ad_eta)^k / (k + 1)! (the right Jacobian as a power series of the
    paper's ad, eq. 12): independent of every closed form."""
    ad = np.asarray(se3_ad(eta))
    out, term = np.zeros((6, 6)), np.eye(6)
    for k in range(terms):
        out += term / math.factorial(k + 1)
        term = term @ (-ad)
    return out


# ----------------------------------------------------------------------------- orderings


def test_order_conversions_are_inverse_swaps() -> None:
    V = np.arange(1.0, 7.0)
    np.testing.assert_array_equal(se3.to_jaxlie(V), [4, 5, 6, 1, 2, 3])
    np.testing.assert_array_equal(se3.from_jaxlie(se3.to_jaxlie(V)), V)
    M = np.random.default_rng(0).normal(size=(6, 6))
    np.testing.assert_array_equal(se3.reorder(se3.reorder(M)), M)
    np.testing.assert_allclose(se3.reorder(M) @ se3.to_jaxlie(V), se3.to_jaxlie(M @ V), atol=1e-14)


def test_hat_vee_and_operators_of_eq_4_11_12_22() -> None:
    rng = np.random.default_rng(1)
    for _ in range(6):
        V, W = rng.normal(size=6), rng.normal(size=6)
        np.testing.assert_array_equal(se3.vee(se3_hat(V)), V)
        np.testing.assert_allclose(se3.hat3(V[:3]) @ W[:3], np.cross(V[:3], W[:3]), atol=1e-15)
        # ad_V W = [V^, W^]^v (eq. 12 is the Lie bracket in angular-first order)
        bracket = se3_hat(V) @ se3_hat(W) - se3_hat(W) @ se3_hat(V)
        np.testing.assert_allclose(se3_ad(V) @ W, se3.vee(bracket), atol=1e-14)
        # Ad_chi V = (chi V^ chi^-1)^v (eq. 22) and Ad of the inverse
        X = np.asarray(se3_exp(_eta(rng.uniform(0, 3), rng)))
        np.testing.assert_allclose(
            se3_Ad(X) @ V, se3.vee(X @ se3_hat(V) @ np.linalg.inv(X)), atol=1e-12
        )
        np.testing.assert_allclose(se3_Ad_inv(X), np.linalg.inv(se3_Ad(X)), atol=1e-12)
        np.testing.assert_allclose(se3_Ad_inv(X), se3_Ad(se3.inverse(X)), atol=1e-12)
        np.testing.assert_allclose(se3.inverse(X), np.linalg.inv(X), atol=1e-12)
        # the paper's block forms, written out
        C, R = X[:3, :3], X[:3, 3]
        np.testing.assert_allclose(
            se3_Ad(X), np.block([[C, np.zeros((3, 3))], [se3.hat3(R) @ C, C]]), atol=1e-14
        )
        np.testing.assert_allclose(
            se3.reorder(se3_Ad(X)), jaxlie.SE3.from_matrix(X).adjoint(), atol=1e-14
        )
    # ad*_V Xi V = [-omega x J omega; -m omega x v] (eq. 5 in the form of eq. 10)
    J = np.array([[22.0, 0.3, -0.1], [0.3, 20.0, 0.2], [-0.1, 0.2, 23.0]])
    Xi = np.block([[J, np.zeros((3, 3))], [np.zeros((3, 3)), 100.0 * np.eye(3)]])
    V = rng.normal(size=6)
    w, v = V[:3], V[3:]
    np.testing.assert_allclose(
        se3.coad(V) @ Xi @ V,
        np.concatenate([-np.cross(w, J @ w), -100.0 * np.cross(w, v)]),
        atol=1e-12,
    )
    np.testing.assert_array_equal(se3.coad(V), np.asarray(se3_ad(V)).T)


# ----------------------------------------------------------------------------- exp / log


@pytest.mark.parametrize("theta", ANGLES)
def test_exp_equals_the_matrix_exponential_at_every_angle(theta: float) -> None:
    rng = np.random.default_rng(2)
    for _ in range(5):
        eta = _eta(theta, rng)
        np.testing.assert_allclose(se3_exp(eta), expm(np.asarray(se3_hat(eta))), atol=2e-14)


def test_jaxlie_se3_exp_small_angle_branch_is_why_we_use_our_S() -> None:
    """jaxlie's SE3.exp below theta ~ 1.5e-8 takes S = exp(Phi^x): its translation is off
    by ~theta |phi| / 2. Ours matches expm there; the rotation is jaxlie's in both."""
    eta = np.array([1e-9, 0.0, 0.0, 0.0, 4.0, 0.0])
    ours = np.asarray(se3_exp(eta))
    ref = expm(np.asarray(se3_hat(eta)))
    np.testing.assert_allclose(ours, ref, atol=1e-15)
    np.testing.assert_allclose(ours[:3, :3], jaxlie.SO3.exp(eta[:3]).as_matrix(), atol=0)
    jl = np.asarray(jaxlie.SE3.exp(se3.to_jaxlie(eta)).as_matrix())
    assert np.abs(jl - ref).max() < 1e-8  # the discrepancy is at most theta |phi| / 2


def test_exp_log_round_trips_over_random_configurations() -> None:
    etas = _random_etas(500, seed=3)
    back = jax.jit(jax.vmap(lambda e: se3.log(se3.exp(e))))(jnp.asarray(etas))
    np.testing.assert_allclose(back, etas, rtol=0, atol=2e-12)
    # and chi -> log -> exp over uniformly random configurations (jaxlie's sampler)
    keys = jax.random.split(jax.random.PRNGKey(0), 500)
    Xs = jax.vmap(lambda k: jaxlie.SE3.sample_uniform(k).as_matrix())(keys)
    Xs = Xs.at[:, :3, 3].multiply(10.0)
    again = jax.jit(jax.vmap(lambda X: se3.exp(se3.log(X))))(Xs)
    np.testing.assert_allclose(again, Xs, rtol=0, atol=5e-12)


@pytest.mark.parametrize("gap", [1e-2, 1e-4, 1e-6, 1e-8, 0.0])
def test_log_near_theta_pi(gap: float) -> None:
    """theta = pi - gap: log returns the angle to round-off; at theta = pi exactly the axis
    sign is ambiguous, exp(log chi) = chi still holds."""
    rng = np.random.default_rng(4)
    for _ in range(10):
        eta = _eta(math.pi - gap, rng)
        X = np.asarray(se3_exp(eta))
        back = np.asarray(se3_log(X))
        np.testing.assert_allclose(se3_exp(back), X, atol=5e-12)
        assert float(np.linalg.norm(back[:3])) == pytest.approx(math.pi - gap, abs=1e-8)
        if gap >= 1e-6:
            np.testing.assert_allclose(back, eta, atol=1e-7 if gap < 1e-3 else 1e-10)


def test_log_equals_eq_19_20_printed_formulas_away_from_0_and_pi() -> None:
    """Eq. 19: Phi^x = theta/(2 sin theta) (C1 - C1^T), theta = arccos((tr C1 - 1)/2);
    eq. 20: phi = S(Phi)^-1 R1 with S = I + (1 - cos)/t^2 Phi^x + (t - sin)/t^3 Phi^x^2."""
    for eta in _random_etas(100, seed=5, theta_max=3.0):
        if np.linalg.norm(eta[:3]) < 0.05:
            continue
        X = np.asarray(se3_exp(eta))
        C1, R1 = X[:3, :3], X[:3, 3]
        th = math.acos(0.5 * (np.trace(C1) - 1))
        K = th / (2 * math.sin(th)) * (C1 - C1.T)
        Phi = np.array([K[2, 1], K[0, 2], K[1, 0]])
        S = np.eye(3) + (1 - math.cos(th)) / th**2 * K + (th - math.sin(th)) / th**3 * K @ K
        np.testing.assert_allclose(se3_log(X), np.concatenate([Phi, np.linalg.solve(S, R1)]),
                                   atol=1e-9)  # fmt: skip
        np.testing.assert_allclose(se3_S(Phi), S, atol=1e-12)


@pytest.mark.parametrize("theta", [1e-6, 1e-2, 0.5, 1.5, 3.0, math.pi - 1e-4])
def test_exp_and_log_agree_with_pinocchio(theta: float) -> None:
    """pin.exp6 / pin.log6 take and give Motion(linear, angular): reordered here."""
    rng = np.random.default_rng(6)
    for _ in range(5):
        eta = _eta(theta, rng)
        M = pin.exp6(pin.Motion(eta[3:], eta[:3]))
        np.testing.assert_allclose(se3_exp(eta), M.homogeneous, atol=1e-13)
        log_p = pin.log6(M)
        np.testing.assert_allclose(
            se3_log(M.homogeneous), np.concatenate([log_p.angular, log_p.linear]), atol=1e-9
        )


# ----------------------------------------------------------------------------- G (eq. 24)


def test_G_against_central_finite_differences_of_log() -> None:
    """eta(t) = log(chi1 exp(t V^)) has eta_dot(0) = G(eta) V (eq. 23 with chi1_dot = chi1 V^)."""
    rng = np.random.default_rng(7)
    h = 1e-6
    worst = 0.0
    for eta in _random_etas(40, seed=8, theta_max=3.0):
        X = np.asarray(se3_exp(eta))
        V = rng.normal(size=6)
        fd = (
            se3_log(X @ expm(h * np.asarray(se3_hat(V))))
            - se3_log(X @ expm(-h * np.asarray(se3_hat(V))))
        ) / (2 * h)
        worst = max(worst, float(np.abs(np.asarray(se3_G(eta)) @ V - fd).max()))
    assert worst < 1e-7


def test_G_against_autodiff_through_jaxlie() -> None:
    etas = jnp.asarray(_random_etas(200, seed=9))
    ours = jax.jit(jax.vmap(se3.G))(etas)
    ad = jax.jit(jax.vmap(se3.right_jacobian_inverse_autodiff))(etas)
    np.testing.assert_allclose(ours, ad, rtol=0, atol=1e-11)


@pytest.mark.parametrize("theta", [1e-12, 1e-8, 1e-5, 1e-3, 0.1, 0.5 - 1e-12, 0.5, 1.0])
def test_G_is_the_inverse_of_the_right_jacobian_series(theta: float) -> None:
    """G = J_r^-1 with J_r = sum (-ad)^k/(k+1)! (independent of every closed form), down to
    the small angles of the steady state (theta ~ 1e-5), where the printed closed forms and
    jaxlie's jlog cancel catastrophically."""
    rng = np.random.default_rng(10)
    for _ in range(5):
        eta = _eta(theta, rng, scale=1.0)
        ref = np.linalg.inv(_jr_series(eta))
        np.testing.assert_allclose(se3_G(eta), ref, rtol=0, atol=5e-15)
        np.testing.assert_allclose(se3_G_inv(eta), _jr_series(eta), rtol=0, atol=5e-15)


@pytest.mark.parametrize("theta", [1e-2, 0.3, 1.0, 2.0, 3.0, 3.1])
def test_G_agrees_with_jaxlie_jlog_and_pinocchio_Jlog6(theta: float) -> None:
    """jaxlie's jlog and Pinocchio's Jlog6 are both J_r^-1 in (linear, angular) order."""
    rng = np.random.default_rng(11)
    for _ in range(5):
        eta = _eta(theta, rng)
        G = np.asarray(se3_G(eta))
        jl = np.asarray(jaxlie.SE3.exp(se3.to_jaxlie(eta)).jlog())
        np.testing.assert_allclose(G, se3.reorder(jl), rtol=0, atol=1e-9)
        Jp = pin.Jlog6(pin.exp6(pin.Motion(eta[3:], eta[:3])))
        np.testing.assert_allclose(G, se3.reorder(Jp), rtol=0, atol=1e-9)


def test_G_identities_of_lemma_4_and_eq_20() -> None:
    """G(eta) eta = eta (the premise of Lemma 4); G(0) = I; G_inv G = I; S^-1 = A^T; the
    block structure of eq. 24; exp's translation is S(Phi) phi (eq. 20)."""
    np.testing.assert_array_equal(se3_G(np.zeros(6)), np.eye(6))
    for eta in _random_etas(100, seed=12):
        G = np.asarray(se3_G(eta))
        np.testing.assert_allclose(G @ eta, eta, atol=1e-12)
        np.testing.assert_allclose(se3_G_inv(eta) @ G, np.eye(6), atol=1e-11)
        np.testing.assert_allclose(G[:3, 3:], 0.0, atol=0)
        np.testing.assert_allclose(G[:3, :3], G[3:, 3:], atol=0)
        np.testing.assert_allclose(G[3:, :3], se3_T(eta[:3], eta[3:]), atol=0)
        S = np.asarray(se3_S(eta[:3]))
        np.testing.assert_allclose(np.linalg.inv(S), se3_S_inv(eta[:3]), atol=1e-11)
        np.testing.assert_allclose(np.asarray(se3_exp(eta))[:3, 3], S @ eta[3:], atol=1e-13)


def test_series_and_closed_forms_agree_where_they_switch(monkeypatch) -> None:
    """Both branches of the coefficients (series to theta^12, half-angle closed forms)
    evaluated on either side of SERIES_BELOW agree to round-off."""
    thetas = jnp.linspace(0.4, 0.6, 11)
    monkeypatch.setattr(se3, "SERIES_BELOW", 10.0)
    series = np.asarray(se3._coefficients(thetas))
    monkeypatch.setattr(se3, "SERIES_BELOW", 0.0)
    closed = np.asarray(se3._coefficients(thetas))
    np.testing.assert_allclose(series[:4], closed[:4], rtol=1e-13, atol=0)
    # k3 = (...) - 2/theta^4: its closed form loses ~2 eps / (theta^4 k3) relative
    np.testing.assert_allclose(series[4], closed[4], rtol=2e-11, atol=0)


def test_G_is_finite_and_differentiable_at_theta_pi_and_zero() -> None:
    """The half-angle forms are finite at theta = pi (the printed (1 + cos)/sin is 0/0)."""
    eta = np.array([math.pi, 0.0, 0.0, 1.0, 2.0, 3.0])
    G = np.asarray(se3_G(eta))
    assert np.all(np.isfinite(G))
    np.testing.assert_allclose(G, np.linalg.inv(_jr_series(eta, terms=80)), atol=1e-12)
    for e in (eta, np.zeros(6)):
        jac = jax.jit(jax.jacfwd(se3.G))(jnp.asarray(e))
        assert bool(jnp.all(jnp.isfinite(jac)))
