"""The quadrotor paper's experiments as data (quadrotor-ftdob-nftbs, Sec. 4).

* ``quadrotor/table1``: NFTBS without the observer under the Fig. 3 disturbances, four
  values of xi_eta1 (Sec. 4.1, Figs. 3-5, Table 1), metric eq. 30 over 5-10 s.
* ``quadrotor/fig6``: regulation from four initial positions, nominal plant, no
  disturbance, no failure (Sec. 4.2, Fig. 6), settling time of the position error.
* ``quadrotor/table3``: continuous trajectory tracking, Fig. 3 disturbances, actuator
  failure E = 0.5 on all four channels from 10 s (Sec. 4.3 Case 1, Figs. 7-9, Table 3).
* ``quadrotor/table4``: fixed-point tracking with sudden reference changes, same failure
  (Sec. 4.3 Case 2, Figs. 10-12, Table 4).

Sampled-data mode (Sec. 4): plant RK4 with step ``dt``, controller states stepped once
per ``control_dt``, both 5 ms (the paper's 200 Hz); the NFTBS differentiators and
observers take an implicit Euler step (key ``discretisation``; forward Euler diverges at
200 Hz, docs/assumptions.md (quadrotor_controllers)). The ``derive`` hook adds
``thrust``/``torque`` (commanded and applied) and the true total disturbances
``d_true_eta``/``d_true_rho`` beside the FTDO's ``d_hat_*``. Table 1 and Fig. 6 run one case
(``case``) or all four batched with vmap (``case=all``). Every key is settable with
``--set KEY=VALUE``; ``fixedtime params ID`` lists them.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from fixedtime.analysis.metrics import settling_time, windowed_mean_square
from fixedtime.controllers.passive import Passive
from fixedtime.controllers.quadrotor_baselines import (
    QuadrotorBackstepping,
    QuadrotorFTPD,
    QuadrotorPID,
    matched_backstepping_gains,
    matched_pid_gains,
)
from fixedtime.controllers.quadrotor_nftbs import QuadrotorNFTBS
from fixedtime.core.pytree import stack
from fixedtime.disturbances.quadrotor import QuadrotorFig3Disturbance, no_disturbance
from fixedtime.observers.quadrotor_ftdo import total_disturbances_from_log
from fixedtime.observers.tracking_differentiator import FixedTimeTD
from fixedtime.plants.quadrotor import Quadrotor, QuadrotorParams, quadrotor_actuator
from fixedtime.references.quadrotor import (
    QuadrotorSmoothReference,
    QuadrotorStepReference,
    quadrotor_tracking_error,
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
    Spec,
    any_of,
    choice,
    integer,
    nonnegative,
    positive,
    real,
    reals,
    vector,
    vectors,
)
from fixedtime.settings import SettingError
from fixedtime.sim.loop import ClosedLoop

PAPER = "quadrotor-ftdob-nftbs"
FAMILY = "quadrotor"
S4 = "Sec. 4"
OURS = "our choice (docs/assumptions.md (quadrotor_scenarios))"
RAD2_TO_DEG2 = (180.0 / math.pi) ** 2
TABLE1_XI = ((2.0,) * 3, (4.0,) * 3, (5.0,) * 3, (8.0,) * 3)  # Sec. 4.1, cases 1-4
FIG6_X0 = (-2.0, -1.0, 2.0, 3.0)  # Sec. 4.2, eta0 = c [1, 1, 1] (signs restored, ours)
_CASE = any_of(integer(ge=1), choice("all"))  # the upper bound is the number of cases


def _GAIN3(source: str) -> Spec:
    return vector(3, gt=0, source=source)


# ----------------------------------------------------------------------------- controllers
_N = QuadrotorNFTBS(sample_time=None)
_TD = {"td_eta": _N.td_eta, "td_rho": _N.td_rho, "td_att": _N.td_att}
NFTBS_KEYS: dict[str, Param] = {
    "xi_eta1": Param(
        _N.eta.xi1, "m/s^2", "Sec. 4.1 / Table 2 (k21 + xi1 = 5)", "eq. 17", _GAIN3("eq. 17")
    ),
    "k21_eta": Param(
        _N.eta.k21, "m/s^2", OURS, "eq. 17 (Table 2 gives only k21 + xi1)", _GAIN3("eq. 17")
    ),
    "xi_rho1": Param(
        _N.rho.xi1, "rad/s^2", OURS, "eq. 25 (Table 2: k21 + xi1 = 40)", _GAIN3("eq. 25")
    ),
    "k21_rho": Param(_N.rho.k21, "rad/s^2", OURS, "eq. 25", _GAIN3("eq. 25")),
    **{
        k: Param(
            (td.r1, td.r2, td.mu),
            "",
            OURS,
            f"(r1, r2, mu) of the TD, eq. 15/23 ({k})",
            vector(3, gt=0, source="eq. 15/23"),
        )
        for k, td in _TD.items()
    },
    "discretisation": Param(
        _N.discretisation,
        "",
        OURS,
        "TDs/FTDOs at control_dt: implicit or explicit Euler",
        choice("implicit", "explicit"),
    ),
    "t_eta": Param(_N.obs_eta.t_c, "s", OURS, "time constant of z_eta3", positive("eq. 11")),
    "t_rho": Param(_N.obs_rho.t_c, "s", OURS, "time constant of z_rho3", positive("eq. 19")),
}


def _build_nftbs(v: Mapping[str, Any], ctx: Mapping[str, Any], observer: bool) -> QuadrotorNFTBS:
    base = QuadrotorNFTBS(sample_time=ctx["control_dt"], params=ctx["model"])
    eta = dataclasses.replace(base.eta, xi1=tuple(v["xi_eta1"]), k21=tuple(v["k21_eta"]))
    rho = dataclasses.replace(base.rho, xi1=tuple(v["xi_rho1"]), k21=tuple(v["k21_rho"]))
    return dataclasses.replace(
        base,
        eta=eta,
        rho=rho,
        use_observer=observer,
        discretisation=str(v["discretisation"]),
        obs_eta=dataclasses.replace(base.obs_eta, t_c=float(v["t_eta"])),
        obs_rho=dataclasses.replace(base.obs_rho, t_c=float(v["t_rho"])),
        **{k: FixedTimeTD(*(float(a) for a in v[k])) for k in _TD},
    )


for _name, _obs, _desc in (
    ("ftdob-nftbs", True, "FTDOB-NFTBS: FTDO (eq. 11, 19) + TDs (eq. 15, 23) + NFTBS (eq. 14-26)"),
    ("nftbs", False, "NFTBS without the disturbance observer (z3 = 0 in eq. 17, 25)"),
):
    register_controller(
        ControllerSpec(
            _name,
            FAMILY,
            lambda v, ctx, o=_obs: _build_nftbs(v, ctx, o),
            NFTBS_KEYS,
            _desc,
        )
    )
_PID, _BS = QuadrotorPID(), QuadrotorBackstepping()
_MATCHED = "matched: the NFTBS's local linear gains (Table 2, docs/assumptions.md)"
_PID_UNITS = {"kp": "1/s^2", "ki": "1/s^3", "kd": "1/s"}


def _pid_keys(gains: Mapping[str, Any], source: str) -> dict[str, Param]:
    keys = {}
    for name in ("kp", "ki", "kd"):
        for suffix, loop in (("", "position"), ("_r", "attitude")):
            k = name + suffix
            spec = vector(3, ge=0) if name == "ki" else _GAIN3("PID")
            keys[k] = Param(tuple(gains[k]), _PID_UNITS[name], source, f"{loop} {name}", spec)
    return keys


def _bs_keys(gains: Mapping[str, Any], source: str) -> dict[str, Param]:
    what = {"c1": "position c1", "c2": "position c2", "c1_r": "attitude c1", "c2_r": "attitude c2"}
    return {
        k: Param(tuple(gains[k]), "1/s", source, h, _GAIN3("backstepping")) for k, h in what.items()
    }


_PID_PAPER = {k: getattr(_PID, k) for k in ("kp", "ki", "kd", "kp_r", "ki_r", "kd_r")}
_BS_PAPER = {k: getattr(_BS, k) for k in ("c1", "c2", "c1_r", "c2_r")}
PID_MATCHED = {**_PID_PAPER, **matched_pid_gains()}  # integral gains stay paper-style
BS_MATCHED = matched_backstepping_gains()
for _name, _keys, _desc in (
    (
        "pid",
        _pid_keys(_PID_PAPER, OURS),
        "PID cascade (paper-style gains ours, Sec. 4.3 gives none)",
    ),
    ("pid-matched", _pid_keys(PID_MATCHED, _MATCHED), "PID cascade, NFTBS-matched local gains"),
):
    register_controller(
        ControllerSpec(
            _name,
            FAMILY,
            lambda v, ctx: QuadrotorPID(
                params=ctx["model"], **{k: tuple(v[k]) for k in _PID_PAPER}
            ),
            _keys,
            _desc,
        )
    )
register_controller(
    ControllerSpec(
        "ftpd",
        FAMILY,
        lambda v, ctx: QuadrotorFTPD(params=ctx["model"]),
        {},
        "fixed-time PD stand-in for the paper's ref. [37] (gains ours)",
    )
)
for _name, _keys, _desc in (
    (
        "bs",
        _bs_keys(_BS_PAPER, OURS),
        "classical backstepping (BC of Tables 3-4; paper-style gains ours)",
    ),
    (
        "bs-matched",
        _bs_keys(BS_MATCHED, _MATCHED),
        "classical backstepping, NFTBS-matched local gains",
    ),
):
    register_controller(
        ControllerSpec(
            _name,
            FAMILY,
            lambda v, ctx: QuadrotorBackstepping(
                params=ctx["model"], **{k: tuple(v[k]) for k in _BS_PAPER}
            ),
            _keys,
            _desc,
        )
    )
register_controller(
    ControllerSpec("passive", FAMILY, lambda v, ctx: Passive(input_dim=4), {}, "zero input")
)


# ----------------------------------------------------------------------------- keys
def _common(t_final: float, disturbance: str, failure: bool) -> dict[str, Param]:
    d = QuadrotorFig3Disturbance()
    return {
        "t_final": Param(t_final, "s", "Sec. 4 (windows of eq. 30-31)", "", positive()),
        "dt": Param(
            5e-3, "s", "Sec. 4 (200 Hz)", "plant RK4 step (divides control_dt)", positive()
        ),
        "control_dt": Param(
            5e-3, "s", "Sec. 4 (200 Hz)", "controller period (Euler steps)", positive()
        ),
        "output_dt": Param(1e-2, "s", OURS, "logging interval", positive()),
        "mass": Param(0.8, "kg", S4, "", positive()),
        "inertia": Param(
            (3.5e-3, 3.5e-3, 7.0e-3), "kg m^2", S4, "principal moments of J", vector(3, gt=0)
        ),
        "k_t": Param(0.00075, "N s/m", S4, "", nonnegative()),
        "k_r": Param(0.0005, "N m s/rad", S4, "", nonnegative()),
        "g": Param(9.81, "m/s^2", S4, "", positive()),
        "u_f_max": Param(30.0, "N", S4, "thrust bound", positive()),
        "tau_max": Param((15.0, 15.0, 15.0), "N m", S4, "torque bounds", vector(3, gt=0)),
        "mass_scale": Param(
            1.0, "", OURS, "true plant mass = mass x scale (not the model)", positive()
        ),
        "inertia_scale": Param(
            1.0, "", OURS, "true plant J = J x scale (not the model)", positive()
        ),
        "disturbance": Param(
            disturbance, "", "Sec. 4.1 / 4.3 (Fig. 3)", "Fig. 3's d or none", choice("fig3", "none")
        ),
        "d_sin_amp": Param(d.sin_amp, "N", OURS, "sinusoidal piece of d_eta"),
        "d_sin_freq": Param(d.sin_freq, "rad/s", OURS),
        "d_sin_phase": Param(d.sin_phase, "rad", OURS, "random in Monte Carlo"),
        "d_const": Param(d.const, "N", OURS, "constant piece of d_eta"),
        "d_ramp_slope": Param(d.ramp_slope, "N/s", OURS, "linear time-varying piece"),
        "d_ramp_cap": Param(d.ramp_cap, "N", OURS, "bound of the linear piece", vector(3, ge=0)),
        "d_rho_amp": Param(d.rho_amp, "N m", OURS, "rotational sinusoid"),
        "d_rho_freq": Param(d.rho_freq, "rad/s", OURS),
        "d_rho_phase": Param(d.rho_phase, "rad", OURS, "random in Monte Carlo"),
        "d_rho_const": Param(d.rho_const, "N m", OURS),
        "failure_E": Param(
            0.5 if failure else 1.0,
            "",
            "Sec. 4.3",
            "E_eta = E_1..3 after",
            real(gt=0, le=1, source="Sec. 2 (0 < E <= 1)"),
        ),
        "failure_time": Param(
            10.0, "s", "Sec. 4.3", "failure acts for t >= failure_time", nonnegative()
        ),
        "x0_offset": Param(
            (0.0, 0.0, 0.0),
            "m",
            OURS,
            "added to the initial position (claims distribution)",
            vector(3),
        ),
        "x0_euler": Param(
            (0.0, 0.0, 0.0),
            "rad",
            OURS,
            "initial roll, pitch, yaw (claims distribution)",
            vector(3, gt=-math.pi / 2, lt=math.pi / 2),
        ),
    }


def _plant_params(v: Mapping[str, Any]) -> QuadrotorParams:
    """The true vehicle: mass and J scaled by the Monte Carlo factors."""
    J = np.diag(np.asarray(v["inertia"], float) * float(v["inertia_scale"]))
    return QuadrotorParams(
        m=float(v["mass"]) * float(v["mass_scale"]),
        J=tuple(map(tuple, J)),
        k_t=v["k_t"],
        k_r=v["k_r"],
        g=v["g"],
        u_f_max=v["u_f_max"],
        tau_max=tuple(v["tau_max"]),
    )


def model_params(v: Mapping[str, Any]) -> QuadrotorParams:
    """What the controllers know: the nominal vehicle (Assumption 3)."""
    return _plant_params({**v, "mass_scale": 1.0, "inertia_scale": 1.0})


def _context(v: Mapping[str, Any]) -> dict[str, Any]:
    return {"model": model_params(v), "control_dt": float(v["control_dt"])}


def _disturbance(v: Mapping[str, Any]) -> QuadrotorFig3Disturbance:
    base = QuadrotorFig3Disturbance() if v["disturbance"] == "fig3" else no_disturbance()
    if v["disturbance"] == "none":
        return base
    keys = (
        "sin_amp", "sin_freq", "sin_phase", "const", "ramp_slope", "ramp_cap",
        "rho_amp", "rho_freq", "rho_phase", "rho_const",
    )  # fmt: skip
    return dataclasses.replace(base, **{k: tuple(v[f"d_{k}"]) for k in keys})


def _sample(v: Mapping[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    """Monte Carlo model (ours): mass and J of the true plant x U(0.9, 1.1) (one factor for
    J keeps the paper's J1 + J2 = J3), disturbance phases U(0, 2 pi)."""
    return {
        "mass_scale": float(rng.uniform(0.9, 1.1)),
        "inertia_scale": float(rng.uniform(0.9, 1.1)),
        "d_sin_phase": tuple(float(x) for x in rng.uniform(0.0, 2 * math.pi, 3)),
        "d_rho_phase": tuple(float(x) for x in rng.uniform(0.0, 2 * math.pi, 3)),
    }


# Claims distribution (ours, docs/assumptions.md "Claims distribution" (quadrotor)): each
# trial around the paper's setting shifts the initial position by U(-a, a) per axis and
# the initial roll, pitch, yaw by U(-b, b), draws the Fig. 3 phases U(0, 2 pi) and scales
# the true mass and J by U(1 - c, 1 + c) (half the Monte Carlo model's 10 %: Assumption 3
# says m and J are measured).
SPREAD_POSITION = 0.2  # m, a
SPREAD_ATTITUDE = math.radians(5.0)  # rad, b
SPREAD_MODEL = 0.05  # c


def _spread(v: Mapping[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    """The claims distribution (see SPREAD_*): the time grid is never changed."""
    c = SPREAD_MODEL
    return {
        "mass_scale": float(rng.uniform(1 - c, 1 + c)),
        "inertia_scale": float(rng.uniform(1 - c, 1 + c)),
        "d_sin_phase": tuple(float(x) for x in rng.uniform(0.0, 2 * math.pi, 3)),
        "d_rho_phase": tuple(float(x) for x in rng.uniform(0.0, 2 * math.pi, 3)),
        "x0_offset": tuple(float(x) for x in rng.uniform(-SPREAD_POSITION, SPREAD_POSITION, 3)),
        "x0_euler": tuple(float(x) for x in rng.uniform(-SPREAD_ATTITUDE, SPREAD_ATTITUDE, 3)),
    }


def _x0(position: Any, v: Mapping[str, Any]) -> np.ndarray:
    """Initial state at rest: ``position`` + key ``x0_offset``, attitude key ``x0_euler``."""
    x0 = np.zeros(12)
    x0[0:3] = np.asarray(position, float) + np.asarray(v["x0_offset"], float)
    x0[6:9] = np.asarray(v["x0_euler"], float)
    return x0


def _loop(v: Mapping[str, Any], controller: Any, reference: Any, failure: bool) -> ClosedLoop:
    plant = _plant_params(v)
    E, tf = (float(v["failure_E"]), float(v["failure_time"])) if failure else (1.0, math.inf)
    return ClosedLoop(
        plant=Quadrotor(params=plant),
        controller=controller,
        reference=reference,
        disturbance=_disturbance(v),
        actuator=quadrotor_actuator(plant, E, tf),
        error=quadrotor_tracking_error,
    )


def _cases(v: Mapping[str, Any], n: int) -> list[int]:
    c = v["case"]
    if c == "all":
        return list(range(n))
    if not 1 <= int(c) <= n:
        raise SettingError(f"case must be 1..{n} or 'all' (got {c!r})")
    return [int(c) - 1]


def _batch(loops: list[ClosedLoop], x0s: list[np.ndarray], labels: list[str], cfg, v) -> Experiment:
    if v["case"] == "all":
        return Experiment(
            stack(loops), np.stack(x0s), cfg, batched=True, trial_labels=tuple(labels)
        )
    return Experiment(loops[0], x0s[0], cfg)


def _smooth_reference(v: Mapping[str, Any]) -> QuadrotorSmoothReference:
    return QuadrotorSmoothReference()


def _build_table1(v: Mapping[str, Any], controller: Any, name: str) -> Experiment:
    ref = _smooth_reference(v)
    cases = _cases(v, len(v["xi_eta1_cases"]))
    loops, labels = [], []
    for k in cases:
        ctrl = controller
        if isinstance(controller, QuadrotorNFTBS):  # the case sets xi_eta1 (Sec. 4.1)
            xi = tuple(float(a) for a in v["xi_eta1_cases"][k])
            ctrl = dataclasses.replace(controller, eta=dataclasses.replace(controller.eta, xi1=xi))
        loops.append(_loop(v, ctrl, ref, failure=False))
        labels.append(f"case {k + 1}")
    x0 = _x0(ref.trajectory(0.0).position, v)
    return _batch(loops, [x0] * len(loops), labels, sim_config(v, mode="sampled"), v)


def _build_fig6(v: Mapping[str, Any], controller: Any, name: str) -> Experiment:
    ref = QuadrotorStepReference.hover(tuple(v["target"]), 0.0)
    cases = _cases(v, len(v["x0_scales"]))
    loops = [_loop(v, controller, ref, failure=False) for _ in cases]
    x0s = [_x0(np.full(3, float(v["x0_scales"][k])), v) for k in cases]
    labels = [f"case {k + 1}: eta0 = {float(v['x0_scales'][k]):g} [1, 1, 1]" for k in cases]
    return _batch(loops, x0s, labels, sim_config(v, mode="sampled"), v)


def _build_tracking(v: Mapping[str, Any], controller: Any, name: str, ref: Any, x0) -> Experiment:
    loop = _loop(v, controller, ref, failure=True)
    return Experiment(loop, x0, sim_config(v, (float(v["failure_time"]),), mode="sampled"))


def _build_table3(v: Mapping[str, Any], controller: Any, name: str) -> Experiment:
    ref = _smooth_reference(v)
    return _build_tracking(v, controller, name, ref, _x0(ref.trajectory(0.0).position, v))


def _step_reference(v: Mapping[str, Any]) -> QuadrotorStepReference:
    return QuadrotorStepReference(
        times=tuple(v["step_times"]),
        positions=tuple(tuple(p) for p in v["step_positions"]),
        yaws=tuple(v["step_yaws"]),
    )


def _build_table4(v: Mapping[str, Any], controller: Any, name: str) -> Experiment:
    ref = _step_reference(v)
    return _build_tracking(v, controller, name, ref, _x0(v["x0_position"], v))


# ----------------------------------------------------------------------------- metrics
def mean_square_errors(ds: Any, windows: Mapping[str, tuple[float, float]]) -> pd.DataFrame:
    """Eq. 30-31 per window: |e_p|avg (m^2, x + y + z) and |e_psi|avg (deg^2; the rad^2
    integral converted at the edge). Tidy rows: metric, signal, component, [trial],
    window, value, unit."""
    e = ds["e"]
    cdim = "e_component"
    pos = e.isel({cdim: slice(0, 3)})
    yaw = e.isel({cdim: 3})
    rows = []
    for label, (a, b) in windows.items():
        if b > float(ds.time[-1]) + 1e-9:
            continue
        p = windowed_mean_square(pos, t_start=a, t_end=b, sum_components=True, component=cdim)
        y = windowed_mean_square(yaw, t_start=a, t_end=b) * RAD2_TO_DEG2
        for metric, res, unit, comp in (
            ("e_p_avg", p, "m^2", "xyz"),
            ("e_psi_avg", y, "deg^2", "psi"),
        ):
            vals = np.atleast_1d(np.asarray(res.values, float))
            trials = ds["trial"].values if "trial" in ds.dims else [None]
            for tr, val in zip(trials, vals, strict=True):
                row = {"metric": metric, "signal": "e", "component": comp}
                if tr is not None:
                    row["trial"] = int(tr)
                rows.append(row | {"window": label, "value": float(val), "unit": unit})
    return pd.DataFrame(rows)


def _metrics_table1(ds: Any, v: Mapping[str, Any]) -> pd.DataFrame:
    return mean_square_errors(ds, {"5-10 s": (5.0, 10.0)})


def _metrics_table34(ds: Any, v: Mapping[str, Any]) -> pd.DataFrame:
    tf = float(v["failure_time"])
    return mean_square_errors(ds, {"5-10 s": (5.0, tf), "10-20 s": (tf, 20.0)})


def position_settling(ds: Any, band: float, relative: bool) -> Any:
    """Settling time of |e_p| = |eta - eta_d| (norm over x, y, z) into ``band`` (m, or a
    fraction of |e_p(0)| when ``relative``)."""
    pos = ds["e"].isel(e_component=slice(0, 3))
    return settling_time(pos, band=band, relative=relative, norm=True, component="e_component")


def _metrics_fig6(ds: Any, v: Mapping[str, Any]) -> pd.DataFrame:
    rows = []
    for label, band, rel in (
        ("2 % of |e_p(0)|", float(v["settling_band_rel"]), True),
        (f"{float(v['settling_band_abs']):g} m", float(v["settling_band_abs"]), False),
    ):
        st = np.atleast_1d(np.asarray(position_settling(ds, band, rel).values, float))
        trials = ds["trial"].values if "trial" in ds.dims else [None]
        for tr, val in zip(trials, st, strict=True):
            row = {"metric": "settling_time", "signal": "e", "component": "position norm"}
            if tr is not None:
                row["trial"] = int(tr)
            rows.append(row | {"window": label, "value": float(val), "unit": "s"})
    return pd.DataFrame(rows)


def with_inputs_and_truth(ds: Any, v: Mapping[str, Any]) -> Any:
    """``ds`` with the inputs split by name and, for the NFTBS controllers, the true total
    disturbances beside the FTDO estimates (Sec. 3; Figs. 7, 10):

    * ``thrust_cmd`` / ``thrust`` (N): u_f as commanded and as applied (E sat(u_f));
    * ``torque_cmd`` / ``torque`` (N m): tau as commanded and as applied;
    * ``d_true_eta`` (m/s^2) and ``d_true_rho`` (rad/s^2): Delta_eta and Delta_rho of the
      true plant against the controller's model, next to ``d_hat_eta`` / ``d_hat_rho``.
    """
    out = _named_inputs(ds)
    if "u_bar_eta" not in ds:
        return out
    d_eta, d_rho = total_disturbances_from_log(
        {k: ds[k].values for k in _TRUTH_INPUTS}, _plant_params(v), model_params(v)
    )
    lead = ds["position"].dims[:-1]
    return _with_truth(out, lead, np.asarray(d_eta), np.asarray(d_rho))


def with_inputs_and_truth_trials(ds: Any, values: Sequence[Mapping[str, Any]]) -> Any:
    """:func:`with_inputs_and_truth` of a chunk (leading ``trial`` dim), each trial's truth
    with its own plant and model: the inputs split once for the chunk, the truth trial by
    trial on NumPy arrays (the program of one trial alone, so the same bits)."""
    out = _named_inputs(ds)
    if "u_bar_eta" not in ds:
        return out
    logs = {k: ds[k].transpose("trial", ...).values for k in _TRUTH_INPUTS}
    parts = [
        total_disturbances_from_log(
            {k: a[j] for k, a in logs.items()}, _plant_params(v), model_params(v)
        )
        for j, v in enumerate(values)
    ]
    d_eta, d_rho = (np.stack([np.asarray(p[i]) for p in parts]) for i in (0, 1))
    lead = ("trial", *(d for d in ds["position"].dims[:-1] if d != "trial"))
    return _with_truth(out, lead, d_eta, d_rho)


def _named_inputs(ds: Any) -> Any:
    u, ua = ds["u"], ds["u_applied"]
    out = ds.assign(
        thrust_cmd=u.isel(u_component=0, drop=True),
        thrust=ua.isel(u_applied_component=0, drop=True),
        torque_cmd=u.isel(u_component=slice(1, 4)).rename(u_component="torque_component"),
        torque=ua.isel(u_applied_component=slice(1, 4)).rename(
            u_applied_component="torque_component"
        ),
    )
    out = out.assign_coords(torque_component=["tau_x", "tau_y", "tau_z"])
    for name, unit, what in (
        ("thrust_cmd", "N", "u_f commanded"),
        ("thrust", "N", "u_f applied, E sat(u_f)"),
        ("torque_cmd", "N m", "tau commanded"),
        ("torque", "N m", "tau applied, E sat(tau)"),
    ):
        out[name].attrs.update(units=unit, long_name=what)
    return out


def _with_truth(out: Any, lead: tuple, d_eta: np.ndarray, d_rho: np.ndarray) -> Any:
    out = out.assign(
        d_true_eta=((*lead, "d_hat_eta_component"), d_eta),
        d_true_rho=((*lead, "d_hat_rho_component"), d_rho),
    )
    out["d_true_eta"].attrs.update(units="m/s^2", long_name="true Delta_eta (Sec. 3.1)")
    out["d_true_rho"].attrs.update(units="rad/s^2", long_name="true Delta_rho (Sec. 3.2)")
    return out


_TRUTH_INPUTS = (
    "position", "velocity", "euler", "omega", "d_eta", "d_rho", "u", "u_applied", "u_bar_eta",
)  # fmt: skip


# ----------------------------------------------------------------------------- scenarios
_ALL5 = ("pid", "ftpd", "bs", "nftbs", "ftdob-nftbs")
# what the four experiments share: paper, family, model context, Monte Carlo sampler,
# and the derived signals (named inputs, true total disturbances)
_scenario = functools.partial(
    Scenario,
    paper=PAPER,
    family=FAMILY,
    context=_context,
    sample=_sample,
    spread=_spread,
    derive=with_inputs_and_truth,
    derive_trials=with_inputs_and_truth_trials,
)
_STEP = QuadrotorStepReference()

TABLE1 = register_scenario(
    _scenario(
        id="quadrotor/table1",
        title="Effect of xi_eta1 on NFTBS without observer (Sec. 4.1, Figs. 3-5, Table 1)",
        params={
            **_common(10.0, "fig3", failure=False),
            "xi_eta1_cases": Param(
                TABLE1_XI, "m/s^2", "Sec. 4.1", "xi_eta1 of cases 1-4", vectors(3, gt=0)
            ),
            "case": Param(2, "", OURS, "1..4 or 'all' (batched with vmap); NFTBS only", _CASE),
        },
        paper_controllers=("nftbs",),
        default_controller="nftbs",
        build=_build_table1,
        metrics=_metrics_table1,
    )
)
FIG6 = register_scenario(
    _scenario(
        id="quadrotor/fig6",
        title="Fixed-time convergence from four initial positions (Sec. 4.2, Fig. 6)",
        params={
            **_common(5.0, "none", failure=False),
            "x0_scales": Param(
                FIG6_X0, "m", "Sec. 4.2 (signs restored: ours)", "eta0 = c[1,1,1]", reals()
            ),
            "target": Param((0.0, 0.0, 0.0), "m", OURS, "the fixed point, psi_d = 0"),
            "case": Param(1, "", OURS, "1..4 or 'all' (batched with vmap)", _CASE),
            "settling_band_rel": Param(
                0.02, "", OURS, "settling band, fraction of |e_p(0)|", positive()
            ),
            "settling_band_abs": Param(0.01, "m", OURS, "absolute settling band", positive()),
        },
        paper_controllers=("nftbs",),
        default_controller="nftbs",
        build=_build_fig6,
        metrics=_metrics_fig6,
    )
)
TABLE3 = register_scenario(
    _scenario(
        id="quadrotor/table3",
        title="Continuous trajectory tracking with 50 % actuator failure (Sec. 4.3, Table 3)",
        params=_common(20.0, "fig3", failure=True),
        paper_controllers=_ALL5,
        default_controller="ftdob-nftbs",
        build=_build_table3,
        metrics=_metrics_table34,
    )
)
TABLE4 = register_scenario(
    _scenario(
        id="quadrotor/table4",
        title="Fixed-point tracking with reference steps and 50 % failure (Sec. 4.3, Table 4)",
        params={
            **_common(20.0, "fig3", failure=True),
            "x0_position": Param((0.0, 0.0, 0.0), "m", OURS, "initial position, at rest"),
            "step_times": Param(
                _STEP.times, "s", OURS, "set point k holds from step_times[k]", reals(ge=0)
            ),
            "step_positions": Param(_STEP.positions, "m", OURS, "set points (x, y, z)", vectors(3)),
            "step_yaws": Param(_STEP.yaws, "rad", OURS, "yaw set points", reals()),
        },
        paper_controllers=_ALL5,
        default_controller="ftdob-nftbs",
        build=_build_table4,
        metrics=_metrics_table34,
    )
)
