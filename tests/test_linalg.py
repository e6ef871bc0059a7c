"""Unrolled small solves against LAPACK and each other."""

from __future__ import annotations

import jax
import numpy as np
import pytest

import fixedtime  # noqa: F401
from fixedtime.core.linalg import inner, inv2, matmul, matvec, solve2, solve_spd, solve_spd_cholesky


@pytest.mark.parametrize("n", [1, 2, 3, 7, 12])
def test_spd_solves_agree_with_lapack(n):
    rng = np.random.default_rng(n)
    B = rng.normal(size=(16, n, n))
    A = B @ np.swapaxes(B, 1, 2) + n * np.eye(n) * np.logspace(-2, 2, 16)[:, None, None]
    b = rng.normal(size=(16, n))
    x_ref = np.linalg.solve(A, b[..., None])[..., 0]
    for f in (solve_spd, solve_spd_cholesky):
        x = np.asarray(jax.jit(jax.vmap(f))(A, b))
        np.testing.assert_allclose(x, x_ref, rtol=1e-9, atol=1e-12)


def test_spd_solve_differentiates_like_lapack():
    rng = np.random.default_rng(0)
    B = rng.normal(size=(5, 5))
    A = B @ B.T + 5 * np.eye(5)
    b = rng.normal(size=5)
    g = jax.grad(lambda a: solve_spd(a, b).sum())(A)
    g_ref = jax.grad(lambda a: jax.numpy.linalg.solve(a, b).sum())(A)
    np.testing.assert_allclose(g, g_ref, rtol=1e-10, atol=1e-12)


def test_two_by_two_general():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(20, 2, 2))
    b = rng.normal(size=(20, 2))
    np.testing.assert_allclose(
        solve2(A, b), np.linalg.solve(A, b[..., None])[..., 0], rtol=1e-10, atol=1e-12
    )
    np.testing.assert_allclose(inv2(A), np.linalg.inv(A), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("n", [1, 2, 6])
def test_matvec_equals_the_matrix_product(n):
    """Batched and not, under jit: the same numbers as NumPy's A @ v to rounding."""
    rng = np.random.default_rng(n)
    A, v = rng.normal(size=(5, n, n)), rng.normal(size=(5, n))
    want = (A @ v[..., None])[..., 0]
    np.testing.assert_allclose(np.asarray(jax.jit(matvec)(A, v)), want, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(np.asarray(matvec(A[0], v[0])), want[0], rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize(("m", "k", "n"), [(1, 1, 1), (3, 3, 3), (4, 4, 4), (3, 2, 5)])
def test_matmul_and_inner_equal_numpy(m, k, n):
    """Batched and not, rectangular too: A @ B and a . b to rounding."""
    rng = np.random.default_rng(m * 100 + k * 10 + n)
    A, B = rng.normal(size=(5, m, k)), rng.normal(size=(5, k, n))
    tol = dict(rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(np.asarray(jax.jit(matmul)(A, B)), A @ B, **tol)
    np.testing.assert_allclose(np.asarray(matmul(A[0], B[0])), A[0] @ B[0], **tol)
    a, b = A[..., 0], rng.normal(size=(5, m))
    np.testing.assert_allclose(np.asarray(jax.jit(inner)(a, b)), np.sum(a * b, -1), **tol)
