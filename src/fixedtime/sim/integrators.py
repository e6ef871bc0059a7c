"""Fixed-step integrators on pytree states.

A vector field is ``f(t, x) -> xdot`` where ``x`` is any pytree of arrays. Steps are pure
functions, so they compose with ``jax.lax.scan``, ``jax.jit`` and ``jax.vmap``.

Event convention: blocks switch on half-open intervals (``t >= t_on``). The last RK4
stage of a step ending at ``t1`` is evaluated at the float just below ``t1``, so a switch
at a step boundary belongs wholly to the next step, and the step that ends there sees
only the left limit. Smooth time dependence is unaffected (one ulp).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp

VectorField = Callable[[Any, Any], Any]


def _axpy(a: Any, x: Any, y: Any) -> Any:
    return jax.tree_util.tree_map(lambda xi, yi: yi + a * xi, x, y)


def euler_step(f: VectorField, t: Any, x: Any, dt: Any, t_end: Any = None, k1: Any = None) -> Any:
    """One explicit Euler step (``k1``: ``f(t, x)`` if the caller has it already)."""
    return _axpy(dt, f(t, x) if k1 is None else k1, x)


def _last_stage_time(t: Any, dt: Any, t_end: Any) -> Any:
    """The time of RK4's last stage: the float just below the step's end (default t + dt),
    so that a switch at a step boundary belongs to the next step (module docstring)."""
    t_end = t + dt if t_end is None else t_end
    return jnp.nextafter(jnp.asarray(t_end, dtype=jnp.float64), -jnp.inf)


def rk4_step(f: VectorField, t: Any, x: Any, dt: Any, t_end: Any = None, k1: Any = None) -> Any:
    """One classical Runge-Kutta step of order 4.

    ``t_end`` (default ``t + dt``) is the step's end time; its last stage is evaluated at
    ``nextafter(t_end, -inf)`` (see the module docstring). ``k1``: ``f(t, x)`` if the
    caller has it already (the closed loop logs what its first stage computes).
    """
    t4 = _last_stage_time(t, dt, t_end)
    k1 = f(t, x) if k1 is None else k1
    k2 = f(t + dt / 2, _axpy(dt / 2, k1, x))
    k3 = f(t + dt / 2, _axpy(dt / 2, k2, x))
    k4 = f(t4, _axpy(dt, k3, x))
    return jax.tree_util.tree_map(
        lambda xi, a, b, c, d: xi + dt / 6 * (a + 2 * b + 2 * c + d), x, k1, k2, k3, k4
    )


def rk4_stage_loop(
    f: Callable[[Any, Any], tuple[Any, Any]], t: Any, x: Any, dt: Any, t_end: Any = None
) -> tuple[Any, Any]:
    """The step of :func:`rk4_step` with its four stages as one loop (``lax.scan`` over the
    tableau): ``f(t, x) -> (xdot, aux)`` is traced and compiled once instead of four times.
    Returns (x at t_end, ``aux`` of the first stage).

    The same arithmetic in the same order (stage i starts at x + c_i dt k_{i-1}; the
    weights accumulate as ((k1 + 2 k2) + 2 k3) + k4); XLA compiles it differently, so the
    results can differ from :func:`rk4_step` in the last bits. For a large field (the
    space manipulator's: CRBA, Newton-Euler and the controller's model) it halves the
    compile and runs about as fast; a small one runs slower, without the fusion across
    stages (docs/benchmarks.md, RK4's stages).
    """
    t4 = _last_stage_time(t, dt, t_end)
    half = jnp.asarray(t + dt / 2, dtype=jnp.float64)
    times = jnp.stack([jnp.asarray(t, dtype=jnp.float64), half, half, t4])
    lead = jnp.stack([jnp.zeros_like(dt / 2), dt / 2, dt / 2, dt])  # c_i dt
    weight = jnp.array([1.0, 2.0, 2.0, 1.0])
    zero = jax.tree_util.tree_map(jnp.zeros_like, x)

    def stage(carry: tuple, i: Any) -> tuple:
        k, acc = carry  # k_{i-1} (zero before the first stage) and the weighted sum
        ki, aux = f(times[i], _axpy(lead[i], k, x))
        return (ki, jax.tree_util.tree_map(lambda a, b: a + weight[i] * b, acc, ki)), aux

    (_, acc), aux = jax.lax.scan(stage, (zero, zero), jnp.arange(4))
    x1 = jax.tree_util.tree_map(lambda xi, a: xi + dt / 6 * a, x, acc)
    return x1, jax.tree_util.tree_map(lambda a: a[0], aux)


STEPPERS: dict[str, Callable[..., Any]] = {"rk4": rk4_step, "euler": euler_step}


def integrate(
    f: VectorField, x0: Any, t0: float, dt: float, n_steps: int, method: str = "rk4"
) -> tuple[jax.Array, Any]:
    """Integrate ``f`` for ``n_steps`` fixed steps; returns (times, states) with the
    initial state first (leading axis of length ``n_steps + 1``)."""
    step = STEPPERS[method]

    def body(x, k):
        t = t0 + k * dt
        x1 = step(f, t, x, dt, t0 + (k + 1) * dt)
        return x1, x1

    _, xs = jax.lax.scan(body, x0, jnp.arange(n_steps))
    xs = jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a[None], b]), x0, xs)
    return t0 + dt * jnp.arange(n_steps + 1), xs
