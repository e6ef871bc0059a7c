"""Stateless desired joint trajectories with analytic derivatives.

Each block follows the reference contract of :mod:`fixedtime.core.blocks` with ``r = ()``
and returns a :class:`~fixedtime.references.joint.JointReference` (q, q', q'').
"""

from __future__ import annotations

import jax.numpy as jnp
from jax import Array

from fixedtime.core.fusion import computed_once
from fixedtime.core.pytree import pytree_dataclass
from fixedtime.core.validate import length, nonnegative, require
from fixedtime.references.base import TrajectoryReference
from fixedtime.references.joint import JointReference


def _vec(x: tuple[float, ...]) -> Array:
    return jnp.asarray(x, dtype=float)


class _JointTrajectory(TrajectoryReference):
    """Logs q_des, the desired joint angles."""

    def reference_signals(self, ref: JointReference) -> dict[str, Array]:
        return {"q_des": ref.q}


@pytree_dataclass
class ArmExponentialReference(_JointTrajectory):
    """q_d(t) = offset + a e^{-rate_a t} + b e^{-rate_b t}, per joint (arm paper, Sec. IV-B).

    Defaults are the interaction study's trajectory::

        q_d1 = 1.25 - (7/5) e^{-t} + (7/20) e^{-4t}
        q_d2 = 1.25 +       e^{-t} - (1/4)  e^{-4t}

    so q_d(0) = (0.2, 2.0) rad, q_d'(0) = 0 and q_d -> (1.25, 1.25) rad. ``t`` is the
    simulation time (the paper starts at t = 0).
    """

    offset: tuple[float, ...] = (1.25, 1.25)  # rad, Sec. IV-B
    a: tuple[float, ...] = (-7 / 5, 1.0)  # rad, coefficient of e^{-rate_a t}, Sec. IV-B
    rate_a: float = 1.0  # 1/s, Sec. IV-B
    b: tuple[float, ...] = (7 / 20, -1 / 4)  # rad, coefficient of e^{-rate_b t}, Sec. IV-B
    rate_b: float = 4.0  # 1/s, Sec. IV-B

    def __post_init__(self) -> None:
        n = len(self.offset)
        length("a", self.a, n, "one coefficient per joint (Sec. IV-B)")
        length("b", self.b, n, "one coefficient per joint (Sec. IV-B)")
        nonnegative("rate_a", self.rate_a, "Sec. IV-B")
        nonnegative("rate_b", self.rate_b, "Sec. IV-B")

    def trajectory(self, t: Array) -> JointReference:
        """q_d, q_d', q_d'' at time t (exact derivatives)."""
        ea, eb = jnp.exp(-self.rate_a * t), jnp.exp(-self.rate_b * t)
        a, b = _vec(self.a) * ea, _vec(self.b) * eb
        q = _vec(self.offset) + a + b
        qd = -self.rate_a * a - self.rate_b * b
        qdd = self.rate_a**2 * a + self.rate_b**2 * b
        return JointReference(q, qd, qdd)


@pytree_dataclass
class SinusoidalJointReference(_JointTrajectory):
    """q_d,i(t) = offset_i + amplitude_i sin(frequency_i t + phase_i).

    ``frequency`` is an angular frequency in rad/s (sin(0.5 t) has frequency 0.5), not Hz.
    """

    offset: tuple[float, ...] = (0.0, 0.0)  # rad
    amplitude: tuple[float, ...] = (0.5, 0.5)  # rad
    frequency: tuple[float, ...] = (1.0, 1.0)  # rad/s (angular)
    phase: tuple[float, ...] = (0.0, 0.0)  # rad

    def __post_init__(self) -> None:
        n = len(self.offset)
        require(n > 0, "offset", "have at least one joint")
        length("amplitude", self.amplitude, n, "one per joint")
        length("frequency", self.frequency, n, "one per joint")
        length("phase", self.phase, n, "one per joint")
        nonnegative("frequency", self.frequency)

    def trajectory(self, t: Array) -> JointReference:
        """q_d, q_d', q_d'' at time t (exact derivatives)."""
        w, amp = _vec(self.frequency), _vec(self.amplitude)
        arg = w * t + _vec(self.phase)
        s, c = computed_once(jnp.sin(arg), jnp.cos(arg))
        return JointReference(_vec(self.offset) + amp * s, amp * w * c, -amp * w**2 * s)
