"""The UVMS paper's desired task trajectory (uvms-ftdo-ismc L133).

x_d = 0.5 t, y_d = 2 sin(0.2 t), z_d = -1 + 0.5 cos(0.2 t), psi_d = 0.1 t,
theta1_d = 0.2 sin(0.3 t), theta2_d = 0.1 cos(0.3 t), written per channel as
eta_d,i = offset_i + rate_i t + amplitude_i sin(frequency_i t + phase_i), derivatives
analytic. psi_d is not wrapped (it reaches 2 rad in 20 s; the plant's psi is continuous).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax.numpy as jnp
from jax import Array

from fixedtime.core.fusion import computed_once
from fixedtime.core.pytree import pytree_dataclass
from fixedtime.core.validate import length

_SRC = "uvms-ftdo-ismc L133"
_H = math.pi / 2


class TaskReference(NamedTuple):
    """Desired eta and its first two derivatives (m, rad; m/s, rad/s; m/s^2, rad/s^2)."""

    eta: Array
    eta_dot: Array
    eta_ddot: Array


@pytree_dataclass
class HelixReference:
    """The helical end-effector path with yaw and joint references of L133 (stateless)."""

    offset: tuple[float, ...] = (0.0, 0.0, -1.0, 0.0, 0.0, 0.0)  # m, rad (L133)
    rate: tuple[float, ...] = (0.5, 0.0, 0.0, 0.1, 0.0, 0.0)  # m/s, rad/s (L133)
    amplitude: tuple[float, ...] = (0.0, 2.0, 0.5, 0.0, 0.2, 0.1)  # m, rad (L133)
    frequency: tuple[float, ...] = (0.0, 0.2, 0.2, 0.0, 0.3, 0.3)  # rad/s (L133)
    phase: tuple[float, ...] = (0.0, 0.0, _H, 0.0, 0.0, _H)  # rad (L133; cos = sin + pi/2)

    def __post_init__(self) -> None:
        for name in ("offset", "rate", "amplitude", "frequency", "phase"):
            length(name, getattr(self, name), 6, f"{_SRC} (one per eta channel)")

    def trajectory(self, t: Array) -> TaskReference:
        c, v, a, w, ph = (
            jnp.asarray(x, dtype=float)
            for x in (self.offset, self.rate, self.amplitude, self.frequency, self.phase)
        )
        sin, cos = computed_once(jnp.sin(w * t + ph), jnp.cos(w * t + ph))
        return TaskReference(
            eta=c + v * t + a * sin,
            eta_dot=v + a * w * cos,
            eta_ddot=-a * w**2 * sin,
        )

    def init(self, t0: Array, y0: object) -> tuple:
        return ()

    def output(self, t: Array, r: tuple, y: object) -> tuple[TaskReference, dict[str, Array]]:
        ref = self.trajectory(t)
        return ref, {"eta_des": ref.eta, "eta_dot_des": ref.eta_dot}

    def derivative(self, t: Array, r: tuple, y: object) -> tuple:
        return ()
