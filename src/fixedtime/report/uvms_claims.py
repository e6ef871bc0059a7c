"""The UVMS paper's claims (uvms-ftdo-ismc, L83-L146) as checks that can fail.

Each check states one claim in the paper's words, reads it as a rule on a measurement of
the named runs (:data:`fixedtime.report.uvms.PAPER`), and carries a ``breaks`` that
violates it:

- L136-L137 (runs ``ic1``-``ic3``, the three initial states): e1 and e2 converge "within
  approximately 4.5 seconds" (two-sided), in "nearly identical" times, the helical path is
  followed, the FTDO estimates d "within the first second";
- L91-L97 (the same runs): s reaches the surface within T_s,max, corrected and as printed;
- Table 3, L140-L146 (runs ``t3-<controller>``): the IAE/ITAE ranking, against the
  baselines with sat(s/0.05) and with sign(s), and its consistency with convergence by 4.5 s;
- L83-L101 (run ``sweep``, settling against the initial size): which of the theorem's
  phases is fixed-time. Gap-filling choices: docs/assumptions.md (UVMS).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from fixedtime.analysis.metrics import iae, itae
from fixedtime.bounds import UvmsReaching
from fixedtime.report.claims import Check, Run, RunMap, about, at_least, at_most, perturb
from fixedtime.report.signals import (
    delayed,
    first_time,
    inf_norm,
    offset_after,
    replaced,
    scaled,
    stretched,
    time_of,
)

BANDS = (1e-2, 1e-3)  # m, rad (and m/s, rad/s): "a small neighborhood of zero" (G-13)
OBS_BAND = 0.05  # m/s^2, rad/s^2: |z2 - d| (G-13)
S_TOL = 1e-3  # |s|_inf: reached the surface
SPREAD_TOL = 0.25  # "nearly identical": (max - min) / mean of the three times <= 25 %
FOLLOW_FROM, FOLLOW_TOL = 10.0, 1e-2  # s, m: "followed the desired helical path"
SWEEP = (0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0)  # m: |e1(0)|, four decades
SWEEP_BAND = 1e-3  # m
OBS_SWEEP = tuple(float(x) for x in np.logspace(-2, 4, 13))  # m/s^2: |z2(0) - d(0)|, 6 decades
FIXED_SLOPE = 0.05  # d ln T / d ln |x0| over the top two decades: fixed time saturates
IC_NAMES = ("ic1", "ic2", "ic3")
NAMES = {"ftdo-ismc": "FTDO-ISMC", "ntsmc": "NTSMC", "bsmc": "BSMC"}
METRICS = ("IAE", "ITAE")


# ----------------------------------------------------------------------------- measures
def settle(run: Run, band: float, var: str = "e") -> float:
    """First time from which |var|_inf <= band for good."""
    return first_time(inf_norm(run.dataset[var]) <= band, time_of(run))


def convergence(run: Run, band: float) -> float:
    """Both e1 and e2 ("position ... and velocity", L136) inside ``band`` for good."""
    return max(settle(run, band, "e"), settle(run, band, "e_dot"))


def observer_time(run: Run, band: float = OBS_BAND) -> float:
    """First time from which |z2 - d_lumped|_inf <= band for good."""
    ds = run.dataset
    return first_time(inf_norm(ds.z2 - ds.d_lumped.values) <= band, time_of(run))


def reach_time(run: Run, tol: float = S_TOL) -> float:
    """First time from which |s|_inf <= tol for good."""
    return settle(run, tol, "s")


def position_metric(run: Run, metric: str) -> np.ndarray:
    """IAE or ITAE of e_x, e_y, e_z over the run (trapezoid on the logged grid)."""
    e = run.dataset.e.isel(e_component=slice(0, 3))
    f = iae if metric == "IAE" else itae
    return np.asarray(f(e).values, float)


def reaching_system(values: Mapping[str, Any]) -> UvmsReaching:
    """The reaching law of a run's FTDO-ISMC keys (smallest diagonal entries)."""
    k1, k2, k3 = (float(min(values[f"ftdo-ismc.{k}"])) for k in ("k1", "k2", "k3"))
    mu1, mu2 = (float(values[f"ftdo-ismc.{k}"]) for k in ("mu1", "mu2"))
    return UvmsReaching(k1=k1, k2=k2, k3=k3, mu1=mu1, mu2=mu2, n=6)


def worst(f: Callable[[Run], float]) -> Callable[[RunMap], float]:
    """The largest of ``f`` over the three initial states."""
    return lambda r: float(np.max([f(r[n]) for n in IC_NAMES]))


def _per_ic(r: RunMap, f: Callable[[Run], float]) -> str:
    return ", ".join(f"{n.upper()} {f(r[n]):.3f} s" for n in IC_NAMES)


def _each_ic(f: Callable[[Run], Run]) -> Callable[[RunMap], RunMap]:
    return lambda r: {**r, **{n: f(r[n]) for n in IC_NAMES}}


def _ic_check(**kw: Any) -> Check:
    """A check on the three initial states, also decided over the claims distribution."""
    return Check(**{"source": "L136-L137", "needs": IC_NAMES, "spread": True, **kw})


# ----------------------------------------------------------------------------- L136-L137
def ic_checks() -> list[Check]:
    """The three-IC claims (L136-L137) on runs ``ic1``-``ic3``."""
    transients = ("e", "e_dot", "s")

    def spread(r: RunMap) -> float:
        ts = np.array([convergence(r[n], BANDS[0]) for n in IC_NAMES])
        return float((ts.max() - ts.min()) / ts.mean())

    def follow(run: Run) -> float:
        return float(
            np.abs(
                run.dataset.e.isel(e_component=slice(0, 3)).sel(time=slice(FOLLOW_FROM, None))
            ).max()
        )

    return [
        *(
            _ic_check(
                claim=f"e1 and e2 converge to a small neighbourhood of zero within about 4.5 s "
                f"(band {band:g})",
                measure=worst(lambda run, band=band: convergence(run, band)),
                rule=about(4.5, words="within approximately 4.5 s: 4.5 s +-25 %, two-sided"),
                unit="s",
                published=4.5,
                note=lambda r, x, band=band: (
                    f"last entry of both |e1|_inf and |e2|_inf into {band:g} (m, rad; m/s, rad/s) "
                    f"for good: {_per_ic(r, lambda run: convergence(run, band))}; the claim read "
                    "as the slowest of the three"
                ),
                breaks=_each_ic(lambda run: stretched(run, transients, 2.0)),
            )
            for band in BANDS
        ),
        _ic_check(
            claim="The convergence time is nearly identical for the three initial states",
            measure=spread,
            rule=at_most(SPREAD_TOL, "nearly identical: (max - min) / mean of the three <= 25 %"),
            published="nearly identical",
            note=lambda r, x: (
                f"times into {BANDS[0]:g}: "
                + ", ".join(f"{convergence(r[n], BANDS[0]):.3f} s" for n in IC_NAMES)
                + ". The sliding phase (Lemma 2) is finite-time, so the time grows with the "
                "initial error (see 'Fixed-time or not'); IC1-IC3 span 0.2-2 m"
            ),
            breaks=lambda r: replaced(r, "ic3", lambda run: stretched(run, transients, 3.0)),
        ),
        _ic_check(
            claim="The end effector follows the helical path from all three initial states",
            source="L136",
            measure=worst(follow),
            rule=at_most(
                FOLLOW_TOL, f"accurately followed: |e_xyz| <= 1 cm after {FOLLOW_FROM:g} s"
            ),
            unit="m",
            published="accurately followed",
            note=f"max |e_x|, |e_y|, |e_z| over [{FOLLOW_FROM:g}, 20] s, all ICs",
            breaks=lambda r: replaced(
                r, "ic2", lambda run: offset_after(run, "e", FOLLOW_FROM, 2 * FOLLOW_TOL)
            ),
        ),
        _ic_check(
            claim="The FTDO estimates the disturbance within the first second",
            source="L137",
            measure=worst(observer_time),
            rule=at_most(1.0, f"within the first second: |z2 - d|_inf <= {OBS_BAND:g} from <= 1 s"),
            unit="s",
            published=1.0,
            note=lambda r, x: (
                f"first time |z2 - d|_inf <= 0.05 for good: {_per_ic(r, observer_time)}; d here "
                "is d_lumped (equal to d(t) of L134 with the exact model)"
            ),
            breaks=_each_ic(lambda run: delayed(run, "z2", 1.5)),
        ),
    ]


# ----------------------------------------------------------------------------- L91-L97
def reaching_checks(values: Mapping[str, Any]) -> list[Check]:
    """s reaches 0 within the theorem's T_s,max (L97), corrected and as printed."""
    sys = reaching_system(values)
    printed, corrected = sys.bound(), sys.corrected_bound()
    return [
        _ic_check(
            claim=f"s reaches the surface within T_s,max ({label})",
            source="L91-L97",
            measure=worst(reach_time),
            rule=at_most(bound, "within T_s,max: a one-sided bound"),
            unit="s",
            published=bound,
            note=lambda r, x: (
                f"first time |s|_inf <= {S_TOL:g} for good: {_per_ic(r, reach_time)}; the bound "
                f"counts from T_o (observer converged); exact per-axis supremum "
                f"{sys.exact_supremum():.3f} s"
            ),
            breaks=lambda r: replaced(r, "ic3", lambda run: delayed(run, "s", corrected + 1.0)),
        )
        for label, bound in (("corrected, n^((1-mu2)/2)", corrected), ("as printed", printed))
    ]


# ----------------------------------------------------------------------------- Table 3
def _min_ratio(worse: str, better: str) -> Callable[[RunMap], float]:
    """min over x, y, z and IAE, ITAE of run ``worse`` / run ``better``."""
    return lambda r: float(
        np.min([position_metric(r[worse], m) / position_metric(r[better], m) for m in METRICS])
    )


def _cells(r: RunMap, x: float = 0.0) -> str:
    return " | ".join(
        f"{m} (x/y/z): "
        + "; ".join(
            f"{NAMES[c]} " + "/".join(f"{v:.3g}" for v in position_metric(r[f"t3-{c}"], m))
            for c in NAMES
        )
        for m in METRICS
    )


def table3_checks() -> list[Check]:
    """Table 3's ranking (L140-L146) on runs ``t3-<controller>``."""
    names, sign_runs = (
        tuple(f"t3-{c}" for c in NAMES),
        ("t3-ftdo-ismc", "t3-ntsmc-sign", "t3-bsmc-sign"),
    )
    common = dict(
        source="Table 3, L145-L146",
        rule=at_least(1.0, "lower on all 12 cells: min baseline / FTDO-ISMC > 1", strict=True),
        unit="x",
        published="FTDO-ISMC < NTSMC, BSMC",
        breaks=lambda r: replaced(r, "t3-ftdo-ismc", lambda run: scaled(run, "e", 30.0)),
    )

    def against(*baselines: str) -> Callable[[RunMap], float]:
        return lambda r: min(_min_ratio(b, "t3-ftdo-ismc")(r) for b in baselines)

    return [
        Check(
            claim="FTDO-ISMC has the lowest IAE and ITAE on x, y, z",
            measure=against("t3-ntsmc", "t3-bsmc"),
            needs=names,
            note=_cells,
            spread=True,
            **common,
        ),
        Check(
            claim="FTDO-ISMC has the lowest IAE and ITAE on x, y, z against the sign(s) baselines",
            measure=against("t3-ntsmc-sign", "t3-bsmc-sign"),
            needs=sign_runs,
            note=lambda r, x: (
                "the same laws and gains with sw = sign(s) (K = 2.5 > max sup |d_i|): they reject "
                "d exactly in continuous time, at the price of chattering (table 'Chattering'); "
                + "; ".join(
                    f"{n[3:]} IAE " + "/".join(f"{v:.3g}" for v in position_metric(r[n], "IAE"))
                    for n in sign_runs
                )
            ),
            **common,
        ),
        *ranking_checks(names),
    ]


def ranking_checks(names: tuple[str, ...]) -> list[Check]:
    """NTSMC against BSMC, and our FTDO-ISMC cells against convergence by 4.5 s."""

    def itae_over_iae(r: RunMap) -> float:
        run = r["t3-ftdo-ismc"]
        return float(np.max(position_metric(run, "ITAE") / position_metric(run, "IAE")))

    return [
        Check(
            claim="NTSMC has lower IAE and ITAE than BSMC on x, y, z",
            source="Table 3",
            measure=_min_ratio("t3-bsmc", "t3-ntsmc"),
            rule=at_least(1.0, "lower on all 6 cells: min BSMC / NTSMC > 1", strict=True),
            needs=names,
            unit="x",
            published="NTSMC < BSMC",
            note=lambda r, x: (
                _cells(r) + ". Baseline gains are not published: ours by the fairness "
                "rule (docs/assumptions.md), never tuned to Table 3"
            ),
            breaks=lambda r: {**r, "t3-ntsmc": r["t3-bsmc"], "t3-bsmc": r["t3-ntsmc"]},
            spread=True,
        ),
        Check(
            claim="Our Table 3 is consistent with convergence by 4.5 s: "
            "ITAE <= 4.5 IAE (FTDO-ISMC)",
            source="Table 3 vs L136",
            measure=itae_over_iae,
            rule=at_most(4.5, "an error gone after 4.5 s has ITAE / IAE <= 4.5 s"),
            needs=("t3-ftdo-ismc",),
            unit="s",
            published="published ITAE / IAE: 5.99, 6.03, 6.03 (> 4.5: inconsistent)",
            note="max over x, y, z of our ITAE / IAE (the time centre of |e|)",
            breaks=lambda r: replaced(
                r, "t3-ftdo-ismc", lambda run: offset_after(run, "e", 4.5, 0.02)
            ),
        ),
    ]


# ----------------------------------------------------------------------------- L83-L101
def _slope(var: str) -> Callable[[RunMap], float]:
    """d ln T / d ln |x0| of the sweep's ``var`` over the top two decades of its x0."""

    def f(r: RunMap) -> float:
        ds = r["sweep"].dataset
        x, T = np.asarray(ds[f"{var}_x0"].values), np.asarray(ds[var].values)
        hi = x >= x.max() / 100.0
        return float(np.polyfit(np.log(x[hi]), np.log(T[hi]), 1)[0])

    return f


def _grows(var: str) -> Callable[[RunMap], RunMap]:
    """The sweep's ``var`` growing like (x0 / min x0)^0.25: not fixed-time."""

    def f(r: RunMap) -> RunMap:
        ds = r["sweep"].dataset
        x = np.asarray(ds[f"{var}_x0"].values)
        return {"sweep": perturb(r["sweep"], **{var: ds[var].values * (x / x.min()) ** 0.25})}

    return f


def _observer_note(r: RunMap, x: float) -> str:
    ds = r["sweep"].dataset
    T, e = np.asarray(ds.obs.values), np.asarray(ds.obs_x0.values)
    over = e[T > 1.0]
    return (
        f"slope {x:.3g} of the time to |z2 - d| <= {OBS_BAND:g} from |z2(0) - d(0)| = "
        f"{e.min():g} .. {e.max():g} m/s^2 (exact model, L134's steepest channel): "
        f"bounded at {np.nanmax(T):.2f} s, the fixed-time behaviour L89 states; above the "
        "1 s of L137 from "
        + (f"{over.min():g} m/s^2 on" if len(over) else "no initial error in the sweep")
    )


def sweep_checks() -> list[Check]:
    """Which phases are fixed-time (run ``sweep``: settling against the initial size)."""
    common = dict(
        rule=at_most(
            FIXED_SLOPE, "fixed time: d ln T / d ln |x0| <= 0.05 over the top two decades"
        ),
        needs=("sweep",),
        unit="",
    )
    return [
        Check(
            claim="Observer phase (L87-L89): the FTDO's estimation time is bounded independently "
            "of the initial estimate error",
            source="L87-L89",
            measure=_slope("obs"),
            published="fixed time T_o",
            note=_observer_note,
            breaks=_grows("obs"),
            **common,
        ),
        Check(
            claim="Reaching phase (L91-L97): the time to s = 0 is bounded independently of s(0)",
            source="L97",
            measure=_slope("reach"),
            published="fixed time",
            note=lambda r, x: (
                f"slope {x:.3g}; reaching times of s' = -k1 s - k2 sig^mu1 s - k3 sig^mu2 s "
                "from |s(0)| = 1e-6 .. 1e6 (verify_bound, R^6)"
            ),
            breaks=_grows("reach"),
            **common,
        ),
        Check(
            claim="Total time (theorem, L83, L101): "
            "the settling of e1 is bounded independently of e1(0)",
            source="L83, L101",
            measure=_slope("settle"),
            published="T_total a fixed constant",
            note=lambda r, x: (
                f"slope {x:.3g} of the time into {SWEEP_BAND:g} m from e1(0) = 1 cm .. 100 m "
                "(e2(0) = 0, exact error dynamics): the sliding phase (Lemma 2) is finite-time "
                "only; its time grows like |e1(0)|^((1 - alpha1)/2) = |e1(0)|^0.25"
            ),
            breaks=_grows("settle"),
            **common,
        ),
    ]


def checks(values: Mapping[str, Mapping[str, Any]]) -> list[Check]:
    """Every check, in the order of the claims table (``values``: the runs' values)."""
    return ic_checks() + reaching_checks(values["ics"]) + table3_checks() + sweep_checks()
