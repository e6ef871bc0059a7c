"""The stateless reference: a desired trajectory r(t) with no state of its own.

A block that mixes in :class:`TrajectoryReference` defines ``trajectory(t)`` (the
desired values at time ``t``) and ``reference_signals(ref)`` (what is logged of them);
the mixin supplies the reference contract of :mod:`fixedtime.core.blocks` with ``r = ()``.
"""

from __future__ import annotations

from typing import Any

from jax import Array


class TrajectoryReference:
    """``init`` -> ``()``, ``output`` -> ``(trajectory(t), reference_signals(...))``,
    ``derivative`` -> ``()``: a reference given in closed form as a function of time."""

    def trajectory(self, t: Array) -> Any:
        raise NotImplementedError

    def reference_signals(self, ref: Any) -> dict[str, Array]:
        raise NotImplementedError

    def init(self, t0: Array, y0: object) -> tuple:
        return ()

    def output(self, t: Array, r: tuple, y: object) -> tuple[Any, dict[str, Array]]:
        ref = self.trajectory(t)
        return ref, self.reference_signals(ref)

    def derivative(self, t: Array, r: tuple, y: object) -> tuple:
        return ()
