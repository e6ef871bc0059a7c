"""Values computed once per step: a fusion boundary for XLA's CPU backend.

XLA fuses an element-wise producer into every consumer and recomputes it in each fused
kernel. In a step written on scalars that multiplies the transcendentals: the UVMS RK4
step evaluated sin/cos of its three angles in 125 of its 176 kernels (264 trig ops for 24
distinct values, most of the step's time). ``jax.lax.optimization_barrier`` is expanded
before fusion on CPU; a product with the identity is not, so the values are written once
and every consumer reads them. For finite values the product is exact (x * 1 + 0 * y); a
non-finite value makes every output NaN (the loop stops on non-finite states anyway).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

__all__ = ["computed_once"]


def computed_once(*xs: ArrayLike) -> tuple[Array, ...]:
    """``xs`` (same shape) unchanged, materialized once for all their consumers."""
    v = jnp.stack([jnp.asarray(x, dtype=float) for x in xs])
    n = v.shape[0]
    out = jnp.dot(jnp.eye(n), v.reshape(n, -1), precision=jax.lax.Precision.HIGHEST)
    return tuple(out.reshape(v.shape)[i] for i in range(n))
