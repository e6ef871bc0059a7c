"""The formation paper's external disturbances Gamma_d,i(t), eq. 84.

Zhang, Ye, Liu, Sun, J. Franklin Inst. 2017 (spacecraft formation on SE(3); the paper
claims practical finite-time convergence, not fixed-time), Sec. 4, eq. 84: for follower
i = 1..n, in its body frame, angular first as Gamma = [tau_d; u_d]::

    tau_d = 0.005 [ sin(0.2 t + i),  cos(0.25 t + i), -sin(0.15 t + i)] N m
    u_d   = 0.05  [ sin(0.1 t + i),  cos(0.15 t + i), -sin(0.2 t + i)]  N

The phase offset i is in radians (the follower's 1-based index). Amplitudes and angular
frequencies (rad/s) are fields, so ``replace(d, torque_amplitude=0.0)`` switches a part off.
"""

from __future__ import annotations

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from fixedtime.core.pytree import pytree_dataclass, static_field
from fixedtime.core.validate import length, nonnegative, positive, require

_SRC = "formation paper, eq. 84"


@pytree_dataclass
class FormationDisturbance:
    """Gamma_d(t) of eq. 84 for every follower: ``d(t)`` has shape (n_followers, 6)."""

    n_followers: int = static_field(default=4)  # Sec. 4: four followers
    torque_amplitude: float = 0.005  # N m, eq. 84
    force_amplitude: float = 0.05  # N, eq. 84
    # rad/s, eq. 84, components tau_x, tau_y, tau_z, u_x, u_y, u_z
    frequencies: tuple[float, ...] = (0.2, 0.25, 0.15, 0.1, 0.15, 0.2)
    # rad, ours (Monte Carlo): added to eq. 84's phase i, one 6-vector per follower; () = none
    phase_shift: tuple[tuple[float, ...], ...] = ()

    def __post_init__(self) -> None:
        require(
            isinstance(self.n_followers, int) and self.n_followers >= 1,
            "FormationDisturbance.n_followers",
            f"be a positive integer (got {self.n_followers!r})",
            _SRC,
        )
        nonnegative("FormationDisturbance.torque_amplitude", self.torque_amplitude, _SRC)
        nonnegative("FormationDisturbance.force_amplitude", self.force_amplitude, _SRC)
        length("FormationDisturbance.frequencies", self.frequencies, 6, _SRC)
        positive("FormationDisturbance.frequencies", self.frequencies, _SRC)
        if len(self.phase_shift):
            require(
                len(self.phase_shift) == self.n_followers
                and all(len(r) == 6 for r in self.phase_shift),
                "FormationDisturbance.phase_shift",
                f"hold one 6-vector per follower ({self.n_followers})",
                "Monte Carlo phases",
            )

    def __call__(self, t: ArrayLike) -> Array:
        t = jnp.asarray(t, dtype=jnp.float64)
        i = jnp.arange(1, self.n_followers + 1, dtype=jnp.float64)[:, None]
        arg = jnp.asarray(self.frequencies, dtype=jnp.float64)[None, :] * t + i
        if len(self.phase_shift):
            arg = arg + jnp.asarray(self.phase_shift, dtype=jnp.float64)
        shape = jnp.stack(
            [
                jnp.sin(arg[:, 0]),
                jnp.cos(arg[:, 1]),
                -jnp.sin(arg[:, 2]),
                jnp.sin(arg[:, 3]),
                jnp.cos(arg[:, 4]),
                -jnp.sin(arg[:, 5]),
            ],
            axis=-1,
        )
        amp = jnp.array([self.torque_amplitude] * 3 + [self.force_amplitude] * 3)
        return shape * amp


def zero_formation_disturbance(n_followers: int = 4) -> FormationDisturbance:
    """No disturbance (both amplitudes zero)."""
    return FormationDisturbance(n_followers, torque_amplitude=0.0, force_amplitude=0.0)
