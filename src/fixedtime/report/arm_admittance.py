"""Reproduce the arm paper (manipulator-admittance-rbfnn): Figs. 2-5 and its claims.

The paper prints no numbers for its simulations; its claims are qualitative (Sec. IV).
We state each one, decide it with our measurements, and give the numbers behind it.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import xarray as xr  # noqa: E402

from fixedtime.analysis.metrics import settling_time  # noqa: E402
from fixedtime.core.fixed_time import ArmT1, ArmT2  # noqa: E402
from fixedtime.report.document import INDEX_NAV, Document  # noqa: E402
from fixedtime.report.reproduce import Claim, Summary, claims_frame  # noqa: E402
from fixedtime.report.runs import Runs  # noqa: E402
from fixedtime.runner import RunResult  # noqa: E402

PAPER = "manipulator-admittance-rbfnn"
BANDS = (1e-2, 1e-3)  # rad: settling bands reported for Fig. 2


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def figure2(runs: dict[str, xr.Dataset], path: Path) -> Path:
    """Fig. 2: angle tracking errors of the two controllers."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    labels = {"nsft": "NS (fixed-time)", "tsm": "TSM"}
    for i, (name, ds) in enumerate(runs.items()):
        for j, ax in enumerate(axes):
            ax.plot(
                ds.time,
                ds.e.isel(e_component=j),
                ("-", "--")[i % 2],
                label=f"e{j + 1}_{labels.get(name, name)}",
            )
            ax.set_ylabel(f"e{j + 1} [rad]")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title("Fig. 2: comparison of the angle tracking errors")
    return _save(fig, path)


def figure3(ds: xr.Dataset, path: Path) -> Path:
    """Fig. 3: q, q_d and q_r per joint."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for j, ax in enumerate(axes):
        ax.plot(ds.time, ds.q_des.isel(q_des_component=j), "k:", label=f"q_d{j + 1}")
        ax.plot(ds.time, ds.q_ref.isel(q_ref_component=j), "C1--", label=f"q_r{j + 1}")
        ax.plot(ds.time, ds.q.isel(q_component=j), "C0-", lw=1, label=f"q{j + 1}")
        ax.set_ylabel(f"joint {j + 1} [rad]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title("Fig. 3: trajectory tracking with admittance control")
    return _save(fig, path)


def figure4(ds: xr.Dataset, path: Path) -> Path:
    """Fig. 4: tracking errors e = q_r - q."""
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for j in range(2):
        ax.plot(ds.time, ds.e.isel(e_component=j), label=f"e{j + 1}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("e = q_r - q [rad]")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("Fig. 4: tracking errors")
    return _save(fig, path)


def figure5(ds: xr.Dataset, limit: float, path: Path) -> Path:
    """Fig. 5: control torques (applied, and commanded before the 50 N m limit)."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for j, ax in enumerate(axes):
        ax.plot(ds.time, ds.u.isel(u_component=j), color="0.7", lw=0.8, label="commanded")
        ax.plot(ds.time, ds.u_applied.isel(u_applied_component=j), "C0", lw=1, label="applied")
        ax.axhline(limit, color="r", ls=":", lw=0.8)
        ax.axhline(-limit, color="r", ls=":", lw=0.8)
        ax.set_ylabel(f"tau{j + 1} [N m]")
        ax.set_ylim(-1.3 * limit, 1.3 * limit)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title("Fig. 5: control torques")
    return _save(fig, path)


def _settle(ds: xr.Dataset, band: float) -> dict[str, float]:
    st = settling_time(ds.e, band=band)
    out = {f"joint {j + 1}": float(st.isel(e_component=j)) for j in range(2)}
    out["norm"] = float(settling_time(ds.e, band=band, norm=True))
    return out


def fig2_claims(runs: dict[str, RunResult]) -> tuple[list[Claim], pd.DataFrame]:
    ns, tsm = runs["nsft"].dataset, runs["tsm"].dataset
    rows, claims = [], []
    for band in BANDS:
        a, b = _settle(ns, band), _settle(tsm, band)
        for k in a:
            rows.append(
                {
                    "band [rad]": band,
                    "signal": k,
                    "NS settling [s]": a[k],
                    "TSM settling [s]": b[k],
                    "TSM / NS": b[k] / a[k],
                }
            )
    table = pd.DataFrame(rows)
    both_converge = bool(np.isfinite(table[["NS settling [s]", "TSM settling [s]"]]).all().all())
    claims.append(
        Claim(
            "Both controllers converge the angle tracking error",
            "Sec. IV-A, Fig. 2",
            f"settle into 1e-3 rad: NS {_settle(ns, 1e-3)['norm']:.3f} s, "
            f"TSM {_settle(tsm, 1e-3)['norm']:.3f} s",
            "both converge",
            both_converge,
        )
    )
    for band in BANDS:
        a, b = _settle(ns, band)["norm"], _settle(tsm, band)["norm"]
        claims.append(
            Claim(
                f"The non-singular fixed-time controller converges faster than TSM (|e| into "
                f"{band:g} rad)",
                "Sec. IV-A, Fig. 2",
                b / a,
                "faster (no number given)",
                bool(b > a),
                "x (TSM/NS)",
                f"settling of the norm of e: NS {a:.3f} s, TSM {b:.3f} s (per joint in the table). "
                "Inside |e_i| <= theta the NS manifold is only asymptotic (eq. 39-40); TSM gains "
                "are our choice (docs/assumptions.md)",
            )
        )
    iae_ns = float(runs["nsft"].metrics.query("metric == 'iae' and signal == 'e'").value.sum())
    iae_tsm = float(runs["tsm"].metrics.query("metric == 'iae' and signal == 'e'").value.sum())
    claims.append(
        Claim(
            "NS has the smaller accumulated tracking error (IAE, both joints)",
            "Sec. IV-A, Fig. 2",
            iae_tsm / iae_ns,
            "better tracking (no number given)",
            bool(iae_tsm > iae_ns),
            "x (TSM/NS)",
            f"IAE summed over joints: NS {iae_ns:.4f} rad s, TSM {iae_tsm:.4f} rad s",
        )
    )
    return claims, table


def interaction_claims(ds: xr.Dataset, v: dict) -> tuple[list[Claim], pd.DataFrame]:
    t = ds.time
    dev = np.abs(ds.q_ref - ds.q_des.values)
    on, off, tf = float(v["tau_e_on"]), float(v["tau_e_off"]), float(t[-1])
    before = float(dev.sel(time=slice(on - 1.0, on)).max())
    during = dev.sel(time=slice(on, off)).max("time")
    after_end = float(dev.sel(time=slice(tf - 1.0, tf)).max())
    # return time after the torque is withdrawn: |q_r - q_d| back within 10 % of its peak
    peak = float(during.max())
    ret = settling_time(
        (ds.q_ref - ds.q_des.values).rename(q_ref_component="c"),
        band=0.1 * peak,
        norm=True,
        t_start=off,
    )
    e_abs = np.abs(ds.e)
    e_late = float(e_abs.sel(time=slice(2.0, tf)).max())
    e_settle = float(settling_time(ds.e, band=1e-2, norm=True, t_end=on))
    u_app = np.abs(ds.u_applied)
    limit = float(v["torque_limit"])
    sat = np.abs(ds.u) > limit
    sat_time = float((sat.any("u_component") * float(ds.time[1] - ds.time[0])).sum())
    first_sat_end = float(ds.time.where(~sat.any("u_component"), drop=True)[0])
    claims = [
        Claim(
            "Before the interaction the modified reference coincides with q_d",
            "Sec. IV-B, Fig. 3",
            before,
            "q_r -> q_d",
            bool(before < 1e-2),
            "rad",
            f"max |q_r - q_d| over [{on - 1:g}, {on:g}] s",
        ),
        Claim(
            "The external torque makes q_r deviate from q_d",
            "Sec. IV-B, Fig. 3",
            peak,
            "a large change",
            bool(peak > 10 * max(before, 1e-6)),
            "rad",
            f"max |q_r - q_d| over [{on:g}, {off:g}] s; joint 1 {float(during[0]):.4f}, "
            f"joint 2 {float(during[1]):.4f}",
        ),
        Claim(
            "After the torque is withdrawn q_r returns to q_d",
            "Sec. IV-B, Fig. 3",
            float(ret),
            "gradually coincides again",
            bool(after_end < 0.1 * peak),
            "s",
            f"time after {off:g} s for |q_r - q_d| to stay within 10 % of its peak; "
            f"|q_r - q_d| at the end {after_end:.2e} rad",
        ),
        Claim(
            "The arm quickly tracks the modified trajectory",
            "Sec. IV-B, Fig. 4",
            e_late,
            "tracks quickly",
            bool(e_late < 0.05),
            "rad",
            f"max |q_r - q| after 2 s; |e| enters 1e-2 rad at {e_settle:.3f} s",
        ),
        Claim(
            "Torque stays within the 50 N m limit, saturated at the beginning",
            "Sec. IV-B, Fig. 5",
            float(u_app.max()),
            limit,
            bool(float(u_app.max()) <= limit + 1e-9 and sat_time > 0 and first_sat_end < on),
            "N m",
            f"peak applied torque; commanded torque above the limit for {sat_time:.3f} s, "
            f"first unsaturated at t = {first_sat_end:.3f} s",
        ),
    ]
    table = pd.DataFrame(
        {
            "quantity": [
                "max |q_r - q_d| before tau_e [rad]",
                "max |q_r - q_d| during tau_e [rad]",
                "return time after tau_e [s]",
                "|q_r - q_d| at the end [rad]",
                "max |q_r - q| after 2 s [rad]",
                "peak applied torque [N m]",
                "time saturated [s]",
            ],
            "value": [before, peak, float(ret), after_end, e_late, float(u_app.max()), sat_time],
        }
    )
    return claims, table


def _first_time(mask: xr.DataArray) -> float:
    """First time at which ``mask`` holds and keeps holding (NaN if never)."""
    ok = mask.values
    t = mask.time.values
    bad = np.nonzero(~ok)[0]
    if len(bad) == 0:
        return float(t[0])
    return float(t[bad[-1] + 1]) if bad[-1] + 1 < len(t) else float("nan")


def theorem_claims(res: RunResult, s_tol: float = 1e-3) -> tuple[list[Claim], pd.DataFrame]:
    """Theorem 1 of the arm paper on the unsaturated, undisturbed true-model loop:
    S reaches 0 within T1 (eq. 35), then |e_i| <= theta within T2 (eq. 38)."""
    ds, v = res.dataset, res.values
    t_reach = _first_time((np.abs(ds.s) <= s_tol).all("s_component"))
    theta = float(v["nsft.theta"])
    t_band = _first_time((np.abs(ds.e) <= theta).all("e_component"))
    k = dict(
        K3=min(v["nsft.K3"]), K4=min(v["nsft.K4"]), beta1=v["nsft.beta1"], beta2=v["nsft.beta2"]
    )
    t1_printed, t1_max = ArmT1(**k, eig="min").bound(), ArmT1(**k, eig="max").bound()
    t2 = ArmT2(
        K1=min(v["nsft.K1"]),
        K2=min(v["nsft.K2"]),
        rho=v["nsft.rho"],
        alpha=v["nsft.alpha"],
        theta=theta,
    ).bound()
    claims = [
        Claim(
            "S reaches the manifold within T1 (eq. 35)",
            "Theorem 1, stage 1",
            t_reach,
            t1_printed,
            bool(t_reach <= t1_printed),
            "s",
            f"first time |S_i| <= {s_tol:g} for good, no saturation or disturbance; T1 with "
            f"lambda_min(M) as printed {t1_printed:.3f} s, with lambda_max(M) (the direction "
            f"the inequality needs) {t1_max:.3f} s",
        ),
        Claim(
            "S reaches the manifold within T1 with lambda_max(M) (our correction of eq. 34)",
            "Theorem 1, stage 1",
            t_reach,
            t1_max,
            bool(t_reach <= t1_max),
            "s",
            "V = S^T M S / 2 <= lambda_max(M) |S|^2 / 2 is the inequality the proof needs; "
            "the printed lambda_min(M) gives a smaller number that is not a bound",
        ),
        Claim(
            "then |e_i| <= theta within T2 (eq. 38)",
            "Theorem 1, stage 2",
            max(t_band - t_reach, 0.0),
            t2,
            bool(t_band <= t_reach + t2),
            "s",
            f"|e_i| <= theta = {theta:g} rad for good at {t_band:.3f} s",
        ),
    ]
    table = pd.DataFrame(
        {
            "quantity": [
                "reaching time of S [s]",
                "T1 printed, lambda_min(M) [s]",
                "T1 with lambda_max(M) [s]",
                "time to |e_i| <= theta [s]",
                "T2 [s]",
            ],
            "value": [t_reach, t1_printed, t1_max, t_band, t2],
        }
    )
    return claims, table


N_RUNS = 5  # runs per reproduction (the progress total)


def reproduce(out_dir: Path, runs: Runs | None = None, claims_trials: int = 0) -> Summary:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = runs or Runs("arm-admittance")
    rdir = out / "runs"
    fig2_runs = {
        c: runs.run("arm-admittance/fig2", c, {}, rdir / "fig2" / c) for c in ("nsft", "tsm")
    }
    theorem = runs.run(
        "arm-admittance/fig2",
        "nsft",
        {"torque_limit": float("inf")},
        rdir / "fig2-unsaturated" / "nsft",
    )
    inter = runs.run("arm-admittance/fig3-5", "nsft-rbf", {}, rdir / "fig3-5" / "nsft-rbf")
    ds = inter.dataset
    # the paper does not say where q_r starts; its two remarks (q_r "gradually coincides"
    # with q_d, the torque "limited to 50 N m at the beginning") pull in opposite
    # directions, so the other choice is run and reported beside ours
    alt = runs.run(
        "arm-admittance/fig3-5",
        "nsft-rbf",
        {"admittance_start": "desired"},
        rdir / "fig3-5-start-desired" / "nsft-rbf",
    )
    runs.stage("writing", "figures and tables")
    figs = {
        "fig2.png": figure2({k: r.dataset for k, r in fig2_runs.items()}, out / "fig2.png"),
        "fig3.png": figure3(ds, out / "fig3.png"),
        "fig4.png": figure4(ds, out / "fig4.png"),
        "fig5.png": figure5(ds, float(inter.values["torque_limit"]), out / "fig5.png"),
    }
    c2, settle_table = fig2_claims(fig2_runs)
    c3, inter_table = interaction_claims(ds, inter.values)
    c3_alt, alt_table = interaction_claims(alt.dataset, alt.values)
    inter_table = inter_table.rename(columns={"value": "q_r(0) = q(0) (default)"})
    inter_table["q_r(0) = q_d(0)"] = alt_table["value"]
    sensitivity = pd.DataFrame(
        {
            "claim": [c.claim for c in c3],
            "q_r(0) = q(0) (default)": [{True: "yes", False: "NO"}[bool(c.holds)] for c in c3],
            "q_r(0) = q_d(0)": [{True: "yes", False: "NO"}[bool(c.holds)] for c in c3_alt],
        }
    )
    c_thm, thm_table = theorem_claims(theorem)
    claims = c2 + c_thm + c3
    claims_frame(claims).to_csv(out / "claims.csv", index=False)
    settle_table.to_csv(out / "fig2_settling.csv", index=False)
    inter_table.to_csv(out / "fig3-5_numbers.csv", index=False)

    runs.stage("reporting", "report.md, report.html")
    doc = Document(
        "Reproduction: Non-singular fixed-time SMC for manipulators with admittance", nav=INDEX_NAV
    )
    doc.text(
        f"Paper: {PAPER}. Scenarios arm-admittance/fig2 (controllers nsft, tsm) and "
        "arm-admittance/fig3-5 (controller nsft-rbf). The paper prints no numbers for "
        "its simulations: each claim is stated in its words and decided by ours. "
        "Gap-filling choices: docs/assumptions.md."
    )
    doc.heading("Claims")
    doc.table(claims_frame(claims))
    doc.heading("Fig. 2: comparison study")
    doc.image("fig2.png", "Fig. 2: angle tracking errors, NS fixed-time vs TSM")
    doc.table(settle_table)
    doc.heading("Theorem 1 on the comparison study")
    doc.text(
        "The controller without the torque limit (the theorem assumes none) and with the "
        "true model: the measured reaching and sliding times against the paper's bounds."
    )
    doc.table(thm_table)
    doc.heading("Figs. 3-5: interaction study")
    for name, cap in (
        ("fig3.png", "Fig. 3: q, q_d, q_r"),
        ("fig4.png", "Fig. 4: e = q_r - q"),
        ("fig5.png", "Fig. 5: control torques"),
    ):
        doc.image(name, cap)
    doc.table(inter_table)
    doc.heading("Sensitivity to the unstated initial modified reference")
    doc.text(
        "The paper does not give q_r(0). Starting the admittance model at the measured "
        "angles (our default) makes q_r converge gradually to q_d, as the paper says, but "
        "starts with zero tracking error, so the torque never reaches the 50 N m limit. "
        "Starting at q_d(0) saturates the torque at the beginning, as the paper says, "
        "but then q_r equals q_d from the start (eq. 7 is homogeneous in q_r - q_d and "
        "q_d'(0) = 0). No single choice shows both remarks; the table says which claims "
        "each choice reproduces (set it with --set admittance_start=desired)."
    )
    doc.table(sensitivity)
    doc.heading("Runs")
    doc.bullets(
        [
            f"{k}: {r.out_dir} ({r.wall_time_s:.2f} s wall incl. compile)"
            for k, r in {**fig2_runs, "nsft-rbf": inter}.items()
        ]
    )
    doc.write(out)
    assert all(p.exists() for p in figs.values())
    return Summary(PAPER, claims, out)
