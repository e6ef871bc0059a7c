"""Adaptive fuzzy NFTSM consensus control of a spacecraft formation on SE(3).

Zhang, Ye, Liu, Sun, "Adaptive fuzzy finite-time control for spacecraft formation with
communication delays and changing topologies", J. Franklin Inst. 2017 (the "formation
paper"), Sec. 3, eq. 36 and 51-55, Table 1. The paper claims **practical finite-time**
convergence (to the residual sets of Theorem 3), not fixed-time.

Per follower i, with eta_i = [Phi_i; phi_i] and V_tilde_i from the measurement (eq. 16-21)::

    S_i      = eta_i + alpha [eta_i]^{g/h} + beta [V_tilde_i]^{p/q}                       (36)
    Gamma_eq = -Xi K_beta (I + K_alpha |eta_i|^{g/h-1}) G(eta_i) [V_tilde_i]^{2-p/q}
               - f(Xi) - Xi H_i                                                           (51)
    Gamma_sc = -K1 S_i - K2 [S_i]^gamma - lambda_i (W_i xi_i + psi_i) - (1 - lambda_i) Psi_i
    Gamma_rc = sum_{j != i} ( -k_ij S_i + o_ij(t) k_j1 S_j(t - T_ij)
                              - o_ij(t) k_j2 ||S_j(t - T_ij)||^{1/2} sgn(S_i) )            (52)
    lambda_i = 1 if ||W_i xi_i|| <= F_M else 0                                             (53)
    W_i'     = lambda_i sigma1 (K3_i S_i xi_i^T - sigma2 W_i),
               K3_i = diag(p beta |V_tilde_i|^{p/q-1} / q)                                  (54)
    psi^k    = kappa1^k tanh(6 k_u kappa1^k S^k / tau),  Psi^k likewise with kappa2       (55)

Xi, f(Xi) (eq. 6-9) and H_i (eq. 27) use the *nominal* mass properties; xi_i is the
fuzzy basis of eq. 87 on S_i (:mod:`fixedtime.observers.fuzzy`). Readings (notes Sec. 5,
docs/assumptions.md, Formation): K_alpha = g alpha / h (``k_alpha="corrected"``, the
derivative of eq. 36; the printed q / (p alpha) is ``"printed"``); |.| without sign for
the derivative factors |eta|^{g/h-1} and |V_tilde|^{p/q-1}; gamma = q / p; W is 6 x 7;
-k_ij S_i acts whatever the links (as printed, and as the proof treats it).

Discrete time (the block contract's ``update``): the controller runs at ``sample_time``
(10 ms). Its state holds the adaptive weights (stepped by Euler in the update) and a
fixed-size ring buffer of every follower's S at the past samples, from which
S_j(t - T_ij) is read by linear interpolation (S_j(0) before t = T_ij, as printed). The
delays (eq. 85: :class:`SinusoidalDelays`) and the links (eq. 86:
:class:`SwitchingTopology`, a list of adjacency matrices with switching times, optionally
periodic) are data, so any delay law with a ``max_delay`` and any topology can be given.

Saturation (Sec. 4: 10 N, 1 N m) is the actuator :class:`WrenchSaturation` between this
law and the plant: a norm ball on each follower's torque and force (default) or a clip
per axis.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike

from fixedtime.controllers.contract import OutputFromUpdate
from fixedtime.core import se3
from fixedtime.core.blocks import SignalInfo
from fixedtime.core.functions import abs_pow, sig
from fixedtime.core.linalg import matvec
from fixedtime.core.pytree import pytree_dataclass, static_field
from fixedtime.core.validate import ParameterError, in_open, positive, require
from fixedtime.observers.fuzzy import FuzzySystem
from fixedtime.plants.spacecraft import FormationMeasurement, Gravity, gravity_wrench

__all__ = [
    "EQ85_OFFSETS",
    "EQ86_SHIFTS",
    "K_ALPHA_FORMS",
    "SATURATION_MODES",
    "DelayHistory",
    "FormationNFTSM",
    "FormationState",
    "NftsmGains",
    "SinusoidalDelays",
    "SwitchingTopology",
    "WrenchSaturation",
    "eq86_topology",
    "fixed_topology",
    "history_push",
    "history_read",
    "residual_sets",
]

_SRC = "formation paper"
_T1 = "formation paper, Table 1"
K_ALPHA_FORMS = ("corrected", "printed")
SATURATION_MODES = ("norm", "axis")

# eq. 85: T_ij(t) = T_12(t) + offset_ij, row i (receiver), column j (sender); diagonal unused
EQ85_OFFSETS: tuple[tuple[float, ...], ...] = (
    (0.0, 0.0, -0.10, 0.10),
    (-0.20, 0.0, -0.35, -0.25),
    (0.40, -0.15, 0.0, 0.30),
    (0.20, 0.15, 0.20, 0.0),
)
# eq. 86: o_ij(t) = o_12(t + s_ij) (the printed shifts negated: o_12(t) = o_13(t + 4.8)
# means o_13(t) = o_12(t - 4.8)); o_12(t) = 1 if mod(t, 7) <= 6 else 0
EQ86_SHIFTS: tuple[tuple[float, ...], ...] = (
    (0.0, 0.0, -4.8, 7.3),
    (-7.4, 0.0, 5.6, 4.6),
    (-4.5, 3.5, 0.0, 6.8),
    (7.2, -5.7, 5.8, 0.0),
)
EQ86_PERIOD, EQ86_ON = 7.0, 6.0  # s: each link up for mod(t + s, 7) <= 6


def _square(name: str, M: Any, n: int, source: str) -> np.ndarray:
    A = np.asarray(M, dtype=np.float64)
    require(
        A.shape == (n, n),
        name,
        f"be an n x n matrix with n = {n} followers (got shape {A.shape})",
        source,
    )
    require(bool(np.all(np.isfinite(A))), name, "be finite", source)
    return A


def _concrete(obj: Any) -> bool:
    return not any(isinstance(v, jax.core.Tracer) for v in jax.tree_util.tree_leaves(obj))


# ----------------------------------------------------------------------------- delays
@pytree_dataclass
class SinusoidalDelays:
    """T_ij(t) = scale (mean + amplitude sin(frequency t) + offsets_ij) for i != j, s
    (eq. 85: T_12 = 0.8 + 0.5 sin(t/5) cos(t/5) = 0.8 + 0.25 sin(0.4 t)). ``scale`` = 0
    is "no delays"; 0.5, 2, 4 the ablation's scaled delays."""

    offsets: tuple[tuple[float, ...], ...] = EQ85_OFFSETS  # s, eq. 85
    mean: float = 0.8  # s, eq. 85
    amplitude: float = 0.25  # s, eq. 85
    frequency: float = 0.4  # rad/s, eq. 85
    scale: float = 1.0  # 1, ours (ablation)

    def __post_init__(self) -> None:
        if not _concrete(self):
            return
        n = len(self.offsets)
        A = _square("SinusoidalDelays.offsets", self.offsets, n, "eq. 85")
        object.__setattr__(self, "offsets", tuple(tuple(float(v) for v in r) for r in A))
        require(float(self.scale) >= 0, "delay scale", f"be >= 0 (got {self.scale})")
        lo = self.min_delay()
        require(
            lo >= 0,
            "delays T_ij(t)",
            f"be >= 0 at all times (the smallest is {lo:.4g} s: mean - |amplitude| + the "
            "smallest offset, times scale)",
            "eq. 85",
        )

    @property
    def n(self) -> int:
        return len(self.offsets)

    def _off(self) -> np.ndarray:
        A = np.asarray(self.offsets, dtype=np.float64)
        return A[~np.eye(len(A), dtype=bool)] if len(A) > 1 else np.zeros(1)

    def max_delay(self) -> float:
        """sup_t max_ij T_ij(t), s."""
        return float(self.scale) * (
            float(self.mean) + abs(float(self.amplitude)) + float(self._off().max())
        )

    def min_delay(self) -> float:
        return float(self.scale) * (
            float(self.mean) - abs(float(self.amplitude)) + float(self._off().min())
        )

    def __call__(self, t: ArrayLike) -> Array:
        off = jnp.asarray(self.offsets, dtype=jnp.float64)
        base = self.mean + self.amplitude * jnp.sin(self.frequency * jnp.asarray(t))
        return self.scale * (base + off) * (1.0 - jnp.eye(self.n))


# ----------------------------------------------------------------------------- topology
@pytree_dataclass
class SwitchingTopology:
    """o_ij(t) (1: follower i receives S_j) as data: ``adjacency[k]`` is in force on
    [times[k], times[k+1]) (half-open, the toolkit's convention), times[0] = 0. With a
    finite ``period`` the pattern repeats: t is taken modulo the period. Diagonals are
    ignored (o_ii = 0)."""

    times: tuple[float, ...] = (0.0,)
    adjacency: tuple[tuple[tuple[float, ...], ...], ...] = (((0.0, 1.0), (1.0, 0.0)),)
    period: float = math.inf  # s; inf: not periodic

    def __post_init__(self) -> None:
        if not _concrete(self):
            return
        times = [float(t) for t in self.times]
        require(len(times) >= 1, "topology times", "list at least one switching time", "eq. 86")
        require(
            len(self.adjacency) == len(times),
            "topology adjacency",
            f"give one matrix per switching time ({len(times)} times, "
            f"{len(self.adjacency)} matrices)",
            "eq. 86",
        )
        require(times[0] == 0.0, "topology times", f"start at 0 (got {times[0]})", "eq. 86")
        require(
            all(b > a for a, b in zip(times, times[1:], strict=False)),
            "topology times",
            "be strictly increasing",
            "eq. 86",
        )
        n = len(self.adjacency[0])
        mats = []
        for k, M in enumerate(self.adjacency):
            A = _square(f"topology adjacency[{k}]", M, n, "eq. 86")
            require(
                bool(np.all((A == 0) | (A == 1))),
                f"topology adjacency[{k}]",
                "hold binary link indicators o_ij in {0, 1}",
                "eq. 51, 86",
            )
            mats.append(tuple(tuple(float(v) for v in r) for r in A))
        object.__setattr__(self, "adjacency", tuple(mats))
        object.__setattr__(self, "times", tuple(times))
        per = float(self.period)
        require(
            per > times[-1],
            "topology period",
            f"exceed the last switching time {times[-1]} (got {per})",
        )

    @property
    def n(self) -> int:
        return len(self.adjacency[0])

    def __call__(self, t: ArrayLike) -> Array:
        t = jnp.asarray(t, dtype=jnp.float64)
        tt = jnp.where(jnp.isfinite(self.period), jnp.mod(t, self.period), t)
        k = jnp.searchsorted(jnp.asarray(self.times), tt, side="right") - 1
        A = jnp.asarray(self.adjacency, dtype=jnp.float64)[jnp.clip(k, 0, len(self.times) - 1)]
        return A * (1.0 - jnp.eye(self.n))


def fixed_topology(n: int, links: float = 1.0) -> SwitchingTopology:
    """Every directed link always up (``links=1``) or always down (0)."""
    A = tuple(tuple(float(links) * (i != j) for j in range(n)) for i in range(n))
    return SwitchingTopology(times=(0.0,), adjacency=(A,))


def eq86_topology(
    shifts: tuple[tuple[float, ...], ...] = EQ86_SHIFTS,
    period: float = EQ86_PERIOD,
    on: float = EQ86_ON,
) -> SwitchingTopology:
    """Eq. 86 as data: o_ij(t) = 1 if mod(t + s_ij, period) <= on, else 0; one period's
    breakpoints (up to two per link) and the adjacency between them."""
    s = np.asarray(shifts, dtype=np.float64)
    n = len(s)
    off = ~np.eye(n, dtype=bool)
    bps = {0.0}
    for v in s[off]:
        bps.add(round(float((on - v) % period), 9))
        bps.add(round(float((period - v) % period), 9))
    times = sorted(b for b in bps if b < period)
    ends = [*times[1:], period]
    mats = []
    for a, b in zip(times, ends, strict=True):
        mid = 0.5 * (a + b)
        A = (np.mod(mid + s, period) <= on) & off
        mats.append(tuple(tuple(float(x) for x in r) for r in A))
    return SwitchingTopology(times=tuple(times), adjacency=tuple(mats), period=float(period))


# ----------------------------------------------------------------------------- history
class DelayHistory(NamedTuple):
    """Ring buffer of the followers' S at past samples: slot k mod L holds sample k."""

    buffer: Array  # (L, n, 6)
    count: Array  # samples pushed so far = the index of the current sample


def history_init(S0: ArrayLike, length: int) -> DelayHistory:
    S0 = jnp.asarray(S0, dtype=jnp.float64)
    return DelayHistory(jnp.broadcast_to(S0, (length, *S0.shape)), jnp.asarray(0, jnp.int32))


def history_push(h: DelayHistory, S_now: ArrayLike) -> DelayHistory:
    L = h.buffer.shape[0]
    buf = h.buffer.at[h.count % L].set(jnp.asarray(S_now, dtype=h.buffer.dtype))
    return DelayHistory(buf, h.count + 1)


def history_read(h: DelayHistory, lag: ArrayLike, dt: float) -> Array:
    """S_j(t_k - lag_ij) for every pair, (n, n, 6), from a history whose last pushed
    sample is the current one (k = count - 1): linear interpolation between the samples
    around t_k - lag_ij; before the first sample, S_j(0). Needs lag_ij <= (L - 1) dt
    (checked when a controller is built). Pushing first and reading the pushed buffer
    lets XLA update it in place (reading the old buffer beside the new one had copied
    it twice a step: 2.5 MB at 64 lanes)."""
    L, n = h.buffer.shape[0], h.buffer.shape[1]
    k = h.count - 1
    pos = jnp.maximum(k - jnp.asarray(lag) / dt, 0.0)  # (n, n), in samples
    m0 = jnp.floor(pos).astype(jnp.int32)
    frac = (pos - m0)[..., None]
    m1 = jnp.minimum(m0 + 1, k)
    cols = jnp.broadcast_to(jnp.arange(n)[None, :], m0.shape)
    return (1.0 - frac) * h.buffer[m0 % L, cols] + frac * h.buffer[m1 % L, cols]


# ----------------------------------------------------------------------------- gains
def _six(x: Any) -> tuple[float, ...]:
    arr = np.asarray(x, dtype=np.float64)
    return tuple(float(v) for v in np.broadcast_to(arr, (6,)))


@pytree_dataclass
class NftsmGains:
    """Table 1 (and the few values the paper leaves out, marked ours)."""

    alpha: tuple[float, ...] = (0.2, 0.2, 0.2, 0.4, 0.4, 0.4)  # Table 1
    beta: tuple[float, ...] = (2.0, 2.0, 2.0, 4.0, 4.0, 4.0)  # Table 1
    p: int = static_field(default=7)  # Table 1
    q: int = static_field(default=5)  # Table 1
    g: int = static_field(default=9)  # Table 1
    h: int = static_field(default=5)  # Table 1
    tau: float = 0.01  # Table 1 (eq. 55)
    kappa1: tuple[float, ...] = (0.1, 0.1, 0.1, 1.0, 1.0, 1.0)  # Table 1
    kappa2: tuple[float, ...] = (2.0, 2.0, 2.0, 5.0, 5.0, 5.0)  # Table 1
    K1: tuple[float, ...] = (10.0, 10.0, 10.0, 20.0, 20.0, 20.0)  # Table 1
    K2: tuple[float, ...] = (2.0, 2.0, 2.0, 4.0, 4.0, 4.0)  # Table 1
    k_j1: tuple[float, ...] = (2.0, 2.0, 2.0, 5.0, 5.0, 5.0)  # Table 1
    k_ij: tuple[float, ...] = (4.0, 4.0, 4.0, 10.0, 10.0, 10.0)  # Table 1
    k_j2: tuple[float, ...] = (0.004, 0.004, 0.004, 0.01, 0.01, 0.01)  # Table 1
    sigma1: float = 0.01  # Table 1 (eq. 54)
    sigma2: float = 100.0  # Table 1 (eq. 54)
    F_M: float = 1.0  # ours (notes G10): Assumption 1's bound, < min kappa2
    k_u: float = 0.2785  # Sec. 3.2 (eq. 55)
    gamma: float | None = None  # ours (notes G9): None = q / p, Theorem 3 needs (0, 1)
    k_alpha: str = static_field(default="corrected")  # notes G7

    def __post_init__(self) -> None:
        if not _concrete(self):
            return
        for name in ("p", "q", "g", "h"):
            v = getattr(self, name)
            require(
                isinstance(v, (int, np.integer)) and v > 0 and v % 2 == 1,
                name,
                f"be a positive odd integer (got {v!r})",
                f"{_SRC}, eq. 36 ('they are all odd integers')",
            )
        pq, gh = self.p / self.q, self.g / self.h
        require(
            1 < pq < gh < 2,
            "p, q, g, h",
            f"satisfy 1 < p/q < g/h < 2 (got p/q = {pq:.4g}, g/h = {gh:.4g})",
            f"{_SRC}, eq. 36",
        )
        for name in ("alpha", "beta", "kappa1", "kappa2", "K1", "K2", "k_ij"):
            object.__setattr__(self, name, _six(getattr(self, name)))
            positive(name, getattr(self, name), f"{_T1} (positive definite diagonal)")
        for name in ("k_j1", "k_j2"):
            object.__setattr__(self, name, _six(getattr(self, name)))
            require(
                all(v >= 0 and math.isfinite(v) for v in getattr(self, name)),
                name,
                f"be >= 0 (got {getattr(self, name)})",
                _T1,
            )
        for name in ("tau", "sigma1", "sigma2", "F_M", "k_u"):
            positive(name, getattr(self, name), _T1)
        require(
            min(self.kappa2) > float(self.F_M),
            "kappa2",
            f"exceed F_M = {float(self.F_M):g} in every component (got {self.kappa2})",
            f"{_SRC}, eq. 55 (kappa_2i^k > F_M)",
        )
        if self.gamma is not None:
            in_open("gamma", self.gamma, 0.0, 1.0, f"{_SRC}, Theorem 3 (0 < gamma < 1)")
        require(
            self.k_alpha in K_ALPHA_FORMS,
            "k_alpha",
            f"be one of {K_ALPHA_FORMS} (got {self.k_alpha!r})",
            "notes G7",
        )

    @property
    def gamma_value(self) -> Any:
        return self.q / self.p if self.gamma is None else self.gamma

    def K_beta(self) -> Array:
        return self.q / (self.p * jnp.asarray(self.beta))

    def K_alpha(self) -> Array:
        a = jnp.asarray(self.alpha)
        return self.g * a / self.h if self.k_alpha == "corrected" else self.q / (self.p * a)


# ----------------------------------------------------------------------------- actuator
@pytree_dataclass
class WrenchSaturation:
    """Sec. 4: ||tau_i|| <= 1 N m and ||u_i|| <= 10 N per follower by radial scaling
    (``mode="norm"``, "bounded magnitude") or |tau_i^k| <= 1, |u_i^k| <= 10 per axis
    (``"axis"``). Input and output are the flat [tau_1; u_1; ...] (6 n,)."""

    torque_limit: float = 1.0  # N m, Sec. 4
    force_limit: float = 10.0  # N, Sec. 4
    mode: str = static_field(default="norm")

    def __post_init__(self) -> None:
        if not _concrete(self):
            return
        for name in ("torque_limit", "force_limit"):
            v = float(getattr(self, name))
            require(v > 0 and not math.isnan(v), name, f"be > 0 (got {v})", "Sec. 4")
        require(
            self.mode in SATURATION_MODES,
            "saturation",
            f"be one of {SATURATION_MODES} (got {self.mode!r})",
            "notes G17",
        )

    def __call__(self, t: Array, u: Array) -> Array:
        w = jnp.asarray(u).reshape(-1, 6)
        tau, f = w[:, :3], w[:, 3:]
        if self.mode == "axis":
            tau = jnp.clip(tau, -self.torque_limit, self.torque_limit)
            f = jnp.clip(f, -self.force_limit, self.force_limit)
        else:
            tau = tau * _radial(tau, self.torque_limit)
            f = f * _radial(f, self.force_limit)
        return jnp.concatenate([tau, f], axis=-1).reshape(-1)


def _radial(x: Array, limit: ArrayLike) -> Array:
    r = jnp.sqrt(jnp.sum(x * x, axis=-1, keepdims=True))
    return jnp.minimum(1.0, limit / jnp.where(r > 0, r, 1.0))


# ----------------------------------------------------------------------------- controller
class FormationState(NamedTuple):
    W: Array  # (n, 6, M) fuzzy weights (eq. 54), W(0) = 0 (Table 1)
    history: DelayHistory  # past S of every follower


_SIX = ("ang_x", "ang_y", "ang_z", "lin_x", "lin_y", "lin_z")
_XYZ = ("x", "y", "z")
_F = ("follower",)
_FN = ("follower", "neighbour")


@pytree_dataclass
class FormationNFTSM(OutputFromUpdate):
    """Eq. 51-55 for n followers, sampled at ``sample_time`` (see the module docstring).

    ``fuzzy=0`` drops the FLS (W xi = 0, no adaptation; the ablation's "no fuzzy"),
    ``consensus=0`` drops Gamma_rc entirely ("no consensus"). Both are data (0 or 1), as
    are no delays, fixed topology and scaled delays (:class:`SinusoidalDelays` scale,
    :func:`fixed_topology`), so every ablation variant is one trial of one batch.
    """

    gains: NftsmGains = NftsmGains()
    fls: FuzzySystem = FuzzySystem()
    delays: Any = SinusoidalDelays()
    topology: SwitchingTopology = eq86_topology()
    m: float = 100.0  # kg, nominal (Sec. 4)
    J: tuple[tuple[float, ...], ...] = ((22.0, 0, 0), (0, 20.0, 0), (0, 0, 23.0))  # Sec. 4
    gravity: Gravity = Gravity()  # the controller's f(Xi), eq. 6-9 (notes G21)
    n: int = static_field(default=4)
    sample_time: float = static_field(default=0.01)  # s, the control step
    history_length: int = static_field(default=601)  # samples in the ring buffer
    fuzzy: float = 1.0  # 1: FLS on (eq. 51, 54); 0: the ablation's "no fuzzy"
    consensus: float = 1.0  # 1: Gamma_rc on (eq. 52); 0: "no consensus"

    signal_info: ClassVar[dict[str, SignalInfo]] = {
        "S": SignalInfo("SI (rad, m)", _SIX, "NFTSM sliding variable S_i, eq. 36", _F),
        "e": SignalInfo("rad (Phi); m (phi)", _SIX, "eta_i, eq. 16", _F),
        "lambda": SignalInfo("1", None, "switch lambda_i, eq. 53", _F),
        "W_norm": SignalInfo("N", None, "Frobenius norm of W_i (eq. 54)", _F),
        "fls_output": SignalInfo("N m; N", _SIX, "W_i xi_i", _F),
        "gamma_eq": SignalInfo("N m; N", _SIX, "equivalent term, eq. 51", _F),
        "gamma_sc": SignalInfo("N m; N", _SIX, "station-keeping term, eq. 51", _F),
        "gamma_rc": SignalInfo("N m; N", _SIX, "consensus term, eq. 52", _F),
        "torque_cmd": SignalInfo("N m", _XYZ, "commanded tau_c,i (before saturation)", _F),
        "force_cmd": SignalInfo("N", _XYZ, "commanded u_c,i (before saturation)", _F),
        "delays": SignalInfo("s", None, "T_ij(t) in force (receiver i, sender j)", _FN),
        "links": SignalInfo("1", None, "o_ij(t) in force (receiver i, sender j)", _FN),
    }

    def __post_init__(self) -> None:
        if not _concrete((self.m, self.J, self.sample_time)):
            return
        n = int(self.n)
        require(n >= 1, "n", f"be >= 1 followers (got {n})")
        positive("m", self.m, "Sec. 4 (nominal mass)")
        J = np.asarray(self.J, dtype=np.float64)
        J = np.diag(J) if J.shape == (3,) else J
        require(J.shape == (3, 3), "J", f"be 3x3 (got {J.shape})", "Sec. 4")
        eig = np.linalg.eigvalsh(0.5 * (J + J.T))
        require(
            np.allclose(J, J.T) and bool(np.all(eig > 0)),
            "J",
            f"be symmetric positive definite, no negative inertia (eigenvalues {eig})",
            "Sec. 4",
        )
        object.__setattr__(self, "J", tuple(tuple(float(v) for v in r) for r in J))
        positive("sample_time", self.sample_time, "the control step")
        for name in ("fuzzy", "consensus"):
            v = getattr(self, name)
            require(v in (0, 1), name, f"be 1 (on) or 0 (off) (got {v!r})")
            object.__setattr__(self, name, float(v))
        require(
            int(self.history_length) >= 2,
            "history_length",
            f"be >= 2 samples (got {self.history_length})",
        )
        require(
            self.topology.n == n,
            "topology adjacency",
            f"be {n} x {n}, one row and column per follower (got {self.topology.n} x "
            f"{self.topology.n})",
            "eq. 86",
        )
        dn = getattr(self.delays, "n", n)
        require(
            dn == n,
            "delays",
            f"be {n} x {n}, one row and column per follower (got {dn} x {dn})",
            "eq. 85",
        )
        require(
            callable(getattr(self.delays, "max_delay", None)),
            "delays",
            "give max_delay() (its longest T_ij, s), so the history buffer can be checked",
            "eq. 85",
        )
        longest = float(self.delays.max_delay())
        cover = (int(self.history_length) - 1) * float(self.sample_time)
        if longest > cover + 1e-12:
            raise ParameterError(
                f"delays must not exceed the history buffer: the longest T_ij is "
                f"{longest:.4g} s but history_length = {self.history_length} samples of "
                f"{self.sample_time} s cover {cover:.4g} s (eq. 85; raise history_length to "
                f">= {math.ceil(longest / float(self.sample_time) - 1e-9) + 1})"
            )

    # ------------------------------------------------------------------ pieces
    @property
    def Xi(self) -> Array:
        return jnp.concatenate([jnp.diag(jnp.asarray(self.J)), jnp.full(3, self.m)])

    def _xi_mul(self, a: Array) -> Array:
        """Xi a = [J a_w; m a_v]."""
        return jnp.concatenate([matvec(jnp.asarray(self.J), a[:3]), self.m * a[3:]])

    def surface(self, eta: Array, V_rel: Array) -> Array:
        """S = eta + alpha [eta]^{g/h} + beta [V_tilde]^{p/q} (eq. 36); any leading axes."""
        gn = self.gains
        return (
            eta
            + jnp.asarray(gn.alpha) * sig(eta, gn.g / gn.h)
            + jnp.asarray(gn.beta) * sig(V_rel, gn.p / gn.q)
        )

    def sliding_equivalent(self, eta: Array, V_rel: Array) -> Array:
        """-Xi K_beta (I + K_alpha |eta|^{g/h-1}) G(eta) [V_tilde]^{2-p/q} (eq. 51)."""
        gn = self.gains
        a = matvec(se3.G(eta), sig(V_rel, 2.0 - gn.p / gn.q))
        a = gn.K_beta() * (1.0 + gn.K_alpha() * abs_pow(eta, gn.g / gn.h - 1.0)) * a
        return -self._xi_mul(a)

    def feedforward(
        self, chi: Array, V: Array, chi_rel: Array, V_rel: Array, V_o: Array, V_o_dot: Array
    ) -> Array:
        """-f(Xi) - Xi H_i (eq. 27, 51) with the nominal Xi. ad*_V Xi V is evaluated as
        [-omega x J omega; -m omega x v] (its -v x m v row term is zero exactly)."""
        J = jnp.asarray(self.J)
        w, v = V[:3], V[3:]
        coad = jnp.concatenate([-jnp.cross(w, matvec(J, w)), -self.m * jnp.cross(w, v)])
        AdV = se3.Ad_inv(chi_rel)
        rel = matvec(se3.ad(V_rel), matvec(AdV, V_o)) - matvec(AdV, V_o_dot)
        XiH = coad + self._xi_mul(rel)
        f = gravity_wrench(chi[:3, 3], chi[:3, :3], J, self.m, self.gravity)
        return -f - XiH

    def _robust(self, kappa: Any, S: Array) -> Array:
        k = jnp.asarray(kappa)
        return k * jnp.tanh(6.0 * self.gains.k_u * k * S / self.gains.tau)

    # ------------------------------------------------------------------ contract
    def init(self, t0: Array, y0: FormationMeasurement, ref0: Any) -> FormationState:
        S0 = self.surface(jnp.asarray(y0.eta), jnp.asarray(y0.V_rel))
        W0 = jnp.zeros((int(self.n), 6, self.fls.rules))
        return FormationState(W0, history_init(S0, int(self.history_length)))

    def output_and_update(self, t: Array, z: FormationState, y: FormationMeasurement, ref: Any):
        gn, n = self.gains, int(self.n)
        eta, V_rel = jnp.asarray(y.eta), jnp.asarray(y.V_rel)
        S = self.surface(eta, V_rel)  # (n, 6)
        eq = jax.vmap(self.sliding_equivalent)(eta, V_rel)
        ff = jax.vmap(lambda c, v, cr, vr: self.feedforward(c, v, cr, vr, y.V_o, y.V_o_dot))(
            y.chi, y.V, y.chi_rel, V_rel
        )
        gamma_eq = eq + ff
        xi = jax.vmap(self.fls.basis)(S)  # (n, M)
        fls = self.fuzzy * jnp.sum(z.W * xi[:, None, :], axis=-1)
        lam = (jnp.linalg.norm(fls, axis=-1) <= gn.F_M).astype(S.dtype)[:, None]
        gamma_sc = (
            -jnp.asarray(gn.K1) * S
            - jnp.asarray(gn.K2) * sig(S, gn.gamma_value)
            - lam * (fls + self._robust(gn.kappa1, S))
            - (1.0 - lam) * self._robust(gn.kappa2, S)
        )
        T = self.delays(t)  # (n, n)
        o = self.topology(t)  # (n, n), zero diagonal
        hist = history_push(z.history, S)
        Sd = history_read(hist, T, float(self.sample_time))  # (n, n, 6)
        nd = jnp.sqrt(jnp.sqrt(jnp.sum(Sd * Sd, axis=-1)))  # ||S_j(t - T_ij)||^{1/2}
        gamma_rc = self.consensus * (
            -(n - 1) * jnp.asarray(gn.k_ij) * S
            + jnp.asarray(gn.k_j1) * jnp.sum(o[..., None] * Sd, axis=1)
            - jnp.asarray(gn.k_j2) * jnp.sign(S) * jnp.sum(o * nd, axis=-1)[:, None]
        )
        u = gamma_eq + gamma_sc + gamma_rc
        signals = {
            "S": S,
            "lambda": lam[:, 0],
            "W_norm": jnp.sqrt(jnp.sum(z.W * z.W, axis=(-2, -1))),
            "fls_output": fls,
            "gamma_eq": gamma_eq,
            "gamma_sc": gamma_sc,
            "gamma_rc": gamma_rc,
            "torque_cmd": u[:, :3],
            "force_cmd": u[:, 3:],
            "delays": T,
            "links": o,
        }

        def next_state(u_applied: Array) -> FormationState:
            K3 = (gn.p / gn.q) * jnp.asarray(gn.beta) * abs_pow(V_rel, gn.p / gn.q - 1.0)
            W_dot = (
                self.fuzzy
                * lam[:, :, None]
                * gn.sigma1
                * ((K3 * S)[:, :, None] * xi[:, None, :] - gn.sigma2 * z.W)
            )
            return FormationState(z.W + float(self.sample_time) * W_dot, hist)

        return u.reshape(-1), signals, next_state

    def derivative(self, t: Array, z: Any, y: Any, ref: Any, u_applied: Array) -> Any:
        raise ParameterError(
            "FormationNFTSM is a discrete-time block (ring buffer of S, Euler-stepped "
            "weights): run it in sampled mode with control_dt = sample_time"
        )


# ----------------------------------------------------------------------------- Theorem 3
def residual_sets(V_rel: ArrayLike, gains: NftsmGains, Xi: ArrayLike) -> dict[str, np.ndarray]:
    """Theorem 3 (eq. 68, 81) along a run, element-wise over leading axes of V_rel (..., 6):
    K3 = diag(p beta |V_tilde|^{p/q-1} / q), c1 = lambda_max(K3) tau,
    a1 = lambda_min(K3 K1) 2 / lambda_max(Xi), a2 = lambda_min(K3 K2) (2/lambda_max(Xi))^{(g+1)/2},
    a3 = lambda_min(Xi) / 2, Delta = min(sqrt(c1/(a1 a3)), sqrt((c1/a2)^{2/(g+1)} / a3))
    (g = gamma) and the configuration bound min(Delta, (Delta/alpha^k)^{h/g}) per component.
    K3 -> 0 as any V_tilde^k -> 0, so Delta is infinite there (the set is then vacuous)."""
    V = np.asarray(V_rel, dtype=np.float64)
    Xi = np.asarray(Xi, dtype=np.float64)
    gm = float(gains.gamma_value)
    K3 = (gains.p / gains.q) * np.asarray(gains.beta) * np.abs(V) ** (gains.p / gains.q - 1.0)
    c1 = K3.max(axis=-1) * float(gains.tau)
    lmax, lmin = float(Xi.max()), float(Xi.min())
    a1 = (K3 * np.asarray(gains.K1)).min(axis=-1) * 2.0 / lmax
    a2 = (K3 * np.asarray(gains.K2)).min(axis=-1) * (2.0 / lmax) ** ((gm + 1) / 2)
    a3 = lmin / 2.0
    with np.errstate(divide="ignore", invalid="ignore"):
        d1 = np.sqrt(c1 / (a1 * a3))
        d2 = np.sqrt((c1 / a2) ** (2.0 / (gm + 1)) / a3)
    delta = np.fmin(d1, d2)
    delta = np.where(np.isnan(delta), np.inf, delta)
    alpha = np.asarray(gains.alpha)
    eta_bound = np.minimum(delta[..., None], (delta[..., None] / alpha) ** (gains.h / gains.g))
    return {"Delta": delta, "Delta1": d1, "Delta2": d2, "eta_bound": eta_bound}
