"""The elementary nonlinearities of fixed-time control, vectorised and safe at zero.

Every function accepts arrays of any shape (element-wise) and is finite at ``x = 0`` in
value and in gradient: ``sig^a`` with ``0 < a < 1`` has an infinite slope at the origin,
and ``jax.grad`` of a naive ``abs(x)**a`` returns NaN there; here the gradient at exactly
zero is 0 (for ``a != 1``), which keeps observers and adaptive laws that differentiate
through these functions finite.
"""

from __future__ import annotations

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike


def _static_pow(base: Array, a: float) -> Array | None:
    """base**a without exp/log when a is a Python multiple of 1/2 or of 1/3 in (0, 8]:
    multiplications and one sqrt (1/2, 3/2, 2) or one cbrt (2/3, Lemma 2's alpha2 for
    alpha1 = 1/2; 4/3); else None. A generic pow costs ~16 ns an element on our CPU, a
    sqrt or cbrt a few."""
    if not 0.0 < a <= 8.0:
        return None
    for k, root_fn in ((2, jnp.sqrt), (3, jnp.cbrt)):
        n = round(k * a)
        if abs(k * a - n) > 1e-12:
            continue
        whole, frac = divmod(n, k)
        out = base**whole if whole else None  # integer powers lower to multiplications
        if frac:
            root = root_fn(base)
            part = root if frac == 1 else root * root
            out = part if out is None else out * part
        return out
    return None


def _safe_pow_abs(x: Array, a: ArrayLike) -> Array:
    """|x|**a with value 0 and gradient 0 at x = 0 (the double-where pattern)."""
    ax = jnp.abs(x)
    zero = ax == 0
    safe = jnp.where(zero, 1.0, ax)
    fast = _static_pow(safe, a) if isinstance(a, (int, float)) else None
    return jnp.where(zero, 0.0, safe**a if fast is None else fast)


def sig(x: ArrayLike, a: ArrayLike) -> Array:
    """sig^a(x) = |x|^a sign(x), element-wise (space manipulator Sec. 2.1; arm eq. 16)."""
    x = jnp.asarray(x)
    if isinstance(a, (int, float)) and a == 1:
        return x
    if isinstance(a, (int, float)) and a == 0:
        return jnp.sign(x)
    return jnp.sign(x) * _safe_pow_abs(x, a)


def abs_pow(x: ArrayLike, a: ArrayLike) -> Array:
    """|x|^a element-wise, 0 at the origin for a > 0, with a finite gradient there."""
    return _safe_pow_abs(jnp.asarray(x), a)


def sgn(x: ArrayLike) -> Array:
    """sign(x) element-wise, with sgn(0) = 0."""
    return jnp.sign(jnp.asarray(x))


def sat(x: ArrayLike, limit: ArrayLike) -> Array:
    """Per-channel saturation: clip(x, -limit, limit); ``limit`` broadcasts."""
    limit = jnp.asarray(limit)
    return jnp.clip(jnp.asarray(x), -limit, limit)


def smooth_sat(x: ArrayLike, limit: ArrayLike) -> Array:
    """Smooth saturation limit * tanh(x / limit): slope 1 at 0, bounded by limit."""
    limit = jnp.asarray(limit)
    return limit * jnp.tanh(jnp.asarray(x) / limit)


def sat_boundary_layer(x: ArrayLike, width: ArrayLike) -> Array:
    """sat(x / width): the boundary-layer replacement of sign(x) (linear inside |x| < width)."""
    return jnp.clip(jnp.asarray(x) / jnp.asarray(width), -1.0, 1.0)
