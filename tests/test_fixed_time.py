"""Fixed-time systems: fields as printed, exponents, bounds, validation (no simulation)."""

from __future__ import annotations

import math

import jax
import numpy as np
import pytest
from scipy import integrate, special

import fixedtime  # noqa: F401  (float64)
from fixedtime import bounds as ft
from fixedtime.core.validate import ParameterError

XS = np.concatenate([-np.logspace(-6, 6, 41), np.logspace(-6, 6, 41)])


def test_registry_metadata():
    assert len(ft.SYSTEMS) == 12 and "uvms-reaching" in ft.SYSTEMS
    for name, cls in ft.SYSTEMS.items():
        s = cls()
        assert s.name == name and cls.paper and cls.equation
        assert set(cls.keys) == set(s.params()), name
        b = s.bound()
        assert isinstance(b, float) and math.isfinite(b) and b > 0
        assert float(s.target) >= 0
        x = np.logspace(-6, 6, 7)
        f = np.asarray(jax.jit(s.rhs)(x))
        assert f.shape == x.shape and np.all(f[x > float(s.target)] < 0), name


def test_registry_order_is_by_paper_and_module_of_each_system():
    """One module per paper: a system lives in its paper's module, listed paper by paper."""
    modules = {
        "space-manipulator-dobftsmc": "fixedtime.bounds.space_manipulator",
        "manipulator-admittance-rbfnn": "fixedtime.bounds.arm",
        "uvms-ftdo-ismc": "fixedtime.bounds.uvms",
        "quadrotor-ftdob-nftbs": "fixedtime.bounds.quadrotor",
    }
    papers = [cls.paper for cls in ft.SYSTEMS.values()]
    assert papers == sorted(papers, key=list(modules).index)
    for cls in ft.SYSTEMS.values():
        assert cls.__module__ == modules[cls.paper], cls.name


def test_register_refuses_a_name_twice():
    with pytest.raises(ValueError, match="sm-theorem1"):
        ft.register(ft.SmTheorem1)
    with pytest.raises(KeyError, match="valid: sm-theorem1"):
        ft.make_system("no-such-system")
    assert ft.make_system("arm-T2", K1=2.0).K1 == 2.0


@pytest.mark.parametrize("name", [n for n, c in ft.SYSTEMS.items() if c.state == "odd"])
def test_odd_fields_are_odd(name):
    s = ft.SYSTEMS[name]()
    f = np.asarray(s.rhs(XS))
    np.testing.assert_allclose(f[:41], -f[41:], rtol=1e-15)


def test_theorem1_exponents_and_pieces():
    s = ft.SmTheorem1()
    m, n, p, q = s.m0, s.n0, s.p0, s.q0
    hi, lo = np.array([1.5, 30.0]), np.array([0.2, 0.9])
    np.testing.assert_allclose(s.sigma0(hi), m / n)
    np.testing.assert_allclose(s.sigma0(lo), p / q - 1)
    np.testing.assert_allclose(s.lambda0(hi), 1 + m / n)
    np.testing.assert_allclose(s.lambda0(lo), 2 * p / q - 1)
    # eq. (14): epsilon = 1 + sigma0 q/(q-p), gamma = (lambda0 q - p)/(q-p)
    eps = 1 + s.sigma0(np.r_[hi, lo]) * q / (q - p)
    gam = (s.lambda0(np.r_[hi, lo]) * q - p) / (q - p)
    np.testing.assert_allclose(eps, [s.rho(), s.rho(), 0, 0], atol=1e-14)
    np.testing.assert_allclose(gam, [s.rho(), s.rho(), -1, -1], atol=1e-14)
    # the simplified pieces
    x = np.r_[hi, lo]
    N = 1 + 2 * s.s_a * np.arctan(s.s_b * np.where(x >= 1, x**s.s_c, x)) / np.pi
    want = np.where(
        x >= 1,
        -N * (s.c1 + s.c2) * x ** (1 + m / n),
        -N * (s.c1 * x ** (p / q) + s.c2 * x ** (2 * p / q - 1)),
    )
    np.testing.assert_allclose(np.asarray(s.rhs(x)), want, rtol=1e-13)
    # continuous at |x| = 1
    f = np.asarray(s.rhs(np.array([1 - 1e-12, 1.0, 1 + 1e-12])))
    np.testing.assert_allclose(f, f[1], rtol=1e-9)


def test_theorem1_bound_is_eq12_and_integral():
    s = ft.SmTheorem1()
    m, n, p, q, c1, c2 = s.m0, s.n0, s.p0, s.q0, s.c1, s.c2
    eq12 = q / ((q - p) * c1) * (1 - c2 / c1 * math.log(1 + c1 / c2)) + n / ((c1 + c2) * m)
    assert s.bound() == pytest.approx(eq12, rel=1e-14)
    # eq. (15)-(16) with N = 1 and Psi(0) -> inf
    lo = integrate.quad(lambda w: 1 / (c1 + c2 / w), 0, 1, epsabs=0, epsrel=1e-13)[0]
    hi = 1 / ((c1 + c2) * (s.rho() - 1))
    assert s.bound() == pytest.approx(q / (q - p) * (lo + hi), rel=1e-11)


def test_sliding_equals_theorem1_mapping():
    """Eq. (42) is Theorem 1 with m0/n0 = 2 m1/n1, p0/q0 = 2 p1/q1 - 1, c1 = k_a, c2 = k_b.
    (2 m1/n1 has an even numerator, so the mapped system lies outside Theorem 1's odd
    integer set; we compare against eq. (11)/(12) at the mapped real ratios.)"""
    for kw in ({}, {"m1": 11, "n1": 5, "p1": 13, "q1": 15, "k_a": 2.0, "k_b": 0.3, "s_m": 0.1}):
        sl = ft.SmSliding(**kw)
        r_hi, r_lo = 2 * sl.m1 / sl.n1, 2 * sl.p1 / sl.q1 - 1
        x = np.logspace(-6, 6, 61)
        N = np.asarray(ft.gain_n(x, sl.s_m, sl.s_n, sl.s_r))
        t1 = np.where(
            x >= 1,
            -N * (sl.k_a + sl.k_b) * x ** (1 + r_hi),
            -N * (sl.k_a * x**r_lo + sl.k_b * x ** (2 * r_lo - 1)),
        )
        np.testing.assert_allclose(np.asarray(sl.rhs(x)), t1, rtol=1e-13)
        assert sl.bound() == pytest.approx(ft.theorem1_bound(r_hi, 1, r_lo, 1, sl.k_a, sl.k_b))


def test_ftss1_eq18_corrected_form():
    """FTSS1 in W = |x|^{1-p0/q0}: dW/(c1 W^zeta + c2) on W < 1 as well (not c1 W + c2)."""
    s = ft.SmFTSS1()
    m, n, p, q, c1, c2 = s.m0, s.n0, s.p0, s.q0, s.c1, s.c2
    x0 = 3.0
    W0 = x0 ** (1 - p / q)
    direct = integrate.quad(lambda x: 1 / (c1 * x ** (m / n) + c2 * x ** (p / q)), 0, x0)[0]
    corrected = q / (q - p) * integrate.quad(lambda w: 1 / (c1 * w ** s.zeta() + c2), 0, W0)[0]
    printed = (
        q
        / (q - p)
        * (
            integrate.quad(lambda w: 1 / (c1 * w + c2), 0, 1)[0]
            + integrate.quad(lambda w: 1 / (c1 * w + c2), 1, W0)[0]  # zeta = 1 as printed
        )
    )
    assert corrected == pytest.approx(direct, rel=1e-8)
    assert abs(printed - direct) > 0.05 * direct  # the printed zeta = 1 is not FTSS1


def test_ftss2_bound_closed_form():
    for kw in ({}, {"c1": 0.1, "c2": 5.0}, {"c1": 7.0, "c2": 0.2, "m0": 21, "n0": 5}):
        s = ft.SmFTSS2(**kw)
        z, c1, c2 = s.zeta(), s.c1, s.c2
        tail = integrate.quad(
            lambda w, c1=c1, c2=c2, z=z: 1 / (c1 * w**z + c2), 1, np.inf, epsrel=1e-12
        )[0]
        sup = s.q0 / (s.q0 - s.p0) * (math.log1p(c1 / c2) / c1 + tail)
        assert s.bound() == pytest.approx(sup, rel=1e-9)
        assert s.bound() < s.bound_simple()
    for a in (0.05, 0.5, 0.95):
        for zz in (0.0, 0.3, 1.0, 2.0, 2.5, 50.0, 1e8):
            want = special.hyp2f1(1, a, a + 1, -zz)
            assert ft.hyp2f1_1_a_ap1(a, zz) == pytest.approx(want, rel=1e-13)


def test_reaching_bound_forms():
    """T_r in eq. (12) form with rho's on |s| < 1 is >= our derived supremum; taking the
    |s| >= 1 rho's (2^{1+m2/n2} > 2) in the second term would undercut the true part."""
    for kw in ({}, {"p2": 9, "q2": 17}, {"gamma1": 3.0, "gamma2": 0.1, "m2": 15, "n2": 7}):
        s = ft.SmReaching(**kw)
        assert s.bound_derived() <= s.bound()
        true_hi = s.n2 / (2 * s.m2 * (s.gamma1 + s.gamma2))  # int_1^inf ds / ((g1+g2) s^{1+2m/n})
        rho_hi_sum = (s.gamma1 + s.gamma2) * 2 ** (1 + s.m2 / s.n2)
        assert s.n2 / (s.m2 * rho_hi_sum) < true_hi


def test_arm_T2_printed_bound_is_lemma1_on_V1():
    """Eq. (38) equals Lemma 1 applied to V1 = e^2, V1' = -2K1 V1^{(1+rho)/2} - 2K2 ...:
    the printed T2 is consistent (and a valid bound, see test_settling)."""
    for kw in ({}, {"K1": 0.3, "K2": 7.0, "rho": 0.2, "alpha": 3.5, "theta": 0.1}):
        s = ft.ArmT2(**kw)
        assert s.bound() == pytest.approx(s.bound_lemma1(), rel=1e-14)


def test_arm_phi_lambda_min_is_the_wrong_direction():
    """With M = diag(1, 4), S = (0, s): V = 2 s^2 and V' = -K3 |s|^{1+b1} - K4 |s|^{1+b2}.
    Eq. (34) with lambda_min(M) claims V' <= -phi2 V^{(1+b1)/2} - ...: false here;
    with lambda_max(M) it holds (with equality for the K3 term)."""
    K3, K4, b1, b2, N = 50.0, 2.0, 0.5, 2.0, 2
    s = np.logspace(-3, 3, 13)
    V = 0.5 * 4.0 * s**2
    Vdot = -K3 * s ** (1 + b1) - K4 * s ** (1 + b2)
    for lam, ok in ((1.0, False), (4.0, True)):
        phi2, phi3 = ft.arm_phi(K3, K4, b1, b2, lam, N)
        claim = -phi2 * V ** ((1 + b1) / 2) - phi3 * V ** ((1 + b2) / 2)
        assert bool(np.all(Vdot <= claim * (1 - 1e-12))) is ok
    a = ft.ArmT1()
    b = ft.ArmT1(eig="max")
    assert b.bound() > a.bound()
    assert a.bound() == pytest.approx(
        2 / (a.phi()[0] * (1 - a.beta1)) + 2 / (a.phi()[1] * (a.beta2 - 1))
    )


def test_quadrotor_residual_and_bound():
    s = ft.QuadrotorLemma1(alpha=1.5, beta=0.7, p=0.4, q=1.8, k=0.9, mu=0.3, eps=0.6)
    w = s.mu / (1 - s.eps**s.k)
    Ra = s.alpha ** (-1 / s.p) * w ** (1 / (s.p * s.k))
    Rb = s.beta ** (-1 / s.q) * w ** (1 / (s.q * s.k))
    assert s.target == pytest.approx(min(Ra, Rb))
    # above the residual level the right side is <= -eps^k (alpha V^p + beta V^q)^k < 0
    V = s.target * np.logspace(0, 6, 50)
    g = (s.alpha * V**s.p + s.beta * V**s.q) ** s.k
    assert np.all(np.asarray(s.rhs(V)) <= -(s.eps**s.k) * g * (1 - 1e-12))
    ek = s.eps**s.k
    want = 1 / (s.alpha**s.k * ek * (1 - s.p * s.k)) + 1 / (s.beta**s.k * ek * (s.q * s.k - 1))
    assert s.bound() == pytest.approx(want)


def test_arm_lemma1_practical_band():
    s = ft.ArmLemma1(varpi=0.5, eps=0.5)
    vstar = s.residual_level()
    assert 0 < vstar < s.target
    assert float(s.rhs(vstar)) == pytest.approx(0.0, abs=1e-12)
    assert s.bound() == pytest.approx(2 * ft.ArmLemma1().bound())
    assert ft.ArmLemma1().target == 0.0


@pytest.mark.parametrize(
    ("cls", "kw", "needle"),
    [
        (ft.SmTheorem1, {"p0": 7}, "p0/q0 must satisfy q0/2 < p0 < q0|Theorem 1 eq. (11)"),
        (ft.SmTheorem1, {"m0": 8}, "m0 must be a positive odd integer"),
        (ft.SmTheorem1, {"m0": 5}, "m0 > n0"),
        (ft.SmTheorem1, {"c2": -1.0}, "c2 must be > 0"),
        (ft.SmFTSS2, {"q0": 15}, "q0/2 < p0 < q0"),
        (ft.SmSliding, {"p1": 11}, "3/4 q1 < p1 < q1|eq. (33)"),
        (ft.SmReaching, {"gamma3": -0.1}, "gamma3 must be >= 0"),
        (ft.SmObserver, {"delta_d": 1.0}, "delta_d must lie in (0, 1)"),
        (ft.SmObserver, {"T_d": 0.0}, "T_d must be > 0|Theorem 2 eq. (22)"),
        (ft.ArmLemma1, {"gamma2": 1.0}, "Lemma 1 eq. (12)"),
        (ft.ArmT1, {"eig": "mid"}, 'eig must be "min" or "max"'),
        (ft.ArmT1, {"L3": 2.0}, "L1 L2 must exceed L3^2|eq. (1)"),
        (ft.SmSliding, {"n": 0}, "n must be a positive integer"),
        (ft.SmReaching, {"n": 2.5}, "n must be a positive integer"),
        (ft.ArmT2, {"theta": 0.5}, "theta must lie in (0, 0.367879)"),
        (ft.UvmsLemma1, {"r": 3}, "p < q < r"),
        (ft.QuadrotorLemma1, {"q": 0.9}, "q k must be > 1"),
        (ft.QuadrotorLemma1, {"alpha": "x"}, "alpha must be a real number"),
    ],
)
def test_bad_parameters_refused_with_rule(cls, kw, needle):
    with pytest.raises(ParameterError) as info:
        cls(**kw)
    for part in needle.split("|"):
        assert part in str(info.value)


def test_pytree_roundtrip_and_jit():
    s = ft.SmTheorem1(c1=2.0)
    leaves, tree = jax.tree_util.tree_flatten(s)
    s2 = jax.tree_util.tree_unflatten(tree, leaves)
    assert s2 == s
    f = jax.jit(lambda sys, x: sys.rhs(x))
    np.testing.assert_allclose(f(s, XS), s.rhs(XS), rtol=1e-15)
    g = jax.grad(lambda x: ft.SmObserver().rhs(x))
    assert np.isfinite(float(g(0.0)))


# --------------------------------------------------------------------------- n-dim forms
def _vectors(n=7, seed=1):
    """Random directions and all-equal / axis ones, magnitudes 1e-3 .. 1e3 (both sides of 1)."""
    rng = np.random.default_rng(seed)
    D = np.vstack([np.ones(n), np.eye(n)[0], rng.standard_normal((30, n))])
    D /= np.linalg.norm(D, axis=1, keepdims=True)
    mags = np.logspace(-3, 3, 12)  # avoids ||x|| = 1, where sgn(0) mixes the exponents
    return (mags[None, :, None] * D[:, None, :]).reshape(-1, n)


def test_vector_fields_are_the_controller_law():
    """SmSliding/SmReaching.field are the laws of space_dobftsmc (exponents on the norm)."""
    from fixedtime.controllers.space_dobftsmc import (
        ReachingGains,
        SurfaceGains,
        reaching_law,
        s_bar,
    )

    X = _vectors()
    sl, re = ft.SmSliding(n=7), ft.SmReaching(n=7)
    want_sl = np.stack([-np.asarray(s_bar(SurfaceGains(), x, 0 * x)) for x in X])
    want_re = np.stack([-np.asarray(reaching_law(ReachingGains(), x)) for x in X])
    np.testing.assert_allclose(np.asarray(sl.field(X)), want_sl, rtol=1e-13, atol=1e-300)
    np.testing.assert_allclose(np.asarray(re.field(X)), want_re, rtol=1e-13, atol=1e-300)
    # n = 1: the vector field is the scalar one
    x = np.concatenate([-np.logspace(-3, 3, 9), np.logspace(-3, 3, 9)])
    for cls in (ft.SmSliding, ft.SmReaching):
        s1 = cls()
        np.testing.assert_allclose(s1.field(x[:, None])[:, 0], s1.rhs(x), rtol=1e-14)
    # with |e_i| < 1 < ||e||, the law uses the far exponent 1 + 2 m1/n1 on every joint
    e = np.full(7, 0.5)
    far = -sl.field(e) / np.asarray(ft.gain_n(np.linalg.norm(e), 0.5, 0.5, 1.0))
    np.testing.assert_allclose(far, (0.8 + 0.6) * 0.5 ** (1 + 18 / 7), rtol=1e-13)


@pytest.mark.parametrize("cls", [ft.SmSliding, ft.SmReaching])
def test_corrected_bound_proof_step_holds_and_printed_step_fails(cls):
    """The step from eq. (43)/(40) to the bound: along the 7-joint field,
    d||x||/dt <= -g(||x||) with g the comparison rate. With Lemma 1's n^{-m/n} on
    ||x|| > 1 it holds at every sampled vector; without it (as printed) it fails for
    all-equal vectors outside the unit ball. Also corrected = printed for n = 1."""
    s = cls(n=7)
    g1, g2 = (s.k_a, s.k_b) if cls is ft.SmSliding else (s.gamma1, s.gamma2)
    m, nn, p, q = (s.m1, s.n1, s.p1, s.q1) if cls is ft.SmSliding else (s.m2, s.n2, s.p2, s.q2)
    X = _vectors()
    r = np.linalg.norm(X, axis=1)
    rdot = np.sum(X * np.asarray(s.field(X)), axis=1) / r
    outer = (g1 + g2) * r ** (1 + 2 * m / nn)
    inner = g1 * r ** (2 * p / q - 1) + g2 * r ** (4 * p / q - 3)
    corrected = np.where(r > 1, 7 ** (-m / nn) * outer, inner)
    printed = np.where(r > 1, outer, inner)
    assert np.all(rdot <= -corrected * (1 - 1e-12))
    eq = np.all(np.isclose(X, X[:, :1]), axis=1) & (r > 1)
    assert eq.sum() >= 6 and np.all(rdot[eq] > -printed[eq])
    # the integral of the comparison rate is corrected_bound (N = 1, gamma3 = 0)
    tail = integrate.quad(
        lambda x: 1 / (7 ** (-m / nn) * (g1 + g2) * x ** (1 + 2 * m / nn)), 1, np.inf
    )
    head = integrate.quad(
        lambda x: 1 / (g1 * x ** (2 * p / q - 1) + g2 * x ** (4 * p / q - 3)), 0, 1
    )
    assert s.corrected_bound() == pytest.approx(tail[0] + head[0], rel=1e-8)
    one = cls()
    want = one.bound() if cls is ft.SmSliding else one.bound_derived()
    assert one.corrected_bound() == pytest.approx(want, rel=1e-14)
    assert s.corrected_bound() > 2 * s.bound()


def test_invariant_ray_is_the_radial_motion():
    s = ft.SmSliding(n=7)
    for k in (1, 3, 7):
        ray = ft.InvariantRay(system=s, k=k)
        d = np.asarray(ray.direction())
        assert np.count_nonzero(d) == k and np.linalg.norm(d) == pytest.approx(1.0)
        r = np.logspace(-3, 3, 7)
        f = np.asarray(s.field(r[:, None] * d))
        np.testing.assert_allclose(f, np.asarray(ray.rhs(r))[:, None] * d, rtol=1e-13)


# --------------------------------------------------------------------------- arm T1 lambdas
def _eig_grid(L1, L2, L3, n=20001):
    from fixedtime.plants.arm2 import ArmParams, mass_matrix

    q2 = np.linspace(0.0, 2 * np.pi, n)
    q = np.stack([np.zeros_like(q2), q2], -1)
    M = np.asarray(mass_matrix(ArmParams(L=(L1, L2, L3, 3.04, 0.87)), q))
    w = np.linalg.eigvalsh(M)
    return w[:, 0].min(), w[:, 1].max()


@pytest.mark.parametrize(
    "L", [(2.9, 0.76, 0.87), (2.9 * 1.7, 0.76 * 1.7, 0.87 * 1.7), (1.0, 3.0, 1.5), (0.3, 0.2, 0.2)]
)
def test_arm_T1_lambdas_from_the_model_in_use(L):
    """lambda_min/max of M(q) follow L (closed form at q2 = 0, pi) and equal numpy's
    eigvalsh of the plant's own mass_matrix over a dense q2 grid."""
    a = ft.ArmT1(L1=L[0], L2=L[1], L3=L[2])
    lo, hi = _eig_grid(*L)
    assert float(a.lambda_min_M) == pytest.approx(lo, rel=1e-9)
    assert float(a.lambda_max_M) == pytest.approx(hi, rel=1e-9)
    b = ft.ArmT1.from_lumped((*L, 3.04, 0.87), eig="max")
    assert b.bound() == pytest.approx(ft.ArmT1(L1=L[0], L2=L[1], L3=L[2], eig="max").bound())


def test_arm_T1_lambdas_scale_with_L():
    base = ft.ArmT1()
    assert float(base.lambda_min_M) == pytest.approx(0.24463, abs=1e-5)
    assert float(base.lambda_max_M) == pytest.approx(5.91537, abs=1e-5)
    big = ft.ArmT1(L1=2 * 2.9, L2=2 * 0.76, L3=2 * 0.87)
    assert float(big.lambda_min_M) == pytest.approx(2 * float(base.lambda_min_M), rel=1e-12)
    assert float(big.lambda_max_M) == pytest.approx(2 * float(base.lambda_max_M), rel=1e-12)
    assert big.bound() != pytest.approx(base.bound(), rel=1e-3)
