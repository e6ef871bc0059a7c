"""Reproduce the space manipulator paper (space-manipulator-dobftsmc): Figs. 4-14, Tables 4-6.

The paper's reproduction as data (:data:`PAPER`): its runs, its checks
(:mod:`fixedtime.report.space_claims`), Figs. 4-14, Tables 4-6 beside the published values
with the ratio, and its prose (``templates/space-manipulator.md.j2``). The initial states
and desired trajectories of the paper's Ref. [43] are not given, so ours differ
(docs/assumptions.md (space_scenarios)); no number is tuned to match.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import matplotlib

matplotlib.use("Agg")
import jax  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import xarray as xr  # noqa: E402

from fixedtime.analysis.metrics import (  # noqa: E402
    fraction_at_limit,
    settling_time,
    sign_changes_per_second,
    total_variation,
)
from fixedtime.analysis.space_manipulator import observer_times, reaching_regimes  # noqa: E402
from fixedtime.observers.predefined_time_observer import StandaloneObserver  # noqa: E402
from fixedtime.report import space_claims as C  # noqa: E402
from fixedtime.report.paper import Paper, PaperRun, Reproduction, Table  # noqa: E402
from fixedtime.report.registry import register_paper  # noqa: E402
from fixedtime.scenarios import space_manipulator as sc  # noqa: E402

MC_TRIALS = 30  # Sec. 4.3
# DOBFTSMC variants of Sec. 4.2 beside the paper's (Fig. 7: where the kick at ||s|| = 1
# comes from): G' analytic, and the observer's y_d' exact (both Remark 4's alternatives)
VARIANTS = {
    "G' analytic": {"dobftsmc.gdot_source": "analytic"},
    "y_d' exact": {"dobftsmc.ydot_source": "exact"},
}
PAPER_VARIANT = "paper (URED y_d', URED G')"
_SM, _OBS = "space-manipulator", "predefined-time-observer"


def _variant(label: str) -> PaperRun:
    slug = label.replace("'", "").replace(" ", "-")
    return PaperRun(scenario=f"{_SM}/tables4-6", controller="dobftsmc",
                    directory=f"tables4-6/dobftsmc-{slug}", overrides=VARIANTS[label])  # fmt: skip


# every run the report reads, by name; the Tables 4-6 runs are re-run over the claims
# distribution
RUNS: dict[str, PaperRun] = {
    "fig4": PaperRun(scenario=f"{_SM}/fig4", controller=_OBS, directory="fig4"),
    "fig5": PaperRun(scenario=f"{_SM}/fig5", controller=_OBS, directory="fig5"),
    **{
        C.arm(c): PaperRun(
            scenario=f"{_SM}/tables4-6", controller=c, directory=C.arm(c), spread=True
        )
        for c in C.CONTROLLERS
    },
    **{f"{C.DOB} {label}": _variant(label) for label in VARIANTS},
    "montecarlo": PaperRun(
        scenario=f"{_SM}/montecarlo",
        controller="dobftsmc",
        directory="montecarlo",
        trials=MC_TRIALS,
        options={"seed": 0, "chunk": MC_TRIALS, "batch": 15, "scheduler": "synchronous"},
    ),
}


def _j(da: xr.DataArray, j: int) -> xr.DataArray:
    """Component j (0-based) of a logged vector signal."""
    return da.isel({f"{da.name}_component": j})


def reference_rates(values: Mapping[str, Any], t: np.ndarray) -> np.ndarray:
    """q_d'(t) of the scenario's reference on the log grid (analytic)."""
    ref = sc.reference(values)
    return np.asarray(jax.vmap(lambda s: ref.trajectory(s).qdot)(np.asarray(t)))


def e2_of(ds: xr.Dataset, values: Mapping[str, Any]) -> np.ndarray:
    """e2 = q' - q_d' (time, 7) (or (trial, time, 7))."""
    return np.asarray(ds.qdot.values) - reference_rates(values, ds.time.values)


# ----------------------------------------------------------------------------- figures
def figure_observer(r: Reproduction, name: str, title: str) -> plt.Figure:
    """Figs. 4-5: the observer's output in every trial against x_d, T_d dotted."""
    ds, v = r.runs[name].dataset, r.values[name]
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for k, label in enumerate(ds.trial_label.values):
        ax.plot(ds.time, ds.x_hat.isel(trial=k), lw=1, label=str(label))
    ax.plot(ds.time, ds.x_true.isel(trial=0), "k--", lw=1.2, label="x_d (reference signal)")
    for td in sorted(set(_T_ds(v))):
        ax.axvline(td, color="0.5", ls=":", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("observer output x_hat_d")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title(title.format(T_d=_T_ds(v)[0]))
    return fig


def _T_ds(values: Mapping[str, Any]) -> list[float]:
    """The predefined times of an observer run (Fig. 5: one per trial; Fig. 4: one)."""
    if "T_ds" in values:
        return [float(x) for x in values["T_ds"]]
    return [float(values[f"{_OBS}.T_d"])]


def figure_settling_vs_Td(r: Reproduction) -> plt.Figure:
    """Measured settling time against T_d with the line T = T_d (Figs. 4-5)."""
    band = C.OBS_BANDS[0]
    tds, T_d4 = np.asarray(_T_ds(r.values["fig5"])), _T_ds(r.values["fig4"])[0]
    st4 = C.observer_settling(r.runs["fig4"].dataset, band)
    fig, ax = plt.subplots(figsize=(5.2, 4.2))
    top = max(tds) * 1.05
    ax.plot([0, top], [0, top], "k-", lw=1, label="T = T_d (predefined bound)")
    ax.plot(tds, C.observer_settling(r.runs["fig5"].dataset, band), "o-",
            label="Fig. 5: x_hat(0) = 2, six T_d")  # fmt: skip
    ax.plot(np.full_like(st4, T_d4), st4, "s", mfc="none", label="Fig. 4: six x_hat(0)")
    ax.set_xlabel("T_d [s]")
    ax.set_ylabel(f"settling time of |e_d| into {band:g} [s]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Observer settling vs predefined time")
    return fig


def figure_results(r: Reproduction, c: str, fig_no: int) -> plt.Figure:
    """Figs. 6, 8, 9: (a) q and q_d, (b) q' and q_d', (c) s, (d) u."""
    ds = r.runs[C.arm(c)].dataset
    t = ds.time.values
    qd_dot = reference_rates(r.values[C.DOB], t)
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True)
    for j in range(7):
        k = f"C{j}"
        axes[0, 0].plot(t, _j(ds.q, j), k, lw=1, label=f"q{j + 1}")
        axes[0, 0].plot(t, _j(ds.q_des, j), k, ls="--", lw=0.8)
        axes[0, 1].plot(t, _j(ds.qdot, j), k, lw=1)
        axes[0, 1].plot(t, qd_dot[:, j], k, ls="--", lw=0.8)
        axes[1, 0].plot(t, _j(ds.s, j), k, lw=1)
        axes[1, 1].plot(t, _j(ds.u, j), k, lw=1)
    for ax, lab in zip(axes.ravel(), ("(a) q (solid), q_d (dashed) [rad]",
                       "(b) q' (solid), q_d' (dashed) [rad/s]", "(c) sliding variable s",
                       "(d) control torque u [N m]"), strict=True):  # fmt: skip
        ax.set_title(lab, fontsize=9)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=4)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"Fig. {fig_no}: simulation results under {C.LABELS[c]}")
    return fig


def figure_lumped(ds: xr.Dataset, title: str) -> plt.Figure:
    """Figs. 7, 13: f_hat (solid) against f_true of eq. (10) (dashed), per joint; a trial
    axis in front draws every trial."""
    fh, f_true = np.asarray(ds.f_hat.values), np.asarray(ds.f_true.values)
    if fh.ndim == 2:
        fh, f_true = fh[None], f_true[None]
    t = ds.time.values
    fig, axes = plt.subplots(7, 1, figsize=(7.5, 12), sharex=True)
    for j, ax in enumerate(axes):
        for k in range(fh.shape[0]):
            ax.plot(t, f_true[k, :, j], "k--", lw=0.6, alpha=0.7,
                    label="f_true" if k == 0 else None)  # fmt: skip
            ax.plot(t, fh[k, :, j], "C0", lw=0.6, alpha=0.7, label="f_hat" if k == 0 else None)
        lo, hi = np.nanpercentile(f_true[:, t > 0.5, j], [0, 100])
        pad = 0.5 * (hi - lo) + 1e-3
        ax.set_ylim(lo - pad, hi + pad)
        ax.set_ylabel(f"f_{j + 1} [rad/s^2]", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[0].set_title(title + " (y axis zoomed on t > 0.5 s)")
    axes[-1].set_xlabel("time [s]")
    return fig


def figure_norms(r: Reproduction) -> plt.Figure:
    """Fig. 10: ||e1|| and ||e2|| of the three controllers."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for c in C.CONTROLLERS:
        ds, label = r.runs[C.arm(c)].dataset, C.LABELS[c]
        axes[0].semilogy(ds.time, np.linalg.norm(ds.e.values, axis=-1), label=label)
        e2 = e2_of(ds, r.values[C.DOB])
        axes[1].semilogy(ds.time, np.linalg.norm(e2, axis=-1), label=label)
    axes[0].set_ylabel("||e1|| [rad]")
    axes[1].set_ylabel("||e2|| [rad/s]")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    axes[1].set_xlabel("time [s]")
    axes[0].set_title("Fig. 10: norms of the tracking position and velocity errors")
    return fig


def figure_trials(r: Reproduction, data: np.ndarray, ylabel: str, title: str) -> plt.Figure:
    """Figs. 11, 12, 14: every Monte Carlo trial (trial, time, 7) overlaid, one panel per
    joint."""
    t = r.runs["montecarlo"].dataset.time.values
    fig, axes = plt.subplots(7, 1, figsize=(7.5, 12), sharex=True)
    for j, ax in enumerate(axes):
        ax.plot(t, data[:, :, j].T, lw=0.5, alpha=0.6)
        ax.set_ylabel(f"{ylabel}{j + 1}", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].set_title(f"{title} ({data.shape[0]} trials overlaid)")
    axes[-1].set_xlabel("time [s]")
    return fig


def _mc(r: Reproduction) -> xr.Dataset:
    return r.runs["montecarlo"].dataset


FIGURES = {
    "fig4.png": lambda r: figure_observer(
        r, "fig4", "Fig. 4: observer output, six initial states, T_d = {T_d:g} s"
    ),
    "fig5.png": lambda r: figure_observer(
        r, "fig5", "Fig. 5: observer output, x_hat(0) = 2, six T_d (dotted: T_d)"
    ),
    "fig4-5_settling_vs_Td.png": figure_settling_vs_Td,
    "fig6.png": lambda r: figure_results(r, "dobftsmc", 6),
    "fig7.png": lambda r: figure_lumped(
        r.runs[C.DOB].dataset, "Fig. 7: lumped uncertainty under DOBFTSMC"
    ),
    "fig8.png": lambda r: figure_results(r, "ftsmc", 8),
    "fig9.png": lambda r: figure_results(r, "anftsmc", 9),
    "fig10.png": figure_norms,
    "fig11.png": lambda r: figure_trials(
        r, _mc(r).e.values, "e1_", "Fig. 11: position tracking errors [rad]"
    ),
    "fig12.png": lambda r: figure_trials(
        r, r.numbers["e2_mc"], "e2_", "Fig. 12: velocity tracking errors [rad/s]"
    ),
    "fig13.png": lambda r: figure_lumped(_mc(r), "Fig. 13: disturbance estimation, Monte Carlo"),
    "fig14.png": lambda r: figure_trials(
        r, _mc(r).u.values, "u_", "Fig. 14: control torques [N m]"
    ),
}


# ----------------------------------------------------------------------------- tables
def observer_table(r: Reproduction) -> pd.DataFrame:
    """Figs. 4-5: settling time of |e_d| per case and band, and / T_d."""
    rows = []
    for band in C.OBS_BANDS:
        for name, fig in (("fig4", "Fig. 4"), ("fig5", "Fig. 5")):
            ds, tds = r.runs[name].dataset, _T_ds(r.values[name])
            tds = tds * ds.sizes["trial"] if len(tds) == 1 else tds
            for lab, td, s in zip(ds.trial_label.values, tds, C.observer_settling(ds, band),
                                  strict=True):  # fmt: skip
                rows.append({"figure": fig, "band": band, "case": str(lab), "T_d [s]": td,
                             "settling [s]": s, "settling / T_d": s / td})  # fmt: skip
    return pd.DataFrame(rows)


def tables_frame(r: Reproduction) -> pd.DataFrame:
    """Tables 4-6: metric, joint, controller, ours, published, ratio (ours / published)."""
    rows = []
    for metric, (_, unit, key) in C.TABLE_KEYS.items():
        for j in range(7):
            for c in C.CONTROLLERS:
                m = r.runs[C.arm(c)].metrics
                ours = float(m[(m.metric == key) & (m.component == str(j + 1))].value.iloc[0])
                pub = C.PUBLISHED[metric][c][j]
                rows.append({"metric": metric, "joint": f"q{j + 1}", "controller": C.LABELS[c],
                             "ours": ours, "published": pub, "ratio": ours / pub,
                             "unit": unit})  # fmt: skip
    return pd.DataFrame(rows)


def published_table(r: Reproduction, metric: str) -> pd.DataFrame:
    """One of Tables 4-6 in the long form of :func:`tables_frame`, without the unit."""
    t46 = r.numbers["tables4-6"]
    return t46[t46.metric == metric].drop(columns="unit")


def wide_table(r: Reproduction, metric: str) -> pd.DataFrame:
    """One metric as joint rows with ours / published / ratio per controller."""
    sub = published_table(r, metric)
    out = pd.DataFrame({"joint": [f"q{j + 1}" for j in range(7)]})
    for label in C.LABELS.values():
        s = sub[sub.controller == label].reset_index(drop=True)
        out[f"{label} ours"] = s.ours
        out[f"{label} paper"] = s.published
        out[f"{label} ratio"] = s.ratio
    return out


def tracking_table(r: Reproduction) -> pd.DataFrame:
    """Figs. 6-10: settling of |e1i| and ||e1|| into each band, final ||e1||, peak |u|."""
    rows = []
    for c in C.CONTROLLERS:
        ds = r.runs[C.arm(c)].dataset
        for band in C.TRACK_BANDS:
            rows.append({"controller": C.LABELS[c], "band [rad]": band,
                         "max over joints of |e1i| settling [s]": C.track_time(ds, band),
                         "||e1|| settling [s]": C.norm_settle(ds, band),
                         "||e1|| at t_f [rad]": float(np.linalg.norm(ds.e.values[-1])),
                         "peak |u| [N m]": float(np.nanmax(np.abs(ds.u.values)))})  # fmt: skip
    return pd.DataFrame(rows)


COLS = ("TV of u [N m]", "time at limit [%]", "sign changes [1/s]")


def chattering_table(r: Reproduction) -> pd.DataFrame:
    """Per joint and controller: total variation of u (on the log), the fraction of time at
    the actuator limit and sign changes of u per second (the Tables 4-6 runs)."""
    limit = float(r.values[C.DOB]["torque_limit"])
    rows = []
    for c in C.CONTROLLERS:
        u, label = r.runs[C.arm(c)].dataset.u, C.LABELS[c]
        tv = np.asarray(total_variation(u), dtype=float)
        sc_ = np.asarray(sign_changes_per_second(u), dtype=float)
        at = (
            np.asarray(fraction_at_limit(u, limit), dtype=float)
            if np.isfinite(limit)
            else np.zeros(7)
        )
        joints = [(f"q{j + 1}", tv[j], 100 * at[j], sc_[j]) for j in range(7)]
        for joint, *cells in [*joints, ("all", tv.sum(), 100 * at.mean(), sc_.mean())]:
            rows.append(
                {"controller": label, "joint": joint, **dict(zip(COLS, cells, strict=True))}
            )
    return pd.DataFrame(rows)


def chattering_wide(r: Reproduction) -> pd.DataFrame:
    """Joint rows, per controller TV of u and sign changes per second."""
    df = chattering_table(r)
    out = pd.DataFrame({"joint": df[df.controller == "DOBFTSMC"].joint.to_numpy()})
    for label in C.LABELS.values():
        s = df[df.controller == label].reset_index(drop=True)
        out[f"{label} TV [N m]"] = s["TV of u [N m]"]
        out[f"{label} sign changes [1/s]"] = s["sign changes [1/s]"]
    return out


EXCURSION = (0.45, 0.8)  # s: around the u jump at ||s|| = 1
_EXCURSION = f"max ||f_true - f_hat|| on t in [{EXCURSION[0]}, {EXCURSION[1]}] s [rad/s^2]"


def excursion(ds: xr.Dataset, lo: float = EXCURSION[0], hi: float = EXCURSION[1]) -> float:
    """max ||f_true - f_hat|| over [lo, hi] s (around the u jump at ||s|| = 1)."""
    t = ds.time.values
    e_f = np.linalg.norm(np.asarray(ds.f_true.values) - np.asarray(ds.f_hat.values), axis=-1)
    return float(np.max(e_f[(t >= lo) & (t <= hi)]))


def variants(r: Reproduction) -> dict[str, xr.Dataset]:
    """The DOBFTSMC runs of Sec. 4.2 by variant: the paper's, then :data:`VARIANTS`."""
    return {PAPER_VARIANT: r.runs[C.DOB].dataset} | {
        label: r.runs[f"{C.DOB} {label}"].dataset for label in VARIANTS
    }


def fig7_table(r: Reproduction) -> pd.DataFrame:
    """Fig. 7's measure (||f_true - f_hat|| into 10 % of max ||f_true||) per DOBFTSMC
    variant: settling, first entry, the exits after it, and the IAE sum."""
    rows = []
    for label, ds in variants(r).items():
        o = observer_times(ds)
        exits = ", ".join(f"{a:.3f}-{b:.3f} s" for a, b in o["exits"]) or "never"
        rows.append({"DOBFTSMC variant": label, "settling [s]": o["settle"],
                     "first entry [s]": o["first"], "outside the band after it": exits,
                     _EXCURSION: excursion(ds), "IAE sum [rad s]": float(np.sum(
                         C.joint_metric(ds, "IAE"))),
                     "||e1|| settling into 1e-2 [s]": C.norm_settle(ds)})  # fmt: skip
    return pd.DataFrame(rows)


def montecarlo_table(r: Reproduction) -> pd.DataFrame:
    """Sec. 4.3: the spread of the Monte Carlo trials, and the claims' measures on them."""
    ds = _mc(r)
    t = ds.time.values
    n1 = np.linalg.norm(ds.e.values, axis=-1)  # (trial, time)
    status = np.array([str(s) for s in ds.exit_status.values])
    std1 = np.nanstd(n1, axis=0)
    i1 = int(np.nanargmax(std1))
    obs, el = C.mc_observer(ds), C.early_late(ds)
    rows = {
        "trials completed": f"{int((status == 'completed').sum())}/{len(status)}",
        "max_t std over trials of ||e1|| [rad]": float(std1[i1]),
        "time of that max [s]": float(t[i1]),
        "||e1(0)|| [rad]": float(n1[0, 0]),
        "max_t std over trials of ||e2|| [rad/s]": float(
            np.nanmax(np.nanstd(np.linalg.norm(r.numbers["e2_mc"], axis=-1), axis=0))
        ),
        "max over trials of ||e1|| in the last 1 s [rad]": C.mc_final(ds),
        "spread of ||e1|| settling into 1e-2 rad (max - min) [s]": float(
            np.ptp(np.asarray(settling_time(n1.T, t, band=1e-2)))
        ),
        "Fig. 13 measure: trials settled within T_d": f"{int(np.sum(obs <= C.PRINTED['T_d']))}"
        f"/{len(obs)}",
        "early/late peak |u| ratio (min, median over trials)": f"{np.min(el):.2f}, "
        f"{np.median(el):.2f}",
    }
    return pd.DataFrame({"quantity": list(rows), "value": list(rows.values())})


# ----------------------------------------------------------------------------- numbers
def derive(r: Reproduction) -> dict[str, Any]:
    """Numbers the tables and the prose read: Tables 4-6 in long form, e2 of the Monte
    Carlo trials, the eq. (28) observer bound, eq. (38)'s exponent regimes, the Fig. 7
    variants' excursions and IAE sums, and what the printed Tables 4-5 imply."""
    v4, v_arm = r.values["fig4"], r.values[C.DOB]
    sig0 = float(r.runs["fig4"].dataset.x_true.isel(trial=0, time=0))
    obs = StandaloneObserver()
    var = variants(r)
    pub = C.PUBLISHED
    return {
        "tables4-6": tables_frame(r),
        "e2_mc": e2_of(_mc(r), r.values["montecarlo"]),
        "observer_bound": max(obs.bound(abs(sig0 - float(x))) for x in v4["x_hat0s"]),
        "regimes": reaching_regimes(r.runs[C.DOB].dataset),
        "excursion": {k: excursion(ds) for k, ds in var.items()},
        "iae_sum": {k: float(np.sum(C.joint_metric(ds, "IAE"))) for k, ds in var.items()},
        "printed_itae_over_iae": sum(pub["ITAE"]["dobftsmc"]) / sum(pub["IAE"]["dobftsmc"]),
        "torque_limit": float(v_arm["torque_limit"]),
        "limited": bool(np.isfinite(float(v_arm["torque_limit"]))),
        "spread": {
            "e1": sc.SPREAD_E1_SCALE,
            "mass_sd": sc.SPREAD_MASS_SD,
            "gain": sc.SPREAD_DISTURBANCE_GAIN,
        },
        "mc_trials": MC_TRIALS,
        "paper_variant": PAPER_VARIANT,
        "ref_offset": str(tuple(v_arm["ref_offset"])),
        "e1_0": str(tuple(v_arm["e1_0"])),
        "tables": C.TABLE_KEYS,
    }


def _ranking(metric: str) -> Table:
    return Table(key=metric, build=lambda r: wide_table(r, metric))


def _published_csv(metric: str) -> Table:
    table = C.TABLE_KEYS[metric][0]
    return Table(
        key=f"{metric}-long",
        build=lambda r: published_table(r, metric),
        csv=f"{table.lower().replace(' ', '')}_{metric.lower()}.csv",
    )


PAPER = register_paper(
    Paper(
        key="space-manipulator",
        paper="space-manipulator-dobftsmc",
        title="Reproduction: DOB-based fixed-time tracking control of a space manipulator",
        runs=RUNS,
        checks=C.all_checks,
        template="space-manipulator.md.j2",
        figures=FIGURES,
        tables=[
            Table(key="observer", build=observer_table, csv="fig4-5_settling.csv"),
            Table(key="tracking", build=tracking_table, csv="fig6-10_settling.csv"),
            Table(key="fig7", build=fig7_table, csv="fig7_variants.csv"),
            Table(key="tables4-6", build=lambda r: r.numbers["tables4-6"], csv="tables4-6.csv"),
            *(_published_csv(m) for m in C.TABLE_KEYS),
            *(_ranking(m) for m in C.TABLE_KEYS),
            Table(key="chattering", build=chattering_table, csv="tables4-6_chattering.csv"),
            Table(key="chattering-wide", build=chattering_wide),
            Table(key="montecarlo", build=montecarlo_table, csv="fig11-14_spread.csv"),
        ],
        published={"tables4-6": C.PUBLISHED},
        derive=derive,
        cold_wall_s=260.0,
    )
)
