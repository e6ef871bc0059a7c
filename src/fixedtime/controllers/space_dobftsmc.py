"""Disturbance observer-based fixed-time sliding mode control (DOBFTSMC), eq. (32)-(38).

space-manipulator-dobftsmc, Sec. 3.3. Errors e1 = q - q_d, e2 = q' - q_d' (eq. 10); the
plant is H(q) q'' + C(q, q') q' = u + d with nominal H0, C0 (eq. 9). Per joint i::

    N(e1)  = 1 + 2 s_m arctan(s_n ||e1||^{s_r'}) / pi, s_r' = s_r on ||e1|| >= 1, else 1
    a      = 1 + 2 sigma1,  b = 2 lambda1 - 1  (sigma1, lambda1 of eq. 33 at ||e1||;
             a = b = 1 + 2 m1/n1 on ||e1|| > 1, a = 2p1/q1 - 1, b = 4p1/q1 - 3 inside)
    s_bar  = e2 + N(e1) (k_a sig^a(e1) + k_b sig^b(e1))                            (34)
    S_ci   = l1 e + l2 e^2 sgn(e) + l3 e^3  if s_bar_i != 0 and |e1i| < delta,
             sig^a(e1i) otherwise; S_zi likewise with g1, g2, g3 and b              (33)
    G(e1)  = N(e1) (k_a S_c + k_b S_z),   s = e2 + G(e1)                            (32)
    u1     = -H0 f_hat + C0 q' + H0 q_d'' - H0 G'                                   (37)
    u2     = -H0 N(s) (gamma1 sig^{1+2 sigma2}(s) + gamma2 sig^{2 lambda2 - 1}(s)
             + gamma3 s),  sigma2, lambda2 at ||s|| in the eq. (11) form             (38)
    u      = u1 + u2                                                                (36)

so that s' = -N(s)(...) + f_dis - f_hat (eq. 39). The patch coefficients (l1, l2, l3) for
exponent a solve the three continuity equations of value, slope and curvature at
|e| = delta: l1 = (a-2)(a-3)/2 delta^{a-1}, l2 = -(a-1)(a-3) delta^{a-2},
l3 = (a-1)(a-2)/2 delta^{a-3}; at a = 2p1/q1 - 1 they are eq. (34)'s l's, at
b = 4p1/q1 - 3 its g's (:func:`printed_patch_coefficients`, tested).

G' (eq. 37) is taken from a URED on G(e1(t)) (Remark 4, default) or analytically as the
directional derivative dG/de1 . e2 (``jax.jvp``, the patch mask held fixed). f_hat comes
from :class:`~fixedtime.observers.predefined_time_observer.PredefinedTimeDOB`.
Decisions: docs/assumptions.md (space_controllers).
"""

from __future__ import annotations

from typing import Any, ClassVar, NamedTuple

import jax
import jax.numpy as jnp
from jax import Array

from fixedtime.bounds import (
    SmReaching,
    SmSliding,
    gain_n,
    lambda_exponent,
    sigma_exponent,
)
from fixedtime.core.blocks import SignalInfo
from fixedtime.core.functions import sig
from fixedtime.core.linalg import inner, solve_spd
from fixedtime.core.pytree import pytree_dataclass, static_field
from fixedtime.core.validate import in_open, odd_positive_integer, positive, require
from fixedtime.observers.predefined_time_observer import DOBState, PredefinedTimeDOB
from fixedtime.observers.ured import URED, UREDState
from fixedtime.plants.space_manipulator import (
    SpaceManipulatorParams,
    bias_torque,
    inertia_matrix,
    nominal,
)
from fixedtime.references.joint import JointReference

__all__ = [
    "DOBFTSMC",
    "DOBFTSMCState",
    "ReachingGains",
    "SpaceManipulatorModel",
    "SurfaceGains",
    "TruthOracle",
    "lumped_uncertainty",
    "lumped_uncertainty_models",
    "patch_coefficients",
    "printed_patch_coefficients",
    "reaching_exponent_regimes",
    "reaching_law",
    "surface_terms",
]


def _concrete(obj: object) -> bool:
    return not any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(obj))


# ----------------------------------------------------------------------------- models
@pytree_dataclass
class SpaceManipulatorModel:
    """H(q) and C(q, q') q' of the space manipulator for given parameters (eq. 8-9).

    The controller's default is the Sec. 4 nominal model: every mass times 0.9.
    """

    params: SpaceManipulatorParams = nominal(SpaceManipulatorParams(), 0.9)

    @property
    def n_joints(self) -> int:
        return 7

    def inertia(self, q: Array) -> Array:
        return inertia_matrix(self.params, q)

    def bias(self, q: Array, qdot: Array) -> Array:
        return bias_torque(self.params, q, qdot)


def lumped_uncertainty_models(
    true_model: Any, nominal_model: Any, q: Array, qdot: Array, qddot: Array, d: Array
) -> Array:
    """f_dis = H0^-1 (d - dH q'' - dC q') (eq. 10), dH = H - H0, dC q' = C q' - C0 q'.

    ``*_model`` have ``inertia(q)`` and ``bias(q, qdot)`` (= C(q, q') q')."""
    H0 = nominal_model.inertia(q)
    dH = true_model.inertia(q) - H0
    dCq = true_model.bias(q, qdot) - nominal_model.bias(q, qdot)
    return solve_spd(H0, d - dH @ qddot - dCq)


def lumped_uncertainty(
    true_params: SpaceManipulatorParams,
    nominal_params: SpaceManipulatorParams,
    q: Array,
    qdot: Array,
    qddot: Array,
    d: Array,
) -> Array:
    """Eq. (10)'s f_dis for the space manipulator (true plant vs the controller's model)."""
    return lumped_uncertainty_models(
        SpaceManipulatorModel(true_params), SpaceManipulatorModel(nominal_params), q, qdot, qddot, d
    )


@pytree_dataclass
class TruthOracle:
    """The true plant model and disturbance d(t), for logging f_true beside f_hat and for
    the observer's exact-derivative mode (verification only; assumes u_applied = u in
    ``output``)."""

    model: Any  # inertia(q), bias(q, qdot) of the TRUE plant
    disturbance: Any  # d(t) -> (n,)

    def qddot(self, t: Array, q: Array, qdot: Array, u: Array) -> Array:
        """q'' = H^-1 (u + d - C q') (eq. 9)."""
        H = self.model.inertia(q)
        return solve_spd(H, u + self.disturbance(t) - self.model.bias(q, qdot))

    def lumped(self, nominal_model: Any, t: Array, q: Array, qdot: Array, qddot: Array) -> Array:
        return lumped_uncertainty_models(
            self.model, nominal_model, q, qdot, qddot, self.disturbance(t)
        )


# ----------------------------------------------------------------------------- surface
@pytree_dataclass
class SurfaceGains:
    """Sliding surface of eq. (32)-(34). Defaults: Table 2."""

    m1: int = 9  # positive odd integer, m1 > n1 (Table 2)
    n1: int = 7  # positive odd integer (Table 2)
    p1: int = 15  # positive odd integer, 3/4 q1 < p1 < q1 (Table 2)
    q1: int = 17  # positive odd integer (Table 2)
    k_a: float = 0.8  # > 0 (Table 2)
    k_b: float = 0.6  # > 0 (Table 2)
    delta: float = 0.001  # in (0, 1), patch half-width of eq. (33), rad (Table 2)
    s_m: float = 0.5  # > 0, N(e1) (Table 2)
    s_n: float = 0.5  # > 0, N(e1) (Table 2)
    s_r: float = 1.0  # > 0, N(e1) exponent on ||e1|| >= 1 (Table 2)

    def __post_init__(self) -> None:
        if not _concrete(self):
            return
        src = "eq. (33)"
        for k in ("m1", "n1", "p1", "q1"):
            odd_positive_integer(k, getattr(self, k), src)
        require(self.m1 > self.n1, "m1", f"exceed n1 (got {self.m1}/{self.n1})", src)
        require(
            0.75 * self.q1 < self.p1 < self.q1,
            "p1",
            f"satisfy 3/4 q1 < p1 < q1 (got p1 = {self.p1}, q1 = {self.q1})",
            src,
        )
        positive("k_a", self.k_a, "eq. (32)")
        positive("k_b", self.k_b, "eq. (32)")
        in_open("delta", self.delta, 0.0, 1.0, src)
        for k in ("s_m", "s_n", "s_r"):
            positive(k, getattr(self, k), "eq. (32), N(e1)")

    def sliding_system(self, n: int = 1) -> SmSliding:
        """The sliding motion eq. (42) for n joints (:class:`SmSliding`)."""
        return SmSliding(
            m1=self.m1, n1=self.n1, p1=self.p1, q1=self.q1, k_a=self.k_a, k_b=self.k_b,
            s_m=self.s_m, s_n=self.s_n, s_r=self.s_r, n=n,
        )  # fmt: skip

    def sliding_bound(self, n: int = 1) -> float:
        """t_s: eq. (44) as printed for n = 1 (a bound only for one joint); for n > 1 the
        corrected n-joint bound with Lemma 1's factor (``SmSliding.corrected_bound``)."""
        sys = self.sliding_system(n)
        return sys.bound() if n == 1 else sys.corrected_bound()


@pytree_dataclass
class ReachingGains:
    """Reaching law of eq. (38). Defaults: Table 2."""

    m2: int = 9  # positive odd integer, m2 > n2 (Table 2)
    n2: int = 7  # positive odd integer (Table 2)
    p2: int = 15  # positive odd integer, q2/2 < p2 < q2 (Table 2)
    q2: int = 17  # positive odd integer (Table 2)
    gamma1: float = 0.8  # > 0 (Table 2)
    gamma2: float = 0.6  # > 0 (Table 2)
    gamma3: float = 0.4  # > 0 (Table 2)
    ss_m: float = 0.5  # > 0, N(s) (Table 2)
    ss_n: float = 1.2  # > 0, N(s) (Table 2)
    ss_r: float = 2.0  # > 0, N(s) exponent on ||s|| > 1 (Table 2)

    def __post_init__(self) -> None:
        if not _concrete(self):
            return
        src = "eq. (38)"
        for k in ("m2", "n2", "p2", "q2"):
            odd_positive_integer(k, getattr(self, k), src)
        require(self.m2 > self.n2, "m2", f"exceed n2 (got {self.m2}/{self.n2})", src)
        require(
            self.q2 / 2 < self.p2 < self.q2,
            "p2",
            f"satisfy q2/2 < p2 < q2 (got p2 = {self.p2}, q2 = {self.q2})",
            src,
        )
        for k in ("gamma1", "gamma2", "gamma3", "ss_m", "ss_n", "ss_r"):
            positive(k, getattr(self, k), src)

    def reaching_system(self, n: int = 1) -> SmReaching:
        """The reaching phase eq. (39), e_f = 0, for n joints (:class:`SmReaching`)."""
        return SmReaching(
            m2=self.m2, n2=self.n2, p2=self.p2, q2=self.q2, gamma1=self.gamma1,
            gamma2=self.gamma2, gamma3=self.gamma3, ss_m=self.ss_m, ss_n=self.ss_n,
            ss_r=self.ss_r, n=n,
        )  # fmt: skip

    def reaching_bound(self, n: int = 1) -> float:
        """T_r: after eq. (41) as printed (eq. 12 form) for n = 1 (one joint only); for
        n > 1 the corrected n-joint bound (``SmReaching.corrected_bound``)."""
        sys = self.reaching_system(n)
        return sys.bound() if n == 1 else sys.corrected_bound()


def safe_norm(x: Array) -> Array:
    """Euclidean norm with value and derivative 0 at x = 0 (no NaN under jvp/grad)."""
    ss = inner(x, x)  # summed term by term: fuses (a reduction ran as its own kernel)
    zero = ss == 0
    return jnp.where(zero, 0.0, jnp.sqrt(jnp.where(zero, 1.0, ss)))


def patch_coefficients(a: Any, delta: Any) -> tuple[Array, Array, Array]:
    """(c1, c2, c3) with P(e) = c1 e + c2 e^2 sgn(e) + c3 e^3 equal to sig^a(e) in value,
    slope and curvature at |e| = delta (the continuity equations behind eq. 34)."""
    a = jnp.asarray(a, dtype=float)
    c1 = (a - 2) * (a - 3) / 2 * delta ** (a - 1)
    c2 = -(a - 1) * (a - 3) * delta ** (a - 2)
    c3 = (a - 1) * (a - 2) / 2 * delta ** (a - 3)
    return c1, c2, c3


def printed_patch_coefficients(p1: int, q1: int, delta: float) -> dict[str, float]:
    """l1, l2, l3, g1, g2, g3 exactly as printed in eq. (34)."""
    r = p1 / q1
    return {
        "l1": (2 * r - 3) * (r - 2) * delta ** (2 * r - 2),
        "l2": -(2 * r - 2) * (2 * r - 4) * delta ** (2 * r - 3),
        "l3": (r - 1) * (2 * r - 3) * delta ** (2 * r - 4),
        "g1": (4 * r - 5) * (2 * r - 3) * delta ** (4 * r - 4),
        "g2": -(4 * r - 4) * (4 * r - 6) * delta ** (4 * r - 5),
        "g3": (2 * r - 2) * (4 * r - 5) * delta ** (4 * r - 6),
    }


def patched_sig(e: Array, a: Any, delta: Any, mask: Array) -> Array:
    """Eq. (33) for one exponent: the cubic patch where ``mask``, sig^a(e) elsewhere."""
    c1, c2, c3 = patch_coefficients(a, delta)
    poly = c1 * e + c2 * e * e * jnp.sign(e) + c3 * e**3
    # sig^a evaluated away from 0 where the patch is used (keeps tangents finite)
    e_safe = jnp.where(mask, delta, e)
    return jnp.where(mask, poly, sig(e_safe, a))


def surface_exponents(g: SurfaceGains, e1: Array) -> tuple[Array, Array]:
    """(1 + 2 sigma1, 2 lambda1 - 1) of eq. (33), sigma1 and lambda1 at ||e1||."""
    ne = safe_norm(e1)
    s1 = sigma_exponent(ne, g.m1, g.n1, g.p1, g.q1)
    l1 = lambda_exponent(ne, g.m1, g.n1, g.p1, g.q1)
    return 1 + 2 * s1, 2 * l1 - 1


def gain_N_e(g: SurfaceGains, e1: Array) -> Array:
    """N(e1) of eq. (32), scalar, on ||e1||."""
    return gain_n(safe_norm(e1), g.s_m, g.s_n, g.s_r)


def s_bar(g: SurfaceGains, e1: Array, e2: Array) -> Array:
    """Eq. (34): e2 + N(e1) (k_a sig^a(e1) + k_b sig^b(e1)) (the unpatched surface)."""
    a, b = surface_exponents(g, e1)
    return e2 + gain_N_e(g, e1) * (g.k_a * sig(e1, a) + g.k_b * sig(e1, b))


def patch_mask(g: SurfaceGains, e1: Array, e2: Array) -> Array:
    """Where eq. (33) uses the polynomial: s_bar_i != 0 and |e1i| < delta."""
    return (s_bar(g, e1, e2) != 0) & (jnp.abs(e1) < g.delta)


def surface_G(g: SurfaceGains, e1: Array, mask: Array) -> tuple[Array, Array, Array]:
    """(G, S_c, S_z): G(e1) = N(e1) (k_a S_c + k_b S_z) (eq. 32-33) for a given mask."""
    a, b = surface_exponents(g, e1)
    S_c = patched_sig(e1, a, g.delta, mask)
    S_z = patched_sig(e1, b, g.delta, mask)
    return gain_N_e(g, e1) * (g.k_a * S_c + g.k_b * S_z), S_c, S_z


def surface_terms(g: SurfaceGains, e1: Array, e2: Array) -> dict[str, Array]:
    """s (32), s_bar (34), G, S_c, S_z (33), N(e1), the patch mask and the analytic
    G' = (dG/de1) e2 (mask held fixed: it is piecewise constant in time)."""
    mask = patch_mask(g, e1, e2)
    (G, S_c, S_z), (Gdot, _, _) = jax.jvp(lambda e: surface_G(g, e, mask), (e1,), (e2,))
    return {
        "s": e2 + G,
        "s_bar": s_bar(g, e1, e2),
        "G": G,
        "Gdot": Gdot,
        "S_c": S_c,
        "S_z": S_z,
        "N_e": gain_N_e(g, e1),
        "patch": mask,
    }


def reaching_exponent_regimes(s: Any) -> dict[str, float]:
    """Where eq. (38) applies its "far" exponent 1 + 2 m2/n2 to small components.

    ``s``: logged sliding variable, shape (time, n) (uniform samples). Returns fractions of
    the samples: ``far`` (||s|| > 1), ``far_with_small`` (||s|| > 1 and some |s_i| < 1: the
    exponent chosen on the norm is > 1 for components < 1, which slows them, eq. 38 vs
    a per-joint switch), ``near`` (||s|| <= 1), ``far_small_components`` (mean fraction
    of components with |s_i| < 1 over the ``far`` samples; 0 if none)."""
    import numpy as np

    S = np.atleast_2d(np.asarray(s, dtype=float))
    norm = np.linalg.norm(S, axis=-1)
    far = norm > 1.0
    small = np.abs(S) < 1.0
    far_small = far & small.any(axis=-1)
    k = S.shape[0]
    mean_small = float(small[far].mean()) if far.any() else 0.0
    return {
        "far": float(far.sum() / k),
        "far_with_small": float(far_small.sum() / k),
        "near": float((~far).sum() / k),
        "far_small_components": mean_small,
    }


def reaching_law(g: ReachingGains, s: Array) -> Array:
    """N(s) (gamma1 sig^{1+2 sigma2}(s) + gamma2 sig^{2 lambda2 - 1}(s) + gamma3 s)
    (eq. 38 without -H0), sigma2 and lambda2 at ||s|| in the eq. (11) form."""
    ns = safe_norm(s)
    s2 = sigma_exponent(ns, g.m2, g.n2, g.p2, g.q2)
    l2 = lambda_exponent(ns, g.m2, g.n2, g.p2, g.q2)
    N = gain_n(ns, g.ss_m, g.ss_n, g.ss_r)
    return N * (g.gamma1 * sig(s, 1 + 2 * s2) + g.gamma2 * sig(s, 2 * l2 - 1) + g.gamma3 * s)


# ----------------------------------------------------------------------------- controller
class DOBFTSMCState(NamedTuple):
    """Observer state (z_d, x_hat_d, URED on y_d) and the URED on G (or () if analytic)."""

    dob: DOBState
    gdiff: UREDState | tuple


_J7 = tuple(str(i) for i in range(1, 8))


@pytree_dataclass
class DOBFTSMC:
    """The paper's controller, eq. (36)-(38) with the observer of eq. (20)-(24).

    ``gdot_source``: ``"ured"`` (Remark 4; default) or ``"analytic"`` (jvp of eq. 32).
    ``observer.ydot_source="exact"`` needs ``truth`` (verification). With ``truth`` set,
    ``f_true`` (eq. 10 from the true model, assuming u_applied = u) and
    ``e_f = f_true - f_hat`` are logged.
    """

    surface: SurfaceGains = SurfaceGains()
    reaching: ReachingGains = ReachingGains()
    observer: PredefinedTimeDOB = PredefinedTimeDOB()
    model: Any = SpaceManipulatorModel()
    gdot_ured: URED = URED()  # Table 2: h1 = 5, h2 = 6.4, mu = 1
    truth: TruthOracle | None = None
    gdot_source: str = static_field(default="ured")

    signal_info: ClassVar[dict[str, SignalInfo]] = {
        "s": SignalInfo("rad/s", _J7, "sliding variable s, eq. (32)"),
        "s_bar": SignalInfo("rad/s", _J7, "unpatched surface s_bar, eq. (34)"),
        "norm_s": SignalInfo("rad/s", None, "||s||"),
        "f_hat": SignalInfo("rad/s^2", _J7, "estimate of f_dis, eq. (23)"),
        "f_true": SignalInfo("rad/s^2", _J7, "true f_dis, eq. (10) (needs truth)"),
        "e_f": SignalInfo("rad/s^2", _J7, "f_true - f_hat, eq. (30)-(31)"),
        "F_hat": SignalInfo("rad/s^2", _J7, "F_hat_d, eq. (24)"),
        "x_d": SignalInfo("rad/s", _J7, "x_d = e2 - z_d, eq. (21)"),
        "x_hat": SignalInfo("rad/s", _J7, "x_hat_d, eq. (22)"),
        "e_d": SignalInfo("rad/s", _J7, "observer error x_d - x_hat_d"),
        "z_d": SignalInfo("rad/s", _J7, "auxiliary state, eq. (20)"),
        "ydot_hat": SignalInfo("rad/s^2", _J7, "y_d' used by the observer"),
        "G": SignalInfo("rad/s", _J7, "G(e1), eq. (32)"),
        "Gdot": SignalInfo("rad/s^2", _J7, "analytic G'"),
        "Gdot_hat": SignalInfo("rad/s^2", _J7, "G' used in eq. (37)"),
        "u1": SignalInfo("N m", _J7, "eq. (37)"),
        "u2": SignalInfo("N m", _J7, "eq. (38)"),
        "norm_e1": SignalInfo("rad", None, "||e1||"),
        "norm_e2": SignalInfo("rad/s", None, "||e2||"),
    }

    def __post_init__(self) -> None:
        require(self.gdot_source in ("ured", "analytic"), "gdot_source", "be 'ured'|'analytic'")
        if self.observer.ydot_source == "exact":
            require(self.truth is not None, "truth", "be given for ydot_source='exact'")
        n = getattr(self.model, "n_joints", None)
        if n is not None:
            require(self.observer.n == n, "observer.z_d0", f"have {n} entries (joints)", "eq. 20")

    def bounds(self) -> dict[str, float]:
        """Settling-time bounds for this controller's n joints (n = ``model.n_joints``).

        ``T_d``: eq. (29), valid for n joints (eq. 27 applies Lemma 1 correctly).
        ``*_printed_one_joint``: T_r after eq. (41), t_s of eq. (44) and
        T_s = max(T_d, T_r) + t_s as printed; they are one-joint values, NOT bounds for
        n > 1 (exponents switch on ||s||, ||e1||, and eq. 40, 43 drop Lemma 1's n^(1-w)).
        ``T_r``, ``t_s``: the corrected n-joint bounds (``SmReaching/SmSliding.
        corrected_bound``; the printed ones when n = 1), and
        ``T_s = T_d + T_r + t_s``: s(T_d) is arbitrary (e_f != 0 before T_d), so the
        reaching time counts from T_d, not from 0 as max(T_d, T_r) assumes. See
        docs/assumptions.md (space manipulator, bounds)."""
        n = int(getattr(self.model, "n_joints", self.observer.n))
        T_d = float(self.observer.gains.T_d)
        T_r1 = self.reaching.reaching_bound(1)
        t_s1 = self.surface.sliding_bound(1)
        T_r = self.reaching.reaching_bound(n)
        t_s = self.surface.sliding_bound(n)
        return {
            "n": float(n),
            "T_d": T_d,
            "T_r_printed_one_joint": T_r1,
            "t_s_printed_one_joint": t_s1,
            "T_s_printed_one_joint": max(T_d, T_r1) + t_s1,
            "T_r": T_r,
            "t_s": t_s,
            "T_s": T_d + T_r + t_s,
        }

    def init(self, t0: Array, y0: Any, ref0: JointReference) -> DOBFTSMCState:
        e1 = y0.q - ref0.q
        e2 = y0.qdot - ref0.qdot
        dob = self.observer.init(e2)
        if self.gdot_source == "analytic":
            return DOBFTSMCState(dob, ())
        G = surface_terms(self.surface, e1, e2)["G"]
        return DOBFTSMCState(dob, self.gdot_ured.init(G))

    def _exact_ydot(
        self, t: Array, y: Any, ref: JointReference, z: DOBFTSMCState, qddot: Array, h0c: Array
    ) -> tuple[Array, Array]:
        """(y_d' exact = l_k (F_d - l_d x_d), f_true) from the truth and a q''."""
        g = self.observer.gains
        e2 = y.qdot - ref.qdot
        f = self.truth.lumped(self.model, t, y.q, y.qdot, qddot)
        F_d = -h0c + f - ref.qddot + g.l_d * e2
        return g.l_k * (F_d - g.l_d * self.observer.x_d(z.dob, e2)), f

    def _law(self, t: Array, z: DOBFTSMCState, y: Any, ref: JointReference) -> dict[str, Any]:
        e1 = y.q - ref.q
        e2 = y.qdot - ref.qdot
        H0 = self.model.inertia(y.q)
        c0 = self.model.bias(y.q, y.qdot)
        h0c = solve_spd(H0, c0)
        st = surface_terms(self.surface, e1, e2)
        gdot = st["Gdot"] if self.gdot_source == "analytic" else self.gdot_ured.rate(z.gdiff)
        reach = reaching_law(self.reaching, st["s"])
        # everything but -H0 f_hat (eq. 36-38)
        a = c0 + H0 @ (ref.qddot - gdot - reach)
        ydot_exact, f_exact = None, None
        if self.observer.ydot_source == "exact":
            # with y_d' exact, f_hat = f_dis - l_d e_d (eq. 31), so eq. (10) closes to
            # q'' = H0^-1 (a - C0 q') + l_d e_d: no algebraic loop (u_applied = u)
            e_d = self.observer.x_d(z.dob, e2) - z.dob.x_hat
            qdd = solve_spd(H0, a - c0) + self.observer.gains.l_d * e_d
            ydot_exact, f_exact = self._exact_ydot(t, y, ref, z, qdd, h0c)
        est = self.observer.estimate(z.dob, e2, h0c, ref.qddot, ydot_exact)
        u = a - H0 @ est["f_hat"]
        u1 = -H0 @ est["f_hat"] + c0 + H0 @ (ref.qddot - gdot)
        return {
            "e1": e1, "e2": e2, "H0": H0, "c0": c0, "h0c": h0c, "st": st, "gdot": gdot,
            "est": est, "u": u, "u1": u1, "u2": -H0 @ reach, "f_exact": f_exact,
        }  # fmt: skip

    def output(
        self, t: Array, z: DOBFTSMCState, y: Any, ref: JointReference
    ) -> tuple[Array, dict[str, Array]]:
        return self._output(t, y, z, self._law(t, z, y, ref))

    def derivative(
        self, t: Array, z: DOBFTSMCState, y: Any, ref: JointReference, u_applied: Array
    ) -> DOBFTSMCState:
        return self._rate(t, z, y, ref, u_applied, self.model.inertia(y.q))

    def output_and_rate(self, t: Array, z: DOBFTSMCState, y: Any, ref: JointReference):
        """output and derivative sharing one evaluation of H0 and the law (see the loop)."""
        k = self._law(t, z, y, ref)
        u, out = self._output(t, y, z, k)
        return u, out, lambda u_applied: self._rate(t, z, y, ref, u_applied, k["H0"], k["h0c"])

    def _output(self, t: Array, y: Any, z: DOBFTSMCState, k: dict) -> tuple[Array, dict]:
        st, est = k["st"], k["est"]
        out = {
            "s": st["s"],
            "s_bar": st["s_bar"],
            "norm_s": safe_norm(st["s"]),
            "f_hat": est["f_hat"],
            "F_hat": est["F_hat"],
            "x_d": est["x_d"],
            "x_hat": est["x_hat"],
            "e_d": est["e_d"],
            "z_d": z.dob.z_d,
            "ydot_hat": est["ydot_hat"],
            "G": st["G"],
            "Gdot": st["Gdot"],
            "Gdot_hat": k["gdot"],
            "u1": k["u1"],
            "u2": k["u2"],
            "norm_e1": safe_norm(k["e1"]),
            "norm_e2": safe_norm(k["e2"]),
        }
        if self.truth is not None:
            f = k["f_exact"]
            if f is None:
                qdd = self.truth.qddot(t, y.q, y.qdot, k["u"])
                f = self.truth.lumped(self.model, t, y.q, y.qdot, qdd)
            out["f_true"] = f
            out["e_f"] = f - est["f_hat"]
        return k["u"], out

    def _rate(
        self,
        t: Array,
        z: DOBFTSMCState,
        y: Any,
        ref: JointReference,
        u_applied: Array,
        H0: Array,
        h0c: Array | None = None,
    ) -> DOBFTSMCState:
        """Eq. 19-24 (and the URED of G when gdot_source is 'ured'), given H0 = H0(q)."""
        e2 = y.qdot - ref.qdot
        ydot_exact = None
        if self.observer.ydot_source == "exact":
            if h0c is None:
                h0c = solve_spd(H0, self.model.bias(y.q, y.qdot))
            qdd = self.truth.qddot(t, y.q, y.qdot, u_applied)
            ydot_exact, _ = self._exact_ydot(t, y, ref, z, qdd, h0c)
        dob = self.observer.derivative(z.dob, e2, solve_spd(H0, u_applied), ydot_exact)
        if self.gdot_source == "analytic":
            return DOBFTSMCState(dob, ())
        e1 = y.q - ref.q
        G = surface_G(self.surface, e1, patch_mask(self.surface, e1, e2))[0]
        return DOBFTSMCState(dob, self.gdot_ured.derivative(z.gdiff, G))
