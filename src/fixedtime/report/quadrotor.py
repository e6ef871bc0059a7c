"""Reproduce the quadrotor paper (quadrotor-ftdob-nftbs): Figs. 3-12, Tables 1, 3, 4, claims.

Every table is written as CSV with columns ``metric, controller, ours, published, ratio``
(ratio = ours / published). Claims are stated in the paper's words and decided by our
numbers; where ours differ, the note says why (our references, disturbances, baseline
gains and differentiator/observer gains are gap-filling choices, none tuned to a published
number).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import xarray as xr  # noqa: E402

from fixedtime.report.document import INDEX_NAV, Document  # noqa: E402
from fixedtime.report.reproduce import Claim, Summary, claims_frame  # noqa: E402
from fixedtime.report.runs import Runs  # noqa: E402
from fixedtime.runner import RunResult  # noqa: E402
from fixedtime.scenarios.quadrotor import _model_params, position_settling  # noqa: E402

PAPER = "quadrotor-ftdob-nftbs"
CONTROLLERS = ("pid", "ftpd", "bs", "nftbs", "ftdob-nftbs")
LABEL = {"pid": "PID", "ftpd": "FTPD", "bs": "BC", "nftbs": "NFTBS", "ftdob-nftbs": "FTDOB-NFTBS"}

# Published numbers (checked against the paper text, Tables 1, 3, 4)
TABLE1_PUBLISHED = {
    "e_p1_avg [m^2]": [120.41e-5, 8.28e-5, 7.40e-5, 5.78e-5],
    "e_psi1_avg [deg^2]": [5.45e-3, 5.45e-3, 5.45e-3, 20.37e-3],
}
TABLE3_PUBLISHED = {
    "e_p2_avg [m^2]": [0.26415, 0.01019, 0.02145, 0.00011, 0.00006],
    "e_p3_avg [m^2]": [2.05642, 2.95152, 1.71243, 0.05364, 0.00049],
    "e_psi2_avg [deg^2]": [22.38140, 97.71323, 0.02686, 0.00534, 0.00534],
    "e_psi3_avg [deg^2]": [13.33856, 16.18935, 0.00130, 0.00564, 0.00582],
}
TABLE4_PUBLISHED = {
    "e_p2_avg [m^2]": [0.03800, 0.00531, 0.13152, 8.56048e-5, 7.51011e-6],
    "e_p3_avg [m^2]": [0.99980, 0.92244, 0.87783, 0.03901, 0.01470],
    "e_psi2_avg [deg^2]": [36.57489, 29.35372, 2.5053e-5, 5.20860e-11, 4.29421e-11],
    "e_psi3_avg [deg^2]": [711.16298, 586.32013, 0.00994, 4.05917e-6, 3.08465e-6],
}
_WHY = (
    "our references, Fig. 3 disturbance amplitudes, baseline gains and TD/observer gains are "
    "gap-filling choices (docs/assumptions.md); no number is tuned to match"
)


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _metric(res: RunResult, metric: str, window: str) -> np.ndarray:
    m = res.metrics
    sel = m[(m.metric == metric) & (m.window == window)]
    return sel.value.to_numpy(dtype=float)


def _table(rows: list[tuple[str, str, float, float]]) -> pd.DataFrame:
    df = pd.DataFrame(rows, columns=["metric", "controller", "ours", "published"])
    df["ratio"] = df.ours / df.published
    return df


def table1(res: RunResult, xi_cases) -> pd.DataFrame:
    ep = _metric(res, "e_p_avg", "5-10 s")
    eps = _metric(res, "e_psi_avg", "5-10 s")
    rows = []
    for k in range(4):
        name = f"NFTBS case {k + 1} (xi_eta1 = {xi_cases[k][0]:g})"
        rows.append(("e_p1_avg [m^2]", name, ep[k], TABLE1_PUBLISHED["e_p1_avg [m^2]"][k]))
    for k in range(4):
        name = f"NFTBS case {k + 1} (xi_eta1 = {xi_cases[k][0]:g})"
        rows.append(("e_psi1_avg [deg^2]", name, eps[k], TABLE1_PUBLISHED["e_psi1_avg [deg^2]"][k]))
    return _table(rows)


def table34(runs: dict[str, RunResult], published: dict[str, list[float]]) -> pd.DataFrame:
    keys = {
        "e_p2_avg [m^2]": ("e_p_avg", "5-10 s"),
        "e_p3_avg [m^2]": ("e_p_avg", "10-20 s"),
        "e_psi2_avg [deg^2]": ("e_psi_avg", "5-10 s"),
        "e_psi3_avg [deg^2]": ("e_psi_avg", "10-20 s"),
    }
    rows = []
    for name, (metric, window) in keys.items():
        for j, c in enumerate(CONTROLLERS):
            val = _metric(runs[c], metric, window)
            rows.append((name, LABEL[c], float(val[0]) if val.size else np.nan, published[name][j]))
    return _table(rows)


# ----------------------------------------------------------------------------- figures
def _time_panels(n: int, title: str, h: float = 1.9):
    fig, axes = plt.subplots(n, 1, figsize=(7.5, h * n + 0.6), sharex=True)
    axes = np.atleast_1d(axes)
    axes[0].set_title(title)
    axes[-1].set_xlabel("time [s]")
    return fig, axes


def figure_disturbance(ds: xr.Dataset, path: Path) -> Path:
    """Fig. 3: the disturbances of the translational subsystem (and ours on rotation)."""
    fig, axes = _time_panels(4, "Fig. 3: disturbances (ours: sinusoidal, constant, linear)")
    for j, c in enumerate("xyz"):
        axes[j].plot(ds.time, ds.d_eta.isel(d_eta_component=j), label=f"d_{c} [N]")
    for j, c in enumerate(("p", "q", "r")):
        axes[3].plot(ds.time, 1e3 * ds.d_rho.isel(d_rho_component=j), label=f"d_{c} [mN m]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    return _save(fig, path)


def figure_inputs(runs: dict[str, xr.Dataset], limits, path: Path, title: str, E=None) -> Path:
    """Figs. 4, 8, 11: applied thrust and torques with their bounds (E x bound after t_f)."""
    fig, axes = _time_panels(4, title)
    names = ("u_f [N]", "tau_1 [N m]", "tau_2 [N m]", "tau_3 [N m]")
    for i, (label, ds) in enumerate(runs.items()):
        ua = ds.u_applied
        for j in range(4):
            axes[j].plot(
                ds.time, ua.isel(u_applied_component=j), lw=0.8, color=f"C{i}", label=label
            )
    t = next(iter(runs.values())).time.values
    for j in range(4):
        bound = np.full_like(t, limits[j])
        if E is not None:
            bound = np.where(t >= E[1], E[0] * limits[j], limits[j])
        color = "r" if j == 0 else "g"
        axes[j].plot(t, bound, "--", color=color, lw=0.8)
        if j > 0:
            axes[j].plot(t, -bound, "--", color=color, lw=0.8)
        axes[j].set_ylabel(names[j])
        axes[j].grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper right")
    return _save(fig, path)


def figure_errors(runs: dict[str, xr.Dataset], path: Path, title: str) -> Path:
    """Figs. 5, 9, 12: tracking errors e_x, e_y, e_z (m) and e_psi (deg)."""
    fig, axes = _time_panels(4, title)
    for i, (label, ds) in enumerate(runs.items()):
        for j in range(4):
            y = ds.e.isel(e_component=j)
            y = np.degrees(y) if j == 3 else y
            axes[j].plot(ds.time, y, lw=0.9, color=f"C{i}", label=label)
    for j, name in enumerate(("e_x [m]", "e_y [m]", "e_z [m]", "e_psi [deg]")):
        axes[j].set_ylabel(name)
        axes[j].grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper right", ncol=3)
    return _save(fig, path)


def figure_fig6(ds: xr.Dataset, path: Path) -> Path:
    """Fig. 6: positions and the position-error norm from the four initial positions."""
    fig, axes = _time_panels(4, "Fig. 6: response from different initial positions (NFTBS)")
    for k in range(ds.sizes["trial"]):
        lab = str(ds.trial_label.values[k]) if "trial_label" in ds.coords else f"case {k + 1}"
        for j in range(3):
            axes[j].plot(ds.time, ds.position.isel(trial=k, position_component=j), label=lab)
        norm = np.sqrt((ds.e.isel(trial=k, e_component=slice(0, 3)) ** 2).sum("e_component"))
        axes[3].semilogy(ds.time, norm, label=lab)
    for j, name in enumerate(("x [m]", "y [m]", "z [m]", "|e_p| [m]")):
        axes[j].set_ylabel(name)
        axes[j].grid(alpha=0.3)
    axes[3].axvline(1.7, color="k", ls=":", lw=0.8)
    axes[0].legend(fontsize=7)
    return _save(fig, path)


def figure_observer(ds: xr.Dataset, d_true: np.ndarray, mass: float, path: Path, title: str):
    """Figs. 7, 10: FTDO output z_eta3 beside the true total disturbance Delta_eta and the
    extra disturbance d_eta/m."""
    fig, axes = _time_panels(3, title)
    for j, c in enumerate("xyz"):
        axes[j].plot(ds.time, d_true[:, j], "r", lw=1.2, label="true total Delta")
        axes[j].plot(ds.time, ds.d_hat_eta.isel(d_hat_eta_component=j), "b", lw=0.8, label="FTDO")
        axes[j].plot(ds.time, ds.d_eta.isel(d_eta_component=j) / mass, "C1", lw=0.8, label="d/m")
        axes[j].set_ylabel(f"Delta_{c} [m/s^2]")
        axes[j].grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper left")
    return _save(fig, path)


# ----------------------------------------------------------------------------- claims
def observer_tracking(ds: xr.Dataset, d_true: np.ndarray, t_fail: float) -> dict[str, float]:
    """Error of z_eta3 against the true Delta_eta after the failure."""
    t = ds.time.values
    err = ds.d_hat_eta.values - d_true
    after = t >= t_fail + 0.5
    before = (t >= 5.0) & (t < t_fail)
    jump = np.abs(d_true[after].mean(0) - d_true[before].mean(0))
    bad = np.nonzero((t >= t_fail) & (np.abs(err[:, 2]) > 0.5))[0]
    t_back = float(t[bad[-1] + 1] - t_fail) if bad.size and bad[-1] + 1 < t.size else 0.0
    return {
        "rms_after": float(np.sqrt(np.mean(np.sum(err[after] ** 2, axis=1)))),
        "median_after": float(np.median(np.linalg.norm(err[after], axis=1))),
        "jump_z": float(jump[2]),
        "t_back_z": t_back if not bad.size or bad[-1] + 1 < t.size else float("nan"),
    }


def _num(df: pd.DataFrame, metric: str, ctrl: str) -> float:
    return float(df[(df.metric == metric) & (df.controller == ctrl)].ours.iloc[0])


def tracking_claims(
    name: str, tab: pd.DataFrame, runs: dict[str, RunResult], fixed_point: bool
) -> list[Claim]:
    src = "Sec. 4.3 Case 2, Table 4" if fixed_point else "Sec. 4.3 Case 1, Table 3"
    p3 = {c: _num(tab, "e_p3_avg [m^2]", LABEL[c]) for c in CONTROLLERS}
    p2 = {c: _num(tab, "e_p2_avg [m^2]", LABEL[c]) for c in CONTROLLERS}
    best = min(p3, key=lambda c: p3[c] if np.isfinite(p3[c]) else np.inf)
    ratio = p3["ftdob-nftbs"] / p3["nftbs"]
    pub = TABLE4_PUBLISHED if fixed_point else TABLE3_PUBLISHED
    pub_ratio = pub["e_p3_avg [m^2]"][4] / pub["e_p3_avg [m^2]"][3]
    target, word = (0.5, "less than half") if fixed_point else (0.2, "nearly one tenth")
    z_after = {}
    for c in ("pid", "ftpd", "bs"):
        ds = runs[c].dataset
        z_after[c] = float(np.abs(ds.e.sel(time=slice(10.0, 20.0)).isel(e_component=2)).max())
    claims = [
        Claim(
            f"{name}: FTDOB-NFTBS has the smallest position error after the failure",
            src,
            f"smallest: {LABEL[best]}",
            "FTDOB-NFTBS",
            best == "ftdob-nftbs",
            note="e_p3_avg over 10-20 s: "
            + ", ".join(f"{LABEL[c]} {p3[c]:.3g}" for c in CONTROLLERS)
            + " m^2",
        ),
        Claim(
            f"{name}: FTDOB-NFTBS position error after the failure is {word} of NFTBS's",
            src,
            ratio,
            pub_ratio,
            bool(ratio < target),
            "x (FTDOB/NFTBS)",
            f"decided by ratio < {target:g}; published ratio of Table values {pub_ratio:.3g}",
        ),
        Claim(
            f"{name}: before the failure NFTBS and FTDOB-NFTBS beat PID, FTPD and BC",
            src,
            max(p2["nftbs"], p2["ftdob-nftbs"]) / min(p2[c] for c in ("pid", "ftpd", "bs")),
            "significantly smaller",
            bool(max(p2["nftbs"], p2["ftdob-nftbs"]) < min(p2[c] for c in ("pid", "ftpd", "bs"))),
            "x (worst NFTBS / best baseline)",
            "e_p2_avg over 5-10 s",
        ),
        Claim(
            f"{name}: after the failure PID, FTPD and BC err along z by ~1 m or more",
            src,
            min(z_after.values()),
            "around 1 m" if fixed_point else "exceeding 1 m",
            bool(min(z_after.values()) > (0.5 if fixed_point else 1.0)),
            "m (smallest max |e_z|)",
            "max |e_z| over 10-20 s: "
            + ", ".join(f"{LABEL[c]} {v:.3g} m" for c, v in z_after.items())
            + ("; decided by > 0.5 m ('around 1 m')" if fixed_point else "; decided by > 1 m"),
        ),
    ]
    return claims


def rate_row(tag: str, r: RunResult) -> dict[str, object]:
    """One row of the discretisation table: completion, Table 3 errors, attitude chatter."""
    ds = r.dataset
    w = ds.sel(time=slice(6.0, 9.0))
    p2, p3 = (_metric(r, "e_p_avg", win) for win in ("5-10 s", "10-20 s"))
    return {
        "configuration": tag,
        "exit": str(ds.exit_status.values),
        "stop time [s]": float(ds.stop_time.values),
        "e_p2_avg [m^2]": float(p2[0]) if p2.size else np.nan,
        "e_p3_avg [m^2]": float(p3[0]) if p3.size else np.nan,
        "std roll error 6-9 s [rad]": float(w.e_rho.isel(e_rho_component=0).std()),
        "std tau_1 6-9 s [N m]": float(w.u.isel(u_component=1).std()),
    }


_KHZ = {"control_dt": 1e-3, "dt": 1e-3}
_EXPLICIT = {"ftdob-nftbs.discretisation": "explicit"}
_R2_2000 = {"ftdob-nftbs.td_rho": (60.0, 2000.0, 1.0)}
RATE_CONFIGS = {  # FTDOB-NFTBS on quadrotor/table3, Table 2 gains throughout
    "200 Hz, explicit Euler": _EXPLICIT,
    "200 Hz, explicit Euler, td_rho r2 = 2000": {**_EXPLICIT, **_R2_2000},
    "200 Hz, implicit, td_rho r2 = 2000": _R2_2000,
    "1 kHz, implicit": _KHZ,
    "1 kHz, explicit Euler, td_rho r2 = 2000": {**_KHZ, **_EXPLICIT, **_R2_2000},
}


# ----------------------------------------------------------------------------- entry point
N_RUNS = 2 + 2 * len(CONTROLLERS) + len(RATE_CONFIGS)  # runs per reproduction


def reproduce(out_dir: Path, runs: Runs | None = None, claims_trials: int = 0) -> Summary:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = runs or Runs("quadrotor")
    rdir = out / "runs"
    t1 = runs.run("quadrotor/table1", "nftbs", {"case": "all"}, rdir / "table1")
    f6 = runs.run("quadrotor/fig6", "nftbs", {"case": "all"}, rdir / "fig6")
    t3 = {c: runs.run("quadrotor/table3", c, {}, rdir / "table3" / c) for c in CONTROLLERS}
    t4 = {c: runs.run("quadrotor/table4", c, {}, rdir / "table4" / c) for c in CONTROLLERS}
    v3 = t3["ftdob-nftbs"].values
    model = _model_params(v3)
    limits = model.input_limit
    E = (float(v3["failure_E"]), float(v3["failure_time"]))

    runs.stage("writing", "figures and tables")
    tab1 = table1(t1, t1.values["xi_eta1_cases"])
    tab3 = table34(t3, TABLE3_PUBLISHED)
    tab4 = table34(t4, TABLE4_PUBLISHED)
    tab1.to_csv(out / "table1.csv", index=False)
    tab3.to_csv(out / "table3.csv", index=False)
    tab4.to_csv(out / "table4.csv", index=False)

    cases1 = {f"case {k + 1}": t1.dataset.isel(trial=k) for k in range(4)}
    d3 = {LABEL[c]: r.dataset for c, r in t3.items()}
    d4 = {LABEL[c]: r.dataset for c, r in t4.items()}
    dt3 = t3["ftdob-nftbs"].dataset.d_true_eta.values  # the scenarios' derive hook
    dt4 = t4["ftdob-nftbs"].dataset.d_true_eta.values
    figures = {
        "fig3.png": figure_disturbance(t3["ftdob-nftbs"].dataset, out / "fig3.png"),
        "fig4.png": figure_inputs(cases1, limits, out / "fig4.png", "Fig. 4: inputs, Table 1"),
        "fig5.png": figure_errors(cases1, out / "fig5.png", "Fig. 5: errors, Table 1 cases"),
        "fig6.png": figure_fig6(f6.dataset, out / "fig6.png"),
        "fig7.png": figure_observer(
            t3["ftdob-nftbs"].dataset, dt3, model.m, out / "fig7.png", "Fig. 7: FTDO, Case 1"
        ),
        "fig8.png": figure_inputs(
            {"FTDOB-NFTBS": d3["FTDOB-NFTBS"]}, limits, out / "fig8.png", "Fig. 8: inputs", E
        ),
        "fig9.png": figure_errors(d3, out / "fig9.png", "Fig. 9: errors, continuous tracking"),
        "fig10.png": figure_observer(
            t4["ftdob-nftbs"].dataset, dt4, model.m, out / "fig10.png", "Fig. 10: FTDO, Case 2"
        ),
        "fig11.png": figure_inputs(
            {"FTDOB-NFTBS": d4["FTDOB-NFTBS"]}, limits, out / "fig11.png", "Fig. 11: inputs", E
        ),
        "fig12.png": figure_errors(d4, out / "fig12.png", "Fig. 12: errors, fixed-point"),
    }

    # Table 1 claims
    ep = tab1[tab1.metric == "e_p1_avg [m^2]"].ours.to_numpy()
    eps = tab1[tab1.metric == "e_psi1_avg [deg^2]"].ours.to_numpy()
    claims = [
        Claim(
            "Increasing xi_eta1 reduces the position error (cases 1 to 4)",
            "Sec. 4.1, Table 1",
            ", ".join(f"{x:.3g}" for x in ep),
            "120.41, 8.28, 7.40, 5.78 x1e-5 m^2",
            bool(np.all(np.diff(ep) < 0)),
            "m^2",
            f"ours/published case 1-4: {', '.join(f'{r:.3g}' for r in tab1.ratio[:4])}; " + _WHY,
        ),
        Claim(
            "Too large xi_eta1 (case 4) substantially increases the yaw error",
            "Sec. 4.1, Table 1",
            float(eps[3] / eps[:3].max()),
            20.37 / 5.45,
            bool(eps[3] > 1.5 * eps[:3].max()),
            "x (case 4 / max of cases 1-3)",
            "decided by > 1.5; our yaw loop sees no input oscillation from xi_eta1 (Fig. 4): "
            "the paper's Fig. 4d oscillation is not reproduced",
        ),
    ]
    # Fig. 6
    st2 = np.asarray(position_settling(f6.dataset, 0.02, True).values, float)
    st1 = np.asarray(position_settling(f6.dataset, 0.01, False).values, float)
    claims.append(
        Claim(
            "Every initial position settles in fixed time, T about 1.7 s",
            "Sec. 4.2, Fig. 6",
            float(np.max(st2)),
            1.7,
            bool(np.max(st2) <= 1.7),
            "s (slowest case, 2 % band)",
            "settling of |e_p| into 2 % of |e_p(0)|, cases c = -2, -1, 2, 3: "
            + ", ".join(f"{x:.2f}" for x in st2)
            + " s; into 1 cm: "
            + ", ".join(f"{x:.2f}" for x in st1)
            + " s. The paper states no band; the larger |c|, the longer (saturation and the "
            "eq. 2 realisability projection act in the large-error phase)",
        )
    )
    claims += tracking_claims("Table 3", tab3, t3, fixed_point=False)
    claims += tracking_claims("Table 4", tab4, t4, fixed_point=True)
    for name, ds, dt, fig in (
        ("Case 1", t3["ftdob-nftbs"].dataset, dt3, "Fig. 7"),
        ("Case 2", t4["ftdob-nftbs"].dataset, dt4, "Fig. 10"),
    ):
        ob = observer_tracking(ds, dt, E[1])
        claims.append(
            Claim(
                f"{name}: the FTDO quickly tracks the total disturbance incl. the failure",
                f"Sec. 4.3, {fig}",
                ob["rms_after"],
                "quickly and effectively",
                bool(ob["rms_after"] < 0.2 * max(ob["jump_z"], 1e-9)),
                "m/s^2 (RMS of z_eta3 - Delta_eta, t >= 10.5 s)",
                f"failure step of Delta_z {ob['jump_z']:.3g} m/s^2; |error_z| < 0.5 m/s^2 "
                f"for good {ob['t_back_z']:.3f} s after the failure; decided by RMS < 20 % "
                "of the step. Case 2 includes the reference steps at 13 and 16.5 s, where "
                f"Delta spikes with the attitude lag (median |error| {ob['median_after']:.3g})",
            )
        )
    # invariant: applied thrust within E x bound after the failure
    ua = t3["ftdob-nftbs"].dataset.u_applied.sel(time=slice(E[1], None))
    peak = float(np.abs(ua.isel(u_applied_component=0)).max())
    claims.append(
        Claim(
            "After the failure the applied thrust stays within E x 30 N",
            "Sec. 4.3, Fig. 8",
            peak,
            E[0] * limits[0],
            bool(peak <= E[0] * limits[0] + 1e-9),
            "N",
        )
    )
    # the paper's 200 Hz, and what the discretisation does there
    rows = [rate_row("200 Hz, implicit (default)", t3["ftdob-nftbs"])]
    for tag, over in RATE_CONFIGS.items():
        slug = tag.replace(" ", "").replace(",", "-").replace("=", "")
        rows.append(rate_row(tag, runs.run("quadrotor/table3", "ftdob-nftbs", over, rdir / slug)))
    rates = pd.DataFrame(rows)
    rates.to_csv(out / "rate_200Hz.csv", index=False)
    quiet = rows[0]["std tau_1 6-9 s [N m]"]
    claims.append(
        Claim(
            "The closed loop runs at the paper's 200 Hz with Table 2 gains",
            "Sec. 4",
            quiet,
            "runs (no chattering is reported)",
            bool(rows[0]["exit"] == "completed" and quiet < 0.05),
            "N m (std of tau_1, 6-9 s, table3 FTDOB-NFTBS)",
            "decided by completion and std < 0.05 N m; with our implicit Euler steps of the "
            "TDs/FTDOs; forward Euler: "
            + ", ".join(
                f"{r['configuration']}: {r['exit']} at {r['stop time [s]']:.2f} s"
                for r in rows[1:3]
            ),
        )
    )
    claims_frame(claims).to_csv(out / "claims.csv", index=False)

    runs.stage("reporting", "report.md, report.html")
    doc = Document(
        "Reproduction: FTDOB-NFTBS for quadrotors with saturation and failure", nav=INDEX_NAV
    )
    doc.text(
        f"Paper: {PAPER}. Scenarios quadrotor/table1, quadrotor/fig6, quadrotor/table3, "
        "quadrotor/table4; controllers PID, FTPD, BC (bs), NFTBS, FTDOB-NFTBS. Sampled-data "
        "loop at the paper's 200 Hz: plant RK4 at 5 ms, controller, observers and "
        "differentiators once per 5 ms, the observers and differentiators by an implicit "
        "(backward) Euler step (forward Euler diverges there, see the last section). "
        + _WHY[0].upper()
        + _WHY[1:]
        + "."
    )
    doc.heading("Claims")
    doc.table(claims_frame(claims))
    doc.heading("Table 1: effect of xi_eta1 (NFTBS without observer)")
    doc.table(tab1)
    doc.text(
        "Our errors are orders below the published ones: the Fig. 3 disturbance "
        "amplitudes are ours (the paper prints none)."
    )
    for f, cap in (("fig3.png", "Fig. 3"), ("fig4.png", "Fig. 4"), ("fig5.png", "Fig. 5")):
        doc.image(f, cap)
    doc.heading("Fig. 6: fixed-time convergence from four initial positions")
    doc.image("fig6.png", "Fig. 6 (dotted: 1.7 s)")
    doc.heading("Table 3: continuous trajectory tracking, 50 % failure at 10 s")
    doc.table(tab3)
    for f in ("fig7.png", "fig8.png", "fig9.png"):
        doc.image(f, f.split(".")[0])
    doc.heading("Table 4: fixed-point tracking, 50 % failure at 10 s")
    doc.table(tab4)
    doc.text(
        "Set points (ours, keys step_times/step_positions/step_yaws): steps at 0, 2.5, 13 "
        "and 16.5 s with the one yaw step at 2.5 s, so the 5-10 s window holds none (the "
        "paper's e_p2 of 1e-5 m^2 for NFTBS implies none in its window) and two position "
        "steps of 2.2 m follow the 10 s failure. Both NFTBS variants share those step "
        "transients, which is why FTDOB-NFTBS's e_p3 is not under half of NFTBS's here."
    )
    for f in ("fig10.png", "fig11.png", "fig12.png"):
        doc.image(f, f.split(".")[0])
    doc.heading("The paper's 200 Hz and the discretisation")
    doc.text(
        "FTDOB-NFTBS on quadrotor/table3, Table 2 gains unchanged. Forward Euler of the "
        "sign-based TDs and FTDOs (the literal reading of Sec. 4) stops the trial within "
        "0.1 s at 200 Hz (roll reaches pi/2, or the state goes non-finite). With the "
        "implicit Euler step and td_rho r2 = 1e6 (both ours) the loop is quiet; with "
        "r2 = 2000 it falls into a roll/pitch limit cycle. The 1 kHz rows show how much "
        "the rate itself matters."
    )
    doc.table(rates)
    assert all(p.exists() for p in figures.values())
    doc.write(out)
    return Summary(PAPER, claims, out)
