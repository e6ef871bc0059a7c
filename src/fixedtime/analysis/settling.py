"""Exact settling times of the scalar fixed-time systems, by quadrature and by simulation.

The settling time from ``x0`` is the first time ``|x|`` reaches a level ``L`` (the
system's ``target``: 0 for exact fixed-time systems, the residual radius for practical
ones). For a scalar field pointing toward the target it is

    T(x0) = int_L^{|x0|} dx / |f(x)|                                       (*)

* :func:`settling_time_quadrature` evaluates (*) with ``scipy.integrate.quad`` in
  ``u = ln x`` (integrand ``x / |f(x)|``), split at the field's kinks and every decade, so
  it stays accurate from 1e-6 to 1e6; for ``L = 0`` the part below the smallest point is
  summed downward until negligible, plus a local power-law tail.
* :func:`settling_time_simulated` integrates the time-rescaled system
  ``d(x, t)/dtau = (f(x), 1) |x| / (|x| + |f(x)|)`` with the core RK4 stepper at a fixed
  ``dtau`` (``jax.lax.scan``, vmapped over ``x0``, compiled once per system type). The
  orbit is that of ``x' = f(x)``; ``t`` is recovered as a state. Since
  ``|d ln|x| / dtau| = |f| / (|x| + |f|) <= 1`` and ``dt/dtau <= 1``, every step changes
  ``x`` by at most a factor ``e^dtau`` and ``t`` by at most ``dtau``: the steps are
  relative, so 1e-6 and 1e6 are resolved alike, and superlinear transients (|f| >> |x|)
  cost ``O(ln x0)`` steps instead of a stiff fixed ``dt``. The crossing of ``L`` is
  located by Henon's trick: one RK4 step in ``ln x`` as the independent variable
  (``dt/du = x / f(x)``) from the last state above ``L`` to exactly ``ln L``.

The simulation stops at ``L = target`` if positive, else at ``ZERO_LEVEL`` (1e-100);
compare with the quadrature at the same level (:func:`stop_level`). For the default
systems the time spent below 1e-100 is below 1e-20 s.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from scipy import integrate

from fixedtime.bounds import FixedTimeSystem
from fixedtime.sim.integrators import rk4_step

ZERO_LEVEL = 1e-100
_CHUNK_U = 2.0 * math.log(10.0)  # quadrature sub-interval width in ln x (two decades)


def stop_level(system: FixedTimeSystem) -> float:
    """The level the simulation stops at: ``target`` if > 0, else :data:`ZERO_LEVEL`."""
    t = float(system.target)
    return t if t > 0 else ZERO_LEVEL


def _initial_magnitudes(system: FixedTimeSystem, x0s: Any) -> np.ndarray:
    x0 = np.atleast_1d(np.asarray(x0s, dtype=float))
    if not np.all(np.isfinite(x0)):
        raise ValueError("initial states must be finite")
    if system.state == "lyapunov" and np.any(x0 < 0):
        raise ValueError(f"{system.name}: the state is a Lyapunov value V >= 0; x0 must be >= 0")
    return np.abs(x0)


# --------------------------------------------------------------------------- quadrature
@jax.jit
def _log_integrand(system: Any, u: Any) -> Any:
    x = jnp.exp(u)
    return x / jnp.abs(system.rhs(x))


def _quad_u(system: FixedTimeSystem, u0: float, u1: float) -> float:
    """int_{u0}^{u1} x/|f(x)| du, x = e^u, with sub-intervals of at most two decades."""
    if u1 <= u0:
        return 0.0
    n = max(1, math.ceil((u1 - u0) / _CHUNK_U))
    edges = np.linspace(u0, u1, n + 1)
    g = lambda u: float(_log_integrand(system, u))
    total = 0.0
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        val, _ = integrate.quad(g, a, b, epsabs=0.0, epsrel=1e-13, limit=200)
        if not math.isfinite(val):
            raise ValueError(
                f"{system.name}: the field vanishes or points away from the target on "
                f"x in [{math.exp(a):.3g}, {math.exp(b):.3g}]: no finite settling time"
            )
        total += val
    return total


def _integral_from_zero(system: FixedTimeSystem, x: float) -> float:
    """int_0^x dx/|f| for a field that is sublinear at 0: downward chunks, then a tail
    x_s/((1-a)|f(x_s)|) from the local exponent a = d ln|f| / d ln x at the last x_s."""
    u_top = math.log(x)
    total, u = 0.0, u_top
    u_min = math.log(1e-300)
    while u > u_min:
        piece = _quad_u(system, u - 5.0, u)
        total += piece
        u -= 5.0
        if piece <= 1e-17 * total:
            break
    xs, h = math.exp(u), 1e-3
    f0 = abs(float(system.rhs(xs)))
    f1 = abs(float(system.rhs(math.exp(u + h))))
    a = (math.log(f1) - math.log(f0)) / h
    if a >= 1.0:
        return math.inf  # |f| ~ x^a, a >= 1, near 0: the origin is not reached in finite time
    return total + xs / ((1.0 - a) * f0)


def settling_time_quadrature(system: FixedTimeSystem, x0: Any, level: float | None = None) -> Any:
    """Settling time (*) from ``x0`` (scalar or array) to ``level`` (default ``target``).

    Returns a float for scalar ``x0``, else an array; 0 where ``|x0| <= level``.
    """
    scalar = np.ndim(x0) == 0
    mags = _initial_magnitudes(system, x0)
    lev = float(system.target) if level is None else float(level)
    out = np.zeros_like(mags)
    above = np.unique(mags[mags > lev])
    if above.size:
        kinks = [k for k in system.kinks if lev < k < above[-1]]
        pts = np.unique(np.concatenate([above, np.asarray(kinks, dtype=float)]))
        if lev > 0:
            lo, base = lev, 0.0
        else:
            lo, base = pts[0], _integral_from_zero(system, float(pts[0]))
        values, acc, prev = {}, base, lo
        for p in pts:
            acc += _quad_u(system, math.log(prev), math.log(p))
            values[float(p)] = acc
            prev = p
        for i, m in enumerate(mags):
            if m > lev:
                out[i] = values[float(m)]
    return float(out[0]) if scalar else out


# --------------------------------------------------------------------------- simulation
def _rescaled_field(system: Any):
    """(x, t) -> d(x, t)/dtau = (f, 1) |x| / (|x| + |f|), written overflow-safe."""

    def field(tau: Any, y: Any) -> Any:
        x, _ = y
        f = system.rhs(x)
        r = jnp.abs(f) / jnp.abs(x)  # |f|/|x|; inf if f overflows
        small = r < 1.0
        r_safe = jnp.where(small, 1.0, r)
        dt = jnp.where(small, 1.0 / (1.0 + r), (1.0 / r_safe) / (1.0 + 1.0 / r_safe))
        frac = jnp.where(small, r / (1.0 + r), 1.0 / (1.0 + 1.0 / r_safe))
        return (jnp.sign(f) * jnp.abs(x) * frac, dt)

    return field


def _henon_crossing(system: Any, x: Any, t: Any, level: Any) -> Any:
    """Time at which |x| = level, by one RK4 step of dt/du = x/f(x) in u = ln x."""

    def dtdu(u: Any, tt: Any) -> Any:
        xx = jnp.exp(u)
        return xx / system.rhs(xx)

    u0 = jnp.log(x)
    return rk4_step(dtdu, u0, t, jnp.log(level) - u0)


def _land_on_events(system: Any, x: Any, t: Any, x1: Any, t1: Any, done: Any, level: Any) -> Any:
    """Where a step crosses a kink of the field or the stop level, end it exactly on the
    highest event crossed (Henon step). One ``lax.cond`` per step: the Henon step is
    evaluated only when some trajectory crosses an event."""
    event = jnp.where((x > level) & (x1 <= level), level, -jnp.inf)
    for k in system.kinks:
        crossed = (x > k) & (x1 <= k) & (k > level)
        event = jnp.where(crossed, jnp.maximum(event, k), event)
    hit = (~done) & (event > -jnp.inf)

    def land() -> Any:
        e = jnp.where(hit, event, level)
        te = jax.vmap(lambda a, b, c: _henon_crossing(system, a, b, c))(x, t, e)
        return jnp.where(hit, e, x1), jnp.where(hit, te, t1)

    return jax.lax.cond(jnp.any(hit), land, lambda: (x1, t1))


@functools.partial(jax.jit, static_argnames=("n_steps",))
def _run_chunk(system: Any, carry: Any, level: Any, dtau: Any, n_steps: int) -> Any:
    """``n_steps`` fixed RK4 steps in tau, vmapped over trajectories. Steps that cross a
    kink of the field or the stop level end exactly on it (Henon); a trajectory that
    reaches the level (or becomes non-finite) freezes, its ``t`` is the crossing time."""
    field = _rescaled_field(system)
    step = jax.vmap(lambda x, t: rk4_step(field, 0.0, (x, t), dtau))

    def body(c: Any, _: Any) -> Any:
        x, t, done = c
        x1, t1 = step(x, t)
        x1, t1 = _land_on_events(system, x, t, x1, t1, done, level)
        bad = ~(jnp.isfinite(x1) & jnp.isfinite(t1))
        finished = (x1 <= level) | bad
        x = jnp.where(done, x, x1)
        t = jnp.where(done, t, jnp.where(bad, jnp.nan, t1))
        return (x, t, done | finished), None

    carry, _ = jax.lax.scan(body, carry, None, length=n_steps)
    return carry


def settling_time_simulated(
    system: FixedTimeSystem,
    x0s: Any,
    level: float | None = None,
    dtau: float = 1e-2,
    chunk: int = 4096,
    max_tau: float = 1e5,
) -> np.ndarray:
    """Settling times from each ``x0`` by RK4 on the time-rescaled system (module doc).

    ``level`` defaults to :func:`stop_level`. Runs chunks of ``chunk`` fixed steps (one
    compiled function) until every trajectory has crossed; a trajectory that has not
    crossed by ``tau = max_tau`` raises. A non-finite state gives NaN.
    """
    mags = _initial_magnitudes(system, x0s)
    lev = stop_level(system) if level is None else float(level)
    if lev <= 0:
        raise ValueError("the simulation needs a positive stop level")
    start_done = mags <= lev
    carry = (jnp.asarray(mags), jnp.zeros_like(mags), jnp.asarray(start_done))
    tau = 0.0
    while not bool(np.all(np.asarray(carry[2]))):
        if tau >= max_tau:
            raise RuntimeError(
                f"{system.name}: not settled by tau = {max_tau:g} (t = "
                f"{float(np.nanmax(np.asarray(carry[1]))):.4g}); the field may not reach "
                "the target"
            )
        carry = _run_chunk(system, carry, lev, dtau, chunk)
        tau += chunk * dtau
    return np.asarray(carry[1], dtype=float)


# --------------------------------------------------------------------------- n-dim simulation
def _vec_rescaled_field(system: Any, switch: Any):
    """(x, t) -> (f, 1) r / (r + |f|), r = ||x||, with the norm switch held at ``switch``
    (the n-dim analogue of :func:`_rescaled_field`; |d ln r / dtau| <= 1, dt/dtau <= 1)."""

    def field(tau: Any, y: Any) -> Any:
        x, _ = y
        f = system.field(x, switch)
        r = jnp.sqrt(jnp.sum(x * x))
        q = jnp.sqrt(jnp.sum(f * f)) / r
        small = q < 1.0
        q_safe = jnp.where(small, 1.0, q)
        dt = jnp.where(small, 1.0 / (1.0 + q), (1.0 / q_safe) / (1.0 + 1.0 / q_safe))
        return (f * dt, dt)

    return field


def _vec_henon(system: Any, switch: Any, x: Any, t: Any, level: Any) -> Any:
    """(x, t) where ||x|| = level: one RK4 step in u = ln ||x||, d(x, t)/du = (f, 1) r^2/(x.f)."""

    def ddu(u: Any, y: Any) -> Any:
        xx, _ = y
        f = system.field(xx, switch)
        g = jnp.sum(xx * xx) / jnp.sum(xx * f)
        return (f * g, g)

    u0 = 0.5 * jnp.log(jnp.sum(x * x))
    return rk4_step(ddu, u0, (x, t), jnp.log(level) - u0)


@functools.partial(jax.jit, static_argnames=("n_steps",))
def _run_vec_chunk(
    system: Any, carry: Any, switch: Any, level: Any, dtau: Any, n_steps: int
) -> Any:
    """``n_steps`` RK4 steps in tau of the n-dim field (switch fixed), vmapped over
    trajectories; a step that ends with ||x|| <= level is replaced by the Henon step onto
    ||x|| = level, and the trajectory freezes there."""
    field = _vec_rescaled_field(system, switch)
    step = jax.vmap(lambda x, t: rk4_step(field, 0.0, (x, t), dtau))
    land = jax.vmap(lambda x, t: _vec_henon(system, switch, x, t, level))

    def body(c: Any, _: Any) -> Any:
        x, t, done = c
        x1, t1 = step(x, t)
        crossed = jnp.sum(x1 * x1, axis=-1) <= level * level
        hit = crossed & ~done
        xh, th = jax.lax.cond(jnp.any(hit), lambda: land(x, t), lambda: (x1, t1))
        x1 = jnp.where(hit[:, None], xh, x1)
        t1 = jnp.where(hit, th, t1)
        bad = ~(jnp.all(jnp.isfinite(x1), axis=-1) & jnp.isfinite(t1))
        x = jnp.where(done[:, None], x, x1)
        t = jnp.where(done, t, jnp.where(bad, jnp.nan, t1))
        return (x, t, done | hit | bad), None

    carry, _ = jax.lax.scan(body, carry, None, length=n_steps)
    return carry


def settling_time_simulated_vec(
    system: FixedTimeSystem,
    x0s: Any,
    level: float | None = None,
    dtau: float = 1e-2,
    chunk: int = 4096,
    max_tau: float = 1e5,
) -> np.ndarray:
    """Settling times of the ``dim``-dimensional field from each row of ``x0s`` (shape
    (k, dim)): first time ||x|| reaches ``level`` (default :func:`stop_level`).

    The field's exponents switch on ||x|| = 1 (``system.kinks == (1.0,)``), where it is
    discontinuous; so the orbit is integrated in two phases, the outer field (switch +1)
    down to ||x|| = 1 and the inner one (switch -1) down to ``level``, each phase ending
    exactly on its level by a Henon step. Steps are relative in ||x|| (module doc).
    """
    X = np.atleast_2d(np.asarray(x0s, dtype=float))
    if X.shape[-1] != system.dim or not np.all(np.isfinite(X)):
        raise ValueError(
            f"{system.name}: initial states must be finite rows of length {system.dim}"
        )
    if tuple(system.kinks) != (1.0,):
        raise ValueError(f"{system.name}: the n-dim simulation handles one norm switch at 1")
    lev = stop_level(system) if level is None else float(level)
    if not 0 < lev < 1:
        raise ValueError("the n-dim simulation needs a stop level in (0, 1)")
    x, t = jnp.asarray(X), jnp.zeros(X.shape[0])
    for switch, target in ((1.0, 1.0), (-1.0, lev)):
        done = jnp.asarray(np.linalg.norm(np.asarray(x), axis=-1) <= target)
        carry, tau = (x, t, done), 0.0
        while not bool(np.all(np.asarray(carry[2]))):
            if tau >= max_tau:
                raise RuntimeError(f"{system.name}: not settled by tau = {max_tau:g}")
            carry = _run_vec_chunk(system, carry, switch, target, dtau, chunk)
            tau += chunk * dtau
        x, t = carry[0], carry[1]
    return np.asarray(t, dtype=float)


def default_directions(n: int, n_random: int = 8, seed: int = 0) -> np.ndarray:
    """Unit directions in R^n: all components equal, one axis, then ``n_random`` random
    ones (Gaussian, signs kept) from ``numpy.random.default_rng(seed)``."""
    rng = np.random.default_rng(seed)
    dirs = [np.ones(n), np.eye(n)[0]] + list(rng.standard_normal((n_random, n)))
    D = np.asarray(dirs, dtype=float)
    return D / np.linalg.norm(D, axis=1, keepdims=True)


# --------------------------------------------------------------------------- verification
def default_initial_states(points: int = 25) -> np.ndarray:
    """x0 log-spaced over 1e-6 .. 1e6."""
    return np.logspace(-6, 6, points)


PRINTED_LABEL = "bound"
FAILED_LABEL = "not a bound (as printed)"


def bound_label(holds: bool) -> str:
    """ "bound" if the printed bound holds on every measured case, else
    "not a bound (as printed)"."""
    return PRINTED_LABEL if holds else FAILED_LABEL


def initial_vectors(dim: int, magnitudes: Any = None, directions: Any = None) -> np.ndarray:
    """Rows m d for every magnitude m (default 1e-6..1e6) and unit direction d (default
    :func:`default_directions`)."""
    mags = default_initial_states() if magnitudes is None else np.atleast_1d(magnitudes)
    D = default_directions(dim) if directions is None else np.atleast_2d(directions)
    D = D / np.linalg.norm(D, axis=1, keepdims=True)
    return (np.asarray(mags, float)[None, :, None] * D[:, None, :]).reshape(-1, dim)


def verify_bound(
    system: FixedTimeSystem, x0s: Any = None, method: str = "simulation"
) -> dict[str, Any]:
    """Measured settling times against the bound, on the system as its law uses it.

    Scalar systems (``dim == 1``): ``x0s`` are scalars. ``dim > 1``: ``x0s`` are rows of
    length ``dim``, or magnitudes combined with :func:`default_directions`
    (:func:`initial_vectors`); simulation only. Returns plain floats/bools/strings:
    "bound" and "printed_bound" (the system's ``bound()``), "settling_times"
    ([[|x0| or ||x0||, T], ...]), "max_settling_time", "holds" (the printed bound holds),
    "label" (:func:`bound_label`); where the system has a ``corrected_bound()``, also
    "corrected_bound" and "corrected_holds"; for ``dim > 1``, "dim" and
    "initial_states"; where it has an ``exact_supremum()``, "exact_supremum".
    ``method``: "simulation" (core RK4, to :func:`stop_level`) or "quadrature" (scalar
    only, to ``target``).
    """
    dim = system.dim
    if dim > 1:
        if method != "simulation":
            raise ValueError(f"{system.name} with n = {dim}: only method='simulation'")
        raw = default_initial_states() if x0s is None else np.asarray(x0s, float)
        x0 = raw if raw.ndim == 2 else initial_vectors(dim, raw)
        T = settling_time_simulated_vec(system, x0)
        mags = np.linalg.norm(x0, axis=1)
    else:
        x0 = default_initial_states() if x0s is None else np.atleast_1d(np.asarray(x0s, float))
        mags = x0
        if method == "simulation":
            T = settling_time_simulated(system, x0)
        elif method == "quadrature":
            T = np.atleast_1d(settling_time_quadrature(system, x0))
        else:
            raise ValueError(f'method must be "simulation" or "quadrature" (got {method!r})')
    bound = float(system.bound())
    tmax = float(np.max(T))
    finite = bool(np.all(np.isfinite(T)))
    holds = finite and tmax <= bound
    out: dict[str, Any] = {
        "bound": bound,
        "printed_bound": bound,
        "settling_times": [[float(a), float(b)] for a, b in zip(mags, T, strict=True)],
        "max_settling_time": tmax,
        "holds": holds,
        "label": bound_label(holds),
    }
    corrected = system.corrected_bound()
    if corrected is not None:
        out["corrected_bound"] = float(corrected)
        out["corrected_holds"] = finite and tmax <= float(corrected)
    exact = getattr(system, "exact_supremum", None)
    if exact is not None:  # the true supremum over x0 (quadrature): what the bounds bound
        out["exact_supremum"] = float(exact())
    if dim > 1:
        out["dim"] = dim
        out["initial_states"] = np.asarray(x0, float).tolist()
    return out


def plot_settling(result: dict[str, Any], path: Any, title: str = "") -> None:
    """Settling time vs |x0| (log x-axis) with the bound as a horizontal line (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = np.asarray(result["settling_times"], dtype=float)
    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    style = "o" if "dim" in result else "o-"
    ax.semilogx(np.abs(data[:, 0]), data[:, 1], style, ms=3, label="measured settling time")
    ax.axhline(result["bound"], color="C3", ls="--", label=f"printed {result['bound']:.4g} s")
    if "corrected_bound" in result:
        c = result["corrected_bound"]
        ax.axhline(c, color="C2", ls=":", label=f"corrected {c:.4g} s")
    if "exact_supremum" in result:
        c = result["exact_supremum"]
        ax.axhline(c, color="k", ls="-.", lw=0.8, label=f"exact supremum {c:.4g} s")
    ax.set_xlabel("|x0|")
    ax.set_ylabel("settling time [s]")
    verdict = result.get("label", "bound" if result["holds"] else "not a bound (as printed)")
    ax.set_title(f"{title} ({verdict})".strip())
    ax.grid(True, which="both", alpha=0.3)
    top = max(result["bound"], result.get("corrected_bound", 0.0), float(np.nanmax(data[:, 1])))
    ax.set_ylim(0, 1.15 * top)
    ax.legend(loc="center left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
