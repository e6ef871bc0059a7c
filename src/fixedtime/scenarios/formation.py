"""The formation paper's experiments as data (Zhang, Ye, Liu, Sun, J. Franklin Inst. 2017).

The paper claims **practical finite-time** convergence (Theorem 3: to residual sets in
finite time), not fixed-time.

* ``formation/figs3-6``: Sec. 4, four followers about a virtual leader on a 500 km circle,
  the tetrahedron of Fig. 2, the initial states of eq. 82, eq. 83 uncertainty, eq. 84
  disturbances, the delays of eq. 85 and the switching links of eq. 86, Table 1's gains,
  10 N / 1 N m saturation, 150 s at a 10 ms control step (plant RK4 at the same step).
  Both readings of the initial states (notes Sec. 4.4, second reading) are the key
  ``initial_reading``: ``"printed-velocities"`` (default: the printed omega_i(0), v_i(0) with
  C_i(0) = D E_i^T D C_o(0), D = diag(-1, 1, 1), the only attitudes that fit them) or
  ``"text-attitudes"`` (C_i(0) = C_o(0) E_i as the text reads, V_tilde_i(0) = 0).
* ``formation/ablation``: the ablation's variants side by side, one batch (``variant``
  = "all"): the paper's law, no fuzzy term, no consensus term, no links (o_ij = 0, the
  -k_ij S_i damping kept), no delays, fixed topology (every link up), delays x0.5, x2, x4.
* ``formation/montecarlo``: beyond the paper, through ``fixedtime montecarlo``: per
  trial the true inertia and mass uncertainties, the disturbance phases and the delay
  offsets are drawn (:func:`_sample`).

Every key is settable with ``--set KEY=VALUE``; every gap is a row of
``docs/assumptions.md`` (Formation).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import xarray as xr

from fixedtime.controllers.formation_nftsm import (
    EQ85_OFFSETS,
    EQ86_SHIFTS,
    K_ALPHA_FORMS,
    SATURATION_MODES,
    FormationNFTSM,
    NftsmGains,
    SinusoidalDelays,
    SwitchingTopology,
    WrenchSaturation,
    eq86_topology,
)
from fixedtime.controllers.passive import Passive
from fixedtime.core import se3
from fixedtime.core.pytree import pytree_dataclass, replace, stack
from fixedtime.core.validate import ParameterError
from fixedtime.disturbances.formation import FormationDisturbance
from fixedtime.observers.fuzzy import FUZZY_INPUTS, MU7_FORMS, FuzzySets, FuzzySystem
from fixedtime.plants.spacecraft import (
    LEADER_MODELS,
    Formation,
    FormationParams,
    Gravity,
    VirtualLeader,
    split_body,
    tetrahedron_offsets,
)
from fixedtime.scenarios.registry import (
    ControllerSpec,
    Experiment,
    Param,
    Scenario,
    register_controller,
    register_scenario,
    sim_config,
)
from fixedtime.scenarios.schema import (
    any_of,
    boolean,
    choice,
    integer,
    nonnegative,
    odd,
    positive,
    real,
    reals,
    vector,
    vectors,
)
from fixedtime.settings import SettingError
from fixedtime.sim.loop import ClosedLoop

PAPER = "spacecraft-formation-se3-fuzzy"
FAMILY = "formation"
OURS = "our choice (docs/assumptions.md, Formation)"
T1 = "Table 1"
N = 4  # followers, Sec. 4

# eq. 82 and Sec. 4: initial relative positions (leader body frame, m), Euler angles
# (S1: 1-3 with the third angle 0; S2-S4: 3-1-3), printed body velocities
R0_PRINTED = ((2.0, 2.0, 2.0), (6.0, 3.0, 5.0), (6.0, 8.0, 0.0), (12.0, 0.0, 0.0))
EULER_PRINTED = (
    (math.pi / 6, math.pi / 6, 0.0),
    (math.pi / 6,) * 3,
    (math.pi / 4,) * 3,
    (math.pi / 12,) * 3,
)
EULER_SEQUENCES = ((1, 3, 3), (3, 1, 3), (3, 1, 3), (3, 1, 3))  # axes, notes G18
OMEGA0_PRINTED = (
    (0.000009, 0.0006, 0.00093),
    (0.00049, 0.0007, 0.0007),
    (0.00076, 0.00074, 0.00031),
    (0.0002, 0.00044, 0.001),
)
V0_PRINTED = (  # km/s in eq. 82, here m/s
    (3441.5, 5698.84, -3692.0),
    (3743.6, 3179.5, -5816.2),
    (3625.4, -937.64, -6627.9),
    (2463.9, 6396.9, -3310.67),
)
READINGS = ("printed-velocities", "text-attitudes")
VARIANTS = (
    "paper",
    "no-fuzzy",
    "no-consensus",
    "no-links",
    "no-delays",
    "fixed-topology",
    "delay-x0.5",
    "delay-x2",
    "delay-x4",
)
TOPOLOGIES = ("eq86", "fixed", "none")


@pytree_dataclass
class NoReference:
    """The desired configuration chi_di is the plant's (FormationParams.offsets, C_id = I);
    the measurement gives eta_i directly, so there is no reference signal."""

    def init(self, t0: Any, y0: Any) -> tuple:
        return ()

    def output(self, t: Any, r: tuple, y: Any) -> tuple[tuple, dict]:
        return (), {}

    def derivative(self, t: Any, r: tuple, y: Any) -> tuple:
        return ()


def formation_error(ref: Any, y: Any) -> jax.Array:
    """e = eta_i = [Phi_i; phi_i] per follower (eq. 16), what Figs. 3 and 5 plot."""
    return y.eta


# ----------------------------------------------------------------------------- controller
_G, _FS = NftsmGains(), FuzzySets()


def _g6(value: tuple[float, ...], ge: bool = False, source: str = T1) -> Param:
    spec = vector(6, ge=0, source=source) if ge else vector(6, gt=0, source=source)
    return Param(value, "SI", source, "diagonal, [attitude x3, translation x3]", spec)


NFTSM_KEYS: dict[str, Param] = {
    "alpha": _g6(_G.alpha),
    "beta": _g6(_G.beta),
    "p": Param(_G.p, "", T1, "odd; 1 < p/q < g/h < 2 (eq. 36)", odd("eq. 36")),
    "q": Param(_G.q, "", T1, "odd", odd("eq. 36")),
    "g": Param(_G.g, "", T1, "odd", odd("eq. 36")),
    "h": Param(_G.h, "", T1, "odd", odd("eq. 36")),
    "tau": Param(_G.tau, "", T1, "robust-term width, eq. 55", positive(T1)),
    "kappa1": _g6(_G.kappa1),
    "kappa2": _g6(_G.kappa2),
    "K1": _g6(_G.K1),
    "K2": _g6(_G.K2),
    "k_j1": _g6(_G.k_j1, ge=True),
    "k_ij": _g6(_G.k_ij),
    "k_j2": _g6(_G.k_j2, ge=True),
    "sigma1": Param(_G.sigma1, "", T1, "adaptation gain, eq. 54", positive(T1)),
    "sigma2": Param(_G.sigma2, "", T1, "leakage, eq. 54", positive(T1)),
    "F_M": Param(_G.F_M, "N", f"{OURS} (notes G10)", "Assumption 1, < min kappa2", positive()),
    "k_u": Param(_G.k_u, "", "Sec. 3.2", "tanh constant of eq. 55", positive()),
    "gamma": Param(
        "q/p",
        "",
        f"{OURS} (notes G9)",
        "exponent of K2 [S]^gamma: 'q/p' or a number in (0, 1)",
        any_of(real(gt=0, lt=1), choice("q/p")),
    ),
    "k_alpha": Param(
        "corrected",
        "",
        f"{OURS} (notes G7)",
        "g alpha / h or the printed q / (p alpha)",
        choice(*K_ALPHA_FORMS),
    ),  # fmt: skip
    "fuzzy": Param(True, "", "eq. 51, 54", "FLS term and adaptation on", boolean()),
    "consensus": Param(True, "", "eq. 52", "Gamma_rc on", boolean()),
    "fls_input": Param(
        "norm", "", f"{OURS} (notes G11)", "S/(||S||+eps) or S/(|S|+eps)", choice(*FUZZY_INPUTS)
    ),
    "mu7": Param(
        "printed",
        "",
        f"{OURS} (notes second reading)",
        "mu_7 as printed or mirrored",
        choice(*MU7_FORMS),
    ),  # fmt: skip
    "fls_eps": Param(1e-4, "", "eq. 87", "denominator guard of the FLS input", positive()),
}


def _gains(v: Mapping[str, Any]) -> NftsmGains:
    six = ("alpha", "beta", "kappa1", "kappa2", "K1", "K2", "k_j1", "k_ij", "k_j2")
    return NftsmGains(
        **{k: tuple(v[k]) for k in six},
        **{k: int(v[k]) for k in ("p", "q", "g", "h")},
        **{k: float(v[k]) for k in ("tau", "sigma1", "sigma2", "F_M", "k_u")},
        gamma=None if v["gamma"] == "q/p" else float(v["gamma"]),
        k_alpha=v["k_alpha"],
    )


def _build_nftsm(v: Mapping[str, Any], ctx: Mapping[str, Any]) -> FormationNFTSM:
    fls = FuzzySystem(FuzzySets(mu7=v["mu7"]), eps=float(v["fls_eps"]), input_mode=v["fls_input"])
    return FormationNFTSM(
        gains=_gains(v),
        fls=fls,
        delays=ctx["delays"],
        topology=ctx["topology"],
        m=ctx["m"],
        J=ctx["J"],
        gravity=ctx["gravity"],
        n=ctx["n"],
        sample_time=ctx["control_dt"],
        history_length=ctx["history_length"],
        fuzzy=float(bool(v["fuzzy"])),
        consensus=float(bool(v["consensus"])),
    )


register_controller(
    ControllerSpec(
        "nftsm",
        FAMILY,
        _build_nftsm,
        NFTSM_KEYS,
        "adaptive fuzzy NFTSM consensus (eq. 36, 51-55), practical finite-time",
    )
)
register_controller(
    ControllerSpec("passive", FAMILY, lambda v, ctx: Passive(input_dim=6 * ctx["n"]), {}, "zero")
)


# ----------------------------------------------------------------------------- keys
_D = FormationDisturbance()


def _common(variant: str, output_dt: float = 0.1) -> dict[str, Param]:
    return {
        "t_final": Param(150.0, "s", f"{OURS} (notes G20)", "", positive()),
        "dt": Param(0.01, "s", f"{OURS} (notes G15)", "plant RK4 step", positive()),
        "control_dt": Param(
            0.01, "s", "issue 11 (10 ms control step)", "controller sample (ZOH)", positive()
        ),
        "output_dt": Param(output_dt, "s", OURS, "logging interval", positive()),
        "leader": Param(
            "keplerian",
            "",
            f"{OURS} (notes G4, second reading)",
            "virtual leader model",
            choice(*LEADER_MODELS),
        ),  # fmt: skip
        "gravity_j2": Param(True, "", "eq. 8", "J2 in plant and controller", boolean()),
        "gravity_extended": Param(True, "", "eq. 7", "second-order extended-body force", boolean()),
        "gravity_gradient": Param(True, "", "eq. 9", "gravity-gradient torque", boolean()),
        "apex_height": Param(
            "printed",
            "",
            f"{OURS} (notes G6)",
            "R2f z = 5 sqrt(3/2) or 5 sqrt(2/3)",
            choice("printed", "regular"),
        ),  # fmt: skip
        "initial_reading": Param(
            "printed-velocities",
            "",
            f"{OURS} (notes Sec. 4.4, second reading)",
            "eq. 82: printed velocities with the attitudes that fit them, or text attitudes "
            "with V_tilde(0) = 0",
            choice(*READINGS),
        ),
        "relative_positions0": Param(
            R0_PRINTED, "m", "Sec. 4", "R_i/o(0) in the leader body frame", vectors(3)
        ),
        "euler_angles": Param(
            EULER_PRINTED,
            "rad",
            "Sec. 4",
            "S1: 1-3 (third angle 0), S2-S4: 3-1-3",
            vectors(3, ge=-math.pi, le=math.pi),
        ),  # fmt: skip
        "euler_sequences": Param(
            EULER_SEQUENCES,
            "",
            "Sec. 4, notes G18",
            "axes of E_i = R_a R_b R_c per follower (1 = x, 2 = y, 3 = z; active, intrinsic)",
            vectors(3, ge=1, le=3),
        ),
        "omega0": Param(OMEGA0_PRINTED, "rad/s", "eq. 82", "printed omega_i(0)", vectors(3)),
        "v0": Param(V0_PRINTED, "m/s", "eq. 82 (km/s)", "printed v_i(0)", vectors(3)),
        "mass": Param(100.0, "kg", "Sec. 4 (as [22])", "nominal m, controller and plant", real()),
        "inertia": Param(
            (22.0, 20.0, 23.0),
            "kg m^2",
            "Sec. 4 (as [22])",
            "nominal principal moments J; must be a rigid body's (positive, I1 + I2 >= I3)",
            vector(3),
        ),
        "inertia_uncertainty": Param(
            (0.3, 0.4, 0.3, 0.4), "", "eq. 83", "Delta J_i / J", reals(gt=-1)
        ),
        "mass_uncertainty": Param(
            (0.1, 0.15, 0.2, 0.2), "", "eq. 83", "Delta m_i / m", reals(gt=-1)
        ),
        "disturbance": Param("paper", "", "eq. 84", "", choice("paper", "none")),
        "torque_amplitude": Param(_D.torque_amplitude, "N m", "eq. 84", "", nonnegative()),
        "force_amplitude": Param(_D.force_amplitude, "N", "eq. 84", "", nonnegative()),
        "d_phase": Param(
            ((0.0,) * 6,) * N,
            "rad",
            "ours (Monte Carlo)",
            "added to eq. 84's phase i",
            vectors(6),
        ),  # fmt: skip
        "delay_scale": Param(1.0, "", "ours (ablation)", "T_ij x scale; 0: none", nonnegative()),
        "delay_mean": Param(0.8, "s", "eq. 85", "", nonnegative()),
        "delay_amplitude": Param(0.25, "s", "eq. 85 (0.5 sin cos)", "", nonnegative()),
        "delay_frequency": Param(0.4, "rad/s", "eq. 85 (2/5)", "", nonnegative()),
        "delay_offsets": Param(
            EQ85_OFFSETS, "s", "eq. 85", "T_ij - T_12, row i receives from j", vectors(N)
        ),
        "topology": Param(
            "eq86",
            "",
            "eq. 86",
            "switching links, every link up, or none",
            choice(*TOPOLOGIES),
        ),  # fmt: skip
        "topology_shifts": Param(
            EQ86_SHIFTS, "s", "eq. 86", "o_ij(t) = o_12(t + s_ij)", vectors(N)
        ),
        "topology_period": Param(7.0, "s", "eq. 86", "", positive()),
        "topology_on": Param(
            6.0, "s", "eq. 86", "up while mod(t + s, period) <= on", nonnegative()
        ),
        "history_length": Param(
            "auto",
            "samples",
            OURS,
            "ring buffer of S, covering (L - 1) control_dt s; 'auto': the longest delay of "
            "the scenario's variants + 0.1 s, rounded up to whole seconds",
            any_of(integer(ge=2, le=100000), choice("auto")),
        ),
        "saturation": Param(
            "norm",
            "",
            f"{OURS} (notes G17)",
            "norm ball or per-axis clip",
            choice(*SATURATION_MODES),
        ),  # fmt: skip
        "torque_limit": Param(1.0, "N m", "Sec. 4", "", positive()),
        "force_limit": Param(10.0, "N", "Sec. 4", "", positive()),
        "variant": Param(
            variant,
            "",
            "issue 11 (ablation)",
            "one variant or 'all' (batched)",
            choice(*VARIANTS, "all"),
        ),  # fmt: skip
    }


# ----------------------------------------------------------------------------- building
def _n(v: Mapping[str, Any]) -> int:
    n = len(v["relative_positions0"])
    keys = ("euler_angles", "euler_sequences", "omega0", "v0")
    for key in (*keys, "inertia_uncertainty", "mass_uncertainty"):
        if len(v[key]) != n:
            raise SettingError(
                f"{key} must have one entry per follower ({n}, as relative_positions0), "
                f"got {len(v[key])}"
            )
    if n != N:
        raise SettingError(f"relative_positions0 must list the {N} followers of Sec. 4 (got {n})")
    for key in ("delay_offsets", "topology_shifts", "d_phase"):
        if len(v[key]) != n:
            raise SettingError(f"{key} must have {n} rows, one per follower (got {len(v[key])})")
    if any(float(a) not in (1.0, 2.0, 3.0) for seq in v["euler_sequences"] for a in seq):
        raise SettingError(
            f"euler_sequences must list the axes 1, 2 or 3 (got {v['euler_sequences']})"
        )
    return n


def gravity(v: Mapping[str, Any]) -> Gravity:
    return Gravity(
        include_j2=bool(v["gravity_j2"]),
        extended_body=bool(v["gravity_extended"]),
        gravity_gradient=bool(v["gravity_gradient"]),
    )


def plant(v: Mapping[str, Any]) -> Formation:
    params = FormationParams(
        m=float(v["mass"]),
        J=tuple(float(x) for x in v["inertia"]),
        inertia_uncertainty=tuple(v["inertia_uncertainty"]),
        mass_uncertainty=tuple(v["mass_uncertainty"]),
        offsets=tetrahedron_offsets(v["apex_height"]),
    )
    return Formation(params=params, leader=VirtualLeader(model=v["leader"]), gravity=gravity(v))


def delays(v: Mapping[str, Any], scale: float = 1.0) -> SinusoidalDelays:
    return SinusoidalDelays(
        offsets=tuple(tuple(r) for r in v["delay_offsets"]),
        mean=float(v["delay_mean"]),
        amplitude=float(v["delay_amplitude"]),
        frequency=float(v["delay_frequency"]),
        scale=float(v["delay_scale"]) * scale,
    )


def topology(v: Mapping[str, Any], links: str | None = None) -> SwitchingTopology:
    """Eq. 86 from the keys; ``"fixed"``/``"none"``: every link up / down, as data of the
    same shape as eq. 86's (so the variants batch together)."""
    base = eq86_topology(
        tuple(tuple(r) for r in v["topology_shifts"]),
        float(v["topology_period"]),
        float(v["topology_on"]),
    )
    mode = links or v["topology"]
    if mode == "eq86":
        return base
    n = base.n
    A = tuple(tuple(float(mode == "fixed" and i != j) for j in range(n)) for i in range(n))
    return SwitchingTopology(base.times, (A,) * len(base.times), base.period)


def _rot(axis: int, a: float) -> np.ndarray:
    """The active rotation by ``a`` about body axis 1 (x), 2 (y) or 3 (z)."""
    c, s = math.cos(a), math.sin(a)
    if axis == 1:
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == 2:
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def euler_rotation(angles: Any, axes: Any = (3, 1, 3)) -> np.ndarray:
    """E = R_a1(angles[0]) R_a2(angles[1]) R_a3(angles[2]) (active, intrinsic): by default
    (key ``euler_sequences``) S1 1-3-3 (the printed 1-3, its third angle 0) and the others
    3-1-3, notes G18."""
    (a, b, c), (i, j, k) = (float(x) for x in angles), (int(x) for x in axes)
    return _rot(i, a) @ _rot(j, b) @ _rot(k, c)


# compiled once per process: op by op it cost ~11 ms of every Monte Carlo trial's setup
_ad_inv = jax.jit(lambda C, r: se3.Ad_inv(se3.matrix(C, r)))


def initial_relative(v: Mapping[str, Any], p: Formation) -> tuple[np.ndarray, ...]:
    """(C_i/o(0), R_i/o(0), V_tilde_i(0)) per follower under ``initial_reading``."""
    lead = split_body(p.leader.initial_state())
    Co, Vo = np.asarray(lead.C), np.asarray(lead.V)
    R = np.asarray(v["relative_positions0"], dtype=np.float64)
    D = np.diag([-1.0, 1.0, 1.0])
    C_rel, V_rel = [], []
    for i in range(len(R)):
        E = euler_rotation(v["euler_angles"][i], v["euler_sequences"][i])
        if v["initial_reading"] == "text-attitudes":
            C_rel.append(E)
            V_rel.append(np.zeros(6))
            continue
        Ci = D @ E.T @ D @ Co
        Cr = Co.T @ Ci
        Vi = np.concatenate([np.asarray(v["omega0"][i]), np.asarray(v["v0"][i])])
        Ad = np.asarray(_ad_inv(jnp.asarray(Cr), jnp.asarray(R[i])))
        C_rel.append(Cr)
        V_rel.append(Vi - Ad @ Vo)
    return np.stack(C_rel), R, np.stack(V_rel)


def _disturbance(v: Mapping[str, Any], n: int) -> FormationDisturbance:
    on = v["disturbance"] == "paper"
    return FormationDisturbance(
        n_followers=n,
        torque_amplitude=float(v["torque_amplitude"]) if on else 0.0,
        force_amplitude=float(v["force_amplitude"]) if on else 0.0,
        phase_shift=tuple(tuple(float(x) for x in r) for r in v["d_phase"]),
    )


MAX_HISTORY_S = 1e4  # s: a longer delay needs a buffer beyond any run's memory
VARIANT_DELAY_SCALE = {"no-delays": 0.0, "delay-x0.5": 0.5, "delay-x2": 2.0, "delay-x4": 4.0}


def history_length(v: Mapping[str, Any]) -> int:
    """The ``history_length`` key, or for ``"auto"``: the longest delay of every variant the
    scenario runs, plus 0.1 s, rounded up to whole seconds (so Monte Carlo trials whose
    delay offsets move by +-0.1 s share one buffer size and batch together), in samples
    plus the buffer's current slot."""
    if v["history_length"] != "auto":
        return int(v["history_length"])
    names = VARIANTS if v["variant"] == "all" else (v["variant"],)
    scale = max(VARIANT_DELAY_SCALE.get(k, 1.0) for k in names)
    longest = delays(v, scale).max_delay()
    if not longest <= MAX_HISTORY_S:
        raise ParameterError(
            f"delays must stay below {MAX_HISTORY_S:g} s for a history buffer (the longest "
            f"T_ij is {longest:.4g} s), eq. 85"
        )
    seconds = max(1, math.ceil(longest + MC_DELAY - 1e-9))
    return round(seconds / float(v["control_dt"])) + 1


def _context(v: Mapping[str, Any]) -> dict[str, Any]:
    n = _n(v)
    p = plant(v).params  # the nominal J, m (checked: positive definite, a rigid body)
    return {
        "n": n,
        "m": p.m,
        "J": p.J,
        "gravity": gravity(v),
        "delays": delays(v),
        "topology": topology(v),
        "control_dt": float(v["control_dt"]),
        "history_length": history_length(v),
    }


def variant_controller(ctrl: Any, v: Mapping[str, Any], name: str) -> Any:
    """The ablation's variant ``name`` of the built controller (data changes only)."""
    if not isinstance(ctrl, FormationNFTSM) or name == "paper":
        return ctrl
    if name == "no-fuzzy":
        return replace(ctrl, fuzzy=0.0)
    if name == "no-consensus":
        return replace(ctrl, consensus=0.0)
    if name == "no-links":
        return replace(ctrl, topology=topology(v, "none"))
    if name == "fixed-topology":
        return replace(ctrl, topology=topology(v, "fixed"))
    return replace(ctrl, delays=delays(v, VARIANT_DELAY_SCALE[name]))


def _build(v: Mapping[str, Any], controller: Any, name: str) -> Experiment:
    n = _n(v)
    p = plant(v)
    sat = WrenchSaturation(float(v["torque_limit"]), float(v["force_limit"]), v["saturation"])
    loop = ClosedLoop(p, controller, NoReference(), _disturbance(v, n), sat, formation_error)
    x0 = np.asarray(p.initial_state(*initial_relative(v, p)), dtype=np.float64)
    cfg = sim_config(v, mode="sampled")
    attrs = {"convergence": "practical finite-time (Theorem 3), not fixed-time"}
    if v["variant"] == "all":
        loops = [replace(loop, controller=variant_controller(controller, v, k)) for k in VARIANTS]
        return Experiment(stack(loops), np.stack([x0] * len(VARIANTS)), cfg, True, VARIANTS, attrs)
    loop = replace(loop, controller=variant_controller(controller, v, v["variant"]))
    return Experiment(loop, x0, cfg, attrs=attrs)


# ----------------------------------------------------------------------------- derived
def with_wrenches(ds: xr.Dataset, v: Mapping[str, Any]) -> xr.Dataset:
    """Per-follower ``torque``/``force``: applied (after saturation, from ``u_applied``);
    ``torque_cmd``/``force_cmd`` (commanded) come from the controller's signals, or from
    ``u`` for a controller that does not log them (the passive baseline)."""
    out = ds.copy()
    for src, tag in (("u_applied", ""), ("u", "_cmd")):
        if src not in ds:
            continue
        da = ds[src]
        arr = np.asarray(da.values).reshape(*da.shape[:-1], -1, 6)
        n = arr.shape[-2]
        for name, sl, unit in (("torque", slice(0, 3), "N m"), ("force", slice(3, 6), "N")):
            key = f"{name}{tag}"
            if key in out:
                continue
            comp = f"{key}_component"
            out[key] = xr.DataArray(
                arr[..., sl],
                dims=(*da.dims[:-1], "follower", comp),
                coords={"follower": np.arange(1, n + 1), comp: ["x", "y", "z"]},
                attrs={"units": unit, "long_name": f"{name} {'commanded' if tag else 'applied'}"},
            )
    return out


def _metrics(ds: Any, v: Mapping[str, Any]) -> Any:
    """Tidy metrics (metric, signal, component = follower S1..Sn, [trial], window, value,
    unit): the final max_k |Phi^k| (deg), max_k |omega_tilde^k| (deg/s), max_k |phi^k| (m),
    and the last time the attitude (2e-3 deg) and rate (4e-4 deg/s) tolerances of Sec. 4
    are exceeded."""
    import pandas as pd

    from fixedtime.analysis.formation import last_exceedance

    t = ds["time"].values
    att = np.degrees(np.abs(ds["eta"].values[..., :3]).max(-1))  # ([trial,] time, follower)
    rate = np.degrees(np.abs(ds["V_rel"].values[..., :3]).max(-1))
    pos = np.abs(ds["eta"].values[..., 3:]).max(-1)
    lead = ds["eta"].dims[: ds["eta"].dims.index("time")]
    rows = []
    for name, arr, unit, tol in (
        ("attitude_error", att, "deg", 2e-3),
        ("rate_error", rate, "deg/s", 4e-4),
        ("position_error", pos, "m", None),
    ):
        arr = np.moveaxis(arr, -2, -1)  # ([trial,] follower, time)
        for idx in np.ndindex(*arr.shape[:-1]):
            x = arr[idx]
            key = {d: int(i) for d, i in zip(lead, idx[:-1], strict=True)}
            base = {"signal": name, "component": f"S{idx[-1] + 1}", **key, "window": "all"}
            rows.append({"metric": "final", **base, "value": float(x[-1]), "unit": unit})
            if tol is not None:
                last = last_exceedance(t, x, tol)
                rows.append({"metric": f"last_above_{tol:g}", **base, "value": last, "unit": "s"})
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- randomness
# Monte Carlo model (ours): per follower Delta J / J ~ U(0, 0.5) and
# Delta m / m ~ U(0, 0.3) (the paper's eq. 83 values lie inside: 0.3-0.4 and 0.1-0.2,
# heavier than nominal), the six disturbance phases + U(0, 2 pi), every delay offset
# + U(-0.1, 0.1) s (eq. 85's offsets keep T_ij >= 0.1 s and below 1.55 s).
MC_INERTIA = (0.0, 0.5)
MC_MASS = (0.0, 0.3)
MC_DELAY = 0.1


def _sample(v: Mapping[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    n = len(v["relative_positions0"])
    off = np.asarray(v["delay_offsets"], dtype=np.float64)
    off = off + rng.uniform(-MC_DELAY, MC_DELAY, off.shape) * (1 - np.eye(len(off)))
    return {
        "inertia_uncertainty": tuple(float(x) for x in rng.uniform(*MC_INERTIA, n)),
        "mass_uncertainty": tuple(float(x) for x in rng.uniform(*MC_MASS, n)),
        "d_phase": tuple(tuple(float(x) for x in r) for r in rng.uniform(0, 2 * math.pi, (n, 6))),
        "delay_offsets": tuple(tuple(float(x) for x in r) for r in off),
    }


# The claims distribution (ours): disturbance phases U(0, 2 pi) and the initial relative
# positions' errors R_i(0) - R_if scaled by U(0.8, 1.2) per component; the paper's plant,
# gains, delays and links unchanged.
SPREAD_POSITION = 0.2


def _spread(v: Mapping[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    n = len(v["relative_positions0"])
    off = np.asarray(tetrahedron_offsets(v["apex_height"]))
    R0 = np.asarray(v["relative_positions0"], dtype=np.float64)
    k = rng.uniform(1 - SPREAD_POSITION, 1 + SPREAD_POSITION, R0.shape)
    return {
        "relative_positions0": tuple(tuple(float(x) for x in r) for r in off + k * (R0 - off)),
        "d_phase": tuple(tuple(float(x) for x in r) for r in rng.uniform(0, 2 * math.pi, (n, 6))),
    }


# ----------------------------------------------------------------------------- scenarios
_scenario = functools.partial(
    Scenario,
    paper=PAPER,
    family=FAMILY,
    build=_build,
    context=_context,
    metrics=_metrics,
    sample=_sample,
    derive=with_wrenches,
    # the wrenches come from the log alone (no sampled parameter): a chunk in one pass
    derive_trials=lambda ds, values: with_wrenches(ds, values[0]),
    spread=_spread,
    paper_controllers=("nftsm",),
    default_controller="nftsm",
)
FIGS = register_scenario(
    _scenario(
        id="formation/figs3-6",
        title="Figs. 3-9: four followers, tetrahedron, delays and switching links, 150 s "
        "(practical finite-time)",
        params=_common("paper"),
    )
)
ABLATION = register_scenario(
    _scenario(
        id="formation/ablation",
        title="Ablation (issue 11): no fuzzy, no consensus, no links, no delays, fixed "
        "topology, delays x0.5/x2/x4, one batch",
        params=_common("all", output_dt=0.5),
    )
)
MONTECARLO = register_scenario(
    _scenario(
        id="formation/montecarlo",
        title="Monte Carlo (beyond the paper): inertia and mass uncertainty, disturbance "
        "phases, delay offsets per trial",
        params=_common("paper", output_dt=0.5),
    )
)

__all__ = [
    "EULER_PRINTED",
    "EULER_SEQUENCES",
    "NoReference",
    "R0_PRINTED",
    "READINGS",
    "VARIANTS",
    "euler_rotation",
    "formation_error",
    "initial_relative",
    "plant",
    "topology",
    "variant_controller",
    "with_wrenches",
]
