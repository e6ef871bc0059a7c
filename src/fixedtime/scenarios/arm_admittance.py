"""The arm paper's experiments as data (manipulator-admittance-rbfnn, Sec. IV).

* ``arm-admittance/fig2``: comparison study (Sec. IV-A): regulate q to q_r = [0.6, 1.7]
  from q(0) = [1.1, 1.5], the non-singular fixed-time controller against the TSM of the
  paper's ref. [9].
* ``arm-admittance/fig3-5``: interaction study (Sec. IV-B): the admittance model turns the
  external torque tau_e = [2; 0] on [8, 16) s into the modified reference q_r, tracked by
  the fixed-time controller with 5-neuron RBF networks for M, C, G, under the disturbance
  d(t) and the 50 N m torque limit.

Every key below is settable with ``--set KEY=VALUE``; ``fixedtime params ID`` lists them.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from fixedtime.analysis.metrics import metrics_table
from fixedtime.controllers.arm_nsft import ArmNSFT, NSFTGains, TrueArmModel
from fixedtime.controllers.arm_tsm import ArmTSM, TSMGains
from fixedtime.controllers.passive import Passive
from fixedtime.controllers.switching_manifold import manifold_offset
from fixedtime.disturbances.arm import (
    NO_DISTURBANCE,
    PAPER_DISTURBANCE,
    ArmExogenousSignals,
)
from fixedtime.disturbances.signals import Pulse
from fixedtime.observers.rbf import ArmRBFModel, GaussianRBF
from fixedtime.plants.actuators import Actuator
from fixedtime.plants.arm2 import Arm2, ArmParams
from fixedtime.references.admittance import JACOBIAN_AT, START_AT, AdmittanceReference
from fixedtime.references.joint import ConstantJointReference
from fixedtime.references.trajectories import ArmExponentialReference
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
    boolean,
    choice,
    nonnegative,
    odd,
    positive,
    real,
    reals,
    vector,
)
from fixedtime.sim.loop import ClosedLoop

PAPER = "manipulator-admittance-rbfnn"
FAMILY = "arm2"
S4 = "Sec. IV"


def joint_error(ref: Any, y: Any) -> Any:
    """e = q_r - q (eq. 19), the error of Figs. 2 and 4."""
    return ref.q - y.q


# ----------------------------------------------------------------------------- controllers
_G, _R, _T = NSFTGains(), ArmRBFModel(), TSMGains()  # defaults live in the dataclasses
_FYM = "Feng, Yu & Man 2002, eq. 5"


def _GAIN2(source: str = "") -> Spec:
    """A diagonal gain of the 2-link arm: two reals >= 0."""
    return vector(2, ge=0, source=source)


NSFT_KEYS: dict[str, Param] = {
    "theta": Param(
        _G.theta,
        "rad",
        S4,
        "switching threshold of h, eq. 17",
        real(gt=0, lt=math.exp(-1.0), source="eq. 17"),
    ),
    "rho": Param(
        _G.rho, "", S4, "exponent of h, rho = 1 - theta, eq. 17", real(gt=0, lt=1, source="eq. 17")
    ),
    "alpha": Param(
        _G.alpha, "", S4, "exponent of the manifold, eq. 20", real(gt=1, source="eq. 20")
    ),
    "K1": Param(_G.K1, "1/s", f"{S4} (printed [5 0; 5 0]: diag)", "eq. 20", _GAIN2("eq. 20")),
    "K2": Param(_G.K2, "1/s", f"{S4} (diag)", "eq. 20", _GAIN2("eq. 20")),
    "K3": Param(_G.K3, "N m", f"{S4} (diag)", "eq. 25", _GAIN2("eq. 25")),
    "K4": Param(_G.K4, "N m", f"{S4} (printed [2 0; 5 0]: diag)", "eq. 25", _GAIN2("eq. 25")),
    "K5": Param(_G.K5, "N m s/rad", f"{S4} (diag)", "eq. 26", _GAIN2("eq. 26")),
    "K6": Param(_G.K6, "N m", f"{S4} (diag)", "robust term, eq. 26", _GAIN2("eq. 26")),
    "beta1": Param(_G.beta1, "", S4, "eq. 25", real(gt=0, lt=1, source="eq. 25")),
    "beta2": Param(_G.beta2, "", S4, "eq. 25", real(gt=1, source="eq. 25")),
}
RBF_KEYS: dict[str, Param] = {
    "centers": Param(_R.basis_M.centers, "", "Sec. IV-B", "sigma of eq. 8, per input", reals()),
    "width": Param(_R.basis_M.width, "", "Sec. IV-B", "varrho of eq. 8", positive("eq. 8")),
    **{
        k: Param(getattr(_R, k), "", "Sec. IV-B", "eq. 28", positive("eq. 28"))
        for k in ("eps_M", "eps_C", "eps_G", "P_M", "P_C", "P_G")
    },
}
TSM_KEYS: dict[str, Param] = {
    "p": Param(_T.p, "", "Feng, Yu & Man 2002 example", "1 < p/q < 2", odd(_FYM)),
    "q": Param(_T.q, "", "Feng, Yu & Man 2002 example", "", odd(_FYM)),
    "beta": Param(
        _T.beta, "", "our choice (docs/assumptions.md)", "s = e + sig^(p/q)(e')/beta", positive()
    ),
    "K": Param(_T.K, "rad/s^2", "our choice (docs/assumptions.md)", "switching gain", _GAIN2()),
    "switching": Param(
        "sign",
        "",
        "Feng, Yu & Man 2002 (sign); sat: our choice (docs/assumptions.md)",
        "sw(s): sign(s), or the boundary layer sat(s / Phi)",
        choice("sign", "sat"),
    ),
    "Phi": Param(
        0.05, "rad", "our choice (docs/assumptions.md)", "boundary-layer width (sat)", positive()
    ),
}


def _nsft_gains(v: Mapping[str, Any]) -> NSFTGains:
    return NSFTGains(**{k: v[k] for k in NSFT_KEYS})


def _build_nsft(v: Mapping[str, Any], ctx: Mapping[str, Any]) -> ArmNSFT:
    return ArmNSFT(gains=_nsft_gains(v), model=TrueArmModel(params=ctx["model"]))


def _build_nsft_rbf(v: Mapping[str, Any], ctx: Mapping[str, Any]) -> ArmNSFT:
    basis = GaussianRBF(centers=tuple(v["centers"]), width=v["width"])
    model = ArmRBFModel(
        basis_M=basis,
        basis_C=basis,
        basis_G=basis,
        **{k: v[k] for k in ("eps_M", "eps_C", "eps_G", "P_M", "P_C", "P_G")},
    )
    return ArmNSFT(gains=_nsft_gains(v), model=model)


def _build_tsm(v: Mapping[str, Any], ctx: Mapping[str, Any]) -> ArmTSM:
    gains = TSMGains(p=v["p"], q=v["q"], beta=v["beta"], K=tuple(v["K"]))
    model = TrueArmModel(params=ctx["model"])
    return ArmTSM(gains=gains, model=model, switching=v["switching"], Phi=float(v["Phi"]))


register_controller(
    ControllerSpec(
        "nsft",
        FAMILY,
        _build_nsft,
        NSFT_KEYS,
        "non-singular fixed-time SMC, eq. 17-27, with the true model (M, C, G known)",
    )
)
register_controller(
    ControllerSpec(
        "nsft-rbf",
        FAMILY,
        _build_nsft_rbf,
        {**NSFT_KEYS, **RBF_KEYS},
        "non-singular fixed-time SMC, eq. 17-27, with RBF networks for M, C, G (eq. 8-10, 28)",
    )
)
register_controller(
    ControllerSpec(
        "tsm",
        FAMILY,
        _build_tsm,
        TSM_KEYS,
        "non-singular terminal SMC of the paper's ref. [9] (Feng, Yu & Man 2002), true model",
    )
)
register_controller(
    ControllerSpec("passive", FAMILY, lambda v, ctx: Passive(input_dim=2), {}, "zero torque")
)


# ----------------------------------------------------------------------------- scenarios
def _common(t_final: float, output_dt: float, disturbance: str) -> dict[str, Param]:
    return {
        "t_final": Param(
            t_final, "s", "our choice (Figs. 2-5 have no printed horizon)", "", positive()
        ),
        "dt": Param(1e-3, "s", "our choice", "RK4 step of the closed loop", positive()),
        "output_dt": Param(output_dt, "s", "our choice", "logging interval", positive()),
        "L": Param(
            (2.9, 0.76, 0.87, 3.04, 0.87),
            "SI",
            S4,
            "lumped parameters of M, C, G",
            vector(5, gt=0, source="eq. 1"),
        ),
        "L_scale": Param(
            (1.0, 1.0, 1.0, 1.0, 1.0),
            "",
            "our choice",
            "true plant L = L x L_scale (not the model)",
            vector(5, gt=0),
        ),
        "g": Param(9.81, "m/s^2", S4, "", positive()),
        "l2": Param(
            1.0, "m", "our choice (docs/assumptions.md)", "link-2 length (kinematics)", positive()
        ),
        "model_scale": Param(
            1.0, "", "our choice", "controller's model = scale x true L", positive()
        ),
        "torque_limit": Param(
            50.0, "N m", "Sec. IV-B", "per-joint saturation", positive(finite=False)
        ),
        "disturbance": Param(
            disturbance, "", "Sec. IV-B", "d(t) of Sec. IV-B or none", choice("paper", "none")
        ),
        "settling_band": Param(
            1e-2, "rad", "our choice", "band of the settling-time metric", positive()
        ),
    }


def _plant_params(v: Mapping[str, Any]) -> ArmParams:
    """The true arm: L x L_scale (Monte Carlo perturbs L_scale)."""
    L = tuple(float(x) * float(s) for x, s in zip(v["L"], v["L_scale"], strict=True))
    return ArmParams(L=L, g=float(v["g"]), l2=float(v["l2"]))


def _model_params(v: Mapping[str, Any]) -> ArmParams:
    """The controller's belief: nominal L x model_scale (uncertainty does not leak in)."""
    L = tuple(float(x) * float(v["model_scale"]) for x in v["L"])
    return ArmParams(L=L, g=float(v["g"]), l2=float(v["l2"]))


def _sample(v: Mapping[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    """Monte Carlo model (ours; the paper has none): every L_i of the true arm scaled by
    1 + 0.1 N(0, 1), clipped to [0.7, 1.3] so M stays positive definite."""
    return {"L_scale": tuple(float(x) for x in np.clip(1 + 0.1 * rng.normal(size=5), 0.7, 1.3))}


def _context(v: Mapping[str, Any]) -> dict[str, Any]:
    return {"model": _model_params(v)}


def _disturbance(name: str) -> Any:
    return {"paper": PAPER_DISTURBANCE, "none": NO_DISTURBANCE}[name]


def _metrics(ds: Any, v: Mapping[str, Any]) -> Any:
    """Error and torque metrics; settling time into the ``settling_band`` key (rad)."""
    band = float(v["settling_band"])
    return metrics_table(ds, error="e", control=["u", "u_applied"], band=band)


def _x0(v: Mapping[str, Any], controller: str = "") -> np.ndarray:
    q0 = np.asarray(v["q0"], float)
    return np.concatenate([q0, _qdot0(v, controller, q0)])


_MANIFOLD_KEYS = ("theta", "rho", "alpha", "K1", "K2")


def _qdot0(v: Mapping[str, Any], controller: str, q0: np.ndarray) -> np.ndarray:
    """``qdot0``, or with ``start_on_manifold`` the rate that puts the NSFT's S(0) = 0:
    with a constant q_r, e' = -q', so S = e' + K1 H(e) + K2 Sgn^alpha(e) = 0 (eq. 20) gives
    q'(0) = K1 H(e0) + K2 Sgn^alpha(e0), e0 = q_r - q0 (for Theorem 1, stage 2)."""
    if not v.get("start_on_manifold", False):
        return np.asarray(v["qdot0"], float)
    keys = [f"{controller}.{k}" for k in _MANIFOLD_KEYS]
    if not all(k in v for k in keys):
        raise ValueError(
            f"start_on_manifold needs the NSFT manifold (controller nsft or nsft-rbf), "
            f"got controller {controller!r}"
        )
    e0 = np.asarray(v["q_r"], float) - q0
    gains = {k: v[f"{controller}.{k}"] for k in _MANIFOLD_KEYS}
    return np.asarray(manifold_offset(e0, **gains), float)


# The claims distribution of Fig. 2 (ours; docs/assumptions.md, "Claims distribution"):
# the paper's initial angles and set-point, each joint shifted by an independent uniform
# draw of these half-widths; velocities, model, disturbance and time grid unchanged.
SPREAD_Q0_HALF_WIDTH = 0.5  # rad, q(0) = paper's q(0) + U(-0.5, 0.5) per joint
SPREAD_QR_HALF_WIDTH = 0.1  # rad, q_r = paper's q_r + U(-0.1, 0.1) per joint


# The claims distribution of Figs. 3-5 (ours, same page): q(0) shifted per joint, and the
# external torque's magnitude scaled (direction, timing, model and time grid unchanged).
SPREAD_FIG3_5_Q0_HALF_WIDTH = 0.1  # rad, q(0) = paper's q(0) + U(-0.1, 0.1) per joint
SPREAD_FIG3_5_TAU_E_SCALE = (0.5, 1.5)  # tau_e = paper's tau_e x U(0.5, 1.5)


def _spread_fig3_5(v: Mapping[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    """Claims distribution around Sec. IV-B's setting: q(0) shifted uniformly by
    :data:`SPREAD_FIG3_5_Q0_HALF_WIDTH`, tau_e scaled by :data:`SPREAD_FIG3_5_TAU_E_SCALE`."""
    q0 = np.asarray(v["q0"], float) + rng.uniform(-1, 1, 2) * SPREAD_FIG3_5_Q0_HALF_WIDTH
    tau_e = np.asarray(v["tau_e"], float) * rng.uniform(*SPREAD_FIG3_5_TAU_E_SCALE)
    return {"q0": tuple(float(x) for x in q0), "tau_e": tuple(float(x) for x in tau_e)}


def _spread_fig2(v: Mapping[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    """Claims distribution around Sec. IV-A's setting: q(0) and q_r shifted uniformly
    (:data:`SPREAD_Q0_HALF_WIDTH`, :data:`SPREAD_QR_HALF_WIDTH`)."""
    q0 = np.asarray(v["q0"], float) + rng.uniform(-1, 1, 2) * SPREAD_Q0_HALF_WIDTH
    qr = np.asarray(v["q_r"], float) + rng.uniform(-1, 1, 2) * SPREAD_QR_HALF_WIDTH
    return {"q0": tuple(float(x) for x in q0), "q_r": tuple(float(x) for x in qr)}


def _build_fig2(v: Mapping[str, Any], controller: Any, name: str) -> Experiment:
    loop = ClosedLoop(
        plant=Arm2(params=_plant_params(v)),
        controller=controller,
        reference=ConstantJointReference(q=tuple(v["q_r"])),
        disturbance=ArmExogenousSignals(d=_disturbance(v["disturbance"]), tau_e=Pulse((0.0, 0.0))),
        actuator=Actuator(limit=float(v["torque_limit"])),
        error=joint_error,
    )
    return Experiment(loop, _x0(v, name), sim_config(v))


def _build_fig3_5(v: Mapping[str, Any], controller: Any, name: str) -> Experiment:
    arm = _plant_params(v)
    tau_e = Pulse(tuple(v["tau_e"]), float(v["tau_e_on"]), float(v["tau_e_off"]))
    reference = AdmittanceReference(
        desired=ArmExponentialReference(),
        arm=_model_params(v),
        D_A=tuple(v["D_A"]),
        C_A=tuple(v["C_A"]),
        G_A=tuple(v["G_A"]),
        start_at=v["admittance_start"],
        jacobian_at=v["admittance_jacobian"],
        force_sign=float(v["admittance_force_sign"]),
    )
    loop = ClosedLoop(
        plant=Arm2(params=arm),
        controller=controller,
        reference=reference,
        disturbance=ArmExogenousSignals(d=_disturbance(v["disturbance"]), tau_e=tau_e),
        actuator=Actuator(limit=float(v["torque_limit"])),
        error=joint_error,
    )
    events = (float(v["tau_e_on"]), float(v["tau_e_off"]))
    return Experiment(loop, _x0(v), sim_config(v, events))


# what the two studies share: paper, family, model context, metrics, Monte Carlo sampler
_scenario = functools.partial(
    Scenario,
    paper=PAPER,
    family=FAMILY,
    context=_context,
    metrics=_metrics,
    sample=_sample,
)
FIG2 = register_scenario(
    _scenario(
        id="arm-admittance/fig2",
        title="Comparison study: non-singular fixed-time SMC vs TSM (Sec. IV-A, Fig. 2)",
        params={
            **_common(t_final=5.0, output_dt=1e-3, disturbance="none"),
            "q0": Param((1.1, 1.5), "rad", "Sec. IV-A"),
            "qdot0": Param((0.0, 0.0), "rad/s", "Sec. IV-A"),
            "q_r": Param((0.6, 1.7), "rad", "Sec. IV-A", "constant desired joint angles"),
            "start_on_manifold": Param(
                False,
                "",
                "our choice (Theorem 1, stage 2 test)",
                "ignore qdot0 and start on the NSFT's S = 0 (eq. 20)",
                boolean(),
            ),
        },
        paper_controllers=("nsft", "tsm"),
        default_controller="nsft",
        build=_build_fig2,
        spread=_spread_fig2,
    )
)
FIG3_5 = register_scenario(
    _scenario(
        id="arm-admittance/fig3-5",
        title="Interaction study: admittance-modified reference, RBF model (Sec. IV-B, Figs. 3-5)",
        params={
            **_common(t_final=25.0, output_dt=5e-3, disturbance="paper"),
            "q0": Param((0.6, 1.8), "rad", "Sec. IV-B"),
            "qdot0": Param((0.0, 0.0), "rad/s", "Sec. IV-B"),
            "tau_e": Param((2.0, 0.0), "N m", "Sec. IV-B", "external torque"),
            "tau_e_on": Param(8.0, "s", "Sec. IV-B", "", nonnegative()),
            "tau_e_off": Param(16.0, "s", "Sec. IV-B", "", nonnegative()),
            "D_A": Param(
                (3.0, 3.0),
                "kg",
                "Sec. IV-B (diag)",
                "admittance mass",
                vector(2, gt=0, source="eq. 6"),
            ),
            "C_A": Param(
                (30.0, 30.0),
                "N s/m",
                "Sec. IV-B (diag)",
                "admittance damping",
                vector(2, gt=0, source="eq. 6"),
            ),
            "G_A": Param(
                (20.0, 20.0),
                "N/m",
                "Sec. IV-B (diag)",
                "admittance stiffness",
                vector(2, gt=0, source="eq. 6"),
            ),
            "admittance_start": Param(
                "measured", "", "our choice", "q_r(0) = q(0) or q_d(0)", choice(*START_AT)
            ),
            "admittance_jacobian": Param(
                "measured", "", "eq. 7 as printed", "J(q) or J(q_r)", choice(*JACOBIAN_AT)
            ),
            "admittance_force_sign": Param(
                -1.0,
                "",
                "eq. 6 as printed",
                "sign of F_e in eq. 6; +1 yields to the push",
                choice(-1.0, 1.0, source="eq. 6"),
            ),
        },
        paper_controllers=("nsft-rbf",),
        default_controller="nsft-rbf",
        build=_build_fig3_5,
        spread=_spread_fig3_5,
    )
)
