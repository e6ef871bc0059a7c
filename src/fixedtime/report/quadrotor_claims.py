"""The quadrotor paper's claims (quadrotor-ftdob-nftbs, Secs. 4.1-4.3) as checks that can fail.

Each check states one claim in the paper's words, reads it as a rule on a measurement of
the named runs (:data:`fixedtime.report.quadrotor.RUNS`) and carries a ``breaks`` that
violates it:

- Sec. 4.1, Table 1 (run ``table1``, four xi_eta1 cases): a larger xi_eta1 lowers the
  position error; too large a one (case 4) raises the yaw error;
- Sec. 4.2, Fig. 6 (run ``fig6``): every initial position settles in about 1.7 s;
- Sec. 4.3, Tables 3 and 4 (runs ``t3/<controller>``, ``t4/<controller>``, a 50 % failure
  at 10 s): the comparative claims decided against the matched and against the
  paper-style baselines, then the method's own (FTDOB-NFTBS / NFTBS after the failure,
  settling within 2 s, the FTDO tracking the failure);
- Sec. 4: the loop runs at the paper's 200 Hz (its note cites :data:`FORWARD_EULER` and
  :data:`FILTERING_TD`).

Where the paper gives no number its words are read by :class:`Readings`
(docs/assumptions.md, "Claims" (quadrotor)).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from fixedtime.analysis.metrics import settling_time, windowed_mean_square
from fixedtime.analysis.quadrotor import peak_outside_steps, recovery_time, step_segments
from fixedtime.report.claims import Check, Run, RunMap, TrialRun, about, at_least, at_most, perturb
from fixedtime.report.signals import delayed, replaced, stretched, time_of
from fixedtime.scenarios.quadrotor import RAD2_TO_DEG2, position_settling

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
PAPER_BASELINES = ("pid", "ftpd", "bs")
MATCHED_BASELINES = ("pid-matched", "ftpd", "bs-matched")  # FTPD: no local linear gain
NFTBS2 = ("nftbs", "ftdob-nftbs")
FIG6_BASELINES = ("pid", "ftpd", "bs", "pid-matched", "bs-matched")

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
WHY = (
    "our references, Fig. 3 disturbance amplitudes, baseline gains and TD/observer gains are "
    "gap-filling choices (docs/assumptions.md); no number is tuned to match"
)
RATE_RUN = "t3/ftdob-nftbs"  # the paper's 200 Hz loop, implicit Euler (ours)
FORWARD_EULER = ("200 Hz, explicit Euler", "200 Hz, explicit Euler, td_rho r2 = 2000")
FILTERING_TD = "200 Hz, implicit, td_rho r2 = 2000"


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


# ----------------------------------------------------------------------------- measures
def position_error(run: Run) -> xr.DataArray:
    """e_p = eta - eta_d (m)."""
    return run.dataset["e"].isel(e_component=slice(0, 3))


def ms_p(run: Run, a: float, b: float) -> float:
    """Eq. 30-31 |e_p|avg over [a, b] (m^2; the largest over trials)."""
    r = windowed_mean_square(position_error(run), t_start=a, t_end=b, sum_components=True)
    return float(np.asarray(r.values, float).max()) if r.size else np.nan


def ms_psi(run: Run, a: float, b: float) -> float:
    """Eq. 31 |e_psi|avg over [a, b] (deg^2)."""
    y = run.dataset["e"].isel(e_component=3)
    return float(windowed_mean_square(y, t_start=a, t_end=b)) * RAD2_TO_DEG2


def failure(run: Run) -> float:
    """The failure time (s)."""
    return float(run.values["failure_time"])


def steps(run: Run) -> list[float]:
    """Reference step times (Table 4; [0] for the smooth reference of Table 3)."""
    return [float(s) for s in run.values.get("step_times", (0.0,))]


def next_step(run: Run, t0: float) -> float | None:
    """The first reference step after ``t0`` (None if there is none)."""
    return next((s for s in steps(run) if s > t0), None)


def observer_error(run: Run) -> np.ndarray:
    """|z_eta3 - Delta_eta| along the run (m/s^2)."""
    ds = run.dataset
    return np.linalg.norm(ds["d_hat_eta"].values - ds["d_true_eta"].values, axis=1)


def ftdo_recovery(run: Run, band: float) -> float:
    """Time after the failure from which |z_eta3 - Delta_eta| < ``band`` until the next
    reference step (or the end); NaN if it never stays."""
    t, t0 = time_of(run), failure(run)
    t1 = next_step(run, t0)
    return recovery_time(t, observer_error(run), band, t0, t[-1] + 1.0 if t1 is None else t1)


def settle_times(run: Run, fixed_point: bool, band: float) -> list[float]:
    """Settling of |e_p| into ``band`` from each step until the next (Table 4), or from
    t = 0 until the last sample before the failure (Table 3)."""
    t = time_of(run)
    segs = step_segments(t, steps(run)) if fixed_point else [(0.0, t[t < failure(run) - 1e-9][-1])]
    pos = position_error(run)
    return [float(settling_time(pos, band=band, norm=True, t_start=a, t_end=b)) for a, b in segs]


def quiet(run: Run) -> float:
    """std of the commanded tau_1 over 6-9 s (N m); NaN if the run did not complete."""
    if str(run.dataset.exit_status.values) != "completed":
        return np.nan
    return tau1_std(run)


def tau1_std(run: Run) -> float:
    """std of the commanded tau_1 over 6-9 s (N m)."""
    return float(run.dataset.sel(time=slice(6.0, 9.0)).u.isel(u_component=1).std())


def fmt_map(d: Mapping[str, float], unit: str = "") -> str:
    return ", ".join(f"{LABEL.get(k, k)} {v:.3g}{unit}" for k, v in d.items())


# ----------------------------------------------------------------------------- perturbations
def _copy_e(dst: Run, src: Run, mask: np.ndarray) -> TrialRun:
    """``dst`` with its position error replaced by ``src``'s on the samples ``mask``."""
    e = np.array(dst.dataset["e"].values)
    e[mask, :3] = np.asarray(src.dataset["e"].values)[mask, :3]
    return perturb(dst, e=e)


def _scale_after_failure(run: Run, comp: int, factor: float) -> TrialRun:
    """Component ``comp`` of e times ``factor`` from the failure on."""
    e = np.array(run.dataset["e"].values)
    e[time_of(run) >= failure(run), comp] *= factor
    return perturb(run, e=e)


# ----------------------------------------------------------------------------- Sec. 4.3
@dataclass(frozen=True)
class Case:
    """One Sec. 4.3 case: Table 3 (continuous tracking) or Table 4 (fixed points)."""

    fixed_point: bool

    @property
    def name(self) -> str:
        return "Table 4" if self.fixed_point else "Table 3"

    @property
    def source(self) -> str:
        return "Sec. 4.3 Case 2, Table 4" if self.fixed_point else "Sec. 4.3 Case 1, Table 3"

    @property
    def published(self) -> dict[str, list[float]]:
        return TABLE4_PUBLISHED if self.fixed_point else TABLE3_PUBLISHED

    def run(self, c: str) -> str:
        return f"{'t4' if self.fixed_point else 't3'}/{c}"

    def p2(self, runs: RunMap, c: str) -> float:
        """e_p2_avg of controller ``c``: 5 s to the failure."""
        x = runs[self.run(c)]
        return ms_p(x, 5.0, failure(x))

    def p3(self, runs: RunMap, c: str) -> float:
        """e_p3_avg of controller ``c``: the failure to the end."""
        x = runs[self.run(c)]
        return ms_p(x, failure(x), float(time_of(x)[-1]))

    def check(self, controllers: Sequence[str], **kw: Any) -> Check:
        """A check on the runs of ``controllers``, also decided over the claims
        distribution (``source`` defaults to the case's)."""
        needs = tuple(self.run(c) for c in controllers)
        return Check(**{"source": self.source, "needs": needs, "spread": True, **kw})

    def ftdob_as_nftbs(self, runs: RunMap) -> RunMap:
        """FTDOB-NFTBS no better than NFTBS after the failure."""
        f, n = self.run("ftdob-nftbs"), self.run("nftbs")
        x = runs[f]
        return {**runs, f: _copy_e(x, runs[n], time_of(x) >= failure(x))}


def smallest_after(case: Case, which: str, base: Sequence[str]) -> Check:
    others = (*base, "nftbs")
    pub = case.published["e_p3_avg [m^2]"]
    return case.check(
        (*others, "ftdob-nftbs"),
        claim=f"{case.name}: FTDOB-NFTBS has the smallest position error after the failure "
        f"(vs {which} baselines)",
        measure=lambda runs: case.p3(runs, "ftdob-nftbs") / min(case.p3(runs, c) for c in others),
        rule=at_most(1.0, "smallest: FTDOB / best other < 1", strict=True),
        unit="x (FTDOB / best other, e_p3)",
        published=min(pub[4] / x for x in pub[:4]),
        note=lambda runs, x: (
            "e_p3_avg over 10-20 s: "
            + fmt_map({c: case.p3(runs, c) for c in (*others, "ftdob-nftbs")}, " m^2")
        ),
        breaks=case.ftdob_as_nftbs,
    )


def before_failure(case: Case, which: str, base: Sequence[str], r: Readings) -> Check:
    def nftbs_as_baseline(runs: RunMap) -> RunMap:  # NFTBS as good as the best baseline
        b = runs[case.run(min(base, key=lambda k: case.p2(runs, k)))]
        return replaced(runs, case.run("nftbs"), lambda x: _copy_e(x, b, slice(None)))

    pub = case.published["e_p2_avg [m^2]"]
    return case.check(
        (*base, *NFTBS2),
        claim=f"{case.name}: before the failure NFTBS and FTDOB-NFTBS beat the baselines "
        f"(vs {which} baselines)",
        measure=lambda runs: (
            max(case.p2(runs, c) for c in NFTBS2) / min(case.p2(runs, c) for c in base)
        ),
        rule=at_most(r.significant, f"significantly smaller: at most {r.significant:g} x"),
        unit="x (worst NFTBS / best baseline, e_p2)",
        published=max(pub[3:]) / min(pub[:3]),
        note=lambda runs, x: (
            "e_p2_avg over 5-10 s: "
            + fmt_map({c: case.p2(runs, c) for c in (*base, *NFTBS2)}, " m^2")
        ),
        breaks=nftbs_as_baseline,
    )


def z_error(case: Case, which: str, base: Sequence[str], r: Readings) -> Check:
    """The baselines' altitude error after the failure: above 1 m (Table 3), around 1 m
    (Table 4, leaving out the step transients)."""
    fp = case.fixed_point

    def peaks(runs: RunMap) -> dict[str, float]:
        out = {}
        for c in base:
            x = runs[case.run(c)]
            e_z = x.dataset["e"].values[:, 2]
            out[c] = peak_outside_steps(time_of(x), e_z, failure(x), steps(x), r.z_skip)
        return out

    def farthest_from_1m(runs: RunMap) -> float:
        z = np.array(list(peaks(runs).values()))
        return float(z[np.argmax(np.abs(np.log(z)))]) if np.all(z > 0) else np.nan

    def better_altitude(runs: RunMap) -> RunMap:
        k = 2.0 if fp else 0.5
        return {
            **runs,
            **{case.run(c): _scale_after_failure(runs[case.run(c)], 2, k) for c in base},
        }

    skipped = f" (leaving out {r.z_skip:g} s after each step)" if fp else ""
    return case.check(
        base,
        claim=f"{case.name}: after the failure PID, FTPD and BC err along z by "
        f"{'around 1 m' if fp else 'more than 1 m'} (vs {which} baselines)",
        measure=farthest_from_1m if fp else lambda runs: min(peaks(runs).values()),
        rule=about(1.0, words="around 1 m: 1 m +-25 %")
        if fp
        else at_least(1.0, "exceeding 1 m (each baseline)", strict=True),
        unit="m (the baseline's max |e_z| farthest from 1 m)" if fp else "m (smallest max |e_z|)",
        published=1.0 if fp else "exceeding 1 m",
        note=lambda runs, x: f"max |e_z| after the failure{skipped}: " + fmt_map(peaks(runs), " m"),
        breaks=better_altitude,
    )


def yaw_unchanged(case: Case, which: str, base: Sequence[str], r: Readings) -> Check:
    """Table 3: no RMS yaw error grows over ``r.yaw_growth`` x after the failure."""
    five = (*base, *NFTBS2)
    pub = case.published
    pg = [
        math.sqrt(a / b)
        for a, b in zip(pub["e_psi3_avg [deg^2]"], pub["e_psi2_avg [deg^2]"], strict=True)
    ]

    def growth(runs: RunMap) -> dict[str, float]:
        out = {}
        for c in five:
            x = runs[case.run(c)]
            a = ms_psi(x, 5.0, failure(x))
            b = ms_psi(x, failure(x), float(time_of(x)[-1]))
            out[c] = math.sqrt(b / a) if a > 0 else np.nan
        return out

    f = case.run("ftdob-nftbs")
    return case.check(
        five,
        claim=f"{case.name}: the yaw errors remain relatively unchanged after the failure "
        f"(vs {which} baselines)",
        measure=lambda runs: max(growth(runs).values()),
        rule=at_most(
            r.yaw_growth, f"relatively unchanged: no RMS yaw error grows over {r.yaw_growth:g} x"
        ),
        unit="x (largest RMS e_psi after / before)",
        published=max(pg),
        note=lambda runs, x: (
            "sqrt(e_psi3/e_psi2): "
            + fmt_map(growth(runs))
            + f"; the paper's Table 3: {', '.join(f'{v:.2g}' for v in pg)} (its yaw "
            "errors fall or stay: 'unchanged' read as 'not grown')"
        ),
        # FTDOB-NFTBS's yaw error grows 3 x the allowed growth
        breaks=lambda runs: replaced(
            runs, f, lambda x: _scale_after_failure(x, 3, 3.0 * r.yaw_growth)
        ),
    )


def ftdob_over_nftbs(case: Case) -> Check:
    """FTDOB-NFTBS / NFTBS after the failure: nearly one tenth as RMS (Table 3), less than
    half as mean squares (Table 4), as the paper's own tables support."""
    pub = case.published["e_p3_avg [m^2]"]
    pub_ms = pub[4] / pub[3]
    if case.fixed_point:
        rule = at_most(0.5, "less than half (mean square, as the paper's Table 4)", strict=True)
        note = (
            f"ratio of e_p3_avg (mean squares), as the paper's own Table 4 supports "
            f"({pub_ms:.3g}; as RMS it gives {math.sqrt(pub_ms):.2f}, not under half)"
        )
        word, published = "less than half", pub_ms
    else:
        rule = about(0.1, words="nearly one tenth, as RMS: 0.1 +-25 %")
        note = (
            f"RMS ratio sqrt(e_p3 FTDOB / e_p3 NFTBS): one tenth is the paper's own Table 3 "
            f"as RMS ({math.sqrt(pub_ms):.3g}; its mean-square ratio is {pub_ms:.2g})"
        )
        word, published = "nearly one tenth", math.sqrt(pub_ms)

    def measure(runs: RunMap) -> float:
        q = case.p3(runs, "ftdob-nftbs") / case.p3(runs, "nftbs")
        return q if case.fixed_point else math.sqrt(q)

    return case.check(
        ("ftdob-nftbs", "nftbs"),
        claim=f"{case.name}: FTDOB-NFTBS position error after the failure is {word} of NFTBS's",
        measure=measure,
        rule=rule,
        unit="x (FTDOB / NFTBS)",
        published=published,
        note=lambda runs, x: (
            note + f"; e_p3 FTDOB {case.p3(runs, 'ftdob-nftbs'):.3g}, "
            f"NFTBS {case.p3(runs, 'nftbs'):.3g} m^2"
        ),
        breaks=case.ftdob_as_nftbs,
    )


def settling(case: Case, r: Readings) -> Check:
    """Both NFTBS variants settle into ``r.settle_band`` within 2 s (of every step)."""
    fp = case.fixed_point

    def settle(runs: RunMap) -> dict[str, list[float]]:
        return {c: settle_times(runs[case.run(c)], fp, r.settle_band) for c in NFTBS2}

    def late(run: Run) -> TrialRun:  # an error 3 bands wide held for 3 s after each step
        t = time_of(run)
        e = np.array(run.dataset["e"].values)
        for a, _ in step_segments(t, steps(run)) if fp else [(0.0, failure(run))]:
            e[(t >= a) & (t < a + 1.5 * r.settle_within), 0] += 3 * r.settle_band
        return perturb(run, e=e)

    return case.check(
        ("ftdob-nftbs", "nftbs"),
        claim=f"{case.name}: NFTBS and FTDOB-NFTBS errors converge to very small regions "
        "within 2 s" + (" of every reference step" if fp else ""),
        source=f"Sec. 4.3, {'Fig. 12b' if fp else 'Fig. 9b'}",
        measure=lambda runs: float(np.max([v for vs in settle(runs).values() for v in vs])),
        rule=at_most(r.settle_within, f"|e_p| within {r.settle_band:g} m ('very small') by 2 s"),
        unit="s (slowest settling)",
        published=r.settle_within,
        note=lambda runs, x: (
            f"|e_p| into {r.settle_band:g} m, from "
            + ("each step until the next" if fp else "t = 0 until the failure")
            + ": "
            + "; ".join(
                f"{LABEL[c]} " + ", ".join(f"{v:.2f}" for v in vs) for c, vs in settle(runs).items()
            )
            + " s (nan: never inside)"
        ),
        breaks=lambda runs: {**runs, **{case.run(c): late(runs[case.run(c)]) for c in NFTBS2}},
    )


def ftdo_tracks(case: Case, r: Readings) -> Check:
    """The FTDO follows Delta_eta, the failure's step included, within ``r.ftdo_within``."""
    f = case.run("ftdob-nftbs")
    return case.check(
        ("ftdob-nftbs",),
        claim=f"Case {2 if case.fixed_point else 1}: the FTDO quickly tracks the total "
        "disturbance incl. the failure",
        source=f"Sec. 4.3, {'Fig. 10' if case.fixed_point else 'Fig. 7'}",
        measure=lambda runs: ftdo_recovery(runs[f], r.ftdo_band),
        rule=at_most(
            r.ftdo_within,
            f"quickly: |z_eta3 - Delta_eta| < {r.ftdo_band:g} m/s^2 "
            f"from at most {r.ftdo_within:g} s after the failure",
        ),
        unit="s (recovery after the failure)",
        published="quickly and effectively",
        note=lambda runs, x: ftdo_note(runs[f]),
        breaks=lambda runs: replaced(runs, f, lambda x: delayed(x, "d_hat_eta", 2 * r.ftdo_within)),
    )


def ftdo_note(run: Run) -> str:
    """The failure's step of |Delta_eta| and the FTDO's RMS error up to the next step."""
    t, t0 = time_of(run), failure(run)
    d = run.dataset["d_true_eta"].values
    before, after = (t >= 5.0) & (t < t0), (t >= t0 + 1.0) & (t < t0 + 3.0)
    jump = np.linalg.norm(d[after].mean(0) - d[before].mean(0))
    nxt = next_step(run, t0)
    end = float(t[-1]) if nxt is None else nxt
    err = observer_error(run)[(t >= t0) & (t < end)]
    return (
        f"|Delta_eta| steps by {jump:.3g} m/s^2 at the failure; the recovery is measured "
        f"up to {end:g} s (the next reference step, where Delta spikes with the attitude "
        f"lag); RMS |error| on [{t0:g}, {end:g}) s {np.sqrt(np.mean(err**2)):.3g} m/s^2"
    )


def tracking_checks(fixed_point: bool, r: Readings = READ) -> list[Check]:
    """The Sec. 4.3 claims of one case (Table 3: continuous, Table 4: fixed point); the
    comparative ones once against the matched baselines (the headline) and once against
    the paper-style ones."""
    case = Case(fixed_point)
    checks: list[Check] = []
    for which, base in (("matched", MATCHED_BASELINES), ("paper-style", PAPER_BASELINES)):
        checks += [smallest_after(case, which, base), before_failure(case, which, base, r)]
        checks.append(z_error(case, which, base, r))
        if not fixed_point:  # the paper claims no unchanged yaw for Table 4
            checks.append(yaw_unchanged(case, which, base, r))
    return [*checks, ftdob_over_nftbs(case), settling(case, r), ftdo_tracks(case, r)]


# ----------------------------------------------------------------------------- Secs. 4.1, 4.2
def table1_errors(run: Run) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 30-31 over 5-10 s per Table 1 case: |e_p|avg (m^2) and |e_psi|avg (deg^2)."""
    e = run.dataset["e"]
    ep = windowed_mean_square(position_error(run), t_start=5.0, t_end=10.0, sum_components=True)
    eps = windowed_mean_square(e.isel(e_component=3), t_start=5.0, t_end=10.0)
    return np.atleast_1d(ep.values), np.atleast_1d(eps.values) * RAD2_TO_DEG2


def table1_checks(r: Readings = READ) -> list[Check]:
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
            measure=lambda runs: float(
                np.max((ep := table1_errors(runs["table1"])[0])[1:] / ep[:-1])
            ),
            rule=at_most(1.0, "each case below the one before", strict=True),
            needs=("table1",),
            unit="x (largest case k+1 / case k)",
            published=max(b / a for a, b in zip(pub_p, pub_p[1:], strict=False)),
            note=lambda runs, x: (
                "e_p1_avg, cases 1-4: "
                + ", ".join(f"{v:.3g}" for v in table1_errors(runs["table1"])[0])
                + " m^2 (published 120.41, 8.28, 7.40, 5.78 x1e-5); "
                + WHY
            ),
            breaks=lambda runs: case4_as(runs, slice(0, 3), 1.5),
        ),
        Check(
            claim="Too large xi_eta1 (case 4) substantially increases the yaw error",
            source="Sec. 4.1, Table 1",
            measure=lambda runs: float((y := table1_errors(runs["table1"])[1])[3] / y[:3].max()),
            rule=at_least(r.table1_yaw, f"substantially: at least {r.table1_yaw:g} x"),
            needs=("table1",),
            unit="x (case 4 / max of cases 1-3)",
            published=pub_y[3] / max(pub_y[:3]),
            note="our yaw loop sees no input oscillation from xi_eta1 (Fig. 4): the paper's "
            "Fig. 4d oscillation is not reproduced",
            breaks=lambda runs: case4_as(runs, 3, 1.0),
        ),
    ]


def fig6_settling(run: Run, band: float, relative: bool) -> np.ndarray:
    """Settling of |e_p| per Fig. 6 case (s)."""
    return np.atleast_1d(np.asarray(position_settling(run.dataset, band, relative).values, float))


def fig6_checks() -> list[Check]:
    return [
        Check(
            claim="Every initial position settles in fixed time, T about 1.7 s",
            source="Sec. 4.2, Fig. 6",
            measure=lambda runs: float(np.max(fig6_settling(runs["fig6"], 0.02, True))),
            rule=about(1.7, words="T about 1.7 s: +-25 %"),
            needs=("fig6",),
            unit="s (slowest case, 2 % band)",
            published=1.7,
            note=lambda runs, x: (
                "settling of |e_p| into 2 % of |e_p(0)|, cases c = -2, -1, 2, 3: "
                + ", ".join(f"{v:.2f}" for v in fig6_settling(runs["fig6"], 0.02, True))
                + " s; into 1 cm: "
                + ", ".join(f"{v:.2f}" for v in fig6_settling(runs["fig6"], 0.01, False))
                + " s. The paper states no band; the larger |c|, the longer (saturation and the "
                "eq. 2 realisability projection act in the large-error phase)"
            ),
            breaks=lambda runs: replaced(runs, "fig6", lambda x: stretched(x, "e", 1.5)),
        )
    ]


# ----------------------------------------------------------------------------- Sec. 4
def rate_note(runs: RunMap, x: float) -> str:
    """The rate claim's note: the forward Euler runs' exits, the filtering TD's chatter."""
    ds = {k: runs[k].dataset for k in FORWARD_EULER}
    fwd = ", ".join(
        f"{k}: {d.exit_status.values!s} at {float(d.stop_time.values):.2f} s" for k, d in ds.items()
    )
    return (
        "with our implicit Euler steps of the TDs/FTDOs. It holds because td_rho with "
        "r2 = 1e6 sits on its sliding set whenever the step of its input is <= Ts^2 r2 / 2 "
        "= 12.5 rad/s, so sigma_rho is the backward difference of alpha_rho (no filtering); "
        "a filtering td_rho (r2 = 2000) gives a roll limit cycle (std tau_1 "
        f"{tau1_std(runs[FILTERING_TD]):.3g} N m). Forward Euler: " + fwd
    )


def rate_check(r: Readings = READ) -> Check:
    def chatter(run: Run) -> TrialRun:  # a 20 Hz, 0.2 N m roll-torque limit cycle over 6-9 s
        t = time_of(run)
        u = np.array(run.dataset["u"].values)
        on = (t >= 6.0) & (t <= 9.0)
        u[on, 1] += 0.2 * np.sin(2 * np.pi * 20.0 * t[on])
        return perturb(run, u=u)

    return Check(
        claim="The closed loop runs at the paper's 200 Hz with Table 2 gains",
        source="Sec. 4",
        measure=lambda runs: quiet(runs[RATE_RUN]),
        rule=at_most(r.chatter_std, f"completes and std(tau_1, 6-9 s) <= {r.chatter_std:g} N m"),
        needs=(RATE_RUN,),
        unit="N m (std of tau_1, 6-9 s, table3 FTDOB-NFTBS)",
        published="runs (no chattering is reported)",
        note=rate_note,
        breaks=lambda runs: replaced(runs, RATE_RUN, chatter),
        spread=True,
    )


def all_checks(
    values: Mapping[str, Mapping[str, Any]] | None = None, r: Readings = READ
) -> list[Check]:
    """Every claim of the report, in its order (the measures read every number from the
    runs, so ``values`` are not needed)."""
    return [
        *table1_checks(r),
        *fig6_checks(),
        *tracking_checks(False, r),
        *tracking_checks(True, r),
        rate_check(r),
    ]
