"""Quadrotor references: position and yaw with analytic derivatives (quadrotor paper, Sec. 4).

The paper gives neither trajectory numerically (Sec. 4.3 Case 1 "continuous trajectory",
Case 2 "fixed-point tracking" with "suddenly changed reference points"); ours are
documented in docs/assumptions.md (quadrotor_controllers) and parameterised here. Both
blocks are stateless (``r = ()``) and follow :mod:`fixedtime.core.blocks`.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike

from fixedtime.core.fusion import computed_once
from fixedtime.core.pytree import pytree_dataclass
from fixedtime.core.validate import length, nonnegative, require
from fixedtime.plants.actuators import is_concrete
from fixedtime.references.base import TrajectoryReference

__all__ = [
    "QuadrotorReference",
    "QuadrotorSmoothReference",
    "QuadrotorStepReference",
    "quadrotor_tracking_error",
    "wrap_angle",
]


class QuadrotorReference(NamedTuple):
    """eta_d, eta_d', eta_d'' in S_O (m, m/s, m/s^2) and psi_d, psi_d', psi_d'' (rad...)."""

    position: Array
    velocity: Array
    acceleration: Array
    yaw: Array
    yaw_rate: Array
    yaw_acc: Array


def wrap_angle(a: ArrayLike) -> Array:
    """Wrap to [-pi, pi) (yaw errors; the plant integrates psi without wrapping)."""
    return jnp.mod(jnp.asarray(a) + jnp.pi, 2.0 * jnp.pi) - jnp.pi


def quadrotor_tracking_error(ref: QuadrotorReference, y: Any) -> Array:
    """[e_x, e_y, e_z, e_psi] = [eta - eta_d, wrap(psi - psi_d)] (Control Objective, Sec. 2.2)."""
    e_pos = jnp.asarray(y.position) - ref.position
    e_psi = wrap_angle(jnp.asarray(y.euler)[2] - ref.yaw)
    return jnp.concatenate([e_pos, e_psi[None]])


class _QuadrotorTrajectory(TrajectoryReference):
    """Logs eta_d, eta_d', eta_d'' and psi_d of the trajectory."""

    def reference_signals(self, ref: QuadrotorReference) -> dict[str, Array]:
        return {
            "eta_d": ref.position,
            "eta_d_dot": ref.velocity,
            "eta_d_ddot": ref.acceleration,
            "psi_d": jnp.asarray(ref.yaw),
        }


@pytree_dataclass
class QuadrotorSmoothReference(_QuadrotorTrajectory):
    """eta_d = center + amp sin(omega t + phase) per axis, psi_d = yaw_amp sin(yaw_omega t).

    Defaults (ours): a tilted ellipse in x-y (radius 2 m, 0.5 rad/s) with z oscillating by
    0.5 m at 0.4 rad/s and yaw +-0.5 rad at 0.3 rad/s: every axis and the yaw move, peak
    acceleration 0.5 m/s^2 (Assumption 4 bounded, D_eta_d = 0.5 sqrt(2) ~ 0.7 m/s^2).
    eta_d(0) = (0, 2, 1) m, psi_d(0) = 0.
    """

    center: tuple[float, float, float] = (0.0, 0.0, 1.0)  # m
    amp: tuple[float, float, float] = (2.0, 2.0, 0.5)  # m
    omega: tuple[float, float, float] = (0.5, 0.5, 0.4)  # rad/s
    phase: tuple[float, float, float] = (0.0, math.pi / 2, 0.0)  # rad
    yaw_amp: float = 0.5  # rad
    yaw_omega: float = 0.3  # rad/s

    def __post_init__(self) -> None:
        if not is_concrete(self):
            return
        for name in ("center", "amp", "omega", "phase"):
            length(f"QuadrotorSmoothReference.{name}", getattr(self, name), 3, "x, y, z")
        nonnegative("QuadrotorSmoothReference.omega", self.omega)
        nonnegative("QuadrotorSmoothReference.yaw_omega", self.yaw_omega)
        require(
            abs(float(self.yaw_amp)) < math.pi,
            "QuadrotorSmoothReference.yaw_amp",
            f"be below pi in magnitude (got {self.yaw_amp})",
            "Assumption 1 (-pi <= psi <= pi)",
        )

    def trajectory(self, t: ArrayLike) -> QuadrotorReference:
        c, a, w, ph = (
            jnp.asarray(v, dtype=float) for v in (self.center, self.amp, self.omega, self.phase)
        )
        arg = w * t + ph
        s, co = computed_once(jnp.sin(arg), jnp.cos(arg))
        ya, yw = self.yaw_amp, self.yaw_omega
        ys, yc = computed_once(jnp.sin(yw * t), jnp.cos(yw * t))
        return QuadrotorReference(
            position=c + a * s,
            velocity=a * w * co,
            acceleration=-a * w**2 * s,
            yaw=ya * ys,
            yaw_rate=ya * yw * yc,
            yaw_acc=-ya * yw**2 * ys,
        )


@pytree_dataclass
class QuadrotorStepReference(_QuadrotorTrajectory):
    """Piecewise-constant set points: (positions[k], yaws[k]) for times[k] <= t < times[k+1].

    Derivatives are zero (steps are smoothed by the controllers' tracking differentiators,
    eq. 15). A single waypoint is a fixed-point (hover) reference. Defaults (ours): four
    points 1-2 m apart switching at 0, 2.5, 13, 16.5 s, and one yaw step (at 2.5 s): the
    5-10 s window of eq. 31 holds no step (as Table 4's e_p2 ~ 1e-5 m^2 implies), two
    position steps follow the 10 s failure (Table 4's e_psi3 ~ 4e-6 deg^2 rules out yaw
    steps there), and every step has at least 2.5 s (the paper's "within 2 s") to settle.
    """

    times: tuple[float, ...] = (0.0, 2.5, 13.0, 16.5)  # s
    positions: tuple[tuple[float, float, float], ...] = (
        (1.0, 1.0, 1.0),
        (-1.0, 1.0, 2.0),
        (-1.0, -1.0, 1.0),
        (1.0, -1.0, 2.0),
    )  # m
    yaws: tuple[float, ...] = (0.0, 0.5, 0.5, 0.5)  # rad: one yaw step, at 2.5 s

    def __post_init__(self) -> None:
        if not is_concrete(self):
            return
        t = np.atleast_1d(np.asarray(self.times, dtype=float))
        p = np.asarray(self.positions, dtype=float).reshape(-1, 3)
        object.__setattr__(self, "times", tuple(float(v) for v in t))
        object.__setattr__(self, "positions", tuple(tuple(float(v) for v in r) for r in p))
        object.__setattr__(self, "yaws", tuple(float(v) for v in np.atleast_1d(self.yaws)))
        n = len(self.times)
        require(n >= 1, "QuadrotorStepReference.times", "have at least one waypoint")
        require(bool(np.all(np.diff(t) > 0)), "QuadrotorStepReference.times", "increase strictly")
        require(len(self.positions) == n, "QuadrotorStepReference.positions", f"have {n} rows")
        require(len(self.yaws) == n, "QuadrotorStepReference.yaws", f"have {n} values")

    @classmethod
    def hover(
        cls, position: tuple[float, float, float], yaw: float = 0.0
    ) -> QuadrotorStepReference:
        """A fixed point (Sec. 4.2: regulation from different initial positions)."""
        return cls(times=(0.0,), positions=(tuple(position),), yaws=(yaw,))

    def trajectory(self, t: ArrayLike) -> QuadrotorReference:
        times = jnp.asarray(self.times, dtype=float)
        k = jnp.clip(jnp.sum(jnp.asarray(t) >= times) - 1, 0, len(self.times) - 1)
        pos = jnp.asarray(self.positions, dtype=float)[k]
        yaw = jnp.asarray(self.yaws, dtype=float)[k]
        z3, z = jnp.zeros(3), jnp.zeros(())
        return QuadrotorReference(pos, z3, z3, yaw, z, z)
