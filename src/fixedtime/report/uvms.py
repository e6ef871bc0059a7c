"""The UVMS paper's reproduction (uvms-ftdo-ismc) as data: the three-IC study, Table 3 with
its baselines, a Monte Carlo study beyond the paper, and the fixed-time sweeps.

Runs: ``ics`` (FTDO-ISMC, IC1-IC3 batched, split into ``ic1``-``ic3``), ``t3-<controller>``
(Table 3 from IC1), ``t3-<baseline>-sign`` (the baselines with sign(s)), ``mc-<controller>``
(uvms/montecarlo) and ``sweep`` (settling against the initial size, by
:mod:`fixedtime.analysis.reaching` and :func:`~fixedtime.analysis.settling.verify_bound`).
The claims are in :mod:`fixedtime.report.uvms_claims`, the prose in ``templates/uvms.md.j2``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import xarray as xr  # noqa: E402

from fixedtime.analysis.metrics import iae, sign_changes_per_second, total_variation  # noqa: E402
from fixedtime.analysis.reaching import (  # noqa: E402
    ftdo_estimation_settling,
    ismc_sliding_settling,
)
from fixedtime.analysis.settling import verify_bound  # noqa: E402
from fixedtime.disturbances.uvms import UvmsDisturbance  # noqa: E402
from fixedtime.report import uvms_claims as uc  # noqa: E402
from fixedtime.report.claims import Run, TrialRun  # noqa: E402
from fixedtime.report.paper import Paper, PaperRun, Reproduction, Table  # noqa: E402
from fixedtime.report.registry import register_paper  # noqa: E402
from fixedtime.report.signals import inf_norm  # noqa: E402
from fixedtime.report.spread import RunSpec  # noqa: E402
from fixedtime.report.uvms_claims import IC_NAMES, METRICS, NAMES, OBS_BAND, checks  # noqa: E402

ICS, TABLE3 = "uvms/ics", "uvms/table3"
CHATTER_FROM = 5.0  # s: after every transient
AXES = ("x", "y", "z")
# Table 3 (L140-L144) exactly: controller -> metric -> (x, y, z)
PUBLISHED = {
    "ftdo-ismc": {"IAE": (0.142, 0.118, 0.095), "ITAE": (0.851, 0.712, 0.573)},
    "ntsmc": {"IAE": (0.381, 0.402, 0.355), "ITAE": (3.112, 3.245, 2.987)},
    "bsmc": {"IAE": (0.523, 0.487, 0.511), "ITAE": (5.234, 4.876, 5.102)},
}
UNITS = {"IAE": "m s", "ITAE": "m s^2"}
# beyond the paper: uvms/montecarlo, true plant x U(0.8, 1.2), random phases,
# each controller on the same trials (one seed), the controllers on the nominal model
MC_SCENARIO, MC_TRIALS, MC_SEED = "uvms/montecarlo", 8, 10
MC = {"seed": MC_SEED, "scheduler": "synchronous"}

RUNS: dict[str, PaperRun] = {
    "ics": PaperRun(scenario=ICS, controller="ftdo-ismc", directory="ics/ftdo-ismc"),
    **{
        f"t3-{c}": PaperRun(scenario=TABLE3, controller=c, directory=f"table3/{c}", spread=True)
        for c in NAMES
    },
    # sensitivity: the baselines with sign(s) instead of the boundary layer
    **{
        f"t3-{c}-sign": PaperRun(
            scenario=TABLE3,
            controller=c,
            directory=f"table3-sign/{c}",
            overrides={f"{c}.switching": "sign"},
        )
        for c in ("ntsmc", "bsmc")
    },
    **{
        f"mc-{c}": PaperRun(
            scenario=MC_SCENARIO,
            controller=c,
            directory=f"montecarlo/{c}",
            trials=MC_TRIALS,
            options=MC,
        )
        for c in NAMES
    },
}
# over the claims distribution each initial state is a run of its own
IC_SPREAD = {n: RunSpec(ICS, "ftdo-ismc", {"case": k + 1}) for k, n in enumerate(IC_NAMES)}


# ----------------------------------------------------------------------------- derived runs
def split_ics(run: Run) -> dict[str, TrialRun]:
    """The batched ``uvms/ics`` run as one :class:`TrialRun` per initial state."""
    return {n: TrialRun(run.dataset.isel(trial=k), run.values) for k, n in enumerate(IC_NAMES)}


def sliding_sweep(
    values: Mapping[str, Any],
    e1_0: tuple[float, ...] = uc.SWEEP,
    band: float = uc.SWEEP_BAND,
    t_final: float = 60.0,
    dt: float = 1e-3,
) -> np.ndarray:
    """Settling of |e1| into ``band`` from each e1(0) of ``e1_0`` of a run's FTDO-ISMC
    (smallest diagonal gains; :func:`~fixedtime.analysis.reaching.ismc_sliding_settling`)."""
    gains = {k: float(min(values[f"ftdo-ismc.{k}"])) for k in ("beta1", "beta2", "k1", "k2", "k3")}
    powers = {k: values[f"ftdo-ismc.{k}"] for k in ("alpha1", "alpha2", "mu1", "mu2")}
    return ismc_sliding_settling(e1_0, **gains, **powers, band=band, t_final=t_final, dt=dt)


def observer_sweep(
    values: Mapping[str, Any],
    eps0: tuple[float, ...] = uc.OBS_SWEEP,
    band: float = OBS_BAND,
    t_final: float = 5.0,
    dt: float = 1e-4,
) -> np.ndarray:
    """Time for |z2 - d| into ``band`` from z2(0) - d(0) = -eps0 of a run's FTDO on L134's
    steepest channel, largest sup |d'| (:mod:`fixedtime.analysis.reaching`)."""
    dist = UvmsDisturbance()
    a, w, ph = (np.asarray(v, float) for v in (dist.amplitude, dist.frequency, dist.phase))
    i = int(np.argmax(a * w))
    names = ("kappa1", "kappa2", "kappa3", "kappa4", "kappa_cross")
    gains = {k: float(values[f"ftdo-ismc.{k}"][i]) for k in names}
    powers = {k: float(values[f"ftdo-ismc.{k}"]) for k in ("gamma1", "gamma2")}
    return ftdo_estimation_settling(
        eps0, **gains, **powers, amplitude=a[i], frequency=w[i], phase=ph[i],
        band=band, t_final=t_final, dt=dt,
    )  # fmt: skip


def sweep_run(values: Mapping[str, Any]) -> TrialRun:
    """The ``sweep`` run of the fixed-time checks: settling of e1 (sliding), s (reaching,
    worst direction per magnitude) and z2 - d (observer) against their initial sizes; the
    reaching verify_bound result's maximum and label in its attributes."""
    res = verify_bound(uc.reaching_system(values))
    reach = np.asarray(res["settling_times"], float)
    key = np.round(np.log10(reach[:, 0]), 9)  # one magnitude, many directions (ulp apart)
    groups = np.unique(key)
    worst = np.array([reach[key == g, 1].max() for g in groups])
    ds = xr.Dataset(
        {
            "settle": ("settle_x0", sliding_sweep(values)),
            "reach": ("reach_x0", worst),
            "obs": ("obs_x0", observer_sweep(values)),
        },
        coords={
            "settle_x0": np.asarray(uc.SWEEP),
            "reach_x0": 10.0**groups,
            "obs_x0": np.asarray(uc.OBS_SWEEP),
        },
        attrs={"reach_max": res["max_settling_time"], "reach_label": res["label"]},
    )
    return TrialRun(ds, values)


def derived(got: Mapping[str, Any]) -> dict[str, Any]:
    """The three initial states split out of ``ics``, and ``sweep``."""
    return {**split_ics(got["ics"]), "sweep": sweep_run(got["ics"].values)}


# ----------------------------------------------------------------------------- figures
def _grid(title: str) -> tuple[plt.Figure, np.ndarray]:
    fig, axes = plt.subplots(3, 2, figsize=(9, 7), sharex=True)
    fig.suptitle(title)
    return fig, axes


def _finish(axes: np.ndarray, names: tuple[str, ...], prefix: str = "") -> None:
    for j, ax in enumerate(axes.T.ravel()):
        ax.set_ylabel(f"{prefix}{names[j]}")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")


DOF = ("x", "y", "z", "psi", "theta1", "theta2")


def figure_path(ds: xr.Dataset) -> plt.Figure:
    fig = plt.figure(figsize=(7, 5.5))
    ax = fig.add_subplot(projection="3d")
    des = ds.eta_des.isel(trial=0).values
    ax.plot(des[:, 0], des[:, 1], des[:, 2], "k--", lw=1.5, label="desired helix (L133)")
    for k in range(ds.sizes["trial"]):
        p = ds.ee_position.isel(trial=k).values
        ax.plot(p[:, 0], p[:, 1], p[:, 2], lw=1, label=f"IC{k + 1}")
        ax.scatter(*p[0], s=15)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=8)
    ax.set_title("End-effector path, three initial states (implied by L136)")
    return fig


def figure_components(ds: xr.Dataset, var: str, ylabel: str, title: str) -> plt.Figure:
    fig, axes = _grid(title)
    for j, ax in enumerate(axes.T.ravel()):
        for k in range(ds.sizes["trial"]):
            ax.plot(ds.time, ds[var].isel(trial=k)[:, j], lw=1, label=f"IC{k + 1}")
    _finish(axes, DOF, f"{ylabel}_")
    return fig


def figure_observer(ds: xr.Dataset) -> plt.Figure:
    fig, axes = _grid("Disturbance d against the FTDO estimate z2 (IC3; implied by L137)")
    d = ds.isel(trial=2)
    for j, ax in enumerate(axes.T.ravel()):
        ax.plot(d.time, d.d_lumped[:, j], "k", lw=1.5, label="d (true, lumped)")
        ax.plot(d.time, d.z2[:, j], "C1--", lw=1, label="z2 (FTDO)")
    _finish(axes, DOF, "d_")
    return fig


def figure_tau(runs: Mapping[str, Run]) -> plt.Figure:
    fig, axes = _grid("Control input tau [N, N m], Table 3 run (IC1); clipped to +-200 for forces")
    for c, label in NAMES.items():
        u = runs[f"t3-{c}"].dataset.u
        for j, ax in enumerate(axes.T.ravel()):
            ax.plot(u.time, u[:, j], lw=0.8, label=label)
    for ax in axes.T.ravel()[:4]:
        ax.set_ylim(-200, 200)
    _finish(axes, ("X (surge)", "Y (sway)", "Z (heave)", "N (yaw)", "tau1", "tau2"))
    return fig


def figure_s(ds: xr.Dataset) -> plt.Figure:
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for k in range(ds.sizes["trial"]):
        ax.semilogy(ds.time, inf_norm(ds.s.isel(trial=k)) + 1e-12, lw=1, label=f"IC{k + 1}")
    ax.axhline(uc.S_TOL, color="k", ls=":", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|s|_inf")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("Integral sliding variable s (L71)")
    return fig


def figure_sweep(sweep: xr.Dataset) -> plt.Figure:
    fig, ax = plt.subplots(figsize=(7, 3.8))
    ax.loglog(sweep.settle_x0, sweep.settle, "o-", label=f"e1 into {uc.SWEEP_BAND:g} m (sliding)")
    ax.loglog(sweep.reach_x0, sweep.reach, "s-", ms=3, label="s to 0 (reaching), worst direction")
    ax.loglog(sweep.obs_x0, sweep.obs, "^-", ms=3, label=f"|z2 - d| into {OBS_BAND:g} (observer)")
    ax.set_xlabel("initial size |e1(0)| [m], |s(0)| or |z2(0) - d(0)| [m/s^2]")
    ax.set_ylabel("time [s]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title("Fixed-time or not: settling against initial size")
    return fig


def _ics(r: Reproduction) -> xr.Dataset:
    return r.runs["ics"].dataset


FIGURES = {
    "fig_path.png": lambda r: figure_path(_ics(r)),
    "fig_e1.png": lambda r: figure_components(
        _ics(r), "e", "e1", "Position errors e1 = eta - eta_d"
    ),
    "fig_e2.png": lambda r: figure_components(_ics(r), "e_dot", "e2", "Velocity errors e2"),
    "fig_d_z2.png": lambda r: figure_observer(_ics(r)),
    "fig_tau.png": lambda r: figure_tau(r.runs),
    "fig_s.png": lambda r: figure_s(_ics(r)),
    "fig_sweep.png": lambda r: figure_sweep(r.runs["sweep"].dataset),
}


# ----------------------------------------------------------------------------- tables
def table3_frame(got: Mapping[str, Run]) -> pd.DataFrame:
    """Table 3: IAE and ITAE of e_x, e_y, e_z per controller, ours beside the published."""
    rows = []
    for m, (c, label) in ((m, item) for m in METRICS for item in NAMES.items()):
        ours = uc.position_metric(got[f"t3-{c}"], m)
        for i, ax in enumerate(AXES):
            pub, v = PUBLISHED[c][m][i], float(ours[i])
            rows.append(
                dict(metric=m, axis=ax, controller=label, ours=v, published=pub, ratio=v / pub)
            )
    return pd.DataFrame(rows)


def sign_frame(got: Mapping[str, Run]) -> pd.DataFrame:
    """The baselines' IAE and ITAE with sat(s/0.05) and with sign(s)."""
    rows = []
    for c in ("ntsmc", "bsmc"):
        for sw, name in (("sat (default)", f"t3-{c}"), ("sign", f"t3-{c}-sign")):
            row: dict[str, Any] = {"controller": NAMES[c], "switching": sw}
            for m in METRICS:
                v = uc.position_metric(got[name], m)
                row.update({f"{m} {ax} [{UNITS[m]}]": float(v[i]) for i, ax in enumerate(AXES)})
            rows.append(row)
    return pd.DataFrame(rows)


def consistency_frame(got: Mapping[str, Run]) -> pd.DataFrame:
    """ITAE / IAE of every cell (the time centre of |e|), published and ours; and the
    least mean |e| over [4.5, 20] s the published numbers imply: ITAE <= 4.5 IAE +
    15.5 int_4.5^20 |e|, the mean over the 15.5 s."""
    rows = []
    for c, label in NAMES.items():
        run = got[f"t3-{c}"]
        ours = uc.position_metric(run, "ITAE") / uc.position_metric(run, "IAE")
        for i, ax in enumerate(AXES):
            pub_iae, pub_itae = PUBLISHED[c]["IAE"][i], PUBLISHED[c]["ITAE"][i]
            rows.append(
                {
                    "controller": label,
                    "axis": ax,
                    "published ITAE/IAE [s]": pub_itae / pub_iae,
                    "ours ITAE/IAE [s]": float(ours[i]),
                    "published ITAE - 4.5 IAE [m s^2]": pub_itae - 4.5 * pub_iae,
                    "implied mean |e| on [4.5, 20] s, at least [mm]": 1e3
                    * max(pub_itae - 4.5 * pub_iae, 0.0)
                    / 15.5**2,
                }
            )
    return pd.DataFrame(rows)


def montecarlo_frame(trials: Mapping[str, xr.Dataset]) -> pd.DataFrame:
    """Per controller over the Monte Carlo trials: IAE of e_x, e_y, e_z (mean, sd), the worst
    |e_xyz| after 10 s and, for FTDO-ISMC, the worst |z2 - d_lumped| after 1 s."""
    rows = []
    for c, ds in trials.items():
        e = ds.e.isel(e_component=slice(0, 3))
        v = np.asarray(iae(e).transpose("trial", ...).values, float)
        row: dict[str, Any] = {"controller": NAMES[c], "trials": int(ds.sizes["trial"])}
        for i, ax in enumerate(AXES):
            row[f"IAE {ax} mean [m s]"] = float(v[:, i].mean())
            row[f"IAE {ax} sd [m s]"] = float(v[:, i].std(ddof=1)) if len(v) > 1 else math.nan
        row["max |e_xyz| after 10 s [m]"] = float(np.abs(e.sel(time=slice(10.0, None))).max())
        if "z2" in ds:
            err = np.abs(ds.z2 - ds.d_lumped.values).sel(time=slice(1.0, None))
            row["max |z2 - d_lumped| after 1 s"] = float(err.max())
            row["max |d_lumped - d| (mismatch)"] = float(np.abs(ds.d_lumped - ds.d.values).max())
        rows.append(row)
    return pd.DataFrame(rows)


def chattering_frame(got: Mapping[str, Run]) -> pd.DataFrame:
    """Total variation and sign changes of tau after :data:`CHATTER_FROM`, and its peak."""
    rows = []
    for name in ("t3-ftdo-ismc", "t3-ntsmc", "t3-bsmc", "t3-ntsmc-sign", "t3-bsmc-sign"):
        u = got[name].dataset.u
        tv = total_variation(u, t_start=CHATTER_FROM).sum()
        changes = sign_changes_per_second(u, t_start=CHATTER_FROM).max()
        rows.append(
            {
                "run": name[3:],
                f"TV of tau after {CHATTER_FROM:g} s [N, N m]": float(tv),
                "sign changes of tau [1/s] (worst channel)": float(changes),
                "peak |tau| [N, N m]": float(np.abs(u).max()),
            }
        )
    return pd.DataFrame(rows)


def settling_frame(runs: Mapping[str, Run]) -> pd.DataFrame:
    """Per initial state: e1 and e2 into each band, s to the surface, z2 to d, |e1(0)|."""
    rows = []
    for n in IC_NAMES:
        r = runs[n]
        row: dict[str, Any] = {"IC": n.upper()}
        for band in uc.BANDS:
            row[f"e1 into {band:g} [s]"] = uc.settle(r, band, "e")
            row[f"e2 into {band:g} [s]"] = uc.settle(r, band, "e_dot")
        row["|s|_inf <= 1e-3 [s]"] = uc.reach_time(r)
        row["|z2 - d|_inf <= 0.05 [s]"] = uc.observer_time(r)
        row["|e1(0)|_inf [m, rad]"] = float(inf_norm(r.dataset.e)[0])
        rows.append(row)
    return pd.DataFrame(rows)


def bounds_frame(runs: Mapping[str, Run]) -> pd.DataFrame:
    """The theorem's three phases: its bounds against the measured maxima."""
    sys, sw = uc.reaching_system(runs["ics"].values), runs["sweep"].dataset
    rows = {
        "T_s,max as printed (L96 lambda3, Lemma 1) [s]": sys.bound(),
        "T_s,max corrected, lambda3 x n^((1-mu2)/2), n = 6 [s]": sys.corrected_bound(),
        "exact per-axis supremum, int_0^inf ds / (k1 s + k2 s^mu1 + k3 s^mu2) [s]": (
            sys.exact_supremum()
        ),
        "measured max reaching time, |s(0)| in 1e-6..1e6, 10 directions in R^6 [s]": (
            sw.attrs["reach_max"]
        ),
        "verify_bound label (printed)": sw.attrs["reach_label"],
        "T_o,max (observer)": "not computable: c1, c2 undefined and the L87-L89 argument "
        "unsound (notes Sec. 3)",
        "measured max observer time, |z2(0) - d(0)| in 1e-2..1e4 m/s^2 [s]": float(
            np.nanmax(sw.obs.values)
        ),
        "T_r (sliding, Lemma 2)": "finite-time only: grows with the initial error (sweep below)",
    }
    return pd.DataFrame({"quantity": list(rows), "value": list(rows.values())})


def _sweep_frame(var: str, x0: str, time: str) -> Callable[[Mapping[str, Run]], pd.DataFrame]:
    """The ``sweep`` run's ``var`` against its initial sizes, columns ``x0`` and ``time``."""

    def frame(runs: Mapping[str, Run]) -> pd.DataFrame:
        sw = runs["sweep"].dataset
        return pd.DataFrame({x0: sw[f"{var}_x0"].values, time: sw[var].values})

    return frame


def _mc_frame(runs: Mapping[str, Run]) -> pd.DataFrame:
    return montecarlo_frame({c: runs[f"mc-{c}"].dataset for c in NAMES})


def _table(key: str, frame: Callable[[Mapping[str, Run]], pd.DataFrame]) -> Table:
    """Table ``key`` of the runs, written as ``<key>.csv``."""
    return Table(key=key, build=lambda r: frame(r.runs), csv=f"{key}.csv")


TABLES = [
    _table(*kf)
    for kf in {
        "ics_settling": settling_frame,
        "table3": table3_frame,
        "table3_consistency": consistency_frame,
        "table3_sign": sign_frame,
        "chattering": chattering_frame,
        "montecarlo": _mc_frame,
        "bounds": bounds_frame,
        "sweep": _sweep_frame("settle", "|e1(0)| [m]", f"e1 into {uc.SWEEP_BAND:g} m [s]"),
        "observer_sweep": _sweep_frame(
            "obs", "|z2(0) - d(0)| [m/s^2]", f"|z2 - d| into {OBS_BAND:g} [s]"
        ),
    }.items()
]


def numbers(r: Reproduction) -> dict[str, Any]:
    """Numbers the prose states: the published FTDO-ISMC ITAE / IAE per axis, the longest
    observer time of the sweep."""
    pub = PUBLISHED["ftdo-ismc"]
    return {
        "published_itae_over_iae": [t / a for t, a in zip(pub["ITAE"], pub["IAE"], strict=True)],
        "observer_max_s": float(np.nanmax(r.runs["sweep"].dataset.obs.values)),
    }


PAPER = register_paper(
    Paper(
        key="uvms",
        paper="uvms-ftdo-ismc",
        title="Reproduction: FTDO-ISMC for UVMS end-effector tracking",
        runs=RUNS,
        checks=checks,
        template="uvms.md.j2",
        figures=FIGURES,
        tables=TABLES,
        published=PUBLISHED,
        derive=numbers,
        derived=derived,
        derived_spread=IC_SPREAD,
        cold_wall_s=197.0,
    )
)
