"""Reproduce the quadrotor paper (quadrotor-ftdob-nftbs): Figs. 3-12, Tables 1, 3, 4, claims.

Every table is written as CSV with columns ``metric, controller, ours, published, ratio``
(ratio = ours / published). Claims are stated in the paper's words and decided by our
numbers; where ours differ, the note says why (our references, disturbances, baseline
gains and differentiator/observer gains are gap-filling choices, none tuned to a published
number).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import xarray as xr  # noqa: E402

from fixedtime.analysis.metrics import (  # noqa: E402
    fraction_at_limit,
    settling_time,
    sign_changes_per_second,
    total_variation,
    windowed_mean_square,
)
from fixedtime.report.claims import (  # noqa: E402
    Check,
    Run,
    RunMap,
    Summary,  # noqa: E402
    TrialRun,
    about,
    at_least,
    at_most,
    claims_frame,
    perturb,
)
from fixedtime.report.document import INDEX_NAV, Document  # noqa: E402
from fixedtime.report.runs import RunSource  # noqa: E402
from fixedtime.report.spread import RunSpec, decide_over  # noqa: E402
from fixedtime.runner import RunResult  # noqa: E402
from fixedtime.scenarios.quadrotor import (  # noqa: E402
    BS_MATCHED,
    RAD2_TO_DEG2,
    model_params,
    position_settling,
)

PAPER = "quadrotor-ftdob-nftbs"
CONTROLLERS = ("pid", "ftpd", "bs", "nftbs", "ftdob-nftbs")  # the paper's five
ALL_CONTROLLERS = (*CONTROLLERS, "pid-matched", "bs-matched")  # + the matched baselines
LABEL = {
    "pid": "PID",
    "ftpd": "FTPD",
    "bs": "BC",
    "nftbs": "NFTBS",
    "ftdob-nftbs": "FTDOB-NFTBS",
    "pid-matched": "PID (matched)",
    "bs-matched": "BC (matched)",
}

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
@dataclass(frozen=True)
class Readings:
    """How the paper's words are read where it gives no number (docs/assumptions.md,
    "Claims" (quadrotor)); change one here and every claim that uses it follows."""

    settle_band: float = 0.05  # m: "very small regions" of Figs. 9b, 12b
    settle_within: float = 2.0  # s: "within 2 s" (the paper's)
    ftdo_band: float = 0.5  # m/s^2: |z_eta3 - Delta_eta| counted as tracking
    ftdo_within: float = 0.5  # s after the failure: "quickly"
    yaw_growth: float = 2.0  # RMS yaw error after / before the failure: "relatively unchanged"
    significant: float = 0.5  # "significantly smaller": at most this ratio of mean squares
    z_skip: float = 2.0  # s after a reference step left out of the z-error peak (Table 4)
    table1_yaw: float = 1.5  # "substantially increase": at least this ratio
    chatter_std: float = 0.05  # N m: std of tau_1 over 6-9 s counted as no chattering


READ = Readings()
PAPER_BASELINES = ("pid", "ftpd", "bs")
MATCHED_BASELINES = ("pid-matched", "ftpd", "bs-matched")  # FTPD: no local linear gain
NFTBS2 = ("nftbs", "ftdob-nftbs")


def _pos(run: Run) -> xr.DataArray:
    return run.dataset["e"].isel(e_component=slice(0, 3))


def _ms_p(run: Run, a: float, b: float) -> float:
    """Eq. 30-31 |e_p|avg over [a, b] (m^2)."""
    r = windowed_mean_square(_pos(run), t_start=a, t_end=b, sum_components=True)
    return float(np.asarray(r.values, float).max()) if r.size else np.nan


def _ms_psi(run: Run, a: float, b: float) -> float:
    """Eq. 31 |e_psi|avg over [a, b] (deg^2)."""
    y = run.dataset["e"].isel(e_component=3)
    return float(windowed_mean_square(y, t_start=a, t_end=b)) * RAD2_TO_DEG2


def _tf(run: Run) -> float:
    return float(run.values["failure_time"])


def _t_end(run: Run) -> float:
    return float(run.dataset.time.values[-1])


def _steps(run: Run) -> list[float]:
    """Reference step times (Table 4; [0] for the smooth reference of Table 3)."""
    return [float(s) for s in run.values.get("step_times", (0.0,))]


def _segments(run: Run, after: float | None = None) -> list[tuple[float, float]]:
    """[step, last sample before the next step) for every reference step (>= ``after``)."""
    t = run.dataset.time.values
    steps = _steps(run)
    ends = [*steps[1:], t[-1] + 1.0]
    out = []
    for a, b in zip(steps, ends, strict=True):
        last = t[t < b - 1e-9]
        if after is not None and a < after:
            continue
        if last.size and last[-1] > a:
            out.append((a, float(last[-1])))
    return out


def _before(run: Run, b: float) -> float:
    """The last sample time before ``b``."""
    t = run.dataset.time.values
    return float(t[t < b - 1e-9][-1])


def _copy_e(dst: Run, src: Run, mask: np.ndarray, comps: slice = slice(0, 3)) -> TrialRun:
    """``dst`` with its error replaced by ``src``'s on the samples ``mask``."""
    e = np.array(dst.dataset["e"].values)
    e[mask, comps] = np.asarray(src.dataset["e"].values)[mask, comps]
    return perturb(dst, e=e)


def _scale_e(run: Run, mask: np.ndarray, comps: slice | int, factor: float) -> TrialRun:
    e = np.array(run.dataset["e"].values)
    e[mask, comps] = factor * e[mask, comps]
    return perturb(run, e=e)


def _after(run: Run, t0: float) -> np.ndarray:
    return run.dataset.time.values >= t0


def _z_peak(run: Run, skip: float) -> float:
    """max |e_z| after the failure, leaving out ``skip`` s after each reference step
    (the step transient itself, which Figs. 9b/12b judge separately)."""
    t = run.dataset.time.values
    keep = t >= _tf(run)
    for s in _steps(run):
        if s >= _tf(run):
            keep &= ~((t >= s) & (t < s + skip))
    ez = np.abs(run.dataset["e"].values[keep, 2])
    return float(ez.max()) if ez.size else np.nan


def _settle_p(run: Run, a: float, b: float, band: float) -> float:
    """Time from ``a`` after which |e_p| stays within ``band`` up to ``b`` (NaN if never)."""
    st = settling_time(_pos(run), band=band, norm=True, t_start=a, t_end=b)
    return float(st)


def _ftdo_recovery(run: Run, band: float) -> float:
    """Time after the failure from which |z_eta3 - Delta_eta| < band until the next
    reference step (or the end); NaN if it never stays."""
    ds = run.dataset
    t = ds.time.values
    t0 = _tf(run)
    nxt = [s for s in _steps(run) if s > t0]
    t1 = nxt[0] if nxt else t[-1] + 1.0
    w = (t >= t0) & (t < t1)
    err = np.linalg.norm(ds["d_hat_eta"].values[w] - ds["d_true_eta"].values[w], axis=1)
    bad = np.nonzero(err >= band)[0]
    if not bad.size:
        return 0.0
    if bad[-1] + 1 >= err.size:
        return np.nan
    return float(t[w][bad[-1] + 1] - t0)


def _delay(run: Run, var: str, seconds: float) -> TrialRun:
    """``var`` delayed by ``seconds`` (held at its first value before)."""
    t = run.dataset.time.values
    x = np.asarray(run.dataset[var].values)
    idx = np.clip(np.searchsorted(t, t - seconds), 0, t.size - 1)
    return perturb(run, **{var: x[idx]})


def _fmt_map(d: Mapping[str, float], unit: str = "") -> str:
    return ", ".join(f"{LABEL.get(k, k)} {v:.3g}{unit}" for k, v in d.items())


def tracking_checks(name: str, fixed_point: bool, r: Readings = READ) -> list[Check]:
    """The Sec. 4.3 claims of one case (Table 3: continuous, Table 4: fixed point); the
    comparative ones once against the matched baselines (the headline) and once against
    the paper-style ones."""
    tag = "t4" if fixed_point else "t3"
    src = "Sec. 4.3 Case 2, Table 4" if fixed_point else "Sec. 4.3 Case 1, Table 3"
    fig = "Fig. 12b" if fixed_point else "Fig. 9b"
    pub = TABLE4_PUBLISHED if fixed_point else TABLE3_PUBLISHED
    n = lambda c: f"{tag}/{c}"  # noqa: E731
    F, N = n("ftdob-nftbs"), n("nftbs")

    def p3(runs: RunMap, c: str) -> float:
        x = runs[n(c)]
        return _ms_p(x, _tf(x), _t_end(x))

    def p2(runs: RunMap, c: str) -> float:
        x = runs[n(c)]
        return _ms_p(x, 5.0, _tf(x))

    checks: list[Check] = []
    for which, base in (("matched", MATCHED_BASELINES), ("paper-style", PAPER_BASELINES)):
        others = (*base, "nftbs")
        vs = f" (vs {which} baselines)"

        def best(runs: RunMap, others=others) -> float:
            return p3(runs, "ftdob-nftbs") / min(p3(runs, c) for c in others)

        def worse_ftdob(runs: RunMap) -> RunMap:  # FTDOB no better than NFTBS after the failure
            x = runs[F]
            return {**runs, F: _copy_e(x, runs[N], _after(x, _tf(x)))}

        checks.append(
            Check(
                claim=f"{name}: FTDOB-NFTBS has the smallest position error after the failure{vs}",
                source=src,
                measure=best,
                rule=at_most(1.0, "smallest: FTDOB / best other < 1", strict=True),
                needs=tuple(n(c) for c in (*others, "ftdob-nftbs")),
                unit="x (FTDOB / best other, e_p3)",
                published=min(pub["e_p3_avg [m^2]"][4] / x for x in pub["e_p3_avg [m^2]"][:4]),
                note=lambda runs, x, o=others: (
                    "e_p3_avg over 10-20 s: "
                    + _fmt_map({c: p3(runs, c) for c in (*o, "ftdob-nftbs")}, " m^2")
                ),
                breaks=worse_ftdob,
                spread=True,
            )
        )

        def before(runs: RunMap, base=base) -> float:
            return max(p2(runs, c) for c in NFTBS2) / min(p2(runs, c) for c in base)

        def nftbs_as_baseline(runs: RunMap, base=base) -> RunMap:  # NFTBS as good as the best
            b = min(base, key=lambda k: p2(runs, k))
            x = runs[N]
            return {**runs, N: _copy_e(x, runs[n(b)], np.ones(x.dataset.time.size, bool))}

        pub_before = max(pub["e_p2_avg [m^2]"][3:]) / min(pub["e_p2_avg [m^2]"][:3])
        checks.append(
            Check(
                claim=f"{name}: before the failure NFTBS and FTDOB-NFTBS beat the baselines{vs}",
                source=src,
                measure=before,
                rule=at_most(r.significant, f"significantly smaller: at most {r.significant:g} x"),
                needs=tuple(n(c) for c in (*base, *NFTBS2)),
                unit="x (worst NFTBS / best baseline, e_p2)",
                published=pub_before,
                note=lambda runs, x, b=base: (
                    "e_p2_avg over 5-10 s: "
                    + _fmt_map({c: p2(runs, c) for c in (*b, *NFTBS2)}, " m^2")
                ),
                breaks=nftbs_as_baseline,
                spread=True,
            )
        )

        def z_of(runs: RunMap, base=base) -> dict[str, float]:
            return {c: _z_peak(runs[n(c)], r.z_skip) for c in base}

        if fixed_point:

            def z_measure(runs: RunMap, z_of=z_of) -> float:  # the baseline farthest from 1 m
                z = np.array(list(z_of(runs).values()))
                return float(z[np.argmax(np.abs(np.log(z)))]) if np.all(z > 0) else np.nan

            z_rule, z_pub = about(1.0, words="around 1 m: 1 m +-25 %"), 1.0
            z_factor = 2.0
            z_what = "m (the baseline's max |e_z| farthest from 1 m)"
        else:

            def z_measure(runs: RunMap, z_of=z_of) -> float:
                return min(z_of(runs).values())

            z_rule = at_least(1.0, "exceeding 1 m (each baseline)", strict=True)
            z_pub, z_factor, z_what = "exceeding 1 m", 0.5, "m (smallest max |e_z|)"

        def better_altitude(runs: RunMap, base=base, k=z_factor) -> RunMap:
            out = dict(runs)
            for c in base:
                x = runs[n(c)]
                out[n(c)] = _scale_e(x, _after(x, _tf(x)), 2, k)
            return out

        checks.append(
            Check(
                claim=f"{name}: after the failure PID, FTPD and BC err along z by "
                + ("around 1 m" if fixed_point else "more than 1 m")
                + vs,
                source=src,
                measure=z_measure,
                rule=z_rule,
                needs=tuple(n(c) for c in base),
                unit=z_what,
                published=z_pub,
                note=lambda runs, x, z_of=z_of: (
                    "max |e_z| after the failure"
                    + (f" (leaving out {r.z_skip:g} s after each step)" if fixed_point else "")
                    + ": "
                    + _fmt_map(z_of(runs), " m")
                ),
                breaks=better_altitude,
                spread=True,
            )
        )
        if not fixed_point:
            five = (*base, *NFTBS2)

            def growth(runs: RunMap, five=five) -> dict[str, float]:
                out = {}
                for c in five:
                    x = runs[n(c)]
                    a = _ms_psi(x, 5.0, _tf(x))
                    out[c] = math.sqrt(_ms_psi(x, _tf(x), _t_end(x)) / a) if a > 0 else np.nan
                return out

            def yaw_grows(runs: RunMap) -> RunMap:  # FTDOB-NFTBS's yaw error triples
                x = runs[F]
                return {**runs, F: _scale_e(x, _after(x, _tf(x)), 3, 3.0 * r.yaw_growth)}

            pg = [
                math.sqrt(a / b)
                for a, b in zip(pub["e_psi3_avg [deg^2]"], pub["e_psi2_avg [deg^2]"], strict=True)
            ]
            checks.append(
                Check(
                    claim=f"{name}: the yaw errors remain relatively unchanged "
                    f"after the failure{vs}",
                    source=src,
                    measure=lambda runs, growth=growth: max(growth(runs).values()),
                    rule=at_most(
                        r.yaw_growth,
                        f"relatively unchanged: no RMS yaw error grows over {r.yaw_growth:g} x",
                    ),
                    needs=tuple(n(c) for c in five),
                    unit="x (largest RMS e_psi after / before)",
                    published=max(pg),
                    note=lambda runs, x, growth=growth, pg=pg: (
                        "sqrt(e_psi3/e_psi2): "
                        + _fmt_map(growth(runs))
                        + f"; the paper's Table 3: {', '.join(f'{v:.2g}' for v in pg)} (its yaw "
                        "errors fall or stay: 'unchanged' read as 'not grown')"
                    ),
                    breaks=yaw_grows,
                    spread=True,
                )
            )

    # the method's own claims
    def ratio(runs: RunMap) -> float:
        q = p3(runs, "ftdob-nftbs") / p3(runs, "nftbs")
        return q if fixed_point else math.sqrt(q)

    def no_better(runs: RunMap) -> RunMap:
        x = runs[F]
        return {**runs, F: _copy_e(x, runs[N], _after(x, _tf(x)))}

    pub_ms = pub["e_p3_avg [m^2]"][4] / pub["e_p3_avg [m^2]"][3]
    if fixed_point:
        rule = at_most(0.5, "less than half (mean square, as the paper's Table 4)", strict=True)
        note = (
            f"ratio of e_p3_avg (mean squares), as the paper's own Table 4 supports "
            f"({pub_ms:.3g}; as RMS it gives {math.sqrt(pub_ms):.2f}, not under half)"
        )
        word, pub_ratio = "less than half", pub_ms
    else:
        rule = about(0.1, words="nearly one tenth, as RMS: 0.1 +-25 %")
        note = (
            f"RMS ratio sqrt(e_p3 FTDOB / e_p3 NFTBS): one tenth is the paper's own Table 3 "
            f"as RMS ({math.sqrt(pub_ms):.3g}; its mean-square ratio is {pub_ms:.2g})"
        )
        word, pub_ratio = "nearly one tenth", math.sqrt(pub_ms)
    checks.append(
        Check(
            claim=f"{name}: FTDOB-NFTBS position error after the failure is {word} of NFTBS's",
            source=src,
            measure=ratio,
            rule=rule,
            needs=(F, N),
            unit="x (FTDOB / NFTBS)",
            published=pub_ratio,
            note=lambda runs, x: (
                note
                + f"; e_p3 FTDOB {p3(runs, 'ftdob-nftbs'):.3g}, NFTBS {p3(runs, 'nftbs'):.3g} m^2"
            ),
            breaks=no_better,
            spread=True,
        )
    )

    def settle(runs: RunMap) -> dict[str, list[float]]:
        out = {}
        for c in NFTBS2:
            x = runs[n(c)]
            segs = _segments(x) if fixed_point else [(0.0, _before(x, _tf(x)))]
            out[c] = [_settle_p(x, a, b, r.settle_band) for a, b in segs]
        return out

    def late(runs: RunMap) -> RunMap:  # an error 3 bands wide held for 3 s after each step
        out = dict(runs)
        for c in NFTBS2:
            x = runs[n(c)]
            t = x.dataset.time.values
            e = np.array(x.dataset["e"].values)
            for a, _ in _segments(x) if fixed_point else [(0.0, _tf(x))]:
                e[(t >= a) & (t < a + 1.5 * r.settle_within), 0] += 3 * r.settle_band
            out[n(c)] = perturb(x, e=e)
        return out

    checks.append(
        Check(
            claim=f"{name}: NFTBS and FTDOB-NFTBS errors converge to very small regions within 2 s"
            + (" of every reference step" if fixed_point else ""),
            source=f"Sec. 4.3, {fig}",
            measure=lambda runs: float(np.max([v for vs in settle(runs).values() for v in vs])),
            rule=at_most(
                r.settle_within, f"|e_p| within {r.settle_band:g} m ('very small') by 2 s"
            ),
            needs=(F, N),
            unit="s (slowest settling)",
            published=r.settle_within,
            note=lambda runs, x: (
                f"|e_p| into {r.settle_band:g} m, from "
                + ("each step until the next" if fixed_point else "t = 0 until the failure")
                + ": "
                + "; ".join(
                    f"{LABEL[c]} " + ", ".join(f"{v:.2f}" for v in vs)
                    for c, vs in settle(runs).items()
                )
                + " s (nan: never inside)"
            ),
            breaks=late,
            spread=True,
        )
    )

    def slow_observer(runs: RunMap) -> RunMap:
        return {**runs, F: _delay(runs[F], "d_hat_eta", 2 * r.ftdo_within)}

    checks.append(
        Check(
            claim=f"Case {2 if fixed_point else 1}: the FTDO quickly tracks the total disturbance "
            "incl. the failure",
            source=f"Sec. 4.3, {'Fig. 10' if fixed_point else 'Fig. 7'}",
            measure=lambda runs: _ftdo_recovery(runs[F], r.ftdo_band),
            rule=at_most(
                r.ftdo_within,
                f"quickly: |z_eta3 - Delta_eta| < {r.ftdo_band:g} m/s^2 "
                f"from at most {r.ftdo_within:g} s after the failure",
            ),
            needs=(F,),
            unit="s (recovery after the failure)",
            published="quickly and effectively",
            note=lambda runs, x: _ftdo_note(runs[F], r),
            breaks=slow_observer,
            spread=True,
        )
    )
    return checks


def _ftdo_note(run: Run, r: Readings) -> str:
    ds = run.dataset
    t = ds.time.values
    t0 = _tf(run)
    before = (t >= 5.0) & (t < t0)
    after = (t >= t0 + 1.0) & (t < t0 + 3.0)
    jump = np.linalg.norm(
        ds["d_true_eta"].values[after].mean(0) - ds["d_true_eta"].values[before].mean(0)
    )
    nxt = [s for s in _steps(run) if s > t0]
    end = nxt[0] if nxt else float(t[-1])
    w = (t >= t0) & (t < end)
    err = np.linalg.norm(ds["d_hat_eta"].values[w] - ds["d_true_eta"].values[w], axis=1)
    return (
        f"|Delta_eta| steps by {jump:.3g} m/s^2 at the failure; the recovery is measured "
        f"up to {end:g} s (the next reference step, where Delta spikes with the attitude "
        f"lag); RMS |error| on [{t0:g}, {end:g}) s {np.sqrt(np.mean(err**2)):.3g} m/s^2"
    )


def table1_checks(r: Readings = READ) -> list[Check]:
    def ep(runs: RunMap) -> np.ndarray:
        x = runs["table1"]
        return np.atleast_1d(
            windowed_mean_square(_pos(x), t_start=5.0, t_end=10.0, sum_components=True).values
        )

    def eps(runs: RunMap) -> np.ndarray:
        y = runs["table1"].dataset["e"].isel(e_component=3)
        return np.atleast_1d(windowed_mean_square(y, t_start=5.0, t_end=10.0).values) * (
            RAD2_TO_DEG2
        )

    def case4_as(runs: RunMap, comps: slice | int, factor: float) -> RunMap:
        x = runs["table1"]
        e = np.array(x.dataset["e"].values)  # (trial, time, 4)
        e[3, :, comps] = factor * e[2, :, comps]
        return {"table1": perturb(x, e=e)}

    pub_p = TABLE1_PUBLISHED["e_p1_avg [m^2]"]
    pub_y = TABLE1_PUBLISHED["e_psi1_avg [deg^2]"]
    return [
        Check(
            claim="Increasing xi_eta1 reduces the position error (cases 1 to 4)",
            source="Sec. 4.1, Table 1",
            measure=lambda runs: float(np.max(ep(runs)[1:] / ep(runs)[:-1])),
            rule=at_most(1.0, "each case below the one before", strict=True),
            needs=("table1",),
            unit="x (largest case k+1 / case k)",
            published=max(b / a for a, b in zip(pub_p, pub_p[1:], strict=False)),
            note=lambda runs, x: (
                "e_p1_avg, cases 1-4: "
                + ", ".join(f"{v:.3g}" for v in ep(runs))
                + " m^2 (published 120.41, 8.28, 7.40, 5.78 x1e-5); "
                + _WHY
            ),
            breaks=lambda runs: case4_as(runs, slice(0, 3), 1.5),
        ),
        Check(
            claim="Too large xi_eta1 (case 4) substantially increases the yaw error",
            source="Sec. 4.1, Table 1",
            measure=lambda runs: float(eps(runs)[3] / eps(runs)[:3].max()),
            rule=at_least(r.table1_yaw, f"substantially: at least {r.table1_yaw:g} x"),
            needs=("table1",),
            unit="x (case 4 / max of cases 1-3)",
            published=pub_y[3] / max(pub_y[:3]),
            note="our yaw loop sees no input oscillation from xi_eta1 (Fig. 4): the paper's "
            "Fig. 4d oscillation is not reproduced",
            breaks=lambda runs: case4_as(runs, 3, 1.0),
        ),
    ]


def _stretch(run: Run, var: str, factor: float) -> TrialRun:
    """``var`` slowed down in time by ``factor`` (x(t / factor)), per trial."""
    t = run.dataset.time.values
    x = np.asarray(run.dataset[var].values)
    axis = list(run.dataset[var].dims).index("time")
    idx = np.clip(np.searchsorted(t, t / factor), 0, t.size - 1)
    return perturb(run, **{var: np.take(x, idx, axis=axis)})


def fig6_checks() -> list[Check]:
    def st(runs: RunMap, band: float, rel: bool) -> np.ndarray:
        return np.atleast_1d(
            np.asarray(position_settling(runs["fig6"].dataset, band, rel).values, float)
        )

    return [
        Check(
            claim="Every initial position settles in fixed time, T about 1.7 s",
            source="Sec. 4.2, Fig. 6",
            measure=lambda runs: float(np.max(st(runs, 0.02, True))),
            rule=about(1.7, words="T about 1.7 s: +-25 %"),
            needs=("fig6",),
            unit="s (slowest case, 2 % band)",
            published=1.7,
            note=lambda runs, x: (
                "settling of |e_p| into 2 % of |e_p(0)|, cases c = -2, -1, 2, 3: "
                + ", ".join(f"{v:.2f}" for v in st(runs, 0.02, True))
                + " s; into 1 cm: "
                + ", ".join(f"{v:.2f}" for v in st(runs, 0.01, False))
                + " s. The paper states no band; the larger |c|, the longer (saturation and the "
                "eq. 2 realisability projection act in the large-error phase)"
            ),
            breaks=lambda runs: {"fig6": _stretch(runs["fig6"], "e", 1.5)},
        )
    ]


RATE_RUN = "t3/ftdob-nftbs"


def _quiet(run: Run) -> float:
    """std of the commanded tau_1 over 6-9 s (N m); NaN if the run did not complete."""
    ds = run.dataset
    if str(ds.exit_status.values) != "completed":
        return np.nan
    return float(ds["u"].sel(time=slice(6.0, 9.0)).isel(u_component=1).std())


def rate_check(rows: list[dict[str, object]], r: Readings = READ) -> Check:
    def chatter(runs: RunMap) -> RunMap:  # a 20 Hz, 0.2 N m roll-torque limit cycle over 6-9 s
        x = runs[RATE_RUN]
        t = x.dataset.time.values
        u = np.array(x.dataset["u"].values)
        on = (t >= 6.0) & (t <= 9.0)
        u[on, 1] += 0.2 * np.sin(2 * np.pi * 20.0 * t[on])
        return {RATE_RUN: perturb(x, u=u)}

    fwd = ", ".join(
        f"{w['configuration']}: {w['exit']} at {w['stop time [s]']:.2f} s" for w in rows[1:3]
    )
    td = next((w for w in rows if w["configuration"].startswith("200 Hz, implicit, td_rho")), {})
    return Check(
        claim="The closed loop runs at the paper's 200 Hz with Table 2 gains",
        source="Sec. 4",
        measure=lambda runs: _quiet(runs[RATE_RUN]),
        rule=at_most(r.chatter_std, f"completes and std(tau_1, 6-9 s) <= {r.chatter_std:g} N m"),
        needs=(RATE_RUN,),
        unit="N m (std of tau_1, 6-9 s, table3 FTDOB-NFTBS)",
        published="runs (no chattering is reported)",
        note="with our implicit Euler steps of the TDs/FTDOs. It holds because td_rho with "
        "r2 = 1e6 sits on its sliding set whenever the step of its input is <= Ts^2 r2 / 2 "
        "= 12.5 rad/s, so sigma_rho is the backward difference of alpha_rho (no filtering); "
        "a filtering td_rho (r2 = 2000) gives a roll limit cycle (std tau_1 "
        f"{float(td.get('std tau_1 6-9 s [N m]', np.nan)):.3g} N m). Forward Euler: " + fwd,
        breaks=chatter,
        spread=True,
    )


def all_checks(rate_rows: list[dict[str, object]], r: Readings = READ) -> list[Check]:
    """Every claim of the report, in its order."""
    return (
        table1_checks(r)
        + fig6_checks()
        + tracking_checks("Table 3", False, r)
        + tracking_checks("Table 4", True, r)
        + [rate_check(rate_rows, r)]
    )


# ----------------------------------------------------------------------------- chattering
def chattering_row(run: Run, limits: Sequence[float], a: float = 5.0) -> dict[str, float]:
    """Chattering of the commanded inputs over [a, end] (at the logged rate): total
    variation of u_f (N) and of the torques (N m, summed), time at the thrust and torque
    limits (%, commanded |u| >= limit: the actuator saturates), torque sign changes/s
    (mean over the three channels)."""
    u = run.dataset["u"].sel(time=slice(a, None))
    t = u.time.values
    v = np.asarray(u.values, float)
    tv = np.asarray(total_variation(v, t))
    at = np.asarray(fraction_at_limit(v, np.asarray(limits, float), t))
    sc = np.asarray(sign_changes_per_second(v[:, 1:], t))
    return {
        "TV u_f [N]": float(tv[0]),
        "TV tau [N m]": float(tv[1:].sum()),
        "u_f at limit [%]": 100 * float(at[0]),
        "tau at limit [%]": 100 * float(at[1:].max()),
        "tau sign changes [1/s]": float(sc.mean()),
    }


def comparison_table(runs: Mapping[str, Run], tag: str, limits: Sequence[float]) -> pd.DataFrame:
    """Errors (eq. 30-31) and chattering of every controller of one table."""
    rows = []
    for c in ALL_CONTROLLERS:
        x = runs[f"{tag}/{c}"]
        tf, te = _tf(x), _t_end(x)
        rows.append(
            {
                "controller": LABEL[c],
                "gains": "matched" if c.endswith("matched") else "paper-style",
                "e_p2_avg [m^2]": _ms_p(x, 5.0, tf),
                "e_p3_avg [m^2]": _ms_p(x, tf, te),
                "e_psi2_avg [deg^2]": _ms_psi(x, 5.0, tf),
                "e_psi3_avg [deg^2]": _ms_psi(x, tf, te),
                **chattering_row(x, limits),
            }
        )
    return pd.DataFrame(rows)


def fairness_table(runs: Mapping[str, Run]) -> pd.DataFrame:
    """The Sec. 4.3 fairness test: 2 % settling of the four Fig. 6 cases, per controller."""
    rows = []
    for c in ("nftbs", *FIG6_BASELINES):
        st = np.atleast_1d(
            np.asarray(position_settling(runs[f"fig6/{c}"].dataset, 0.02, True).values, float)
        )
        rows.append({"controller": LABEL[c], **{f"case {k + 1} [s]": v for k, v in enumerate(st)}})
    return pd.DataFrame(rows)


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
FIG6_BASELINES = ("pid", "ftpd", "bs", "pid-matched", "bs-matched")
SPREAD_RUNS = tuple(f"{tag}/{c}" for tag in ("t3", "t4") for c in ALL_CONTROLLERS)
SCENARIO = {"t3": "quadrotor/table3", "t4": "quadrotor/table4"}
N_BASE = 2 + len(FIG6_BASELINES) + 2 * len(ALL_CONTROLLERS) + len(RATE_CONFIGS)
N_RUNS = N_BASE + len(SPREAD_RUNS)  # the progress total with --claims-trials > 0 (default)


def spread_specs() -> dict[str, RunSpec]:
    """The runs the spread claims read, as re-run over the claims distribution."""
    return {n: RunSpec(SCENARIO[n[:2]], n[3:]) for n in SPREAD_RUNS}


def reproduce(out_dir: Path, runs: RunSource | None = None, claims_trials: int = 0) -> Summary:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = runs or RunSource("quadrotor")
    if claims_trials <= 0:
        runs.progress.total = N_BASE
    rdir = out / "runs"
    t1 = runs.run("quadrotor/table1", "nftbs", {"case": "all"}, rdir / "table1")
    f6 = runs.run("quadrotor/fig6", "nftbs", {"case": "all"}, rdir / "fig6")
    f6b = {
        c: runs.run("quadrotor/fig6", c, {"case": "all"}, rdir / "fig6-baselines" / c)
        for c in FIG6_BASELINES
    }
    t3 = {c: runs.run("quadrotor/table3", c, {}, rdir / "table3" / c) for c in ALL_CONTROLLERS}
    t4 = {c: runs.run("quadrotor/table4", c, {}, rdir / "table4" / c) for c in ALL_CONTROLLERS}
    v3 = t3["ftdob-nftbs"].values
    model = model_params(v3)
    limits = model.input_limit
    E = (float(v3["failure_E"]), float(v3["failure_time"]))
    rows = [rate_row("200 Hz, implicit (default)", t3["ftdob-nftbs"])]
    for tag, over in RATE_CONFIGS.items():
        slug = tag.replace(" ", "").replace(",", "-").replace("=", "")
        rows.append(rate_row(tag, runs.run("quadrotor/table3", "ftdob-nftbs", over, rdir / slug)))

    named: dict[str, Run] = {"table1": t1, "fig6": f6}
    named |= {f"fig6/{c}": r for c, r in f6b.items()} | {"fig6/nftbs": f6}
    named |= {f"t3/{c}": r for c, r in t3.items()} | {f"t4/{c}": r for c, r in t4.items()}
    checks = all_checks(rows)
    claims = [c.decide(named) for c in checks]
    if claims_trials > 0:
        claims = decide_over(
            checks, claims, spread_specs(), claims_trials, rdir / "claims", runs=runs
        )

    runs.stage("writing", "figures and tables")
    tab1 = table1(t1, t1.values["xi_eta1_cases"])
    tab3 = table34(t3, TABLE3_PUBLISHED)
    tab4 = table34(t4, TABLE4_PUBLISHED)
    cmp3 = comparison_table(named, "t3", limits)
    cmp4 = comparison_table(named, "t4", limits)
    fair = fairness_table(named)
    for name, df in (
        ("table1", tab1), ("table3", tab3), ("table4", tab4), ("table3_compare", cmp3),
        ("table4_compare", cmp4), ("fig6_fairness", fair),
    ):  # fmt: skip
        df.to_csv(out / f"{name}.csv", index=False)

    cases1 = {f"case {k + 1}": t1.dataset.isel(trial=k) for k in range(4)}
    d3 = {LABEL[c]: t3[c].dataset for c in CONTROLLERS}
    d4 = {LABEL[c]: t4[c].dataset for c in CONTROLLERS}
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
    rates = pd.DataFrame(rows)
    rates.to_csv(out / "rate_200Hz.csv", index=False)
    frame = claims_frame(claims)
    frame.to_csv(out / "claims.csv", index=False)
    ua = t3["ftdob-nftbs"].dataset.thrust_cmd.sel(time=slice(E[1], None))
    cmd_peak = float(np.abs(ua).max())

    runs.stage("reporting", "report.md, report.html")
    doc = Document(
        "Reproduction: FTDOB-NFTBS for quadrotors with saturation and failure", nav=INDEX_NAV
    )
    doc.text(
        f"Paper: {PAPER}. Scenarios quadrotor/table1, quadrotor/fig6, quadrotor/table3, "
        "quadrotor/table4; controllers PID, FTPD, BC (bs), NFTBS, FTDOB-NFTBS, and the "
        "matched baselines PID (matched), BC (matched). Sampled-data "
        "loop at the paper's 200 Hz: plant RK4 at 5 ms, controller, observers and "
        "differentiators once per 5 ms, the observers and differentiators by an implicit "
        "(backward) Euler step (forward Euler diverges there, see the last section). "
        + _WHY[0].upper()
        + _WHY[1:]
        + "."
    )
    doc.heading("Claims")
    doc.text(
        "Each claim is a rule on one measured number, read from the paper's words (column "
        "rule; two-sided where the paper gives a number with 'about', 'around', 'nearly'). "
        "Comparative claims are decided twice: against the matched baselines (the "
        "headline: BC and PID with the NFTBS's own local linear gains) and against the "
        "paper-style ones (gains tuned only for equal settling times)."
        + (
            f" 'holds over trials' is the share of {claims_trials} trials drawn around the "
            "paper's setting (initial position +-0.2 m and attitude +-5 deg per axis, Fig. 3 "
            "phases, true mass and J +-5 %) for which the claim holds, with its 95 % Wilson "
            "interval; a claim that holds at the paper's setting but in under half of the "
            "trials is FLAGGED: it rests on the particular setting, not on the method."
            if claims_trials > 0
            else ""
        )
    )
    doc.table(frame)
    doc.text(
        "Not a claim: Fig. 8's reduced bound E x 30 N on the applied thrust holds by "
        "construction (the actuator applies E sat(u)), so it is not tested; the commanded "
        f"thrust of FTDOB-NFTBS after the failure peaks at {cmd_peak:.3g} N (saturation "
        f"{limits[0]:g} N). The paper claims no 'relatively unchanged' yaw for Case 2 (its own "
        "Table 4 NFTBS yaw error grows 8e4 x), so none is tested there."
    )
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
    doc.heading("Baselines tuned with equal care")
    doc.text(
        "The paper tunes its baselines 'to achieve uniform convergence times'. Ours come in "
        "two tunings, both run on every table. Paper-style: gains chosen so that the four "
        "Fig. 6 cases settle (2 % band) in about the NFTBS's 1-2.5 s. Matched: near the "
        "origin tanh(m x) ~ m x and h(x) = x, so the NFTBS with Table 2 gains is the "
        "backstepping law alpha = q_d' - c1 e, q'' = alpha' - e - c2 e2 with c1 = k11 m1 + "
        "k12, c2 = (k21 + xi1) m2 + k22: (c1, c2) = "
        f"({BS_MATCHED['c1'][0]:g}, {BS_MATCHED['c2'][0]:g}) /s (position), "
        f"({BS_MATCHED['c1_r'][0]:g}, {BS_MATCHED['c2_r'][0]:g}) /s (attitude), against "
        "the paper-style BC's (1.8, 3 | 15, 25). BC (matched) takes them; PID (matched) takes "
        "the same local error dynamics, kp = 1 + c1 c2, kd = c1 + c2 (its integral gains "
        "stay paper-style). FTPD has no local linear gain (sig^a, a < 1, has an infinite "
        "slope at 0), so it has one tuning. Settling of the Fig. 6 cases (2 % of |e_p(0)|; "
        "the paper-style tuning's target):"
    )
    doc.table(fair)
    doc.heading("Table 3: continuous trajectory tracking, 50 % failure at 10 s")
    doc.table(tab3)
    doc.text(
        "Every controller side by side, with the chattering of its commanded inputs over "
        "5-20 s at the 100 Hz log: total variation, the time the actuator saturates "
        "(|u| at its bound), torque sign changes per second."
    )
    doc.table(cmp3)
    for f in ("fig7.png", "fig8.png", "fig9.png"):
        doc.image(f, f.split(".")[0])
    doc.heading("Table 4: fixed-point tracking, 50 % failure at 10 s")
    doc.table(tab4)
    doc.table(cmp4)
    doc.text(
        "Set points (ours, keys step_times/step_positions/step_yaws): steps at 0, 2.5, 13 "
        "and 16.5 s with the one yaw step at 2.5 s, so the 5-10 s window holds none (the "
        "paper's e_p2 of 1e-5 m^2 for NFTBS implies none in its window) and two position "
        "steps of 2.2 m follow the 10 s failure. Both NFTBS variants share those step "
        "transients, which is why FTDOB-NFTBS's e_p3 is not under half of NFTBS's here. "
        "The matched linear baselines saturate on the 2.2 m steps (their gains are the "
        "NFTBS's near the origin only; the NFTBS's tanh terms bound its far-field gain)."
    )
    for f in ("fig10.png", "fig11.png", "fig12.png"):
        doc.image(f, f.split(".")[0])
    doc.heading("The paper's 200 Hz and the discretisation")
    doc.text(
        "FTDOB-NFTBS on quadrotor/table3, Table 2 gains unchanged. Forward Euler of the "
        "sign-based TDs and FTDOs (the literal reading of Sec. 4) stops the trial within "
        "0.1 s at 200 Hz (roll reaches pi/2, or the state goes non-finite). With the "
        "implicit Euler step and td_rho r2 = 1e6 (both ours) the loop is quiet, because "
        "td_rho then sits on its sliding set and passes the backward difference of "
        "alpha_rho; with r2 = 2000 (a filtering TD) it falls into a roll/pitch limit cycle. "
        "The 1 kHz rows show how much the rate itself matters."
    )
    doc.table(rates)
    assert all(p.exists() for p in figures.values())
    doc.write(out)
    return Summary(paper=PAPER, claims=claims, out_dir=out, claims_trials=claims_trials)
