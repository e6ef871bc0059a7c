"""Baselines of the UVMS comparison (uvms-ftdo-ismc L138, Table 3): NTSMC and BSMC.

The paper names "a standard Non-singular Terminal SMC (NTSMC)" and "a Backstepping SMC
(BSMC)" and gives no law, gain or reference. Both run in task space on the same nominal
model as FTDO-ISMC, with no observer (Table 3: BSMC lacks "explicit disturbance
estimation"); e1 = eta - eta_d, e2 = eta' - eta_d', per channel, and
tau = G^-1 (a - F) = J^T (M_eta a + h_eta) for a commanded eta'' = a
(:func:`fixedtime.plants.uvms.task_torque`):

* NTSMC: Feng, Yu & Man (Automatica 2002), the shared :mod:`fixedtime.controllers.tsm`
  core: s = e1 + beta^-1 sig^(p/q)(e2), a = eta_d'' - beta (q/p) sig^(2-p/q)(e2) - K sw(s)
  (the switching acceleration premultiplied by the inertia, as in the arm's TSM).
* BSMC: two-step backstepping with a sliding variable in the second step,
  alpha = eta_d' - c1 e1, s = eta' - alpha = e2 + c1 e1, V = 1/2 e1^T e1 + 1/2 s^T s,
  a = eta_d'' - c1 e2 - e1 - c2 s - K sw(s), so V' = -c1 |e1|^2 - c2 |s|^2 - K s^T sw(s)
  + s^T d (V' <= -c1 |e1|^2 - c2 |s|^2 with sw = sign and K >= max_i sup |d_i|).

sw(s) = sat(s / Phi) (boundary layer, default) or sign(s) (``switching="sign"``).

Gains (docs/assumptions.md, UVMS), by one fairness rule stated before any comparison and
never looking at Table 3: K = 2.5 > max_i sup|d_i| = 2 (L134) for both, Phi = 0.05 for both,
c2 = k1 = 8 (Table 2's linear reaching gain), p/q = 5/3 (Feng-Yu-Man's example); the one
remaining gain of each law (beta, c1) is set so that its nominal error dynamics (exact
model, d = 0, e1(0) = 1, e2(0) = 0 in a channel) reach |e1| < 1 cm at the same time as
FTDO-ISMC's under Table 2 (3.05 s, RK4 at 1 ms). That gives beta = 0.585 and c1 = 1.53
(from 0.2 m: 1.28, 1.32, 1.97 s; from 2 m: 3.77, 4.24, 3.51 s for FTDO-ISMC, NTSMC, BSMC).
"""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp
from jax import Array

from fixedtime.controllers.contract import StatelessController
from fixedtime.controllers.tsm import (
    TSMGains,
    check_switching,
    switching_function,
    tsm_equivalent_acceleration,
    tsm_errors,
)
from fixedtime.core.blocks import SignalInfo
from fixedtime.core.pytree import pytree_dataclass, static_field
from fixedtime.core.validate import length, nonnegative, positive
from fixedtime.plants.uvms import UvmsMeasurement, UvmsParams, task_terms, task_torque
from fixedtime.references.uvms import TaskReference

__all__ = ["BSMCGains", "UvmsBSMC", "UvmsNTSMC", "ntsmc_gains"]

_ETA = ("x", "y", "z", "psi", "theta1", "theta2")
_FAIR = "docs/assumptions.md (UVMS, fairness rule)"

SWITCH_GAIN = 2.5  # m/s^2, rad/s^2: > max_i sup |d_i| = 2 of L134 (both baselines; ours)
BOUNDARY_LAYER = 0.05  # Phi, m/s (NTSMC: m) (both baselines; ours)
NTSMC_BETA = 0.585  # 1/s^(...) fairness rule: nominal 1 m -> 1 cm in 3.05 s (ours)
BSMC_C1 = 1.53  # 1/s, fairness rule: nominal 1 m -> 1 cm in 3.05 s (ours)
BSMC_C2 = 8.0  # 1/s, = Table 2's k1 (ours)


def ntsmc_gains(
    beta: float = NTSMC_BETA, K: float = SWITCH_GAIN, p: int = 5, q: int = 3
) -> TSMGains:
    """The UVMS NTSMC's Feng-Yu-Man gains (fairness rule; module docstring)."""
    return TSMGains(p=p, q=q, beta=beta, K=(float(K),) * 6)


@pytree_dataclass
class UvmsNTSMC(StatelessController):
    """Feng-Yu-Man NTSMC in task space (shared TSM core); stateless, no observer."""

    gains: TSMGains = ntsmc_gains()
    model: UvmsParams = UvmsParams()  # nominal model (same as FTDO-ISMC's)
    switching: str = static_field(default="sat")  # "sat" (boundary layer) or "sign"
    boundary_layer: float = BOUNDARY_LAYER  # Phi (ours)

    signal_info: ClassVar[dict[str, SignalInfo]] = {
        "s": SignalInfo("m, rad", _ETA, "terminal sliding variable s = e1 + sig^(p/q)(e2)/beta"),
        "e_dot": SignalInfo("m/s, rad/s", _ETA, "velocity error e2"),
    }

    def __post_init__(self) -> None:
        length("K", self.gains.K, 6, "one switching gain per eta channel")
        check_switching(self.switching, self.boundary_layer, "boundary_layer")

    def output(
        self, t: Array, z: tuple, y: UvmsMeasurement, ref: TaskReference
    ) -> tuple[Array, dict[str, Array]]:
        g = self.gains
        e1, e2, s = tsm_errors(g, y.eta, y.eta_dot, ref.eta, ref.eta_dot)
        sw = switching_function(self.switching, self.boundary_layer)(s)
        a = tsm_equivalent_acceleration(g, e2, jnp.asarray(ref.eta_ddot))
        a = a - jnp.asarray(g.K) * sw  # tau = J^T (M_eta (a - K sw) + h_eta)
        tau = task_torque(task_terms(self.model, y.q, y.nu), a)
        return tau, {"s": s, "e_dot": e2}


@pytree_dataclass
class BSMCGains:
    """Backstepping SMC gains (none in the paper; fairness rule, module docstring)."""

    c1: float | tuple[float, ...] = BSMC_C1  # 1/s, first step alpha = eta_d' - c1 e1
    c2: float | tuple[float, ...] = BSMC_C2  # 1/s, = Table 2's k1
    K: float | tuple[float, ...] = SWITCH_GAIN  # m/s^2, > max_i sup |d_i| (L134)

    def __post_init__(self) -> None:
        positive("c1", self.c1, _FAIR)
        positive("c2", self.c2, _FAIR)
        nonnegative("K", self.K, f"{_FAIR} (robustness needs K >= max_i sup|d_i|)")


@pytree_dataclass
class UvmsBSMC(StatelessController):
    """Backstepping sliding mode control in task space; stateless, no observer."""

    gains: BSMCGains = BSMCGains()
    model: UvmsParams = UvmsParams()  # nominal model (same as FTDO-ISMC's)
    switching: str = static_field(default="sat")  # "sat" (boundary layer) or "sign"
    boundary_layer: float = BOUNDARY_LAYER  # Phi, m/s (ours)

    signal_info: ClassVar[dict[str, SignalInfo]] = {
        "s": SignalInfo("m/s, rad/s", _ETA, "backstepping sliding variable s = e2 + c1 e1"),
        "e_dot": SignalInfo("m/s, rad/s", _ETA, "velocity error e2"),
    }

    def __post_init__(self) -> None:
        check_switching(self.switching, self.boundary_layer, "boundary_layer")

    def output(
        self, t: Array, z: tuple, y: UvmsMeasurement, ref: TaskReference
    ) -> tuple[Array, dict[str, Array]]:
        g = self.gains
        c1, c2, K = (jnp.asarray(v, dtype=float) for v in (g.c1, g.c2, g.K))
        e1 = jnp.asarray(y.eta) - jnp.asarray(ref.eta)
        e2 = jnp.asarray(y.eta_dot) - jnp.asarray(ref.eta_dot)
        s = e2 + c1 * e1
        sw = switching_function(self.switching, self.boundary_layer)(s)
        a = jnp.asarray(ref.eta_ddot) - c1 * e2 - e1 - c2 * s - K * sw
        tau = task_torque(task_terms(self.model, y.q, y.nu), a)
        return tau, {"s": s, "e_dot": e2}
