"""The space manipulator paper's disturbances (space-manipulator-dobftsmc, Sec. 4, 4.3).

* Sec. 4 (Tables 4-6, Figs. 6-10): d(t) = [0.03 sin t, 0.03 sin 2t, 0.01 sin t,
  0.01 sin 2t, 0.02 sin t, 0.01 sin 3t, 0.02 sin 3t]^T N m.
* Sec. 4.3 (Monte Carlo, Figs. 11-14): d(t) = g [0.03 cos t, 0.01 cos 2t, 0.01 sin 2t,
  0.03 sin t, 0.02 + 0.01 phi_d(t), 0.01 phi_d(t), 0.01]^T N m with g = 2 N(0, 1) - 1 drawn
  once per trial and the Weierstrass-type phi_d(t) = sum_{r=0}^{N} b^{-r v_c} sin(b^r t),
  N = 200, b = 6, v_c = 0.7.

Both are one block, :class:`SpaceDisturbance` (same pytree shapes, so a Sec. 4 and a
Sec. 4.3 closed loop share one compiled program). phi_d is truncated where its terms
oscillate faster than the integration step resolves (:func:`kept_terms`); what is
dropped is bounded in amplitude by :func:`dropped_amplitude` (about 2.7e-3 at dt = 1 ms,
i.e. at most 2.7e-5 N m on channel 5 and 6 before the factor g).
"""

from __future__ import annotations

import math

import jax.numpy as jnp
from jax import Array

from fixedtime.core.fusion import computed_once
from fixedtime.core.pytree import pytree_dataclass
from fixedtime.core.validate import length, positive, require

N_JOINTS = 7


def kept_terms(N: int, b: float, dt: float, limit: float = math.pi) -> int:
    """Number of terms r = 0..N of phi_d kept: those with b^r dt <= ``limit`` (rad per step;
    pi is the Nyquist limit of the step dt)."""
    positive("dt", dt, "integration step")
    positive("limit", limit, "truncation limit (rad per step)")
    require(b > 1, "b", f"exceed 1 (got {b})", "Sec. 4.3")
    r_max = math.floor(math.log(limit / dt) / math.log(b) + 1e-12)
    return max(0, min(int(N), r_max) + 1)


def dropped_amplitude(N: int, b: float, v_c: float, n_kept: int) -> float:
    """sum_{r = n_kept}^{N} b^{-r v_c}: the bound on |phi_d - phi_d truncated| for all t."""
    ratio = b ** (-v_c)
    if n_kept > N:
        return 0.0
    return ratio**n_kept * (1 - ratio ** (N + 1 - n_kept)) / (1 - ratio)


@pytree_dataclass
class Weierstrass:
    """phi(t) = sum_r amplitude_r sin(frequency_r t) (the kept terms of phi_d, Sec. 4.3).

    Build it with :func:`weierstrass`; ``dropped`` is the amplitude bound of the rest."""

    amplitude: tuple[float, ...] = (1.0,)
    frequency: tuple[float, ...] = (1.0,)  # rad/s
    dropped: float = 0.0

    def __call__(self, t: Array) -> Array:
        a = jnp.asarray(self.amplitude, dtype=float)
        w = jnp.asarray(self.frequency, dtype=float)
        return jnp.sum(a * jnp.sin(w * t))


def weierstrass(
    N: int = 200, b: float = 6.0, v_c: float = 0.7, dt: float = 1e-3, limit: float = math.pi
) -> Weierstrass:
    """phi_d of Sec. 4.3 truncated to the terms with b^r dt <= limit (:func:`kept_terms`)."""
    require(int(N) >= 0, "N", f"be >= 0 (got {N})", "Sec. 4.3")
    positive("v_c", v_c, "Sec. 4.3")
    n = kept_terms(N, b, dt, limit)
    require(n >= 1, "limit", f"keep at least the r = 0 term (b^0 dt = {dt} > {limit})")
    r = range(n)
    return Weierstrass(
        amplitude=tuple(float(b ** (-k * v_c)) for k in r),
        frequency=tuple(float(b**k) for k in r),
        dropped=dropped_amplitude(N, b, v_c, n),
    )


@pytree_dataclass
class SpaceDisturbance:
    """d_i(t) = gain (A_i sin(w_i t + p_i) + c_i + k_i phi(t)), N m, one term per joint."""

    amplitude: tuple[float, ...]  # N m
    frequency: tuple[float, ...]  # rad/s
    phase: tuple[float, ...]  # rad
    offset: tuple[float, ...] = (0.0,) * N_JOINTS  # N m
    phi_weight: tuple[float, ...] = (0.0,) * N_JOINTS  # N m per unit phi
    gain: float = 1.0  # Sec. 4.3: 2 N(0, 1) - 1 per trial; 1 in Sec. 4
    phi: Weierstrass = Weierstrass()

    def __post_init__(self) -> None:
        n = len(self.amplitude)
        for name in ("frequency", "phase", "offset", "phi_weight"):
            length(name, getattr(self, name), n, "one per joint")

    def __call__(self, t: Array) -> Array:
        v = lambda x: jnp.asarray(x, dtype=float)  # noqa: E731
        d = v(self.amplitude) * jnp.sin(v(self.frequency) * t + v(self.phase))
        d = self.gain * (d + v(self.offset) + v(self.phi_weight) * self.phi(t))
        return computed_once(d)[0]


def sec4_disturbance(dt: float = 1e-3, limit: float = math.pi) -> SpaceDisturbance:
    """d(t) of Sec. 4 (phi carried with zero weight so shapes match Sec. 4.3's)."""
    return SpaceDisturbance(
        amplitude=(0.03, 0.03, 0.01, 0.01, 0.02, 0.01, 0.02),
        frequency=(1.0, 2.0, 1.0, 2.0, 1.0, 3.0, 3.0),
        phase=(0.0,) * N_JOINTS,
        phi=weierstrass(dt=dt, limit=limit),
    )


def sec43_disturbance(
    gain: float,
    dt: float = 1e-3,
    N: int = 200,
    b: float = 6.0,
    v_c: float = 0.7,
    limit: float = math.pi,
) -> SpaceDisturbance:
    """d(t) of Sec. 4.3 with the trial's factor ``gain`` = 2 N(0, 1) - 1 (cos = sin + pi/2)."""
    h = math.pi / 2
    return SpaceDisturbance(
        amplitude=(0.03, 0.01, 0.01, 0.03, 0.0, 0.0, 0.0),
        frequency=(1.0, 2.0, 2.0, 1.0, 0.0, 0.0, 0.0),
        phase=(h, h, 0.0, 0.0, 0.0, 0.0, 0.0),
        offset=(0.0, 0.0, 0.0, 0.0, 0.02, 0.0, 0.01),
        phi_weight=(0.0, 0.0, 0.0, 0.0, 0.01, 0.01, 0.0),
        gain=float(gain),
        phi=weierstrass(N, b, v_c, dt, limit),
    )


def no_disturbance(dt: float = 1e-3, limit: float = math.pi) -> SpaceDisturbance:
    """d = 0 (same shapes)."""
    return SpaceDisturbance((0.0,) * 7, (0.0,) * 7, (0.0,) * 7, phi=weierstrass(dt=dt, limit=limit))
