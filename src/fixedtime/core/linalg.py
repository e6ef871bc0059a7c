"""Small dense solves unrolled at trace time.

XLA on CPU calls LAPACK for ``jnp.linalg.solve``: for the 2x2 to 7x7 mass matrices of
our plants that call costs more than the arithmetic (measured: 0.75 us against 0.02 us
for a 2x2 inside a scan). These unrolled versions are plain ``jnp`` arithmetic, so they
fuse into the simulation loop, vmap and differentiate like everything else. Inside a scan
the cost is the number of kernels more than the flops: :func:`solve_spd` updates the whole
matrix once per pivot (n kernels), where an element-wise Cholesky makes ~n^2/2 scalar ones
(for the 7x7 space-manipulator inertia this halved the plant's step time).
"""

from __future__ import annotations

import jax.numpy as jnp
from jax import Array

_UNROLL_MAX = 12


def solve_spd(A: Array, b: Array) -> Array:
    """Solve A x = b for symmetric positive-definite A (n x n, b of length n).

    Gauss-Jordan elimination without pivoting, one whole-matrix update per pivot. No
    pivoting is safe for SPD A: every pivot is a diagonal entry of a Schur complement of A,
    hence positive.
    """
    n = A.shape[-1]
    Ab = jnp.concatenate([A, b[:, None]], 1)
    for k in range(n):
        row = Ab[k] / Ab[k, k]
        col = Ab[:, k].at[k].set(0.0)
        Ab = (Ab - col[:, None] * row[None, :]).at[k].set(row)
    return Ab[:, n]


def solve_spd_cholesky(A: Array, b: Array) -> Array:
    """Solve A x = b for SPD A by an element-wise unrolled Cholesky (n <= 12): the
    independent check of :func:`solve_spd`."""
    n = A.shape[-1]
    if n > _UNROLL_MAX:
        return jnp.linalg.solve(A, b[..., None])[..., 0]
    rows = [[A[..., i, j] for j in range(n)] for i in range(n)]
    return jnp.stack(cholesky_solve(rows, [b[..., i] for i in range(n)]), axis=-1)


def cholesky_solve(A: list, b: list) -> list:
    """x of A x = b for SPD A given as nested lists of scalars (or same-shape arrays),
    A[i][j], by an unrolled Cholesky: every operation element-wise, so under ``vmap``
    each is one vector over the trials (plants/uvms_planar.py's hot path)."""
    n = len(b)
    L = [[None] * n for _ in range(n)]
    for j in range(n):
        s = A[j][j]
        for k in range(j):
            s = s - L[j][k] * L[j][k]
        L[j][j] = jnp.sqrt(s)
        for i in range(j + 1, n):
            s = A[i][j]
            for k in range(j):
                s = s - L[i][k] * L[j][k]
            L[i][j] = s / L[j][j]
    y = [None] * n
    for i in range(n):
        s = b[i]
        for k in range(i):
            s = s - L[i][k] * y[k]
        y[i] = s / L[i][i]
    x = [None] * n
    for i in reversed(range(n)):
        s = y[i]
        for k in range(i + 1, n):
            s = s - L[k][i] * x[k]
        x[i] = s / L[i][i]
    return x


def matvec(A: Array, v: Array) -> Array:
    """A v for a small square A, as element-wise products summed column by column: it fuses
    with its neighbours, where XLA CPU runs every ``A @ v`` as its own dot kernel (the arm
    loop's step had 12-16 of them beside ~80 fused kernels)."""
    A, v = jnp.asarray(A), jnp.asarray(v)
    out = A[..., :, 0] * v[..., None, 0]
    for j in range(1, A.shape[-1]):
        out = out + A[..., :, j] * v[..., None, j]
    return out


def matmul(A: Array, B: Array) -> Array:
    """A B for small matrices (any leading axes), as element-wise products summed over the
    inner index: batched 3x3 and 4x4 ``@`` run as separate dot kernels on XLA CPU (one
    4x4 product of the formation's measure cost 66 us a step at 64 lanes)."""
    A, B = jnp.asarray(A), jnp.asarray(B)
    out = A[..., :, 0, None] * B[..., None, 0, :]
    for k in range(1, A.shape[-1]):
        out = out + A[..., :, k, None] * B[..., None, k, :]
    return out


def inner(a: Array, b: Array) -> Array:
    """a . b over the last axis of small vectors, summed in index order (fuses, as
    :func:`matvec`)."""
    a, b = jnp.asarray(a), jnp.asarray(b)
    out = a[..., 0] * b[..., 0]
    for k in range(1, a.shape[-1]):
        out = out + a[..., k] * b[..., k]
    return out


def solve2(A: Array, b: Array) -> Array:
    """Solve a general 2x2 system by Cramer's rule."""
    det = A[..., 0, 0] * A[..., 1, 1] - A[..., 0, 1] * A[..., 1, 0]
    x0 = A[..., 1, 1] * b[..., 0] - A[..., 0, 1] * b[..., 1]
    x1 = A[..., 0, 0] * b[..., 1] - A[..., 1, 0] * b[..., 0]
    return jnp.stack([x0, x1], axis=-1) / det[..., None]


def inv2(A: Array) -> Array:
    """Inverse of a general 2x2 matrix."""
    det = A[..., 0, 0] * A[..., 1, 1] - A[..., 0, 1] * A[..., 1, 0]
    adj = jnp.stack(
        [
            jnp.stack([A[..., 1, 1], -A[..., 0, 1]], -1),
            jnp.stack([-A[..., 1, 0], A[..., 0, 0]], -1),
        ],
        -2,
    )
    return adj / det[..., None, None]


def inv3(A: Array) -> Array:
    """Inverse of a general 3x3 matrix by its adjugate (element-wise: cheap under vmap)."""
    a = [[A[..., i, j] for j in range(3)] for i in range(3)]
    cof = [
        [
            a[(i + 1) % 3][(j + 1) % 3] * a[(i + 2) % 3][(j + 2) % 3]
            - a[(i + 1) % 3][(j + 2) % 3] * a[(i + 2) % 3][(j + 1) % 3]
            for j in range(3)
        ]
        for i in range(3)
    ]
    det = a[0][0] * cof[0][0] + a[0][1] * cof[0][1] + a[0][2] * cof[0][2]
    adj = jnp.stack([jnp.stack([cof[j][i] for j in range(3)], -1) for i in range(3)], -2)
    return adj / det[..., None, None]
