"""Reproduce the UVMS paper (uvms-ftdo-ismc): the three-IC study, Table 3 and its claims.

Claims (L136-L146) are decided by stated rules that can fail (``report/claims.py``):
convergence "within approximately 4.5 seconds" (two-sided), "nearly identical" times,
the FTDO "within the first second", the helical path followed, the Table 3 ranking; the
theorem's phases against their bounds, and whether the total time is fixed-time, from
initial errors over four decades. Table 3's own internal consistency is stated beside it.
Gap-filling choices: docs/assumptions.md (UVMS).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import xarray as xr  # noqa: E402

from fixedtime.analysis.metrics import (  # noqa: E402
    iae,
    itae,
    sign_changes_per_second,
    total_variation,
)
from fixedtime.analysis.settling import verify_bound  # noqa: E402
from fixedtime.bounds import UvmsReaching  # noqa: E402
from fixedtime.core.functions import sig  # noqa: E402
from fixedtime.disturbances.uvms import UvmsDisturbance  # noqa: E402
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
from fixedtime.sim.integrators import integrate  # noqa: E402

PAPER = "uvms-ftdo-ismc"
ICS, TABLE3 = "uvms/ics", "uvms/table3"
BANDS = (1e-2, 1e-3)  # m, rad (and m/s, rad/s): "a small neighborhood of zero" (G-13)
OBS_BAND = 0.05  # m/s^2, rad/s^2: |z2 - d| (G-13)
S_TOL = 1e-3  # |s|_inf: reached the surface
SPREAD_TOL = 0.25  # "nearly identical": (max - min) / mean of the three times <= 25 %
FOLLOW_FROM, FOLLOW_TOL = 10.0, 1e-2  # s, m: "followed the desired helical path"
SWEEP = (0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0)  # m: |e1(0)|, four decades
SWEEP_BAND = 1e-3  # m
OBS_SWEEP = tuple(float(x) for x in np.logspace(-2, 4, 13))  # m/s^2: |z2(0) - d(0)|, 6 decades
FIXED_SLOPE = 0.05  # d ln T / d ln |x0| over the top two decades: fixed time saturates
CHATTER_FROM = 5.0  # s: after every transient
AXES = ("x", "y", "z")
NAMES = {"ftdo-ismc": "FTDO-ISMC", "ntsmc": "NTSMC", "bsmc": "BSMC"}
# Table 3 (L140-L144) exactly: controller -> metric -> (x, y, z)
PUBLISHED = {
    "ftdo-ismc": {"IAE": (0.142, 0.118, 0.095), "ITAE": (0.851, 0.712, 0.573)},
    "ntsmc": {"IAE": (0.381, 0.402, 0.355), "ITAE": (3.112, 3.245, 2.987)},
    "bsmc": {"IAE": (0.523, 0.487, 0.511), "ITAE": (5.234, 4.876, 5.102)},
}
UNITS = {"IAE": "m s", "ITAE": "m s^2"}


# ----------------------------------------------------------------------------- runs
RUNS: dict[str, tuple[RunSpec, str]] = {
    "ics": (RunSpec(ICS, "ftdo-ismc"), "ics/ftdo-ismc"),
    **{f"t3-{c}": (RunSpec(TABLE3, c), f"table3/{c}") for c in NAMES},
    # sensitivity: the baselines with sign(s) instead of the boundary layer
    **{
        f"t3-{c}-sign": (RunSpec(TABLE3, c, {f"{c}.switching": "sign"}), f"table3-sign/{c}")
        for c in ("ntsmc", "bsmc")
    },
}
IC_NAMES = ("ic1", "ic2", "ic3")
SPREAD_SPECS: dict[str, RunSpec] = {
    **{n: RunSpec(ICS, "ftdo-ismc", {"case": k + 1}) for k, n in enumerate(IC_NAMES)},
    **{f"t3-{c}": RunSpec(TABLE3, c) for c in NAMES},
}
# beyond the paper: uvms/montecarlo, true plant x U(0.8, 1.2), random phases,
# each controller on the same trials (one seed), the controllers on the nominal model
MC_SCENARIO, MC_TRIALS, MC_SEED = "uvms/montecarlo", 8, 10
N_BASE = len(RUNS) + len(NAMES)
N_RUNS = N_BASE + len(SPREAD_SPECS)  # the progress total with --claims-trials > 0


def split_ics(run: Run) -> dict[str, TrialRun]:
    """The batched ``uvms/ics`` run as one :class:`TrialRun` per initial state."""
    ds = run.dataset
    return {n: TrialRun(ds.isel(trial=k), run.values) for k, n in enumerate(IC_NAMES)}


# ----------------------------------------------------------------------------- measures
def _t(run: Run) -> np.ndarray:
    return np.asarray(run.dataset.time.values, float)


def _first_time(ok: np.ndarray, t: np.ndarray) -> float:
    """First time from which ``ok`` holds for good (NaN if the last sample fails)."""
    bad = np.nonzero(~np.asarray(ok, bool))[0]
    if len(bad) == 0:
        return float(t[0])
    return float(t[bad[-1] + 1]) if bad[-1] + 1 < len(t) else float("nan")


def _inf_norm(da: xr.DataArray) -> np.ndarray:
    comp = [d for d in da.dims if d != "time"]
    return np.asarray(np.abs(da).max(comp).values, float) if comp else np.abs(da.values)


def settle(run: Run, band: float, var: str = "e") -> float:
    """First time from which |var|_inf <= band for good."""
    return _first_time(_inf_norm(run.dataset[var]) <= band, _t(run))


def convergence(run: Run, band: float) -> float:
    """Both e1 and e2 ("position ... and velocity", L136) inside ``band`` for good."""
    return max(settle(run, band, "e"), settle(run, band, "e_dot"))


def observer_time(run: Run, band: float = OBS_BAND) -> float:
    """First time from which |z2 - d_lumped|_inf <= band for good."""
    ds = run.dataset
    err = _inf_norm(ds.z2 - ds.d_lumped.values)
    return _first_time(err <= band, _t(run))


def reach_time(run: Run, tol: float = S_TOL) -> float:
    return settle(run, tol, "s")


def position_metric(run: Run, metric: str) -> np.ndarray:
    """IAE or ITAE of e_x, e_y, e_z over the run (trapezoid on the logged grid)."""
    e = run.dataset.e.isel(e_component=slice(0, 3))
    f = iae if metric == "IAE" else itae
    return np.asarray(f(e).values, float)


def _ratio(a: float, b: float) -> float:
    return a / b if b > 0 else float("nan")


# ----------------------------------------------------------------------------- breaks
def _interp_time(run: Run, var: str, source_t: np.ndarray) -> np.ndarray:
    da = run.dataset[var]
    t = _t(run)
    vals = np.asarray(da.transpose("time", ...).values, float)
    flat = vals.reshape(len(t), -1)
    out = np.stack([np.interp(source_t, t, flat[:, k]) for k in range(flat.shape[1])], axis=1)
    return out.reshape(vals.shape)


def stretched(run: Run, factor: float, names: tuple[str, ...] = ("e", "e_dot", "s")) -> TrialRun:
    """The transients of ``names`` ``factor`` times slower."""
    return perturb(run, **{n: _interp_time(run, n, _t(run) / factor) for n in names})


def delayed(run: Run, var: str, delay: float) -> TrialRun:
    """``var(t - delay)``, held at its initial value before ``delay``."""
    return perturb(run, **{var: _interp_time(run, var, _t(run) - delay)})


def offset_after(run: Run, var: str, t0: float, value: float) -> TrialRun:
    vals = np.asarray(run.dataset[var].values, float).copy()
    vals[_t(run) >= t0] += value
    return perturb(run, **{var: vals})


def scaled(run: Run, var: str, factor: float) -> TrialRun:
    return perturb(run, **{var: np.asarray(run.dataset[var].values, float) * factor})


# ----------------------------------------------------------------------------- claims
def ic_checks() -> list[Check]:
    """The three-IC claims (L136-L137) on runs ``ic1``-``ic3``."""
    src = "L136-L137"

    def worst(band: float) -> Callable[[RunMap], float]:
        return lambda r: float(np.max([convergence(r[n], band) for n in IC_NAMES]))

    def times_note(band: float) -> Callable[[RunMap, float], str]:
        def note(r: RunMap, x: float) -> str:
            t = ", ".join(f"{n.upper()} {convergence(r[n], band):.3f} s" for n in IC_NAMES)
            return (
                f"last entry of both |e1|_inf and |e2|_inf into {band:g} (m, rad; m/s, rad/s) "
                f"for good: {t}; the claim read as the slowest of the three"
            )

        return note

    def slower(r: RunMap) -> RunMap:
        return {**r, **{n: stretched(r[n], 2.0) for n in IC_NAMES}}

    def spread(r: RunMap) -> float:
        ts = np.array([convergence(r[n], BANDS[0]) for n in IC_NAMES])
        return float((ts.max() - ts.min()) / ts.mean())

    def ic3_slower(r: RunMap) -> RunMap:
        return {**r, "ic3": stretched(r["ic3"], 3.0)}

    def follow(r: RunMap) -> float:
        out = []
        for n in IC_NAMES:
            e = r[n].dataset.e.isel(e_component=slice(0, 3))
            out.append(float(np.abs(e.sel(time=slice(FOLLOW_FROM, None))).max()))
        return max(out)

    def drift(r: RunMap) -> RunMap:
        return {**r, "ic2": offset_after(r["ic2"], "e", FOLLOW_FROM, 2 * FOLLOW_TOL)}

    def obs(r: RunMap) -> float:
        return float(np.max([observer_time(r[n]) for n in IC_NAMES]))

    def late_obs(r: RunMap) -> RunMap:
        return {**r, **{n: delayed(r[n], "z2", 1.5) for n in IC_NAMES}}

    checks = [
        Check(
            claim=f"e1 and e2 converge to a small neighbourhood of zero within about 4.5 s "
            f"(band {band:g})",
            source=src,
            measure=worst(band),
            rule=about(4.5, words="within approximately 4.5 s: 4.5 s +-25 %, two-sided"),
            needs=IC_NAMES,
            unit="s",
            published=4.5,
            note=times_note(band),
            breaks=slower,
            spread=True,
        )
        for band in BANDS
    ]
    checks += [
        Check(
            claim="The convergence time is nearly identical for the three initial states",
            source=src,
            measure=spread,
            rule=at_most(SPREAD_TOL, "nearly identical: (max - min) / mean of the three <= 25 %"),
            needs=IC_NAMES,
            unit="",
            published="nearly identical",
            note=lambda r, x: (
                f"times into {BANDS[0]:g}: "
                + ", ".join(f"{convergence(r[n], BANDS[0]):.3f} s" for n in IC_NAMES)
                + ". The sliding phase (Lemma 2) is finite-time, so the time grows with the "
                "initial error (see 'Fixed-time or not'); IC1-IC3 span 0.2-2 m"
            ),
            breaks=ic3_slower,
            spread=True,
        ),
        Check(
            claim="The end effector follows the helical path from all three initial states",
            source="L136",
            measure=follow,
            rule=at_most(
                FOLLOW_TOL, f"accurately followed: |e_xyz| <= 1 cm after {FOLLOW_FROM:g} s"
            ),
            needs=IC_NAMES,
            unit="m",
            published="accurately followed",
            note=f"max |e_x|, |e_y|, |e_z| over [{FOLLOW_FROM:g}, 20] s, all ICs",
            breaks=drift,
            spread=True,
        ),
        Check(
            claim="The FTDO estimates the disturbance within the first second",
            source="L137",
            measure=obs,
            rule=at_most(1.0, f"within the first second: |z2 - d|_inf <= {OBS_BAND:g} from <= 1 s"),
            needs=IC_NAMES,
            unit="s",
            published=1.0,
            note=lambda r, x: (
                "first time |z2 - d|_inf <= 0.05 for good: "
                + ", ".join(f"{n.upper()} {observer_time(r[n]):.3f} s" for n in IC_NAMES)
                + "; d here is d_lumped (equal to d(t) of L134 with the exact model)"
            ),
            breaks=late_obs,
            spread=True,
        ),
    ]
    return checks


def reaching_checks(values: Mapping[str, Any]) -> list[Check]:
    """s reaches 0 within the theorem's T_s,max (L97), corrected and as printed."""
    sys = reaching_system(values)
    printed, corrected = sys.bound(), sys.corrected_bound()

    def worst(r: RunMap) -> float:
        return float(np.max([reach_time(r[n]) for n in IC_NAMES]))

    def late(r: RunMap) -> RunMap:
        return {**r, "ic3": delayed(r["ic3"], "s", corrected + 1.0)}

    return [
        Check(
            claim=f"s reaches the surface within T_s,max ({label})",
            source="L91-L97",
            measure=worst,
            rule=at_most(bound, "within T_s,max: a one-sided bound"),
            needs=IC_NAMES,
            unit="s",
            published=bound,
            note=lambda r, x: (
                f"first time |s|_inf <= {S_TOL:g} for good: "
                + ", ".join(f"{n.upper()} {reach_time(r[n]):.3f} s" for n in IC_NAMES)
                + f"; the bound counts from T_o (observer converged); exact per-axis supremum "
                f"{sys.exact_supremum():.3f} s"
            ),
            breaks=late,
            spread=True,
        )
        for label, bound in (("corrected, n^((1-mu2)/2)", corrected), ("as printed", printed))
    ]


def table3_checks() -> list[Check]:
    """Table 3's ranking (L140-L146) on runs ``t3-<controller>``."""
    src = "Table 3, L145-L146"
    names = tuple(f"t3-{c}" for c in NAMES)

    def min_ratio(worse: str, better: str) -> Callable[[RunMap], float]:
        def f(r: RunMap) -> float:
            out = []
            for m in ("IAE", "ITAE"):
                out += list(position_metric(r[worse], m) / position_metric(r[better], m))
            return float(np.min(out))

        return f

    def note(r: RunMap, x: float) -> str:
        parts = []
        for m in ("IAE", "ITAE"):
            cells = "; ".join(
                f"{NAMES[c]} " + "/".join(f"{v:.3g}" for v in position_metric(r[f"t3-{c}"], m))
                for c in NAMES
            )
            parts.append(f"{m} (x/y/z): {cells}")
        return " | ".join(parts)

    def ftdo_worse(r: RunMap) -> RunMap:
        return {**r, "t3-ftdo-ismc": scaled(r["t3-ftdo-ismc"], "e", 30.0)}

    def swapped(r: RunMap) -> RunMap:
        return {**r, "t3-ntsmc": r["t3-bsmc"], "t3-bsmc": r["t3-ntsmc"]}

    def ftdo_best(r: RunMap) -> float:
        return min(
            min_ratio("t3-ntsmc", "t3-ftdo-ismc")(r), min_ratio("t3-bsmc", "t3-ftdo-ismc")(r)
        )

    def itae_over_iae(r: RunMap) -> float:
        run = r["t3-ftdo-ismc"]
        return float(np.max(position_metric(run, "ITAE") / position_metric(run, "IAE")))

    return [
        Check(
            claim="FTDO-ISMC has the lowest IAE and ITAE on x, y, z",
            source=src,
            measure=ftdo_best,
            rule=at_least(1.0, "lower on all 12 cells: min baseline / FTDO-ISMC > 1", strict=True),
            needs=names,
            unit="x",
            published="FTDO-ISMC < NTSMC, BSMC",
            note=note,
            breaks=ftdo_worse,
            spread=True,
        ),
        Check(
            claim="FTDO-ISMC has the lowest IAE and ITAE on x, y, z against the sign(s) baselines",
            source=src,
            measure=lambda r: min(
                min_ratio("t3-ntsmc-sign", "t3-ftdo-ismc")(r),
                min_ratio("t3-bsmc-sign", "t3-ftdo-ismc")(r),
            ),
            rule=at_least(1.0, "lower on all 12 cells: min baseline / FTDO-ISMC > 1", strict=True),
            needs=("t3-ftdo-ismc", "t3-ntsmc-sign", "t3-bsmc-sign"),
            unit="x",
            published="FTDO-ISMC < NTSMC, BSMC",
            note=lambda r, x: (
                "the same laws and gains with sw = sign(s) (K = 2.5 > max sup |d_i|): they reject "
                "d exactly in continuous time, at the price of chattering (table 'Chattering'); "
                + "; ".join(
                    f"{n[3:]} IAE " + "/".join(f"{v:.3g}" for v in position_metric(r[n], "IAE"))
                    for n in ("t3-ftdo-ismc", "t3-ntsmc-sign", "t3-bsmc-sign")
                )
            ),
            breaks=ftdo_worse,
        ),
        Check(
            claim="NTSMC has lower IAE and ITAE than BSMC on x, y, z",
            source="Table 3",
            measure=min_ratio("t3-bsmc", "t3-ntsmc"),
            rule=at_least(1.0, "lower on all 6 cells: min BSMC / NTSMC > 1", strict=True),
            needs=names,
            unit="x",
            published="NTSMC < BSMC",
            note=lambda r, x: (
                note(r, x) + ". Baseline gains are not published: ours by the fairness "
                "rule (docs/assumptions.md), never tuned to Table 3"
            ),
            breaks=swapped,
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
            breaks=lambda r: {**r, "t3-ftdo-ismc": offset_after(r["t3-ftdo-ismc"], "e", 4.5, 0.02)},
        ),
    ]


def sweep_checks() -> list[Check]:
    """Which phases are fixed-time (run ``sweep``: settling against the initial size)."""

    def slope(var: str) -> Callable[[RunMap], float]:
        def f(r: RunMap) -> float:
            ds = r["sweep"].dataset
            x, T = np.asarray(ds[f"{var}_x0"].values), np.asarray(ds[var].values)
            hi = x >= x.max() / 100.0  # the top two decades
            return float(np.polyfit(np.log(x[hi]), np.log(T[hi]), 1)[0])

        return f

    def grows(var: str) -> Callable[[RunMap], RunMap]:
        def f(r: RunMap) -> RunMap:
            ds = r["sweep"].dataset
            x = np.asarray(ds[f"{var}_x0"].values)
            return {"sweep": perturb(r["sweep"], **{var: ds[var].values * (x / x.min()) ** 0.25})}

        return f

    rule = at_most(FIXED_SLOPE, "fixed time: d ln T / d ln |x0| <= 0.05 over the top two decades")

    def obs_note(r: RunMap, x: float) -> str:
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

    return [
        Check(
            claim="Observer phase (L87-L89): the FTDO's estimation time is bounded independently "
            "of the initial estimate error",
            source="L87-L89",
            measure=slope("obs"),
            rule=rule,
            needs=("sweep",),
            unit="",
            published="fixed time T_o",
            note=obs_note,
            breaks=grows("obs"),
        ),
        Check(
            claim="Reaching phase (L91-L97): the time to s = 0 is bounded independently of s(0)",
            source="L97",
            measure=slope("reach"),
            rule=rule,
            needs=("sweep",),
            unit="",
            published="fixed time",
            note=lambda r, x: (
                f"slope {x:.3g}; reaching times of s' = -k1 s - k2 sig^mu1 s - k3 sig^mu2 s "
                "from |s(0)| = 1e-6 .. 1e6 (verify_bound, R^6)"
            ),
            breaks=grows("reach"),
        ),
        Check(
            claim="Total time (theorem, L83, L101): "
            "the settling of e1 is bounded independently of e1(0)",
            source="L83, L101",
            measure=slope("settle"),
            rule=rule,
            needs=("sweep",),
            unit="",
            published="T_total a fixed constant",
            note=lambda r, x: (
                f"slope {x:.3g} of the time into {SWEEP_BAND:g} m from e1(0) = 1 cm .. 100 m "
                "(e2(0) = 0, exact error dynamics): the sliding phase (Lemma 2) is finite-time "
                "only; its time grows like |e1(0)|^((1 - alpha1)/2) = |e1(0)|^0.25"
            ),
            breaks=grows("settle"),
        ),
    ]


def all_checks(values: Mapping[str, Mapping[str, Any]]) -> list[Check]:
    return ic_checks() + reaching_checks(values["ics"]) + table3_checks() + sweep_checks()


# ----------------------------------------------------------------------------- bounds
def reaching_system(values: Mapping[str, Any]) -> UvmsReaching:
    """The reaching law of a run's FTDO-ISMC keys (smallest diagonal entries)."""
    return UvmsReaching(
        k1=float(min(values["ftdo-ismc.k1"])),
        k2=float(min(values["ftdo-ismc.k2"])),
        k3=float(min(values["ftdo-ismc.k3"])),
        mu1=float(values["ftdo-ismc.mu1"]),
        mu2=float(values["ftdo-ismc.mu2"]),
        n=6,
    )


def sliding_sweep(
    values: Mapping[str, Any],
    e1_0: tuple[float, ...] = SWEEP,
    band: float = SWEEP_BAND,
    t_final: float = 60.0,
    dt: float = 1e-3,
) -> np.ndarray:
    """Settling of |e1| into ``band`` from e1(0) in ``e1_0``, e2(0) = 0, of one channel of
    FTDO-ISMC's exact closed loop with the observer converged (notes Sec. 1.8: independent
    of the plant; tests hold the full plant to it): e1' = e2, s = e2 + I,
    I' = beta1 sig^a1(e1) + beta2 sig^a2(e2), s' = -k1 s - k2 sig^mu1(s) - k3 sig^mu2(s).
    RK4; NaN where not settled by ``t_final``."""
    g = {k: values[f"ftdo-ismc.{k}"] for k in ("alpha1", "alpha2", "mu1", "mu2")}
    b1, b2, k1, k2, k3 = (
        float(min(values[f"ftdo-ismc.{k}"])) for k in ("beta1", "beta2", "k1", "k2", "k3")
    )

    def f(t: Any, x: Any) -> Any:
        e1, e2, integral = x
        s = e2 + integral
        rate = b1 * sig(e1, g["alpha1"]) + b2 * sig(e2, g["alpha2"])
        sd = -k1 * s - k2 * sig(s, g["mu1"]) - k3 * sig(s, g["mu2"])
        return (e2, sd - rate, rate)

    x0 = jnp.asarray(e1_0, float)
    z = jnp.zeros_like(x0)
    ts, xs = jax.jit(lambda x: integrate(f, x, 0.0, dt, int(round(t_final / dt))))((x0, z, z))
    e1, t = np.asarray(xs[0]), np.asarray(ts)
    out = []
    for j in range(len(e1_0)):
        out.append(_first_time(np.abs(e1[:, j]) <= band, t))
    return np.asarray(out, float)


def observer_sweep(
    values: Mapping[str, Any],
    eps0: tuple[float, ...] = OBS_SWEEP,
    band: float = OBS_BAND,
    t_final: float = 5.0,
    dt: float = 1e-4,
) -> np.ndarray:
    """Time for |z2 - d| into ``band`` for good from an initial estimate error
    z2(0) - d(0) = -eps0 (z1(0) = e2(0)), of the FTDO's error dynamics with the exact model
    (phi cancels, notes Sec. 3) on L134's steepest channel (largest sup |d'|)::

        eps1' = -kappa1 sig^g1(eps1) - kappa2 sig^g2(eps1) + eps2
        eps2' = -kappa3 sig^(2 g1 - 1)(eps1) - kappa4 sig^(2 g2 - 1)(eps1)
                - kappa_x sig^(g1 + g2 - 1)(eps1) - d'(t)

    RK4 at ``dt`` (0.1 ms: the sig^2 term is stiff at large errors); NaN where not settled."""
    dist = UvmsDisturbance()
    a, w, ph = (np.asarray(v, float) for v in (dist.amplitude, dist.frequency, dist.phase))
    i = int(np.argmax(a * w))
    k1, k2, k3, k4, kx = (
        float(values[f"ftdo-ismc.{k}"][i])
        for k in ("kappa1", "kappa2", "kappa3", "kappa4", "kappa_cross")
    )
    g1, g2 = float(values["ftdo-ismc.gamma1"]), float(values["ftdo-ismc.gamma2"])

    def f(t: Any, x: Any) -> Any:
        e1, e2 = x
        d_dot = a[i] * w[i] * jnp.cos(w[i] * t + ph[i])
        r1 = -k1 * sig(e1, g1) - k2 * sig(e1, g2) + e2
        r2 = -k3 * sig(e1, 2 * g1 - 1) - k4 * sig(e1, 2 * g2 - 1) - kx * sig(e1, g1 + g2 - 1)
        return (r1, r2 - d_dot)

    x0 = jnp.asarray(eps0, float)
    n = int(round(t_final / dt))
    ts, xs = jax.jit(lambda x: integrate(f, x, 0.0, dt, n))((jnp.zeros_like(x0), -x0))
    e2, t = np.abs(np.asarray(xs[1])), np.asarray(ts)
    return np.asarray([_first_time(e2[:, j] <= band, t) for j in range(len(eps0))], float)


def sweep_run(values: Mapping[str, Any]) -> tuple[TrialRun, dict[str, Any]]:
    """The ``sweep`` run of the fixed-time checks and the reaching verify_bound result."""
    sys = reaching_system(values)
    res = verify_bound(sys)
    reach = np.asarray(res["settling_times"], float)
    key = np.round(np.log10(reach[:, 0]), 9)  # one magnitude, many directions (ulp apart)
    groups = np.unique(key)
    mags = 10.0**groups
    worst = np.array([reach[key == g, 1].max() for g in groups])
    settle_t = sliding_sweep(values)
    ds = xr.Dataset(
        {
            "settle": ("settle_x0", settle_t),
            "reach": ("reach_x0", worst),
            "obs": ("obs_x0", observer_sweep(values)),
        },
        coords={"settle_x0": np.asarray(SWEEP), "reach_x0": mags, "obs_x0": np.asarray(OBS_SWEEP)},
    )
    return TrialRun(ds, values), res


# ----------------------------------------------------------------------------- tables
def table3_frame(got: Mapping[str, Run]) -> pd.DataFrame:
    rows = []
    for m in ("IAE", "ITAE"):
        for c, label in NAMES.items():
            ours = position_metric(got[f"t3-{c}"], m)
            for i, ax in enumerate(AXES):
                pub = PUBLISHED[c][m][i]
                rows.append(
                    {
                        "metric": m,
                        "axis": ax,
                        "controller": label,
                        "ours": float(ours[i]),
                        "published": pub,
                        "ratio": float(ours[i]) / pub,
                    }
                )
    return pd.DataFrame(rows)


def sign_frame(got: Mapping[str, Run]) -> pd.DataFrame:
    rows = []
    for c in ("ntsmc", "bsmc"):
        for sw, name in (("sat (default)", f"t3-{c}"), ("sign", f"t3-{c}-sign")):
            row: dict[str, Any] = {"controller": NAMES[c], "switching": sw}
            for m in ("IAE", "ITAE"):
                v = position_metric(got[name], m)
                row.update({f"{m} {ax} [{UNITS[m]}]": float(v[i]) for i, ax in enumerate(AXES)})
            rows.append(row)
    return pd.DataFrame(rows)


def consistency_frame(got: Mapping[str, Run]) -> pd.DataFrame:
    """ITAE / IAE of every cell (the time centre of |e|), published and ours; and the
    least mean |e| over [4.5, 20] s the published FTDO-ISMC numbers imply."""
    rows = []
    for c, label in NAMES.items():
        ours = position_metric(got[f"t3-{c}"], "ITAE") / position_metric(got[f"t3-{c}"], "IAE")
        for i, ax in enumerate(AXES):
            pub_iae, pub_itae = PUBLISHED[c]["IAE"][i], PUBLISHED[c]["ITAE"][i]
            rows.append(
                {
                    "controller": label,
                    "axis": ax,
                    "published ITAE/IAE [s]": pub_itae / pub_iae,
                    "ours ITAE/IAE [s]": float(ours[i]),
                    "published ITAE - 4.5 IAE [m s^2]": pub_itae - 4.5 * pub_iae,
                    # ITAE <= 4.5 IAE + 15.5 int_4.5^20 |e|: the mean over the 15.5 s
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
    rows = []
    for name in ("t3-ftdo-ismc", "t3-ntsmc", "t3-bsmc", "t3-ntsmc-sign", "t3-bsmc-sign"):
        u = got[name].dataset.u
        rows.append(
            {
                "run": name[3:],
                f"TV of tau after {CHATTER_FROM:g} s [N, N m]": float(
                    total_variation(u, t_start=CHATTER_FROM).sum()
                ),
                "sign changes of tau [1/s] (worst channel)": float(
                    sign_changes_per_second(u, t_start=CHATTER_FROM).max()
                ),
                "peak |tau| [N, N m]": float(np.abs(u).max()),
            }
        )
    return pd.DataFrame(rows)


def settling_frame(runs: Mapping[str, Run]) -> pd.DataFrame:
    rows = []
    for n in IC_NAMES:
        r = runs[n]
        row: dict[str, Any] = {"IC": n.upper()}
        for band in BANDS:
            row[f"e1 into {band:g} [s]"] = settle(r, band, "e")
            row[f"e2 into {band:g} [s]"] = settle(r, band, "e_dot")
        row["|s|_inf <= 1e-3 [s]"] = reach_time(r)
        row["|z2 - d|_inf <= 0.05 [s]"] = observer_time(r)
        row["|e1(0)|_inf [m, rad]"] = float(_inf_norm(r.dataset.e)[0])
        rows.append(row)
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- figures
def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figure_path(ds: xr.Dataset, path: Path) -> Path:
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
    return _save(fig, path)


def figure_components(ds: xr.Dataset, var: str, ylabel: str, title: str, path: Path) -> Path:
    fig, axes = plt.subplots(3, 2, figsize=(9, 7), sharex=True)
    names = ("x", "y", "z", "psi", "theta1", "theta2")
    for j, ax in enumerate(axes.T.ravel()):
        for k in range(ds.sizes["trial"]):
            ax.plot(ds.time, ds[var].isel(trial=k)[:, j], lw=1, label=f"IC{k + 1}")
        ax.set_ylabel(f"{ylabel}_{names[j]}")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(title)
    return _save(fig, path)


def figure_observer(ds: xr.Dataset, path: Path) -> Path:
    fig, axes = plt.subplots(3, 2, figsize=(9, 7), sharex=True)
    names = ("x", "y", "z", "psi", "theta1", "theta2")
    d = ds.isel(trial=2)
    for j, ax in enumerate(axes.T.ravel()):
        ax.plot(d.time, d.d_lumped[:, j], "k", lw=1.5, label="d (true, lumped)")
        ax.plot(d.time, d.z2[:, j], "C1--", lw=1, label="z2 (FTDO)")
        ax.set_ylabel(f"d_{names[j]}")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle("Disturbance d against the FTDO estimate z2 (IC3; implied by L137)")
    return _save(fig, path)


def figure_tau(runs: Mapping[str, Run], path: Path) -> Path:
    fig, axes = plt.subplots(3, 2, figsize=(9, 7), sharex=True)
    names = ("X (surge)", "Y (sway)", "Z (heave)", "N (yaw)", "tau1", "tau2")
    for c, label in NAMES.items():
        u = runs[f"t3-{c}"].dataset.u
        for j, ax in enumerate(axes.T.ravel()):
            ax.plot(u.time, u[:, j], lw=0.8, label=label)
    for j, ax in enumerate(axes.T.ravel()):
        ax.set_ylabel(names[j])
        ax.grid(alpha=0.3)
        ax.set_ylim(-200, 200) if j < 4 else None
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle("Control input tau [N, N m], Table 3 run (IC1); clipped to +-200 for forces")
    return _save(fig, path)


def figure_s(ds: xr.Dataset, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for k in range(ds.sizes["trial"]):
        ax.semilogy(ds.time, _inf_norm(ds.s.isel(trial=k)) + 1e-12, lw=1, label=f"IC{k + 1}")
    ax.axhline(S_TOL, color="k", ls=":", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|s|_inf")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("Integral sliding variable s (L71)")
    return _save(fig, path)


def figure_sweep(sweep: xr.Dataset, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(7, 3.8))
    ax.loglog(sweep.settle_x0, sweep.settle, "o-", label=f"e1 into {SWEEP_BAND:g} m (sliding)")
    ax.loglog(sweep.reach_x0, sweep.reach, "s-", ms=3, label="s to 0 (reaching), worst direction")
    ax.loglog(sweep.obs_x0, sweep.obs, "^-", ms=3, label=f"|z2 - d| into {OBS_BAND:g} (observer)")
    ax.set_xlabel("initial size |e1(0)| [m], |s(0)| or |z2(0) - d(0)| [m/s^2]")
    ax.set_ylabel("time [s]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title("Fixed-time or not: settling against initial size")
    return _save(fig, path)


# ----------------------------------------------------------------------------- reproduce
def gather(runs: RunSource, rdir: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """Every run the checks read (simulated, resumed or replayed by ``runs``): RUNS, the
    three ICs split out of ``ics``, and ``sweep``; and the reaching verify_bound result."""
    got: dict[str, Any] = {
        name: runs.run(spec.scenario, spec.controller, dict(spec.overrides), rdir / sub)
        for name, (spec, sub) in RUNS.items()
    }
    got.update(split_ics(got["ics"]))
    runs.stage("analysing", "bounds and the four-decade sweep")
    got["sweep"], reach_res = sweep_run(got["ics"].values)
    return got, reach_res


def reproduce(out_dir: Path, runs: RunSource | None = None, claims_trials: int = 0) -> Summary:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = runs or RunSource("uvms")
    if claims_trials <= 0:
        runs.progress.total = N_BASE
    rdir = out / "runs"
    got, reach_res = gather(runs, rdir)
    sweep = got["sweep"]
    checks = all_checks({"ics": got["ics"].values})
    claims = [c.decide(got) for c in checks]
    if claims_trials > 0:
        claims = decide_over(
            checks, claims, SPREAD_SPECS, claims_trials, rdir / "claims", runs=runs
        )

    mc = {
        c: runs.montecarlo(
            MC_SCENARIO,
            MC_TRIALS,
            rdir / "montecarlo" / c,
            controller=c,
            seed=MC_SEED,
            scheduler="synchronous",
        )
        for c in NAMES
    }

    runs.stage("writing", "figures and tables")
    mc_t = montecarlo_frame(mc)
    mc_t.to_csv(out / "montecarlo.csv", index=False)
    ds = got["ics"].dataset
    figure_path(ds, out / "fig_path.png")
    figure_components(ds, "e", "e1", "Position errors e1 = eta - eta_d", out / "fig_e1.png")
    figure_components(ds, "e_dot", "e2", "Velocity errors e2", out / "fig_e2.png")
    figure_observer(ds, out / "fig_d_z2.png")
    figure_tau(got, out / "fig_tau.png")
    figure_s(ds, out / "fig_s.png")
    figure_sweep(sweep.dataset, out / "fig_sweep.png")
    t3 = table3_frame(got)
    t3.to_csv(out / "table3.csv", index=False)
    consistency = consistency_frame(got)
    consistency.to_csv(out / "table3_consistency.csv", index=False)
    sign = sign_frame(got)
    sign.to_csv(out / "table3_sign.csv", index=False)
    chatter = chattering_frame(got)
    chatter.to_csv(out / "chattering.csv", index=False)
    settle_t = settling_frame(got)
    settle_t.to_csv(out / "ics_settling.csv", index=False)
    sys = reaching_system(got["ics"].values)
    sw = sweep.dataset
    sweep_t = pd.DataFrame(
        {"|e1(0)| [m]": sw.settle_x0.values, f"e1 into {SWEEP_BAND:g} m [s]": sw.settle.values}
    )
    sweep_t.to_csv(out / "sweep.csv", index=False)
    obs_t = pd.DataFrame(
        {
            "|z2(0) - d(0)| [m/s^2]": sw.obs_x0.values,
            f"|z2 - d| into {OBS_BAND:g} [s]": sw.obs.values,
        }
    )
    obs_t.to_csv(out / "observer_sweep.csv", index=False)
    bounds_t = pd.DataFrame(
        {
            "quantity": [
                "T_s,max as printed (L96 lambda3, Lemma 1) [s]",
                "T_s,max corrected, lambda3 x n^((1-mu2)/2), n = 6 [s]",
                "exact per-axis supremum, int_0^inf ds / (k1 s + k2 s^mu1 + k3 s^mu2) [s]",
                "measured max reaching time, |s(0)| in 1e-6..1e6, 10 directions in R^6 [s]",
                "verify_bound label (printed)",
                "T_o,max (observer)",
                "measured max observer time, |z2(0) - d(0)| in 1e-2..1e4 m/s^2 [s]",
                "T_r (sliding, Lemma 2)",
            ],
            "value": [
                sys.bound(),
                sys.corrected_bound(),
                sys.exact_supremum(),
                reach_res["max_settling_time"],
                reach_res["label"],
                "not computable: c1, c2 undefined and the L87-L89 argument unsound (notes Sec. 3)",
                float(np.nanmax(sweep.dataset.obs.values)),
                "finite-time only: grows with the initial error (sweep below)",
            ],
        }
    )
    bounds_t.to_csv(out / "bounds.csv", index=False)
    claims_frame(claims).to_csv(out / "claims.csv", index=False)

    runs.stage("reporting", "report.md, report.html")
    doc = Document("Reproduction: FTDO-ISMC for UVMS end-effector tracking", nav=INDEX_NAV)
    doc.text(
        f"Paper: {PAPER}. Scenarios uvms/ics (FTDO-ISMC, IC1-IC3 batched) and uvms/table3 "
        "(FTDO-ISMC, NTSMC, BSMC from IC1). The paper prints no initial states, step size, "
        "baseline laws or gains: ours are stated in docs/assumptions.md (UVMS). With the exact "
        "model the task-space error dynamics do not depend on the plant (notes Sec. 1.8), so "
        "the tracking numbers depend on laws, gains, d(t), initial errors and sampling only."
    )
    doc.heading("Claims")
    if claims_trials > 0:
        doc.text(
            f"Claims marked with a fraction are also decided on {claims_trials} trials of the "
            "claims distribution (each channel of e1(0), e2(0) of the IC x U(0.8, 1.2), "
            "disturbance phases U(0, 2 pi)), with the 95 % Wilson interval."
        )
    doc.table(claims_frame(claims))
    doc.heading("Three initial states")
    for name, cap in (
        ("fig_path.png", "3-D end-effector path against the helix"),
        ("fig_e1.png", "position errors e1"),
        ("fig_e2.png", "velocity errors e2"),
        ("fig_d_z2.png", "d against the FTDO estimate z2"),
        ("fig_s.png", "sliding variable s"),
    ):
        doc.image(name, cap)
    doc.table(settle_t)
    doc.heading("Table 3")
    doc.text(
        "IAE and ITAE of e_x, e_y, e_z over 20 s from IC1 (G-15), ours beside the published "
        "cells. Baselines: the fairness rule of docs/assumptions.md (equal nominal "
        "convergence time, K = 2.5 > max sup |d_i|, sat(s/0.05)); their gains are not "
        "published, so the NTSMC/BSMC order is ours, not a reproduction."
    )
    doc.table(t3)
    doc.heading("Internal consistency of the published Table 3")
    doc.text(
        "If the error vanished after 4.5 s (L136), ITAE <= 4.5 IAE in every cell. The "
        "published FTDO-ISMC cells have ITAE/IAE = 5.99, 6.03, 6.03 s: they imply a leftover "
        "error after 4.5 s, which contradicts the theorem's exact convergence (not the 'small "
        "neighbourhood' wording). A ratio near 10 = T/2 (BSMC) is a persistent error with a "
        "negligible transient. Our cells beside them:"
    )
    doc.table(consistency)
    doc.heading("Baselines with sign(s) (sensitivity)")
    doc.table(sign)
    doc.heading("Chattering")
    doc.table(chatter)
    doc.image("fig_tau.png", "tau of the three controllers")
    doc.heading("Monte Carlo (beyond the paper)")
    doc.text(
        f"uvms/montecarlo, {MC_TRIALS} trials (seed {MC_SEED}, the same trials for each "
        "controller): every mass and Table 1 hydrodynamic coefficient of the true plant x "
        "U(0.8, 1.2), disturbance phases U(0, 2 pi); the controllers keep the nominal model, "
        "so the mismatch joins the lumped disturbance d_lumped the FTDO estimates. Not a claim "
        "of the paper: no verdict, numbers only."
    )
    doc.table(mc_t)
    doc.heading("Fixed-time or not")
    doc.text(
        "Phase 1 (observer, L87-L89): its Lyapunov argument is unsound (V_o holds only eps1) "
        "and T_o,max has undefined constants, so no bound is computed; measured from initial "
        "estimate errors over six decades, the time saturates (fixed-time behaviour), but "
        "above the 1 s of L137 for large errors. Phase 2 (reaching, L91-L97): "
        "fixed-time; bounds as printed and with the norm factor n^((1-mu2)/2) the paper drops, "
        "against the exact per-axis supremum by quadrature and simulation from 1e-6 to 1e6. "
        "Phase 3 (sliding, Lemma 2): finite-time only; its settling grows without bound with "
        "the initial error (1 cm to 100 m below). So the total time is NOT fixed-time: the "
        "theorem's T_total <= T_o,max + T_s,max + T_r is not a constant."
    )
    doc.table(bounds_t)
    doc.table(sweep_t)
    doc.table(obs_t)
    doc.image("fig_sweep.png", "settling against initial size")
    doc.heading("Runs")
    doc.bullets(
        [
            f"{k}: {r.out_dir} ({r.wall_time_s:.2f} s wall incl. compile)"
            for k, r in got.items()
            if hasattr(r, "out_dir")
        ]
        + (
            [f"claims distribution: {rdir / 'claims'} ({claims_trials} trials)"]
            if claims_trials > 0
            else []
        )
    )
    doc.write(out)
    return Summary(paper=PAPER, claims=claims, out_dir=out, claims_trials=claims_trials)
