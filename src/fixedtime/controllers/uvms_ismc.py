"""FTDO-ISMC: fixed-time disturbance observer plus integral sliding mode (uvms-ftdo-ismc L53-L79).

Task space, element-wise, diagonal gains stored as diagonals; e1 = eta - eta_d,
e2 = eta' - eta_d' (L56)::

    s    = e2 + I,   I' = beta1 sig^a1(e1) + beta2 sig^a2(e2),   I(0) = 0             (L71)
    tau  = G^-1 [-F + eta_d'' - beta1 sig^a1(e1) - beta2 sig^a2(e2) - z2
                 - k1 s - k2 sig^mu1(s) - k3 sig^mu2(s)]                               (L78)
    phi  = F + G tau_applied - eta_d''                                                 (L66)
    (z1, z2)' = FTDO(z1 - e2, phi)                                                     (L64-L65)

F, G are the controller's nominal model (G^-1 (a - F) = M J^-1 (a - J' nu) + b,
:func:`fixedtime.plants.uvms.task_torque`). With the exact model the loop is
s' = -k1 s - k2 sig^mu1(s) - k3 sig^mu2(s) + (d - z2) per channel, independent of M, C, D,
g and J (notes Sec. 1.8). s(0) = e2(0): the paper does not subtract e2(0) as classical
integral sliding mode would, so there is a reaching phase (followed as printed).
Controller state z = (I, FTDO state); z1(0) = e2(0), z2(0) = 0 (not given; ours).
"""

from __future__ import annotations

from typing import ClassVar, NamedTuple

import jax.numpy as jnp
from jax import Array

from fixedtime.controllers.contract import OutputFromRate
from fixedtime.core.blocks import SignalInfo
from fixedtime.core.functions import sig
from fixedtime.core.pytree import pytree_dataclass, static_field
from fixedtime.core.validate import in_open, positive, require
from fixedtime.observers.ftdo import FTDO, FTDOState
from fixedtime.plants.uvms import (
    UvmsMeasurement,
    UvmsParams,
    apply_G,
    task_terms,
    task_torque,
)
from fixedtime.references.uvms import TaskReference

__all__ = ["IsmcGains", "IsmcState", "UvmsFtdoIsmc", "validate_lemma2"]

_SRC = "uvms-ftdo-ismc Table 2"
_ETA = ("x", "y", "z", "psi", "theta1", "theta2")


def validate_lemma2(alpha1: float, alpha2: float, source: str = "Lemma 2 (L26-L28)") -> None:
    """alpha1 in (0, 1) and alpha2 = 2 alpha1 / (1 + alpha1) (relative tolerance 1e-12)."""
    in_open("alpha1", alpha1, 0.0, 1.0, source)
    want = 2 * float(alpha1) / (1 + float(alpha1))
    require(
        abs(float(alpha2) - want) <= 1e-12 * want,
        "alpha2",
        f"equal 2 alpha1 / (1 + alpha1) = {want!r} (got {alpha2!r})",
        source,
    )


@pytree_dataclass
class IsmcGains:
    """Surface and reaching-law gains of L71 and L78; defaults Table 2 (L125-L130)."""

    beta1: float | tuple[float, ...] = 2.0  # Table 2 beta_1 = diag(2, ..., 2)
    beta2: float | tuple[float, ...] = 2.0  # Table 2 beta_2 = diag(2, ..., 2)
    alpha1: float = static_field(default=0.5)  # Table 2; Lemma 2: in (0, 1)
    alpha2: float = static_field(default=2.0 / 3.0)  # Table 2; Lemma 2: 2 a1 / (1 + a1)
    k1: float | tuple[float, ...] = 8.0  # Table 2 k_1 = diag(8, ..., 8)
    k2: float | tuple[float, ...] = 3.0  # Table 2 k_2 = diag(3, ..., 3)
    k3: float | tuple[float, ...] = 3.0  # Table 2 k_3 = diag(3, ..., 3)
    mu1: float = static_field(default=0.8)  # Table 2; in (0, 1) (L78)
    mu2: float = static_field(default=1.2)  # Table 2; > 1 (L78)

    def __post_init__(self) -> None:
        for name in ("beta1", "beta2", "k1", "k2", "k3"):
            positive(name, getattr(self, name), f"{_SRC} (positive definite diagonal, L71/L78)")
        validate_lemma2(self.alpha1, self.alpha2)
        in_open("mu1", self.mu1, 0.0, 1.0, "L78 (0 < mu1 < 1)")
        require(float(self.mu2) > 1.0, "mu2", f"be > 1 (got {self.mu2})", "L78 (mu2 > 1)")


class IsmcState(NamedTuple):
    """Controller state: the surface integral I (L71) and the FTDO state (z1, z2)."""

    integral: Array
    observer: FTDOState


@pytree_dataclass
class UvmsFtdoIsmc(OutputFromRate):
    """FTDO-ISMC of L53-L79 on the UVMS task space; ``model`` is the nominal plant."""

    gains: IsmcGains = IsmcGains()
    observer: FTDO = FTDO()
    model: UvmsParams = UvmsParams()  # the controller's F, G (nominal; L51 "known dynamics")
    z2_0: float | tuple[float, ...] = 0.0  # initial estimate z2(0) (ours: no prior knowledge)

    signal_info: ClassVar[dict[str, SignalInfo]] = {
        "s": SignalInfo("m/s, rad/s", _ETA, "integral sliding variable s (L71)"),
        "z1": SignalInfo("m/s, rad/s", _ETA, "FTDO estimate z1 of e2 (L62)"),
        "z2": SignalInfo("m/s^2, rad/s^2", _ETA, "FTDO disturbance estimate z2 of d (L62)"),
        "e_dot": SignalInfo("m/s, rad/s", _ETA, "velocity error e2 = eta' - eta_d' (L56)"),
        "integral": SignalInfo("m/s, rad/s", _ETA, "surface integral I (L71)"),
    }

    def init(self, t0: Array, y0: UvmsMeasurement, ref0: TaskReference) -> IsmcState:
        e2 = jnp.asarray(y0.eta_dot) - jnp.asarray(ref0.eta_dot)
        return IsmcState(jnp.zeros_like(e2), self.observer.init(e2, self.z2_0))

    def output_and_rate(self, t: Array, z: IsmcState, y: UvmsMeasurement, ref: TaskReference):
        g = self.gains
        e1 = jnp.asarray(y.eta) - jnp.asarray(ref.eta)
        e2 = jnp.asarray(y.eta_dot) - jnp.asarray(ref.eta_dot)
        s = e2 + z.integral
        rate_I = jnp.asarray(g.beta1) * sig(e1, g.alpha1) + jnp.asarray(g.beta2) * sig(e2, g.alpha2)
        z2 = z.observer.z2
        reach = jnp.asarray(g.k1) * s + jnp.asarray(g.k2) * sig(s, g.mu1)
        reach = reach + jnp.asarray(g.k3) * sig(s, g.mu2)
        a = jnp.asarray(ref.eta_ddot) - rate_I - z2 - reach  # the commanded eta'' (L78)
        terms = task_terms(self.model, y.q, y.nu)
        tau = task_torque(terms, a)
        signals = {"s": s, "z1": z.observer.z1, "z2": z2, "e_dot": e2, "integral": z.integral}

        def rate(u_applied: Array) -> IsmcState:
            # phi = F + G u_applied - eta_d'' = (a - eta_d'') + G (u_applied - tau) (the
            # scalar solve in G costs less than a lax.cond around it)
            phi = a - jnp.asarray(ref.eta_ddot) + apply_G(terms, u_applied - tau)
            return IsmcState(rate_I, self.observer.derivative(z.observer, e2, phi))

        return tau, signals, rate
