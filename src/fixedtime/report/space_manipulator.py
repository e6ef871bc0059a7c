"""Reproduce the space manipulator paper (space-manipulator-dobftsmc): Figs. 4-14, Tables 4-6.

Each claim of Sec. 4 is stated in the paper's words, decided by our numbers with a rule
written beside it, and Tables 4-6 are printed beside the published values with the ratio.
The initial states and desired trajectories of the paper's Ref. [43] are not given, so
ours differ (docs/assumptions.md (space_scenarios)); no number is tuned to match.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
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
from fixedtime.observers.predefined_time_observer import StandaloneObserver  # noqa: E402
from fixedtime.report.claims import (  # noqa: E402
    Claim,
    Summary,  # noqa: E402
    TrialRun,
    claims_frame,
)
from fixedtime.report.document import INDEX_NAV, Document  # noqa: E402
from fixedtime.report.runs import RunSource  # noqa: E402
from fixedtime.report.space_claims import (  # noqa: E402
    CONTROLLERS,
    LABELS,
    OBS_BANDS,
    PRINTED,
    PUBLISHED,
    TRACK_BANDS,
    all_checks,
    arm,
    early_late,
    joint_metric,
    mc_final,
    mc_observer,
    norm_settle,
    observer_settling,
    observer_times,
    reaching_regimes,
    track_time,
)
from fixedtime.report.spread import RunSpec, decide_over  # noqa: E402
from fixedtime.scenarios import space_manipulator as sc  # noqa: E402
from fixedtime.scenarios.registry import resolve  # noqa: E402

PAPER = "space-manipulator-dobftsmc"
MC_TRIALS = 30  # Sec. 4.3
TABLE_OF = {"IAE": ("Table 4", "iae", "rad s"), "ITAE": ("Table 5", "itae", "rad s^2"),
            "EC": ("Table 6", "energy", "N^2 m^2 s")}  # fmt: skip
# DOBFTSMC variants of Sec. 4.2 beside the paper's (Fig. 7: where the kick at ||s|| = 1
# comes from): G' analytic, and the observer's y_d' exact (both Remark 4's alternatives)
VARIANTS = {
    "G' analytic": {"dobftsmc.gdot_source": "analytic"},
    "y_d' exact": {"dobftsmc.ydot_source": "exact"},
}
# the runs the spread checks re-run over the claims distribution of tables4-6
SPECS = {arm(c): RunSpec("space-manipulator/tables4-6", c) for c in CONTROLLERS}


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _j(da: xr.DataArray, j: int) -> xr.DataArray:
    """Component j (0-based) of a logged vector signal."""
    return da.isel({f"{da.name}_component": j})


# ----------------------------------------------------------------------------- observer
def figure_observer(ds: xr.Dataset, T_ds: list[float], title: str, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for k, label in enumerate(ds.trial_label.values):
        ax.plot(ds.time, ds.x_hat.isel(trial=k), lw=1, label=str(label))
    ax.plot(ds.time, ds.x_true.isel(trial=0), "k--", lw=1.2, label="x_d (reference signal)")
    for td in sorted(set(T_ds)):
        ax.axvline(td, color="0.5", ls=":", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("observer output x_hat_d")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title(title)
    return _save(fig, path)


def figure_settling_vs_Td(
    fig4: tuple[float, np.ndarray], fig5: tuple[np.ndarray, np.ndarray], band: float, path: Path
) -> Path:
    """Measured settling time against T_d with the line T = T_d (Figs. 4-5)."""
    fig, ax = plt.subplots(figsize=(5.2, 4.2))
    tds, st = fig5
    top = max(tds) * 1.05
    ax.plot([0, top], [0, top], "k-", lw=1, label="T = T_d (predefined bound)")
    ax.plot(tds, st, "o-", label="Fig. 5: x_hat(0) = 2, six T_d")
    ax.plot(np.full_like(fig4[1], fig4[0]), fig4[1], "s", mfc="none", label="Fig. 4: six x_hat(0)")
    ax.set_xlabel("T_d [s]")
    ax.set_ylabel(f"settling time of |e_d| into {band:g} [s]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Observer settling vs predefined time")
    return _save(fig, path)


def observer_table(ds4: xr.Dataset, ds5: xr.Dataset, v4: dict, v5: dict) -> pd.DataFrame:
    """Figs. 4-5: settling time of |e_d| per case and band, and / T_d."""
    T_d4 = float(v4["predefined-time-observer.T_d"])
    tds = np.asarray(v5["T_ds"], dtype=float)
    rows = []
    for band in OBS_BANDS:
        s4, s5 = observer_settling(ds4, band), observer_settling(ds5, band)
        for lab, s in zip(ds4.trial_label.values, s4, strict=True):
            rows.append({"figure": "Fig. 4", "band": band, "case": str(lab), "T_d [s]": T_d4,
                         "settling [s]": s, "settling / T_d": s / T_d4})  # fmt: skip
        for lab, td, s in zip(ds5.trial_label.values, tds, s5, strict=True):
            rows.append({"figure": "Fig. 5", "band": band, "case": str(lab), "T_d [s]": td,
                         "settling [s]": s, "settling / T_d": s / td})  # fmt: skip
    obs = StandaloneObserver()
    sig0 = float(ds4.x_true.isel(trial=0, time=0))
    bound = max(obs.bound(abs(sig0 - float(x))) for x in v4["x_hat0s"])
    table = pd.DataFrame(rows)
    table.attrs["bound"] = bound
    return table


# ----------------------------------------------------------------------------- arm figures
def reference_rates(values: dict, t: np.ndarray) -> np.ndarray:
    """q_d'(t) of the scenario's reference on the log grid (analytic)."""
    ref = sc.reference(values)
    return np.asarray(jax.vmap(lambda s: ref.trajectory(s).qdot)(np.asarray(t)))


def e2_of(ds: xr.Dataset, values: dict) -> np.ndarray:
    """e2 = q' - q_d' (time, 7) (or (trial, time, 7))."""
    return np.asarray(ds.qdot.values) - reference_rates(values, ds.time.values)


def figure_results(ds: xr.Dataset, values: dict, name: str, fig_no: int, path: Path) -> Path:
    """Figs. 6, 8, 9: (a) q and q_d, (b) q' and q_d', (c) s, (d) u."""
    t = ds.time.values
    qd_dot = reference_rates(values, t)
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True)
    for j in range(7):
        c = f"C{j}"
        axes[0, 0].plot(t, _j(ds.q, j), c, lw=1, label=f"q{j + 1}")
        axes[0, 0].plot(t, _j(ds.q_des, j), c, ls="--", lw=0.8)
        axes[0, 1].plot(t, _j(ds.qdot, j), c, lw=1)
        axes[0, 1].plot(t, qd_dot[:, j], c, ls="--", lw=0.8)
        axes[1, 0].plot(t, _j(ds.s, j), c, lw=1)
        axes[1, 1].plot(t, _j(ds.u, j), c, lw=1)
    for ax, lab in zip(axes.ravel(), ("(a) q (solid), q_d (dashed) [rad]",
                       "(b) q' (solid), q_d' (dashed) [rad/s]", "(c) sliding variable s",
                       "(d) control torque u [N m]"), strict=True):  # fmt: skip
        ax.set_title(lab, fontsize=9)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=4)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"Fig. {fig_no}: simulation results under {LABELS[name]}")
    return _save(fig, path)


def figure_lumped(ds: xr.Dataset, f_true: np.ndarray, title: str, path: Path) -> Path:
    """Fig. 7 / 13: f_hat (solid) against f_true of eq. (10) (dashed), per joint; a trial
    axis in front draws every trial."""
    fh = np.asarray(ds.f_hat.values)
    if fh.ndim == 2:
        fh, f_true = fh[None], f_true[None]
    t = ds.time.values
    fig, axes = plt.subplots(7, 1, figsize=(7.5, 12), sharex=True)
    for j, ax in enumerate(axes):
        for k in range(fh.shape[0]):
            ax.plot(
                t, f_true[k, :, j], "k--", lw=0.6, alpha=0.7, label="f_true" if k == 0 else None
            )
            ax.plot(t, fh[k, :, j], "C0", lw=0.6, alpha=0.7, label="f_hat" if k == 0 else None)
        lo, hi = np.nanpercentile(f_true[:, t > 0.5, j], [0, 100])
        pad = 0.5 * (hi - lo) + 1e-3
        ax.set_ylim(lo - pad, hi + pad)
        ax.set_ylabel(f"f_{j + 1} [rad/s^2]", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[0].set_title(title + " (y axis zoomed on t > 0.5 s)")
    axes[-1].set_xlabel("time [s]")
    return _save(fig, path)


def figure_norms(runs: dict[str, xr.Dataset], values: dict, path: Path) -> Path:
    """Fig. 10: ||e1|| and ||e2|| of the three controllers."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for name, ds in runs.items():
        axes[0].semilogy(ds.time, np.linalg.norm(ds.e.values, axis=-1), label=LABELS[name])
        axes[1].semilogy(ds.time, np.linalg.norm(e2_of(ds, values), axis=-1), label=LABELS[name])
    axes[0].set_ylabel("||e1|| [rad]")
    axes[1].set_ylabel("||e2|| [rad/s]")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    axes[1].set_xlabel("time [s]")
    axes[0].set_title("Fig. 10: norms of the tracking position and velocity errors")
    return _save(fig, path)


def figure_trials(t: np.ndarray, data: np.ndarray, ylabel: str, title: str, path: Path) -> Path:
    """Figs. 11, 12, 14: every trial (trial, time, 7) overlaid, one panel per joint."""
    fig, axes = plt.subplots(7, 1, figsize=(7.5, 12), sharex=True)
    for j, ax in enumerate(axes):
        ax.plot(t, data[:, :, j].T, lw=0.5, alpha=0.6)
        ax.set_ylabel(f"{ylabel}{j + 1}", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].set_title(f"{title} ({data.shape[0]} trials overlaid)")
    axes[-1].set_xlabel("time [s]")
    return _save(fig, path)


# ----------------------------------------------------------------------------- arm numbers
def f_true_of(ds: xr.Dataset, true_params: list, values: dict) -> np.ndarray:
    """Eq. (10)'s f_true after the run, from the logged q, q', u_applied, d."""
    args = [np.asarray(ds[k].values) for k in ("q", "qdot", "u_applied", "d")]
    if args[0].ndim == 2:
        args = [a[None] for a in args]
    f = sc.lumped_truth(*args, true_params, sc.model_params(values))
    return f[0] if ds.q.ndim == 2 else f


def tables_frame(metrics: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Tables 4-6: metric, joint, controller, ours, published, ratio (ours / published)."""
    rows = []
    for metric, (_, key, unit) in TABLE_OF.items():
        for j in range(7):
            for c in CONTROLLERS:
                m = metrics[c]
                ours = float(m[(m.metric == key) & (m.component == str(j + 1))].value.iloc[0])
                pub = PUBLISHED[metric][c][j]
                rows.append({"metric": metric, "joint": f"q{j + 1}", "controller": LABELS[c],
                             "ours": ours, "published": pub, "ratio": ours / pub,
                             "unit": unit})  # fmt: skip
    return pd.DataFrame(rows)


def wide_table(df: pd.DataFrame, metric: str) -> pd.DataFrame:
    """One metric as joint rows with ours / published / ratio per controller."""
    sub = df[df.metric == metric]
    out = pd.DataFrame({"joint": [f"q{j + 1}" for j in range(7)]})
    for c in CONTROLLERS:
        s = sub[sub.controller == LABELS[c]].reset_index(drop=True)
        out[f"{LABELS[c]} ours"] = s.ours
        out[f"{LABELS[c]} paper"] = s.published
        out[f"{LABELS[c]} ratio"] = s.ratio
    return out


def tracking_table(runs: dict[str, xr.Dataset]) -> pd.DataFrame:
    """Figs. 6-10: settling of |e1i| and ||e1|| into each band, final ||e1||, peak |u|."""
    rows = []
    for name, ds in runs.items():
        for band in TRACK_BANDS:
            rows.append({"controller": LABELS[name], "band [rad]": band,
                         "max over joints of |e1i| settling [s]": track_time(ds, band),
                         "||e1|| settling [s]": norm_settle(ds, band),
                         "||e1|| at t_f [rad]": float(np.linalg.norm(ds.e.values[-1])),
                         "peak |u| [N m]": float(np.nanmax(np.abs(ds.u.values)))})  # fmt: skip
    return pd.DataFrame(rows)


def chattering_table(runs: dict[str, xr.Dataset], limit: float) -> pd.DataFrame:
    """Per joint and controller: total variation of u (on the log), the fraction of time at
    the actuator limit and sign changes of u per second (the Tables 4-6 runs)."""
    rows = []
    for name, ds in runs.items():
        tv = np.asarray(total_variation(ds.u), dtype=float)
        sc_ = np.asarray(sign_changes_per_second(ds.u), dtype=float)
        at = (np.asarray(fraction_at_limit(ds.u, limit), dtype=float) if np.isfinite(limit)
              else np.zeros(7))  # fmt: skip
        for j in range(7):
            rows.append({"controller": LABELS[name], "joint": f"q{j + 1}",
                         "TV of u [N m]": tv[j], "time at limit [%]": 100 * at[j],
                         "sign changes [1/s]": sc_[j]})  # fmt: skip
        rows.append({"controller": LABELS[name], "joint": "all", "TV of u [N m]": tv.sum(),
                     "time at limit [%]": 100 * at.mean(),
                     "sign changes [1/s]": sc_.mean()})  # fmt: skip
    return pd.DataFrame(rows)


def chattering_wide(df: pd.DataFrame) -> pd.DataFrame:
    """Joint rows, per controller TV of u and sign changes per second."""
    out = pd.DataFrame({"joint": df[df.controller == "DOBFTSMC"].joint.to_numpy()})
    for c in CONTROLLERS:
        s = df[df.controller == LABELS[c]].reset_index(drop=True)
        out[f"{LABELS[c]} TV [N m]"] = s["TV of u [N m]"]
        out[f"{LABELS[c]} sign changes [1/s]"] = s["sign changes [1/s]"]
    return out


def _excursion(ds: xr.Dataset, lo: float = 0.45, hi: float = 0.8) -> float:
    """max ||f_true - f_hat|| over [lo, hi] s (around the u jump at ||s|| = 1)."""
    t = ds.time.values
    e_f = np.linalg.norm(np.asarray(ds.f_true.values) - np.asarray(ds.f_hat.values), axis=-1)
    return float(np.max(e_f[(t >= lo) & (t <= hi)]))


def fig7_table(variants: dict[str, xr.Dataset]) -> pd.DataFrame:
    """Fig. 7's measure (||f_true - f_hat|| into 10 % of max ||f_true||) per DOBFTSMC
    variant: settling, first entry, the exits after it, and the IAE sum."""
    rows = []
    for label, ds in variants.items():
        o = observer_times(ds)
        rows.append({"DOBFTSMC variant": label, "settling [s]": o["settle"],
                     "first entry [s]": o["first"],
                     "outside the band after it": ", ".join(
                         f"{a:.3f}-{b:.3f} s" for a, b in o["exits"]) or "never",  # type: ignore[union-attr]
                     "max ||f_true - f_hat|| on t in [0.45, 0.8] s [rad/s^2]": _excursion(ds),
                     "IAE sum [rad s]": float(np.sum(joint_metric(ds, "IAE"))),
                     "||e1|| settling into 1e-2 [s]": norm_settle(ds)})  # fmt: skip
    return pd.DataFrame(rows)


def montecarlo_table(ds: xr.Dataset, e2: np.ndarray) -> pd.DataFrame:
    t = ds.time.values
    n1 = np.linalg.norm(ds.e.values, axis=-1)  # (trial, time)
    status = np.array([str(s) for s in ds.exit_status.values])
    std1 = np.nanstd(n1, axis=0)
    i1 = int(np.nanargmax(std1))
    obs = mc_observer(ds)
    return pd.DataFrame(
        {
            "quantity": [
                "trials completed",
                "max_t std over trials of ||e1|| [rad]",
                "time of that max [s]",
                "||e1(0)|| [rad]",
                "max_t std over trials of ||e2|| [rad/s]",
                "max over trials of ||e1|| in the last 1 s [rad]",
                "spread of ||e1|| settling into 1e-2 rad (max - min) [s]",
                "Fig. 13 measure: trials settled within T_d",
                "early/late peak |u| ratio (min, median over trials)",
            ],
            "value": [
                f"{int((status == 'completed').sum())}/{len(status)}",
                float(std1[i1]),
                float(t[i1]),
                float(n1[0, 0]),
                float(np.nanmax(np.nanstd(np.linalg.norm(e2, axis=-1), axis=0))),
                mc_final(ds),
                float(np.ptp(np.asarray(settling_time(n1.T, t, band=1e-2)))),
                f"{int(np.sum(obs <= PRINTED['T_d']))}/{len(obs)}",
                f"{np.min(early_late(ds)):.2f}, {np.median(early_late(ds)):.2f}",
            ],
        }
    )


# ----------------------------------------------------------------------------- driver
def _mc_true_params(ds: xr.Dataset, values: dict) -> list:
    return [sc.plant_params({**values, **json.loads(str(s))}) for s in ds["sample"].values]


# runs per reproduction (the Monte Carlo is one); + len(SPECS) stores with --claims-trials
N_RUNS = 2 + len(CONTROLLERS) + len(VARIANTS) + 1


def paper_runs(out_dir: Path, runs: RunSource, walls: dict[str, float] | None = None) -> dict:
    """Every run at the paper's setting by claim name (``fig4``, ``fig5``,
    ``tables4-6/<controller>``, ``tables4-6/dobftsmc <variant>``, ``montecarlo``), from
    ``runs`` (simulated, resumed or replayed from ``out_dir/runs``)."""
    rdir = Path(out_dir) / "runs"
    walls = {} if walls is None else walls

    def timed(key: str, fn: Any) -> Any:
        t0 = time.perf_counter()
        res = fn()
        walls[key] = time.perf_counter() - t0
        return res

    named: dict[str, Any] = {
        "fig4": timed("fig4", lambda: runs.run("space-manipulator/fig4", None, {}, rdir / "fig4")),
        "fig5": timed("fig5", lambda: runs.run("space-manipulator/fig5", None, {}, rdir / "fig5")),
    }
    for c in CONTROLLERS:
        named[arm(c)] = timed(f"tables4-6 {c}", lambda c=c: runs.run(
            "space-manipulator/tables4-6", c, {}, rdir / "tables4-6" / c))  # fmt: skip
    for label, over in VARIANTS.items():
        key = label.replace("'", "").replace(" ", "-")
        named[f"{arm('dobftsmc')} {label}"] = timed(f"tables4-6 dobftsmc {label}", lambda
            o=over, k=key: runs.run("space-manipulator/tables4-6", "dobftsmc", o,
                                    rdir / "tables4-6" / f"dobftsmc-{k}"))  # fmt: skip
    ds_mc = timed(f"montecarlo ({MC_TRIALS} trials)", lambda: runs.montecarlo(
        "space-manipulator/montecarlo", MC_TRIALS, rdir / "montecarlo", seed=0, chunk=MC_TRIALS,
        batch=15, scheduler="synchronous"))  # fmt: skip
    named["montecarlo"] = TrialRun(ds_mc, resolve(sc.MONTECARLO, "dobftsmc", {}))
    return named


def reproduce(out_dir: Path, runs: RunSource | None = None, claims_trials: int = 0) -> Summary:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = runs or RunSource("space-manipulator")
    if claims_trials > 0 and getattr(runs.progress, "total", None) is not None:
        runs.progress.total += len(SPECS)  # the claims distribution's stores
    walls: dict[str, float] = {}
    named = paper_runs(out, runs, walls)
    r4, r5 = named["fig4"], named["fig5"]
    arm_runs = {c: named[arm(c)] for c in CONTROLLERS}
    ds_mc, v_mc = named["montecarlo"].dataset, named["montecarlo"].values
    runs.stage("writing", "claims, figures and tables")
    v_arm = arm_runs["dobftsmc"].values
    arm_ds = {c: r.dataset for c, r in arm_runs.items()}
    f_true = np.asarray(arm_ds["dobftsmc"].f_true.values)
    f_true_mc = np.asarray(ds_mc.f_true.values)
    e2_mc = e2_of(ds_mc, v_mc)

    # claims: at the paper's setting, then over the claims distribution
    checks = all_checks()
    claims = [ch.decide(named) for ch in checks]
    if claims_trials > 0:
        t0 = time.perf_counter()
        runs.stage("claims", f"{claims_trials} trials x {len(SPECS)} runs")
        claims = decide_over(checks, claims, SPECS, claims_trials, out / "runs" / "claims",
                             runs=runs)  # fmt: skip
        walls[f"claims distribution ({claims_trials} trials x {len(SPECS)})"] = (
            time.perf_counter() - t0
        )
    claims_frame(claims).to_csv(out / "claims.csv", index=False)
    obs_table = observer_table(r4.dataset, r5.dataset, r4.values, r5.values)
    trk_table = tracking_table(arm_ds)
    t46 = tables_frame({c: r.metrics for c, r in arm_runs.items()})
    chat = chattering_table(arm_ds, float(v_arm["torque_limit"]))
    variants = {"paper (URED y_d', URED G')": arm_ds["dobftsmc"]} | {
        label: named[f"{arm('dobftsmc')} {label}"].dataset for label in VARIANTS
    }
    f7 = fig7_table(variants)
    regimes = reaching_regimes(arm_ds["dobftsmc"])
    mc_table = montecarlo_table(ds_mc, e2_mc)
    for metric, (table, _, _) in TABLE_OF.items():
        t46[t46.metric == metric].drop(columns="unit").to_csv(
            out / f"{table.lower().replace(' ', '')}_{metric.lower()}.csv", index=False
        )
    t46.to_csv(out / "tables4-6.csv", index=False)
    chat.to_csv(out / "tables4-6_chattering.csv", index=False)
    f7.to_csv(out / "fig7_variants.csv", index=False)
    obs_table.to_csv(out / "fig4-5_settling.csv", index=False)
    trk_table.to_csv(out / "fig6-10_settling.csv", index=False)
    mc_table.to_csv(out / "fig11-14_spread.csv", index=False)

    # figures
    tds = [float(x) for x in r5.values["T_ds"]]
    T_d4 = float(r4.values["predefined-time-observer.T_d"])
    t_mc = ds_mc.time.values
    figs = [
        figure_observer(r4.dataset, [T_d4], f"Fig. 4: observer output, six initial states, "
                        f"T_d = {T_d4:g} s", out / "fig4.png"),
        figure_observer(r5.dataset, tds, "Fig. 5: observer output, x_hat(0) = 2, six T_d "
                        "(dotted: T_d)", out / "fig5.png"),
        figure_settling_vs_Td(
            (T_d4, observer_settling(r4.dataset, OBS_BANDS[0])),
            (np.asarray(tds), observer_settling(r5.dataset, OBS_BANDS[0])),
            OBS_BANDS[0], out / "fig4-5_settling_vs_Td.png",
        ),
        figure_results(arm_ds["dobftsmc"], v_arm, "dobftsmc", 6, out / "fig6.png"),
        figure_lumped(arm_ds["dobftsmc"], f_true, "Fig. 7: lumped uncertainty under DOBFTSMC",
                      out / "fig7.png"),
        figure_results(arm_ds["ftsmc"], v_arm, "ftsmc", 8, out / "fig8.png"),
        figure_results(arm_ds["anftsmc"], v_arm, "anftsmc", 9, out / "fig9.png"),
        figure_norms(arm_ds, v_arm, out / "fig10.png"),
        figure_trials(t_mc, ds_mc.e.values, "e1_", "Fig. 11: position tracking errors [rad]",
                      out / "fig11.png"),
        figure_trials(t_mc, e2_mc, "e2_", "Fig. 12: velocity tracking errors [rad/s]",
                      out / "fig12.png"),
        figure_lumped(ds_mc, f_true_mc, "Fig. 13: disturbance estimation, Monte Carlo",
                      out / "fig13.png"),
        figure_trials(t_mc, ds_mc.u.values, "u_", "Fig. 14: control torques [N m]",
                      out / "fig14.png"),
    ]  # fmt: skip
    runs.stage("reporting", "report.md, report.html")
    tables = {"obs": obs_table, "trk": trk_table, "mc": mc_table, "chat": chat, "f7": f7}
    _document(out, claims, t46, tables, regimes, walls, v_arm, claims_trials, runs.loaded)
    assert all(p.exists() for p in figs)
    return Summary(paper=PAPER, claims=claims, out_dir=out, claims_trials=claims_trials)


def _document(
    out: Path,
    claims: list[Claim],
    t46: pd.DataFrame,
    tables: dict[str, pd.DataFrame],
    regimes: dict[str, float],
    walls: dict[str, float],
    v_arm: dict,
    claims_trials: int,
    loaded: list[str] | None = None,
) -> None:
    doc = Document(
        "Reproduction: DOB-based fixed-time tracking control of a space manipulator",
        nav=INDEX_NAV,
    )
    doc.text(
        f"Paper: {PAPER}. Scenarios space-manipulator/fig4, /fig5 (standalone observer, "
        "Sec. 4.1), /tables4-6 (DOBFTSMC, FTSMC, ANFTSMC, Sec. 4.2) and /montecarlo "
        "(Sec. 4.3). The paper takes its initial states and desired joint trajectories from "
        "its Ref. [43] and prints neither: ours are q_d,i = a_i + b_i sin(w_i t) with "
        f"a = {tuple(v_arm['ref_offset'])} rad, b = {v_arm['ref_amplitude'][0]:g} rad, "
        f"w = {v_arm['ref_frequency'][0]:g} rad/s, e1(0) = {tuple(v_arm['e1_0'])} rad, "
        "q'(0) = 0. So our numbers cannot equal the published ones; they test the claims "
        "(orderings, settling, spread), and no number was tuned to match. The controller's "
        f"model has {v_arm['model_mass_scale']:g} x the true masses; dt = "
        f"{v_arm['dt'] * 1e3:g} ms RK4 (not stated in the paper); the tables' integrals run "
        f"over [0, {v_arm['t_final']:g}] s (the paper's upper limit is 't'), on the "
        f"{v_arm['output_dt'] * 1e3:g} ms log. Gap-filling choices: "
        "docs/assumptions.md (space_scenarios)."
    )
    doc.heading("Claims")
    doc.text(
        "Each claim is decided by the rule in its row, read from the paper's words: a number "
        "said with 'approximately' is two-sided (+-25 %), an inequality the paper states is "
        "one-sided at its limit, and a qualitative word ('short', 'large', 'coincident') "
        "gets the band named in the rule, ours. Every rule is shown to fail: the tests "
        "perturb the runs (settling delayed, an error or torque scaled up) and require the "
        "verdict to flip. Rows marked NOT A BOUND (as printed) decide a theorem's bound as "
        "the paper prints it, which is a one-joint bound and no guarantee for 7 joints."
    )
    if claims_trials > 0:
        lo, hi = sc.SPREAD_E1_SCALE
        glo, ghi = sc.SPREAD_DISTURBANCE_GAIN
        doc.text(
            f"'holds over trials' re-decides the claims that compare controllers or assert a "
            f"property of the method on {claims_trials} draws around the paper's Sec. 4.2 "
            f"setting (same draw for the three controllers): each e1_i(0) x U({lo:g}, {hi:g}) "
            f"(sign kept), true masses M_i (1 + {sc.SPREAD_MASS_SD:g} N(0, 1)), d(t) x "
            f"U({glo:g}, {ghi:g}); the percentage with its 95 % Wilson interval. A claim "
            "FLAGGED holds at the paper's setting but in under half of these trials, so its "
            "verdict at the setting is an accident of the setting, not a property."
        )
    doc.table(claims_frame(claims))
    doc.heading("Sec. 4.1: the predefined-time observer (Figs. 4-5)")
    for name, cap in (
        ("fig4.png", "Fig. 4: six initial states, T_d = 1 s"),
        ("fig5.png", "Fig. 5: six predefined times from x_hat(0) = 2"),
        ("fig4-5_settling_vs_Td.png", "Measured settling time against T_d"),
    ):
        doc.image(name, cap)  # fmt: skip
    obs = tables["obs"]
    doc.text(
        f"Eq. (28) bound with exact y_d' for the largest |e_d(0)|: {obs.attrs['bound']:.3f} s. "
        "The signal's 0.01 rand(1) is one constant draw (its derivative is 0), which makes "
        "the URED's task easy: a draw per step would be as plausible a reading and is not "
        "decided here."
    )
    doc.table(obs)
    doc.heading("Sec. 4.2: tracking (Figs. 6-10)")
    for name, cap in (
        ("fig6.png", "Fig. 6: DOBFTSMC"),
        ("fig7.png", "Fig. 7: f_hat vs f_true"),
        ("fig8.png", "Fig. 8: FTSMC"),
        ("fig9.png", "Fig. 9: ANFTSMC"),
        ("fig10.png", "Fig. 10: error norms"),
    ):
        doc.image(name, cap)  # fmt: skip
    doc.table(tables["trk"])
    doc.heading("Fig. 7: where the estimate's late excursion comes from", 3)
    doc.text(
        "The same Sec. 4.2 run with Remark 4's alternatives: G' analytic (no URED on G) and "
        "the observer's y_d' exact (from the true plant and d(t), verification only). If the "
        "excursion after ||s|| = 1 is the URED's lag on y_d, it disappears with y_d' exact."
    )
    doc.table(tables["f7"])
    for metric, (table, _, unit) in TABLE_OF.items():
        doc.heading(f"{table}: {metric} [{unit}] (ours, paper, ratio ours/paper)", 3)
        doc.table(wide_table(t46, metric))
    doc.heading("Chattering of the Tables 4-6 runs (TV of u, sign changes of u per second)", 3)
    lim = float(v_arm["torque_limit"])
    doc.text(
        "Total variation sum_k |u_(k+1) - u_k| on the "
        f"{v_arm['output_dt'] * 1e3:g} ms log and sign changes of u per second, per joint. "
        + (
            "Sec. 4 states no torque limit (torque_limit = inf), so no controller spends any "
            "time at a limit."
            if not np.isfinite(lim)
            else f"Time at the {lim:g} N m limit: tables4-6_chattering.csv."
        )  # fmt: skip
    )
    doc.table(chattering_wide(tables["chat"]))
    doc.heading("Baselines: tuned with the paper's care, not retuned", 3)
    doc.text(
        "FTSMC (eq. 46-47) and ANFTSMC (eq. 48-49) run with the paper's own Table 3 gains, "
        "as DOBFTSMC runs with Table 2's: the paper-style choice is the paper's, for all "
        "three controllers alike, and no controller is retuned. Retuning only the baselines "
        "(or only ours) to our q_d and e1(0) would compare tuning effort, not laws; the "
        "claims distribution above varies the setting instead, with the gains fixed."
    )
    doc.heading("Why DOBFTSMC loses IAE and ITAE here", 3)
    doc.text(
        f"||s(0)|| = {regimes['norm_s0']:.2f} while every |s_i(0)| <= "
        f"{regimes['max_abs_s0']:.2f}: eq. (38) switches its exponents on the norm, so it "
        "applies the 'far' exponent 1 + 2 m2/n2 (3.57) to components below 1, which slows "
        f"them. ||s|| > 1 with some |s_i| < 1 for {regimes['time_far_small']:.3f} s "
        f"({100 * regimes['share_far_small']:.1f} % of the run); ||s|| < 1 first at "
        f"{regimes['first_below_1']:.3f} s. Once on the surface DOBFTSMC is the fastest "
        "(the review: 1.2 s from 0.3 rad against 2.7-5.2 s for the baselines), and it has "
        "the lowest energy. The review found the observer and the differentiator are not "
        "the cause (exact y_d' and analytic G': IAE sum 1.456 vs 1.420; Fig. 7 table). "
        "Why ours differ from the printed values: different q_d(t) and initial errors "
        "(Ref. [43] unavailable), our choice of the unstated D-H joint axes (Fig. 3), the "
        "horizon, and the observer's unstated x_hat_d(0) = 0. The printed tables imply "
        "ITAE/IAE of about 0.09 s for DOBFTSMC, i.e. errors mostly gone within 0.2 s, "
        "which sits oddly with the 1.2 s settling stated for Fig. 6."
    )
    doc.heading("Sec. 4.3: Monte Carlo (Figs. 11-14)")
    doc.text(
        f"{MC_TRIALS} trials, root seed 0: the plant's eight masses M_i (1 + 0.1 N(0, 1)) "
        "(the controller keeps 0.9 x Table 1), the disturbance factor 2 N(0, 1) - 1 per "
        "trial, phi_d truncated to the terms with 6^r dt <= pi (r = 0..4 at dt = 1 ms; the "
        "dropped terms are bounded by 2.7e-3 in amplitude). Run by batch.run_montecarlo"
        " (synchronous scheduler, one vmap program of 15 lanes). The same run: "
        "fixedtime montecarlo space-manipulator/montecarlo --trials 30. 'Input large at "
        "first' is the paper's sentence about Fig. 14 and is decided on these trials."
    )
    for name, cap in (
        ("fig11.png", "Fig. 11: e1, all trials"),
        ("fig12.png", "Fig. 12: e2"),
        ("fig13.png", "Fig. 13: f_hat (solid) vs f_true (dashed)"),
        ("fig14.png", "Fig. 14: control torques"),
    ):
        doc.image(name, cap)  # fmt: skip
    doc.table(tables["mc"])
    if loaded:  # runtimes.json keeps the simulated run's numbers
        doc.heading(f"Runtimes of this render (wall; loaded from runs/: {', '.join(loaded)})")
    else:
        doc.heading("Runtimes (wall, incl. compilation)")
    doc.bullets([f"{k}: {v:.1f} s" for k, v in walls.items()])
    doc.write(out)
    if not loaded:
        (out / "runtimes.json").write_text(json.dumps(walls, indent=2) + "\n")
