"""Reproduce the formation paper (spacecraft-formation-se3-fuzzy): Figs. 3-9, the ablation,
Monte Carlo and Theorem 3's residual sets, as data (:data:`PAPER`): its runs, its checks
(:mod:`fixedtime.report.formation_claims`), its figures and tables, and its prose
(``templates/formation.md.j2``). The paper claims **practical finite-time** convergence
(Theorem 3: into residual sets in finite time), **not fixed-time**.
"""

from __future__ import annotations

from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from fixedtime.analysis.formation import delay_margins, last_exceedance, residual_set_stats
from fixedtime.controllers.formation_nftsm import NftsmGains, residual_sets
from fixedtime.plants.spacecraft import FormationParams
from fixedtime.report import formation_claims as fc
from fixedtime.report.claims import Run, TrialRun
from fixedtime.report.paper import Paper, PaperRun, Reproduction, Table
from fixedtime.report.registry import register_paper
from fixedtime.report.signals import time_of

FIGS, ABLATION, MONTECARLO = "formation/figs3-6", "formation/ablation", "formation/montecarlo"
STEP_CHECK_S = 40.0  # s: horizon of the 1 ms step-size check
MC_TRIALS, MC_SEED = 8, 11
T_DOT = 0.1  # the worst delay rate T' of eq. 85
RESIDUAL_FROM = 30.0  # s: Theorem 3's sets are compared with the run after the transient
GAINS = NftsmGains()
_NOMINAL = FormationParams()
XI = np.concatenate([np.diag(np.asarray(_NOMINAL.J)), np.full(3, _NOMINAL.m)])  # diag(J, m I)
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


def _nftsm(scenario: str, directory: str, **run: Any) -> PaperRun:
    return PaperRun(scenario=scenario, controller="nftsm", directory=directory, **run)


RUNS: dict[str, PaperRun] = {
    "figs": _nftsm(FIGS, "figs3-6/nftsm", spread=True),
    "figs-text": _nftsm(
        FIGS, "figs3-6-text-attitudes/nftsm", overrides={"initial_reading": "text-attitudes"}
    ),
    "ablation": _nftsm(ABLATION, "ablation/nftsm"),
    # the step-size check of notes G15: the first 40 s at a 1 ms control and plant step
    "figs-1ms": _nftsm(
        FIGS,
        "figs3-6-1ms/nftsm",
        overrides={"t_final": STEP_CHECK_S, "dt": 1e-3, "control_dt": 1e-3},
    ),
    "montecarlo": _nftsm(
        MONTECARLO,
        "montecarlo/nftsm",
        trials=MC_TRIALS,
        options={"seed": MC_SEED, "scheduler": "synchronous"},
    ),
}


def residual(run: Run) -> dict[str, np.ndarray]:
    """Theorem 3's residual sets (eq. 68, 81) along ``run``, from its logged V_tilde."""
    return residual_sets(fc.components(run, "V_rel"), GAINS, XI)


def trials(run: Run) -> list[tuple[str, str, TrialRun]]:
    """(label, exit status, trial) of each trial of a batch run."""
    ds = run.dataset
    status = np.atleast_1d(np.asarray(ds["exit_status"].values))
    return [
        (str(lab), str(status[k]), TrialRun(ds.isel(trial=k), run.values))
        for k, lab in enumerate(ds["trial_label"].values)
    ]


# ----------------------------------------------------------------------------- tables
def summary_row(run: Run) -> dict[str, Any]:
    """One run's times reached, steady-state errors and late position and force."""
    att, rate, pos = fc.attitude_deg(run), fc.rate_deg(run), fc.position_m(run)
    t = time_of(run)
    force = np.linalg.norm(fc.components(run, "force"), axis=-1)
    finite = bool(np.all(np.isfinite(att)))

    def steady(x: np.ndarray, scale: float = 1.0) -> float:
        return scale * float(np.nanmax(fc.steady_max(run, x))) if finite else np.nan

    return {
        "attitude 2e-3 deg reached [s]": float(fc.reached(run, att, fc.ATT_TOL).max()),
        "rate 4e-4 deg/s reached [s]": float(fc.reached(run, rate, fc.RATE_TOL).max()),
        "position 1 mm reached [s]": float(fc.reached(run, pos, fc.POS_BAND).max()),
        "steady max abs(Phi) [deg]": steady(att),
        "steady max abs(omega_t) [deg/s]": steady(rate),
        "steady max abs(phi) [mm]": steady(pos, 1e3),
        "max abs(phi) after 30 s [mm]": 1e3 * float(np.nanmax(pos[:, t >= 30])),
        "mean norm(u) after 60 s [N]": float(np.nanmean(force[:, t >= 60])),
    }


def ablation_table(r: Reproduction) -> pd.DataFrame:
    """:func:`summary_row` of every variant of formation/ablation."""
    return pd.DataFrame(
        {"variant": VARIANT_NAMES.get(lab, lab), "status": status, **summary_row(tr)}
        for lab, status, tr in trials(r.runs["ablation"])
    )


def readings_table(r: Reproduction) -> pd.DataFrame:
    """:func:`summary_row` of both readings of the initial states (eq. 82)."""
    readings = {"figs": "printed velocities (default)", "figs-text": "text attitudes"}
    return pd.DataFrame(
        {"initial states (eq. 82)": lab, **summary_row(r.runs[name])}
        for name, lab in readings.items()
    )


def step_table(r: Reproduction) -> pd.DataFrame:
    """max_k |Phi^k| (deg) and max_k |phi^k| (m) per follower at 10, 20, 30, 40 s with the
    10 ms step and with 1 ms (notes G15: the chattering and the transient should not hinge
    on the step)."""

    def at(run: Run, tk: float) -> tuple[np.ndarray, np.ndarray]:
        k = int(np.argmin(np.abs(time_of(run) - tk)))
        return fc.attitude_deg(run)[:, k], fc.position_m(run)[:, k]

    rows = []
    for tk in (10.0, 20.0, 30.0, STEP_CHECK_S):
        (a10, p10), (a1, p1) = at(r.runs["figs"], tk), at(r.runs["figs-1ms"], tk)
        rows += [
            {
                "t [s]": tk,
                "follower": f"S{i + 1}",
                "abs(Phi) 10 ms [deg]": a10[i],
                "abs(Phi) 1 ms [deg]": a1[i],
                "abs(Phi) ratio": a10[i] / a1[i],
                "abs(phi) 10 ms [m]": p10[i],
                "abs(phi) 1 ms [m]": p1[i],
                "abs(phi) ratio": p10[i] / p1[i],
            }
            for i in range(len(a1))
        ]
    return pd.DataFrame(rows)


def followers_table(r: Reproduction) -> pd.DataFrame:
    """Per follower: initial error, times reached, steady-state errors, saturation."""
    run = r.runs["figs"]
    att, rate, pos = fc.attitude_deg(run), fc.rate_deg(run), fc.position_m(run)
    t = time_of(run)
    i30, i85 = np.searchsorted(t, 30 - 1e-9), np.searchsorted(t, 85 - 1e-9)

    def saturated(var: str, limit: float) -> list[float]:
        return [
            last_exceedance(t, x, limit) for x in np.linalg.norm(fc.components(run, var), axis=-1)
        ]

    def steady(x: np.ndarray, scale: float = 1.0) -> np.ndarray:
        return scale * fc.steady_max(run, x)

    return pd.DataFrame(
        {
            "follower": [f"S{i + 1}" for i in range(att.shape[0])],
            "norm(R(0) - R_f) [m]": fc.initial_offset_error(run),
            "max abs(Phi) at 30 s [deg]": att[:, i30],
            "attitude 2e-3 deg reached [s]": fc.reached(run, att, fc.ATT_TOL),
            "rate 4e-4 deg/s reached [s]": fc.reached(run, rate, fc.RATE_TOL),
            "max abs(phi) at 85 s [mm]": 1e3 * pos[:, i85],
            "position 1 mm reached [s]": fc.reached(run, pos, fc.POS_BAND),
            "steady max abs(Phi) [deg]": steady(att),
            "steady max abs(omega_t) [deg/s]": steady(rate),
            "steady max abs(phi) [mm]": steady(pos, 1e3),
            "steady max abs(v_t) [mm/s]": steady(fc.velocity_ms(run), 1e3),
            "torque saturated until [s]": saturated("torque_cmd", fc.TORQUE_MAX),
            "force saturated until [s]": saturated("force_cmd", fc.FORCE_MAX),
            "min lambda": fc.components(run, "lambda").min(-1),
            "max norm(W)": fc.components(run, "W_norm").max(-1),
        }
    )


def theorem3_table(r: Reproduction) -> pd.DataFrame:
    """Theorem 3 (eq. 68, 81) along the run: Delta_i(t) from K3_i(t) (which depends on
    V_tilde) against ||S_i(t)||, and the configuration bound against |eta|."""
    run, res = r.runs["figs"], r.numbers["residual"]
    S = np.linalg.norm(fc.components(run, "S"), axis=-1)
    eta = fc.components(run, "eta")
    s = residual_set_stats(
        time_of(run), S, res["Delta"], res["eta_bound"], eta, t_start=RESIDUAL_FROM
    )
    after = f"after {RESIDUAL_FROM:g} s"
    return pd.DataFrame(
        {
            "follower": [f"S{i + 1}" for i in range(S.shape[0])],
            f"median Delta_i {after}": s["median_delta"],
            f"min Delta_i {after}": s["min_delta"],
            f"max norm(S_i) {after}": s["max_S"],
            f"share of samples with norm(S_i) <= Delta_i ({after})": s["share_inside"],
            "share with Delta_i infinite (K3 singular, V_tilde^k = 0)": s["share_infinite"],
            f"median eta bound (eq. 81) {after}": s["median_eta_bound"],
            f"max abs(eta^k) {after}": s["max_eta"],
        }
    )


def bounds_table(r: Reproduction) -> pd.DataFrame:
    """:func:`theorem3_table` as the paper's bound table (``bounds.csv``)."""
    bounds = theorem3_table(r)
    bounds.insert(0, "bound", "Theorem 3, eq. 68 / 81 (practical finite-time residual set)")
    return bounds


def montecarlo_table(r: Reproduction) -> pd.DataFrame:
    """Mean, sd, min and max of :func:`summary_row` over the Monte Carlo trials, the share
    completed and the share within the steady-state attitude bound."""
    ds = r.runs["montecarlo"].dataset
    n = ds.sizes["trial"]
    df = pd.DataFrame(summary_row(TrialRun(ds.isel(trial=k), {})) for k in range(n))
    status = np.array([str(x) for x in np.atleast_1d(np.asarray(ds["exit_status"].values))])
    stats = {"mean": np.nanmean, "sd": np.nanstd, "min": np.nanmin, "max": np.nanmax}
    out = [
        {"quantity": col, **{k: f(df[col].to_numpy(float)) for k, f in stats.items()}, "trials": n}
        for col in df.columns
    ]
    steady = df["steady max abs(Phi) [deg]"].to_numpy(float)
    shares = {
        "share completed": np.mean(status == "completed"),
        f"share with steady abs(Phi) <= {fc.ATT_TOL:g} deg": np.mean(steady <= fc.ATT_TOL),
    }
    nan = np.nan
    out += [
        {"quantity": q, "mean": float(m), "sd": nan, "min": nan, "max": nan, "trials": n}
        for q, m in shares.items()
    ]
    return pd.DataFrame(out)


# ----------------------------------------------------------------------------- figures
def figure_errors(run: Run, var: str, sl: slice, scale: float, unit: str, title: str) -> plt.Figure:
    """Components of ``var`` per follower: linear (left) and |.| on a log axis (right)."""
    x = fc.components(run, var)[..., sl] * scale
    t = time_of(run)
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
    fig.suptitle(f"{title} ({fc.LABEL})", fontsize=10)
    return fig


def figure_inputs(run: Run, name: str, limit: float, unit: str) -> plt.Figure:
    """Applied ``name`` (torque or force) per follower, with the commanded norm and limit."""
    t = time_of(run)
    app = fc.components(run, name)
    cmd = np.linalg.norm(fc.components(run, f"{name}_cmd"), axis=-1)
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
    fig.suptitle(f"Control {name} per follower, limit {limit:g} {unit} ({fc.LABEL})", fontsize=10)
    return fig


def figure_sliding(r: Reproduction) -> plt.Figure:
    """||S_i|| with Theorem 3's Delta_i, and the fuzzy weights ||W_i||."""
    run, delta = r.runs["figs"], r.numbers["residual"]["Delta"]
    t = time_of(run)
    S = np.linalg.norm(fc.components(run, "S"), axis=-1)
    W = fc.components(run, "W_norm")
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i in range(S.shape[0]):
        (line,) = axes[0].semilogy(t, S[i], lw=0.9, label=f"norm(S_{i + 1})")
        d = np.where(np.isfinite(delta[i]), delta[i], np.nan)
        axes[0].semilogy(t, d, ":", color=line.get_color(), lw=0.7)
        axes[1].plot(t, W[i], lw=0.9, label=f"norm(W_{i + 1})")
    axes[0].set_ylabel("norm(S_i) (solid), Delta_i of eq. 68 (dotted)")
    axes[0].legend(ncol=4, fontsize=8)
    axes[0].grid(alpha=0.3, which="both")
    axes[1].set_ylabel("norm(W_i) (lambda = 1 where <= F_M)")
    axes[1].set_xlabel("t [s]")
    axes[1].grid(alpha=0.3)
    fig.suptitle(f"Sliding variables and fuzzy weights ({fc.LABEL})", fontsize=10)
    return fig


def figure_ablation(r: Reproduction) -> plt.Figure:
    """Max errors over the followers of every ablation variant."""
    fig, axes = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for lab, _, tr in trials(r.runs["ablation"]):
        t = time_of(tr)
        axes[0].semilogy(t, fc.attitude_deg(tr).max(0), lw=0.9, label=VARIANT_NAMES.get(lab, lab))
        axes[1].semilogy(t, fc.position_m(tr).max(0), lw=0.9)
    axes[0].axhline(fc.ATT_TOL, color="k", lw=0.6, ls="--")
    axes[0].set_ylabel("max_i,k abs(Phi_i^k) [deg]")
    axes[1].set_ylabel("max_i,k abs(phi_i^k) [m]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(ncol=3, fontsize=7)
    fig.suptitle(f"Ablation: every variant from the same initial states ({fc.LABEL})", fontsize=10)
    return fig


def _errors(var: str, first: int, scale: float, unit: str, title: str) -> Any:
    """:func:`figure_errors` of components ``first`` to ``first + 2`` of ``var`` of ``figs``."""
    return lambda r: figure_errors(r.runs["figs"], var, slice(first, first + 3), scale, unit, title)


FIGURES = {
    "fig3_attitude.png": _errors("eta", 0, 180 / np.pi, "deg", "Fig. 3: attitude errors Phi_i"),
    "fig4_rate.png": _errors("V_rel", 0, 180 / np.pi, "deg/s", "Fig. 4: angular velocity errors"),
    "fig5_position.png": _errors("eta", 3, 1.0, "m", "Fig. 5: position errors phi_i"),
    "fig6_velocity.png": _errors("V_rel", 3, 1.0, "m/s", "Fig. 6: translational velocity errors"),
    "fig7_torque.png": lambda r: figure_inputs(r.runs["figs"], "torque", fc.TORQUE_MAX, "N m"),
    "fig8_force.png": lambda r: figure_inputs(r.runs["figs"], "force", fc.FORCE_MAX, "N"),
    "fig9_sliding.png": figure_sliding,
    "fig_ablation.png": figure_ablation,
}


def derive(r: Reproduction) -> dict[str, Any]:
    """The decided claims by :data:`~fixedtime.report.formation_claims.CLAIMS` name, Theorem
    3's residual sets along ``figs``, the delay condition's margins, and the settings the
    prose states."""
    return {
        "claim": {k: r.by_claim[text] for k, text in fc.CLAIMS.items()},
        "residual": residual(r.runs["figs"]),
        "delay": delay_margins(GAINS.k_ij, GAINS.k_j1, t_dot=T_DOT),
        "label": fc.LABEL,
        "step_check_s": STEP_CHECK_S,
        "mc_trials": MC_TRIALS,
        "mc_seed": MC_SEED,
    }


PAPER = register_paper(
    Paper(
        key="formation",
        paper="spacecraft-formation-se3-fuzzy",
        title="Reproduction: adaptive fuzzy NFTSM spacecraft formation on SE(3) "
        "(practical finite-time)",
        runs=RUNS,
        checks=lambda values: fc.checks(),
        template="formation.md.j2",
        figures=FIGURES,
        tables=[
            Table(key="followers", build=followers_table, csv="followers.csv"),
            Table(key="readings", build=readings_table, csv="readings.csv"),
            Table(key="ablation", build=ablation_table, csv="ablation.csv"),
            Table(key="theorem3", build=theorem3_table, csv="theorem3.csv"),
            Table(key="montecarlo", build=montecarlo_table, csv="montecarlo.csv"),
            Table(key="step_size", build=step_table, csv="step_size.csv"),
            Table(key="bounds", build=bounds_table, csv="bounds.csv"),
        ],
        derive=derive,
        cold_wall_s=127.0,
    )
)
