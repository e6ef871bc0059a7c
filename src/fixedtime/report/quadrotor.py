"""Reproduce the quadrotor paper (quadrotor-ftdob-nftbs): Figs. 3-12, Tables 1, 3, 4, claims.

The paper's reproduction as data (:data:`PAPER`): its runs, its checks
(:mod:`fixedtime.report.quadrotor_claims`), Figs. 3-12, its tables and its prose
(``templates/quadrotor.md.j2``). Tables 1, 3, 4 are written as CSV with columns ``metric,
controller, ours, published, ratio`` (ratio = ours / published); our references,
disturbances, baseline and differentiator/observer gains are gap-filling choices, none
tuned to a published number.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from fixedtime.analysis.quadrotor import input_chattering  # noqa: E402
from fixedtime.report import quadrotor_claims as claims  # noqa: E402
from fixedtime.report.claims import Run  # noqa: E402
from fixedtime.report.paper import Paper, PaperRun, Reproduction, Table  # noqa: E402
from fixedtime.report.registry import register_paper  # noqa: E402
from fixedtime.scenarios.quadrotor import BS_MATCHED, model_params  # noqa: E402

LABEL = claims.LABEL
_KHZ = {"control_dt": 1e-3, "dt": 1e-3}
_EXPLICIT = {"ftdob-nftbs.discretisation": "explicit"}
_R2_2000 = {"ftdob-nftbs.td_rho": (60.0, 2000.0, 1.0)}
RATE_CONFIGS = {  # FTDOB-NFTBS on quadrotor/table3, Table 2 gains throughout
    claims.FORWARD_EULER[0]: _EXPLICIT,
    claims.FORWARD_EULER[1]: {**_EXPLICIT, **_R2_2000},
    claims.FILTERING_TD: _R2_2000,
    "1 kHz, implicit": _KHZ,
    "1 kHz, explicit Euler, td_rho r2 = 2000": {**_KHZ, **_EXPLICIT, **_R2_2000},
}
DEFAULT_RATE = "200 Hz, implicit (default)"  # the run claims.RATE_RUN


def _slug(label: str) -> str:
    return label.replace(" ", "").replace(",", "-").replace("=", "")


def _run(scenario: str, controller: str, directory: str, **kw: Any) -> PaperRun:
    return PaperRun(
        scenario=f"quadrotor/{scenario}", controller=controller, directory=directory, **kw
    )


# every run the report reads, by name; the Sec. 4.3 runs are re-run over the claims
# distribution
RUNS: dict[str, PaperRun] = {
    "table1": _run("table1", "nftbs", "table1", overrides={"case": "all"}),
    "fig6": _run("fig6", "nftbs", "fig6", overrides={"case": "all"}),
    **{
        f"fig6/{c}": _run("fig6", c, f"fig6-baselines/{c}", overrides={"case": "all"})
        for c in claims.FIG6_BASELINES
    },
    **{f"t3/{c}": _run("table3", c, f"table3/{c}", spread=True) for c in claims.ALL_CONTROLLERS},
    **{f"t4/{c}": _run("table4", c, f"table4/{c}", spread=True) for c in claims.ALL_CONTROLLERS},
    **{k: _run("table3", "ftdob-nftbs", _slug(k), overrides=o) for k, o in RATE_CONFIGS.items()},
}


def input_limits(values: Mapping[str, Any]) -> tuple[float, ...]:
    """[u_f max, tau max] (N, N m): the saturation bounds of eq. 2 of the run's vehicle."""
    return model_params(values).input_limit


# ----------------------------------------------------------------------------- tables
def _metric(run: Run, metric: str, window: str) -> np.ndarray:
    m = run.metrics  # type: ignore[attr-defined]  # a RunResult's scenario metrics
    return m[(m.metric == metric) & (m.window == window)].value.to_numpy(dtype=float)


def _published(rows: list[tuple[str, str, float, float]]) -> pd.DataFrame:
    df = pd.DataFrame(rows, columns=["metric", "controller", "ours", "published"])
    df["ratio"] = df.ours / df.published
    return df


def table1(r: Reproduction) -> pd.DataFrame:
    """Table 1: eq. 30-31 errors over 5-10 s of the four xi_eta1 cases."""
    run, xi = r.runs["table1"], r.values["table1"]["xi_eta1_cases"]
    rows = []
    for name, metric in (("e_p1_avg [m^2]", "e_p_avg"), ("e_psi1_avg [deg^2]", "e_psi_avg")):
        ours = _metric(run, metric, "5-10 s")
        for k in range(4):
            case = f"NFTBS case {k + 1} (xi_eta1 = {xi[k][0]:g})"
            rows.append((name, case, ours[k], claims.TABLE1_PUBLISHED[name][k]))
    return _published(rows)


def table34(r: Reproduction, tag: str, published: Mapping[str, list[float]]) -> pd.DataFrame:
    """Tables 3, 4: eq. 30-31 errors before (5-10 s) and after (10-20 s) the failure."""
    keys = {
        "e_p2_avg [m^2]": ("e_p_avg", "5-10 s"),
        "e_p3_avg [m^2]": ("e_p_avg", "10-20 s"),
        "e_psi2_avg [deg^2]": ("e_psi_avg", "5-10 s"),
        "e_psi3_avg [deg^2]": ("e_psi_avg", "10-20 s"),
    }
    rows = []
    for name, (metric, window) in keys.items():
        for j, c in enumerate(claims.CONTROLLERS):
            val = _metric(r.runs[f"{tag}/{c}"], metric, window)
            rows.append((name, LABEL[c], float(val[0]) if val.size else np.nan, published[name][j]))
    return _published(rows)


def comparison_table(r: Reproduction, tag: str) -> pd.DataFrame:
    """Errors (eq. 30-31) of every controller of one table, and the chattering of its
    commanded inputs over 5 s to the end."""
    rows = []
    for c in claims.ALL_CONTROLLERS:
        x = r.runs[f"{tag}/{c}"]
        tf, te = claims.failure(x), float(x.dataset.time.values[-1])
        u = x.dataset["u"].sel(time=slice(5.0, None))
        rows.append(
            {
                "controller": LABEL[c],
                "gains": "matched" if c.endswith("matched") else "paper-style",
                "e_p2_avg [m^2]": claims.ms_p(x, 5.0, tf),
                "e_p3_avg [m^2]": claims.ms_p(x, tf, te),
                "e_psi2_avg [deg^2]": claims.ms_psi(x, 5.0, tf),
                "e_psi3_avg [deg^2]": claims.ms_psi(x, tf, te),
                **input_chattering(u.values, u.time.values, input_limits(x.values)),
            }
        )
    return pd.DataFrame(rows)


def fairness_table(r: Reproduction) -> pd.DataFrame:
    """The Sec. 4.3 fairness test: 2 % settling of the four Fig. 6 cases, per controller."""
    rows = []
    for c in ("nftbs", *claims.FIG6_BASELINES):
        st = claims.fig6_settling(r.runs["fig6" if c == "nftbs" else f"fig6/{c}"], 0.02, True)
        rows.append({"controller": LABEL[c], **{f"case {k + 1} [s]": v for k, v in enumerate(st)}})
    return pd.DataFrame(rows)


def rate_row(label: str, run: Run) -> dict[str, object]:
    """One row of the discretisation table: completion, Table 3 errors, attitude chatter."""
    ds = run.dataset
    p2, p3 = (_metric(run, "e_p_avg", win) for win in ("5-10 s", "10-20 s"))
    return {
        "configuration": label,
        "exit": str(ds.exit_status.values),
        "stop time [s]": float(ds.stop_time.values),
        "e_p2_avg [m^2]": float(p2[0]) if p2.size else np.nan,
        "e_p3_avg [m^2]": float(p3[0]) if p3.size else np.nan,
        "std roll error 6-9 s [rad]": float(
            ds.sel(time=slice(6.0, 9.0)).e_rho.isel(e_rho_component=0).std()
        ),
        "std tau_1 6-9 s [N m]": claims.tau1_std(run),
    }


def rate_table(r: Reproduction) -> pd.DataFrame:
    """FTDOB-NFTBS on quadrotor/table3 at 200 Hz and 1 kHz, explicit and implicit Euler."""
    rows = [rate_row(DEFAULT_RATE, r.runs[claims.RATE_RUN])]
    return pd.DataFrame(rows + [rate_row(k, r.runs[k]) for k in RATE_CONFIGS])


# ----------------------------------------------------------------------------- figures
def _time_panels(n: int, title: str, h: float = 1.9) -> tuple[plt.Figure, Any]:
    fig, axes = plt.subplots(n, 1, figsize=(7.5, h * n + 0.6), sharex=True)
    axes = np.atleast_1d(axes)
    axes[0].set_title(title)
    axes[-1].set_xlabel("time [s]")
    return fig, axes


def _finish(fig: plt.Figure, axes: Any, names: Sequence[str], **legend: Any) -> plt.Figure:
    for ax, name in zip(axes, names, strict=False):
        ax.set_ylabel(name)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, **legend)
    return fig


def figure_disturbance(r: Reproduction) -> plt.Figure:
    """Fig. 3: the disturbances of the translational subsystem (and ours on rotation)."""
    ds = r.runs[claims.RATE_RUN].dataset
    fig, axes = _time_panels(4, "Fig. 3: disturbances (ours: sinusoidal, constant, linear)")
    for j, c in enumerate("xyz"):
        axes[j].plot(ds.time, ds.d_eta.isel(d_eta_component=j), label=f"d_{c} [N]")
    for j, c in enumerate(("p", "q", "r")):
        axes[3].plot(ds.time, 1e3 * ds.d_rho.isel(d_rho_component=j), label=f"d_{c} [mN m]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    return fig


def figure_inputs(runs: Mapping[str, Any], values: Mapping[str, Any], title: str, failure: bool):
    """Figs. 4, 8, 11: applied thrust and torques with their bounds (E x bound after the
    failure when ``failure``)."""
    fig, axes = _time_panels(4, title)
    for i, (label, ds) in enumerate(runs.items()):
        for j in range(4):
            u = ds.u_applied.isel(u_applied_component=j)
            axes[j].plot(ds.time, u, lw=0.8, color=f"C{i}", label=label)
    t = next(iter(runs.values())).time.values
    for j, limit in enumerate(input_limits(values)):
        bound = np.full_like(t, limit)
        if failure:
            e, tf = float(values["failure_E"]), float(values["failure_time"])
            bound = np.where(t >= tf, e * limit, limit)
        color = "r" if j == 0 else "g"
        axes[j].plot(t, bound, "--", color=color, lw=0.8)
        if j > 0:
            axes[j].plot(t, -bound, "--", color=color, lw=0.8)
    names = ("u_f [N]", "tau_1 [N m]", "tau_2 [N m]", "tau_3 [N m]")
    return _finish(fig, axes, names, loc="upper right")


def figure_errors(runs: Mapping[str, Any], title: str) -> plt.Figure:
    """Figs. 5, 9, 12: tracking errors e_x, e_y, e_z (m) and e_psi (deg)."""
    fig, axes = _time_panels(4, title)
    for i, (label, ds) in enumerate(runs.items()):
        for j in range(4):
            y = ds.e.isel(e_component=j)
            axes[j].plot(
                ds.time, np.degrees(y) if j == 3 else y, lw=0.9, color=f"C{i}", label=label
            )
    names = ("e_x [m]", "e_y [m]", "e_z [m]", "e_psi [deg]")
    return _finish(fig, axes, names, loc="upper right", ncol=3)


def figure_fig6(r: Reproduction) -> plt.Figure:
    """Fig. 6: positions and the position-error norm from the four initial positions."""
    ds = r.runs["fig6"].dataset
    fig, axes = _time_panels(4, "Fig. 6: response from different initial positions (NFTBS)")
    for k in range(ds.sizes["trial"]):
        lab = str(ds.trial_label.values[k]) if "trial_label" in ds.coords else f"case {k + 1}"
        for j in range(3):
            axes[j].plot(ds.time, ds.position.isel(trial=k, position_component=j), label=lab)
        norm = np.sqrt((ds.e.isel(trial=k, e_component=slice(0, 3)) ** 2).sum("e_component"))
        axes[3].semilogy(ds.time, norm, label=lab)
    axes[3].axvline(1.7, color="k", ls=":", lw=0.8)
    return _finish(fig, axes, ("x [m]", "y [m]", "z [m]", "|e_p| [m]"))


def figure_observer(r: Reproduction, name: str, title: str) -> plt.Figure:
    """Figs. 7, 10: FTDO output z_eta3 beside the true total disturbance Delta_eta and the
    extra disturbance d_eta / m."""
    ds, mass = r.runs[name].dataset, model_params(r.values[name]).m
    fig, axes = _time_panels(3, title)
    for j, c in enumerate("xyz"):
        axes[j].plot(ds.time, ds.d_true_eta.values[:, j], "r", lw=1.2, label="true total Delta")
        axes[j].plot(ds.time, ds.d_hat_eta.isel(d_hat_eta_component=j), "b", lw=0.8, label="FTDO")
        axes[j].plot(ds.time, ds.d_eta.isel(d_eta_component=j) / mass, "C1", lw=0.8, label="d/m")
        axes[j].set_ylabel(f"Delta_{c} [m/s^2]")
    return _finish(fig, axes, (), loc="upper left")


def _cases(r: Reproduction) -> dict[str, Any]:
    return {f"case {k + 1}": r.runs["table1"].dataset.isel(trial=k) for k in range(4)}


def _by_label(r: Reproduction, tag: str, cs: Sequence[str] = claims.CONTROLLERS) -> dict[str, Any]:
    return {LABEL[c]: r.runs[f"{tag}/{c}"].dataset for c in cs}


FIGURES = {
    "fig3.png": figure_disturbance,
    "fig4.png": lambda r: figure_inputs(
        _cases(r), r.values["table1"], "Fig. 4: inputs, Table 1", False
    ),
    "fig5.png": lambda r: figure_errors(_cases(r), "Fig. 5: errors, Table 1 cases"),
    "fig6.png": figure_fig6,
    "fig7.png": lambda r: figure_observer(r, "t3/ftdob-nftbs", "Fig. 7: FTDO, Case 1"),
    "fig8.png": lambda r: figure_inputs(
        _by_label(r, "t3", ("ftdob-nftbs",)), r.values["t3/ftdob-nftbs"], "Fig. 8: inputs", True
    ),
    "fig9.png": lambda r: figure_errors(_by_label(r, "t3"), "Fig. 9: errors, continuous tracking"),
    "fig10.png": lambda r: figure_observer(r, "t4/ftdob-nftbs", "Fig. 10: FTDO, Case 2"),
    "fig11.png": lambda r: figure_inputs(
        _by_label(r, "t4", ("ftdob-nftbs",)), r.values["t4/ftdob-nftbs"], "Fig. 11: inputs", True
    ),
    "fig12.png": lambda r: figure_errors(_by_label(r, "t4"), "Fig. 12: errors, fixed-point"),
}


# ----------------------------------------------------------------------------- prose numbers
def _and(items: Sequence[str]) -> str:
    """``a, b and c``."""
    return " and ".join([", ".join(items[:-1]), items[-1]]) if len(items) > 1 else "".join(items)


def derive(r: Reproduction) -> dict[str, Any]:
    """The numbers the prose cites and chooses its sentences by."""
    v = r.values[claims.RATE_RUN]
    ds = r.runs[claims.RATE_RUN].dataset
    tf = float(v["failure_time"])
    t1 = table1(r)
    fwd = [r.runs[k].dataset for k in claims.FORWARD_EULER]
    matched = [c for c in claims.ALL_CONTROLLERS if c.endswith("matched")]
    t4 = comparison_table(r, "t4").set_index("controller")
    pub = claims.TABLE4_PUBLISHED
    return {
        "cmd_peak": float(np.abs(ds.thrust_cmd.sel(time=slice(tf, None))).max()),
        "thrust_limit": input_limits(v)[0],
        "matched_gains": {k: BS_MATCHED[k][0] for k in ("c1", "c2", "c1_r", "c2_r")},
        "table1_ratio": float(t1[t1.metric == "e_p1_avg [m^2]"].ratio.max()),
        "steps": _and([f"{float(s):g}" for s in r.values["t4/ftdob-nftbs"]["step_times"]]),
        "forward_exits": [str(d.exit_status.values) for d in fwd],
        "forward_stops": all(str(d.exit_status.values) != "completed" for d in fwd),
        "forward_stop_s": max(float(d.stop_time.values) for d in fwd),
        "filtering_td_std": claims.tau1_std(r.runs[claims.FILTERING_TD]),
        "chatter_std": claims.READ.chatter_std,
        "matched_saturate": bool(
            (t4.loc[[LABEL[c] for c in matched], "u_f at limit [%]"] > 0).all()
        ),
        "table4_nftbs_yaw_growth": pub["e_psi3_avg [deg^2]"][3] / pub["e_psi2_avg [deg^2]"][3],
    }


TABLES = {  # key (and CSV name) -> table
    "table1": table1,
    "table3": lambda r: table34(r, "t3", claims.TABLE3_PUBLISHED),
    "table4": lambda r: table34(r, "t4", claims.TABLE4_PUBLISHED),
    "table3_compare": lambda r: comparison_table(r, "t3"),
    "table4_compare": lambda r: comparison_table(r, "t4"),
    "fig6_fairness": fairness_table,
}
PAPER = register_paper(
    Paper(
        key="quadrotor",
        paper="quadrotor-ftdob-nftbs",
        title="Reproduction: FTDOB-NFTBS for quadrotors with saturation and failure",
        runs=RUNS,
        checks=claims.all_checks,
        template="quadrotor.md.j2",
        figures=FIGURES,
        tables=[
            *(Table(key=k, build=f, csv=f"{k}.csv") for k, f in TABLES.items()),
            Table(key="rates", build=rate_table, csv="rate_200Hz.csv"),
        ],
        derive=derive,
        cold_wall_s=254.0,
    )
)
