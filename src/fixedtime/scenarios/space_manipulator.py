"""The space manipulator paper's experiments as data (space-manipulator-dobftsmc, Sec. 4).

* ``space-manipulator/fig4``: the Sec. 4.1 standalone observer (eq. 22) on the reference
  signal x_d(t), six initial states, T_d = 1 s (batched, one trial per initial state).
* ``space-manipulator/fig5``: the same observer from x_hat(0) = 2 with
  T_d in {0.5, 1.5, 3, 5, 8, 10} s (batched, one trial per T_d).
* ``space-manipulator/tables4-6``: the 7-DOF free-floating arm (Table 1) under d(t) of
  Sec. 4; the controller's model has 0.9 times the true masses. DOBFTSMC (eq. 36-38),
  FTSMC (eq. 46), ANFTSMC (eq. 48) with Tables 2-3; Figs. 6-10, Tables 4-6.
* ``space-manipulator/montecarlo``: Sec. 4.3: plant masses M_i (1 + 0.1 N(0, 1)) and the
  disturbance (2 N(0, 1) - 1) [..., phi_d(t), ...] drawn per trial by ``sample``.

The truth oracle is kept out of the loop: eq. (10)'s f_true is computed after the run
from the logged q, q', u_applied and d (:func:`lumped_truth`). Every key is settable with
``--set KEY=VALUE``; gap-filling choices: docs/assumptions.md (space_scenarios).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from fixedtime.analysis.metrics import metrics_table
from fixedtime.controllers.passive import Passive
from fixedtime.controllers.space_baselines import ANFTSMC, FTSMC, ANFTSMCGains, FTSMCGains
from fixedtime.controllers.space_dobftsmc import (
    DOBFTSMC,
    ReachingGains,
    SpaceManipulatorModel,
    SurfaceGains,
    TruthOracle,
    lumped_uncertainty,
)
from fixedtime.core.pytree import replace, stack
from fixedtime.disturbances.space import no_disturbance, sec4_disturbance, sec43_disturbance
from fixedtime.observers.predefined_time_observer import (
    SEC41_GAINS,
    SEC41_INITIAL_STATES,
    SEC41_T_D,
    SEC41_URED,
    PredefinedTimeDOB,
    PredefinedTimeGains,
    Sec41Signal,
    SignalSource,
    StandaloneObserver,
)
from fixedtime.observers.ured import URED
from fixedtime.plants.actuators import Actuator
from fixedtime.plants.space_manipulator import (
    SpaceManipulator,
    SpaceManipulatorParams,
    initial_state,
    joint_acceleration,
    nominal,
)
from fixedtime.references import space as ref_space
from fixedtime.references.joint import ConstantJointReference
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
    choice,
    integer,
    nonnegative,
    odd,
    positive,
    real,
    reals,
    vector,
)
from fixedtime.sim.loop import ClosedLoop

PAPER = "space-manipulator-dobftsmc"
FAMILY = "space-manipulator"
OBSERVER_FAMILY = "space-observer"
OURS = "our choice (docs/assumptions.md (space_scenarios))"


def joint_error(ref: Any, y: Any) -> Any:
    """e1 = q - q_d (eq. 10), the error of Figs. 6, 8-11."""
    return y.q - ref.q


def signal_value(ref: Any, y: Any) -> Any:
    """The Sec. 4.1 signal x_d(t) itself, logged as ``e`` (the standalone observer tracks
    nothing; its estimation error is the controller signal ``e_d``)."""
    return y.x


# ----------------------------------------------------------------------------- controllers
def _keys(gains: Any, source: str, prefix: str = "") -> dict[str, Param]:
    """One Param per field of a gain dataclass (defaults from the dataclass: one source);
    integer fields are the tables' odd exponents, the rest typed by their default."""

    def param(value: Any) -> Param:
        is_int = isinstance(value, int) and not isinstance(value, bool)
        return Param(value, "", source, "", odd(source) if is_int else None)

    return {f"{prefix}{f.name}": param(getattr(gains, f.name)) for f in dataclasses.fields(gains)}


def _take(cls: type, v: Mapping[str, Any], prefix: str = "") -> Any:
    return cls(**{f.name: v[f"{prefix}{f.name}"] for f in dataclasses.fields(cls)})


_OBS = PredefinedTimeGains()
DOB_KEYS: dict[str, Param] = {
    **_keys(SurfaceGains(), "Table 2"),
    **_keys(ReachingGains(), "Table 2"),
    **_keys(_OBS, "Table 2"),
    "z_d0": Param(PredefinedTimeDOB().z_d0, "rad/s", "Table 2", "z_d(0), eq. (20)"),
    "h1": Param(5.0, "", "Table 2", "URED h_1i", positive("eq. (45)")),
    "h2": Param(6.4, "", "Table 2", "URED h_2i", positive("eq. (45)")),
    "mu": Param(1.0, "", "Table 2", "URED mu_i", nonnegative("eq. (45)")),
    "gdot_source": Param(
        "ured", "", "Remark 4", "G' from a URED or analytic", choice("ured", "analytic")
    ),
    "ydot_source": Param(
        "ured",
        "",
        "Remark 4",
        "the observer's y_d': URED, or exact from the true plant and d(t) (verification)",
        choice("ured", "exact"),
    ),
}


def _build_dob(v: Mapping[str, Any], ctx: Mapping[str, Any]) -> DOBFTSMC:
    ured = URED(h1=v["h1"], h2=v["h2"], mu=v["mu"])
    observer = PredefinedTimeDOB(
        gains=_take(PredefinedTimeGains, v),
        ured=ured,
        z_d0=tuple(v["z_d0"]),
        ydot_source=v["ydot_source"],
    )
    exact = v["ydot_source"] == "exact"
    return DOBFTSMC(
        surface=_take(SurfaceGains, v),
        reaching=_take(ReachingGains, v),
        observer=observer,
        model=SpaceManipulatorModel(ctx["model"]),
        gdot_ured=ured,
        gdot_source=v["gdot_source"],
        truth=ctx["truth"] if exact else None,
    )


def _tuples(g: Any) -> Any:
    """Lists from ``--set`` JSON as tuples (the gain dataclasses hold tuples)."""
    fields = dataclasses.fields(g)
    fix = {
        f.name: tuple(getattr(g, f.name)) for f in fields if isinstance(getattr(g, f.name), list)
    }
    return replace(g, **fix) if fix else g


register_controller(
    ControllerSpec(
        "dobftsmc",
        FAMILY,
        _build_dob,
        DOB_KEYS,
        "the paper's DOBFTSMC: predefined-time DOB (eq. 20-24) + fast fixed-time SMC (eq. 32-38)",
    )
)


def _register_baseline(name: str, law: type, gains: type, description: str) -> None:
    """Register a comparison law of Sec. 4.2: its Table 3 gains, the nominal model."""

    def build(v: Mapping[str, Any], ctx: Mapping[str, Any]) -> Any:
        return law(gains=_tuples(_take(gains, v)), model=SpaceManipulatorModel(ctx["model"]))

    register_controller(ControllerSpec(name, FAMILY, build, _keys(gains(), "Table 3"), description))


_register_baseline(
    "ftsmc", FTSMC, FTSMCGains, "fixed-time terminal SMC of Ref. [33], eq. (46)-(47)"
)
_register_baseline(
    "anftsmc",
    ANFTSMC,
    ANFTSMCGains,
    "adaptive nonsingular fast terminal SMC of Ref. [34], eq. (48)-(49)",
)
register_controller(
    ControllerSpec("passive", FAMILY, lambda v, ctx: Passive(input_dim=7), {}, "zero torque")
)

OBS_KEYS: dict[str, Param] = {
    **{k: Param(getattr(SEC41_GAINS, k), "", "Sec. 4.1") for k in ("k_d", "T_d", "l_d")},
    **{
        k: Param(getattr(SEC41_GAINS, k), "", "Sec. 4.1")
        for k in ("delta_d", "lambda_d1", "lambda_d2")
    },
    "l_k": Param(SEC41_GAINS.l_k, "", "Table 2 (not given in Sec. 4.1)"),
    "h1": Param(SEC41_URED.h1, "", "Sec. 4.1", "URED", positive("eq. (45)")),
    "h2": Param(SEC41_URED.h2, "", "Sec. 4.1", "URED", positive("eq. (45)")),
    "mu": Param(SEC41_URED.mu, "", "Sec. 4.1", "URED", nonnegative("eq. (45)")),
    "ydot_source": Param(
        "ured", "", "Remark 4", "y_d' by the URED or exact", choice("ured", "exact")
    ),
}


def _build_standalone(v: Mapping[str, Any], ctx: Mapping[str, Any]) -> StandaloneObserver:
    gains = _take(PredefinedTimeGains, v)
    return StandaloneObserver(
        gains=gains, ured=URED(h1=v["h1"], h2=v["h2"], mu=v["mu"]), ydot_source=v["ydot_source"]
    )


register_controller(
    ControllerSpec(
        "predefined-time-observer",
        OBSERVER_FAMILY,
        _build_standalone,
        OBS_KEYS,
        "the observer of eq. (22) alone on the Sec. 4.1 signal (y_d' by the URED of eq. 45)",
    )
)
register_controller(
    ControllerSpec(
        "passive", OBSERVER_FAMILY, lambda v, ctx: Passive(input_dim=1), {}, "no observer"
    )
)


# ----------------------------------------------------------------------------- observer
def _observer_loop(v: Mapping[str, Any], block: Any) -> ClosedLoop:
    return ClosedLoop(
        plant=SignalSource(signal=Sec41Signal.from_seed(int(v["rand_seed"]))),
        controller=block,
        reference=ConstantJointReference(q=(0.0,)),
        disturbance=no_disturbance(),
        actuator=Actuator(),
        error=signal_value,
    )


def _observer_batch(v: Mapping[str, Any], blocks: list[Any], labels: list[str]) -> Experiment:
    loops = [_observer_loop(v, b) for b in blocks]
    x0 = np.zeros((len(loops), 1))
    return Experiment(stack(loops), x0, sim_config(v), batched=True, trial_labels=tuple(labels))


def _build_fig4(v: Mapping[str, Any], block: Any, name: str) -> Experiment:
    x0s = [float(x) for x in v["x_hat0s"]]
    if isinstance(block, StandaloneObserver):
        blocks = [replace(block, x_hat0=x) for x in x0s]
    else:
        blocks = [block] * len(x0s)
    return _observer_batch(v, blocks, [f"x_hat(0) = {x:g}" for x in x0s])


def _build_fig5(v: Mapping[str, Any], block: Any, name: str) -> Experiment:
    tds = [float(x) for x in v["T_ds"]]
    if isinstance(block, StandaloneObserver):
        x0 = float(v["x_hat0"])
        blocks = [replace(block, x_hat0=x0, gains=replace(block.gains, T_d=td)) for td in tds]
    else:
        blocks = [block] * len(tds)
    return _observer_batch(v, blocks, [f"T_d = {td:g} s" for td in tds])


def _observer_metrics(ds: Any, v: Mapping[str, Any]) -> Any:
    """IAE/ITAE/... of the estimation error e_d; settling into ``settling_band``."""
    if "e_d" not in ds:
        return metrics_table(ds, error="e", control=["u"])
    return metrics_table(ds, error="e_d", control=None, band=float(v["settling_band"]))


def _observer_params(t_final: float) -> dict[str, Param]:
    return {
        "t_final": Param(t_final, "s", OURS, "horizon (Figs. 4-5 print none)", positive()),
        "dt": Param(1e-4, "s", OURS, "RK4 step (the paper gives none)", positive()),
        "output_dt": Param(1e-3, "s", OURS, "logging interval", positive()),
        "rand_seed": Param(
            0, "", OURS, "seed of the signal's 0.01 rand(1) draw", integer(ge=0, lt=2**32)
        ),
        "settling_band": Param(1e-3, "1", OURS, "|e_d| band of the settling time", positive()),
    }


# the observer studies of Sec. 4.1: the observer alone on the Sec. 4.1 signal
_observer_scenario = functools.partial(
    Scenario,
    paper=PAPER,
    family=OBSERVER_FAMILY,
    paper_controllers=("predefined-time-observer",),
    default_controller="predefined-time-observer",
    metrics=_observer_metrics,
)
FIG4 = register_scenario(
    _observer_scenario(
        id="space-manipulator/fig4",
        title="Predefined-time observer from six initial states, T_d = 1 s (Sec. 4.1, Fig. 4)",
        params={
            **_observer_params(2.0),
            "x_hat0s": Param(
                SEC41_INITIAL_STATES, "1", f"{OURS} (Fig. 4 prints none)", "", reals()
            ),
        },
        build=_build_fig4,
    )
)
FIG5 = register_scenario(
    _observer_scenario(
        id="space-manipulator/fig5",
        title="Predefined-time observer for six T_d from x_hat(0) = 2 (Sec. 4.1, Fig. 5)",
        params={
            **_observer_params(12.0),
            "x_hat0": Param(2.0, "1", "Sec. 4.1"),
            "T_ds": Param(SEC41_T_D, "s", "Sec. 4.1", "one trial per predefined time", reals(gt=0)),
        },
        build=_build_fig5,
    )
)


# ----------------------------------------------------------------------------- the arm
def plant_params(v: Mapping[str, Any]) -> SpaceManipulatorParams:
    """The true arm: Table 1 masses times ``mass_factors`` (Monte Carlo perturbs these)."""
    m, f = tuple(v["masses"]), tuple(v["mass_factors"])
    return SpaceManipulatorParams(
        masses=tuple(float(a) * float(b) for a, b in zip(m, f, strict=True))
    )


def model_params(v: Mapping[str, Any]) -> SpaceManipulatorParams:
    """The controller's belief: Table 1 masses times ``model_mass_scale`` (Sec. 4: 0.9);
    never the sampled plant masses."""
    return nominal(SpaceManipulatorParams(masses=tuple(float(a) for a in v["masses"])),
                   float(v["model_mass_scale"]))  # fmt: skip


def _context(v: Mapping[str, Any]) -> dict[str, Any]:
    """The controller's model and, for ``dobftsmc.ydot_source=exact`` only, the truth."""
    truth = TruthOracle(SpaceManipulatorModel(plant_params(v)), disturbance(v))
    return {"model": model_params(v), "truth": truth}


def disturbance(v: Mapping[str, Any]) -> Any:
    """d(t) of Sec. 4 ('sec4'), Sec. 4.3 ('sec4.3', factor ``disturbance_gain``) or 'none'."""
    kind, dt, lim = v["disturbance"], float(v["dt"]), float(v["phi_limit"])
    if kind == "sec4":
        d = sec4_disturbance(dt, lim)
        return replace(d, gain=float(v["disturbance_gain"]))
    if kind == "sec4.3":
        return sec43_disturbance(
            float(v["disturbance_gain"]), dt, int(v["phi_N"]), float(v["phi_b"]),
            float(v["phi_vc"]), lim,
        )  # fmt: skip
    return no_disturbance(dt, lim)


def reference(v: Mapping[str, Any]) -> Any:
    return ref_space.space_reference(
        tuple(v["ref_offset"]), tuple(v["ref_amplitude"]), tuple(v["ref_frequency"]),
        tuple(v["ref_phase"]),
    )  # fmt: skip


def _x0(v: Mapping[str, Any]) -> np.ndarray:
    q0, qd0 = ref_space.initial_joints(reference(v), tuple(v["e1_0"]), tuple(v["qdot0"]))
    return np.asarray(initial_state(q0, qd0))


def _build_arm(v: Mapping[str, Any], controller: Any, name: str) -> Experiment:
    loop = ClosedLoop(
        plant=SpaceManipulator(params=plant_params(v)),
        controller=controller,
        reference=reference(v),
        disturbance=disturbance(v),
        actuator=Actuator(limit=float(v["torque_limit"])),
        error=joint_error,
    )
    return Experiment(loop, _x0(v), sim_config(v))


def _arm_metrics(ds: Any, v: Mapping[str, Any]) -> Any:
    """IAE, ITAE of e1 and EC = int u^2 dt (Tables 4-6) plus the rest of metrics_table;
    settling times into ``settling_band``."""
    return metrics_table(ds, error="e", control=["u"], band=float(v["settling_band"]))


def _sample(v: Mapping[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    """Sec. 4.3: every body's true mass M_i (1 + 0.1 N(0, 1)) (plant only; the controller
    keeps 0.9 x Table 1) and the disturbance factor 2 N(0, 1) - 1, one draw per trial."""
    factors = 1.0 + 0.1 * rng.normal(size=8)
    return {
        "mass_factors": tuple(float(x) for x in factors),
        "disturbance_gain": float(2.0 * rng.normal() - 1.0),
    }


# The claims distribution around Sec. 4.2's setting (docs/assumptions.md, "Claims
# distribution (space manipulator)"): one draw per trial, the same for every controller.
SPREAD_E1_SCALE = (0.5, 1.5)  # each e1_i(0) times U(0.5, 1.5), its sign kept
SPREAD_MASS_SD = 0.1  # true masses M_i (1 + 0.1 N(0, 1)): Sec. 4.3's model error
SPREAD_DISTURBANCE_GAIN = (0.5, 1.5)  # Sec. 4's d(t) times U(0.5, 1.5)


def _spread(v: Mapping[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    """A draw around the paper's Sec. 4.2 setting: initial errors scaled per joint, true
    masses as Sec. 4.3 perturbs them, the disturbance's amplitude scaled. The time grid,
    the reference and the controllers' gains and model are never drawn."""
    scale = rng.uniform(*SPREAD_E1_SCALE, size=7)
    factors = 1.0 + SPREAD_MASS_SD * rng.normal(size=8)
    return {
        "e1_0": tuple(float(e * k) for e, k in zip(v["e1_0"], scale, strict=True)),
        "mass_factors": tuple(float(x) for x in factors),
        "disturbance_gain": float(rng.uniform(*SPREAD_DISTURBANCE_GAIN)),
    }


def _arm_params(disturbance: str, t_final: float, output_dt: float) -> dict[str, Param]:
    p0 = SpaceManipulatorParams()
    return {
        "t_final": Param(
            t_final, "s", OURS, "the tables' integrals run to 't': this horizon", positive()
        ),
        "dt": Param(1e-3, "s", OURS, "RK4 step (the paper gives none)", positive()),
        "output_dt": Param(
            output_dt, "s", OURS, "logging interval (metrics integrate the log)", positive()
        ),
        "masses": Param(p0.masses, "kg", "Table 1", "B0 (base) .. B7", vector(8, gt=0)),
        "mass_factors": Param(
            (1.0,) * 8, "", OURS, "true masses = masses x factors (plant)", vector(8, gt=0)
        ),
        "model_mass_scale": Param(
            0.9, "", "Sec. 4", "controller's masses = scale x masses", positive()
        ),
        "ref_offset": Param(ref_space.REF_OFFSET, "rad", f"{OURS} (Ref. [43] n/a)", "a_i"),
        "ref_amplitude": Param(ref_space.REF_AMPLITUDE, "rad", OURS, "b_i of a_i + b_i sin(w_i t)"),
        "ref_frequency": Param(ref_space.REF_FREQUENCY, "rad/s", OURS, "w_i"),
        "ref_phase": Param(ref_space.REF_PHASE, "rad", OURS),
        "e1_0": Param(ref_space.INITIAL_ERROR, "rad", f"{OURS} (Ref. [43] n/a)", "q(0) - q_d(0)"),
        "qdot0": Param(ref_space.INITIAL_RATE, "rad/s", OURS, "q'(0): at rest"),
        "torque_limit": Param(
            math.inf, "N m", "Sec. 4 (no limit stated)", "", positive(finite=False)
        ),
        "disturbance": Param(
            disturbance,
            "",
            "Sec. 4 / 4.3",
            "d(t) of Sec. 4, Sec. 4.3, or none",
            choice("sec4", "sec4.3", "none"),
        ),  # fmt: skip
        "disturbance_gain": Param(1.0, "", "Sec. 4.3", "factor 2 N(0,1) - 1 (sampled per trial)"),
        "phi_N": Param(200, "", "Sec. 4.3", "N of phi_d", integer(ge=0)),
        "phi_b": Param(6.0, "", "Sec. 4.3", "b of phi_d", real(gt=1, source="Sec. 4.3")),
        "phi_vc": Param(0.7, "", "Sec. 4.3", "v_c of phi_d", positive("Sec. 4.3")),
        "phi_limit": Param(
            math.pi, "rad", OURS, "keep phi_d terms with b^r dt <= limit", positive()
        ),
        "settling_band": Param(1e-2, "rad", OURS, "band of the settling-time metric", positive()),
    }


# the closed-loop studies of Sec. 4.2-4.3: the arm, the model context, f_true derived
_arm_scenario = functools.partial(
    Scenario,
    paper=PAPER,
    family=FAMILY,
    default_controller="dobftsmc",
    build=_build_arm,
    context=_context,
    metrics=_arm_metrics,
    derive=lambda ds, v: with_f_true(ds, v),
    derive_trials=lambda ds, values: with_f_true_trials(ds, values),
)
TABLES = register_scenario(
    _arm_scenario(
        id="space-manipulator/tables4-6",
        title="DOBFTSMC vs FTSMC vs ANFTSMC under d(t), 0.9 x masses (Sec. 4.2, Tables 4-6)",
        params=_arm_params("sec4", 5.0, 2e-3),
        paper_controllers=("dobftsmc", "ftsmc", "anftsmc"),
        spread=_spread,
    )
)
MONTECARLO = register_scenario(
    _arm_scenario(
        id="space-manipulator/montecarlo",
        title="30-run Monte Carlo: masses +-10 %, Weierstrass-type disturbance (Sec. 4.3)",
        params=_arm_params("sec4.3", 5.0, 5e-3),
        paper_controllers=("dobftsmc",),
        sample=_sample,
    )
)


# ----------------------------------------------------------------------------- truth
def with_f_true(ds: Any, v: Mapping[str, Any]) -> Any:
    """``ds`` with ``f_true`` (eq. 10, the true plant's lumped uncertainty, rad/s^2) computed
    from the logged q, q', u_applied and d, beside the observer's ``f_hat``."""
    args = [np.asarray(ds[k].values) for k in _TRUTH_INPUTS]
    batched = args[0].ndim == 3
    if not batched:
        args = [a[None] for a in args]
    f = lumped_truth(*args, [plant_params(v)] * args[0].shape[0], model_params(v))
    return _with_f_true(ds, f if batched else f[0], batched)


def with_f_true_trials(ds: Any, values: Sequence[Mapping[str, Any]]) -> Any:
    """:func:`with_f_true` of a chunk (leading ``trial`` dim), each trial with its own true
    plant: trial by trial on NumPy arrays (the program of one trial alone, so the same
    bits), assigned to the chunk once."""
    logs = [ds[k].transpose("trial", ...).values for k in _TRUTH_INPUTS]
    f = [
        lumped_truth(*(a[j : j + 1] for a in logs), [plant_params(v)], model_params(v))
        for j, v in enumerate(values)
    ]
    return _with_f_true(ds, np.concatenate(f), batched=True)


_TRUTH_INPUTS = ("q", "qdot", "u_applied", "d")


def _with_f_true(ds: Any, f: np.ndarray, batched: bool) -> Any:
    dims = ("trial", "time", "f_true_component") if batched else ("time", "f_true_component")
    out = ds.assign(f_true=(dims, f))
    out = out.assign_coords(f_true_component=[str(j + 1) for j in range(f.shape[-1])])
    out["f_true"].attrs.update(units="rad/s^2", long_name="lumped uncertainty f_dis, eq. 10")
    return out


def _f_true_one(p_true: Any, p_model: Any, q: Any, qdot: Any, u: Any, d: Any) -> Any:
    """Eq. (10)'s f_dis at one sample: q'' from the true plant with u_applied + d."""
    qdd = joint_acceleration(p_true, q, qdot, u + d)
    return lumped_uncertainty(p_true, p_model, q, qdot, qdd, d)


@jax.jit
def _f_true_batch(p: Any, model: Any, q: Any, qdot: Any, u: Any, d: Any) -> Any:
    """:func:`_f_true_one` over (trial, time)."""
    over_time = jax.vmap(_f_true_one, in_axes=(None, None, 0, 0, 0, 0))
    return jax.vmap(over_time, in_axes=(0, None, 0, 0, 0, 0))(p, model, q, qdot, u, d)


def lumped_truth(
    q: np.ndarray,
    qdot: np.ndarray,
    u_applied: np.ndarray,
    d: np.ndarray,
    true_params: list[SpaceManipulatorParams],
    model: SpaceManipulatorParams,
) -> np.ndarray:
    """f_true (eq. 10) from logs of shape (trials, time, 7), one true plant per trial;
    NaN samples (a stopped trial) give NaN."""
    args = [jnp.asarray(np.nan_to_num(a), dtype=float) for a in (q, qdot, u_applied, d)]
    f = np.asarray(_f_true_batch(stack(true_params), model, *args))
    return np.where(np.isnan(q).any(-1, keepdims=True), np.nan, f)
