"""The stateless controller: a static law u = k(t, y, ref) with no internal state."""

from __future__ import annotations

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
