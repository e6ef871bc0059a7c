"""SO(3) and SE(3) in the formation paper's angular-first order: the one place for rotations.

Zhang, Ye, Liu, Sun, "Adaptive fuzzy finite-time control for spacecraft formation with
communication delays and changing topologies", J. Franklin Inst. 2017 (the "formation
paper"), Sec. 2.2, eq. 2-4, 11-12, 16-24. (That paper claims *practical finite-time*
convergence, not fixed-time; nothing here depends on it.)

Conventions (the paper's): a configuration is the 4x4 matrix chi = [[C, R], [0, 1]] with C
the rotation body -> inertial and R the position in the inertial frame (eq. 2); a twist or
tangent vector is V = [omega; v], **angular first** (eq. 4), hat(V) = [[omega^x, v], [0, 0]].

jaxlie orders SE(3) tangents linear first, (v, omega), and Pinocchio's spatial vectors are
(linear, angular) as well; :func:`to_jaxlie`, :func:`from_jaxlie` and :func:`reorder`
(for 6x6 operators) are the only conversions, used everywhere below. exp and log come from
jaxlie (quaternion based, arctan2 angle: accurate near theta = 0 and theta = pi, unlike the
arccos of eq. 19). The paper's closed forms (S of eq. 20, A and T of eq. 24, G = the inverse
of the right Jacobian) are written here with cancellation-free half-angle coefficients and
Taylor series below theta = 0.5 rad (``SERIES_BELOW``), tested against jaxlie, automatic
differentiation, finite differences and Pinocchio (``tests/test_se3.py``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np
from jax import Array
from jax.typing import ArrayLike

from fixedtime.core.linalg import inner, matmul, matvec

__all__ = [
    "A_matrix",
    "Ad",
    "Ad_inv",
    "G",
    "G_inv",
    "SERIES_BELOW",
    "S_inv",
    "S_matrix",
    "T_matrix",
    "ad",
    "coad",
    "compose",
    "exp",
    "exp_so3",
    "from_jaxlie",
    "hat",
    "hat3",
    "inverse",
    "log",
    "log_so3",
    "matrix",
    "quat_to_rotation",
    "reorder",
    "rotation_angle",
    "rotation_to_quat",
    "to_jaxlie",
    "vee",
    "vee3",
]

# Below this rotation angle (rad) the coefficients of S, A and T are evaluated by their Taylor
# series (to theta^12): there the closed forms lose up to 2/theta^4 * eps of accuracy (k3),
# while the series' truncation error stays below 1e-16 relative (docs/assumptions.md).
SERIES_BELOW = 0.5

# Index permutation between the paper's [omega; v] and jaxlie's / Pinocchio's [v; omega].
_SWAP = np.array([3, 4, 5, 0, 1, 2])


# ----------------------------------------------------------------------------- orderings


def to_jaxlie(V: ArrayLike) -> Array:
    """Paper order [omega; v] -> jaxlie / Pinocchio order [v; omega]."""
    V = jnp.asarray(V)
    return jnp.concatenate([V[..., 3:], V[..., :3]], axis=-1)


def from_jaxlie(V: ArrayLike) -> Array:
    """jaxlie / Pinocchio order [v; omega] -> paper order [omega; v]."""
    V = jnp.asarray(V)
    return jnp.concatenate([V[..., 3:], V[..., :3]], axis=-1)


def reorder(M: ArrayLike) -> Array:
    """A 6x6 operator between the two orders (the swap is its own inverse): P M P^T,
    done by indexing, so exactly."""
    return jnp.asarray(M)[_SWAP][:, _SWAP]


# ----------------------------------------------------------------------------- hats


def hat3(x: ArrayLike) -> Array:
    """x^x, the 3x3 skew matrix with x^x y = x cross y (Sec. 2.1)."""
    x = jnp.asarray(x)
    z = jnp.zeros_like(x[..., 0])
    a, b, c = x[..., 0], x[..., 1], x[..., 2]
    return jnp.stack(
        [jnp.stack([z, -c, b], -1), jnp.stack([c, z, -a], -1), jnp.stack([-b, a, z], -1)], -2
    )


def vee3(M: ArrayLike) -> Array:
    """The inverse of :func:`hat3` (of the skew part of M)."""
    M = jnp.asarray(M)
    return 0.5 * jnp.stack(
        [M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]],
        -1,
    )


def hat(V: ArrayLike) -> Array:
    """V^ = [[omega^x, v], [0, 0]] in se(3) for V = [omega; v] (eq. 4)."""
    V = jnp.asarray(V)
    top = jnp.concatenate([hat3(V[:3]), V[3:, None]], axis=1)
    return jnp.concatenate([top, jnp.zeros((1, 4), dtype=top.dtype)], axis=0)


def vee(X: ArrayLike) -> Array:
    """The inverse of :func:`hat`: [omega; v] from a 4x4 se(3) matrix."""
    X = jnp.asarray(X)
    return jnp.concatenate([vee3(X[:3, :3]), X[:3, 3]])


# ----------------------------------------------------------------------------- group


def matrix(C: ArrayLike, R: ArrayLike) -> Array:
    """chi = [[C, R], [0, 1]] (eq. 2)."""
    C, R = jnp.asarray(C), jnp.asarray(R)
    top = jnp.concatenate([C, R[:, None]], axis=1)
    return jnp.concatenate([top, jnp.array([[0.0, 0.0, 0.0, 1.0]], dtype=top.dtype)], axis=0)


def inverse(X: ArrayLike) -> Array:
    """chi^-1 = [[C^T, -C^T R], [0, 1]]."""
    X = jnp.asarray(X)
    Ct = X[:3, :3].T
    return matrix(Ct, -matvec(Ct, X[:3, 3]))


def compose(X: ArrayLike, Y: ArrayLike) -> Array:
    """chi_X chi_Y."""
    return jnp.asarray(X) @ jnp.asarray(Y)


def quat_to_rotation(q_wxyz: ArrayLike) -> Array:
    """C from a quaternion wxyz (normalised first, so a drifting integrated one is usable)."""
    q = jnp.asarray(q_wxyz)
    return jaxlie.SO3(wxyz=q / jnp.linalg.norm(q)).as_matrix()


def rotation_to_quat(C: ArrayLike) -> Array:
    """A unit quaternion wxyz of the rotation matrix C (sign: jaxlie's choice)."""
    return jaxlie.SO3.from_matrix(jnp.asarray(C)).wxyz


def exp_so3(Phi: ArrayLike) -> Array:
    """exp(Phi^x), the rotation by |Phi| about Phi / |Phi| (Rodrigues), via jaxlie."""
    return jaxlie.SO3.exp(jnp.asarray(Phi)).as_matrix()


def log_so3(C: ArrayLike) -> Array:
    """Phi with exp(Phi^x) = C and |Phi| = theta in [0, pi] (eq. 19), via jaxlie's quaternion
    logarithm (arctan2: exact near 0 and pi, where eq. 19's arccos loses half the digits)."""
    return jaxlie.SO3.from_matrix(jnp.asarray(C)).log()


def exp(V: ArrayLike) -> Array:
    """exp(V^) as a 4x4 matrix for V = [Phi; phi]: [[exp(Phi^x), S(Phi) phi], [0, 1]].

    The rotation is jaxlie's; the translation uses :func:`S_matrix` rather than
    ``jaxlie.SE3.exp``, whose small-angle branch (theta^2 < eps, theta < 1.5e-8 rad) takes
    S = exp(Phi^x) = I + Phi^x instead of I + Phi^x / 2: an error of theta |phi| / 2 in the
    translation (tests/test_se3.py shows it).
    """
    V = jnp.asarray(V)
    return matrix(exp_so3(V[:3]), S_matrix(V[:3]) @ V[3:])


def log(X: ArrayLike) -> Array:
    """eta = (log chi)^v = [Phi; phi] with phi = S(Phi)^-1 R (eq. 16-20), angular first."""
    return from_jaxlie(jaxlie.SE3.from_matrix(jnp.asarray(X)).log())


def rotation_angle(C: ArrayLike) -> Array:
    """theta = |log C| in [0, pi] (rad), the principal rotation angle of eq. 19-20."""
    return _norm(log_so3(C))


# ----------------------------------------------------------------------------- adjoints


def Ad(X: ArrayLike) -> Array:
    """Ad_chi = [[C, 0], [R^x C, C]] (eq. 22), angular first."""
    return reorder(jaxlie.SE3.from_matrix(jnp.asarray(X)).adjoint())


def Ad_inv(X: ArrayLike) -> Array:
    """Ad_{chi^-1} = [[C^T, 0], [-C^T R^x, C^T]]."""
    X = jnp.asarray(X)
    C, R = X[:3, :3], X[:3, 3]
    Ct = C.T
    Z = jnp.zeros((3, 3), dtype=Ct.dtype)
    return jnp.block([[Ct, Z], [-matmul(Ct, hat3(R)), Ct]])


def ad(V: ArrayLike) -> Array:
    """ad_V = [[omega^x, 0], [v^x, omega^x]] (eq. 12), so ad_V W = [V^, W^]^v."""
    V = jnp.asarray(V)
    w, v = hat3(V[:3]), hat3(V[3:])
    return jnp.block([[w, jnp.zeros((3, 3), dtype=w.dtype)], [v, w]])


def coad(V: ArrayLike) -> Array:
    """The paper's ad*_V = ad_V^T = [[-omega^x, -v^x], [0, -omega^x]] (eq. 11), so that
    ad*_V Xi V = [-omega x J omega; -m omega x v] (eq. 5 in the form of eq. 10)."""
    return ad(V).T


# ----------------------------------------------------------------------------- Jacobians


def _norm(x: Array) -> Array:
    """|x| with a finite derivative at x = 0."""
    n2 = jnp.sum(x * x)
    pos = n2 > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, n2, 1.0)), 0.0)


def _poly(theta2: Array, coeffs: tuple[float, ...]) -> Array:
    out = jnp.zeros_like(theta2)
    for c in reversed(coeffs):
        out = out * theta2 + c
    return out


# Taylor coefficients in theta^2 (derived exactly with rational power-series arithmetic).
_A_SERIES = (1 / 2, -1 / 24, 1 / 720, -1 / 40320, 1 / 3628800, -1 / 479001600, 1 / 87178291200)
_B_SERIES = (
    1 / 6, -1 / 120, 1 / 5040, -1 / 362880, 1 / 39916800, -1 / 6227020800, 1 / 1307674368000,
)  # fmt: skip
_K1_SERIES = (
    1 / 12, 1 / 720, 1 / 30240, 1 / 1209600, 1 / 47900160, 691 / 1307674368000,
    1 / 74724249600,
)  # fmt: skip
_K2_SERIES = (
    1 / 6, 1 / 180, 1 / 5040, 1 / 151200, 1 / 4790016, 691 / 108972864000, 1 / 5337446400,
)  # fmt: skip
_K3_SERIES = (
    1 / 360, 1 / 7560, 1 / 201600, 1 / 5987520, 691 / 130767436800, 1 / 6227020800,
    3617 / 762187345920000,
)  # fmt: skip


def _coefficients(theta: Array) -> tuple[Array, Array, Array, Array, Array]:
    """(a, b, k1, k2, k3) of eq. 20 and 24 at the rotation angle theta >= 0:

    a = (1 - cos t)/t^2, b = (t - sin t)/t^3 (S, eq. 20);
    k1 = 1/t^2 - (1 + cos t)/(2 t sin t)  = 1/t^2 - cot(t/2)/(2t);
    k2 = (1 + cos t)(t - sin t)/(2 t sin^2 t) = (t - sin t)/(4 t sin^2(t/2));
    k3 = (1 + cos t)(t + sin t)/(2 t^3 sin^2 t) - 2/t^4
       = (t + sin t)/(4 t^3 sin^2(t/2)) - 2/t^4    (A and T, eq. 24).

    The half-angle forms are the printed ones with (1 + cos t)/sin^2 t = 1/(2 sin^2(t/2)):
    finite at t = pi (the printed ones are 0/0 there). Series below ``SERIES_BELOW``.
    """
    small = theta < SERIES_BELOW
    t = jnp.where(small, 1.0, theta)  # a safe value for the closed forms
    t2s = theta * theta
    s, c, sh = jnp.sin(t), jnp.cos(t), jnp.sin(t / 2)
    closed = (
        (1 - c) / t**2,
        (t - s) / t**3,
        1 / t**2 - jnp.cos(t / 2) / (2 * t * sh),
        (t - s) / (4 * t * sh**2),
        (t + s) / (4 * t**3 * sh**2) - 2 / t**4,
    )
    series = (
        _poly(t2s, _A_SERIES),
        _poly(t2s, _B_SERIES),
        _poly(t2s, _K1_SERIES),
        _poly(t2s, _K2_SERIES),
        _poly(t2s, _K3_SERIES),
    )
    return tuple(jnp.where(small, sv, cv) for sv, cv in zip(series, closed, strict=True))  # type: ignore[return-value]


def S_matrix(Phi: ArrayLike) -> Array:
    """S(Phi) = I + (1 - cos t)/t^2 Phi^x + (t - sin t)/t^3 (Phi^x)^2 (eq. 20), the left
    Jacobian of SO(3): R1 = S(Phi) phi."""
    Phi = jnp.asarray(Phi)
    a, b, _, _, _ = _coefficients(_norm(Phi))
    K = hat3(Phi)
    return jnp.eye(3) + a * K + b * matmul(K, K)


def S_inv(Phi: ArrayLike) -> Array:
    """S(Phi)^-1 = A(Phi)^T (eq. 20 and 24): phi = S^-1 R1."""
    return A_matrix(Phi).T


def A_matrix(Phi: ArrayLike) -> Array:
    """A(Phi) = I + Phi^x / 2 + k1 (Phi^x)^2 (eq. 24), the inverse right Jacobian of SO(3)."""
    Phi = jnp.asarray(Phi)
    _, _, k1, _, _ = _coefficients(_norm(Phi))
    K = hat3(Phi)
    return jnp.eye(3) + 0.5 * K + k1 * matmul(K, K)


def T_matrix(Phi: ArrayLike, phi: ArrayLike) -> Array:
    """The lower-left block T(Phi, phi) of G (eq. 24; formula settled in
    docs/papers/formation-notes.md Sec. 3.3 and tested here against autodiff)::

        T = (S phi)^x A / 2 + k1 (Phi phi^T + (Phi^T phi) A) - k2 S phi Phi^T
            + k3 (Phi^T phi) Phi Phi^T
    """
    Phi, phi = jnp.asarray(Phi), jnp.asarray(phi)
    a, b, k1, k2, k3 = _coefficients(_norm(Phi))
    K = hat3(Phi)
    KK = matmul(K, K)
    S = jnp.eye(3) + a * K + b * KK
    A = jnp.eye(3) + 0.5 * K + k1 * KK
    Sphi = matvec(S, phi)
    dot = inner(Phi, phi)
    return (
        0.5 * matmul(hat3(Sphi), A)
        + k1 * (jnp.outer(Phi, phi) + dot * A)
        - k2 * jnp.outer(Sphi, Phi)
        + k3 * dot * jnp.outer(Phi, Phi)
    )


def G(eta: ArrayLike) -> Array:
    """G(eta) = [[A(Phi), 0], [T(Phi, phi), A(Phi)]] (eq. 24), eta_dot = G(eta) V_tilde
    (eq. 23): the inverse right Jacobian of SE(3) in the angular-first order. G eta = eta."""
    eta = jnp.asarray(eta)
    Phi, phi = eta[:3], eta[3:]
    A = A_matrix(Phi)
    return jnp.block([[A, jnp.zeros((3, 3), dtype=A.dtype)], [T_matrix(Phi, phi), A]])


def G_inv(eta: ArrayLike) -> Array:
    """G(eta)^-1, the right Jacobian of SE(3): [[A^-1, 0], [-A^-1 T A^-1, A^-1]] with
    A^-1 = S(Phi)^T (block inverse of eq. 24)."""
    eta = jnp.asarray(eta)
    Phi, phi = eta[:3], eta[3:]
    Ai = S_matrix(Phi).T
    T = T_matrix(Phi, phi)
    return jnp.block([[Ai, jnp.zeros((3, 3), dtype=Ai.dtype)], [-Ai @ T @ Ai, Ai]])


def right_jacobian_inverse_autodiff(eta: ArrayLike) -> Array:
    """d/dV log(exp(eta^) exp(V^))^v at V = 0 by forward-mode AD through jaxlie (the
    definition of G, for tests): equals :func:`G`."""
    eta = jnp.asarray(eta)
    X = exp(eta)
    return jax.jacfwd(lambda V: log(X @ exp(V)))(jnp.zeros(6))
