"""Mix-ins that supply parts of the controller contract (:mod:`fixedtime.core.blocks`)
from the part a law defines: no state at all, or one fused evaluation of output and state."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from jax import Array


class StatelessController:
    """Mix-in for a control law without internal state (z = ()): ``init`` and
    ``derivative`` of the controller contract (:mod:`fixedtime.core.blocks`) both give
    ``()``; the class defines ``output``."""

    def init(self, t0: Array, y0: Any, ref0: Any) -> tuple:
        return ()

    def derivative(self, t: Array, z: tuple, y: Any, ref: Any, u_applied: Array) -> tuple:
        return ()


def _parts_of(fused: str) -> tuple[Callable[..., Any], Callable[..., Any]]:
    """``output`` and the state method (``derivative`` or ``update``) of a law whose method
    ``fused(t, z, y, ref)`` returns ``(u, signals, state_of(u_applied))``."""

    def output(self: Any, t: Array, z: Any, y: Any, ref: Any) -> tuple[Array, dict[str, Array]]:
        u, signals, _ = getattr(self, fused)(t, z, y, ref)
        return u, signals

    def state(self: Any, t: Array, z: Any, y: Any, ref: Any, u_applied: Array) -> Any:
        return getattr(self, fused)(t, z, y, ref)[2](u_applied)

    return output, state


class OutputFromRate:
    """Mix-in for a continuous-time law that defines ``output_and_rate(t, z, y, ref) ->
    (u, signals, rate)``: ``output`` and ``derivative`` are its parts."""

    output, derivative = _parts_of("output_and_rate")


class OutputFromUpdate:
    """Mix-in for a sampled-data law that defines ``output_and_update(t, z, y, ref) ->
    (u, signals, next_state)``: ``output`` and ``update`` are its parts."""

    output, update = _parts_of("output_and_update")
