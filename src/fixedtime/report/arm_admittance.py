"""Reproduce the arm paper (manipulator-admittance-rbfnn): Figs. 2-5 and its claims.

The paper's reproduction as data (:data:`PAPER`): its runs, its checks
(:mod:`fixedtime.report.arm_claims`), Figs. 2-5, its tables, and its prose
(``templates/arm-admittance.md.j2``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from fixedtime.analysis.metrics import (  # noqa: E402
    fraction_at_limit,
    sign_changes_per_second,
    total_variation,
)
from fixedtime.report import arm_claims  # noqa: E402
from fixedtime.report.claims import Run  # noqa: E402
from fixedtime.report.paper import Paper, PaperRun, Reproduction, Table  # noqa: E402
from fixedtime.report.registry import register_paper  # noqa: E402
from fixedtime.report.signals import ratio, time_of  # noqa: E402

FIG2, FIG3_5 = "arm-admittance/fig2", "arm-admittance/fig3-5"
_INF = float("inf")
# The TSM tuned with the stated procedure (docs/assumptions.md, "TSM tuned"): beta = 24
# matches the NSFT's sliding-phase rate; over K in {20, 40, 80} rad/s^2 x Phi in {0.005,
# 0.02, 0.05} rad with sw = sat(s / Phi), the fastest settling of |e| into 1e-3 rad within
# the NSFT's own chattering after 1 s (TV <= 1 N m, no time at the limit, no sign change).
TSM_TUNED = {"tsm.switching": "sat", "tsm.Phi": 0.02, "tsm.K": (80.0, 80.0)}
CHATTER_FROM = 1.0  # s: chattering measured after the transient (both settle into 1e-2 rad)
FIG2_LABELS = {"nsft": "NS (fixed-time)", **arm_claims.TSMS}


def _run(
    scenario: str,
    controller: str,
    directory: str,
    overrides: Mapping[str, Any] | None = None,
    spread: bool = True,
) -> PaperRun:
    return PaperRun(
        scenario=scenario,
        controller=controller,
        directory=directory,
        overrides=dict(overrides or {}),
        spread=spread,
    )


# every run the report reads, by name
RUNS: dict[str, PaperRun] = {
    "nsft": _run(FIG2, "nsft", "fig2/nsft"),
    "tsm": _run(FIG2, "tsm", "fig2/tsm"),
    # Theorem 1 assumes no torque limit and no disturbance (fig2 has none)
    "theorem": _run(FIG2, "nsft", "fig2-unsaturated/nsft", {"torque_limit": _INF}),
    "manifold": _run(
        FIG2, "nsft", "fig2-on-manifold/nsft", {"torque_limit": _INF, "start_on_manifold": True}
    ),
    "inter": _run(FIG3_5, "nsft-rbf", "fig3-5/nsft-rbf"),
    # the paper does not say where q_r starts; its two remarks (q_r "gradually coincides"
    # with q_d, the torque "limited to 50 N m at the beginning") pull in opposite
    # directions, so the other choice is run and reported beside ours
    "inter-desired": _run(
        FIG3_5,
        "nsft-rbf",
        "fig3-5-start-desired/nsft-rbf",
        {"admittance_start": "desired"},
        spread=False,
    ),
    "tsm-fair": _run(FIG2, "tsm", "fig2/tsm-tuned", TSM_TUNED),
}


# ----------------------------------------------------------------------------- figures
def _axes(n: int) -> tuple[plt.Figure, Any]:
    return plt.subplots(n, 1, figsize=(7, 5), sharex=True)


def _finish(fig: plt.Figure, axes: Any, ylabel: Callable[[int], str], title: str) -> plt.Figure:
    """Each panel's y label (of its index), grid and legend; the time axis and ``title``."""
    for j, ax in enumerate(axes):
        ax.set_ylabel(ylabel(j))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title(title)
    return fig


def figure2(r: Reproduction) -> plt.Figure:
    """Fig. 2: angle tracking errors of the NS controller and the TSMs."""
    fig, axes = _axes(2)
    for i, (name, label) in enumerate(FIG2_LABELS.items()):
        ds = r.runs[name].dataset
        for j, ax in enumerate(axes):
            ax.plot(
                ds.time,
                ds.e.isel(e_component=j),
                ("-", "--", ":")[i % 3],
                label=f"e{j + 1}_{label}",
            )
    title = "Fig. 2: comparison of the angle tracking errors"
    return _finish(fig, axes, lambda j: f"e{j + 1} [rad]", title)


def figure3(r: Reproduction) -> plt.Figure:
    """Fig. 3: q, q_d and q_r per joint."""
    ds = r.runs["inter"].dataset
    fig, axes = _axes(2)
    for j, ax in enumerate(axes):
        ax.plot(ds.time, ds.q_des.isel(q_des_component=j), "k:", label=f"q_d{j + 1}")
        ax.plot(ds.time, ds.q_ref.isel(q_ref_component=j), "C1--", label=f"q_r{j + 1}")
        ax.plot(ds.time, ds.q.isel(q_component=j), "C0-", lw=1, label=f"q{j + 1}")
    title = "Fig. 3: trajectory tracking with admittance control"
    return _finish(fig, axes, lambda j: f"joint {j + 1} [rad]", title)


def figure4(r: Reproduction) -> plt.Figure:
    """Fig. 4: tracking errors e = q_r - q."""
    ds = r.runs["inter"].dataset
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for j in range(2):
        ax.plot(ds.time, ds.e.isel(e_component=j), label=f"e{j + 1}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("e = q_r - q [rad]")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("Fig. 4: tracking errors")
    return fig


def figure5(r: Reproduction) -> plt.Figure:
    """Fig. 5: control torques (applied, and commanded before the 50 N m limit)."""
    ds, limit = r.runs["inter"].dataset, float(r.values["inter"]["torque_limit"])
    fig, axes = _axes(2)
    for j, ax in enumerate(axes):
        ax.plot(ds.time, ds.u.isel(u_component=j), color="0.7", lw=0.8, label="commanded")
        ax.plot(ds.time, ds.u_applied.isel(u_applied_component=j), "C0", lw=1, label="applied")
        ax.axhline(limit, color="r", ls=":", lw=0.8)
        ax.axhline(-limit, color="r", ls=":", lw=0.8)
        ax.set_ylim(-1.3 * limit, 1.3 * limit)
    return _finish(fig, axes, lambda j: f"tau{j + 1} [N m]", "Fig. 5: control torques")


# ----------------------------------------------------------------------------- tables
def settling_table(runs: Mapping[str, Run], labels: Mapping[str, str]) -> pd.DataFrame:
    """Settling times of each Fig. 2 controller, per joint and on the norm, both bands."""
    rows = []
    for band in arm_claims.BANDS:
        ns = arm_claims.settle(runs["nsft"].dataset, band)
        for sig in ns:
            row: dict[str, Any] = {"band [rad]": band, "signal": sig, "NS settling [s]": ns[sig]}
            for name, label in labels.items():
                b = arm_claims.settle(runs[name].dataset, band)[sig]
                row[f"{label} settling [s]"] = b
                row[f"{label} / NS"] = ratio(b, ns[sig])
            rows.append(row)
    return pd.DataFrame(rows)


def chattering_table(runs: Mapping[str, Run], labels: Mapping[str, str]) -> pd.DataFrame:
    """Chattering of each Fig. 2 controller's applied torque after :data:`CHATTER_FROM`:
    total variation, fraction of time at the limit, sign changes per second (worst joint)."""
    rows = []
    for name, label in labels.items():
        u, limit = runs[name].dataset.u_applied, float(runs[name].values["torque_limit"])
        rows.append(
            {
                "controller": label,
                f"TV of u after {CHATTER_FROM:g} s [N m]": float(
                    total_variation(u, t_start=CHATTER_FROM).sum()
                ),
                "time at the limit [%]": 100
                * float(fraction_at_limit(u, limit, t_start=CHATTER_FROM).max()),
                "sign changes of u [1/s]": float(
                    sign_changes_per_second(u, t_start=CHATTER_FROM).max()
                ),
                "peak |u| [N m]": float(np.abs(u).max()),
            }
        )
    return pd.DataFrame(rows)


STARTS = {"inter": "q_r(0) = q(0) (default)", "inter-desired": "q_r(0) = q_d(0)"}
# "bang-bang": the applied torque changes sign at least this often after CHATTER_FROM
BANG_BANG_RATE = 10.0  # 1/s
COINCIDE = "Before the interaction the modified reference coincides with q_d"
AT_START = "The torque is limited to 50 N m at the beginning"


def derive(r: Reproduction) -> dict[str, Any]:
    """The interaction claims decided on each start of q_r (and whether each shows the
    paper's two remarks), lambda(M), the order of the Theorem 1 run's crossings, the
    sign TSM's switching rate, and the runs of the claims distribution in text order."""
    inter_checks = arm_claims.interaction_checks
    by_start = {
        run: [c.decide({"inter": r.runs[run]}) for c in inter_checks(r.values[run])]
        for run in STARTS
    }
    named = {run: {c.claim: c for c in cs} for run, cs in by_start.items()}
    gradual = {run: _starts_apart(r.runs[run]) and named[run][COINCIDE].holds for run in STARTS}
    thm = r.values["theorem"]
    spread = ["nsft", *arm_claims.TSMS, "theorem", "manifold", "inter"]
    assert set(spread) == set(r.paper.spread_runs)
    u = r.runs["tsm"].dataset.u_applied
    rate = float(sign_changes_per_second(u, t_start=CHATTER_FROM).max())
    return {
        "by_start": by_start,
        "start_claims": named,
        "gradual": gradual,
        "saturated_s": {run: _saturated_s(r.runs[run]) for run in STARTS},
        "saturated_at_0": {run: bool(arm_claims.saturated(r.runs[run])[0]) for run in STARTS},
        "both_remarks": any(gradual[run] and named[run][AT_START].holds for run in STARTS),
        "inertia": arm_claims.inertia(thm),
        "band_before_reach": arm_claims.band_time(r.runs["theorem"], float(thm["nsft.theta"]))
        < arm_claims.reach_time(r.runs["theorem"], 1e-3),
        "sign_bang_bang": rate >= BANG_BANG_RATE,
        "bang_bang_rate": f"{BANG_BANG_RATE:g}",
        "chatter_from": f"{CHATTER_FROM:g}",
        "spread_runs": spread,
    }


def _starts_apart(run: Run) -> bool:
    """q_r(0) differs from q_d(0) (by more than 1e-9 rad)."""
    return bool(float(arm_claims.deviation(run).isel(time=0).max()) > 1e-9)


def _saturated_s(run: Run) -> float:
    """Time the commanded torque spends above the limit [s]."""
    t = time_of(run)
    return float(arm_claims.saturated(run).sum() * (t[1] - t[0])) if len(t) > 1 else 0.0


def interaction_table(r: Reproduction) -> pd.DataFrame:
    c3 = r.numbers["by_start"]["inter"]
    out = {"quantity": [f"{c.claim} [{c.unit}]" if c.unit else c.claim for c in c3]}
    return pd.DataFrame(
        {**out, **{STARTS[k]: [c.ours for c in cs] for k, cs in r.numbers["by_start"].items()}}
    )


def sensitivity_table(r: Reproduction) -> pd.DataFrame:
    yes = {True: "yes", False: "NO", None: "n/a"}
    c3 = r.numbers["by_start"]["inter"]
    out = {"claim": [c.claim for c in c3]}
    return pd.DataFrame(
        {
            **out,
            **{STARTS[k]: [yes[c.holds] for c in cs] for k, cs in r.numbers["by_start"].items()},
        }
    )


def theorem_table(r: Reproduction) -> pd.DataFrame:
    thm = [c for c in r.claims if c.source.startswith("Theorem 1")]
    lmin, lmax = r.numbers["inertia"]
    return pd.DataFrame(
        {
            "quantity": [
                "reaching time of S [s]",
                "T1 printed, lambda_min(M) [s]",
                "T1 with lambda_max(M) [s]",
                "from S(0) = 0: time to |e_i| <= theta [s]",
                "T2 [s]",
                "lambda_min(M), lambda_max(M) over q2 [kg m^2]",
            ],
            "value": [
                thm[0].ours,
                thm[0].published,
                thm[1].published,
                thm[2].ours,
                thm[2].published,
                f"{lmin:.4f}, {lmax:.4f}",
            ],
        }
    )


PAPER = register_paper(
    Paper(
        key="arm-admittance",
        paper="manipulator-admittance-rbfnn",
        title="Reproduction: Non-singular fixed-time SMC for manipulators with admittance",
        runs=RUNS,
        checks=arm_claims.all_checks,
        template="arm-admittance.md.j2",
        figures={
            "fig2.png": figure2,
            "fig3.png": figure3,
            "fig4.png": figure4,
            "fig5.png": figure5,
        },
        tables=[
            Table(
                key="settling",
                build=lambda r: settling_table(r.runs, arm_claims.TSMS),
                csv="fig2_settling.csv",
            ),
            Table(
                key="chattering",
                build=lambda r: chattering_table(r.runs, FIG2_LABELS),
                csv="fig2_chattering.csv",
            ),
            Table(key="theorem", build=theorem_table),
            Table(key="interaction", build=interaction_table, csv="fig3-5_numbers.csv"),
            Table(key="sensitivity", build=sensitivity_table),
        ],
        derive=derive,
        cold_wall_s=75.0,
        dpi=120,
    )
)
