"""The closed loop of explicit-state blocks, simulated as one ``jax.lax.scan``.

Two modes share the same blocks (see :mod:`fixedtime.core.blocks`):

* ``continuous``: plant, controller and reference states ``X = (x, z, r)`` form one ODE,
  stepped together by fixed-step RK4 (the controller output is re-evaluated at every
  stage).
* ``sampled``: the controller runs at its own period ``control_dt``; its output is held
  (zero-order hold) while the plant is stepped by ``substeps`` RK4 steps of ``dt``;
  controller and reference states are stepped once a sample by explicit Euler (the
  quadrotor paper, Sec. 4: plant RK4, controller Euler, 200 Hz), or, for a controller
  with a sample time that defines ``update(t, z, y, ref, u_applied) -> z_next`` (a
  discrete-time system, as python-control's), by that update (implicit steps, delay
  buffers, anything that is not a rate).

Known event times (``SimConfig.events``) must lie on the step grid; blocks switch on
half-open intervals ``t >= t_on``, and the integrator never straddles a switch.

A trial whose state turns non-finite, or which a plant's ``violations`` flags, stops
there: its state is frozen, later log samples are NaN, and its exit status records when
and why. Other trials of a batch go on.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from fixedtime.core.pytree import pytree_dataclass, static_field
from fixedtime.core.validate import ParameterError, require
from fixedtime.sim import programs
from fixedtime.sim.integrators import STEPPERS, rk4_stage_loop

NON_FINITE = "non-finite state"


@pytree_dataclass
class ClosedLoop:
    """Plant behind an actuator, a controller, a reference and exogenous inputs.

    ``error(ref, y)`` is the tracking error the paper plots (logged as ``e``).
    """

    plant: Any
    controller: Any
    reference: Any
    disturbance: Any
    actuator: Any
    error: Callable[[Any, Any], Array] = static_field()

    def reasons(self) -> tuple[str, ...]:
        """Exit reasons by code: 0 completed, 1 non-finite, 2.. the plant's violations."""
        return ("completed", NON_FINITE, *self.plant.violation_reasons)


STAGES = ("auto", "unrolled", "loop")
# Above this many jaxpr equations a field's RK4 stages run as one loop. Measured at 64
# lanes (benchmarks/bench_stages.py, docs/benchmarks.md, RK4's stages): the loop halves the
# compile of a large field, and the space manipulator's (3700-4700) run within 2-9 % as a
# batch and twice as fast alone; smaller ones (the arm's 500 and 1000, the UVMS plant's
# 1100, the formation plant's 700) ran 16-100 % slower as a batch without the fusion
# across stages.
STAGE_LOOP_EQUATIONS = 2000


def _equations(jaxpr: Any) -> int:
    """Equations of a jaxpr, those of its sub-jaxprs (scan, cond, pjit bodies) included."""
    n = 0
    for eqn in jaxpr.eqns:
        n += 1
        for value in eqn.params.values():
            for sub in value if isinstance(value, tuple | list) else (value,):
                inner = getattr(sub, "jaxpr", sub)
                if hasattr(inner, "eqns"):
                    n += _equations(inner)
    return n


# "auto"'s choice by the field's structure: the blocks' pytree (static fields included) and
# the shapes and dtypes of its leaves and the state determine the traced field, so a program
# built again for another trial or parameter value skips the second trace of its field
_STAGE_CHOICE: dict[Any, bool] = {}


def _signature(*trees: Any) -> tuple:
    leaves, treedef = jax.tree_util.tree_flatten(trees)
    return treedef, tuple((np.shape(a), str(getattr(a, "dtype", type(a)))) for a in leaves)


def _loops_stages(cfg: SimConfig, field: Callable, t: Array, x: Any, key: Any = None) -> bool:
    """Whether RK4 steps ``field`` as a loop over its stages (``cfg.stages``); ``key`` (the
    blocks ``field`` closes over) lets "auto" reuse its count for the same structure."""
    if cfg.method != "rk4" or cfg.stages == "unrolled":
        return False
    if cfg.stages == "loop":
        return True
    sig = None if key is None else (cfg, _signature(key, t, x))
    choice = _STAGE_CHOICE.get(sig)
    if choice is None:
        choice = _equations(jax.make_jaxpr(field)(t, x).jaxpr) > STAGE_LOOP_EQUATIONS
        if sig is not None:
            _STAGE_CHOICE[sig] = choice
    return choice


def _on_grid(value: float, step: float) -> bool:
    n = value / step
    return math.isfinite(n) and abs(n - round(n)) <= 1e-9 * max(1.0, abs(n))


@dataclass(frozen=True)
class SimConfig:
    """Time grid of a simulation (seconds). Static: changing it recompiles."""

    t_final: float
    dt: float
    output_dt: float | None = None
    mode: str = "continuous"
    control_dt: float | None = None
    method: str = "rk4"
    events: tuple[float, ...] = ()
    t0: float = 0.0
    # RK4's four stages unrolled (fused across stages) or as one loop (the field compiled
    # once); "auto": a loop when the stepped field exceeds STAGE_LOOP_EQUATIONS
    stages: str = "auto"

    def __post_init__(self) -> None:
        require(self.dt > 0, "dt", f"be > 0 (got {self.dt})")
        require(self.t_final > self.t0, "t_final", f"exceed t0 = {self.t0} (got {self.t_final})")
        require(
            math.isfinite((self.t_final - self.t0) / self.dt),
            "t_final",
            f"give a finite number of steps (t_final - t0) / dt (got {self.t_final} / {self.dt})",
        )
        require(self.mode in ("continuous", "sampled"), "mode", "be 'continuous' or 'sampled'")
        require(self.method in STEPPERS, "method", f"be one of {sorted(STEPPERS)}")
        require(self.stages in STAGES, "stages", f"be one of {STAGES} (got {self.stages!r})")
        step = self.step
        require(
            self.mode == "continuous" or self.control_dt is not None,
            "control_dt",
            "be given in sampled mode",
        )
        if self.mode == "sampled":
            require(_on_grid(self.control_dt, self.dt), "control_dt", "be a multiple of dt")
        require(
            _on_grid(self.out_dt, step),
            "output_dt",
            f"be a multiple of the {'control period' if self.mode == 'sampled' else 'step'}",
        )
        require(_on_grid(self.t_final - self.t0, self.out_dt), "t_final", "be on the output grid")
        for te in self.events:
            grid = step
            if not _on_grid(te - self.t0, grid):
                raise ParameterError(
                    f"event time {te} s must fall on a step boundary (step {grid} s): "
                    "choose dt so that events lie on the grid"
                )

    @property
    def step(self) -> float:
        """The outer step: dt (continuous) or control_dt (sampled)."""
        return self.dt if self.mode == "continuous" else float(self.control_dt)

    @property
    def out_dt(self) -> float:
        return self.step if self.output_dt is None else self.output_dt

    @property
    def substeps(self) -> int:
        return 1 if self.mode == "continuous" else round(self.control_dt / self.dt)

    @property
    def steps_per_output(self) -> int:
        return round(self.out_dt / self.step)

    @property
    def n_outputs(self) -> int:
        return round((self.t_final - self.t0) / self.out_dt) + 1

    def times(self) -> Array:
        return self.t0 + self.out_dt * jnp.arange(self.n_outputs)


class SimOutput(NamedTuple):
    """What one simulation returns (leading trial axis when batched)."""

    time: Array
    signals: dict[str, Array]
    status: Array  # int code, see ClosedLoop.reasons()
    stop_time: Array  # time of the last good state (t_final when completed)
    final_state: tuple  # (x, z, r) at the last logged sample before any failure


def controller_output_and_rate(
    controller: Any, t: Array, z: Any, y: Any, ref: Any
) -> tuple[Array, dict, Callable[[Array], Any]]:
    """(u, signals, rate) with rate(u_applied) = controller.derivative(t, z, y, ref, u_applied).

    A controller may define ``output_and_rate`` to share the work of its law between the
    two (XLA does not merge the two traces); the result must equal this default.
    """
    own = getattr(controller, "output_and_rate", None)
    if own is not None:
        return own(t, z, y, ref)
    u, signals = controller.output(t, z, y, ref)
    return u, signals, lambda ua: controller.derivative(t, z, y, ref, ua)


def controller_output_and_next(
    controller: Any, t: Array, z: Any, y: Any, ref: Any, ts: Array
) -> tuple[Array, dict, Callable[[Array], Any]]:
    """(u, signals, next) with next(u_applied) the controller state at the next sample.

    A block with a ``sample_time`` (not None) may give ``update(t, z, y, ref, u_applied)``
    (and ``output_and_update(t, z, y, ref)`` sharing the law's work): it is then a
    discrete-time system and the loop (sampled mode, ``control_dt == sample_time``) uses
    its update. Any other block is stepped by explicit Euler of its rate,
    z + ts * derivative.
    """
    if getattr(controller, "sample_time", None) is not None:
        own = getattr(controller, "output_and_update", None)
        if own is not None:
            return own(t, z, y, ref)
        update = getattr(controller, "update", None)
        if update is not None:
            u, signals = controller.output(t, z, y, ref)
            return u, signals, lambda ua: update(t, z, y, ref, ua)
    u, signals, rate = controller_output_and_rate(controller, t, z, y, ref)
    return u, signals, lambda ua: jax.tree_util.tree_map(lambda a, b: a + ts * b, z, rate(ua))


def _law_signals(loop: ClosedLoop, ref: Any, y: Any, u: Array, ua: Array, rs: dict, cs: dict):
    """What one evaluation of reference, controller and actuator logs at its time."""
    out = {**rs, **cs, "e": loop.error(ref, y), "u": u, "u_applied": ua}
    alias = getattr(type(loop.plant), "input_signal", None)  # the plant's name for its input
    if alias:
        out[alias] = ua
    return {k: jnp.asarray(v, dtype=float) for k, v in out.items()}


def _plant_signals(loop: ClosedLoop, t: Array, x: Array) -> dict[str, Array]:
    sig = loop.plant.signals(t, x, loop.disturbance(t))
    return {k: jnp.asarray(v, dtype=float) for k, v in sig.items()}


def _evaluate(loop: ClosedLoop, t: Array, x: Array, z: Any, r: Any):
    w = loop.disturbance(t)
    y = loop.plant.measure(t, x, w)
    ref, ref_signals = loop.reference.output(t, r, y)
    u, ctrl_signals, rate = controller_output_and_rate(loop.controller, t, z, y, ref)
    ua = loop.actuator(t, u)
    return w, y, ua, _law_signals(loop, ref, y, u, ua, ref_signals, ctrl_signals), lambda: rate(ua)


# A step returns (state at t1, the law's signals at t): what its first evaluation computed,
# so that logging a sample costs no second evaluation of the loop (that had doubled the
# compiled program; see _simulate).
def _continuous_step(loop: ClosedLoop, cfg: SimConfig, t: Array, t1: Array, state: tuple):
    def field(tt, X, observe=False):
        x, z, r = X
        w, y, ua, signals, zdot = _evaluate(loop, tt, x, z, r)
        dX = (loop.plant.dynamics(tt, x, ua, w), zdot(), loop.reference.derivative(tt, r, y))
        return (dX, signals) if observe else dX

    observed = partial(field, observe=True)
    if _loops_stages(cfg, observed, t, state, key=("continuous", loop)):
        return rk4_stage_loop(observed, t, state, t1 - t, t1)
    k1, signals = observed(t, state)
    return STEPPERS[cfg.method](field, t, state, t1 - t, t1, k1=k1), signals


def _sampled_step(loop: ClosedLoop, cfg: SimConfig, t: Array, t1: Array, state: tuple):
    x, z, r = state
    Ts = t1 - t
    w = loop.disturbance(t)
    y = loop.plant.measure(t, x, w)
    ref, rs = loop.reference.output(t, r, y)
    u, cs, z_next = controller_output_and_next(loop.controller, t, z, y, ref, Ts)
    ua = loop.actuator(t, u)
    h = Ts / cfg.substeps

    def plant_field(tt, xx):
        return loop.plant.dynamics(tt, xx, loop.actuator(tt, u), loop.disturbance(tt))

    looped = _loops_stages(cfg, plant_field, t, x, key=("sampled", loop, u))

    def sub(xx, j):
        ta = t + j * h
        tb = jnp.where(j == cfg.substeps - 1, t1, ta + h)
        if looped:
            return rk4_stage_loop(lambda s, y: (plant_field(s, y), None), ta, xx, tb - ta, tb)
        return STEPPERS[cfg.method](plant_field, ta, xx, tb - ta, tb), None

    x1, _ = jax.lax.scan(sub, x, jnp.arange(cfg.substeps))
    z1 = z_next(ua)
    rdot = loop.reference.derivative(t, r, y)
    r1 = jax.tree_util.tree_map(lambda a, b: a + Ts * b, r, rdot)
    return (x1, z1, r1), _law_signals(loop, ref, y, u, ua, rs, cs)


def _grid_time(cfg: SimConfig, k: Array) -> Array:
    """t_k = t0 + k * step, snapped exactly onto event times."""
    t = cfg.t0 + k * cfg.step
    for te in cfg.events:
        t = jnp.where(jnp.abs(t - te) < 1e-6 * cfg.step, te, t)
    return t


def _all_finite(tree: Any) -> Array:
    leaves = jax.tree_util.tree_leaves(tree)
    return jnp.all(jnp.stack([jnp.all(jnp.isfinite(a)) for a in leaves]))


def initial_state(loop: ClosedLoop, x0: Array, t0: float = 0.0) -> tuple:
    """(x0, z0, r0): the controller and reference initialise from the first measurement."""
    t0 = jnp.asarray(t0, dtype=float)
    x0 = jnp.asarray(x0, dtype=float)
    w0 = loop.disturbance(t0)
    y0 = loop.plant.measure(t0, x0, w0)
    r0 = loop.reference.init(t0, y0)
    ref0, _ = loop.reference.output(t0, r0, y0)
    z0 = loop.controller.init(t0, y0, ref0)
    return (x0, z0, r0)


# XLA's CPU runtime runs a loop body's kernels one after another only when each touches at
# most 512 bytes (ThunkExecutor's execute_sequential_buffer_threshold); a body that writes
# a whole log buffer is scheduled over the thread pool, which cost a single arm trial ~5 us
# a logged sample (measured with perf). Samples are therefore logged in
# chunks: a loop of up to per_chunk blocks whose outputs stay small, inside the loop that
# writes the log.
SEQUENTIAL_BYTES = 512


def _blocks_per_chunk(*trees: Any, lanes: int = 1) -> int:
    """How many logged samples fit one chunk with every per-sample buffer <= 512 bytes
    (``lanes`` trials side by side; 1 when a buffer of one sample is already larger: a
    batch's body runs over the pool anyway, and a chunk would only lengthen its compile)."""
    largest = max(
        (np.prod(a.shape, dtype=int) * a.dtype.itemsize for a in jax.tree_util.tree_leaves(trees)),
        default=8,
    )
    return max(1, SEQUENTIAL_BYTES // (max(int(largest), 8) * lanes))


def _simulate(loop: ClosedLoop, x0: Array, cfg: SimConfig, lanes: int = 1) -> SimOutput:
    step_fn = _continuous_step if cfg.mode == "continuous" else _sampled_step
    state0 = initial_state(loop, x0, cfg.t0)
    t0 = jnp.asarray(cfg.t0, dtype=float)
    nothing = jax.tree_util.tree_map(
        lambda a: jnp.zeros(a.shape, a.dtype),
        jax.eval_shape(lambda s: _evaluate(loop, t0, *s)[3], state0),
    )

    # The sample at t_j is logged from the first step after it: the plant's own signals at
    # the block's start, the law's from what that step's first evaluation computed (kept
    # in the carry). The last sample too: its block is one step past t_final whose result
    # is dropped, so the loop is compiled once (a separate evaluation after the scan had
    # been a second copy of plant, controller and reference in every program).
    # The step counter k rides in the carry: scanning over an index array (xs) made XLA
    # slice it every step, which cost up to 2x the step itself (bench_peers --profile).
    # Every step checks the plant state (finite, violations) and dates a failure to the
    # step; the whole state (controller buffers too) is checked and kept once per logged
    # sample: a per-step check and freeze of a large leaf (the formation law's ring buffer,
    # 2.5 MB at 64 lanes) read and copied it every step, 17 % of that loop.
    k_last = (cfg.n_outputs - 1) * cfg.steps_per_output  # the step at t_final
    plant_shapes = jax.eval_shape(lambda x: _plant_signals(loop, t0, x), state0[0])
    per_chunk = _blocks_per_chunk(state0, nothing, plant_shapes, lanes=lanes)

    def outer(carry, _):
        (state, alive, code, t_stop, k), good = carry
        k_first, alive_first = k, alive
        last, past = k == k_last, k >= k_last  # past: a padding block of the last chunk
        t_first = _grid_time(cfg, k)
        plant_signals = _plant_signals(loop, t_first, state[0])

        def inner(_, carry):
            state, alive, code, t_stop, k, seen = carry
            t, t1 = _grid_time(cfg, k), _grid_time(cfg, k + 1)
            new, signals = step_fn(loop, cfg, t, t1, state)
            seen = jax.tree_util.tree_map(lambda a, b: jnp.where(k == k_first, a, b), signals, seen)
            flags = loop.plant.violations(t1, new[0])
            finite = _all_finite(new[0])
            ok = finite & ~jnp.any(flags)
            reason = jnp.where(~finite, 1, 2 + jnp.argmax(flags))
            code = jnp.where(alive & ~ok, reason, code)
            t_stop = jnp.where(alive & ok, t1, t_stop)
            return new, alive & ok, code, t_stop, k + 1, seen

        steps = jnp.where(past, jnp.where(last, 1, 0), cfg.steps_per_output)
        start = (state, alive, code, t_stop, k, nothing)
        new, alive_new, code_new, t_stop_new, k, seen = jax.lax.fori_loop(0, steps, inner, start)
        failed = alive_new & ~_all_finite(new)  # non-finite outside the plant state
        code_new = jnp.where(failed, 1, code_new)
        t_stop_new = jnp.where(failed, t_first, t_stop_new)
        alive_new = alive_new & ~failed
        # the step past t_final changes nothing but the log
        code, t_stop = jnp.where(past, code, code_new), jnp.where(past, t_stop, t_stop_new)
        keep = alive_new & ~past
        good = jax.tree_util.tree_map(lambda a, b: jnp.where(keep, a, b), new, good)
        sig = {**plant_signals, **seen}
        sig = jax.tree_util.tree_map(lambda a: jnp.where(alive_first, a, jnp.nan), sig)
        return ((new, alive_new, code, t_stop, k), good), sig  # the last carry: unused

    def chunk(carry, _):
        return jax.lax.scan(outer, carry, None, length=per_chunk)

    carry0 = ((state0, jnp.asarray(True), jnp.asarray(0), t0, jnp.asarray(0)), state0)
    if per_chunk == 1:
        carry, signals = jax.lax.scan(outer, carry0, None, length=cfg.n_outputs)
    else:
        n_chunks = -(-cfg.n_outputs // per_chunk)
        carry, signals = jax.lax.scan(chunk, carry0, None, length=n_chunks)
        signals = jax.tree_util.tree_map(
            lambda a: a.reshape(-1, *a.shape[2:])[: cfg.n_outputs], signals
        )
    (_, _, code, t_stop, _), good = carry
    return SimOutput(cfg.times(), signals, code, t_stop, good)


@partial(jax.jit, static_argnames=("cfg",))
def _simulate_jit(loop: ClosedLoop, x0: Array, cfg: SimConfig) -> SimOutput:
    return _simulate(loop, x0, cfg)


@partial(jax.jit, static_argnames=("cfg",))
def _simulate_batch_jit(loops: ClosedLoop, x0s: Array, cfg: SimConfig) -> SimOutput:
    lanes = x0s.shape[0]
    out = jax.vmap(lambda lp, x0: _simulate(lp, x0, cfg, lanes))(loops, x0s)
    return out._replace(time=cfg.times())


def simulate(loop: ClosedLoop, x0: Array, cfg: SimConfig) -> SimOutput:
    """Simulate one trial (compiled once per loop structure and config)."""
    x0 = jnp.asarray(x0, dtype=float)
    _check_state(loop, x0, cfg)
    return programs.call(_simulate_jit, (loop, x0), cfg)


def _batch_arguments(loops: ClosedLoop, x0s: Array, cfg: SimConfig) -> tuple:
    x0s = jnp.asarray(x0s, dtype=float)
    require(x0s.ndim == 2, "x0s", "be a (trials, n_states) array")
    _check_state(loops, x0s[0], cfg)  # static attributes and the first state only
    return loops, x0s


def simulate_batch(loops: ClosedLoop, x0s: Array, cfg: SimConfig) -> SimOutput:
    """Simulate a batch: ``loops`` has a leading trial axis on every leaf (see
    :func:`fixedtime.core.pytree.stack`), ``x0s`` is (trials, n_states). One program on
    one device, whatever the process has: the same numbers in every process."""
    return programs.call(_simulate_batch_jit, _batch_arguments(loops, x0s, cfg), cfg)


def compile_batch(loops: ClosedLoop, x0s: Array, cfg: SimConfig) -> str:
    """Compile :func:`simulate_batch`'s program for these shapes without running it (into
    JAX's persistent cache); where it came from (:func:`fixedtime.sim.programs.compile`)."""
    return programs.compile(_simulate_batch_jit, _batch_arguments(loops, x0s, cfg), cfg)


def output_shapes(loop: ClosedLoop, x0: Array, cfg: SimConfig) -> SimOutput:
    """Shapes and dtypes of what :func:`simulate` returns, without compiling or running."""
    # a stored program has them (no trace); else the jitted function's trace, which it
    # keeps, so a second call (the plan, then the store's layout) costs nothing
    return programs.output_shapes(_simulate_jit, (loop, jnp.asarray(x0, dtype=float)), cfg)


@partial(jax.jit, static_argnums=2)
def _initial_state_jit(loop: ClosedLoop, x0: Array, t0: float) -> tuple:
    return initial_state(loop, x0, t0)


def carry_shapes(loop: ClosedLoop, x0: Array, t0: float = 0.0) -> tuple:
    """Shapes and dtypes of :func:`initial_state` (the scan's carry), without running it;
    stored as :func:`output_shapes` are (no trace in a second process)."""
    return programs.output_shapes(_initial_state_jit, (loop, jnp.asarray(x0, dtype=float)), t0)


def _check_state(loop: ClosedLoop, x0: Array, cfg: SimConfig) -> None:
    n = len(loop.plant.state_names)
    require(x0.shape == (n,), "x0", f"have {n} components {loop.plant.state_names}")
    require(bool(jnp.all(jnp.isfinite(x0))), "x0", "be finite")
    # a controller discretised for a sample time (discrete-time steps of its states)
    # must run in the sampled loop at exactly that period
    ts = getattr(loop.controller, "sample_time", None)
    if ts is not None:
        ok = cfg.mode == "sampled" and abs(float(ts) - float(cfg.control_dt)) <= 1e-12
        require(
            ok,
            "controller.sample_time",
            f"equal the loop's control_dt in sampled mode (sample_time {ts}, mode "
            f"{cfg.mode!r}, control_dt {cfg.control_dt}); use sample_time=None for the "
            "continuous-time laws",
        )
