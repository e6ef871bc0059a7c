"""Reproduce the arm paper (manipulator-admittance-rbfnn): Figs. 2-5 and its claims.

The paper prints no numbers for its simulations; its claims are qualitative (Sec. IV).
We state each one, decide it with our measurements, and give the numbers behind it.
"""

from __future__ import annotations

import functools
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
    fraction_at_limit,
    iae,
    settling_time,
    sign_changes_per_second,
    total_variation,
)
from fixedtime.bounds import ArmT1, ArmT2  # noqa: E402
from fixedtime.plants.arm2 import ArmParams, gravity_vector, mass_matrix  # noqa: E402
from fixedtime.report.claims import (  # noqa: E402
    Check,
    Rule,
    Run,
    RunMap,
    Summary,  # noqa: E402
    TrialRun,
    at_least,
    at_most,
    claims_frame,
    perturb,
)
from fixedtime.report.document import INDEX_NAV, Document  # noqa: E402
from fixedtime.report.runs import RunSource  # noqa: E402
from fixedtime.report.spread import RunSpec, decide_over  # noqa: E402

PAPER = "manipulator-admittance-rbfnn"
BANDS = (1e-2, 1e-3)  # rad: settling bands reported for Fig. 2


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def figure2(runs: dict[str, xr.Dataset], path: Path) -> Path:
    """Fig. 2: angle tracking errors of the NS controller and the TSMs."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    labels = {"nsft": "NS (fixed-time)", "tsm": "TSM (sign)", "tsm-fair": "TSM (tuned)"}
    for i, (name, ds) in enumerate(runs.items()):
        for j, ax in enumerate(axes):
            ax.plot(
                ds.time,
                ds.e.isel(e_component=j),
                ("-", "--", ":")[i % 3],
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


# ----------------------------------------------------------------------------- measures
def _t(run: Run) -> np.ndarray:
    return np.asarray(run.dataset.time.values, float)


def _settle(ds: xr.Dataset, band: float) -> dict[str, float]:
    st = settling_time(ds.e, band=band)
    out = {f"joint {j + 1}": float(st.isel(e_component=j)) for j in range(2)}
    out["norm"] = float(settling_time(ds.e, band=band, norm=True))
    return out


def _iae(run: Run) -> float:
    return float(iae(run.dataset.e).sum())


def _first_time(ok: np.ndarray, t: np.ndarray) -> float:
    """First time from which ``ok`` holds for good (NaN if the last sample fails)."""
    bad = np.nonzero(~np.asarray(ok, bool))[0]
    if len(bad) == 0:
        return float(t[0])
    return float(t[bad[-1] + 1]) if bad[-1] + 1 < len(t) else float("nan")


def _abs_max(da: xr.DataArray, lo: float, hi: float) -> float:
    w = np.abs(da.sel(time=slice(lo, hi)).values)
    return float(w.max()) if w.size else float("nan")


def _ratio(a: float, b: float) -> float:
    return a / b if b > 0 else float("nan")


def _deviation(run: Run) -> xr.DataArray:
    """|q_r - q_d| per joint."""
    ds = run.dataset
    return np.abs(ds.q_ref - ds.q_des.values)


def _before(run: Run) -> float:
    on = float(run.values["tau_e_on"])
    return _abs_max(_deviation(run), on - 1.0, on)


def _peak(run: Run) -> float:
    v = run.values
    return _abs_max(_deviation(run), float(v["tau_e_on"]), float(v["tau_e_off"]))


def _after_end(run: Run) -> float:
    tf = float(_t(run)[-1])
    return _abs_max(_deviation(run), tf - 1.0, tf)


def _saturated(run: Run) -> np.ndarray:
    """Samples at which the commanded torque exceeds the limit on some joint."""
    limit = float(run.values["torque_limit"])
    return np.asarray((np.abs(run.dataset.u) > limit).any("u_component").values, bool)


def _initial_episode_end(run: Run) -> float:
    """End of the saturation episode that starts at t = 0 (0 if unsaturated at t = 0, the
    horizon if saturated throughout), or NaN if the torque saturates again afterwards."""
    sat, t = _saturated(run), _t(run)
    if not sat[0]:
        return 0.0
    free = np.nonzero(~sat)[0]
    if len(free) == 0:
        return float(t[-1])
    end = free[0]
    return float(t[end]) if not sat[end:].any() else float("nan")


def _plant(values: Mapping[str, Any]) -> ArmParams:
    """The true arm of a run (L x L_scale, as the scenario builds it)."""
    L = tuple(float(x) * float(s) for x, s in zip(values["L"], values["L_scale"], strict=True))
    return ArmParams(L=L, g=float(values["g"]), l2=float(values["l2"]))


@jax.jit
@functools.partial(jax.vmap, in_axes=(None, 0))
def _terms_along(p: ArmParams, q: jax.Array) -> tuple[jax.Array, jax.Array]:
    """M(q) and G(q) at each row of ``q`` (one compiled call, not an op-by-op vmap)."""
    return mass_matrix(p, q), gravity_vector(p, q)


def _true_terms(run: Run) -> tuple[np.ndarray, np.ndarray]:
    """The true plant's M(q) (row-major, 4) and G(q) along the run."""
    q = jnp.asarray(run.dataset.q.transpose("time", ...).values, float)
    M, G = _terms_along(_plant(run.values), q)
    return np.asarray(M).reshape(len(q), 4), np.asarray(G)


def _model_errors(run: Run, window: float = 1.0) -> tuple[float, float]:
    """Relative errors |G_hat - G| / |G| and |M_hat - M|_F / |M|_F, averaged over the last
    ``window`` seconds."""
    ds, t = run.dataset, _t(run)
    late = t >= t[-1] - window
    M, G = _true_terms(run)
    Gh, Mh = np.asarray(ds.G_hat.values), np.asarray(ds.M_hat.values)
    rel = lambda a, b: float(  # noqa: E731
        np.mean(np.linalg.norm(a[late] - b[late], axis=1) / np.linalg.norm(b[late], axis=1))
    )
    return rel(Gh, G), rel(Mh, M)


def inertia_bounds(values: Mapping[str, Any], n: int = 721) -> tuple[float, float]:
    """inf and sup over q2 of the eigenvalues of the true plant's M (it depends on q2 only):
    the lambda_min(M), lambda_max(M) of eq. 34-35 for the model in use."""
    q = jnp.stack([jnp.zeros(n), jnp.linspace(0.0, 2 * jnp.pi, n)], axis=1)
    ev = np.linalg.eigvalsh(np.asarray(_terms_along(_plant(values), q)[0]))
    return float(ev.min()), float(ev.max())


# ----------------------------------------------------------------------------- breaks
def _interp_time(run: Run, var: str, source_t: np.ndarray) -> np.ndarray:
    """``var`` resampled at ``source_t`` (clamped to the run): the signal played at
    other times."""
    da = run.dataset[var]
    t = _t(run)
    vals = np.asarray(da.transpose("time", ...).values, float)
    flat = vals.reshape(len(t), -1)
    out = np.stack([np.interp(source_t, t, flat[:, k]) for k in range(flat.shape[1])], axis=1)
    return out.reshape(vals.shape)


def stretched(run: Run, var: str, factor: float) -> TrialRun:
    """``var(t / factor)``: the same transient, ``factor`` times slower."""
    return perturb(run, **{var: _interp_time(run, var, _t(run) / factor)})


def delayed(run: Run, var: str, delay: float) -> TrialRun:
    """``var(t - delay)``, held at its initial value before ``delay``."""
    return perturb(run, **{var: _interp_time(run, var, _t(run) - delay)})


def _windowed(run: Run, var: str, lo: float, hi: float, f: Callable) -> TrialRun:
    da = run.dataset[var]
    mask = ((da.time >= lo) & (da.time <= hi)).values
    vals = np.asarray(da.values, float).copy()
    vals[mask] = f(vals[mask])
    return perturb(run, **{var: vals})


# ----------------------------------------------------------------------------- claims
def _comparison_checks(tsm: str, label: str) -> list[Check]:
    """The comparative claims of Sec. IV-A against one TSM run (``tsm``)."""
    src = "Sec. IV-A, Fig. 2"

    def slower(runs: RunMap) -> RunMap:  # the NS transient three times slower
        return {**runs, "nsft": stretched(runs["nsft"], "e", 3.0)}

    def norm_ratio(band: float) -> Callable[[RunMap], float]:
        return lambda r: _ratio(
            _settle(r[tsm].dataset, band)["norm"], _settle(r["nsft"].dataset, band)["norm"]
        )

    def joint_ratio(r: RunMap) -> float:
        out = []
        for band in BANDS:
            a, b = _settle(r["nsft"].dataset, band), _settle(r[tsm].dataset, band)
            out += [_ratio(b[f"joint {j}"], a[f"joint {j}"]) for j in (1, 2)]
        return float(np.min(out))

    def norm_note(band: float) -> Callable[[RunMap, float], str]:
        def note(r: RunMap, x: float) -> str:
            a, b = _settle(r["nsft"].dataset, band), _settle(r[tsm].dataset, band)
            return (
                f"settling of |e| into {band:g} rad: NS {a['norm']:.3f} s, {label} "
                f"{b['norm']:.3f} s; per joint NS {a['joint 1']:.3f} / {a['joint 2']:.3f} s, "
                f"{label} {b['joint 1']:.3f} / {b['joint 2']:.3f} s. 'Faster' (no number) read "
                "as TSM/NS settling > 1 on the norm; inside |e_i| <= theta the NS manifold is "
                "only asymptotic (eq. 39-40)"
            )

        return note

    def joint_note(r: RunMap, x: float) -> str:
        parts = []
        for band in BANDS:
            a, b = _settle(r["nsft"].dataset, band), _settle(r[tsm].dataset, band)
            parts.append(
                f"{band:g} rad: joint 1 {_ratio(b['joint 1'], a['joint 1']):.3f}, "
                f"joint 2 {_ratio(b['joint 2'], a['joint 2']):.3f}"
            )
        return (
            f"smallest {label}/NS settling ratio over joints and bands ({'; '.join(parts)}); "
            "below 1 means that joint settles sooner under TSM"
        )

    checks = [
        Check(
            claim=f"NS converges faster than {label} (|e| into {band:g} rad)",
            source=src,
            measure=norm_ratio(band),
            rule=at_least(1.0, "faster: TSM/NS settling > 1", strict=True),
            needs=("nsft", tsm),
            unit=f"x ({label}/NS)",
            published="faster (no number given)",
            note=norm_note(band),
            breaks=slower,
            spread=True,
        )
        for band in BANDS
    ]
    checks.append(
        Check(
            claim=f"NS converges faster than {label} on each joint (both bands)",
            source=src,
            measure=joint_ratio,
            rule=at_least(1.0, "faster on every joint: each TSM/NS ratio > 1", strict=True),
            needs=("nsft", tsm),
            unit=f"x ({label}/NS)",
            published="faster (no number given)",
            note=joint_note,
            breaks=slower,
            spread=True,
        )
    )
    checks.append(
        Check(
            claim=f"NS has a smaller accumulated tracking error than {label} (IAE, both joints)",
            source=src,
            measure=lambda r: _ratio(_iae(r[tsm]), _iae(r["nsft"])),
            rule=at_least(1.0, "better tracking: TSM/NS IAE > 1", strict=True),
            needs=("nsft", tsm),
            unit=f"x ({label}/NS)",
            published="better tracking (no number given)",
            note=lambda r, x: (
                f"IAE summed over joints: NS {_iae(r['nsft']):.4f} rad s, "
                f"{label} {_iae(r[tsm]):.4f} rad s"
            ),
            breaks=slower,
            spread=True,
        )
    )
    return checks


def fig2_checks(tsms: Mapping[str, str], t_final: float) -> list[Check]:
    """Sec. IV-A: both converge; NS faster and better than each TSM in ``tsms`` (run name
    -> label)."""
    names = ("nsft", *tsms)

    def worst(r: RunMap) -> float:
        return float(np.max([_settle(r[n].dataset, 1e-3)["norm"] for n in names]))  # NaN wins

    def offset(r: RunMap) -> RunMap:  # the first TSM keeps a 0.01 rad offset after 2 s
        tsm = next(iter(tsms))
        return {**r, tsm: _windowed(r[tsm], "e", 2.0, np.inf, lambda v: v + 0.01)}

    converge = Check(
        claim="Both controllers converge the angle tracking error",
        source="Sec. IV-A, Fig. 2",
        measure=worst,
        rule=at_most(t_final, f"|e| settles into 1e-3 rad within the {t_final:g} s run"),
        needs=names,
        unit="s",
        published="both converge",
        note=lambda r, x: (
            "settling of |e| into 1e-3 rad: "
            + ", ".join(f"{n} {_settle(r[n].dataset, 1e-3)['norm']:.3f} s" for n in names)
        ),
        breaks=offset,
        spread=True,
    )
    out = [converge]
    for name, label in tsms.items():
        out += _comparison_checks(name, label)
    return out


def _t1_model(values: Mapping[str, Any], lmin: float, lmax: float) -> dict[str, float]:
    """The model in use for :class:`ArmT1`: its lumped L1-L3 where ArmT1 takes them
    (computing lambda(M) itself), else lambda_min(M), lambda_max(M) computed here."""
    if "L1" in ArmT1.keys:
        L = _plant(values).L
        return {"L1": L[0], "L2": L[1], "L3": L[2]}
    return {"lambda_min_M": lmin, "lambda_max_M": lmax}


def theorem_checks(values: Mapping[str, Any], s_tol: float = 1e-3) -> list[Check]:
    """Theorem 1 on the unsaturated, undisturbed true-model loop: S reaches 0 within T1
    (eq. 35, run ``theorem``), then from S = 0 |e_i| <= theta within T2 (eq. 38, run
    ``manifold``, started on S = 0 with |e_1(0)| > theta)."""
    v = values
    theta = float(v["nsft.theta"])
    lmin, lmax = inertia_bounds(v)
    k = dict(
        K3=min(v["nsft.K3"]), K4=min(v["nsft.K4"]), beta1=v["nsft.beta1"], beta2=v["nsft.beta2"]
    )
    k.update(_t1_model(v, lmin, lmax))
    t1_printed = ArmT1(**k, eig="min").bound()
    t1_max = ArmT1(**k, eig="max").bound()
    t2 = ArmT2(
        K1=min(v["nsft.K1"]),
        K2=min(v["nsft.K2"]),
        rho=v["nsft.rho"],
        alpha=v["nsft.alpha"],
        theta=theta,
    ).bound()

    def reach(run: Run) -> float:
        ok = (np.abs(run.dataset.s) <= s_tol).all("s_component").values
        return _first_time(ok, _t(run))

    def band(run: Run) -> float:
        ok = (np.abs(run.dataset.e) <= theta).all("e_component").values
        return _first_time(ok, _t(run))

    def late_reach(r: RunMap) -> RunMap:
        return {**r, "theorem": delayed(r["theorem"], "s", t1_max + 0.5)}

    def late_band(r: RunMap) -> RunMap:
        return {**r, "manifold": delayed(r["manifold"], "e", t2 + 0.5)}

    src = "Theorem 1, stage 1"
    eig = f"lambda(M) in [{lmin:.4f}, {lmax:.4f}] kg m^2 over q2 for the model in use"
    return [
        Check(
            claim="S reaches the manifold within T1 (eq. 35, lambda_min(M) as printed)",
            source=src,
            measure=lambda r: reach(r["theorem"]),
            rule=at_most(t1_printed, "within T1: a one-sided bound"),
            needs=("theorem",),
            unit="s",
            published=t1_printed,
            note=lambda r, x: (
                f"first time |S_i| <= {s_tol:g} for good, no saturation or "
                f"disturbance; {eig}; T1 with lambda_max(M) (the direction the inequality "
                f"needs) {t1_max:.3f} s"
            ),
            breaks=late_reach,
            spread=True,
        ),
        Check(
            claim="S reaches the manifold within T1 with lambda_max(M) (our correction of eq. 34)",
            source=src,
            measure=lambda r: reach(r["theorem"]),
            rule=at_most(t1_max, "within T1: a one-sided bound"),
            needs=("theorem",),
            unit="s",
            published=t1_max,
            note="V = S^T M S / 2 <= lambda_max(M) |S|^2 / 2 is the inequality the proof needs; "
            f"the printed lambda_min(M) gives a smaller number that is not a bound; {eig}",
            breaks=late_reach,
            spread=True,
        ),
        Check(
            claim="From S = 0, |e_i| <= theta within T2 (eq. 38)",
            source="Theorem 1, stage 2",
            measure=lambda r: band(r["manifold"]) - reach(r["manifold"]),
            rule=at_most(t2, "within T2: a one-sided bound"),
            needs=("manifold",),
            unit="s",
            published=t2,
            note=lambda r, x: (
                f"run started on S = 0 (q'(0) from eq. 20, |e_1(0)| = "
                f"{float(np.abs(r['manifold'].dataset.e.isel(time=0, e_component=0))):.3f} "
                f"> theta = {theta:g} rad), unsaturated, no disturbance: |S_i| <= {s_tol:g} "
                f"from {reach(r['manifold']):.3f} s, |e_i| <= theta for good from "
                f"{band(r['manifold']):.3f} s. On the Fig. 2 run e enters the band before S "
                "reaches 0, so that run cannot test stage 2"
            ),
            breaks=late_band,
            spread=True,
        ),
    ]


def interaction_checks(values: Mapping[str, Any]) -> list[Check]:
    """Sec. IV-B (Figs. 3-5) on run ``inter``; limits from its ``values``."""
    on, off = float(values["tau_e_on"]), float(values["tau_e_off"])
    limit = float(values["torque_limit"])
    k6 = float(min(values["nsft-rbf.K6"]))
    src3, src5 = "Sec. IV-B, Fig. 3", "Sec. IV-B, Fig. 5"
    one = lambda f: lambda r: f(r["inter"])  # noqa: E731

    def with_inter(f: Callable[[Run], Run]) -> Callable[[RunMap], RunMap]:
        return lambda r: {**r, "inter": f(r["inter"])}

    def unsettled_ref(run: Run) -> Run:  # q_r still 0.05 rad off q_d before the torque
        ds = run.dataset
        ref = ds.q_ref.values.copy()
        m = ((ds.time >= on - 1.0) & (ds.time <= on)).values
        ref[m] = ds.q_des.values[m] + 0.05
        return perturb(run, q_ref=ref)

    def ignores_torque(run: Run) -> Run:  # q_r keeps its deviation at tau_e_on while it acts
        ds = run.dataset
        ref, des = ds.q_ref.values.copy(), ds.q_des.values
        m = ((ds.time >= on) & (ds.time <= off)).values
        i = int(np.argmax(m))
        ref[m] = des[m] + (ref[i] - des[i])
        return perturb(run, q_ref=ref)

    def stays_off(run: Run) -> Run:  # q_r keeps its deviation at tau_e_off to the end
        ds = run.dataset
        ref, des = ds.q_ref.values.copy(), ds.q_des.values
        i = int(np.searchsorted(ds.time.values, off))
        ref[i:] = des[i:] + (ref[min(i, len(ref) - 1)] - des[min(i, len(des) - 1)])
        return perturb(run, q_ref=ref)

    def sat_late(run: Run) -> Run:  # the commanded torque also exceeds the limit on 10-10.5 s
        return _windowed(run, "u", 10.0, 10.5, lambda u: 1.2 * limit * np.sign(u + 1e-300))

    def late_error(r: Run) -> float:
        return _abs_max(r.dataset.e, 2.0, float(_t(r)[-1]))

    def sat_note(r: RunMap, x: float) -> str:
        run = r["inter"]
        sat, t = _saturated(run), _t(run)
        dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
        later = t[sat & (t > (x if np.isfinite(x) else 0.0))]
        again = f"; saturated again from {later[0]:.3f} s" if len(later) and np.isnan(x) else ""
        return (
            f"end of the saturation episode starting at t = 0 "
            f"({'saturated' if sat[0] else 'not saturated'} at t = 0); commanded torque "
            f"above the limit for {sat.sum() * dt:.3f} s in total{again}. "
            "Read as: saturated from t = 0 for an initial episode, then within the limit"
        )

    def model_err(r: RunMap) -> float:
        return float(np.max(_model_errors(r["inter"])))

    def model_note(r: RunMap, x: float) -> str:
        eg, em = _model_errors(r["inter"])
        ds = r["inter"].dataset
        _, G = _true_terms(r["inter"])
        gh = ds.G_hat.isel(time=-1).values
        return (
            f"relative error over the last second: G_hat {eg:.2f}, M_hat {em:.2f} (C_hat is not "
            f"logged); at the end G_hat = ({gh[0]:.3f}, {gh[1]:.3f}) vs G = ({G[-1, 0]:.2f}, "
            f"{G[-1, 1]:.2f}) N m. 'Approximate' read as within 25 % (as 'about'). The networks "
            "learn almost nothing: the leakage of eq. 28 (P eps = 30, 5.5, 1.25 1/s) pulls the "
            "weights to 0 faster than S drives them, and the sliding terms tau0 + tau1 carry "
            "gravity"
        )

    def biased_model(r: RunMap) -> RunMap:  # the networks settle at 10 % of the true terms
        run = r["inter"]
        M, G = _true_terms(run)
        good = perturb(run, G_hat=G, M_hat=M)
        return {**r, "inter": perturb(good, G_hat=0.1 * G, M_hat=0.1 * M)}

    def d_over_k6(r: RunMap) -> float:
        return _ratio(k6, float(np.abs(r["inter"].dataset.d).max()))

    return [
        Check(
            claim="Before the interaction the modified reference coincides with q_d",
            source=src3,
            measure=one(_before),
            rule=at_most(1e-2, "coincides: within 0.01 rad over the second before tau_e"),
            needs=("inter",),
            unit="rad",
            published="q_r -> q_d",
            note=f"max |q_r - q_d| over [{on - 1:g}, {on:g}] s",
            breaks=with_inter(unsettled_ref),
            spread=True,
        ),
        Check(
            claim="The external torque makes q_r deviate from q_d",
            source=src3,
            measure=lambda r: _ratio(_peak(r["inter"]), max(_before(r["inter"]), 1e-6)),
            rule=at_least(10.0, "a large change: peak during tau_e >= 10 x the deviation before"),
            needs=("inter",),
            unit="x",
            published="a large change",
            note=lambda r, x: (
                f"max |q_r - q_d| over [{on:g}, {off:g}] s {_peak(r['inter']):.4f} rad, "
                f"before {_before(r['inter']):.2e} rad"
            ),
            breaks=with_inter(ignores_torque),
            spread=True,
        ),
        Check(
            claim="After the torque is withdrawn q_r returns to q_d",
            source=src3,
            measure=lambda r: _ratio(_after_end(r["inter"]), _peak(r["inter"])),
            rule=at_most(0.1, "gradually coincides again: last second below 10 % of the peak"),
            needs=("inter",),
            unit="x peak",
            published="gradually coincides again",
            note=lambda r, x: (
                f"max |q_r - q_d| over the last second {_after_end(r['inter']):.2e} rad, "
                f"peak {_peak(r['inter']):.4f} rad"
            ),
            breaks=with_inter(stays_off),
            spread=True,
        ),
        Check(
            claim="The arm quickly tracks the modified trajectory",
            source="Sec. IV-B, Fig. 4",
            measure=one(late_error),
            rule=at_most(0.05, "quickly tracks: |q_r - q| <= 0.05 rad after the first 2 s"),
            needs=("inter",),
            unit="rad",
            published="tracks quickly",
            note=lambda r, x: (
                "max |q_r - q| after 2 s; |e| enters 1e-2 rad at "
                f"{float(settling_time(r['inter'].dataset.e, band=1e-2, norm=True, t_end=on)):.3f}"
                " s"
            ),
            breaks=with_inter(lambda run: _windowed(run, "e", on, np.inf, lambda e: e + 0.07)),
            spread=True,
        ),
        Check(
            claim="The applied torque stays within the 50 N m input constraint",
            source=src5,
            measure=lambda r: float(np.abs(r["inter"].dataset.u_applied).max()),
            rule=at_most(limit + 1e-9, "within the limit"),
            needs=("inter",),
            unit="N m",
            published=limit,
            note="peak applied torque; the actuator block clips the commanded torque, so this "
            "checks that block",
            breaks=with_inter(
                lambda run: _windowed(run, "u_applied", 10.0, 10.5, lambda u: 1.2 * u + 60)
            ),
        ),
        Check(
            claim="The torque is limited to 50 N m at the beginning",
            source=src5,
            measure=one(_initial_episode_end),
            rule=Rule(
                lo=0.0,
                lo_open=True,
                hi=on,
                words="saturated from t = 0, ends before tau_e, not again",
            ),
            needs=("inter",),
            unit="s",
            published="saturated at the beginning",
            note=sat_note,
            breaks=with_inter(sat_late),
            spread=True,
        ),
        Check(
            claim="The RBF networks approximate M and G",
            source="Sec. III-B, IV-B (eq. 8-10, 28)",
            measure=model_err,
            rule=at_most(0.25, "approximated: relative error <= 25 %"),
            needs=("inter",),
            unit="",
            published="M, C, G approximated by RBFNN",
            note=model_note,
            breaks=biased_model,
            spread=True,
        ),
        Check(
            claim="The robust gain bounds the lumped disturbance, K6_i >= |E_i|",
            source="Sec. III-B (after eq. 27), used in eq. 31",
            measure=d_over_k6,
            rule=at_least(
                1.0, "K6_i >= |E_i|; |d| stands in for |E| (approximation errors not measured)"
            ),
            needs=("inter",),
            unit="x",
            published="K6_i >= |E_i|",
            note=lambda r, x: (
                f"min K6 = {k6:g} N m against max |d_i| = "
                f"{float(np.abs(r['inter'].dataset.d).max()):.2f} N m: the proof's condition "
                "fails at the paper's gains; the UUB term K5 S and tau0 absorb d instead"
            ),
            breaks=with_inter(lambda run: perturb(run, d=run.dataset.d.values + 1.0)),
        ),
    ]


# ----------------------------------------------------------------------------- runs
FIG2, FIG3_5 = "arm-admittance/fig2", "arm-admittance/fig3-5"
_INF = float("inf")
# every run the report reads: name -> (spec, directory under runs/)
RUNS: dict[str, tuple[RunSpec, str]] = {
    "nsft": (RunSpec(FIG2, "nsft"), "fig2/nsft"),
    "tsm": (RunSpec(FIG2, "tsm"), "fig2/tsm"),
    # Theorem 1 assumes no torque limit and no disturbance (fig2 has none)
    "theorem": (RunSpec(FIG2, "nsft", {"torque_limit": _INF}), "fig2-unsaturated/nsft"),
    "manifold": (
        RunSpec(FIG2, "nsft", {"torque_limit": _INF, "start_on_manifold": True}),
        "fig2-on-manifold/nsft",
    ),
    "inter": (RunSpec(FIG3_5, "nsft-rbf"), "fig3-5/nsft-rbf"),
    # the paper does not say where q_r starts; its two remarks (q_r "gradually coincides"
    # with q_d, the torque "limited to 50 N m at the beginning") pull in opposite
    # directions, so the other choice is run and reported beside ours
    "inter-desired": (
        RunSpec(FIG3_5, "nsft-rbf", {"admittance_start": "desired"}),
        "fig3-5-start-desired/nsft-rbf",
    ),
}
# The TSM tuned with the stated procedure (docs/assumptions.md, "TSM tuned"): beta = 24
# matches the NSFT's sliding-phase rate; over K in {20, 40, 80} rad/s^2 x Phi in {0.005,
# 0.02, 0.05} rad with sw = sat(s / Phi), the fastest settling of |e| into 1e-3 rad within
# the NSFT's own chattering after 1 s (TV <= 1 N m, no time at the limit, no sign change).
TSM_TUNED = {"tsm.switching": "sat", "tsm.Phi": 0.02, "tsm.K": (80.0, 80.0)}
RUNS["tsm-fair"] = (RunSpec(FIG2, "tsm", TSM_TUNED), "fig2/tsm-tuned")
# Fig. 2 baselines: run name -> label; the first (the tuned TSM) is the headline, the
# paper-style sign(s) TSM of ref. [9] is decided beside it
TSMS = {"tsm-fair": "TSM (tuned)", "tsm": "TSM (sign)"}
SPREAD_RUNS = ("nsft", "tsm-fair", "tsm", "theorem", "manifold", "inter")  # re-run there
CHATTER_FROM = 1.0  # s: chattering measured after the transient (both settle into 1e-2 rad)
N_BASE = len(RUNS)
N_RUNS = N_BASE + len(SPREAD_RUNS)  # the progress total with --claims-trials > 0 (default)


def all_checks(values: Mapping[str, Mapping[str, Any]]) -> list[Check]:
    """Every claim of the report, in its order; ``values`` are the runs' resolved keys."""
    return (
        fig2_checks(TSMS, float(values["nsft"]["t_final"]))
        + theorem_checks(values["theorem"])
        + interaction_checks(values["inter"])
    )


def settling_table(runs: Mapping[str, Run], labels: Mapping[str, str]) -> pd.DataFrame:
    """Settling times of each Fig. 2 controller, per joint and on the norm, both bands."""
    rows = []
    for band in BANDS:
        ns = _settle(runs["nsft"].dataset, band)
        for sig in ns:
            row: dict[str, Any] = {"band [rad]": band, "signal": sig, "NS settling [s]": ns[sig]}
            for name, label in labels.items():
                b = _settle(runs[name].dataset, band)[sig]
                row[f"{label} settling [s]"] = b
                row[f"{label} / NS"] = _ratio(b, ns[sig])
            rows.append(row)
    return pd.DataFrame(rows)


def chattering_table(runs: Mapping[str, Run], labels: Mapping[str, str]) -> pd.DataFrame:
    """Chattering of each Fig. 2 controller's applied torque after :data:`CHATTER_FROM`:
    total variation, fraction of time at the limit, sign changes per second (worst joint)."""
    rows = []
    for name, label in labels.items():
        r = runs[name]
        u, limit = r.dataset.u_applied, float(r.values["torque_limit"])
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


def reproduce(out_dir: Path, runs: RunSource | None = None, claims_trials: int = 0) -> Summary:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = runs or RunSource("arm-admittance")
    if claims_trials <= 0:
        runs.progress.total = N_BASE
    rdir = out / "runs"
    got = {
        name: runs.run(spec.scenario, spec.controller, dict(spec.overrides), rdir / sub)
        for name, (spec, sub) in RUNS.items()
    }
    inter, alt = got["inter"], got["inter-desired"]
    ds = inter.dataset
    checks = all_checks({k: r.values for k, r in got.items()})
    claims = [c.decide(got) for c in checks]
    if claims_trials > 0:
        specs = {n: RUNS[n][0] for n in SPREAD_RUNS}
        claims = decide_over(checks, claims, specs, claims_trials, rdir / "claims", runs=runs)

    runs.stage("writing", "figures and tables")
    fig2_names = {"nsft": "NS (fixed-time)", **TSMS}
    figs = {
        "fig2.png": figure2({k: got[k].dataset for k in fig2_names}, out / "fig2.png"),
        "fig3.png": figure3(ds, out / "fig3.png"),
        "fig4.png": figure4(ds, out / "fig4.png"),
        "fig5.png": figure5(ds, float(inter.values["torque_limit"]), out / "fig5.png"),
    }
    settle_table = settling_table(got, TSMS)
    chatter_table = chattering_table(got, fig2_names)
    inter_checks = interaction_checks(inter.values)
    c3 = [c.decide({"inter": inter}) for c in inter_checks]
    c3_alt = [c.decide({"inter": alt}) for c in interaction_checks(alt.values)]
    inter_table = pd.DataFrame(
        {
            "quantity": [f"{c.claim} [{c.unit}]" if c.unit else c.claim for c in c3],
            "q_r(0) = q(0) (default)": [c.ours for c in c3],
            "q_r(0) = q_d(0)": [c.ours for c in c3_alt],
        }
    )
    yes = {True: "yes", False: "NO", None: "n/a"}
    sensitivity = pd.DataFrame(
        {
            "claim": [c.claim for c in c3],
            "q_r(0) = q(0) (default)": [yes[c.holds] for c in c3],
            "q_r(0) = q_d(0)": [yes[c.holds] for c in c3_alt],
        }
    )
    thm = got["theorem"]
    lmin, lmax = inertia_bounds(thm.values)
    thm_claims = claims[len(fig2_checks(TSMS, 1.0)) :][:3]
    thm_table = pd.DataFrame(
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
                thm_claims[0].ours,
                thm_claims[0].published,
                thm_claims[1].published,
                thm_claims[2].ours,
                thm_claims[2].published,
                f"{lmin:.4f}, {lmax:.4f}",
            ],
        }
    )
    claims_frame(claims).to_csv(out / "claims.csv", index=False)
    settle_table.to_csv(out / "fig2_settling.csv", index=False)
    chatter_table.to_csv(out / "fig2_chattering.csv", index=False)
    inter_table.to_csv(out / "fig3-5_numbers.csv", index=False)

    runs.stage("reporting", "report.md, report.html")
    doc = Document(
        "Reproduction: Non-singular fixed-time SMC for manipulators with admittance", nav=INDEX_NAV
    )
    doc.text(
        f"Paper: {PAPER}. Scenarios arm-admittance/fig2 (controllers nsft, tsm twice) and "
        "arm-admittance/fig3-5 (controller nsft-rbf). The paper prints no numbers for "
        "its simulations: each claim is stated in its words, read as the rule its row gives, "
        "and decided by our measurement. Gap-filling choices: docs/assumptions.md."
    )
    doc.heading("Claims")
    if claims_trials > 0:
        doc.text(
            f"Claims about the method or comparing controllers are also decided on "
            f"{claims_trials} trials drawn around the paper's setting (Fig. 2: q(0) and q_r "
            "shifted per joint, uniform within +-0.5 rad and +-0.1 rad; Figs. 3-5: q(0) "
            "shifted within +-0.1 rad and tau_e scaled by U(0.5, 1.5); docs/assumptions.md, "
            "'Claims distribution'), with the 95 % Wilson interval. A claim FLAGGED holds at "
            "the paper's setting but in under half of those trials: the paper's single run "
            "does not carry it as a general statement."
        )
    doc.table(claims_frame(claims))
    doc.heading("Fig. 2: comparison study")
    doc.image("fig2.png", "Fig. 2: angle tracking errors, NS fixed-time vs TSM")
    doc.table(settle_table)
    doc.text(
        "Two TSMs: 'TSM (sign)' is the law of ref. [9] with sign(s), our gains (beta = 24, "
        "K = 20); sign(s) makes it bang-bang once s reaches 0 (the table below). 'TSM (tuned)' "
        "is the same law with the boundary layer sat(s / Phi), its K and Phi chosen by a "
        "stated grid search within the NSFT's own chattering (docs/assumptions.md); it is "
        "the headline baseline, and every comparative claim is decided against both. "
        "Settling times of a chattering controller and of a smooth one are not the same "
        "achievement: read them with the chattering columns."
    )
    doc.table(chatter_table)
    doc.heading("Theorem 1 on the comparison study")
    doc.text(
        "The controller without the torque limit (the theorem assumes none) and with the "
        "true model: the measured reaching and sliding times against the paper's bounds. "
        "Stage 1 from the Fig. 2 initial state; stage 2 from the same angles with q'(0) "
        "chosen on S = 0 (eq. 20), since on the Fig. 2 run e enters |e_i| <= theta before S "
        "reaches the manifold. lambda(M) is computed from the model in use."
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
        [f"{k}: {r.out_dir} ({r.wall_time_s:.2f} s wall incl. compile)" for k, r in got.items()]
        + (
            [
                f"claims distribution: {rdir / 'claims'} ({claims_trials} trials of "
                f"{', '.join(SPREAD_RUNS)})"
            ]
            if claims_trials > 0
            else []
        )
    )
    doc.write(out)
    assert all(p.exists() for p in figs.values())
    return Summary(paper=PAPER, claims=claims, out_dir=out, claims_trials=claims_trials)
