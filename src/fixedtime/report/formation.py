"""Reproduce the formation paper (spacecraft-formation-se3-fuzzy): Figs. 3-9, the ablation,
Monte Carlo and Theorem 3's residual sets. The paper claims **practical finite-time**
convergence (Theorem 3: into residual sets in finite time), **not fixed-time**.

Claims (Sec. 4) decided by stated rules that can fail (``report/claims.py``): attitude and
rate errors within 2e-3 deg and 4e-4 deg/s "within 30 s" (the time actually reached is
the measure), the same bounds in steady state, the position transient "within 85 s"
(within, and about), S4 the least accurate and its initial error the largest (as the text
explains it), inputs within 10 N and 1 N m. Gap-filling choices: docs/assumptions.md
(Formation); the reading of the paper: docs/papers/formation-notes.md.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import xarray as xr  # noqa: E402

from fixedtime.analysis.formation import last_exceedance  # noqa: E402
from fixedtime.controllers.formation_nftsm import NftsmGains, residual_sets  # noqa: E402
from fixedtime.plants.spacecraft import tetrahedron_offsets  # noqa: E402
from fixedtime.report.claims import (  # noqa: E402
    ABOUT,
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

PAPER = "spacecraft-formation-se3-fuzzy"
LABEL = "practical finite-time (Theorem 3), not fixed-time"
FIGS, ABLATION, MONTECARLO = "formation/figs3-6", "formation/ablation", "formation/montecarlo"
ATT_TOL = 2e-3  # deg, Sec. 4: |Phi_i^k| <= 2e-3 deg
RATE_TOL = 4e-4  # deg/s, Sec. 4: |Delta omega_i^k| <= 4e-4 deg/s
ATT_BY = 30.0  # s, "fall to the tolerance within 30 s"
POS_BY = 85.0  # s, "rapid transient behavior within 85 s"
POS_BAND = 1e-3  # m: the position transient is over once max_k |phi^k| <= 1 mm for good
STEADY = 30.0  # s: the steady-state window is the last 30 s of the run
FORCE_MAX, TORQUE_MAX = 10.0, 1.0  # N, N m (Sec. 4)
SLACK = 1e-9  # relative, round-off of the radial saturation
STEP_CHECK_S = 40.0  # s: horizon of the 1 ms step-size check
VARIANT_NAMES = {
    "paper": "the paper's law",
    "no-fuzzy": "no fuzzy term",
    "no-consensus": "no consensus term",
    "no-links": "no links (o_ij = 0)",
    "no-delays": "no delays",
    "fixed-topology": "fixed topology (all up)",
    "delay-x0.5": "delays x0.5",
    "delay-x2": "delays x2",
    "delay-x4": "delays x4",
}

RUNS: dict[str, tuple[RunSpec, str]] = {
    "figs": (RunSpec(FIGS, "nftsm"), "figs3-6/nftsm"),
    "figs-text": (
        RunSpec(FIGS, "nftsm", {"initial_reading": "text-attitudes"}),
        "figs3-6-text-attitudes/nftsm",
    ),
    "ablation": (RunSpec(ABLATION, "nftsm"), "ablation/nftsm"),
    # the step-size check of notes G15: the first 40 s at a 1 ms control and plant step
    "figs-1ms": (
        RunSpec(FIGS, "nftsm", {"t_final": STEP_CHECK_S, "dt": 1e-3, "control_dt": 1e-3}),
        "figs3-6-1ms/nftsm",
    ),
}
SPREAD_SPECS: dict[str, RunSpec] = {"figs": RunSpec(FIGS, "nftsm")}
MC_TRIALS, MC_SEED = 8, 11
N_BASE = len(RUNS) + 1
N_RUNS = N_BASE + len(SPREAD_SPECS)


# ----------------------------------------------------------------------------- measures
def _t(run: Run) -> np.ndarray:
    return np.asarray(run.dataset["time"].values, float)


def _fc(run: Run, var: str) -> np.ndarray:
    """``var`` as (follower, time, component)."""
    da = run.dataset[var]
    comp = [d for d in da.dims if d not in ("time", "follower")]
    return np.asarray(da.transpose("follower", "time", *comp).values, float)


def attitude_deg(run: Run) -> np.ndarray:
    """max_k |Phi_i^k| in deg, (follower, time)."""
    return np.degrees(np.abs(_fc(run, "eta")[..., :3]).max(-1))


def rate_deg(run: Run) -> np.ndarray:
    """max_k |omega_tilde_i^k| in deg/s, (follower, time)."""
    return np.degrees(np.abs(_fc(run, "V_rel")[..., :3]).max(-1))


def position_m(run: Run) -> np.ndarray:
    """max_k |phi_i^k| in m, (follower, time)."""
    return np.abs(_fc(run, "eta")[..., 3:]).max(-1)


def velocity_ms(run: Run) -> np.ndarray:
    return np.abs(_fc(run, "V_rel")[..., 3:]).max(-1)


def reached(run: Run, signal: np.ndarray, tol: float) -> np.ndarray:
    """Per follower, the last time ``signal`` exceeds ``tol`` (the time it is reached)."""
    t = _t(run)
    return np.array([last_exceedance(t, s, tol) for s in signal])


def steady_max(run: Run, signal: np.ndarray) -> np.ndarray:
    t = _t(run)
    return signal[:, t >= t[-1] - STEADY].max(axis=-1)


def initial_offset_error(run: Run) -> np.ndarray:
    """|R_i/o(0) - R_if| per follower (the "initial translational errors" of Sec. 4)."""
    rel = _fc(run, "relative_position")[:, 0]
    off = np.asarray(tetrahedron_offsets(run.values.get("apex_height", "printed")))
    return np.linalg.norm(rel - off, axis=-1)


def input_peaks(run: Run) -> tuple[float, float]:
    """(max ||tau_i|| N m, max ||u_i|| N), applied, over followers and time."""
    return (
        float(np.linalg.norm(_fc(run, "torque"), axis=-1).max()),
        float(np.linalg.norm(_fc(run, "force"), axis=-1).max()),
    )


# ----------------------------------------------------------------------------- breaks
def _with(run: Run, var: str, fn: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> TrialRun:
    """``run`` with ``var`` replaced by fn(values, time) (values in the dataset's order)."""
    da = run.dataset[var]
    t = np.asarray(run.dataset["time"].values, float)
    shape = [1] * da.ndim
    shape[da.dims.index("time")] = len(t)
    return perturb(run, **{var: fn(np.asarray(da.values, float).copy(), t.reshape(shape))})


def _angular(da_values: np.ndarray) -> np.ndarray:
    mask = np.zeros(da_values.shape[-1], bool)
    mask[:3] = True
    return mask


def add_after(
    var: str, t0: float, value: float, angular: bool = True
) -> Callable[[RunMap], RunMap]:
    """Add ``value`` to the angular (or linear) components of ``var`` from ``t0`` on."""

    def f(r: RunMap) -> RunMap:
        def g(v: np.ndarray, t: np.ndarray) -> np.ndarray:
            m = _angular(v) if angular else ~_angular(v)
            return v + value * m * (t >= t0)

        return {**r, "figs": _with(r["figs"], var, g)}

    return f


def scale_var(var: str, factor: float) -> Callable[[RunMap], RunMap]:
    return lambda r: {**r, "figs": _with(r["figs"], var, lambda v, t: v * factor)}


def scale_follower(var: str, follower: int, factor: float) -> Callable[[RunMap], RunMap]:
    def f(r: RunMap) -> RunMap:
        da = r["figs"].dataset[var]
        k = da.dims.index("follower")

        def g(v: np.ndarray, t: np.ndarray) -> np.ndarray:
            idx = [slice(None)] * v.ndim
            idx[k] = follower - 1
            v[tuple(idx)] *= factor
            return v

        return {**r, "figs": _with(r["figs"], var, g)}

    return f


# ----------------------------------------------------------------------------- claims
def _per(values: np.ndarray, fmt: str = ".4g") -> str:
    return ", ".join(f"S{i + 1} {v:{fmt}}" for i, v in enumerate(values))


def checks() -> list[Check]:
    src = "Sec. 4, Figs. 3-4"
    need = ("figs",)

    def att_time(r: RunMap) -> float:
        return float(reached(r["figs"], attitude_deg(r["figs"]), ATT_TOL).max())

    def rate_time(r: RunMap) -> float:
        return float(reached(r["figs"], rate_deg(r["figs"]), RATE_TOL).max())

    def pos_time(r: RunMap) -> float:
        return float(reached(r["figs"], position_m(r["figs"]), POS_BAND).max())

    def s4_ratio(r: RunMap) -> float:
        pos = steady_max(r["figs"], position_m(r["figs"]))
        return float(pos[3] / pos[:3].max())

    def s4_initial(r: RunMap) -> float:
        e0 = initial_offset_error(r["figs"])
        return float(e0[3] / e0[:3].max())

    def s4_moved(r: RunMap) -> RunMap:
        """S4 started at its desired offset R_4f (zero initial error)."""
        off = np.asarray(tetrahedron_offsets(r["figs"].values.get("apex_height", "printed")))

        def g(v: np.ndarray, t: np.ndarray) -> np.ndarray:
            da = r["figs"].dataset["relative_position"]
            k = da.dims.index("follower")
            idx = [slice(None)] * v.ndim
            idx[k] = 3
            v[tuple(idx)] = off[3]
            return v

        return {**r, "figs": _with(r["figs"], "relative_position", g)}

    return [
        Check(
            claim=f"Attitude errors fall below {ATT_TOL:g} deg within {ATT_BY:g} s",
            source=src,
            measure=att_time,
            rule=at_most(
                ATT_BY, f"the last time max_k abs(Phi_i^k) > {ATT_TOL:g} deg, all followers"
            ),
            needs=need,
            unit="s",
            published=ATT_BY,
            note=lambda r, x: (
                "time actually reached: "
                + _per(reached(r["figs"], attitude_deg(r["figs"]), ATT_TOL), ".1f")
                + f" s; {LABEL}"
            ),
            breaks=add_after("eta", ATT_BY, 1e-3),
            spread=True,
        ),
        Check(
            claim=f"Angular velocity errors fall below {RATE_TOL:g} deg/s within {ATT_BY:g} s",
            source=src,
            measure=rate_time,
            rule=at_most(ATT_BY, f"the last time max_k abs(omega_tilde^k) > {RATE_TOL:g} deg/s"),
            needs=need,
            unit="s",
            published=ATT_BY,
            note=lambda r, x: (
                "time actually reached: "
                + _per(reached(r["figs"], rate_deg(r["figs"]), RATE_TOL), ".1f")
                + " s"
            ),
            breaks=add_after("V_rel", ATT_BY, 1e-4),
            spread=True,
        ),
        Check(
            claim=f"Attitude errors bounded by {ATT_TOL:g} deg (steady state)",
            source=src,
            measure=lambda r: float(steady_max(r["figs"], attitude_deg(r["figs"])).max()),
            rule=at_most(ATT_TOL, f"max over the last {STEADY:g} s, all followers"),
            needs=need,
            unit="deg",
            published=ATT_TOL,
            note=lambda r, x: _per(steady_max(r["figs"], attitude_deg(r["figs"]))) + " deg",
            breaks=scale_var("eta", 10.0),
            spread=True,
        ),
        Check(
            claim=f"Angular velocity errors bounded by {RATE_TOL:g} deg/s (steady state)",
            source=src,
            measure=lambda r: float(steady_max(r["figs"], rate_deg(r["figs"])).max()),
            rule=at_most(RATE_TOL, f"max over the last {STEADY:g} s, all followers"),
            needs=need,
            unit="deg/s",
            published=RATE_TOL,
            note=lambda r, x: _per(steady_max(r["figs"], rate_deg(r["figs"]))) + " deg/s",
            breaks=scale_var("V_rel", 10.0),
            spread=True,
        ),
        Check(
            claim=f"Position errors converge within {POS_BY:g} s",
            source="Sec. 4, Figs. 5-6",
            measure=pos_time,
            rule=at_most(
                POS_BY * (1 + ABOUT),
                f"within about {POS_BY:g} s: max_k abs(phi^k) <= {POS_BAND * 1e3:g} mm for good "
                f"by {POS_BY:g} s + {ABOUT:.0%}",
            ),
            needs=need,
            unit="s",
            published=POS_BY,
            note=lambda r, x: (
                "per follower: "
                + _per(reached(r["figs"], position_m(r["figs"]), POS_BAND), ".1f")
                + " s; steady max abs(phi) "
                + _per(1e3 * steady_max(r["figs"], position_m(r["figs"])), ".3g")
                + " mm"
            ),
            breaks=add_after("eta", POS_BY * (1 + ABOUT) + 5.0, 1e-2, angular=False),
            spread=True,
        ),
        Check(
            claim=f"The position transient lasts about {POS_BY:g} s",
            source="Sec. 4, Figs. 5-6",
            measure=pos_time,
            rule=about(
                POS_BY, words=f"'transient behavior within 85 s' read two-sided, +-{ABOUT:.0%}"
            ),
            needs=need,
            unit="s",
            published=POS_BY,
            note="the same measure as above, read as the transient's length",
            breaks=add_after("eta", POS_BY * (1 + ABOUT) + 5.0, 1e-2, angular=False),
            spread=True,
        ),
        Check(
            claim="S4 is the least accurate in position (steady state)",
            source="Sec. 4, Fig. 5",
            measure=s4_ratio,
            rule=at_least(
                1.0, "S4's max abs(phi) over the last 30 s above every other's", strict=True
            ),
            needs=need,
            unit="x",
            published="S4 poor",
            note=lambda r, x: (
                "steady max abs(phi): "
                + _per(1e3 * steady_max(r["figs"], position_m(r["figs"])), ".3g")
                + " mm"
            ),
            breaks=scale_follower("eta", 4, 0.01),
            spread=True,
        ),
        Check(
            claim="S4's initial translational error is the largest (the text's explanation)",
            source="Sec. 4",
            measure=s4_initial,
            rule=at_least(1.0, "norm(R_4(0) - R_4f) above every other's", strict=True),
            needs=need,
            unit="x",
            published="S4 largest",
            note=lambda r, x: (
                "norm(R_i(0) - R_if): " + _per(initial_offset_error(r["figs"]), ".3g") + " m"
            ),
            breaks=s4_moved,
        ),
        Check(
            claim=f"Control forces within {FORCE_MAX:g} N",
            source="Sec. 4 (saturation)",
            measure=lambda r: input_peaks(r["figs"])[1],
            rule=at_most(FORCE_MAX * (1 + SLACK), "max norm(u_i), applied, all followers"),
            needs=need,
            unit="N",
            published=FORCE_MAX,
            note=lambda r, x: (
                "the saturation guarantees it; commanded peak "
                f"{float(np.linalg.norm(_fc(r['figs'], 'force_cmd'), axis=-1).max()):.4g} N"
            ),
            breaks=scale_var("force", 2.0),
            spread=True,
        ),
        Check(
            claim=f"Control torques within {TORQUE_MAX:g} N m",
            source="Sec. 4 (saturation)",
            measure=lambda r: input_peaks(r["figs"])[0],
            rule=at_most(TORQUE_MAX * (1 + SLACK), "max norm(tau_i), applied, all followers"),
            needs=need,
            unit="N m",
            published=TORQUE_MAX,
            note=lambda r, x: (
                "commanded peak "
                f"{float(np.linalg.norm(_fc(r['figs'], 'torque_cmd'), axis=-1).max()):.4g} N m"
            ),
            breaks=scale_var("torque", 2.0),
            spread=True,
        ),
    ]


# ----------------------------------------------------------------------------- tables
def _summary_row(run: Run) -> dict[str, Any]:
    att, rate, pos = attitude_deg(run), rate_deg(run), position_m(run)
    t = _t(run)
    force = np.linalg.norm(_fc(run, "force"), axis=-1)
    finite = bool(np.all(np.isfinite(att)))
    return {
        "attitude 2e-3 deg reached [s]": float(reached(run, att, ATT_TOL).max()),
        "rate 4e-4 deg/s reached [s]": float(reached(run, rate, RATE_TOL).max()),
        "position 1 mm reached [s]": float(reached(run, pos, POS_BAND).max()),
        "steady max abs(Phi) [deg]": float(np.nanmax(steady_max(run, att))) if finite else np.nan,
        "steady max abs(omega_t) [deg/s]": float(np.nanmax(steady_max(run, rate)))
        if finite
        else np.nan,
        "steady max abs(phi) [mm]": 1e3 * float(np.nanmax(steady_max(run, pos)))
        if finite
        else np.nan,
        "max abs(phi) after 30 s [mm]": 1e3 * float(np.nanmax(pos[:, t >= 30])),
        "mean norm(u) after 60 s [N]": float(np.nanmean(force[:, t >= 60])),
    }


def ablation_frame(run: Run) -> pd.DataFrame:
    ds = run.dataset
    labels = [str(x) for x in ds["trial_label"].values]
    rows = []
    for k, lab in enumerate(labels):
        tr = TrialRun(ds.isel(trial=k), run.values)
        status = str(np.atleast_1d(np.asarray(ds["exit_status"].values))[k])
        rows.append({"variant": VARIANT_NAMES.get(lab, lab), "status": status, **_summary_row(tr)})
    return pd.DataFrame(rows)


def readings_frame(got: Mapping[str, Run]) -> pd.DataFrame:
    rows = []
    for name, lab in (("figs", "printed velocities (default)"), ("figs-text", "text attitudes")):
        rows.append({"initial states (eq. 82)": lab, **_summary_row(got[name])})
    return pd.DataFrame(rows)


def step_frame(coarse: Run, fine: Run) -> pd.DataFrame:
    """max_k |Phi^k| (deg) and max_k |phi^k| (m) per follower at 10, 20, 30, 40 s with the
    10 ms step and with 1 ms (notes G15: the chattering and the transient should not hinge
    on the step)."""
    rows = []
    for tk in (10.0, 20.0, 30.0, STEP_CHECK_S):
        vals = {}
        for lab, run in (("10 ms", coarse), ("1 ms", fine)):
            t = _t(run)
            k = int(np.argmin(np.abs(t - tk)))
            vals[lab] = (attitude_deg(run)[:, k], position_m(run)[:, k])
        for i in range(len(vals["1 ms"][0])):
            a10, a1 = vals["10 ms"][0][i], vals["1 ms"][0][i]
            p10, p1 = vals["10 ms"][1][i], vals["1 ms"][1][i]
            rows.append(
                {
                    "t [s]": tk,
                    "follower": f"S{i + 1}",
                    "abs(Phi) 10 ms [deg]": a10,
                    "abs(Phi) 1 ms [deg]": a1,
                    "abs(Phi) ratio": a10 / a1,
                    "abs(phi) 10 ms [m]": p10,
                    "abs(phi) 1 ms [m]": p1,
                    "abs(phi) ratio": p10 / p1,
                }  # fmt: skip
            )
    return pd.DataFrame(rows)


def followers_frame(run: Run) -> pd.DataFrame:
    att, rate, pos, vel = attitude_deg(run), rate_deg(run), position_m(run), velocity_ms(run)
    t = _t(run)
    i30, i85 = np.searchsorted(t, 30 - 1e-9), np.searchsorted(t, 85 - 1e-9)
    tc = np.linalg.norm(_fc(run, "torque_cmd"), axis=-1)
    fc = np.linalg.norm(_fc(run, "force_cmd"), axis=-1)
    return pd.DataFrame(
        {
            "follower": [f"S{i + 1}" for i in range(att.shape[0])],
            "norm(R(0) - R_f) [m]": initial_offset_error(run),
            "max abs(Phi) at 30 s [deg]": att[:, i30],
            "attitude 2e-3 deg reached [s]": reached(run, att, ATT_TOL),
            "rate 4e-4 deg/s reached [s]": reached(run, rate, RATE_TOL),
            "max abs(phi) at 85 s [mm]": 1e3 * pos[:, i85],
            "position 1 mm reached [s]": reached(run, pos, POS_BAND),
            "steady max abs(Phi) [deg]": steady_max(run, att),
            "steady max abs(omega_t) [deg/s]": steady_max(run, rate),
            "steady max abs(phi) [mm]": 1e3 * steady_max(run, pos),
            "steady max abs(v_t) [mm/s]": 1e3 * steady_max(run, vel),
            "torque saturated until [s]": [last_exceedance(t, x, TORQUE_MAX) for x in tc],
            "force saturated until [s]": [last_exceedance(t, x, FORCE_MAX) for x in fc],
            "min lambda": np.asarray(run.dataset["lambda"].transpose("follower", "time")).min(-1),
            "max norm(W)": np.asarray(run.dataset["W_norm"].transpose("follower", "time")).max(-1),
        }
    )


def delay_condition(gains: NftsmGains | None = None, T_dot: float = 0.1) -> dict[str, float]:
    """The gain condition of Theorems 2-3, 4 l (lmin(K3 k_ij) - l)(1 - T') > lmax(K3 k_j1)^2,
    at its best l = lmin/2 and K3 = I (it scales as K3^2), with the worst T' = 0.1 of eq. 85:
    margin lmin^2 (1 - T') - lmax^2 over the whole 6 x 6 matrices and per 3 x 3 block
    (attitude, translation); negative means the condition fails."""
    g = gains or NftsmGains()
    kij, kj1 = np.asarray(g.k_ij), np.asarray(g.k_j1)

    def margin(a: np.ndarray, b: np.ndarray) -> float:
        return float(a.min() ** 2 * (1 - T_dot) - b.max() ** 2)

    return {
        "whole matrices": margin(kij, kj1),
        "attitude block": margin(kij[:3], kj1[:3]),
        "translation block": margin(kij[3:], kj1[3:]),
    }


def theorem3_frame(run: Run, gains: NftsmGains | None = None) -> pd.DataFrame:
    """Theorem 3 (eq. 68, 81) evaluated along the run: Delta_i(t) from K3_i(t) (which
    depends on V_tilde) against ||S_i(t)||, and the configuration bound against |eta|."""
    g = gains or NftsmGains()
    Xi = np.array([22.0, 20.0, 23.0, 100.0, 100.0, 100.0])
    t = _t(run)
    V = _fc(run, "V_rel")
    S = np.linalg.norm(_fc(run, "S"), axis=-1)
    eta = np.abs(_fc(run, "eta"))
    res = residual_sets(V, g, Xi)
    D = res["Delta"]  # (follower, time)
    late = t >= 30.0
    rows = []
    for i in range(V.shape[0]):
        d = D[i, late]
        rows.append(
            {
                "follower": f"S{i + 1}",
                "median Delta_i after 30 s": float(np.median(d)),
                "min Delta_i after 30 s": float(np.min(d)),
                "max norm(S_i) after 30 s": float(S[i, late].max()),
                "share of samples with norm(S_i) <= Delta_i (after 30 s)": float(
                    np.mean(S[i, late] <= d)
                ),
                "share with Delta_i infinite (K3 singular, V_tilde^k = 0)": float(
                    np.mean(~np.isfinite(d))
                ),
                "median eta bound (eq. 81) after 30 s": float(
                    np.median(res["eta_bound"][i, late].min(-1))
                ),
                "max abs(eta^k) after 30 s": float(eta[i, late].max()),
            }
        )
    return pd.DataFrame(rows)


def montecarlo_frame(ds: xr.Dataset) -> pd.DataFrame:
    n = ds.sizes["trial"]
    rows = [_summary_row(TrialRun(ds.isel(trial=k), {})) for k in range(n)]
    df = pd.DataFrame(rows)
    status = np.array([str(x) for x in np.atleast_1d(np.asarray(ds["exit_status"].values))])
    out = []
    for col in df.columns:
        x = df[col].to_numpy(float)
        out.append(
            {
                "quantity": col,
                "mean": np.nanmean(x),
                "sd": np.nanstd(x),
                "min": np.nanmin(x),
                "max": np.nanmax(x),
                "trials": n,
            }  # fmt: skip
        )
    steady = df["steady max abs(Phi) [deg]"].to_numpy(float)
    out.append(
        {
            "quantity": "share completed",
            "mean": float(np.mean(status == "completed")),
            "sd": np.nan,
            "min": np.nan,
            "max": np.nan,
            "trials": n,
        }  # fmt: skip
    )
    out.append(
        {
            "quantity": f"share with steady abs(Phi) <= {ATT_TOL:g} deg",
            "mean": float(np.mean(steady <= ATT_TOL)),
            "sd": np.nan,
            "min": np.nan,
            "max": np.nan,
            "trials": n,
        }  # fmt: skip
    )
    return pd.DataFrame(out)


# ----------------------------------------------------------------------------- figures
def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figure_errors(
    run: Run, var: str, sl: slice, scale: float, unit: str, title: str, path: Path
) -> Path:
    """Components of ``var`` per follower: linear (left) and |.| on a log axis (right)."""
    x = _fc(run, var)[..., sl] * scale
    t = _t(run)
    n = x.shape[0]
    fig, axes = plt.subplots(n, 2, figsize=(10, 2.1 * n), sharex=True)
    for i in range(n):
        for k, c in enumerate("xyz"):
            axes[i, 0].plot(t, x[i, :, k], lw=0.9, label=c)
            axes[i, 1].semilogy(t, np.abs(x[i, :, k]) + 1e-300, lw=0.7, label=c)
        axes[i, 0].set_ylabel(f"S{i + 1} [{unit}]")
        axes[i, 0].grid(alpha=0.3)
        axes[i, 1].grid(alpha=0.3, which="both")
    axes[0, 0].legend(ncol=3, fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    fig.suptitle(f"{title} ({LABEL})", fontsize=10)
    return _save(fig, path)


def figure_inputs(run: Run, name: str, limit: float, unit: str, path: Path) -> Path:
    t = _t(run)
    app = _fc(run, name)
    cmd = np.linalg.norm(_fc(run, f"{name}_cmd"), axis=-1)
    fig, axes = plt.subplots(app.shape[0], 1, figsize=(8, 2.0 * app.shape[0]), sharex=True)
    for i, ax in enumerate(axes):
        for k, c in enumerate("xyz"):
            ax.plot(t, app[i, :, k], lw=0.8, label=f"{c} applied")
        ax.plot(t, np.minimum(cmd[i], 3 * limit), "k:", lw=0.8, label="norm(commanded) (clipped)")
        ax.axhline(limit, color="r", lw=0.6)
        ax.axhline(-limit, color="r", lw=0.6)
        ax.set_ylabel(f"S{i + 1} [{unit}]")
        ax.grid(alpha=0.3)
    axes[0].legend(ncol=4, fontsize=7)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"Control {name} per follower, limit {limit:g} {unit} ({LABEL})", fontsize=10)
    return _save(fig, path)


def figure_sliding(run: Run, path: Path) -> Path:
    t = _t(run)
    S = np.linalg.norm(_fc(run, "S"), axis=-1)
    D = residual_sets(_fc(run, "V_rel"), NftsmGains(), np.array([22, 20, 23, 100, 100, 100.0]))
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i in range(S.shape[0]):
        (line,) = axes[0].semilogy(t, S[i], lw=0.9, label=f"norm(S_{i + 1})")
        d = np.where(np.isfinite(D["Delta"][i]), D["Delta"][i], np.nan)
        axes[0].semilogy(t, d, ":", color=line.get_color(), lw=0.7)
        axes[1].plot(t, np.asarray(run.dataset["W_norm"].transpose("follower", "time"))[i],
                     lw=0.9, label=f"norm(W_{i + 1})")  # fmt: skip
    axes[0].set_ylabel("norm(S_i) (solid), Delta_i of eq. 68 (dotted)")
    axes[0].legend(ncol=4, fontsize=8)
    axes[0].grid(alpha=0.3, which="both")
    axes[1].set_ylabel("norm(W_i) (lambda = 1 where <= F_M)")
    axes[1].set_xlabel("t [s]")
    axes[1].grid(alpha=0.3)
    fig.suptitle(f"Sliding variables and fuzzy weights ({LABEL})", fontsize=10)
    return _save(fig, path)


def figure_ablation(run: Run, path: Path) -> Path:
    ds = run.dataset
    labels = [str(x) for x in ds["trial_label"].values]
    fig, axes = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for k, lab in enumerate(labels):
        tr = TrialRun(ds.isel(trial=k), run.values)
        t = _t(tr)
        axes[0].semilogy(t, attitude_deg(tr).max(0), lw=0.9, label=VARIANT_NAMES.get(lab, lab))
        axes[1].semilogy(t, position_m(tr).max(0), lw=0.9)
    axes[0].axhline(ATT_TOL, color="k", lw=0.6, ls="--")
    axes[0].set_ylabel("max_i,k abs(Phi_i^k) [deg]")
    axes[1].set_ylabel("max_i,k abs(phi_i^k) [m]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(ncol=3, fontsize=7)
    fig.suptitle(f"Ablation: every variant from the same initial states ({LABEL})", fontsize=10)
    return _save(fig, path)


# ----------------------------------------------------------------------------- reproduce
def gather(runs: RunSource, rdir: Path) -> dict[str, Any]:
    return {
        name: runs.run(spec.scenario, spec.controller, dict(spec.overrides), rdir / sub)
        for name, (spec, sub) in RUNS.items()
    }


def reproduce(out_dir: Path, runs: RunSource | None = None, claims_trials: int = 0) -> Summary:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = runs or RunSource("formation")
    if claims_trials <= 0:
        runs.progress.total = N_BASE
    rdir = out / "runs"
    got = gather(runs, rdir)
    chk = checks()
    claims = [c.decide(got) for c in chk]
    if claims_trials > 0:
        claims = decide_over(chk, claims, SPREAD_SPECS, claims_trials, rdir / "claims", runs=runs)
    mc = runs.montecarlo(
        MONTECARLO, MC_TRIALS, rdir / "montecarlo" / "nftsm", controller="nftsm", seed=MC_SEED,
        scheduler="synchronous",
    )  # fmt: skip

    runs.stage("writing", "figures and tables")
    run = got["figs"]
    figure_errors(run, "eta", slice(0, 3), 180 / np.pi, "deg",
                  "Fig. 3: attitude errors Phi_i", out / "fig3_attitude.png")  # fmt: skip
    figure_errors(run, "V_rel", slice(0, 3), 180 / np.pi, "deg/s",
                  "Fig. 4: angular velocity errors", out / "fig4_rate.png")  # fmt: skip
    figure_errors(run, "eta", slice(3, 6), 1.0, "m",
                  "Fig. 5: position errors phi_i", out / "fig5_position.png")  # fmt: skip
    figure_errors(run, "V_rel", slice(3, 6), 1.0, "m/s",
                  "Fig. 6: translational velocity errors", out / "fig6_velocity.png")  # fmt: skip
    figure_inputs(run, "torque", TORQUE_MAX, "N m", out / "fig7_torque.png")
    figure_inputs(run, "force", FORCE_MAX, "N", out / "fig8_force.png")
    figure_sliding(run, out / "fig9_sliding.png")
    figure_ablation(got["ablation"], out / "fig_ablation.png")
    tables = {
        "claims": claims_frame(claims),
        "followers": followers_frame(run),
        "readings": readings_frame(got),
        "ablation": ablation_frame(got["ablation"]),
        "theorem3": theorem3_frame(run),
        "montecarlo": montecarlo_frame(mc),
        "step_size": step_frame(run, got["figs-1ms"]),
    }
    for name, df in tables.items():
        df.to_csv(out / f"{name}.csv", index=False)
    bounds = tables["theorem3"].copy()
    bounds.insert(0, "bound", "Theorem 3, eq. 68 / 81 (practical finite-time residual set)")
    bounds.to_csv(out / "bounds.csv", index=False)

    runs.stage("reporting", "report.md, report.html")
    doc = Document(
        "Reproduction: adaptive fuzzy NFTSM spacecraft formation on SE(3) (practical finite-time)",
        nav=INDEX_NAV,
    )
    doc.text(
        f"Paper: {PAPER} (Zhang, Ye, Liu, Sun, J. Franklin Inst. 2017). Convergence class: "
        f"{LABEL}: Theorem 3 gives finite-time convergence into residual sets whose size "
        "depends on the state, with no bound on the time independent of the initial state. "
        "Scenario formation/figs3-6 (four followers, tetrahedron, eq. 82-87, Table 1, 150 s, "
        "10 ms control step); the printed initial velocities are used with the attitudes "
        "that fit them (notes Sec. 4.4); every other gap is a row of docs/assumptions.md "
        "(Formation)."
    )
    doc.heading("Claims")
    if claims_trials > 0:
        doc.text(
            f"Claims marked with a fraction are also decided on {claims_trials} trials of the "
            "claims distribution (initial position errors x U(0.8, 1.2) per component, "
            "disturbance phases U(0, 2 pi)), with the 95 % Wilson interval."
        )
    doc.table(tables["claims"])
    doc.heading("Per follower")
    doc.table(tables["followers"])
    doc.heading("Figures 3-6: tracking errors")
    for name, cap in (
        ("fig3_attitude.png", "Fig. 3: attitude errors (exponential coordinates), deg"),
        ("fig4_rate.png", "Fig. 4: angular velocity errors, deg/s"),
        ("fig5_position.png", "Fig. 5: position errors (exponential coordinates), m"),
        ("fig6_velocity.png", "Fig. 6: translational velocity errors, m/s"),
    ):
        doc.image(name, cap)
    doc.heading("Figures 7-9 (missing from the extraction): inputs and sliding variables")
    doc.text(
        "The extraction loses the discussion of Figs. 7-9; we plot the applied torques and "
        "forces with the commanded norms, and norm(S_i) with Theorem 3's Delta_i and the fuzzy "
        "weights."
    )
    for name, cap in (
        ("fig7_torque.png", "control torques"),
        ("fig8_force.png", "control forces"),
        ("fig9_sliding.png", "sliding variables, residual sets, fuzzy weights"),
    ):
        doc.image(name, cap)
    doc.heading("Both readings of the initial states")
    doc.table(tables["readings"])
    doc.heading("Step size")
    doc.text(
        f"The first {STEP_CHECK_S:g} s again with a 1 ms control and plant step (notes G15): "
        "the errors at 10-40 s beside the 10 ms run."
    )
    doc.table(tables["step_size"])
    doc.heading("Ablation")
    doc.text(
        "formation/ablation: every variant from the same initial states in one batch. "
        "no-links keeps the -k_ij S_i damping of eq. 52 (it acts whatever o_ij); "
        "no-consensus removes Gamma_rc altogether."
    )
    doc.table(tables["ablation"])
    doc.image("fig_ablation.png", "ablation, max errors over the followers")
    doc.heading("Theorem 3's residual sets along the run (bound table)")
    doc.text(
        "Delta_i = min(sqrt(c1/(a1 a3)), sqrt((c1/a2)^(2/(gamma+1))/a3)) with K3 = diag(p beta "
        "abs(V_tilde)^(p/q-1)/q) evaluated on the logged V_tilde. K3 vanishes with any "
        "component of V_tilde, so Delta_i is unbounded (vacuous) wherever one component "
        "crosses zero, and large when the velocity errors are small: the set is not a "
        "uniform bound. The notes' second reading also finds sym(G) indefinite at S3's "
        "initial state (Lemma 4 fails), S_j written for S_i in eq. 59-60 and Lemma 5 "
        "misapplied: Theorem 3 is read here as practical finite-time at best."
    )
    doc.table(tables["theorem3"])
    cond = delay_condition()
    doc.text(
        "The delay condition of Theorems 2-3, 4 l (lambda_min(K3 k_ij) - l)(1 - T') > "
        "lambda_max(K3 k_j1)^2, at its best l and T' = 0.1 (eq. 85), K3 = I (it scales as "
        "K3^2): margin lambda_min^2 (1 - T') - lambda_max^2 = "
        + ", ".join(f"{k} {v:.3g}" for k, v in cond.items())
        + ". Over the whole matrices Table 1's gains break it (the notes' reading); per block "
        "it holds. The theorems also assume 0 < T' < 1, which eq. 85 violates half the time."
    )
    doc.heading("Monte Carlo (beyond the paper)")
    doc.text(
        f"formation/montecarlo, {MC_TRIALS} trials (seed {MC_SEED}): per follower Delta J/J "
        "~ U(0, 0.5), Delta m/m ~ U(0, 0.3), disturbance phases + U(0, 2 pi), delay offsets "
        "+ U(-0.1, 0.1) s; the controller keeps the nominal model. Numbers only, no verdict."
    )
    doc.table(tables["montecarlo"])
    doc.write(out)
    return Summary(paper=PAPER, claims=claims, out_dir=out, claims_trials=claims_trials)
