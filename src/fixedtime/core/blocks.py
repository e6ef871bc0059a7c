"""The block contract: what a plant, controller, reference, disturbance and actuator are.

Every block is a frozen :func:`~fixedtime.core.pytree.pytree_dataclass` holding its
parameters; its methods are pure functions of their arguments (no state on ``self``, no
mutation), written with ``jax.numpy`` so the simulator can jit, scan and vmap them.
Piecewise laws use ``jnp.where``, never Python ``if`` on array values. Switching in time
uses half-open intervals (``t >= t_on``), see :mod:`fixedtime.sim.integrators`.

Signals are ``dict[str, Array]`` of fixed-shape arrays (scalars or vectors). A block may
describe its signals in the class attribute ``signal_info``: name -> :class:`SignalInfo`
(unit and component labels), used when results are written.

The closed loop, in the order the simulator evaluates it at time ``t``::

    w        = disturbance(t)                          # exogenous inputs (pytree)
    y        = plant.measure(t, x, w)                  # what sensors give the controller
    ref, rs  = reference.output(t, r, y)               # reference (may have state r)
    u, cs    = controller.output(t, z, y, ref)         # commanded input and signals
    u_app    = actuator(t, u)                          # saturation, loss of effectiveness
    xdot     = plant.dynamics(t, x, u_app, w)
    zdot     = controller.derivative(t, z, y, ref, u_app)  # or z_next = controller.update(...)
    rdot     = reference.derivative(t, r, y)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Protocol, runtime_checkable

from jax import Array

Signals = dict[str, Array]


@dataclass(frozen=True)
class SignalInfo:
    """Unit (SI) and component labels of a logged signal. ``leading`` names the signal's
    first non-time axes (e.g. ``("follower",)`` for one row per follower of a formation);
    the remaining axis, if one, is ``<name>_component`` labelled by ``components``."""

    unit: str = ""
    components: tuple[str, ...] | None = None
    description: str = ""
    leading: tuple[str, ...] = ()


@runtime_checkable
class Plant(Protocol):
    """``xdot = dynamics(t, x, u, w)`` in ``solve_ivp`` argument order (plus ``w``).

    ``state_names`` labels the components of the flat state vector ``x``;
    ``violations`` returns a boolean vector, one entry per ``violation_reasons`` item,
    true where the trial must stop (e.g. roll reaching +-pi/2, Assumption 1 of the
    quadrotor paper). Non-finite states are always caught by the simulator. An optional
    class attribute ``input_signal`` (e.g. ``"tau"``) names the applied input in the logs
    beside ``u`` and ``u_applied``.
    """

    state_names: tuple[str, ...]
    input_dim: int
    violation_reasons: tuple[str, ...]
    signal_info: ClassVar[dict[str, SignalInfo]]

    def dynamics(self, t: Array, x: Array, u: Array, w: Any) -> Array: ...

    def measure(self, t: Array, x: Array, w: Any) -> Any: ...

    def signals(self, t: Array, x: Array, w: Any) -> Signals: ...

    def violations(self, t: Array, x: Array) -> Array: ...


@runtime_checkable
class Controller(Protocol):
    """A control law with explicit internal state ``z`` (any pytree, ``()`` if none).

    Optional: ``output_and_rate(t, z, y, ref) -> (u, signals, rate)`` with
    ``rate(u_applied)`` equal to ``derivative(t, z, y, ref, u_applied)``, for laws whose
    output and state rate share expensive terms; the loop then evaluates them once
    (:func:`fixedtime.sim.loop.controller_output_and_rate`).

    Discrete time: a controller with a ``sample_time`` (not None) may define
    ``update(t, z, y, ref, u_applied) -> z_next`` (and ``output_and_update(t, z, y, ref)
    -> (u, signals, next)``); the sampled loop then uses it instead of the Euler step
    z + Ts * derivative (:func:`fixedtime.sim.loop.controller_output_and_next`).
    """

    def init(self, t0: Array, y0: Any, ref0: Any) -> Any: ...

    def output(self, t: Array, z: Any, y: Any, ref: Any) -> tuple[Array, Signals]: ...

    def derivative(self, t: Array, z: Any, y: Any, ref: Any, u_applied: Array) -> Any: ...


@runtime_checkable
class Reference(Protocol):
    """A reference generator; stateless ones use ``r = ()``."""

    def init(self, t0: Array, y0: Any) -> Any: ...

    def output(self, t: Array, r: Any, y: Any) -> tuple[Any, Signals]: ...

    def derivative(self, t: Array, r: Any, y: Any) -> Any: ...


@runtime_checkable
class Disturbance(Protocol):
    """Exogenous inputs ``w(t)`` (disturbance torques, external forces, ...)."""

    def __call__(self, t: Array) -> Any: ...


@runtime_checkable
class Actuator(Protocol):
    def __call__(self, t: Array, u: Array) -> Array: ...
