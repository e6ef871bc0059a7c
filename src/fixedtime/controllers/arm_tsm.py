"""Baseline: non-singular terminal sliding mode control (the arm paper's "[9]").

The arm paper (Sec. IV-A) compares against "the general TSM controller in [9]", cited as
"Y. Wu, X. Yu, Z. Man, Non-singular terminal sliding mode control of rigid manipulators,
Automatica 38(12), 2159-2167, 2002". That paper is by Y. Feng, X. Yu and Z. Man; the
citation's first author is wrong (Wu, Yu, Man is the paper's ref. [13]).

Law (Feng-Yu-Man non-singular TSM), with e = q - q_r (note: opposite sign to the NSFT's
eq. 19), p, q positive odd integers, 1 < p/q < 2, beta > 0, and sig^a of eq. 16::

    s   = e + beta^-1 sig^(p/q)(e')
    tau = M0 (q_r'' - beta (q/p) sig^(2-p/q)(e') - K sign(s)) + C0 q' + G0 - tau_e

Derivation (reaching condition). s' = e' + beta^-1 (p/q) Lambda e'', with
Lambda = diag(|e'_i|^(p/q-1)) >= 0, which is bounded (p/q - 1 in (0, 1)): no singularity.
With the plant M q'' + C q' + G + d = tau + tau_e (arm eq. 1) and the exact model
(M0, C0, G0) = (M, C, G), e'' = q'' - q_r'' = -beta (q/p) sig^(2-p/q)(e') - K sign(s)
- M^-1 d. Since Lambda sig^(2-p/q)(e') = e', the first term cancels e' in s'::

    s' = -beta^-1 (p/q) Lambda (K sign(s) + M^-1 d)
    s_i s_i' = -beta^-1 (p/q) |e'_i|^(p/q-1) (K_i |s_i| + s_i (M^-1 d)_i)
             <= -beta^-1 (p/q) |e'_i|^(p/q-1) (K_i - |(M^-1 d)_i|) |s_i|

the reaching law, joint by joint, if K_i > |(M^-1 d)_i|. Where e'_i = 0 and s_i != 0,
e''_i = -K_i sign(s_i) != 0, so e'_i = 0 is not an attractor and s_i reaches 0 in finite
time; on s = 0, e' = -beta^(q/p) sig^(q/p)(e) reaches e = 0 in finite time
|e(0)|^(1-q/p) / ((1-q/p) beta^(q/p)). The switching term is premultiplied by M0: with
"- K sign(s)" outside M0, s' = -beta^-1 (p/q) Lambda M^-1 K sign(s), and the off-diagonal
terms of M^-1 can make s_i s_i' > 0 (the 2-link arm at q2 = 1.5 rad already does), so
the per-joint reaching condition would not follow.

The model is the same source as the NSFT's (:class:`~.arm_nsft.TrueArmModel`, optionally
scaled); the RBF source is not offered here, since eq. 28 is derived for the NSFT's S.
The surface, equivalent acceleration and switching term are the plant-agnostic
:mod:`fixedtime.controllers.tsm` (shared with the UVMS baseline).
"""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp
from jax import Array

from fixedtime.controllers.arm_nsft import TrueArmModel
from fixedtime.controllers.contract import StatelessController
from fixedtime.controllers.tsm import (
    TSMGains,
    check_switching,
    switching_function,
    tsm_equivalent_acceleration,
    tsm_errors,
    tsm_reaching_rate,
    tsm_surface,
    tsm_switch,
)
from fixedtime.core.blocks import SignalInfo
from fixedtime.core.linalg import matvec
from fixedtime.core.pytree import pytree_dataclass, static_field
from fixedtime.core.validate import require
from fixedtime.plants.arm2 import ArmMeasurement
from fixedtime.references.joint import JointReference

__all__ = ["ArmTSM", "TSMGains", "tsm_surface", "tsm_reaching_rate"]

_SRC = "Feng, Yu & Man 2002 (arm paper ref. [9])"


@pytree_dataclass
class ArmTSM(StatelessController):
    """Non-singular TSM of rigid manipulators (Feng, Yu, Man 2002); stateless."""

    gains: TSMGains = TSMGains()
    model: TrueArmModel = TrueArmModel()
    # sw(s) in the switching term: "sign" as in ref. [9], or "sat" = sat(s / Phi), a
    # boundary layer of width Phi (rad) that removes the chattering of sign(s)
    switching: str = static_field(default="sign")
    Phi: float = static_field(default=0.05)

    signal_info: ClassVar[dict[str, SignalInfo]] = {
        "s": SignalInfo("rad", ("1", "2"), "terminal sliding variable s"),
        "e_manifold": SignalInfo("rad", ("1", "2"), "e = q - q_r (TSM convention)"),
        "tau_switch": SignalInfo("N m", ("1", "2"), "switching torque -M0 K sign(s)"),
    }

    def __post_init__(self) -> None:
        require(len(tuple(self.gains.K)) == 2, "K", "have 2 entries (2-link arm)", _SRC)
        check_switching(self.switching, self.Phi)

    def output(
        self, t: Array, z: tuple, y: ArmMeasurement, ref: JointReference
    ) -> tuple[Array, dict[str, Array]]:
        g = self.gains
        e, edot, s = tsm_errors(g, y.q, y.qdot, ref.q, ref.qdot)
        M, C, G, _ = self.model.terms((), y.q, y.qdot)
        switch = tsm_switch(g, M, switching_function(self.switching, self.Phi)(s))
        a = tsm_equivalent_acceleration(g, edot, jnp.asarray(ref.qddot))
        tau = matvec(M, a) + matvec(C, y.qdot) + G - y.tau_e + switch
        return tau, {"s": s, "e_manifold": e, "tau_switch": switch}
