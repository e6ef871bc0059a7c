"""The UVMS paper's experiments as data (uvms-ftdo-ismc, L131-L146).

* ``uvms/ics``: the three initial states (L134, "three different initial states (both
  position and velocity)"; none printed: IC1-IC3 of the notes, Sec. 6, as the keys
  ``eta0_cases``, ``eta_dot0_cases``), batched with vmap; helical reference (L133), the
  disturbance of L134, 20 s at 1 kHz, FTDO-ISMC by default.
* ``uvms/table3``: one initial state (``case``, IC1 by default: G-15), the comparison of
  Table 3 (FTDO-ISMC, NTSMC, BSMC).
* ``uvms/montecarlo``: Table 3's setting with a Monte Carlo model (beyond the paper):
  every Table 1 mass and hydrodynamic coefficient of the true plant times
  U(0.8, 1.2) and random disturbance phases (:func:`sample_uvms_params`); the controller
  keeps the nominal model, so the mismatch joins the lumped disturbance (``d_lumped``,
  derived after the run).

Line numbers ``Lnn`` refer to ``shared/papers/uvms-ftdo-ismc.txt``. Every key is settable
with ``--set KEY=VALUE``; ``fixedtime params ID`` lists them; every gap is a row of
``docs/assumptions.md`` (UVMS).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import xarray as xr

from fixedtime.analysis.metrics import metrics_table
from fixedtime.controllers.passive import Passive
from fixedtime.controllers.tsm import TSMGains
from fixedtime.controllers.uvms_baselines import (
    BOUNDARY_LAYER,
    BSMC_C1,
    BSMC_C2,
    NTSMC_BETA,
    SWITCH_GAIN,
    BSMCGains,
    UvmsBSMC,
    UvmsNTSMC,
)
from fixedtime.controllers.uvms_ismc import IsmcGains, UvmsFtdoIsmc
from fixedtime.core.pytree import replace, stack
from fixedtime.disturbances.uvms import UvmsDisturbance, sample_uvms_params
from fixedtime.observers.ftdo import FTDO
from fixedtime.plants import uvms
from fixedtime.plants.actuators import IdealActuator
from fixedtime.references.uvms import HelixReference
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
    Spec,
    any_of,
    choice,
    integer,
    odd,
    positive,
    real,
    vector,
    vectors,
)
from fixedtime.settings import SettingError
from fixedtime.sim.loop import ClosedLoop

PAPER = "uvms-ftdo-ismc"
FAMILY = "uvms"
T1, T2 = "Table 1", "Table 2"
OURS = "our choice (docs/assumptions.md, UVMS)"
FAIR = "fairness rule (docs/assumptions.md, UVMS)"
N = 6  # eta = [x, y, z, psi, theta1, theta2]


def _gain6(source: str = "", ge: bool = False) -> Spec:
    """A diagonal gain of the six task channels."""
    return vector(N, ge=0, source=source) if ge else vector(N, gt=0, source=source)


def _t6(value: float) -> tuple[float, ...]:
    return (float(value),) * N


# ----------------------------------------------------------------------------- controllers
_G, _O = IsmcGains(), FTDO()
ISMC_KEYS: dict[str, Param] = {
    "beta1": Param(_t6(_G.beta1), "1/s^(1/2)", T2, "surface gain, L71", _gain6("L71")),
    "beta2": Param(_t6(_G.beta2), "1/s^(1/3)", T2, "surface gain, L71", _gain6("L71")),
    "alpha1": Param(
        _G.alpha1, "", T2, "surface exponent, Lemma 2", real(gt=0, lt=1, source="Lemma 2")
    ),
    "alpha2": Param(
        _G.alpha2,
        "",
        T2,
        "surface exponent, must equal 2 alpha1 / (1 + alpha1) (Lemma 2)",
        real(gt=0, lt=1, source="Lemma 2"),
    ),
    "k1": Param(_t6(_G.k1), "1/s", T2, "linear reaching gain, L78", _gain6("L78")),
    "k2": Param(_t6(_G.k2), "SI", T2, "reaching gain of sig^mu1(s), L78", _gain6("L78")),
    "k3": Param(_t6(_G.k3), "SI", T2, "reaching gain of sig^mu2(s), L78", _gain6("L78")),
    "mu1": Param(_G.mu1, "", T2, "0 < mu1 < 1 (L78)", real(gt=0, lt=1, source="L78")),
    "mu2": Param(_G.mu2, "", T2, "mu2 > 1 (L78)", real(gt=1, source="L78")),
    "kappa1": Param(_t6(_O.kappa1), "SI", T2, "FTDO gain of sig^gamma1, L64", _gain6("L64")),
    "kappa2": Param(_t6(_O.kappa2), "SI", T2, "FTDO gain of sig^gamma2, L64", _gain6("L64")),
    "kappa3": Param(
        _t6(_O.kappa3), "SI", T2, "FTDO gain of sig^(2 gamma1 - 1), L65", _gain6("L65")
    ),
    "kappa4": Param(
        _t6(_O.kappa4), "SI", T2, "FTDO gain of sig^(2 gamma2 - 1), L65", _gain6("L65")
    ),
    "kappa_cross": Param(
        _t6(_O.kappa_cross),
        "SI",
        "ours (URED cross term; 0 in the paper)",
        "FTDO cross term sig^(gamma1 + gamma2 - 1), Cruz-Zavala 2011",
        _gain6(ge=True),
    ),
    "gamma1": Param(_O.gamma1, "", T2, "gamma1 > 1 (L66)", real(gt=1, source="L66")),
    "gamma2": Param(
        _O.gamma2,
        "",
        T2,
        "1/2 <= gamma2 < 1 (L66 prints 0 < gamma2 < 1; G-18)",
        real(ge=0.5, lt=1, source="L66, G-18"),
    ),
    "z2_0": Param(
        _t6(0.0),
        "m/s^2, rad/s^2",
        "ours (not given; notes: z2(0) = 0, no prior knowledge)",
        "initial disturbance estimate z2(0) of the FTDO; z1(0) = e2(0)",
        vector(N),
    ),
}
_SWITCH: dict[str, Param] = {
    "K": Param(
        _t6(SWITCH_GAIN),
        "m/s^2, rad/s^2",
        FAIR,
        "switching gain, > max sup |d_i| = 2",
        _gain6(ge=True),
    ),
    "switching": Param(
        "sat", "", OURS, "sw(s): sat(s / Phi) (boundary layer) or sign(s)", choice("sat", "sign")
    ),
    "Phi": Param(BOUNDARY_LAYER, "SI", OURS, "boundary-layer width of sat(s / Phi)", positive()),
}
NTSMC_KEYS: dict[str, Param] = {
    "p": Param(5, "", "Feng, Yu & Man 2002 example", "1 < p/q < 2", odd("Feng, Yu & Man 2002")),
    "q": Param(3, "", "Feng, Yu & Man 2002 example", "", odd("Feng, Yu & Man 2002")),
    "beta": Param(NTSMC_BETA, "SI", FAIR, "s = e1 + sig^(p/q)(e2) / beta", positive()),
    **_SWITCH,
}
BSMC_KEYS: dict[str, Param] = {
    "c1": Param(_t6(BSMC_C1), "1/s", FAIR, "first step alpha = eta_d' - c1 e1", _gain6()),
    "c2": Param(_t6(BSMC_C2), "1/s", f"{FAIR}: = Table 2's k1", "second-step gain", _gain6()),
    **_SWITCH,
}


def _build_ismc(v: Mapping[str, Any], ctx: Mapping[str, Any]) -> UvmsFtdoIsmc:
    gains = IsmcGains(**{k: v[k] for k in ("alpha1", "alpha2", "mu1", "mu2")},
                      **{k: tuple(v[k]) for k in ("beta1", "beta2", "k1", "k2", "k3")})  # fmt: skip
    obs = FTDO(
        **{k: tuple(v[k]) for k in ("kappa1", "kappa2", "kappa3", "kappa4", "kappa_cross")},
        gamma1=float(v["gamma1"]),
        gamma2=float(v["gamma2"]),
    )
    return UvmsFtdoIsmc(gains=gains, observer=obs, model=ctx["model"], z2_0=tuple(v["z2_0"]))


def _build_ntsmc(v: Mapping[str, Any], ctx: Mapping[str, Any]) -> UvmsNTSMC:
    gains = TSMGains(p=int(v["p"]), q=int(v["q"]), beta=float(v["beta"]), K=tuple(v["K"]))
    return UvmsNTSMC(
        gains=gains, model=ctx["model"], switching=v["switching"], boundary_layer=float(v["Phi"])
    )


def _build_bsmc(v: Mapping[str, Any], ctx: Mapping[str, Any]) -> UvmsBSMC:
    gains = BSMCGains(c1=tuple(v["c1"]), c2=tuple(v["c2"]), K=tuple(v["K"]))
    return UvmsBSMC(
        gains=gains, model=ctx["model"], switching=v["switching"], boundary_layer=float(v["Phi"])
    )


register_controller(
    ControllerSpec(
        "ftdo-ismc",
        FAMILY,
        _build_ismc,
        ISMC_KEYS,
        "FTDO (L61-L66) + integral sliding mode (L71, L78), nominal model",
    )
)
register_controller(
    ControllerSpec(
        "ntsmc",
        FAMILY,
        _build_ntsmc,
        NTSMC_KEYS,
        "non-singular terminal SMC (Feng, Yu & Man 2002) in task space, nominal model, no observer",
    )
)
register_controller(
    ControllerSpec(
        "bsmc",
        FAMILY,
        _build_bsmc,
        BSMC_KEYS,
        "backstepping SMC in task space, nominal model, no observer",
    )
)
register_controller(
    ControllerSpec("passive", FAMILY, lambda v, ctx: Passive(input_dim=N), {}, "zero input")
)


# ----------------------------------------------------------------------------- data
# Initial states (not printed, L134): the notes' IC1-IC3 (Sec. 6), eta(0) and eta'(0) in
# task space; initial errors of 0.2, 1 and 2 m (IC3 gives about the paper's 4.5 s at 1 mm)
IC_ETA0 = (
    (0.2, -0.2, -0.3, 0.1, 0.1, 0.0),
    (1.0, 1.0, -1.5, 0.5, -0.3, 0.4),
    (-2.0, 2.0, 0.5, -0.8, 0.5, -0.5),
)
IC_ETA_DOT0 = (
    (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    (0.3, -0.3, 0.2, 0.0, 0.0, 0.0),
    (-0.5, 0.5, -0.5, 0.2, -0.2, 0.2),
)
_P, _D, _R = uvms.UvmsParams(), UvmsDisturbance(), HelixReference()
_CASE = any_of(integer(ge=1), choice("all"))  # the upper bound is the number of cases
_SCALES = {  # true plant = nominal x scale (the Monte Carlo model draws these)
    "mass_scale": (3, "m_v, m_1, m_2"),
    "added_mass_scale": (6, "the six added masses"),
    "linear_damping_scale": (4, "X_u, Y_v, Z_w, N_r"),
    "quadratic_damping_scale": (4, "X_u|u|, Y_v|v|, Z_w|w|, N_r|r|"),
    "inertia_scale": (3, "I_z, I_1, I_2"),
}


def _plant_keys() -> dict[str, Param]:
    p = _P
    return {
        "m_vehicle": Param(p.m_vehicle, "kg", T1, "vehicle mass m_v", positive(T1)),
        "m_links": Param(p.m_links, "kg", T1, "link masses m_1, m_2", vector(2, gt=0)),
        "I_vehicle": Param(p.I_vehicle, "kg m^2", T1, "vehicle I_z", positive(T1)),
        "I_links": Param(p.I_links, "kg m^2", T1, "link inertias about their COM", vector(2, gt=0)),
        "added_mass": Param(
            p.added_mass,
            "kg, kg m^2",
            f"{T1} (nu order: G-3)",
            "u, v, w, r, link 1, link 2",
            vector(6, ge=0),
        ),  # fmt: skip
        "linear_damping": Param(
            p.linear_damping, "kg/s, kg m^2/s", T1, "X_u, Y_v, Z_w, N_r", vector(4, ge=0)
        ),
        "quadratic_damping": Param(
            p.quadratic_damping,
            "kg/m, kg m^2",
            T1,
            "X_u|u|, Y_v|v|, Z_w|w|, N_r|r|",
            vector(4, ge=0),
        ),  # fmt: skip
        "link_lengths": Param(p.link_lengths, "m", T1, "l_1, l_2", vector(2, gt=0)),
        "link_com": Param(p.link_com, "m", f"{OURS} (G-2)", "joint i to COM i", vector(2, ge=0)),
        "mount": Param(p.mount, "m", f"{OURS} (G-1)", "joint 1 in {B}", vector(3)),
        "joint_damping": Param(
            p.joint_damping, "N m s/rad", OURS, "joint viscous damping", vector(2, ge=0)
        ),
        "net_weight": Param(p.net_weight, "N", f"{OURS} (G-25)", "W - B", real()),
        "link_added_inertia": Param(
            p.link_added_inertia,
            "",
            OURS,
            "links' added inertia on link or joint rates",
            choice(*uvms.LINK_ADDED_INERTIA),
        ),  # fmt: skip
        "disturbance_input": Param(
            "task",
            "",
            f"{OURS} (G-7)",
            "d as task acceleration or as tau_ext",
            choice(*uvms.DISTURBANCE_INPUTS),
        ),  # fmt: skip
        **{
            k: Param(
                (1.0,) * n, "", "ours (Monte Carlo)", f"true plant {what} x scale", vector(n, gt=0)
            )
            for k, (n, what) in _SCALES.items()
        },  # fmt: skip
    }


def _common(case: int | str) -> dict[str, Param]:
    return {
        "t_final": Param(20.0, "s", "L138 (20-second simulation)", "", positive()),
        "dt": Param(1e-3, "s", f"{OURS} (G-11)", "RK4 step of the plant", positive()),
        "control_dt": Param(1e-3, "s", f"{OURS} (G-11)", "controller sample (ZOH)", positive()),
        "output_dt": Param(5e-3, "s", OURS, "logging interval", positive()),
        "mode": Param(
            "sampled",
            "",
            f"{OURS} (G-11)",
            "sampled: RK4 plant, Euler controller states, ZOH; continuous: one RK4 ODE",
            choice("sampled", "continuous"),
        ),  # fmt: skip
        **_plant_keys(),
        "disturbance": Param("paper", "", "L134", "d(t) of L134 or none", choice("paper", "none")),
        "d_amplitude": Param(_D.amplitude, "m/s^2, rad/s^2", "L134", "", vector(6)),
        "d_frequency": Param(_D.frequency, "rad/s", "L134", "", vector(6, ge=0)),
        "d_phase": Param(_D.phase, "rad", "L134 (cos = sin + pi/2)", "", vector(6)),
        "ref_offset": Param(_R.offset, "m, rad", "L133", "eta_d constant part", vector(6)),
        "ref_rate": Param(_R.rate, "m/s, rad/s", "L133", "eta_d linear part", vector(6)),
        "ref_amplitude": Param(_R.amplitude, "m, rad", "L133", "", vector(6)),
        "ref_frequency": Param(_R.frequency, "rad/s", "L133", "", vector(6, ge=0)),
        "ref_phase": Param(_R.phase, "rad", "L133", "", vector(6)),
        "eta0_cases": Param(
            IC_ETA0,
            "m, rad",
            f"{OURS} (G-9: notes Sec. 6 IC1-IC3)",
            "eta(0) per case",
            vectors(6),
        ),  # fmt: skip
        "eta_dot0_cases": Param(
            IC_ETA_DOT0, "m/s, rad/s", f"{OURS} (G-9)", "eta'(0) per case", vectors(6)
        ),
        "case": Param(case, "", OURS, "1..n or 'all' (batched with vmap)", _CASE),
        "e1_scale": Param(
            (1.0,) * 6,
            "",
            "ours (claims distribution)",
            "eta(0) = eta_d(0) + e1_scale (eta0 - eta_d(0))",
            vector(6, ge=0),
        ),  # fmt: skip
        "e2_scale": Param(
            (1.0,) * 6,
            "",
            "ours (claims distribution)",
            "eta'(0) = eta_d'(0) + e2_scale (eta'0 - eta_d'(0))",
            vector(6, ge=0),
        ),  # fmt: skip
        "settling_band": Param(
            1e-2, "m, rad", f"{OURS} (G-13)", "band of the settling-time metric", positive()
        ),
    }


# ----------------------------------------------------------------------------- building
# the model keys of Table 1: scalars and per-axis / per-link tuples
_TABLE1_SCALARS = ("m_vehicle", "I_vehicle", "net_weight")
_TABLE1_TUPLES = (
    "m_links",
    "I_links",
    "added_mass",
    "linear_damping",
    "quadratic_damping",
    "link_lengths",
    "link_com",
    "mount",
    "joint_damping",
)


def nominal_params(v: Mapping[str, Any]) -> uvms.UvmsParams:
    """The controller's model: Table 1 keys as given (no scale)."""
    return uvms.UvmsParams(
        **{k: float(v[k]) for k in _TABLE1_SCALARS},
        **{k: tuple(v[k]) for k in _TABLE1_TUPLES},
        link_added_inertia=v["link_added_inertia"],
    )


def _times(a: Any, s: Any) -> tuple[float, ...]:
    return tuple(float(x) * float(k) for x, k in zip(a, s, strict=True))


def true_params(v: Mapping[str, Any]) -> uvms.UvmsParams:
    """The true plant: the nominal one with the ``*_scale`` keys applied."""
    p = nominal_params(v)
    ms, inert = v["mass_scale"], v["inertia_scale"]
    return replace(
        p,
        m_vehicle=p.m_vehicle * float(ms[0]),
        m_links=_times(p.m_links, ms[1:]),
        I_vehicle=p.I_vehicle * float(inert[0]),
        I_links=_times(p.I_links, inert[1:]),
        added_mass=_times(p.added_mass, v["added_mass_scale"]),
        linear_damping=_times(p.linear_damping, v["linear_damping_scale"]),
        quadratic_damping=_times(p.quadratic_damping, v["quadratic_damping_scale"]),
    )


def disturbance(v: Mapping[str, Any]) -> UvmsDisturbance:
    amp = v["d_amplitude"] if v["disturbance"] == "paper" else (0.0,) * 6
    return UvmsDisturbance(
        amplitude=tuple(amp), frequency=tuple(v["d_frequency"]), phase=tuple(v["d_phase"])
    )


def reference(v: Mapping[str, Any]) -> HelixReference:
    return HelixReference(
        **{k: tuple(v[f"ref_{k}"]) for k in ("offset", "rate", "amplitude", "frequency", "phase")}
    )


def cases(v: Mapping[str, Any]) -> list[int]:
    """0-based indices of the initial states to run (key ``case``)."""
    n = len(v["eta0_cases"])
    if len(v["eta_dot0_cases"]) != n:
        raise SettingError(
            f"eta_dot0_cases must have one entry per eta0_cases entry ({n}), got "
            f"{len(v['eta_dot0_cases'])}"
        )
    c = v["case"]
    if c == "all":
        return list(range(n))
    if not 1 <= int(c) <= n:
        raise SettingError(f"case must be 1..{n} or 'all' (got {c!r})")
    return [int(c) - 1]


def initial_task_state(v: Mapping[str, Any], k: int) -> tuple[np.ndarray, np.ndarray]:
    """(eta(0), eta'(0)) of case ``k`` with the error scales of the claims distribution."""
    r0 = reference(v).trajectory(0.0)
    eta_d, etad_d = np.asarray(r0.eta, float), np.asarray(r0.eta_dot, float)
    eta0 = eta_d + np.asarray(v["e1_scale"], float) * (np.asarray(v["eta0_cases"][k]) - eta_d)
    etad0 = etad_d + np.asarray(v["e2_scale"], float) * (
        np.asarray(v["eta_dot0_cases"][k]) - etad_d
    )
    return eta0, etad0


def _context(v: Mapping[str, Any]) -> dict[str, Any]:
    return {"model": nominal_params(v)}


# compiled once per process: op-by-op it cost ~17 ms of every Monte Carlo trial's setup
_initial_state = jax.jit(uvms.initial_state)


def _build(v: Mapping[str, Any], controller: Any, name: str) -> Experiment:
    true = true_params(v)
    loop = ClosedLoop(
        plant=uvms.Uvms(params=true, disturbance_input=v["disturbance_input"]),
        controller=controller,
        reference=reference(v),
        disturbance=disturbance(v),
        actuator=IdealActuator(),
        error=uvms.task_error,
    )
    ks = cases(v)
    x0s = [
        np.asarray(_initial_state(true, *map(jnp.asarray, initial_task_state(v, k))), float)
        for k in ks
    ]
    cfg = sim_config(v, mode=v["mode"])
    if v["case"] == "all":
        labels = tuple(f"IC{k + 1}" for k in ks)
        return Experiment(stack([loop] * len(ks)), np.stack(x0s), cfg, True, labels)
    return Experiment(loop, x0s[0], cfg)


# ----------------------------------------------------------------------------- truth
def _time_last(da: xr.DataArray) -> np.ndarray:
    dims = [d for d in da.dims if d != "time" and not d.endswith("_component")]
    comp = [d for d in da.dims if d.endswith("_component")]
    return np.asarray(da.transpose(*dims, "time", *comp).values, float)


def _mismatch_rows(
    true: uvms.UvmsParams, nom: uvms.UvmsParams, q: jax.Array, nu: jax.Array, tau: jax.Array
) -> jax.Array:
    """(F + G tau) - (F_hat + G_hat tau) along samples (rows of q, nu, tau)."""

    def one(qi: jax.Array, nui: jax.Array, ti: jax.Array) -> jax.Array:
        a_true = uvms.task_acceleration(uvms.task_terms(true, qi, nui), ti)
        return a_true - uvms.task_acceleration(uvms.task_terms(nom, qi, nui), ti)

    return jax.vmap(one)(q, nu, tau)


# compiled once per shape: the parameters are arguments (one trial; a chunk of trials, each
# with its own sampled plant, in one call)
@jax.jit
def _model_mismatch(true: Any, nom: Any, q: Any, nu: Any, tau: Any) -> jax.Array:
    return _mismatch_rows(true, nom, q, nu, tau)


@jax.jit
def _model_mismatch_trials(true: Any, nom: Any, q: Any, nu: Any, tau: Any) -> jax.Array:
    return jax.vmap(_mismatch_rows)(true, nom, q, nu, tau)


def _lumped(ds: xr.Dataset, d: np.ndarray, dm: np.ndarray) -> xr.Dataset:
    dims = [dd for dd in ds["d"].dims if dd != "time" and not dd.endswith("_component")]
    out = ds.copy()
    out["d_lumped"] = xr.DataArray(
        d + dm,
        dims=(*dims, "time", "d_lumped_component"),
        coords={"d_lumped_component": list(ds["d"].coords[ds["d"].dims[-1]].values)},
        attrs={
            "units": ds["d"].attrs.get("units", "m/s^2, rad/s^2"),
            "long_name": "lumped task disturbance incl. model mismatch (what z2 estimates)",
        },
    )
    return out


def with_lumped_disturbance(ds: xr.Dataset, v: Mapping[str, Any]) -> xr.Dataset:
    """``d_lumped``: what the FTDO's z2 estimates, eta'' - (F_hat + G_hat tau) =
    d + (F + G tau) - (F_hat + G_hat tau) with the true plant's and the nominal model's F,
    G along the logged (q, nu, tau); equal to ``d`` when the model is exact."""
    true, nom = true_params(v), nominal_params(v)
    q, nu, tau, d = (_time_last(ds[k]) for k in ("q", "nu", "tau", "d"))
    flat = [jnp.asarray(a.reshape(-1, 6)) for a in (q, nu, tau)]
    dm = _model_mismatch(true, nom, *flat)
    return _lumped(ds, d, np.asarray(dm).reshape(q.shape))


def with_lumped_disturbance_trials(
    ds: xr.Dataset, values: Sequence[Mapping[str, Any]]
) -> xr.Dataset:
    """:func:`with_lumped_disturbance` of a chunk (leading ``trial`` dim), each trial with
    its own true plant, in one compiled call."""
    true = stack([true_params(v) for v in values])
    nom = stack([nominal_params(v) for v in values])
    q, nu, tau, d = (_time_last(ds[k]) for k in ("q", "nu", "tau", "d"))
    rows = [jnp.asarray(a.reshape(a.shape[0], -1, 6)) for a in (q, nu, tau)]
    dm = _model_mismatch_trials(true, nom, *rows)
    return _lumped(ds, d, np.asarray(dm).reshape(q.shape))


def _metrics(ds: Any, v: Mapping[str, Any]) -> Any:
    """Error and input metrics; settling time into the ``settling_band`` key (m, rad)."""
    return metrics_table(ds, error="e", control=["u"], band=float(v["settling_band"]))


# ----------------------------------------------------------------------------- randomness
def _phases_from(v: Mapping[str, Any], dist: UvmsDisturbance) -> tuple[float, ...]:
    return tuple(float(p) % (2 * math.pi) for p in dist.phase)


def _ratios(new: Any, old: Any) -> tuple[float, ...]:
    return tuple(float(a) / float(b) if float(b) else 1.0 for a, b in zip(new, old, strict=True))


def _sample(v: Mapping[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    """Monte Carlo model (ours): :func:`sample_uvms_params` on the nominal
    plant (masses and Table 1 hydrodynamic coefficients x U(0.8, 1.2), disturbance
    phases + U(0, 2 pi)), returned as the ``*_scale`` and ``d_phase`` keys."""
    nom = nominal_params(v)
    true, dist = sample_uvms_params(nom, rng, disturbance(v))
    return {
        "mass_scale": _ratios((true.m_vehicle, *true.m_links), (nom.m_vehicle, *nom.m_links)),
        "added_mass_scale": _ratios(true.added_mass, nom.added_mass),
        "linear_damping_scale": _ratios(true.linear_damping, nom.linear_damping),
        "quadratic_damping_scale": _ratios(true.quadratic_damping, nom.quadratic_damping),
        "d_phase": _phases_from(v, dist),
    }


# The claims distribution (ours; docs/assumptions.md, UVMS "claims distribution"): each
# trial scales every channel of the initial errors e1(0), e2(0) of the chosen IC by
# U(1 - a, 1 + a) (sign and size class kept) and draws the six disturbance phases
# U(0, 2 pi); plant, model, gains and time grid unchanged (the paper's claims are on the
# nominal plant).
SPREAD_ERROR = 0.2  # a


def _spread(v: Mapping[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    """The claims distribution (:data:`SPREAD_ERROR`); the time grid is never changed."""
    a = SPREAD_ERROR
    return {
        "e1_scale": tuple(float(x) for x in rng.uniform(1 - a, 1 + a, 6)),
        "e2_scale": tuple(float(x) for x in rng.uniform(1 - a, 1 + a, 6)),
        "d_phase": tuple(float(x) for x in rng.uniform(0.0, 2 * math.pi, 6)),
    }


# ----------------------------------------------------------------------------- scenarios
_CONTROLLERS = ("ftdo-ismc", "ntsmc", "bsmc")
# what the three experiments share: paper, family, build, model context, metrics, the
# Monte Carlo sampler, the claims distribution and the derived lumped disturbance
_scenario = functools.partial(
    Scenario,
    paper=PAPER,
    family=FAMILY,
    build=_build,
    context=_context,
    metrics=_metrics,
    sample=_sample,
    derive=with_lumped_disturbance,
    derive_trials=with_lumped_disturbance_trials,
    spread=_spread,
)
ICS = register_scenario(
    _scenario(
        id="uvms/ics",
        title="Three initial states, helical path, FTDO-ISMC (L133-L137)",
        params=_common("all"),
        paper_controllers=("ftdo-ismc",),
        default_controller="ftdo-ismc",
    )
)
TABLE3 = register_scenario(
    _scenario(
        id="uvms/table3",
        title="Table 3: FTDO-ISMC vs NTSMC vs BSMC, IAE and ITAE over 20 s (L138-L144)",
        params=_common(1),
        paper_controllers=_CONTROLLERS,
        default_controller="ftdo-ismc",
    )
)
MONTECARLO = register_scenario(
    _scenario(
        id="uvms/montecarlo",
        title="Monte Carlo (beyond the paper): true plant x U(0.8, 1.2), random phases",
        params={**_common(1), "output_dt": Param(1e-2, "s", OURS, "logging interval", positive())},
        paper_controllers=_CONTROLLERS,
        default_controller="ftdo-ismc",
    )
)

__all__ = [
    "IC_ETA0",
    "IC_ETA_DOT0",
    "SPREAD_ERROR",
    "cases",
    "disturbance",
    "initial_task_state",
    "nominal_params",
    "reference",
    "true_params",
    "with_lumped_disturbance",
]
