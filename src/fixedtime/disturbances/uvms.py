"""The UVMS paper's disturbance (uvms-ftdo-ismc L134) and the Monte Carlo sampler.

L134: d(t) = [2 sin(0.5t), 1.5 cos(0.3t), sin(0.4t), 0.5 sin(0.6t), 0.8 cos(0.2t),
0.6 sin(0.25t)]^T, channel order of eta. Written d_i = a_i sin(w_i t + phi_i) (cos is
phase pi/2). Where it enters (task-space acceleration by default, or generalized forces)
is the plant's ``disturbance_input`` key (:class:`fixedtime.plants.uvms.Uvms`).

:func:`sample_uvms_params`: one Monte Carlo trial's true plant and disturbance (beyond the
paper): every Table 1 hydrodynamic coefficient and mass times U(0.8, 1.2),
independently, and the six disturbance phases shifted by U(0, 2 pi); the controller keeps
the nominal model.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
from jax import Array

from fixedtime.core.fusion import computed_once
from fixedtime.core.pytree import pytree_dataclass, replace
from fixedtime.core.validate import length, nonnegative, require
from fixedtime.plants.uvms import UvmsParams

_SRC = "uvms-ftdo-ismc L134"
_H = math.pi / 2


@pytree_dataclass
class UvmsDisturbance:
    """d_i(t) = amplitude_i sin(frequency_i t + phase_i); defaults L134 (m/s^2, rad/s^2 in
    task space; N, N m if the plant takes it as generalized forces)."""

    amplitude: tuple[float, ...] = (2.0, 1.5, 1.0, 0.5, 0.8, 0.6)  # L134
    frequency: tuple[float, ...] = (0.5, 0.3, 0.4, 0.6, 0.2, 0.25)  # rad/s, L134
    phase: tuple[float, ...] = (0.0, _H, 0.0, 0.0, _H, 0.0)  # rad, L134 (cos = sin + pi/2)

    def __post_init__(self) -> None:
        for name in ("amplitude", "frequency", "phase"):
            length(name, getattr(self, name), 6, f"{_SRC} (one per eta channel)")
        nonnegative("frequency", self.frequency, _SRC)

    def __call__(self, t: Array) -> Array:
        a, w, ph = (
            jnp.asarray(v, dtype=float) for v in (self.amplitude, self.frequency, self.phase)
        )
        return a * computed_once(jnp.sin(w * t + ph))[0]


SCALE_LOW, SCALE_HIGH = 0.8, 1.2  # true plant coefficients x U(0.8, 1.2)


def sample_uvms_params(
    nominal: UvmsParams,
    rng: np.random.Generator,
    disturbance: UvmsDisturbance | None = None,
    scale_inertias: bool = False,
    low: float = SCALE_LOW,
    high: float = SCALE_HIGH,
) -> tuple[UvmsParams, UvmsDisturbance]:
    """(true plant parameters, disturbance) of one Monte Carlo trial; pure given ``rng``.

    Every mass (m_v, m_1, m_2) and Table 1 hydrodynamic coefficient (six added masses, four
    linear and four quadratic damping coefficients) is multiplied by its own U(low, high);
    ``scale_inertias`` also scales I_z, I_1, I_2 (drawn always, so the other draws do not
    depend on it). Each disturbance phase gets + U(0, 2 pi). Draw order is fixed:
    masses (3), added mass (6), linear (4), quadratic (4), inertias (3), phases (6).
    """
    require(0 < low <= high, "low, high", f"satisfy 0 < low <= high (got {low}, {high})")
    dist = UvmsDisturbance() if disturbance is None else disturbance
    f = rng.uniform(low, high, size=20)
    ph = rng.uniform(0.0, 2 * math.pi, size=6)

    def scaled(values: tuple[float, ...], k: np.ndarray) -> tuple[float, ...]:
        return tuple(float(v) * float(s) for v, s in zip(values, k, strict=True))

    true = replace(
        nominal,
        m_vehicle=float(nominal.m_vehicle) * float(f[0]),
        m_links=scaled(nominal.m_links, f[1:3]),
        added_mass=scaled(nominal.added_mass, f[3:9]),
        linear_damping=scaled(nominal.linear_damping, f[9:13]),
        quadratic_damping=scaled(nominal.quadratic_damping, f[13:17]),
    )
    if scale_inertias:
        true = replace(
            true,
            I_vehicle=float(nominal.I_vehicle) * float(f[17]),
            I_links=scaled(nominal.I_links, f[18:20]),
        )
    phases = tuple(float(p0 + p) for p0, p in zip(dist.phase, ph, strict=True))
    return true, replace(dist, phase=phases)
