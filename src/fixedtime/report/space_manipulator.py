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

from fixedtime.analysis.metrics import settling_time  # noqa: E402
from fixedtime.observers.predefined_time_observer import StandaloneObserver  # noqa: E402
from fixedtime.report.document import INDEX_NAV, Document  # noqa: E402
from fixedtime.report.reproduce import Claim, Summary, claims_frame  # noqa: E402
from fixedtime.report.runs import Runs  # noqa: E402
from fixedtime.scenarios import space_manipulator as sc  # noqa: E402
from fixedtime.scenarios.registry import resolve  # noqa: E402

PAPER = "space-manipulator-dobftsmc"
CONTROLLERS = ("dobftsmc", "ftsmc", "anftsmc")
LABELS = {"dobftsmc": "DOBFTSMC", "ftsmc": "FTSMC", "anftsmc": "ANFTSMC"}
TRACK_BANDS = (1e-2, 1e-3)  # rad
OBS_BANDS = (1e-3, 1e-4)  # observer |e_d| bands
MC_TRIALS = 30  # Sec. 4.3

# Tables 4-6 as printed (columns DOBFTSMC, FTSMC, "ANTSMC" = ANFTSMC), joints q1..q7
PUBLISHED: dict[str, dict[str, tuple[float, ...]]] = {
    "IAE": {
        "dobftsmc": (0.1153, 0.0730, 0.0988, 0.1556, 0.0909, 0.1469, 0.1045),
        "ftsmc": (0.1351, 0.0755, 0.1023, 0.1627, 0.1063, 0.1528, 0.1059),
        "anftsmc": (0.1280, 0.0754, 0.0997, 0.1606, 0.0951, 0.1513, 0.1095),
    },
    "ITAE": {
        "dobftsmc": (0.0099, 0.0049, 0.0075, 0.0152, 0.0068, 0.0139, 0.0082),
        "ftsmc": (0.0294, 0.0073, 0.0112, 0.0239, 0.0211, 0.0216, 0.0107),
        "anftsmc": (0.0229, 0.0073, 0.0094, 0.0219, 0.0113, 0.0202, 0.0136),
    },
    "EC": {
        "dobftsmc": (1283.6, 386.1, 170.0, 47.9, 71.4, 16.3, 0.7),
        "ftsmc": (1311.5, 571.2, 269.4, 86.4, 76.3, 18.1, 1.6),
        "anftsmc": (1511.0, 671.5, 317.1, 102.6, 80.3, 18.7, 1.8),
    },
}
TABLE_OF = {"IAE": ("Table 4", "iae", "rad s"), "ITAE": ("Table 5", "itae", "rad s^2"),
            "EC": ("Table 6", "energy", "N^2 m^2 s")}  # fmt: skip


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _j(da: xr.DataArray, j: int) -> xr.DataArray:
    """Component j (0-based) of a logged vector signal."""
    return da.isel({f"{da.name}_component": j})


# ----------------------------------------------------------------------------- observer
def observer_settling(ds: xr.Dataset, band: float) -> np.ndarray:
    """Settling time of |e_d| into ``band`` per trial (NaN: never stays inside)."""
    return np.asarray(settling_time(ds.e_d, band=band), dtype=float)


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


def observer_claims(
    ds4: xr.Dataset, ds5: xr.Dataset, v4: dict, v5: dict
) -> tuple[list[Claim], pd.DataFrame]:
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
    table = pd.DataFrame(rows)
    obs = StandaloneObserver()
    sig0 = float(ds4.x_true.isel(trial=0, time=0))
    bound = max(obs.bound(abs(sig0 - float(x))) for x in v4["x_hat0s"])
    main = table[table.band == OBS_BANDS[0]]
    r4 = main[main.figure == "Fig. 4"]["settling [s]"].to_numpy()
    r5 = main[main.figure == "Fig. 5"]["settling / T_d"].to_numpy()
    s5 = main[main.figure == "Fig. 5"]["settling [s]"].to_numpy()
    fine = table[table.band == OBS_BANDS[1]]["settling / T_d"].to_numpy()
    claims = [
        Claim(
            "The observer settles before T_d from every initial state",
            "Sec. 4.1, Fig. 4",
            float(np.nanmax(r4)) if np.isfinite(r4).all() else "a run never settles",
            f"< T_d = {T_d4:g} s",
            bool(np.isfinite(r4).all() and (r4 < T_d4).all()),
            "s",
            f"largest of six settling times of |e_d| into {OBS_BANDS[0]:g}; eq. (28) bound with "
            f"exact y_d' for the largest |e_d(0)|: {bound:.3f} s; into {OBS_BANDS[1]:g}: see "
            "the table",
        ),
        Claim(
            "The settling time is about the same whatever the initial state",
            "Sec. 4.1, Fig. 4",
            float(np.ptp(r4)),
            "approximately the same",
            bool(np.ptp(r4) < 0.25 * T_d4),
            "s",
            f"spread (max - min) of the six settling times; rule: < T_d/4; range "
            f"{np.min(r4):.3f}-{np.max(r4):.3f} s",
        ),
        Claim(
            "The observer settles before each predefined T_d in {0.5, 1.5, 3, 5, 8, 10} s",
            "Sec. 4.1, Fig. 5",
            float(np.nanmax(r5)) if np.isfinite(r5).all() else "a run never settles",
            "< 1",
            bool(np.isfinite(r5).all() and (r5 < 1).all()),
            "x T_d",
            f"largest settling / T_d over the six T_d (band {OBS_BANDS[0]:g}); all twelve runs "
            f"into {OBS_BANDS[1]:g}: largest ratio {np.nanmax(fine):.3f}"
            + ("" if np.isfinite(fine).all() else " (a run never enters the finer band)"),
        ),
        Claim(
            "The larger T_d, the longer the observer takes",
            "Sec. 4.1, Fig. 5",
            " < ".join(f"{x:.2f}" for x in s5),
            "increasing",
            bool(np.all(np.diff(s5) > 0)),
            "s",
            "settling times in the order T_d = 0.5 .. 10 s",
        ),
    ]
    return claims, table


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


def ranking_claims(df: pd.DataFrame) -> list[Claim]:
    claims = []
    for metric, (table, _, unit) in TABLE_OF.items():
        sub = df[df.metric == metric]
        wins, losses = [], []
        for j in range(7):
            s = sub[sub.joint == f"q{j + 1}"].set_index("controller").ours
            best = s.idxmin()
            (wins if best == "DOBFTSMC" else losses).append(f"q{j + 1} ({best} lowest)")
        pub_ok = all(
            PUBLISHED[metric]["dobftsmc"][j]
            < min(PUBLISHED[metric]["ftsmc"][j], PUBLISHED[metric]["anftsmc"][j])
            for j in range(7)
        )
        claims.append(
            Claim(
                f"DOBFTSMC has the lowest {metric} on every joint",
                f"Sec. 4.2, {table}",
                f"{len(wins)}/7 joints",
                "7/7 joints" + ("" if pub_ok else " (not so in the printed table itself)"),
                len(wins) == 7,
                unit,
                "holds on "
                + (", ".join(w.split()[0] for w in wins) or "no joint")
                + "; not on "
                + (", ".join(losses) or "none"),
            )
        )
    return claims


def tracking_claims(
    runs: dict[str, xr.Dataset], values: dict, f_true: np.ndarray
) -> tuple[list[Claim], pd.DataFrame]:
    rows = []
    for name, ds in runs.items():
        for band in TRACK_BANDS:
            per_joint = np.asarray(settling_time(ds.e, band=band), dtype=float)
            rows.append({"controller": LABELS[name], "band [rad]": band,
                         "max over joints of |e1i| settling [s]": float(np.max(per_joint)),
                         "||e1|| settling [s]": float(settling_time(ds.e, band=band, norm=True)),
                         "||e1|| at t_f [rad]": float(np.linalg.norm(ds.e.values[-1])),
                         "peak |u| [N m]": float(np.nanmax(np.abs(ds.u.values)))})  # fmt: skip
    table = pd.DataFrame(rows)
    dob = table[(table.controller == "DOBFTSMC")]
    t_dob = float(
        dob[dob["band [rad]"] == TRACK_BANDS[0]]["max over joints of |e1i| settling [s]"].iloc[0]
    )
    t_dob_fine = float(
        dob[dob["band [rad]"] == TRACK_BANDS[1]]["max over joints of |e1i| settling [s]"].iloc[0]
    )
    main = table[table["band [rad]"] == TRACK_BANDS[0]].set_index("controller")[
        "||e1|| settling [s]"
    ]
    ds = runs["dobftsmc"]
    t = ds.time.values
    e_f = np.linalg.norm(f_true - ds.f_hat.values, axis=-1)
    f_scale = float(np.nanmax(np.linalg.norm(f_true[t > 0.5], axis=-1)))
    t_obs = float(settling_time(e_f, t, band=0.1 * f_scale))
    T_d = float(values["dobftsmc.T_d"])
    below = np.nonzero(ds.norm_s.values < 1)[0]
    t_cross = float(t[below[0]]) if below.size else float("nan")
    u = np.abs(ds.u.values)
    early, late = float(u[t <= 0.5].max()), float(u[t >= 1.0].max())
    claims = [
        Claim(
            "DOBFTSMC accomplishes the tracking in about 1.2 s",
            "Sec. 4.2, Fig. 6",
            t_dob,
            1.2,
            bool(0.6 <= t_dob <= 1.8),
            "s",
            f"time after which every |e1i| stays within {TRACK_BANDS[0]:g} rad (into "
            f"{TRACK_BANDS[1]:g} rad: {t_dob_fine:.3f} s); rule: within a factor 1.5 of 1.2 s. "
            "Our q_d and e1(0) are not Ref. [43]'s",
        ),
        Claim(
            "The observer reconstructs the lumped uncertainty within a short time",
            "Sec. 4.2, Fig. 7",
            t_obs,
            f"extremely short (T_d = {T_d:g} s)",
            bool(t_obs <= T_d),
            "s",
            f"time after which ||f_true - f_hat|| stays within 10 % of max ||f_true|| over "
            f"t > 0.5 s ({f_scale:.3g} rad/s^2); rule: <= T_d; f_true of eq. (10) from the "
            "logged q, q', u_applied, d and the true plant. At t = "
            f"{t_cross:.3f} s ||s|| crosses 1, eq. (38)'s exponents and N(s) switch, u jumps "
            "and so does f_dis (its dH q'' term): the estimate catches up after that kick",
        ),
        Claim(
            "All three controllers converge in finite time",
            "Sec. 4.2, Figs. 6, 8, 9",
            ", ".join(f"{k} {v:.3f} s" for k, v in main.items()),
            "all converge",
            bool(np.isfinite(main.to_numpy()).all()),
            "",
            f"settling of ||e1|| into {TRACK_BANDS[0]:g} rad",
        ),
        Claim(
            "DOBFTSMC converges faster than FTSMC and ANFTSMC",
            "Sec. 4.2, Fig. 10",
            float(main["DOBFTSMC"]),
            "fastest",
            bool(main["DOBFTSMC"] < min(main["FTSMC"], main["ANFTSMC"])),
            "s",
            f"||e1|| into {TRACK_BANDS[0]:g} rad: "
            + ", ".join(f"{k} {v:.3f} s" for k, v in main.items()),
        ),
        Claim(
            "The control input is comparatively large at the beginning",
            "Sec. 4.3, Figs. 6(d), 14",
            early / late,
            "large at first",
            bool(early > 2 * late),
            "x",
            f"peak |u_i| over t <= 0.5 s ({early:.3g} N m) / over t >= 1 s ({late:.3g} N m); "
            "rule: > 2",
        ),
    ]
    return claims, table


def montecarlo_claims(ds: xr.Dataset, e2: np.ndarray) -> tuple[list[Claim], pd.DataFrame]:
    t = ds.time.values
    n1 = np.linalg.norm(ds.e.values, axis=-1)  # (trial, time)
    n2 = np.linalg.norm(e2, axis=-1)
    status = np.array([str(s) for s in ds.exit_status.values])
    std1, std2 = np.nanstd(n1, axis=0), np.nanstd(n2, axis=0)
    i1 = int(np.nanargmax(std1))
    end = t >= t[-1] - 1.0
    final = float(np.nanmax(n1[:, end]))
    table = pd.DataFrame(
        {
            "quantity": [
                "trials completed",
                "max_t std over trials of ||e1|| [rad]",
                "time of that max [s]",
                "||e1(0)|| [rad]",
                "max_t std over trials of ||e2|| [rad/s]",
                "max over trials of ||e1|| in the last 1 s [rad]",
                "spread of ||e1|| settling into 1e-2 rad (max - min) [s]",
            ],
            "value": [
                f"{int((status == 'completed').sum())}/{len(status)}",
                float(std1[i1]),
                float(t[i1]),
                float(n1[0, 0]),
                float(np.nanmax(std2)),
                final,
                float(np.ptp(np.asarray(settling_time(n1.T, t, band=1e-2)))),
            ],
        }
    )
    claims = [
        Claim(
            "Every Monte Carlo trial stays on track (masses +-10 %, Weierstrass disturbance)",
            "Sec. 4.3, Figs. 11-12",
            final,
            "stable tracking",
            bool((status == "completed").all() and final < 1e-2),
            "rad",
            f"max over {len(status)} trials of ||e1|| over the last 1 s; rule: < 1e-2 rad and "
            "no trial stopped",
        ),
        Claim(
            "The error curves of the trials nearly coincide",
            "Sec. 4.3, Figs. 11-12",
            float(std1[i1]),
            "almost coincident",
            bool(std1[i1] <= 0.05 * n1[0, 0]),
            "rad",
            f"max over time of the std over trials of ||e1|| (at t = {t[i1]:.3f} s); rule: "
            f"<= 5 % of ||e1(0)|| = {n1[0, 0]:.3f} rad; ||e2||: {np.nanmax(std2):.3g} rad/s",
        ),
    ]
    return claims, table


# ----------------------------------------------------------------------------- driver
def _mc_true_params(ds: xr.Dataset, values: dict) -> list:
    return [sc.plant_params({**values, **json.loads(str(s))}) for s in ds["sample"].values]


N_RUNS = 2 + len(CONTROLLERS) + 1  # runs per reproduction (the Monte Carlo is one)


def reproduce(out_dir: Path, runs: Runs | None = None, claims_trials: int = 0) -> Summary:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = runs or Runs("space-manipulator")
    rdir = out / "runs"
    walls: dict[str, float] = {}

    def timed(key: str, fn: Any) -> Any:
        t0 = time.perf_counter()
        res = fn()
        walls[key] = time.perf_counter() - t0
        return res

    r4 = timed("fig4", lambda: runs.run("space-manipulator/fig4", None, {}, rdir / "fig4"))
    r5 = timed("fig5", lambda: runs.run("space-manipulator/fig5", None, {}, rdir / "fig5"))
    arm = {
        c: timed(f"tables4-6 {c}", lambda c=c: runs.run("space-manipulator/tables4-6", c, {},
                                                        rdir / "tables4-6" / c))
        for c in CONTROLLERS
    }  # fmt: skip
    ds_mc = timed(f"montecarlo ({MC_TRIALS} trials)", lambda: runs.montecarlo(
        "space-manipulator/montecarlo", MC_TRIALS, rdir / "montecarlo", seed=0, chunk=MC_TRIALS,
        batch=15, scheduler="synchronous"))  # fmt: skip
    runs.stage("writing", "f_true, figures and tables")
    v_arm = arm["dobftsmc"].values
    v_mc = resolve(sc.MONTECARLO, "dobftsmc", {})
    ds_dob = arm["dobftsmc"].dataset
    f_true = timed("f_true tables", lambda: f_true_of(ds_dob, [sc.plant_params(v_arm)], v_arm))
    f_true_mc = timed("f_true montecarlo",
                      lambda: f_true_of(ds_mc, _mc_true_params(ds_mc, v_mc), v_mc))  # fmt: skip
    e2_mc = e2_of(ds_mc, v_mc)

    # numbers and claims
    c_obs, obs_table = observer_claims(r4.dataset, r5.dataset, r4.values, r5.values)
    arm_ds = {c: r.dataset for c, r in arm.items()}
    c_trk, trk_table = tracking_claims(arm_ds, v_arm, f_true)
    t46 = tables_frame({c: r.metrics for c, r in arm.items()})
    c_rank = ranking_claims(t46)
    c_mc, mc_table = montecarlo_claims(ds_mc, e2_mc)
    claims = c_obs + c_trk[:1] + c_trk[1:2] + c_rank + c_trk[2:] + c_mc
    claims_frame(claims).to_csv(out / "claims.csv", index=False)
    for metric, (table, _, _) in TABLE_OF.items():
        t46[t46.metric == metric].drop(columns="unit").to_csv(
            out / f"{table.lower().replace(' ', '')}_{metric.lower()}.csv", index=False
        )
    t46.to_csv(out / "tables4-6.csv", index=False)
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
    _document(out, claims, t46, obs_table, trk_table, mc_table, walls, v_arm, v_mc, runs.loaded)
    assert all(p.exists() for p in figs)
    return Summary(PAPER, claims, out)


def _document(
    out: Path,
    claims: list[Claim],
    t46: pd.DataFrame,
    obs_table: pd.DataFrame,
    trk_table: pd.DataFrame,
    mc_table: pd.DataFrame,
    walls: dict[str, float],
    v_arm: dict,
    v_mc: dict,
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
    doc.table(claims_frame(claims))
    doc.heading("Sec. 4.1: the predefined-time observer (Figs. 4-5)")
    for name, cap in (
        ("fig4.png", "Fig. 4: six initial states, T_d = 1 s"),
        ("fig5.png", "Fig. 5: six predefined times from x_hat(0) = 2"),
        ("fig4-5_settling_vs_Td.png", "Measured settling time against T_d"),
    ):
        doc.image(name, cap)  # fmt: skip
    doc.table(obs_table)
    doc.heading("Sec. 4.2: tracking (Figs. 6-10)")
    for name, cap in (
        ("fig6.png", "Fig. 6: DOBFTSMC"),
        ("fig7.png", "Fig. 7: f_hat vs f_true"),
        ("fig8.png", "Fig. 8: FTSMC"),
        ("fig9.png", "Fig. 9: ANFTSMC"),
        ("fig10.png", "Fig. 10: error norms"),
    ):
        doc.image(name, cap)  # fmt: skip
    doc.table(trk_table)
    for metric, (table, _, unit) in TABLE_OF.items():
        doc.heading(f"{table}: {metric} [{unit}] (ours, paper, ratio ours/paper)", 3)
        doc.table(wide_table(t46, metric))
    doc.text(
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
        "dropped terms are bounded by 2.7e-3 in amplitude). Run by analysis.montecarlo."
        "run_montecarlo (synchronous scheduler, one vmap program of 15 lanes). The same run: "
        "fixedtime montecarlo space-manipulator/montecarlo --trials 30."
    )
    for name, cap in (
        ("fig11.png", "Fig. 11: e1, all trials"),
        ("fig12.png", "Fig. 12: e2"),
        ("fig13.png", "Fig. 13: f_hat (solid) vs f_true (dashed)"),
        ("fig14.png", "Fig. 14: control torques"),
    ):
        doc.image(name, cap)  # fmt: skip
    doc.table(mc_table)
    if loaded:  # runtimes.json keeps the simulated run's numbers
        doc.heading(f"Runtimes of this render (wall; loaded from runs/: {', '.join(loaded)})")
    else:
        doc.heading("Runtimes (wall, incl. compilation)")
    doc.bullets([f"{k}: {v:.1f} s" for k, v in walls.items()])
    doc.write(out)
    if not loaded:
        (out / "runtimes.json").write_text(json.dumps(walls, indent=2) + "\n")
